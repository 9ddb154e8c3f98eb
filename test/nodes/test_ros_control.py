"""
Attitude control in the response node: the loop closed inside it, sensors, a controller over ROS.

On simulated time (the test's /clock), the example station with an attitude loop at the Core
(``control:``) and sensors (``sensors:``), written in the test's directory. References: the
core's :class:`~discus_ros.core.control.ClosedLoopSimulator` (what ``discus simulate`` steps,
itself checked against an independent full-order closed loop in test/core) stepped period by
period with the same wrench from rest; the core's :class:`~discus_ros.core.control.SensorMap`
of the same state; and, for a PD controller closed over ROS, ``discus modes --closed-loop`` of
the same model with the same gains in ``control:``.
"""

import os

from conftest import diagnostic_values, EXAMPLE_MODEL, wait_for
from node_harness import array_stamp, CAPTURE, DT, Recorder, SimStation, Station
import numpy as np

H = 0.005                       # s, the grid period (200 Hz)
WRENCH = [300.0, -500.0, 800.0, 20.0, 0.0, -40.0]
#: The attitude loop at the Core: closed-loop attitude modes near 0.06-0.09 Hz, damping
#: ratios about 0.04-0.05 (discus modes --closed-loop), well below the 0.5 Hz wing bending.
GAINS = {'kp': [2.0e4, 1.0e5, 1.0e5], 'kd': [4.0e3, 2.0e4, 2.0e4]}


def model_file(directory, control=True, sensors=True, gains=None):
    """Write the example station with the attitude loop and sensors; return its path."""
    gains = gains or GAINS
    lines = ['format_version: 1', f'base: {EXAMPLE_MODEL}',
             'name: Example station with an attitude loop']
    if control:
        lines += ['control:', '  - name: attitude', '    sensor: Core', '    actuator: Core',
                  f'    kp: {list(gains["kp"])}', f'    kd: {list(gains["kd"])}']
    if sensors:
        lines += ['sensors:', '  - {name: core_imu, frame: Core}',
                  '  - {name: tip_imu, frame: WingA/tip}',
                  '  - {name: port_imu, frame: docking_port}']
    path = os.path.join(str(directory), 'controlled.yaml')
    with open(path, 'w') as f:
        f.write('\n'.join(lines) + '\n')
    return path


def test_loop_closed_in_the_node_equals_the_offline_closed_loop(ros, tmp_path):
    from std_msgs.msg import Float64MultiArray
    from diagnostic_msgs.msg import DiagnosticArray
    from discus_ros.core.control import ClosedLoopSimulator
    from discus_ros.core.response import ResponseSimulator
    from discus_ros.ros.convert import load_array_from_message
    st = Station(ros, model_file=model_file(tmp_path, sensors=False), rate_hz=200.0,
                 publish_rate_hz=200.0, load_array=True)
    sim = st.node.response.simulator
    assert isinstance(sim, ClosedLoopSimulator) and not sim.loop.is_open
    model = st.node.model
    arrays = Recorder(st.probe, Float64MultiArray, 'interface_loads_array', array_stamp)
    states = []
    st.probe.create_subscription(Float64MultiArray, 'modal_state', states.append, 100)
    diagnostics = []
    st.probe.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    assert wait_for(lambda: st.node.count_publishers('interface_loads_array') == 1, 10.0)
    st.advance_to(1.0)
    st.send('Core', WRENCH)
    st.wait_accepted(1)
    steps = 40
    for k in range(1, steps + 1):
        st.advance_to(1.0 + k * H)
    last = 1000000000 + int(round(steps * H * 1e9))
    assert wait_for(lambda: arrays.stamps() and arrays.stamps()[-1] == last, 10.0)
    # The offline closed loop from rest, the wrench acting from 1.0 s, period by period.
    ref = ClosedLoopSimulator(model)
    open_ref = ResponseSimulator(model)         # the open loop: it must differ
    expected, expected_open = {}, {}
    for k in range(1, steps + 1):
        ref.step(H, {'Core': WRENCH})
        open_ref.step(H, {'Core': WRENCH})
        stamp = 1000000000 + int(round(k * H * 1e9))
        expected[stamp] = ref.interface_load_array().copy()
        expected_open[stamp] = open_ref.interface_load_array().copy()
    final = ref.modal_state
    # The exact ZOH step of a linear system: the node's and the offline states agree to
    # round-off (1e-10 relative: float64 sums over 40 steps of 24-state products, ~1e-14).
    for stamp in arrays.stamps()[1:]:
        loads = load_array_from_message(arrays.by_stamp[stamp])[1]
        scale = np.abs(expected[stamp]).max()
        np.testing.assert_allclose(loads, expected[stamp], rtol=1e-10, atol=1e-10 * scale)
    # The loop acts: by the end the open loop's loads differ far beyond that tolerance.
    gap = np.abs(expected[last] - expected_open[last]).max() / np.abs(expected[last]).max()
    assert gap > 1e-4, gap
    assert wait_for(lambda: len(states) >= steps + 1, 10.0)
    np.testing.assert_allclose(states[-1].data, final, rtol=1e-10,
                               atol=1e-10 * np.abs(final).max())
    # /diagnostics names the loop closed.
    assert wait_for(lambda: any(diagnostic_values(m, 'response') and diagnostic_values(
        m, 'response').get('control_loops') == 'attitude' for m in diagnostics), 10.0)


