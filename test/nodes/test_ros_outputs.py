"""
What an output publishes: ``interface_loads_array`` and the decimated topics (response_node).

On simulated time (the test's /clock), the example model, 200 Hz grid and
output. References: the per-child ``interface_loads/<child>`` WrenchStamped
messages of the same output (the same values, bit for bit), and an offline
:class:`~discus_ros.core.response.ResponseSimulator` of the same model stepped
period by period with the same wrench from rest (its Recovery output), to
round-off.
"""

from conftest import wait_for
from node_harness import array_stamp, Recorder, Station
import numpy as np
import pytest

H = 0.005                       # s, the grid period (200 Hz)
WRENCH = [300.0, -500.0, 800.0, 20.0, 0.0, -40.0]


def header_stamp(msg):
    from discus_ros.ros.convert import stamp_nanoseconds
    return stamp_nanoseconds(msg.header.stamp)


def wrench_from_one_second(st):
    """Once interface_loads_array is published: /clock at 1 s, WRENCH on Core from then."""
    assert wait_for(lambda: st.node.count_publishers('interface_loads_array') == 1, 10.0)
    st.advance_to(1.0)
    st.send('Core', WRENCH)
    st.wait_accepted(1)


def test_load_array_equals_the_wrench_topics_and_the_core_and_decimation(ros):
    from geometry_msgs.msg import PoseArray, WrenchStamped
    from std_msgs.msg import Float64MultiArray
    from discus_ros.core.response import ResponseSimulator
    from discus_ros.ros.convert import load_array_from_message, wrench_from_message
    st = Station(ros, rate_hz=200.0, publish_rate_hz=200.0, load_array=True, loads_every=2,
                 poses_every=0, state_every=3)
    model = st.node.model
    children = model.interface_names
    arrays = Recorder(st.probe, Float64MultiArray, 'interface_loads_array', array_stamp)
    wrenches = {c: Recorder(st.probe, WrenchStamped, f'interface_loads/{c}', header_stamp)
                for c in children}
    states, poses = [], []
    st.probe.create_subscription(Float64MultiArray, 'modal_state', states.append, 100)
    st.probe.create_subscription(PoseArray, 'module_poses', poses.append, 10)
    wrench_from_one_second(st)
    steps = 12
    for k in range(1, steps + 1):
        st.advance_to(1.0 + k * H)
    last = 1000000000 + int(round(steps * H * 1e9))
    assert wait_for(lambda: arrays.stamps() and arrays.stamps()[-1] == last, 10.0)
    # The offline reference: from rest, the wrench acting from 1.0 s (it arrived then).
    ref = ResponseSimulator(model)
    expected, expected_state = {}, {}
    for k in range(1, steps + 1):
        ref.step(H, {'Core': WRENCH})
        expected[1000000000 + int(round(k * H * 1e9))] = ref.interface_load_array().copy()
        expected_state[k] = ref.modal_state.copy()
    stamps = arrays.stamps()
    assert stamps == [1000000000 + int(round(k * H * 1e9)) for k in range(steps + 1)]
    for stamp in stamps[1:]:
        names, loads, ns = load_array_from_message(arrays.by_stamp[stamp])
        assert names == children and ns == stamp
        np.testing.assert_allclose(loads, expected[stamp], rtol=1e-10,
                                   atol=1e-10 * np.abs(expected[stamp]).max())
    # loads_every 2: every other output on the WrenchStamped topics, the same values exactly.
    assert wait_for(lambda: all(w.stamps() and w.stamps()[-1] == last
                                for w in wrenches.values()), 10.0)
    for i, child in enumerate(children):
        assert wrenches[child].stamps() == stamps[::2], child
        for stamp in stamps[::2]:
            got = wrench_from_message(wrenches[child].by_stamp[stamp])
            assert got[0] == child
            np.testing.assert_array_equal(
                got[1], load_array_from_message(arrays.by_stamp[stamp])[1][i])
    # poses_every 0: none; state_every 3, offset 2 * 3 // 3 (staggered): outputs 2, 5, 8, 11.
    assert wait_for(lambda: len(states) == 4, 5.0), len(states)
    for msg, k in zip(states, (2, 5, 8, 11)):
        want = expected_state[k]
        np.testing.assert_allclose(msg.data, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())
    assert poses == []
    assert st.node.counters['outputs'] == steps + 1


