r"""
The far modal coordinates compressed (issue 16): a Rayleigh-Ritz reduction, checked.

On stations whose modules carry many appendage modes far above the wanted range, the
sparse path replaces each module's far coordinates by a few (``modes_arrowhead.compress``)
and maps the eigenpairs back by the exact response of the far coordinates. Checked
against references that do not use it:

* the dense LAPACK solution of the assembled matrices (frequencies within 1e-9,
  mass-orthonormal shapes, residuals);
* the compressed problem's eigenvalues are Ritz values of the exact arrowhead: upper
  bounds of the exact ones (dense ``eigh`` of both), equal to rounding;
* exactly repeated frequencies (identical modules and beams) keep their multiplicity;
* a copy of a repeated eigenvalue dropped on purpose is caught by the Sturm count on the
  assembled matrices, and a compression made too coarse on purpose by the residuals.
"""

import copy

from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import (arrowhead as modes_arrowhead, assemble, count_below,
                                   lanczos as modes_lanczos, slicing as modes_sliced, solve_modes)
import numpy as np
import pytest
import scipy.linalg as sla

BEAM = {'mass_per_length': 8.0, 'EI_out_of_plane': 3.0e4, 'EI_in_plane': 3.0e5,
        'GJ': 2.0e4, 'EA': 2.0e7, 'mass_moments_per_length': [0.2, 0.3], 'elements': 16,
        'mode_count': 16}


def far_station(n_modules=6, per_module=6, identical=False, seed=7):
    """
    Return a station whose modules carry ``per_module`` 16-mode beams (random lengths).

    ``identical``: identical arms at equal angles about the core's x axis (a symmetric core
    without appendages), each with the same beams on the same mounts.
    """
    rng = np.random.default_rng(seed)
    modules = [{'name': 'Core', 'mass': 40000.0, 'center_of_mass': [4.0, 0.0, 0.0],
                'inertia': [3e5, 1.5e6, 1.5e6, 0, 0, 0]}]
    for i in range(1, n_modules):
        if identical:
            angle = 2 * np.pi * (i - 1) / (n_modules - 1)
            pose = {'position': [8.0, 0.0, 0.0], 'rpy': [float(angle), 0.0, 0.0]}
            parent, mass = 'Core', 5000.0
            stiffness = [2e8, 2e8, 4e8, 5e8, 5e8, 2e8]
        else:
            pose = {'position': [float(x) for x in rng.uniform(-4, 4, 3)],
                    'rpy': [float(x) for x in rng.uniform(-3, 3, 3)]}
            parent = 'Core' if i == 1 else f'M{int(rng.integers(1, i))}'
            mass = float(rng.uniform(3000, 8000))
            stiffness = [float(rng.uniform(5e7, 5e8))] * 3 + [float(rng.uniform(1e8, 1e9))] * 3
        modules.append({'name': f'M{i}', 'parent': parent, 'mass': mass,
                        'center_of_mass': [3.0, 0.0, 0.0],
                        'inertia': [mass * 3, mass * 12, mass * 12, 0, 0, 0],
                        'interface': dict(pose, stiffness=stiffness)})
    names = ['Core'] + [f'M{i}' for i in range(1, n_modules)]
    lengths = rng.uniform(6.0, 14.0, per_module)
    mounts = [{'position': [float(x) for x in rng.uniform(-3, 3, 3)],
               'rpy': [float(x) for x in rng.uniform(-3, 3, 3)]} for _ in range(per_module)]
    appendages = []
    for i, parent in enumerate(names):
        if identical and i == 0:
            continue            # the core's own appendages would break the symmetry
        for j in range(per_module):
            length = float(lengths[j] if identical else rng.uniform(6.0, 14.0))
            mount = mounts[j] if identical else {
                'position': [float(x) for x in rng.uniform(-3, 3, 3)],
                'rpy': [float(x) for x in rng.uniform(-3, 3, 3)]}
            appendages.append({'name': f'A{i}_{j}', 'group': 'Arrays', 'parent': parent,
                               'mount': mount, 'beam': dict(copy.deepcopy(BEAM),
                                                            length=length)})
    return model_from_dict({'name': 'Far', 'modules': modules, 'appendages': appendages})


