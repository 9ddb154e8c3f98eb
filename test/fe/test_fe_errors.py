"""
Silent-error traps of the FE import: each bad input is one line naming the file.

Boundary grid not found, a matrix that is asymmetric, not square or singular in
the clamped problem (the boundary does not restrain the component), negative
stiffness or mass eigenvalues, a grid table that does not match the matrix
size, an unknown unit system: a :class:`ModelError` (exit status 2 from the
command line) whose message names the file and what is wrong.
"""

from discus_ros.core.errors import InputError, ModelError
from discus_ros.core.fe import DENSE_MAX, load_component
from fe_reference import beam_matrices
import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp

PROPS = {'e_mod': 7.0e10, 'g_mod': 2.6e10, 'area': 2.0e-3, 'iy': 4.0e-7, 'iz': 9.0e-7,
         'j_torsion': 6.0e-7, 'rho': 2700.0}


def beam(elements=6, length=2.0):
    """Return (K, M, points) of a straight beam along x."""
    pts = np.outer(np.linspace(0.0, length, elements + 1), [1.0, 0.0, 0.0])
    k, m = beam_matrices(pts, [0.0, 1.0, 0.0], PROPS)
    return k, m, pts


def write(tmp_path, k, m, pts, ids=None):
    """Write the component files; return the fe spec (boundary: the first grid)."""
    ids = list(range(1, len(pts) + 1)) if ids is None else ids
    (tmp_path / 'g.csv').write_text('id,x,y,z\n' + ''.join(
        f'{i},{p[0]},{p[1]},{p[2]}\n' for i, p in zip(ids, pts)))
    scipy.io.mmwrite(tmp_path / 'M.mtx', sp.coo_matrix(m))
    scipy.io.mmwrite(tmp_path / 'K.mtx', sp.coo_matrix(k))
    return {'format': 'matrices', 'mass': str(tmp_path / 'M.mtx'),
            'stiffness': str(tmp_path / 'K.mtx'), 'grids': str(tmp_path / 'g.csv'),
            'boundary': ids[0], 'units': 'SI'}


def one_line(exc):
    """Return the message, checking it is a single line."""
    text = str(exc.value)
    assert '\n' not in text
    return text


def test_boundary_grid_not_found(tmp_path):
    spec = write(tmp_path, *beam())
    with pytest.raises(ModelError) as exc:
        load_component(dict(spec, boundary=99))
    assert one_line(exc).startswith(f'{tmp_path / "g.csv"}: boundary grid 99 not found')


def test_grid_table_not_matching_the_matrices(tmp_path):
    k, m, pts = beam()
    spec = write(tmp_path, k, m, pts[:-1])
    with pytest.raises(ModelError) as exc:
        load_component(spec)
    assert one_line(exc) == (f'{tmp_path / "g.csv"}: 6 grids give 36 DOF (6 per grid) but the '
                             'matrices have 42')


def test_asymmetric_matrix(tmp_path):
    k, m, pts = beam()
    k[3, 10] += 1e-3 * np.abs(k).max()
    spec = write(tmp_path, k, m, pts)
    with pytest.raises(ModelError) as exc:
        load_component(spec)
    assert one_line(exc).startswith(f'{tmp_path / "K.mtx"}: stiffness matrix is not symmetric')


def test_boundary_that_does_not_restrain(tmp_path):
    # Two beams side by side, not connected: clamping one leaves the other free.
    k1, m1, p1 = beam()
    p2 = p1 + [0.0, 1.0, 0.0]
    n = k1.shape[0]
    k = np.zeros((2 * n, 2 * n))
    m = np.zeros((2 * n, 2 * n))
    k[:n, :n] = k[n:, n:] = k1
    m[:n, :n] = m[n:, n:] = m1
    spec = write(tmp_path, k, m, np.vstack([p1, p2]))
    with pytest.raises(ModelError) as exc:
        load_component(spec)
    text = one_line(exc)
    assert text.startswith(f'{tmp_path / "K.mtx"}: the clamped stiffness')
    assert 'the boundary does not restrain the component' in text


