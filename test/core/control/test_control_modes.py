"""
Closed-loop modes against an independent full-order closed loop and closed forms.

The reference (test/control_reference.py) assembles the physical M and K in absolute
coordinates (test/fe_reference.py, written from the textbook), builds its own modal
damping, the sensor and actuator maps and the control law, and solves the first-order
eigenproblem of the full model. discus_ros solves the same loop in its modal coordinates
(all modes retained): the eigenvalues agree to rounding. Tolerances: relative 1e-8 on
every eigenvalue, where the measured differences are below 1e-10 (the conditioning of the
two dense eigen-solutions); the free translations of the reference, a double zero
eigenvalue, come out of its solver near 1e-6 (the square root of rounding for a Jordan
block) and are counted apart below 1e-4 rad/s, far below the lowest controlled mode
(0.03 rad/s).
"""

import copy
import os

from control_reference import ClosedLoopReference, CONTROL_STATION as STATION
from discus_ros import cli
from discus_ros.core.control import closed_loop_modes
from discus_ros.core.model import model_from_dict
from discus_ros.core.response import ResponseModel
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
import yaml

ZETA = 0.01
TWO_PI = 2.0 * np.pi
#: Relative tolerance on each eigenvalue (measured: below 1e-10).
RTOL = 1e-8
#: Below this (rad/s) a reference eigenvalue is one of the free translations.
ZERO = 1e-4

#: A round inertia for the gains (kg m^2): the station's is 17,000 - 30,000 about its axes.
INERTIA = 20000.0


def pd_gains(bandwidth_hz, zeta=0.7, inertia=INERTIA):
    """Return kp, kd (3 each) of a rigid-body loop at ``bandwidth_hz`` and ``zeta``."""
    w = TWO_PI * bandwidth_hz
    return [inertia * w * w] * 3, [2.0 * zeta * w * inertia] * 3


def with_loops(loops, base=STATION):
    data = copy.deepcopy(base)
    data['control'] = loops
    return data


def discus_modes(data):
    rm = ResponseModel(model_from_dict(data), damping_ratio=ZETA, component_damping=False)
    return closed_loop_modes(rm)


def both_halves(modes):
    """Return every eigenvalue of the listed modes: each pair's conjugate added."""
    lam = np.array([m.eigenvalue for m in modes])
    return np.concatenate([lam, np.conj(lam[lam.imag > 0.0])])


def assert_same_spectrum(got, ref):
    """Match the eigenvalues one to one; each within RTOL of its magnitude."""
    assert len(got) == len(ref)
    cost = np.abs(got[:, None] - ref[None, :]) / np.abs(ref)[None, :]
    rows, cols = linear_sum_assignment(cost)
    worst = cost[rows, cols].max()
    assert worst < RTOL, worst


def reference_spectrum(ref, a):
    lam, zero = ref.eigenvalues(a, ZERO)
    assert len(zero) == 6            # the free translations (double zero each)
    return lam


@pytest.mark.parametrize('sensor, actuator, bandwidth, ki', [
    ('Core', 'Core', 0.05, 0.0),            # collocated on the primary
    ('Core', 'Core', 0.05, 0.02),           # with integral action
    ('Lab', 'dock', 0.05, 0.0),             # non-collocated, rotated frames, a load point
    ('Arm', 'Core', 0.05, 0.0),             # sensor on a soft, turned module: unstable
    ('Wing/tip', 'Core', 0.1, 0.0),         # sensor on the flexible wing: unstable
], ids=['collocated', 'collocated-pid', 'lab-dock', 'arm-core', 'wing-tip'])
def test_attitude_law_matches_full_order_closed_loop(sensor, actuator, bandwidth, ki):
    kp, kd = pd_gains(bandwidth)
    ki3 = [ki * kp[0]] * 3
    data = with_loops([{'name': 'att', 'sensor': sensor, 'actuator': actuator, 'kp': kp,
                        'kd': kd, 'ki': ki3}])
    res = discus_modes(data)
    ref = ClosedLoopReference(data, ZETA)
    lam = reference_spectrum(ref, ref.attitude_loop(sensor, actuator, kp, kd, ki3))
    assert res.rigid_body_modes == 3
    assert_same_spectrum(both_halves(res.modes), lam)
    # The verdict is the reference's: a real part beyond rounding is growth.
    assert res.stable == bool(lam.real.max() < 1e-9)
    assert len(res.unstable) == int(np.sum(lam.real > 1e-9) - np.sum(
        (lam.real > 1e-9) & (lam.imag < -1e-9)))


def test_unstable_cases_are_found_and_named():
    # A sensor on the wing tip sees the wing's bending rotation, out of phase with the
    # body's above the wing's first frequency: the loop feeds it energy.
    kp, kd = pd_gains(0.1)
    res = discus_modes(with_loops([{'name': 'att', 'sensor': 'Wing/tip', 'actuator': 'Core',
                                    'kp': kp, 'kd': kd}]))
    assert not res.stable
    bending = [m for m in res.unstable if m.open_loop_mode == 1]
    assert len(bending) == 1 and bending[0].description == 'Wing Bending'
    assert bending[0].frequency_hz > 0.5            # stiffened by the loop, and growing
    assert 'UNSTABLE' in res.verdict()
    # The same loop collocated at the body is stable at any gain (a passive loop).
    for bandwidth in (0.05, 0.3, 1.0, 3.0):
        kp, kd = pd_gains(bandwidth)
        assert discus_modes(with_loops([{'name': 'att', 'sensor': 'Core', 'actuator': 'Core',
                                         'kp': kp, 'kd': kd}])).stable


