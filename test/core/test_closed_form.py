"""
Closed-form checks of the modal synthesis: two bodies on a spring, appendages.

Each expected value is a textbook closed form written in the test's comment
(or a published number from ../shared/benchmarks.md), never captured output.
"""

from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import solve_modes
import numpy as np
import pytest

TWO_PI = 2.0 * np.pi


def two_body(m1, i1, m2, i2, k6, child_com=(0.0, 0.0, 0.0)):
    """
    Return a model dict: primary (m1, I1) + spring k6 + child (m2, I2).

    Both centres of mass sit at the interface point (the child frame origin,
    at x = 1 m in the primary frame), so the six relative motions decouple.
    ``i1``, ``i2`` are principal moments about the centres of mass.
    """
    return {
        'name': 'two body',
        'modules': [
            {'name': 'A', 'mass': m1, 'center_of_mass': [1.0, 0.0, 0.0],
             # inertia about the primary frame origin: parallel axis for a com at x = 1
             'inertia': [i1[0], i1[1] + m1, i1[2] + m1, 0.0, 0.0, 0.0]},
            {'name': 'B', 'parent': 'A', 'mass': m2, 'center_of_mass': list(child_com),
             'inertia': list(i2) + [0.0, 0.0, 0.0],
             'interface': {'position': [1.0, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.0],
                           'stiffness': list(k6)}},
        ],
    }


def omega2(result):
    """Return the elastic eigenvalues omega^2 (rad^2/s^2) of a ModalResult."""
    return (TWO_PI * result.frequencies_hz) ** 2


def test_mass_spring_mass_translation_and_rotation():
    # omega^2 = k (1/m1 + 1/m2) per translation, k_r (1/I1 + 1/I2) per rotation,
    # inertias about the common point (the centres of mass coincide with it).
    m1, m2 = 1200.0, 300.0
    i1 = (500.0, 800.0, 900.0)
    i2 = (40.0, 70.0, 90.0)
    k6 = (2.0e5, 3.1e5, 4.7e5, 1.3e5, 2.9e5, 3.7e5)
    res = solve_modes(model_from_dict(two_body(m1, i1, m2, i2, k6)))
    expected = [k6[d] * (1 / m1 + 1 / m2) for d in range(3)]
    expected += [k6[3 + d] * (1 / i1[d] + 1 / i2[d]) for d in range(3)]
    assert res.count == 6
    np.testing.assert_allclose(omega2(res), np.sort(expected), rtol=1e-10)


def test_six_zero_modes_are_rigid_and_mass_normalised():
    st = model_from_dict(two_body(1200.0, (500.0, 800.0, 900.0), 300.0,
                                  (40.0, 70.0, 90.0), (2e5, 3e5, 4e5, 1e5, 2e5, 3e5)))
    res = solve_modes(st)
    assert res.rigid_body_modes == 6
    m = res.system.mass.toarray()
    k = res.system.stiffness.toarray()
    r = res.rigid_body_shapes
    np.testing.assert_allclose(r.T @ m @ r, np.eye(6), atol=1e-10)
    assert np.max(np.abs(k @ r)) < 1e-9 * np.max(np.abs(k))
    # The rigid modes span all 6 motions of the station as one rigid body: the
    # relative coordinates (interface) are zero in each of them.
    assert np.max(np.abs(r[6:12])) < 1e-12
    assert np.linalg.matrix_rank(r[:6]) == 6


@pytest.mark.parametrize('ratio', [1e3, 1e6, 1e9])
def test_cantilever_limit_heavy_primary(ratio):
    # m_primary -> infinity: omega^2 -> k / m_child (cantilevered spring-mass).
    m_child = 250.0
    i_child = (30.0, 45.0, 60.0)
    k6 = (1.0e5, 2.0e5, 3.0e5, 4.0e4, 5.0e4, 6.0e4)
    m_big = ratio * m_child
    i_big = tuple(ratio * v for v in (300.0, 310.0, 320.0))
    res = solve_modes(model_from_dict(two_body(m_big, i_big, m_child, i_child, k6)))
    cantilever = [k6[d] / m_child for d in range(3)] + [k6[3 + d] / i_child[d] for d in range(3)]
    exact = [k6[d] * (1 / m_big + 1 / m_child) for d in range(3)]
    exact += [k6[3 + d] * (1 / i_big[d] + 1 / i_child[d]) for d in range(3)]
    np.testing.assert_allclose(omega2(res), np.sort(exact), rtol=1e-9)
    np.testing.assert_allclose(omega2(res), np.sort(cantilever), rtol=2.0 / ratio)