def test_negative_stiffness_eigenvalue(tmp_path):
    k, m, pts = beam()
    k[20, 20] = -abs(k[20, 20])
    spec = write(tmp_path, k, m, pts)
    with pytest.raises(ModelError, match=r'K\.mtx: the clamped stiffness has \d+ negative '
                                         r'eigenvalues? \(negative pivot at grid \d DOF'):
        load_component(spec)


def test_mass_with_negative_eigenvalues(tmp_path):
    k, m, pts = beam()
    m[8, 8] = -1.0
    spec = write(tmp_path, k, m, pts)
    with pytest.raises(ModelError, match=r'M\.mtx: mass matrix has 1 negative eigenvalue '):
        load_component(spec)


def test_large_sparse_checks_use_pivots(tmp_path):
    elements = DENSE_MAX // 6 + 20
    k, m, pts = beam(elements, 20.0)
    k, m = sp.csc_matrix(k), sp.lil_matrix(m)
    m[30, 30] = -1.0
    spec = write(tmp_path, k, sp.csc_matrix(m), pts)
    with pytest.raises(ModelError, match=r'M\.mtx: mass matrix has 1 negative eigenvalue '
                                         r'\(negative pivots of M\)'):
        load_component(spec)


def test_unknown_units_and_bad_files(tmp_path):
    spec = write(tmp_path, *beam())
    with pytest.raises(ModelError, match="units: unknown unit system 'furlong'"):
        load_component(dict(spec, units='furlong'))
    (tmp_path / 'K.txt').write_text('1 2 3')
    with pytest.raises(ModelError, match=r"K\.txt: unknown matrix format '\.txt'"):
        load_component(dict(spec, stiffness=str(tmp_path / 'K.txt')))
    (tmp_path / 'bad.mtx').write_text('not a matrix market file')
    with pytest.raises(ModelError, match=r'bad\.mtx: cannot read the mass matrix'):
        load_component(dict(spec, mass=str(tmp_path / 'bad.mtx')))
    with pytest.raises(ModelError, match='not a regular file'):
        load_component(dict(spec, grids=str(tmp_path)))
    (tmp_path / 'g2.csv').write_text('id,x,y\n1,0,0\n')
    with pytest.raises(ModelError, match=r"g2\.csv: grid table: no column 'z'"):
        load_component(dict(spec, grids=str(tmp_path / 'g2.csv')))
    assert issubclass(ModelError, ValueError) and issubclass(InputError, ValueError)


def test_model_file_fe_errors_name_the_model_appendage_and_field(tmp_path):
    from discus_ros.core.model import load_model
    spec = write(tmp_path, *beam())
    model = tmp_path / 'station.yaml'
    head = ('name: s\nmodules:\n  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], '
            'inertia: [9, 11, 13, 0, 0, 0]}\nappendages:\n  - name: boom_a\n    parent: hub\n'
            '    mount: {position: [0, 0, 0]}\n')
    model.write_text(head + '    fe: {format: matrices, mass: M.mtx, stiffness: K.mtx, '
                     'grids: g.csv, boundary: 99, units: SI}\n')
    with pytest.raises(ModelError) as exc:
        load_model(model)
    assert one_line(exc) == (f"{model}: appendage 'boom_a', field 'fe': {spec['grids']}: "
                             'boundary grid 99 not found (the table has 7 grids, ids 1 to 7)')
    model.write_text(head + '    mass: 1.0\n    fe: {format: matrices}\n')
    with pytest.raises(ModelError, match="field 'mass': computed from 'fe'; give one or the "
                                         'other'):
        load_model(model)
    model.write_text(head + '    fe: {format: nastran}\n')
    with pytest.raises(ModelError, match="field 'fe.format': expected matrices or op4"):
        load_model(model)
