"""
FE components written to files for the import and cache tests.

``straight_beam`` builds a beam as a full FE model (:mod:`fe_reference`: 3D Euler-Bernoulli
elements, consistent mass), ``write_component`` writes its matrices (Matrix Market or
.npz) and grid table and returns the ``fe:`` spec; ``station`` writes a hub carrying one
such beam. ``entries`` lists the FE cache entries under a test's private cache directory
(the ``fe_reductions`` fixture of conftest.py), ``same_appendage`` asserts two appendages
are equal to the bit.
"""

from fe_reference import beam_matrices
import numpy as np
import scipy.io
import scipy.sparse as sp

PROPS = {'e_mod': 7.0e10, 'g_mod': 2.6e10, 'area': 2.0e-3, 'iy': 4.0e-7, 'iz': 9.0e-7,
         'j_torsion': 6.0e-7, 'rho': 2700.0}


def write_component(tmp_path, k, m, points, ids=None, kind='mtx', tag='beam'):
    """Write K, M (.mtx, sparse .npz or numpy .npz) and the grid table; return the fe spec."""
    ids = list(range(100, 100 + len(points))) if ids is None else ids
    grids = tmp_path / f'{tag}_grids.csv'
    grids.write_text('id,x,y,z\n' + ''.join(f'{g},{p[0]!r},{p[1]!r},{p[2]!r}\n' for g, p in
                                            zip(ids, np.asarray(points).tolist())))
    if kind == 'mtx':
        mf, kf = tmp_path / f'{tag}_M.mtx', tmp_path / f'{tag}_K.mtx'
        scipy.io.mmwrite(mf, sp.coo_matrix(m), symmetry='symmetric')
        scipy.io.mmwrite(kf, sp.coo_matrix(k), symmetry='symmetric')
    elif kind == 'sparse_npz':
        mf, kf = tmp_path / f'{tag}_M.npz', tmp_path / f'{tag}_K.npz'
        sp.save_npz(mf, sp.csc_matrix(m))
        sp.save_npz(kf, sp.csc_matrix(k))
    else:
        mf = kf = tmp_path / f'{tag}_MK.npz'
        np.savez(mf, M=m, K=k)
    return {'format': 'matrices', 'mass': str(mf), 'stiffness': str(kf), 'grids': str(grids),
            'boundary': ids[0], 'units': 'SI'}


def straight_beam(length, elements, direction=(1.0, 0.0, 0.0), y_ref=(0.0, 1.0, 0.0),
                  props=PROPS, origin=(0.0, 0.0, 0.0)):
    """Return (K, M, points) of a straight beam from ``origin``."""
    pts = np.asarray(origin) + np.outer(np.linspace(0.0, length, elements + 1), direction)
    k, m = beam_matrices(pts, y_ref, props)
    return k, m, pts


def station(tmp_path, extra=''):
    """Write a hub with one imported beam; return (model file, K, M, points, spec)."""
    k, m, pts = straight_beam(3.0, 10)
    spec = write_component(tmp_path, k, m, pts)
    path = tmp_path / 'station.yaml'
    path.write_text(
        'name: fe station\nmodules:\n'
        '  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], inertia: [9, 11, 13, 0, 0, 0]}\n'
        'appendages:\n  - name: beam\n    parent: hub\n    mount: {position: [1.0, 0, 0]}\n'
        f'    fe: {{format: matrices, mass: {spec["mass"]}, stiffness: {spec["stiffness"]}, '
        f'grids: {spec["grids"]}, boundary: 100, units: SI, mode_count: 4{extra}}}\n')
    return path, k, m, pts, spec


def entries(tmp_path):
    """Return the FE cache entries under ``tmp_path``'s private cache (sorted)."""
    folder = tmp_path / 'cache' / 'fe'
    return sorted(folder.glob('*.json')) if folder.exists() else []


def same_appendage(a, b):
    """Assert that appendages ``a`` and ``b`` are equal to the bit."""
    assert a.mass == b.mass
    for name in ('center_of_mass', 'inertia', 'frequencies_hz', 'modal_masses',
                 'participation'):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert [n.name for n in a.nodes] == [n.name for n in b.nodes]
    for na, nb in zip(a.nodes, b.nodes):
        assert np.array_equal(na.shapes, nb.shapes)
