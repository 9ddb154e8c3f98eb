r"""
The response with the loops closed against a direct integration of the full closed loop.

The reference (test/control_reference.py) integrates the full-order
:math:`M\ddot q + C\dot q + Kq = f + B\tau` with the attitude law, in absolute
coordinates (test/fe_reference.py), with scipy's DOP853 at rtol 1e-11, over
piecewise-constant wrenches. discus_ros steps its closed loop exactly (zero-order hold of the
closed loop, all modes retained), in single steps of any length and in batch runs. The
physical outputs compared: the sensor module's inertial attitude (from the poses and the
primary's motion), an interface load, the controller's integral states and the loop's
torque. Tolerance: 1e-9 of each history's largest value, where the measured differences are
below 3e-12 (the integrator's rtol 1e-11 over a few hundred steps); across a docking 1e-8,
measured 1e-10 (the reference restarts its integration from a state mapped by hand).
"""

import copy
import json
import os

from control_reference import ClosedLoopReference, CONTROL_STATION
from discus_ros import cli
from discus_ros.core.control import ClosedLoopSimulator, simulator_for
from discus_ros.core.model import model_from_dict
from discus_ros.core.response import ResponseModel, ResponseSimulator
from discus_ros.core.scenario import run_scenario, scenario_from_dict
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
import yaml

ZETA = 0.01
RTOL = 1e-9
KP, KD, KI = [8.0e3, 1.2e4, 1.0e4], [2.5e4, 3.0e4, 2.0e4], [500.0, 0.0, 800.0]
LOOP = {'name': 'att', 'sensor': 'Lab', 'actuator': 'dock', 'kp': KP, 'kd': KD, 'ki': KI}
SEGMENTS = [
    (0.7, {'Core': [0.0, 0.0, 0.0, 300.0, -200.0, 100.0]}),
    (1.3, {'dock': [50.0, 0.0, -20.0, 0.0, 30.0, 0.0]}),
    (2.0, {}),
]


def station(loops=(LOOP,), base=CONTROL_STATION):
    data = copy.deepcopy(base)
    data['control'] = [dict(lp) for lp in loops]
    return data


def inertial_attitude(sim, frame):
    """Return a frame's inertial small rotation in its own axes, from discus's outputs."""
    model = sim.model
    _, rquat = sim.rigid_body()
    pos, quat = sim.pose_arrays()
    k = model.pose_names.index(frame)
    nominal = Rotation.from_quat(model.nominal_quaternions[k])
    relative = (nominal.inv() * Rotation.from_quat(quat[k])).as_rotvec()
    theta0 = Rotation.from_quat(rquat).as_rotvec()
    return nominal.as_matrix().T @ theta0 + relative


def reference_run(data, segments, sensor='Lab', actuator='dock', kp=KP, kd=KD, ki=KI):
    """Return per segment end: (attitude of the sensor, Lab load, integrals, torque)."""
    ref = ClosedLoopReference(data, ZETA)
    a = ref.attitude_loop(sensor, actuator, kp, kd, ki)
    b = ref.input_matrix(a)
    s, bt, kpm, kdm, kim, e = ref.attitude_law(sensor, actuator, kp, kd, ki)
    r_as = ref.torque_columns(actuator)[1].T @ ref.rotation_rows(sensor)[1]
    x = np.zeros(a.shape[0])
    out = []
    n = ref.n
    for duration, wrenches in segments:
        f = sum((ref.wrench_force(k, w) for k, w in wrenches.items()), np.zeros(n))
        x = ref.integrate(a, b, f, duration, x)
        q, qd, xi = x[:n], x[n:2 * n], x[2 * n:]
        torque = r_as @ -(kpm @ s @ q + kdm @ s @ qd + kim @ e @ xi)
        out.append((s @ q, ref.interface_load('Lab', q), xi, torque))
    return out


def discus_outputs(sim):
    loads = sim.interface_loads()
    torque = sim.loop_wrenches()
    return (inertial_attitude(sim, 'Lab'), loads['Lab'], sim.controller_state,
            np.array([torque[f'dock.{c}'] for c in ('mx', 'my', 'mz')]))


def assert_close(got, want):
    for g, w in zip(zip(*got), zip(*want)):
        g, w = np.array(g), np.array(w)
        scale = np.abs(w).max()
        assert np.abs(g - w).max() <= RTOL * scale, (np.abs(g - w).max() / scale)


