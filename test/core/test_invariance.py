"""
Properties every free station must have, whatever its description.

* exactly 6 zero-frequency modes for a free station, one more per mechanism
  DOF of an interface (a pin), counted against the null space of the
  independently assembled stiffness (:class:`fe_reference.AbsoluteStation`);
* frequencies invariant under renaming, reordering the file, and rotating and
  translating the whole model (a change of the primary's frame);
* the dense and the sparse eigen-solvers agree, repeated frequencies included.
"""

import copy

from discus_ros.core.inputs import config_file, default_model_path
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import solve_modes
from fe_reference import (AbsoluteStation, inertia_components, inertia_matrix, matrix_rpy,
                          random_station, rpy_matrix)
import numpy as np
import pytest


def null_dimension(stiffness, rtol=1e-9):
    """Return the dimension of the null space of a symmetric PSD matrix."""
    w = np.linalg.eigvalsh(stiffness)
    return int(np.sum(w < rtol * w[-1]))


# ----------------------------------------------------------------------------- zero modes

TREES = [(seed, 2 + seed % 7, seed % 4) for seed in range(12)]


@pytest.mark.parametrize('seed,n_modules,n_appendages', TREES)
def test_exactly_six_zero_modes_for_any_free_station(seed, n_modules, n_appendages):
    data = random_station(seed, n_modules, n_appendages)
    ref = AbsoluteStation(data)
    assert null_dimension(ref.stiffness) == 6
    res = solve_modes(model_from_dict(data))
    assert res.rigid_body_modes == 6
    assert res.count == ref.mass.shape[0] - 6
    np.testing.assert_allclose(res.frequencies_hz, ref.frequencies_hz(6), rtol=1e-8)
    m, k = res.system.mass.toarray(), res.system.stiffness.toarray()
    r = res.rigid_body_shapes
    np.testing.assert_allclose(r.T @ m @ r, np.eye(6), atol=1e-9)
    assert np.max(np.abs(k @ r)) <= 1e-9 * np.abs(k).max()


def with_mechanisms(data, axes, seed=0):
    """Remove the stiffness along unit 6-vectors ``axes`` (one per module index)."""
    data = copy.deepcopy(data)
    for index, e in axes.items():
        itf = data['modules'][index]['interface']
        k = np.asarray(itf['stiffness'], dtype=float)
        k = np.diag(k) if k.ndim == 1 else k
        e = np.asarray(e, dtype=float)
        e = e / np.linalg.norm(e)
        p = np.eye(6) - np.outer(e, e)
        itf['stiffness'] = (p @ k @ p).tolist()
    return data


@pytest.mark.parametrize('axes,expected', [
    ({1: [0, 0, 0, 0, 0, 1]}, 7),                      # pin about the child's z axis
    ({2: [0, 0, 0, 0.3, -0.5, 0.8]}, 7),               # pin about a general axis
    ({1: [0, 0, 0, 1, 0, 0], 3: [0, 0, 0, 0, 1, 0]}, 8),   # two pins
    ({2: [0.2, 0.1, 0, 0.9, 0, 0]}, 7),                # a screw (translation + rotation)
    ({3: [1, 0, 0, 0, 0, 0]}, 7),                      # a slider
], ids=['pin_z', 'pin_general', 'two_pins', 'screw', 'slider'])
def test_mechanisms_add_zero_modes(axes, expected):
    data = with_mechanisms(random_station(21, 5, 2), axes)
    ref = AbsoluteStation(data)
    assert null_dimension(ref.stiffness) == expected
    for method in ('dense', 'sparse'):
        res = solve_modes(model_from_dict(data), method=method, count=12)
        assert res.rigid_body_modes == expected
        np.testing.assert_allclose(res.frequencies_hz, ref.frequencies_hz(expected)[:12],
                                   rtol=1e-8)
        k = res.system.stiffness.toarray()
        assert np.max(np.abs(k @ res.rigid_body_shapes)) <= 1e-9 * np.abs(k).max()


def test_diagonal_pin_interface():
    data = random_station(22, 3, 1)
    data['modules'][1]['interface']['stiffness'] = [1e6, 2e6, 3e6, 4e5, 5e5, 0.0]
    res = solve_modes(model_from_dict(data))
    assert res.rigid_body_modes == 7
    np.testing.assert_allclose(res.frequencies_hz, AbsoluteStation(data).frequencies_hz(7),
                               rtol=1e-8)


# ----------------------------------------------------------------------------- invariance

def example_data():
    """Return the packaged example station as a dict."""
    return load_model(default_model_path()).raw_copy()


def models():
    """Return the models the invariance tests run on."""
    return {'example': example_data(), 'random': random_station(31, 6, 4)}