def test_offset_child_couples_translation_and_rotation():
    # Child com offset from the interface by c along y, translation-only spring k along x
    # and torsional springs very stiff: the planar x/rz motion of a body on a point spring
    # with a heavy primary. Rigid constraint on rotations gives omega^2 = k / m2 (the
    # child's rotation follows the primary). Check against the 2-DOF closed form instead:
    # the child can translate (x) and rotate (rz) about its interface; spring on x only.
    # With rotations free (k_rz = 0 is a mechanism, so use a weak spring eps) the x spring
    # acts at the interface point, the effective mass there is m2 I_c / (I_c + m2 c^2).
    m1, m2, c = 1e12, 100.0, 0.5
    i_c = 20.0           # about the child's centre of mass (all axes)
    k, eps = 4.0e4, 1e-6
    io_z = i_c + m2 * c * c
    st = model_from_dict({
        'name': 'offset',
        'modules': [
            {'name': 'A', 'mass': m1, 'center_of_mass': [0.0, 0.0, 0.0],
             'inertia': [m1, m1, m1, 0.0, 0.0, 0.0]},
            {'name': 'B', 'parent': 'A', 'mass': m2, 'center_of_mass': [0.0, c, 0.0],
             'inertia': [i_c + m2 * c * c, i_c, i_c + m2 * c * c, 0.0, 0.0, 0.0],
             'interface': {'position': [0.0, 0.0, 0.0],
                           'stiffness': [k, 1e9, 1e9, 1e9, 1e9, eps]}},
        ]})
    res = solve_modes(st)
    m_eff = m2 * i_c / io_z
    assert np.min(np.abs(omega2(res) - k / m_eff)) < 1e-6 * k / m_eff


def single_appendage(m_primary, participation, freq_hz, mass=50.0, com=(2.0, 0.0, 0.0),
                     inertia=(5.0, 300.0, 300.0, 0.0, 0.0, 0.0), modal_mass=1.0,
                     mount_rpy=(0.0, 0.0, 0.0)):
    """Return a model dict: a primary cube with one appendage of one or more modes."""
    side = 2.0
    i0 = m_primary * side ** 2 / 6.0
    return {
        'name': 'one appendage',
        'modules': [{'name': 'Hub', 'mass': m_primary, 'center_of_mass': [0.0, 0.0, 0.0],
                     'inertia': [i0, i0, i0, 0.0, 0.0, 0.0]}],
        'appendages': [{
            'name': 'Wing', 'parent': 'Hub',
            'mount': {'position': [1.0, 0.0, 0.0], 'rpy': list(mount_rpy)},
            'mass': mass, 'center_of_mass': list(com), 'inertia': list(inertia),
            'modes': {'frequencies_hz': list(np.atleast_1d(freq_hz)),
                      'modal_masses': list(np.atleast_1d(modal_mass) *
                                           np.ones(len(np.atleast_1d(freq_hz)))),
                      'participation': np.atleast_2d(participation).tolist()}}],
    }


def test_single_mode_appendage_on_heavy_primary_is_its_cantilever_frequency():
    part = [0.0, 0.0, 4.0, 0.0, -9.0, 0.0]
    # The primary's finite mass raises the frequency by a relative 1.35e-13 (measured; it
    # falls as 1 / m_primary from 1e12 to 1e16 kg, so it is that and not rounding).
    res = solve_modes(model_from_dict(single_appendage(1e15, part, 0.73)))
    assert res.count == 1
    np.testing.assert_allclose(res.frequencies_hz, [0.73], rtol=1e-9)


@pytest.mark.parametrize('mount_rpy', [(0.0, 0.0, 0.0), (0.3, -0.7, 1.9)])
def test_single_mode_appendage_on_free_primary(mount_rpy):
    # Free-free frequency of one cantilever mode (modal mass mu, stiffness mu w_c^2) on a
    # free rigid base: eliminate the rigid motion v (M_tot v'' + L^T a'' = 0) to get
    # (mu - L M_tot^-1 L^T) a'' + mu w_c^2 a = 0, so w^2 = w_c^2 / (1 - L M_tot^-1 L^T / mu),
    # with L and M_tot (whole station, rigid) about the mount in the appendage axes.
    m_hub, mass, mu = 400.0, 50.0, 2.5
    com = np.array([2.0, 0.1, -0.2])
    inertia = (25.0, 310.0, 300.0, 0.5, -1.0, 0.2)
    part = np.array([0.3, -1.2, 5.0, 0.8, -11.0, 2.0])
    res = solve_modes(model_from_dict(single_appendage(
        m_hub, part, 0.73, mass=mass, com=com, inertia=inertia, modal_mass=mu,
        mount_rpy=mount_rpy)))
    from fe_reference import (block_rotation, body_mass_matrix, inertia_matrix,
                              point_rigid_map, rpy_matrix)
    rot = rpy_matrix(mount_rpy)
    i0 = m_hub * 4.0 / 6.0
    hub_at_origin = body_mass_matrix(m_hub, [0, 0, 0], i0 * np.eye(3))
    # Hub motion at its origin from the mount motion (mount at x = 1 in hub axes).
    to_hub = point_rigid_map([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]) @ block_rotation(rot)
    m_tot = to_hub.T @ hub_at_origin @ to_hub + body_mass_matrix(mass, com,
                                                                 inertia_matrix(inertia))
    w_c2 = (TWO_PI * 0.73) ** 2
    expected = w_c2 / (1.0 - part @ np.linalg.solve(m_tot, part) / mu)
    np.testing.assert_allclose(omega2(res), [expected], rtol=1e-10)