def model_of(data, **options):
    return ResponseModel(model_from_dict(data), damping_ratio=ZETA, component_damping=False,
                         **options)


def test_exact_steps_and_runs_match_direct_integration():
    data = station()
    want = reference_run(data, SEGMENTS)
    rm = model_of(data)
    sim = simulator_for(rm)
    assert isinstance(sim, ClosedLoopSimulator) and sim.loop.n_controller == 2
    got = []
    sim.step(0.7, SEGMENTS[0][1])                     # one exact step of 0.7 s
    got.append(discus_outputs(sim))
    result = sim.run(0.01, 130, SEGMENTS[1][1], every=10)    # a batch run
    got.append(discus_outputs(sim))
    at_run_end = sim.interface_load_array().copy()
    for _ in range(4):
        sim.step(0.5)
    got.append(discus_outputs(sim))
    assert_close(got, want)
    assert sim.time == pytest.approx(4.0)
    # The run's last sample is the state it ends in; its peaks cover every step.
    np.testing.assert_allclose(result.interface_loads[-1], at_run_end, rtol=1e-12,
                               atol=1e-12 * np.abs(at_run_end).max())
    assert result.times[-1] == pytest.approx(2.0)
    assert np.all(result.load_peaks >= np.abs(result.interface_loads).max(axis=0) - 1e-9)
    # The same run stepped one step at a time gives the same state to rounding.
    again = simulator_for(rm)
    again.step(0.7, SEGMENTS[0][1])
    for _ in range(130):
        again.step(0.01, SEGMENTS[1][1])
    np.testing.assert_allclose(again.interface_load_array(), result.interface_loads[-1],
                               rtol=1e-9, atol=1e-9 * np.abs(result.interface_loads).max())


def test_sampled_controller_converges_to_the_exact_loop():
    # A digital controller at the step rate: the wrench held over each step from the state
    # at its start. Its error against the continuous loop is first order in the step (the
    # half-step delay), so halving the step halves it.
    data = station()
    rm = model_of(data)
    want = reference_run(data, SEGMENTS[:1])[0]
    errors = []
    for h in (0.02, 0.01, 0.005):
        sim = ClosedLoopSimulator(rm, sampled=True)
        steps = int(round(0.7 / h))
        sim.run(h, steps, SEGMENTS[0][1])
        got = discus_outputs(sim)
        errors.append(np.abs(got[0] - want[0]).max() / np.abs(want[0]).max())
        # Stepping one by one is the same as the batch run.
        one = ClosedLoopSimulator(rm, sampled=True)
        for _ in range(steps):
            one.step(h, SEGMENTS[0][1])
        np.testing.assert_allclose(inertial_attitude(one, 'Lab'), got[0], rtol=1e-9,
                                   atol=1e-12)
    assert errors[0] < 0.05
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(1.7 < r < 2.3 for r in ratios), ratios


def test_no_loop_is_the_plain_simulator():
    rm = model_of(station(loops=()))
    assert type(simulator_for(rm)) is ResponseSimulator
    # A loop on a vehicle that has not docked is open: the steps are the plain ones.
    data = station(loops=({'name': 'att', 'sensor': 'Visitor', 'actuator': 'Core',
                           'kp': KP, 'kd': KD},))
    data['vehicles'] = [VISITOR]
    rm = model_of(data)
    sim, plain = simulator_for(rm), ResponseSimulator(rm)
    assert sim.loop.is_open
    for s in (sim, plain):
        s.run(0.05, 20, {'Core': [10.0, 0, 0, 0, 50.0, 0]})
    np.testing.assert_array_equal(sim.interface_load_array(), plain.interface_load_array())


VISITOR = {'name': 'Visitor', 'parent': 'Lab', 'mass': 4000.0,
           'center_of_mass': [2.0, 0.0, 0.0], 'inertia': [3000.0, 30000.0, 30000.0, 0, 0, 0],
           'interface': {'position': [8.0, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.1],
                         'stiffness': [3e6, 2e6, 2e6, 5e6, 4e6, 4e6]}}