def rename_all(data, prefix='Zz'):
    """Return a copy with every component renamed (parents follow)."""
    data = copy.deepcopy(data)
    new = {}
    comps = (data['modules'] + data.get('appendages', []) + data.get('load_points', [])
             + data.get('vehicles', []))
    for comp in comps:
        new[comp['name']] = prefix + comp['name'][::-1]
    for comp in comps:
        comp['name'] = new[comp['name']]
        if comp.get('parent') is not None:
            comp['parent'] = new[comp['parent']]
    data['name'] = 'renamed'
    return data, new


def reordered(data, seed):
    """Return ``data`` with modules and appendages in a random file order."""
    data = copy.deepcopy(data)
    rng = np.random.default_rng(seed)
    for key in ('modules', 'appendages'):
        items = data.get(key) or []
        data[key] = [items[i] for i in rng.permutation(len(items))]
    return data


def moved(data, rot, shift):
    """
    Return ``data`` described in another primary frame (x' = rot x + shift).

    The primary's centre of mass and inertia and the poses of everything
    mounted on the primary change; everything else is in its own frame.
    """
    data = copy.deepcopy(data)
    prim = next(m for m in data['modules'] if m.get('parent') is None)
    mass = prim['mass']
    c = np.asarray(prim['center_of_mass'], dtype=float)
    i_c = inertia_matrix(prim['inertia']) - mass * (c @ c * np.eye(3) - np.outer(c, c))
    c2 = rot @ c + shift
    i_o2 = rot @ i_c @ rot.T + mass * (c2 @ c2 * np.eye(3) - np.outer(c2, c2))
    prim['center_of_mass'] = c2.tolist()
    prim['inertia'] = inertia_components(i_o2)

    def move_pose(pose):
        pose['position'] = (rot @ np.asarray(pose['position']) + shift).tolist()
        pose['rpy'] = matrix_rpy(rot @ rpy_matrix(pose.get('rpy', [0.0, 0.0, 0.0])))

    for m in data['modules']:
        if m.get('parent') == prim['name']:
            move_pose(m['interface'])
    for a in data.get('appendages') or []:
        if a['parent'] == prim['name']:
            move_pose(a['mount'])
    for p in data.get('load_points') or []:
        if p['parent'] == prim['name']:
            move_pose(p)
    return data


def elastic_frequencies(data):
    """Compute the elastic frequencies (Hz) of a model dict."""
    return solve_modes(model_from_dict(data)).frequencies_hz


def test_rpy_helpers_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(20):
        rpy = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        np.testing.assert_allclose(matrix_rpy(rpy_matrix(rpy)), rpy, atol=1e-12)
    from discus_ros.core.frames import rpy_to_matrix
    np.testing.assert_allclose(rpy_to_matrix([0.3, -0.2, 1.1]), rpy_matrix([0.3, -0.2, 1.1]),
                               atol=1e-15)


@pytest.mark.parametrize('name', ['example', 'random'])
def test_renaming(name):
    data = models()[name]
    other, new = rename_all(data)
    np.testing.assert_allclose(elastic_frequencies(other), elastic_frequencies(data), rtol=1e-10)


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('name', ['example', 'random'])
def test_reordering(name, seed):
    data = models()[name]
    other = reordered(data, seed)
    np.testing.assert_allclose(elastic_frequencies(other), elastic_frequencies(data), rtol=1e-9)


def test_energy_fractions_follow_the_components():
    # Renamed and reordered, each (well separated) mode keeps its energy split per component.
    data = random_station(32, 5, 3)
    other, new = rename_all(reordered(data, 4))
    a = solve_modes(model_from_dict(data))
    b = solve_modes(model_from_dict(other))
    f = a.frequencies_hz
    gap = np.minimum(np.r_[np.inf, np.diff(f)], np.r_[np.diff(f), np.inf]) / f
    da, db = a.descriptions(), b.descriptions()
    checked = 0
    for k in np.flatnonzero(gap > 1e-4):
        for comp, frac in da[k].kinetic_energy.items():
            assert db[k].kinetic_energy[new[comp]] == pytest.approx(frac, abs=1e-7)
        for comp, frac in da[k].strain_energy.items():
            assert db[k].strain_energy[new[comp]] == pytest.approx(frac, abs=1e-7)
        checked += 1
    assert checked > 10