def test_nasa42_two_mode_body():
    # 42's InOut/Flex_Simple.txt: two modes of unit modal mass with stiffness 39.478 and
    # 3947.8 (1 Hz and 10 Hz), 0.1 % damping; on a very heavy body they stay at 1 and 10 Hz.
    stiff = np.array([39.478, 3947.8])
    freqs = np.sqrt(stiff) / TWO_PI
    part = [[0.0, 0.0, 0.2, 0.0, -0.3, 0.0], [0.0, 0.1, 0.0, 0.0, 0.0, 0.05]]
    data = single_appendage(1e12, part, freqs)
    data['appendages'][0]['modes']['damping_ratios'] = [0.001, 0.001]
    res = solve_modes(model_from_dict(data))
    assert res.rigid_body_modes == 6
    np.testing.assert_allclose(res.frequencies_hz, [1.0, 10.0], rtol=1e-4)
    # The modal stiffness K_55 = diag(mu omega^2) is what the file gave.
    k = res.system.stiffness.toarray()
    np.testing.assert_allclose(np.diag(k)[6:], stiff, rtol=1e-12)


@pytest.mark.parametrize('arm', [0.5, 3.0])
def test_mode_carrying_all_the_mass_is_accepted(arm):
    # A small sphere (mass m, radius r) at x = l on a massless cantilever, one mode in z
    # with phi = 1 / sqrt(m): L = [0, 0, sqrt(m), 0, -l sqrt(m), 0] exactly uses up the
    # mass (the residual mass is singular, not indefinite), so the model is valid; on a
    # very heavy primary the system frequency is the cantilever one.
    m, r = 40.0, 0.1
    i_s = 0.4 * m * r * r
    root = np.sqrt(m)
    # (The primary's finite mass raises it by 5e-13 at most, as 1 / m_primary: 1e15 kg.)
    data = single_appendage(1e15, [0.0, 0.0, root, 0.0, -arm * root, 0.0], 1.7, mass=m,
                            com=(arm, 0.0, 0.0),
                            inertia=(i_s, i_s + m * arm * arm, i_s + m * arm * arm, 0, 0, 0))
    res = solve_modes(model_from_dict(data))
    np.testing.assert_allclose(res.frequencies_hz, [1.7], rtol=1e-9)


def test_two_body_mode_descriptions_and_energy_split():
    # The six decoupled two-body modes: the child's interface holds all the strain energy and
    # the kinetic energy splits as the inverse of the masses (inertias): the child's share
    # is m1 / (m1 + m2). Names follow the relative DOF (x is the longitudinal axis).
    m1, m2 = 1200.0, 300.0
    i1, i2 = (500.0, 800.0, 900.0), (40.0, 70.0, 90.0)
    k6 = (2.0e5, 3.1e5, 4.7e5, 1.3e5, 2.9e5, 3.7e5)
    data = two_body(m1, i1, m2, i2, k6)
    data['modules'][1]['longitudinal_axis'] = 'x'
    data['modules'][1]['group'] = 'Boom'
    res = solve_modes(model_from_dict(data))
    w2 = [k6[d] * (1 / m1 + 1 / m2) for d in range(3)]
    w2 += [k6[3 + d] * (1 / i1[d] + 1 / i2[d]) for d in range(3)]
    names = ['X-Translation', 'Y-Translation', 'Z-Translation', 'Twisting', 'Rotation',
             'Rotation']
    share = [m1 / (m1 + m2)] * 3 + [i1[d] / (i1[d] + i2[d]) for d in range(3)]
    order = np.argsort(w2)
    for desc, d in zip(res.descriptions(), order):
        assert desc.dominant == 'Boom'
        assert desc.description == f'Boom {names[d]}'
        assert desc.strain_energy['B'] == pytest.approx(1.0, abs=1e-12)
        assert desc.kinetic_energy['B'] == pytest.approx(share[d], rel=1e-9)
        assert desc.kinetic_energy['A'] == pytest.approx(1.0 - share[d], rel=1e-9)