def test_loop_stays_closed_through_a_docking():
    # The attitude loop at the Core with integral action; a vehicle captures at the Lab's
    # end 1.5 s into the run at 0.05 m/s. The reference integrates the station's full
    # closed loop, then at the capture starts the docked station's from the same physical
    # state (the vehicle at its port, moving at the capture velocity in the interface
    # frame) and the same integrals.
    loop = {'name': 'att', 'sensor': 'Core', 'actuator': 'Core', 'kp': KP, 'kd': KD,
            'ki': KI}
    data = station(loops=(loop,))
    data['vehicles'] = [VISITOR]
    capture = np.array([-0.05, 0.01, 0.0, 0.0, 0.0, 0.002])
    scenario = scenario_from_dict({'events': [
        {'time': 0.0, 'wrench': {'frame': 'Core', 'value': [0, 0, 0, 200.0, 0, -100.0],
                                 'until': 1.0}},
        {'time': 1.5, 'dock': 'Visitor', 'velocity': capture.tolist()}]})
    st = model_from_dict(data)
    result = run_scenario(st, scenario, 3.0, 0.01, {'damping_ratio': ZETA,
                                                    'component_damping': False})
    sim = result.simulator
    assert isinstance(sim, ClosedLoopSimulator) and sim.model.station.modules[-1].name == \
        'Visitor'
    # Reference: before the docking.
    before = ClosedLoopReference(station(loops=()), ZETA)
    a1 = before.attitude_loop('Core', 'Core', KP, KD, KI)
    x = before.integrate(a1, before.input_matrix(a1),
                         before.wrench_force('Core', [0, 0, 0, 200.0, 0, -100.0]), 1.0,
                         np.zeros(a1.shape[0]))
    x = before.integrate(a1, before.input_matrix(a1), np.zeros(before.n), 0.5, x)
    # The docked station: the vehicle is the last module.
    docked = station(loops=())
    docked['modules'].append(copy.deepcopy(VISITOR))
    after = ClosedLoopReference(docked, ZETA)
    n1, n2 = before.n, after.n
    nm = 6 * len(CONTROL_STATION['modules'])
    q, qd, xi = x[:n1], x[n1:2 * n1], x[2 * n1:]

    def embed(vec):
        out = np.zeros(n2)
        out[:nm] = vec[:nm]
        out[nm + 6:] = vec[nm:]          # the appendage amplitudes follow the vehicle
        return out
    q2, qd2 = embed(q), embed(qd)
    lab = after.index['Lab']
    rv = after.st.rotation['Visitor']
    arm = after.st.origin['Visitor'] - after.st.origin['Lab']
    v = slice(nm, nm + 6)
    q2[v] = np.concatenate([q[6 * lab:6 * lab + 3] + np.cross(q[6 * lab + 3:6 * lab + 6], arm),
                            q[6 * lab + 3:6 * lab + 6]])
    qd2[v] = np.concatenate([qd[6 * lab:6 * lab + 3]
                             + np.cross(qd[6 * lab + 3:6 * lab + 6], arm) + rv @ capture[:3],
                             qd[6 * lab + 3:6 * lab + 6] + rv @ capture[3:]])
    a2 = after.attitude_loop('Core', 'Core', KP, KD, KI)
    x2 = after.integrate(a2, after.input_matrix(a2), np.zeros(n2), 1.5,
                         np.concatenate([q2, qd2, xi]))
    q2 = x2[:n2]
    loads = sim.interface_loads()
    for child in ('Lab', 'Visitor'):
        want = after.interface_load(child, q2)
        assert np.abs(loads[child] - want).max() <= 1e-8 * np.abs(want).max(), child
    np.testing.assert_allclose(sim.controller_state, x2[2 * n2:], rtol=1e-8)
    s, _ = after.rotation_rows('Core')
    np.testing.assert_allclose(inertial_attitude(sim, 'Core'), s @ q2,
                               atol=1e-8 * np.abs(s @ q2).max())


def test_simulate_command_closes_the_loop(tmp_path, capsys):
    data = station()
    path = tmp_path / 'station.yaml'
    path.write_text(yaml.safe_dump(data))
    args = ['simulate', os.fspath(path), '--duration', '2.0', '--dt', '0.01', '--damping',
            str(ZETA), '--wrench', 'Core=0,0,0,300,-200,100', '--json']
    assert cli.main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc['closed_loop'] == ['att']
    # The same run in process (the model's component damping: none in this model).
    rm = ResponseModel(model_from_dict(data), damping_ratio=ZETA)
    sim = simulator_for(rm)
    sim.run(0.01, 200, {'Core': [0, 0, 0, 300.0, -200.0, 100.0]})
    want = sim.interface_loads()['Lab']
    got = doc['interface_loads']['Lab']
    np.testing.assert_allclose(got['force'] + got['torque'], want, rtol=1e-9,
                               atol=1e-9 * np.abs(want).max())