def residuals(result):
    """Return ||K phi - lambda M phi|| / ||K phi|| of every elastic mode (paper coordinates)."""
    system = result.system
    lam = (2 * np.pi * result.frequencies_hz) ** 2
    kphi = system.stiffness @ result.shapes
    return (np.linalg.norm(kphi - (system.mass @ result.shapes) * lam, axis=0)
            / np.linalg.norm(kphi, axis=0))


@pytest.fixture(scope='module')
def station():
    return far_station()


@pytest.fixture(scope='module')
def dense(station):
    return solve_modes(station, count=60, method='dense')


def test_compressed_against_dense(station, dense):
    sparse = solve_modes(station, count=60, method='sparse')
    d = sparse.details
    assert d['path'] == 'sliced' and 'fallback' not in d and 'uncompressed' not in d
    # 36 beams of 16 modes on 6 modules: most of each module's 96 coordinates are far.
    assert d['solved_dof'] < 0.8 * d['reduced_dof']
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-9)
    assert np.max(residuals(sparse)) < 1e-8
    m = sparse.system.mass.toarray()
    np.testing.assert_allclose(sparse.shapes.T @ m @ sparse.shapes, np.eye(60), atol=1e-9)
    # The shapes themselves (each mode is simple here): |MAC| = 1 with the dense ones.
    mac = np.abs(np.sum(sparse.shapes * (m @ dense.shapes), axis=0))
    np.testing.assert_allclose(mac, 1.0, atol=1e-8)


def test_uncompressed_path_agrees(station, dense):
    sparse = solve_modes(station, count=60, method='sparse')
    system = assemble(station)
    n0 = system.zero_mode_basis().shape[1]
    lam, _, details = modes_sliced.solve_structured(system, n0, 60, None, far=False)
    assert details['solved_dof'] == details['reduced_dof']
    np.testing.assert_allclose(np.sqrt(lam) / (2 * np.pi), sparse.frequencies_hz, rtol=1e-9)