def rotation_vector(q):
    """Return the rotation vector of a unit quaternion ``[x, y, z, w]`` (the exponential map)."""
    v, w = np.asarray(q[:3]), q[3]
    s = np.linalg.norm(v)
    return np.zeros(3) if s == 0.0 else 2.0 * np.arctan2(s, w) * v / s


def test_imu_and_odometry_equal_the_core_sensor_map(ros, tmp_path):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu
    from discus_ros.core.control import ClosedLoopSimulator, SensorMap
    from discus_ros.ros.sensor_messages import imu_from_message, odometry_from_message
    st = Station(ros, model_file=model_file(tmp_path), rate_hz=200.0, publish_rate_hz=200.0,
                 sensors_every=2)
    model = st.node.model
    names = ('core_imu', 'tip_imu', 'port_imu')
    imus = {n: Recorder(st.probe, Imu, f'sensors/{n}', lambda m: imu_from_message(m)[4])
            for n in names}
    odometry = Recorder(st.probe, Odometry, 'station_odometry',
                        lambda m: odometry_from_message(m)[6])
    assert wait_for(lambda: all(st.node.count_publishers(f'sensors/{n}') == 1 for n in names)
                    and st.node.count_publishers('station_odometry') == 1, 10.0)
    st.advance_to(1.0)
    lab_wrench = [0.0, 0.0, 0.0, 4.0e3, -2.0e3, 1.0e3]
    st.send('Core', WRENCH)
    st.send('Lab', lab_wrench)
    st.wait_accepted(2)
    steps = 30
    for k in range(1, steps + 1):
        st.advance_to(1.0 + k * H)
    last = 1000000000 + int(round(steps * H * 1e9))
    assert wait_for(lambda: all(r.stamps() and r.stamps()[-1] == last
                                for r in (*imus.values(), odometry)), 10.0)
    # sensors_every 2: the outputs 0, 2, 4, ... (offset 0), the first at 1.0 s.
    want = [1000000000 + int(round(k * H * 1e9)) for k in range(0, steps + 1, 2)]
    for r in (*imus.values(), odometry):
        assert r.stamps() == want
    ref = ClosedLoopSimulator(model)
    sensors = SensorMap(model)
    assert tuple(s.name for s in sensors.sensors) == names
    checked = 0
    for k in range(1, steps + 1):
        ref.step(H, {'Core': WRENCH, 'Lab': lab_wrench})
        stamp = 1000000000 + int(round(k * H * 1e9))
        if stamp not in want:
            continue
        readings, primary = sensors.read_simulator(ref)
        for r in readings:
            name, quat, rate, acc, ns = imu_from_message(imus[r.name].by_stamp[stamp])
            assert name == r.name and ns == stamp
            # Unit quaternion, w >= 0, the exact rotation of the attitude vector.
            assert abs(np.linalg.norm(quat) - 1.0) < 1e-12 and quat[3] >= 0.0
            scale = max(np.abs(r.attitude).max(), 1e-300)
            np.testing.assert_allclose(rotation_vector(quat), r.attitude, rtol=1e-9,
                                       atol=1e-9 * scale)
            for got, ref_value in ((quat, r.orientation), (rate, r.rate),
                                   (acc, r.acceleration)):
                np.testing.assert_allclose(got, ref_value, rtol=1e-9,
                                           atol=1e-9 * np.abs(ref_value).max())
            assert np.abs(r.rate).max() > 0.0 and np.abs(r.acceleration).max() > 0.0
        frame, child, pos, quat, lin, ang, ns = odometry_from_message(
            odometry.by_stamp[stamp])
        assert (frame, child, ns) == ('Core/inertial', 'Core', stamp)
        for got, ref_value in ((pos, primary.position), (quat, primary.orientation),
                               (lin, primary.linear_velocity), (ang, primary.angular_velocity)):
            np.testing.assert_allclose(got, ref_value, rtol=1e-9,
                                       atol=1e-9 * np.abs(ref_value).max())
        # The Core is the primary: its Imu rate (own axes) is the Odometry's angular velocity
        # (axes at rest; the same to first order, and the model is first order: exactly).
        core_rate = imu_from_message(imus['core_imu'].by_stamp[stamp])[2]
        np.testing.assert_allclose(core_rate, ang, rtol=1e-9, atol=1e-12 * np.abs(ang).max())
        checked += 1
    assert checked == steps // 2


