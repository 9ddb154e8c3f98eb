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
