r"""
The structured sparse path (issue 16): deflation, Schur complements, spectrum slicing.

Checked against the dense LAPACK solution of the same station and against the
single-shift Lanczos path (``method='lanczos'``, the sparse path before issue 16):

* identical appendages on one module share each cantilever frequency: all but six of
  the copies per module are exact eigenvectors at it (deflated), the others couple;
* identical modules in a cyclic pattern give repeated module frequencies;
* residuals :math:`\|K\phi - \lambda M\phi\| / \|K\phi\|`, mass-orthonormal shapes and
  the Sturm count (no eigenvalue below the highest returned is missed);
* a path that cannot certify its result, or cannot factorise at a shift, gives way to the
  single-shift Lanczos, whose result is certified the same way (else a SolverError).
"""

import copy
import types

from discus_ros.core.errors import SolverError
from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import (arrowhead as modes_arrowhead, count_below, RESIDUAL_LIMIT,
                                   slicing as modes_sliced, solve_modes)
import numpy as np
import pytest
import scipy.linalg as sla

BEAM = {'length': 10.0, 'mass_per_length': 8.0, 'EI_out_of_plane': 3.0e4,
        'EI_in_plane': 3.0e5, 'GJ': 2.0e4, 'EA': 2.0e7,
        'mass_moments_per_length': [0.2, 0.3], 'elements': 12, 'mode_count': 8}


def clustered(n_modules=8, per_module=6, identical_modules=False, seed=4):
    """Return a station of identical beam appendages (and, optionally, identical modules)."""
    rng = np.random.default_rng(seed)
    modules = [{'name': 'Core', 'mass': 40000.0, 'center_of_mass': [4.0, 0.0, 0.0],
                'inertia': [3e5, 1.5e6, 1.5e6, 0, 0, 0]}]
    arms = 4
    for i in range(1, n_modules):
        if identical_modules:
            first = i <= arms
            angle = 2 * np.pi * ((i - 1) % arms) / arms
            pose = ({'position': [8.0, 0.0, 0.0], 'rpy': [float(angle - np.pi), 0.0, 0.0]}
                    if first else {'position': [6.0, 0.0, 0.0]})
            parent = 'Core' if first else f'M{i - arms}'
            mass, com, inertia = 5000.0, [3.0, 0.0, 0.0], [2e4, 7e4, 7e4, 0, 0, 0]
            stiffness = [2e8, 2e8, 4e8, 5e8, 5e8, 2e8]
        else:
            pose = {'position': [float(x) for x in rng.uniform(-4, 4, 3)],
                    'rpy': [float(x) for x in rng.uniform(-3, 3, 3)]}
            parent = f'M{int(rng.integers(0, i))}' if i > 1 else 'Core'
            parent = 'Core' if parent == 'M0' else parent
            mass = float(rng.uniform(3000, 8000))
            com, inertia = [3.0, 0.0, 0.0], [mass * 3, mass * 12, mass * 12, 0, 0, 0]
            stiffness = [float(rng.uniform(5e7, 5e8))] * 3 + [float(rng.uniform(1e8, 1e9))] * 3
        modules.append({'name': f'M{i}', 'parent': parent, 'mass': mass,
                        'center_of_mass': com, 'inertia': inertia,
                        'interface': dict(pose, stiffness=stiffness)})
    names = ['Core'] + [f'M{i}' for i in range(1, n_modules)]
    mounts = [{'position': [float(x) for x in rng.uniform(-3, 3, 3)],
               'rpy': [float(x) for x in rng.uniform(-3, 3, 3)]} for _ in range(per_module)]
    appendages = []
    for i, parent in enumerate(names):
        for j in range(per_module):
            mount = mounts[j] if identical_modules else {
                'position': [float(x) for x in rng.uniform(-3, 3, 3)],
                'rpy': [float(x) for x in rng.uniform(-3, 3, 3)]}
            appendages.append({'name': f'A{i}_{j}', 'group': 'Arrays', 'parent': parent,
                               'mount': mount, 'beam': copy.deepcopy(BEAM)})
    return model_from_dict({'name': 'Clustered', 'modules': modules,
                            'appendages': appendages})


def residuals(result):
    """Return ||K phi - lambda M phi|| / ||K phi|| of every elastic mode."""
    system = result.system
    k, m = system.stiffness, system.mass
    lam = (2 * np.pi * result.frequencies_hz) ** 2
    kphi = k @ result.shapes
    return np.linalg.norm(kphi - (m @ result.shapes) * lam, axis=0) / np.linalg.norm(kphi, axis=0)