def test_imu_and_odometry_conversions_round_trip():
    from discus_ros.ros.convert import nanoseconds_stamp
    from discus_ros.ros.sensor_messages import (imu_from_message, imu_message,
                                                odometry_from_message, odometry_message)
    q = np.array([0.1, -0.2, 0.3, 0.0])
    q[3] = np.sqrt(1.0 - q[:3] @ q[:3])
    stamp = 1234567890123456789
    msg = imu_message('ows_imu', q, [1e-3, 2e-3, -3e-3], [0.5, -0.25, 9.0],
                      nanoseconds_stamp(stamp))
    assert msg.header.frame_id == 'ows_imu' and list(msg.orientation_covariance) == [0.0] * 9
    name, quat, rate, acc, ns = imu_from_message(msg)
    assert (name, ns) == ('ows_imu', stamp)
    np.testing.assert_array_equal(quat, q)
    np.testing.assert_array_equal(rate, [1e-3, 2e-3, -3e-3])
    np.testing.assert_array_equal(acc, [0.5, -0.25, 9.0])
    odo = odometry_message('OWS', [1.0, 2.0, 3.0], q, [4.0, 5.0, 6.0], [7.0, 8.0, 9.0],
                           nanoseconds_stamp(stamp))
    frame, child, pos, quat, lin, ang, ns = odometry_from_message(odo)
    assert (frame, child, ns) == ('OWS/inertial', 'OWS', stamp)
    for got, want in ((pos, [1, 2, 3]), (quat, q), (lin, [4, 5, 6]), (ang, [7, 8, 9])):
        np.testing.assert_array_equal(got, want)


def test_no_sensor_topics_without_sensors(ros, tmp_path):
    st = Station(ros, model_file=model_file(tmp_path, sensors=False), rate_hz=200.0)
    st.advance_to(1.0)
    st.advance_to(1.0 + H)
    topics = [p.topic_name for p in st.node.publishers]
    assert not any('sensors/' in t or t.endswith('station_odometry') for t in topics), topics
    assert not st.node.outputs.sensors.active


# ---------------------------------------------------------------------- a controller over ROS

#: PD gains of the controller node (and of ``control:`` in the reference model): a roll mode
#: near 0.149 Hz, damping ratio about 0.078, well apart from the yaw/pitch modes (0.06 Hz) and
#: the wing bending (0.50-0.56 Hz).
PD = {'kp': [6.2e4, 1.0e5, 1.0e5], 'kd': [1.06e4, 2.0e4, 2.0e4]}
STEP = 0.01                     # s, integration and output period (100 Hz)