def test_compressed_eigenvalues_are_ritz_values(station, dense):
    system = assemble(station)
    exact = modes_arrowhead.Arrowhead(system)
    hi = float((2 * np.pi * dense.frequencies_hz[-1]) ** 2)
    small = modes_arrowhead.compress(exact, hi)
    assert small is not None and small.dof < exact.dof

    def low(arrow):
        # Dense, in flexibility form (M against K - sigma M, sigma < 0): the low eigenvalues
        # to a relative eps, where eigh(K, M) has an absolute eps * lambda_max.
        sigma = -0.1 * hi
        k, m = arrow.k.toarray(), arrow.m.toarray()
        mu = sla.eigh(m, k - sigma * m, eigvals_only=True)[::-1]
        return (sigma + 1.0 / mu[:mu.size // 2])[arrow.n0:]

    lam_exact, lam_small = low(exact), low(small)
    want = lam_exact[lam_exact <= hi]
    got = lam_small[:len(want)]
    # Rayleigh-Ritz: never below the exact eigenvalue, and equal to rounding here.
    assert np.all(got >= want * (1 - 1e-12))
    np.testing.assert_allclose(got, want, rtol=1e-11)
    # Every far pole of the compressed problem stays above the range it serves.
    assert np.min(small.w2[len(small.kept):]) > modes_arrowhead.FAR_FACTOR * hi


def test_repeated_frequencies_keep_their_multiplicity():
    station = far_station(n_modules=5, per_module=8, identical=True)
    dense = solve_modes(station, count=70, method='dense')
    sparse = solve_modes(station, count=70, method='sparse')
    assert sparse.details['path'] == 'sliced' and 'fallback' not in sparse.details
    assert sparse.details['solved_dof'] < sparse.details['reduced_dof']
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-9)
    # Four identical arms at 90 degrees about the core's x axis: exactly repeated pairs.
    f = dense.frequencies_hz
    pairs = np.count_nonzero(np.abs(np.diff(f)) <= 1e-9 * f[1:])
    assert pairs >= 10
    same = np.abs(np.diff(sparse.frequencies_hz)) <= 1e-9 * sparse.frequencies_hz[1:]
    assert np.count_nonzero(same) == pairs
    assert np.max(residuals(sparse)) < 1e-8
    m = sparse.system.mass.toarray()
    np.testing.assert_allclose(sparse.shapes.T @ m @ sparse.shapes, np.eye(70), atol=1e-9)


@pytest.mark.parametrize('every_attempt', [False, True], ids=['once', 'always'])
def test_a_missed_copy_is_caught_by_the_sturm_count(monkeypatch, every_attempt):
    station = far_station(n_modules=5, per_module=8, identical=True)
    dense = solve_modes(station, count=40, method='dense')
    f = dense.frequencies_hz
    double = f[1:][np.abs(np.diff(f)) <= 1e-9 * f[1:]]
    assert double.size
    target = float((2 * np.pi * double[0]) ** 2)
    original = modes_sliced._solve_slice
    dropped = []

    def lossy(arrow, a, b, c, rng, count_reduced, last):
        lam, vec, b = original(arrow, a, b, c, rng, count_reduced, last)
        hit = np.flatnonzero(np.abs(lam - target) <= 1e-8 * target)
        if hit.size >= 2 and (every_attempt or not dropped):
            # Lose one copy of the repeated eigenvalue and claim the slice is complete.
            dropped.append(lam[hit[-1]])
            keep = np.ones(len(lam), bool)
            keep[hit[-1]] = False
            return lam[keep], vec[:, keep], b
        return lam, vec, b

    monkeypatch.setattr(modes_sliced, '_solve_slice', lossy)
    res = solve_modes(station, count=40, method='sparse')
    assert dropped
    if every_attempt:
        # Both structured attempts lose the copy; the assembled Sturm count refuses them
        # and the single-shift Lanczos answers, with every copy.
        assert res.details['path'] == 'lanczos' and res.details['fallback'] == 'Sturm count'
    else:
        # The compressed attempt loses it and is refused; the uncompressed one answers.
        assert res.details['path'] == 'sliced' and res.details['uncompressed'] == 'Sturm count'
    np.testing.assert_allclose(res.frequencies_hz, dense.frequencies_hz, rtol=1e-9)
    lam = (2 * np.pi * res.frequencies_hz) ** 2
    assert count_below(res.system, lam[-1] * (1 - 1e-8)) == 6 + np.count_nonzero(
        lam < lam[-1] * (1 - 1e-8))


def test_a_coarse_compression_is_refused_by_the_residuals(station, dense, monkeypatch):
    # No interpolation point (only the static response C_f is kept): the residual check
    # hands the solution to the uncompressed structured path.
    monkeypatch.setattr(modes_arrowhead.compress, '__defaults__',
                        (modes_arrowhead.FAR_FACTOR, 0))
    res = solve_modes(station, count=60, method='sparse')
    assert res.details['uncompressed'] == 'residual'
    assert res.details['solved_dof'] == res.details['reduced_dof']
    np.testing.assert_allclose(res.frequencies_hz, dense.frequencies_hz, rtol=1e-9)


def test_sturm_count_by_the_schur_complement_equals_the_full_factorisation(station, dense):
    system = assemble(station)
    lam = (2 * np.pi * dense.frequencies_hz) ** 2
    for point in (0.5 * lam[0], 0.5 * (lam[9] + lam[10]), 0.5 * (lam[40] + lam[41]),
                  3.0 * lam[-1]):
        lu = modes_lanczos.factorise(system.stiffness_absolute - point * system.mass_absolute)
        assert np.array_equal(lu.perm_r, lu.perm_c)
        full = int(np.count_nonzero(lu.U.diagonal() < 0.0))
        assert count_below(system, point) == full
    assert count_below(system, 0.5 * (lam[9] + lam[10])) == 6 + 10