@pytest.fixture(scope='module')
def identical_appendages():
    return clustered()


@pytest.mark.parametrize('identical_modules', [False, True], ids=['appendages', 'modules'])
def test_clustered_station_against_dense(identical_modules):
    station = clustered(per_module=9, identical_modules=identical_modules)
    dense = solve_modes(station, count=80, method='dense')
    sparse = solve_modes(station, count=80, method='sparse')
    assert sparse.details['path'] == 'sliced' and 'fallback' not in sparse.details
    # Eight modules of nine identical beams: at each of the 8 cantilever frequencies, the
    # copies on one module couple through its 6 DOF at most, so at least 3 per module are
    # exact eigenvectors at that frequency (deflated).
    assert sparse.details['deflated'] >= 8 * 8 * 3
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-9)
    assert np.max(residuals(sparse)) < 1e-8
    m = sparse.system.mass.toarray()
    np.testing.assert_allclose(sparse.shapes.T @ m @ sparse.shapes, np.eye(80), atol=1e-9)


def test_identical_appendages_on_one_module_are_deflated(identical_appendages):
    # Six identical beams on each of eight modules with random mounts: 6 couplings of
    # six DOF each, so nothing is decoupled; four per module on one mount would be.
    station = identical_appendages
    data = copy.deepcopy(station.raw)
    for app in data['appendages']:
        app['mount'] = {'position': [1.0, 2.0, 0.5], 'rpy': [0.1, 0.2, 0.3]}
    same_mount = model_from_dict(data)
    res = solve_modes(same_mount, count=60, method='sparse')
    dense = solve_modes(same_mount, count=60, method='dense')
    # Per module and cantilever frequency: 6 copies on one mount couple by one direction.
    assert res.details['deflated'] == 8 * 8 * 5
    np.testing.assert_allclose(res.frequencies_hz, dense.frequencies_hz, rtol=1e-9)
    beam_hz = station.appendages[0].frequencies_hz
    top = res.frequencies_hz[-1]
    for f in beam_hz[beam_hz < top * (1 - 1e-9)]:
        assert np.sum(np.abs(res.frequencies_hz - f) < 1e-9 * f) >= 40
    assert np.max(residuals(res)) < 1e-8


def test_new_and_single_shift_paths_agree(identical_appendages):
    new = solve_modes(identical_appendages, count=120, method='sparse')
    old = solve_modes(identical_appendages, count=120, method='lanczos')
    assert old.details['path'] == 'lanczos' and new.details['path'] == 'sliced'
    np.testing.assert_allclose(new.frequencies_hz, old.frequencies_hz, rtol=1e-9)
    # Sturm count: exactly the modes returned below the highest one (6 rigid-body modes).
    lam = (2 * np.pi * new.frequencies_hz) ** 2
    top = lam[-1] * (1 - 1e-8)
    assert count_below(new.system, top) == 6 + np.count_nonzero(lam < top)


def test_frequency_cut_off(identical_appendages):
    dense = solve_modes(identical_appendages, max_frequency_hz=0.6, method='dense')
    sparse = solve_modes(identical_appendages, max_frequency_hz=0.6, method='sparse')
    assert sparse.details['path'] == 'sliced'
    assert dense.count > 0
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-9)
    both = solve_modes(identical_appendages, count=10, max_frequency_hz=0.6, method='sparse')
    np.testing.assert_allclose(both.frequencies_hz, dense.frequencies_hz[:10], rtol=1e-9)


def test_schur_count_equals_the_full_count(identical_appendages):
    system = solve_modes(identical_appendages, count=1, method='dense').system
    arrow = modes_arrowhead.Arrowhead(system)
    for lam in (0.5, 3.0, 40.0, 900.0):
        full = count_below(system, lam)
        split = arrow.count(lam) + int(np.searchsorted(arrow.deflated_lam, lam))
        assert split == full


def test_a_wrong_count_gives_way_to_lanczos(identical_appendages, monkeypatch):
    def broken(self, lam):
        return 0

    monkeypatch.setattr(modes_arrowhead.Arrowhead, 'count', broken)
    res = solve_modes(identical_appendages, count=30, method='sparse')
    assert res.details['path'] == 'lanczos' and 'fallback' in res.details
    dense = solve_modes(identical_appendages, count=30, method='dense')
    np.testing.assert_allclose(res.frequencies_hz, dense.frequencies_hz, rtol=1e-9)