class PDController:
    """A GNC controller node: Imu of ``sensors/core_imu`` in, WrenchStamped at the Core out."""

    def __init__(self, node, kp, kd):
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import Imu
        self.kp, self.kd = np.asarray(kp), np.asarray(kd)
        self.readings = {}          # stamp ns -> (theta, omega)
        self._pub = node.create_publisher(WrenchStamped, 'wrench', 100)
        node.create_subscription(Imu, 'sensors/core_imu', self.on_imu, 100)

    def on_imu(self, msg):
        from discus_ros.ros.convert import nanoseconds_stamp, wrench_message
        from discus_ros.ros.sensor_messages import imu_from_message
        name, quat, rate, _, stamp = imu_from_message(msg)
        theta = rotation_vector(quat)
        torque = -(self.kp * theta + self.kd * rate)
        self.readings[stamp] = (theta, rate)
        # The torque at the actuator frame (the Core), stamped with the reading it answers.
        self._pub.publish(wrench_message([0.0, 0.0, 0.0, *torque], 'Core',
                                         nanoseconds_stamp(stamp)))


def matrix_pencil_poles(samples, dt, rank_tol=1e-9):
    """
    Return the continuous poles ``log(z) / dt`` of a sum of damped exponentials (noiseless).

    The matrix pencil method: a Hankel matrix of the samples, its rank from the singular
    values above ``rank_tol`` of the largest, the eigenvalues ``z`` of the shifted pencil.
    """
    x = np.asarray(samples, dtype=float)
    n = x.size
    cols = n // 3
    hankel = np.array([x[i:i + cols + 1] for i in range(n - cols)])
    u, s, vt = np.linalg.svd(hankel, full_matrices=False)
    rank = int(np.sum(s > rank_tol * s[0]))
    v = vt[:rank].T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    return np.log(z.astype(complex)) / dt


def nearest_pole(poles, frequency_hz):
    """Return the pole (Im > 0) whose frequency is nearest ``frequency_hz``."""
    upper = poles[poles.imag > 0]
    return upper[np.argmin(np.abs(np.abs(upper) / (2 * np.pi) - frequency_hz))]


def closed_loop_modes_json(path):
    """Return ``discus modes PATH --closed-loop --json``'s closed_loop (a subprocess)."""
    import json
    import subprocess
    from conftest import discus_command
    proc = subprocess.run([*discus_command(), 'modes', path, '--closed-loop', '--json'],
                          capture_output=True, text=True, timeout=600, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)['closed_loop']


