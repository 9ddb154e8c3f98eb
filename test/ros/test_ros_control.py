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
import numpy as np
from test_ros_outputs import array_stamp, Recorder
from test_ros_response import Station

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
    from discus_ros.ros_convert import load_array_from_message
    st = Station(ros, model_file=model_file(tmp_path, sensors=False), rate_hz=200.0,
                 publish_rate_hz=200.0, load_array=True)
    sim = st.node.simulator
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
    from discus_ros.ros_convert import imu_from_message, odometry_from_message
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


def test_no_sensor_topics_without_sensors(ros, tmp_path):
    st = Station(ros, model_file=model_file(tmp_path, sensors=False), rate_hz=200.0)
    st.advance_to(1.0)
    st.advance_to(1.0 + H)
    topics = [p.topic_name for p in st.node.publishers]
    assert not any('sensors/' in t or t.endswith('station_odometry') for t in topics), topics
    assert not st.node._outputs.sensors.active