def test_output_parameters_checked_and_applied_at_run_time(ros):
    from rclpy.parameter import Parameter
    st = Station(ros, rate_hz=200.0)
    node = st.node

    def own(topic):         # the node's own publishers (the graph may still list old ones)
        return sum(1 for p in node.publishers if p.topic_name.endswith('/' + topic))
    assert own('interface_loads_array') == 0 and own('module_poses') == 1
    for name in ('loads_every', 'poses_every', 'state_every'):
        result = node.set_parameters([Parameter(name, value=-1)])[0]
        assert not result.successful and name in result.reason and '>= 0' in result.reason
    for name, bad in (('poses_every', 1.5), ('load_array', 1)):     # rclpy: the type
        assert not node.set_parameters([Parameter(name, value=bad)])[0].successful
    assert node.set_parameters([Parameter('load_array', value=True)])[0].successful
    assert own('interface_loads_array') == 1
    assert node.set_parameters([Parameter('load_array', value=False)])[0].successful
    assert own('interface_loads_array') == 0


@pytest.mark.parametrize('every', [0, 1, 4])
def test_decimation_counts(ros, every):
    from geometry_msgs.msg import PoseArray
    st = Station(ros, rate_hz=200.0, poses_every=every)
    got = []
    st.probe.create_subscription(PoseArray, 'module_poses', got.append, 100)
    for k in range(9):
        st.advance_to(2.0 + k * H)
    assert wait_for(lambda: st.node.counters['outputs'] == 9, 10.0)
    want = 0 if every == 0 else len(range(every // 3, 9, every))     # staggered by N // 3
    assert wait_for(lambda: len(got) == want, 5.0), (len(got), want)


@pytest.mark.parametrize('catch_up', [1, 3])
def test_output_catch_up_publishes_every_output_due_at_its_own_state(ros, catch_up):
    """/clock jumps three output periods at a time: a catch-up of 3 publishes all of them."""
    from std_msgs.msg import Float64MultiArray
    from discus_ros.core.response import ResponseSimulator
    from discus_ros.ros.convert import load_array_from_message
    st = Station(ros, rate_hz=200.0, publish_rate_hz=200.0, load_array=True,
                 output_catch_up=catch_up)
    arrays = Recorder(st.probe, Float64MultiArray, 'interface_loads_array', array_stamp)
    wrench_from_one_second(st)
    jumps = 5
    for k in range(1, jumps + 1):
        st.advance_to(1.0 + 3 * k * H)
    last = 1000000000 + int(round(3 * jumps * H * 1e9))
    assert wait_for(lambda: arrays.stamps() and arrays.stamps()[-1] == last, 10.0)
    every = [1000000000 + int(round(k * H * 1e9)) for k in range(3 * jumps + 1)]
    # A catch-up of 1: the latest output of each jump only.
    assert arrays.stamps() == (every if catch_up == 3 else every[::3])
    ref = ResponseSimulator(st.node.model)
    for stamp in every[1:]:
        ref.step(H, {'Core': WRENCH})
        if stamp in arrays.by_stamp:
            loads = load_array_from_message(arrays.by_stamp[stamp])[1]
            expected = ref.interface_load_array()
            np.testing.assert_allclose(loads, expected, rtol=1e-10,
                                       atol=1e-10 * np.abs(expected).max())
    assert st.node.counters['outputs'] == len(arrays.stamps())


def test_output_catch_up_checked_and_applied_at_run_time(ros):
    from rclpy.parameter import Parameter
    st = Station(ros, rate_hz=200.0)
    for bad in (-2, 1001):
        result = st.node.set_parameters([Parameter('output_catch_up', value=bad)])[0]
        assert not result.successful and 'output_catch_up' in result.reason
    assert st.node.set_parameters([Parameter('output_catch_up', value=8)])[0].successful
    assert st.node.response.schedule.catch_up == 8
    # 0 (the default): the outputs of the last second, at the output rate (here 200 Hz).
    assert st.node.set_parameters([Parameter('output_catch_up', value=0)])[0].successful
    assert st.node.response.schedule.catch_up == 200
    assert st.node.set_parameters([Parameter('publish_rate_hz', value=50.0)])[0].successful
    assert st.node.response.schedule.catch_up == 50