def test_pd_controller_over_ros_gives_the_closed_loop_attitude_mode(ros, tmp_path):
    from discus_ros.core.control import ClosedLoopSimulator, SensorMap
    from discus_ros.nodes.response_params import build_model
    plant_dir, loop_dir = tmp_path / 'plant', tmp_path / 'loop'
    plant_dir.mkdir()
    loop_dir.mkdir()
    plant = model_file(plant_dir, control=False)           # the node: open loop + sensors
    closed = model_file(loop_dir, gains=PD)                 # the reference: PD in control:
    st = Station(ros, model_file=plant, rate_hz=1.0 / STEP, publish_rate_hz=1.0 / STEP,
                 loads_every=0, poses_every=0, state_every=0)
    assert not st.node.response.live.model.station.control
    pd = PDController(st.probe, PD['kp'], PD['kd'])
    # The node's wrench subscription now has two publishers (the test's and the controller's).
    assert wait_for(lambda: st.node.count_publishers('wrench') >= 2, 10.0)
    assert wait_for(lambda: st.node.count_publishers('sensors/core_imu') == 1
                    and st.probe.count_subscribers('sensors/core_imu') >= 1, 10.0)

    accepted = [0]

    def step_to(k):
        """/clock at 1 s + k STEP; wait for the controller's answer to that output."""
        st.advance_to(1.0 + k * STEP)
        accepted[0] += 1
        assert wait_for(lambda: st.node.counters['accepted'] >= accepted[0], 10.0,
                        interval=0.0005), f'no controller wrench at step {k}'

    impulse = [0.0, 0.0, 0.0, 5.0e3, 0.0, 0.0]      # N m about x at the Lab, one period
    step_to(0)
    st.send('Lab', impulse)
    accepted[0] += 1
    st.wait_accepted(accepted[0])
    step_to(1)
    st.send('Lab', [0.0] * 6)
    accepted[0] += 1
    st.wait_accepted(accepted[0])
    steps = 1600                                    # 16 s: 2.4 periods of the roll mode
    for k in range(2, steps + 1):
        step_to(k)
    stamps = [1000000000 + int(round(k * STEP * 1e9)) for k in range(steps + 1)]
    assert sorted(pd.readings) == stamps
    theta = np.array([pd.readings[s][0] for s in stamps])
    omega = np.array([pd.readings[s][1] for s in stamps])

    # 1. The loop over ROS is a digital controller at the output rate: it equals the core's
    # sampled closed loop (ClosedLoopSimulator(sampled=True)) of the same gains, step by step
    # (the same linear recurrence; round-off only, 1e-8 of the largest reading).
    model = build_model(closed, -1.0, 0, 0.0, True, 'primary')[1]
    ref = ClosedLoopSimulator(model, sampled=True)
    sensors = SensorMap(model)
    ref_theta, ref_omega = [np.zeros(3)], [np.zeros(3)]
    for k in range(1, steps + 1):
        ref.step(STEP, {'Lab': impulse} if k == 1 else None)
        reading = sensors.read_simulator(ref)[0][0]
        ref_theta.append(reading.attitude)
        ref_omega.append(reading.rate)
    ref_theta, ref_omega = np.array(ref_theta), np.array(ref_omega)
    np.testing.assert_allclose(theta, ref_theta, rtol=0, atol=1e-8 * np.abs(ref_theta).max())
    np.testing.assert_allclose(omega, ref_omega, rtol=0, atol=1e-8 * np.abs(ref_omega).max())

    # 2. The roll mode's decay, measured from the Imu stream after the impulse (matrix pencil).
    cl = closed_loop_modes_json(closed)
    assert cl['stable']
    roll = [m for m in cl['modes'] if m['description'].startswith('Rigid-body rotation about x')]
    assert len(roll) == 1, [m['description'] for m in cl['modes']]
    f_c, zeta_c = roll[0]['frequency_hz'], roll[0]['damping_ratio']
    assert 0.1 < f_c < 0.2 and 0.05 < zeta_c < 0.1         # the mode chosen
    pole = nearest_pole(matrix_pencil_poles(theta[2:, 0], STEP), f_c)
    f_m, zeta_m = abs(pole) / (2 * np.pi), -pole.real / abs(pole)
    # The exact sampled closed loop: the eigenvalues of the core's sampled step (its one-step
    # map, column by column), log(z) / h. The pencil finds the roll pole of the Imu stream to
    # 1e-6 (measured about 1e-11: noiseless samples, the pencil's round-off).
    columns = []
    for i in range(ref.modal_state.size):
        unit = np.zeros(ref.modal_state.size)
        unit[i] = 1.0
        ref.reset()
        ref.set_modal_state(unit)
        ref.step(STEP)
        columns.append(ref.modal_state)
    exact = nearest_pole(np.log(np.linalg.eigvals(np.array(columns).T).astype(complex)) / STEP,
                         f_c)
    assert abs(pole - exact) < 1e-6 * abs(exact), (pole, exact)
    # The sample delay: a zero-order hold at h delays the loop by h / 2 on average, so
    # I s^2 + (kd s + kp) e^(-s h/2) = 0; to first order in h the damping ratio falls by
    # omega h / 4 and the frequency rises by the fraction zeta omega h / 2 (here 2.3e-3 in
    # zeta, 2.9 % of zeta, and 3.6e-4 in frequency). A transport delay d on the wall clock adds
    # d to h / 2 (docs/ros.md "Flight controller in the loop").
    omega_c = 2 * np.pi * f_c
    shift = omega_c * STEP / 4
    zeta_expected = zeta_c - shift
    f_expected = f_c * (1 + zeta_c * omega_c * STEP / 2)
    # The bounds: frequency and damping of the continuous closed loop (discus modes
    # --closed-loop) within a few per cent (measured 0.03 % and 2.9 %: the delay's shift).
    assert abs(f_m - f_c) / f_c < 0.01, (f_m, f_c)
    assert abs(zeta_m - zeta_c) / zeta_c < 0.05, (zeta_m, zeta_c)
    # The difference is the delay's: the first-order shift explains it to 30 % of itself
    # (measured 2.9 %: the terms of order omega h and the elastic coupling), the frequency's
    # to 1e-3 (measured 2e-5).
    assert abs(zeta_m - zeta_expected) < 0.3 * shift, (zeta_m, zeta_expected, zeta_c)
    assert abs(f_m - f_expected) / f_c < 1e-3, (f_m, f_expected)