@pytest.mark.parametrize('rpy,shift', [
    ([0.0, 0.0, np.pi / 2], [0.0, 0.0, 0.0]),
    ([0.7, -1.1, 2.4], [3.0, -2.0, 5.0]),
    ([0.0, 0.0, 0.0], [10.0, 20.0, -30.0]),
], ids=['yaw90', 'general', 'translation'])
@pytest.mark.parametrize('name', ['example', 'random'])
def test_rotating_and_translating_the_whole_model(name, rpy, shift):
    data = models()[name]
    other = moved(data, rpy_matrix(rpy), np.asarray(shift, dtype=float))
    np.testing.assert_allclose(elastic_frequencies(other), elastic_frequencies(data), rtol=1e-9)


def test_moving_only_a_child_changes_the_frequencies():
    # The invariance tests can fail: rotating one mount alone is a different station.
    data = models()['random']
    other = copy.deepcopy(data)
    other['appendages'][0]['mount']['rpy'][0] += 0.3
    assert np.max(np.abs(elastic_frequencies(other) / elastic_frequencies(data) - 1)) > 1e-4


# ----------------------------------------------------------------------------- solvers

@pytest.mark.parametrize('seed,n_modules,n_appendages,n_modes,copies', [
    (3, 20, 10, 30, 3),       # 1020 DOF, ten triplets of identical appendages
    (5, 30, 2, 40, 12),       # 1140 DOF, twelve identical appendages on one mount
])
def test_dense_and_sparse_agree_with_repeated_frequencies(seed, n_modules, n_appendages,
                                                          n_modes, copies):
    # `copies` identical appendages on one mount: for each of their cantilever modes the
    # copies - 1 antisymmetric combinations leave the parent still, so the cantilever
    # frequency is a system frequency of multiplicity copies - 1 exactly.
    data = random_station(seed, n_modules, n_appendages, n_modes=n_modes, copies=copies)
    station = model_from_dict(data)
    assert 990 <= station.dof <= 1200
    dense = solve_modes(station, count=100, method='dense')
    sparse = solve_modes(station, count=100, method='sparse')
    auto = solve_modes(station, count=100)
    assert auto.method == 'sparse'
    assert dense.count == sparse.count == 100
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-8)
    np.testing.assert_allclose(auto.frequencies_hz, dense.frequencies_hz, rtol=1e-8)
    # The multiplicities are really there and found by both.
    cantilever = set()
    for app in data['appendages']:
        cantilever.update(app['modes']['frequencies_hz'])
    top = dense.frequencies_hz[-1]
    expected = sum(copies - 1 for f in cantilever if f < top * (1 - 1e-6))
    for res in (dense, sparse):
        f = res.frequencies_hz
        found = sum(np.sum(np.abs(f - fc) <= 1e-9 * fc) for fc in cantilever if fc < top)
        assert found >= expected
    # Sparse shapes are mass-orthonormal (no repeated vector inside a multiplet).
    m, k = sparse.system.mass.toarray(), sparse.system.stiffness.toarray()
    phi = sparse.shapes
    w2 = (2 * np.pi * sparse.frequencies_hz) ** 2
    np.testing.assert_allclose(phi.T @ m @ phi, np.eye(100), atol=1e-9)
    np.testing.assert_allclose(phi.T @ k @ phi, np.diag(w2), atol=1e-8 * w2.max())


def test_dense_and_sparse_agree_with_a_frequency_cut_off():
    data = random_station(8, 12, 6, n_modes=20, copies=4)
    station = model_from_dict(data)
    cut = 1.5
    dense = solve_modes(station, max_frequency_hz=cut, method='dense')
    sparse = solve_modes(station, max_frequency_hz=cut, method='sparse')
    assert dense.count > 100
    assert dense.frequencies_hz[-1] <= cut
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-8)


def test_sparse_finds_a_huge_multiplicity():
    # Forty identical one-mode appendages on one mount (multiplicity 39) among 30-mode
    # appendages: a single-vector Lanczos alone would find few copies of the eigenvalue.
    data = random_station(9, 8, 1, n_modes=1, copies=40)
    fc = 0.3
    for app in data['appendages']:
        app['modes'] = dict(app['modes'], frequencies_hz=[fc])
    filler = random_station(10, 8, 25, n_modes=30)
    data['appendages'] += filler['appendages']
    station = model_from_dict(data)
    dense = solve_modes(station, count=90, method='dense')
    sparse = solve_modes(station, count=90, method='sparse')
    assert np.sum(np.abs(dense.frequencies_hz - fc) < 1e-9 * fc) == 39
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-8)


def test_sparse_returns_every_mode_of_a_small_model():
    # Asking the sparse path for all elastic modes must return all of them, as dense does.
    station = load_model(config_file('example_station.yaml'))
    dense = solve_modes(station, method='dense')
    for count in (None, dense.count, dense.count + 5):
        sparse = solve_modes(station, count=count, method='sparse')
        assert sparse.count == dense.count == 18, count
        np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-8)
