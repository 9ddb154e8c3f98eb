"""
Who takes the wrench messages (``wrench_input``, :mod:`discus_ros.ros.taken_input`).

On the wall clock the integration thread takes them itself (the default): the executor
never runs the subscription, and does not spin while a message waits for the thread (Fast
DDS wakes a wait set holding the subscription's event handlers for data they do not take:
a process burning a core is the failure seen). ``executor`` gives them to the node's
executor as before; both accept every wrench, and /diagnostics reports the reception to
output latency of each.
"""

import threading
import time

from conftest import Collector, diagnostic_values, wait_for
from node_harness import record_stamps, wall_clock_node
import pytest

WRENCH = [100.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def send(ros, node, count):
    """Publish ``count`` wrenches at 'Core' from a probe node, each once the last is taken."""
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.convert import wrench_message
    probe = ros.node(f'probe_{time.monotonic_ns()}')
    pub = probe.create_publisher(WrenchStamped, 'wrench', 100)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    before = node.counters['accepted']
    for i in range(count):
        pub.publish(wrench_message(WRENCH, 'Core', probe.get_clock().now().to_msg()))
        # One at a time (each its own reception and output): accepted before the next.
        assert wait_for(lambda: node.counters['accepted'] == before + i + 1, 10.0), \
            node.counters
    return probe


@pytest.mark.parametrize('mode', ['integration_thread', 'executor'])
def test_every_wrench_is_taken_once_by_the_chosen_side(ros, mode):
    from diagnostic_msgs.msg import DiagnosticArray
    node = wall_clock_node(ros, rate_hz=200.0, publish_rate_hz=100.0, wrench_input=mode)
    assert wait_for(lambda: node.counters['outputs'] > 2, 10.0)
    probe = send(ros, node, 40)
    taken = node.integration.wrench_input.taken_count
    assert taken == (40 if mode == 'integration_thread' else 0)
    # The latency of each wrench on /diagnostics: reception to the output reflecting it.
    diagnostics = Collector(probe, DiagnosticArray, '/diagnostics')
    seen = []

    def reported():
        msg = diagnostics.last()
        if msg is None:
            return False
        values = diagnostic_values(msg, 'modal_response')
        if values and values.get('wrench_to_output_count', '0') != '0':
            seen.append(values)
        return sum(int(v['wrench_to_output_count']) for v in seen) >= 40
    assert wait_for(reported, 10.0)
    for values in seen:
        p50, p99 = (float(values[f'wrench_to_output_{k}_ms']) for k in ('p50', 'p99'))
        # At least the wait for the next output is in it (how long: benchmarks/bench_ros.py).
        assert 0.0 < p50 <= p99 <= float(values['wrench_to_output_max_ms'])


def test_switching_at_run_time_and_on_sim_time(ros):
    from rclpy.parameter import Parameter
    node = wall_clock_node(ros, rate_hz=200.0, publish_rate_hz=100.0)
    assert wait_for(lambda: node.counters['outputs'] > 2, 10.0)
    assert node.integration.wrench_input.taken
    assert node.set_parameters([Parameter('wrench_input', value='executor')])[0].successful
    assert not node.integration.wrench_input.taken
    send(ros, node, 5)
    assert node.integration.wrench_input.taken_count == 0
    assert node.set_parameters([Parameter('wrench_input', value='integration_thread')])[0] \
        .successful
    send(ros, node, 5)
    assert node.integration.wrench_input.taken_count == 5
    # On /clock the integration runs on an executor timer: the executor takes the wrenches.
    assert node.set_parameters([Parameter('use_sim_time', value=True)])[0].successful
    assert not node.integration.wrench_input.taken
    bad = node.set_parameters([Parameter('wrench_input', value='thread')])[0]
    assert not bad.successful and "'integration_thread', 'executor'" in bad.reason


def test_wrenches_are_taken_between_outputs_far_apart(ros):
    # One output every 2 s: the thread's idle wake-ups (every 10 ms) take the wrenches, so
    # no more than 10 ms of them wait in the subscription's history (its depth bounds it).
    node = wall_clock_node(ros, rate_hz=10.0, publish_rate_hz=0.5)
    assert wait_for(lambda: node.counters['outputs'] >= 1, 10.0)
    outputs = node.counters['outputs']
    send(ros, node, 3)
    assert node.integration.wrench_input.taken_count == 3
    assert node.counters['outputs'] - outputs <= 1


def test_the_executor_does_not_spin_while_a_wrench_waits_for_the_thread():
    # A node of its own, its subscription in a TakenInput group taken by nobody: the message
    # waits in the history. Before the group kept the event handlers out of the wait set,
    # the executor thread burnt a core waking up for it.
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.taken_input import TakenInput
    from discus_ros.ros.graph_watch import GraphWatch
    from discus_ros.nodes.response_params import WRENCH_QOS
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    node = Node('taken_input_test', context=context)
    pub_node = Node('taken_input_pub', context=context)
    try:
        group = TakenInput()
        calls = []
        qos = WRENCH_QOS
        group.attach(node.create_subscription(
            WrenchStamped, 'w', lambda m, i: calls.append(m), qos, callback_group=group,
            event_callbacks=GraphWatch(node).subscription_events('w', qos)))
        group.taken = True
        executor.add_node(node)
        spin_cpu = []

        def spin():
            start = time.thread_time()
            end = time.monotonic() + 1.5
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.1)
            spin_cpu.append(time.thread_time() - start)
        pub = pub_node.create_publisher(WrenchStamped, 'w', qos)
        assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
        pub.publish(WrenchStamped())
        thread = threading.Thread(target=spin)
        thread.start()
        thread.join(10.0)
        assert calls == []                              # the executor never took it
        assert spin_cpu[0] < 0.3, spin_cpu               # about 1.5 s when it spins
        got = []
        assert group.take(lambda msg, info, arrival: got.append((info, arrival)), 10,
                          time.time_ns()) == 1
        info, arrival = got[0]
        assert arrival == info['received_timestamp'] <= time.time_ns()
        assert group.take(lambda *a: got.append(a), 10, time.time_ns()) == 0
        # A raw take gives the serialized message, read by ros_convert.wrench_from_cdr.
        from discus_ros.ros.cdr import wrench_from_cdr
        from discus_ros.ros.convert import wrench_message
        pub.publish(wrench_message(WRENCH, 'Core', node.get_clock().now().to_msg()))
        group._raw = True
        raw = []
        assert wait_for(lambda: group.take(lambda m, i, a: raw.append(m), 10,
                                           time.time_ns()) or raw, 10.0)
        assert isinstance(raw[0], bytes)
        assert wrench_from_cdr(raw[0])[:2] == ('Core', tuple(WRENCH))
        group._raw = False
        # Given back to the executor, it runs the subscription again.
        group.taken = False
        pub.publish(WrenchStamped())
        assert wait_for(lambda: (executor.spin_once(timeout_sec=0.05) or calls), 10.0)
    finally:
        executor.shutdown()
        node.destroy_node()
        pub_node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_integration_spin_is_applied_and_the_grid_kept(ros):
    # integration_spin_us: the last stretch before each output waited on the CPU. The outputs
    # stay on their grid (stamps a whole number of output periods apart) and keep coming.
    from rclpy.parameter import Parameter
    node = wall_clock_node(ros, rate_hz=1000.0, publish_rate_hz=200.0, integration_spin_us=300)
    assert node.integration.ticker.spin_ns == 300000
    stamps = record_stamps(ros.node('probe'), 'interface_loads/Lab')
    assert wait_for(lambda: len(stamps) > 40, 20.0)
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert all(s > 0 and s % 5000000 == 0 for s in steps), steps
    assert node.counters['missed_ticks'] == 0
    assert node.set_parameters([Parameter('integration_spin_us', value=0)])[0].successful
    assert node.integration.ticker.spin_ns == 0
    bad = node.set_parameters([Parameter('integration_spin_us', value=2000)])[0]
    assert not bad.successful and 'from 0 to 1000' in bad.reason