# ---------------------------------------------------------------------- configuration changes

def test_loop_stays_closed_through_a_docking_as_the_offline_scenario(ros):
    """
    Skylab with its attitude loop (integral states), a torque at the OWS, a docking.

    The node's loads after the capture and its modal and controller states at the end equal
    ``run_scenario`` of the same events (the core's closed loop, whose carrying of the
    controller states by name through a change test/core checks against an independent
    closed loop): the node swaps its simulator's model (``reconfigure``), the loop closed
    before and after (the /diagnostics values).
    """
    from repo_paths import CONFIG
    from discus_ros.core.model import load_model
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    from discus_ros.nodes.response_params import control_values, model_options
    from discus_ros.ros.convert import seconds_stamp, wrench_message
    path = os.path.join(CONFIG, 'skylab_control.yaml')
    st = SimStation(ros, model_file=path, wrench_timeout_s=30.0)
    assert control_values(st.node.response.simulator)['control_loops'] == 'attitude'
    torque = [0.0, 0.0, 0.0, 200.0, -300.0, 400.0]
    origin, dock_s, steps = 1.0, 1.5, 200
    st.advance_to(origin)
    st.wrench_pub.publish(wrench_message(torque, 'OWS', seconds_stamp(origin)))
    assert wait_for(lambda: st.node.counters['accepted'] >= 1, 10.0)
    st.dock('Rescue_CSM', CAPTURE, stamp_s=dock_s)
    assert wait_for(lambda: st.node.response.change_due_ns == int(dock_s * 1e9), 60.0)
    assert wait_for(lambda: st.capture_sub.get_publisher_count() > 0, 10.0)
    for k in range(1, steps + 1):
        st.advance_to(origin + k * DT)
    last = st.now_ns
    assert wait_for(lambda: last in st.loads(), 10.0)
    assert st.node.response.live.configuration.docked == ('Rescue_CSM',)
    assert control_values(st.node.response.simulator)['control_loops'] == 'attitude'
    rows = {}

    def sink(model, result):
        if 'Rescue_CSM' in model.interface_names:
            i = model.interface_names.index('Rescue_CSM')
            for t, loads in zip(result.times, result.interface_loads):
                rows[int(round(t / DT))] = loads[i].copy()
    events = [{'time': 0.0, 'wrench': {'frame': 'OWS', 'value': torque}},
              {'time': dock_s - origin, 'dock': 'Rescue_CSM', 'velocity': CAPTURE}]
    result = run_scenario(load_model(path), scenario_from_dict({'events': events}),
                          steps * DT, DT, model_options(-1.0, 0, 0.0, True, 'primary'),
                          sink=sink)
    got = st.loads()
    peak = max(np.abs(v).max() for v in rows.values())
    assert peak > 1e3 and len(rows) == 100
    for index, want in rows.items():
        stamp = int(round((origin + index * DT) * 1e9))
        np.testing.assert_allclose(got[stamp], want, rtol=0, atol=3e-9 * peak,
                                   err_msg=f'{index * DT:.3f} s')
    # The controller states (the integrals of the attitude) went on through the change.
    want_xc = result.simulator.controller_state
    assert np.abs(want_xc).max() > 0.0
    np.testing.assert_allclose(st.node.response.simulator.controller_state, want_xc, rtol=1e-8,
                               atol=1e-8 * np.abs(want_xc).max())
    want_state = result.simulator.modal_state
    np.testing.assert_allclose(st.node.response.simulator.modal_state, want_state, rtol=1e-8,
                               atol=1e-8 * np.abs(want_state).max())