@pytest.mark.parametrize('pole, stable', [(0.5, True), (10.0, False)], ids=['slow', 'fast'])
def test_linear_controller_matches(tmp_path, pole, stable):
    # A lagged rate loop from the wing tip's rate to Core's torque about x, as a linear
    # controller file: x' = p (w - x), tau = g x. The wing frame is turned 90 deg about z,
    # so its y axis is Core's -x: w = wy of the tip is -wx of the body, plus the wing's own
    # rotation. A slow lag rolls the wing's bending off; a fast one lets the loop feed it.
    gain = 4.0e3
    np.savez(tmp_path / 'lag.npz', A=[[-pole]], B=[[pole]], C=[[gain]], D=[[0.0]])
    data = with_loops([{'name': 'lag', 'controller': 'lag.npz',
                        'inputs': ['velocity:Wing/tip.wy'], 'outputs': ['Core.mx']}])
    path = tmp_path / 'station.yaml'
    path.write_text(yaml.safe_dump(data))
    from discus_ros.core.model import load_model
    rm = ResponseModel(load_model(path), damping_ratio=ZETA, component_damping=False)
    res = closed_loop_modes(rm)
    ref = ClosedLoopReference(data, ZETA)
    a = ref.rate_filter_loop('Wing/tip', 1, 'Core', 0, gain, pole)
    lam, zero = ref.eigenvalues(a, ZERO)
    # Rate feedback about x only: the rotations about y and z stay free too, and the
    # attitude about x is held by nothing (a zero eigenvalue: rate, not attitude, is fed
    # back); the reference has those 11 zeros (5 free directions twice, and that one).
    assert res.rigid_body_modes == 5
    got = both_halves(res.modes)
    small = [m for m in res.modes if abs(m.eigenvalue) < ZERO]
    assert len(small) == 1 and len(zero) == 11
    assert small[0].description == 'Rigid-body rotation about x'
    assert_same_spectrum(got[np.abs(got) >= ZERO], lam)
    assert res.stable == stable == bool(lam.real.max() < 1e-9)
    assert small[0] in res.marginal
    if not stable:
        assert [m.open_loop_mode for m in res.unstable] == [1]


def test_rigid_body_pd_closed_form():
    # One rigid body with its centre of mass at the frame origin and principal axes along
    # the frame: each axis is I theta'' + kd theta' + kp theta = 0, so
    # omega_n = sqrt(kp / I), zeta = kd / (2 sqrt(kp I)); with ki, the roots of
    # I s^3 + kd s^2 + kp s + ki.
    inertia = np.array([1200.0, 2500.0, 3100.0])
    kp = np.array([300.0, 900.0, 4000.0])
    kd = np.array([500.0, 700.0, 2000.0])
    body = {'name': 'rigid body', 'modules': [
        {'name': 'B', 'mass': 500.0, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': inertia.tolist() + [0.0, 0.0, 0.0]}]}
    res = discus_modes(with_loops([{'name': 'pd', 'sensor': 'B', 'actuator': 'B',
                                    'kp': kp.tolist(), 'kd': kd.tolist()}], body))
    assert res.rigid_body_modes == 3 and res.stable
    omega_n = np.sqrt(kp / inertia)
    zeta = kd / (2.0 * np.sqrt(kp * inertia))
    assert np.all(zeta < 1.0)
    got = sorted((m.frequency_hz, m.damping_ratio, m.description) for m in res.modes)
    want = sorted(zip(omega_n / TWO_PI, zeta, ('x', 'y', 'z')))
    for (f, z, desc), (f0, z0, axis) in zip(got, want):
        assert f == pytest.approx(f0, rel=1e-12)
        assert z == pytest.approx(z0, rel=1e-12)
        assert desc == f'Rigid-body rotation about {axis}'
    ki = np.array([20.0, 50.0, 100.0])
    res = discus_modes(with_loops([{'name': 'pid', 'sensor': 'B', 'actuator': 'B',
                                    'kp': kp.tolist(), 'kd': kd.tolist(),
                                    'ki': ki.tolist()}], body))
    roots = np.concatenate([np.roots([inertia[i], kd[i], kp[i], ki[i]]) for i in range(3)])
    assert_same_spectrum(both_halves(res.modes), roots)


def test_closed_loop_cli_table_and_json(tmp_path, capsys):
    kp, kd = pd_gains(0.1)
    path = tmp_path / 'station.yaml'
    path.write_text(yaml.safe_dump(with_loops([{'name': 'att', 'sensor': 'Wing/tip',
                                                'actuator': 'Core', 'kp': kp, 'kd': kd}])))
    assert cli.main(['modes', os.fspath(path), '--closed-loop']) == 0
    text = capsys.readouterr().out
    assert 'closed loop (att); 3 free rigid-body modes' in text
    assert 'UNSTABLE' in text.splitlines()[-1]
    assert cli.main(['modes', os.fspath(path), '--closed-loop', '--json']) == 0
    import json
    doc = json.loads(capsys.readouterr().out)
    closed = doc['closed_loop']
    assert closed['stable'] is False and closed['rigid_body_modes'] == 3
    freqs = [m['frequency_hz'] for m in closed['modes']]
    assert freqs == sorted(freqs)
    for m in closed['modes']:
        re, im = m['eigenvalue']
        assert im >= 0.0
        assert m['frequency_hz'] == pytest.approx(np.hypot(re, im) / TWO_PI, rel=1e-12)
        assert m['damping_ratio'] == pytest.approx(-re / np.hypot(re, im), rel=1e-12)
    # No loop in the model: one line, exit status 2.
    plain = tmp_path / 'plain.yaml'
    plain.write_text(yaml.safe_dump(STATION))
    assert cli.main(['modes', os.fspath(plain), '--closed-loop']) == 2
    assert 'no control loops' in capsys.readouterr().err