def dense_reference(system, count):
    """Return the lowest ``count`` elastic frequencies (Hz) by LAPACK on the assembled K, M."""
    lam = sla.eigh(system.stiffness.toarray(), system.mass.toarray(), eigvals_only=True)
    return np.sqrt(lam[6:6 + count]) / (2 * np.pi)


def test_a_singular_factorisation_gives_way_to_lanczos(monkeypatch):
    # SuperLU finds the Schur complement exactly singular at every shift (as at a shift on
    # an eigenvalue): the structured path gives way, the single-shift Lanczos answers and
    # its result is certified (Sturm count, residuals) like the structured one's. Nine
    # modules: a reduced problem too large for the dense reduced solution, so the slices
    # are solved by the shift-invert operator (which factorises).
    station = clustered(n_modules=9)
    arrow = modes_arrowhead.Arrowhead(solve_modes(station, count=1, method='dense').system)
    assert arrow.dof > 2 * modes_sliced.DENSE_LIMIT // 4
    real = modes_arrowhead.spla

    def singular(*args, **kwargs):
        raise RuntimeError('Factor is exactly singular')

    monkeypatch.setattr(modes_arrowhead, 'spla', types.SimpleNamespace(
        splu=singular, LinearOperator=real.LinearOperator))
    res = solve_modes(station, count=30, method='sparse')
    assert res.details['path'] == 'lanczos'
    assert res.details['fallback'] == 'sparse factorisation failed: Factor is exactly singular'
    assert res.details['max_residual'] <= RESIDUAL_LIMIT
    # Against LAPACK on the assembled matrices, written here: measured 8e-13.
    want = dense_reference(res.system, 30)
    np.testing.assert_allclose(res.frequencies_hz, want, rtol=1e-9)
    assert np.max(residuals(res)) < 1e-8
    lam = (2 * np.pi * res.frequencies_hz) ** 2
    top = lam[-1] * (1 - 1e-8)
    assert count_below(res.system, top) == 6 + np.count_nonzero(lam < top)


@pytest.mark.parametrize('shift', ['pole', 'inf', 'nan'])
def test_a_shift_that_cannot_be_factorised_is_a_structured_failure(identical_appendages,
                                                                   shift):
    arrow = modes_arrowhead.Arrowhead(solve_modes(identical_appendages, count=1,
                                                  method='dense').system)
    sigma = {'pole': float(arrow.poles[0]), 'inf': np.inf, 'nan': np.nan}[shift]
    with pytest.raises(modes_arrowhead.StructuredFailure, match='sparse factorisation'):
        arrow.operator(sigma)
    if shift != 'pole':
        with pytest.raises(modes_arrowhead.StructuredFailure, match='Sturm count'):
            arrow.count(sigma)


@pytest.mark.parametrize('fault', ['lost mode', 'bad shape'])
def test_the_fallback_result_is_certified(identical_appendages, monkeypatch, fault):
    # The structured path gives way (a wrong count) and the single-shift Lanczos returns a
    # wrong result: the Sturm count or the residual check refuses it, it is never returned.
    monkeypatch.setattr(modes_arrowhead.Arrowhead, 'count', lambda self, lam: 0)
    real = modes_sliced.solve_lanczos

    def faulty(system, n0, k, max_frequency_hz):
        lam, shapes, details = real(system, n0, k, max_frequency_hz)
        if fault == 'lost mode':
            # One mode missing below the highest returned.
            return np.delete(lam, 3), np.delete(shapes, 3, axis=1), details
        # One coordinate of one shape off by 1e-6 of the shape's largest.
        shapes = shapes.copy()
        shapes[0, 5] += 1e-6 * np.max(np.abs(shapes[:, 5]))
        return lam, shapes, details

    monkeypatch.setattr(modes_sliced, 'solve_lanczos', faulty)
    reason = 'Sturm count' if fault == 'lost mode' else 'residual'
    # A model the dense path takes (432 DOF): LAPACK answers instead.
    res = solve_modes(identical_appendages, count=30, method='sparse')
    assert res.details['path'] == 'dense' and res.details['fallback'].endswith(
        f'single-shift Lanczos ({reason})')
    np.testing.assert_allclose(res.frequencies_hz, dense_reference(res.system, 30), rtol=1e-9)
    # A larger one ends in a SolverError: nothing uncertified is returned.
    monkeypatch.setattr(modes_sliced, 'DENSE_LIMIT', 400)
    with pytest.raises(SolverError, match=reason):
        solve_modes(identical_appendages, count=30, method='sparse')
