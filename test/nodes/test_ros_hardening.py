"""
The nodes against hostile or careless peers (issue 11), each case as such a peer would do it.

Every peer is a real rclpy client (in this process or another), every wait has a timeout,
and what is checked is what the peer or an operator sees: the answer, the topics,
/diagnostics, the log, the node's exit status, its memory.
"""

import math
import os
import signal
import subprocess
import sys
import threading
import time

from conftest import (Collector, diagnostic_values, EXAMPLE_MODEL, RosHarness, stop_process,
                      wait_for)
import numpy as np
import pytest


def response(ros, **params):
    from rclpy.parameter import Parameter
    from discus_ros.nodes.response_node import ResponseNode
    params.setdefault('model_file', EXAMPLE_MODEL)
    return ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()]))


def status_of(collector, name_part, predicate, timeout=15.0):
    """Wait for a /diagnostics status naming ``name_part`` for which ``predicate`` holds."""
    def found():
        for msg in collector.received()[::-1]:
            for status in msg.status:
                if name_part in status.name and predicate(status):
                    return status
        return None
    return wait_for(found, timeout)


def values(status):
    return {kv.key: kv.value for kv in status.values}


def rss_kb(pid):
    with open(f'/proc/{pid}/status') as f:
        return next(int(line.split()[1]) for line in f if line.startswith('VmRSS:'))


# ---------------------------------------------------------------------------- parameters

def test_hostile_values_through_the_parameter_service_are_refused(ros):
    """Issue 11.1: values that pass a naive check and overflowed a conversion."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from discus_ros.nodes.modal_server import ModalServer
    node = response(ros, rate_hz=50.0)
    ros.add(ModalServer(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL)]))
    client_node = ros.node('operator')
    for target, changes in (
            ('modal_response', [('publish_rate_hz', 1e-300), ('rate_hz', 1e-300),
                                ('wrench_timeout_s', 1e300), ('wrench_timeout_s', 1e-12),
                                ('rate_hz', 1e300), ('max_force_n', math.inf),
                                ('model_file', '/dev/zero'), ('model_file', '')]),
            ('modal_server', [('animation_rate_hz', 1e-300), ('animation_period_s', 1e-12),
                              ('animation_scale', 1e300), ('model_file', '/dev/zero')])):
        client = AsyncParameterClient(client_node, target)
        assert client.wait_for_services(10.0)
        for name, value in changes:
            future = client.set_parameters([Parameter(name, value=value)])
            assert wait_for(future.done, 10.0), (target, name)
            result = future.result().results[0]
            assert not result.successful and result.reason, (target, name, value)
            assert '\n' not in result.reason and 'internal error' not in result.reason
    # Both nodes are alive and unchanged: the response node still integrates.
    ticks = node.counters['ticks']
    assert wait_for(lambda: node.counters['ticks'] > ticks, 10.0)
    assert node.get_parameter('wrench_timeout_s').value == 1.0


@pytest.mark.parametrize('args, needle', [
    (['-p', 'model_file:=/dev/zero'], 'not a regular file (a character device)'),
    (['-p', 'max_force_n:=0.0'], 'parameter max_force_n'),
    (['-p', 'publish_rate_hz:=1e-300'], 'parameter publish_rate_hz'),
])
def test_bad_start_is_one_line_and_exit_2(processes, args, needle):
    proc = processes.start('run', 'response_node', '--ros-args', *args)
    proc.wait(timeout=120.0)        # (a hang guard; how fast is benchmarks' business)
    out = processes.output(proc)
    assert proc.returncode == 2, out
    errors = [line for line in out.splitlines() if 'error' in line]
    assert len(errors) == 1 and needle in errors[0] and 'Traceback' not in out, out


# ---------------------------------------------------------------------------- files

def test_a_huge_model_file_loads_off_the_executor_thread(ros, tmp_path):
    """Issue 11.2: while a large file is read and parsed, the node serves and integrates."""
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger
    from discus_ros.core.inputs import max_file_bytes
    big = tmp_path / 'big.yaml'
    with open(EXAMPLE_MODEL) as f:
        text = f.read()
    with open(big, 'w') as f:
        f.write(text)
        line = '# ' + 'padding ' * 12 + '\n'
        f.write(line * (120 * 2 ** 20 // len(line)))           # about 120 MB of comments
    assert big.stat().st_size < max_file_bytes()
    node = response(ros, rate_hz=100.0)
    probe = ros.node('probe')
    reset = probe.create_client(Trigger, 'reset')
    assert wait_for(reset.service_is_ready, 10.0)
    model = node.model
    res = node.set_parameters([Parameter('model_file', value=str(big))])[0]
    assert res.successful, res.reason                        # answered at once
    assert node.loader.loading is not None
    # The service keeps answering during the load: several answers, each well within the
    # load's own duration (a blocked executor would answer once, after the load). The bound
    # is relative, not a fixed time: on a loaded 2-core machine one answer may take a second.
    loading_started = time.monotonic()
    answers = []
    while node.loader.loading is not None:
        start = time.monotonic()
        assert ros.call(reset, Trigger.Request(), timeout=5.0).success
        answers.append(time.monotonic() - start)
    load_time = time.monotonic() - loading_started
    assert len(answers) >= 2, 'the load was too fast to show anything'
    # (libyaml holds the GIL through a whole buffer: yamlio feeds it in chunks so it yields.)
    # A blocked executor would stall about the whole load; a loaded machine stretches both.
    assert max(answers[:-1]) < 0.5 * load_time, (answers, load_time)
    assert wait_for(lambda: node.loader.loads == 1, 10.0)      # counted once installed
    assert node.model is not model and node.loader.last_error == ''


def test_a_fifo_or_device_as_model_file_is_refused_at_once(ros, tmp_path):
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger
    from discus_ros.nodes.modal_server import ModalServer
    fifo = tmp_path / 'model.yaml'
    os.mkfifo(fifo)
    server = ros.add(ModalServer(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL)]))
    node = response(ros)
    for target in (server, node):
        for path in (fifo, '/dev/zero', tmp_path):
            # Refused from the metadata alone: opening the FIFO (no writer) or reading
            # /dev/zero would never end, so a call that returns is the proof.
            answers = []
            thread = threading.Thread(target=lambda: answers.append(target.set_parameters(
                [Parameter('model_file', value=str(path))])[0]), daemon=True)
            thread.start()
            thread.join(60.0)
            assert answers, f'{path}: the parameter callback did not return'
            res = answers[0]
            assert not res.successful and 'not a regular file' in res.reason, res.reason
    probe = ros.node('probe')
    assert ros.call(probe.create_client(Trigger, 'get_modes'), Trigger.Request()).success


# ---------------------------------------------------------------------------- wrenches

def test_huge_wrench_and_poisoned_state_never_reach_a_topic(ros):
    """Issue 11.3: a finite but absurd wrench is dropped; a state gone bad is reset, with ERROR."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseArray, WrenchStamped
    from discus_ros.ros.convert import wrench_message
    node = response(ros, rate_hz=200.0, publish_rate_hz=50.0)
    probe = ros.node('probe')
    poses = Collector(probe, PoseArray, 'module_poses')
    diagnostics = Collector(probe, DiagnosticArray, '/diagnostics')
    pub = probe.create_publisher(WrenchStamped, 'wrench', 10)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    pub.publish(wrench_message([1e308, 0, 0, 0, 0, 0], 'docking_port',
                               probe.get_clock().now().to_msg()))
    assert wait_for(lambda: node.counters['dropped_out_of_bounds'] == 1, 10.0)
    assert node.counters['accepted'] == 0
    # A state beyond any physical one (as an overflow would leave it): reset at the next tick.
    # Set between two ticks (under the node's lock), as an overflow of the integration would
    # leave it; set in the middle of one, after its health check, it would be published.
    with node.lock:
        state = node.response.simulator.modal_state
        state[:] = 1e200
        node.response.simulator.set_modal_state(state)
    assert wait_for(lambda: node.counters['state_resets'] >= 1, 10.0)
    status = status_of(diagnostics, 'modal_response', lambda s: s.level == b'\x02')
    assert status and 'state reset to rest' in status.message, status
    assert int(values(status)['state_resets']) >= 1
    count = poses.count()
    assert wait_for(lambda: poses.count() > count + 5, 10.0)
    for msg in poses.received():
        for pose in msg.poses:
            q = pose.orientation
            assert all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w, pose.position.x))
    assert np.all(np.abs(node.response.simulator.modal_state) < 1.0)
    # The next message is OK again.
    assert status_of(diagnostics, 'modal_response', lambda s: s.level == b'\x00')


def test_invalid_stamp_is_counted_as_invalid(ros):
    """Issue 11.9: nanosec >= 1e9 is not a time (it was counted as a future stamp)."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.convert import wrench_message
    node = response(ros)
    probe = ros.node('probe')
    pub = probe.create_publisher(WrenchStamped, 'wrench', 10)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    now = probe.get_clock().now().to_msg()
    pub.publish(wrench_message([1.0] * 6, 'Core', Time(sec=now.sec, nanosec=1500000000)))
    assert wait_for(lambda: node.counters['dropped_invalid_stamp'] == 1, 10.0)
    assert node.counters['dropped_future_stamp'] == 0


def test_flood_of_unique_frame_ids_keeps_memory_and_log_bounded(ros, processes):
    """Issue 11.4: 10,000 unique 10 kB frame ids; the node's memory and log stay bounded."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    proc = processes.start('run', 'response_node', '--ros-args', '-p',
                           f'model_file:={EXAMPLE_MODEL}', '-r', '__ns:=/flood')
    probe = ros.node('probe')
    diagnostics = Collector(probe, DiagnosticArray, '/diagnostics')
    pub = probe.create_publisher(WrenchStamped, '/flood/wrench', 100)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 30.0), processes.output(proc)

    def dropped():
        last = diagnostics.last()
        found = last and diagnostic_values(last, 'modal_response')
        return int(found['dropped_unknown_frame']) if found else -1
    assert wait_for(lambda: dropped() == 0, 20.0)
    before, log_before = rss_kb(proc.pid), len(processes.output(proc))
    from rclpy.duration import Duration
    msg = WrenchStamped()
    for i in range(10000):
        msg.header.frame_id = f'{i:06d}' + 'x' * 10000
        pub.publish(msg)
        if i % 50 == 49:
            # Batches of 50 (half the node's subscription depth), each acknowledged by its
            # reader before the next: the node's pace, whatever the machine's load.
            assert pub.wait_for_all_acked(Duration(seconds=30)), i
    # Wait until the counter stops moving (two diagnostics messages alike).
    seen = []
    assert wait_for(lambda: seen.append(dropped()) or (len(seen) > 60 and seen[-1] == seen[-60]),
                    60.0, interval=0.05)
    assert dropped() >= 5000, dropped()               # at least 50 MB of unique keys taken in
    grown = rss_kb(proc.pid) - before
    log = len(processes.output(proc)) - log_before
    assert grown < 30000, f'RSS grew by {grown} kB'     # unbounded: > 50,000 kB
    assert log < 1000000, f'{log} bytes of log'         # unbounded: 100 MB
    assert stop_process(proc) == 0, processes.output(proc)[-2000:]


def test_flood_losses_are_counted(ros):
    """Issue 11.7: a publisher faster than the node loses messages in DDS; they are counted."""
    node = response(ros)
    n = 20000
    code = f"""
import sys, time, rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from geometry_msgs.msg import WrenchStamped
rclpy.init()
node = Node('flood')
pub = node.create_publisher(WrenchStamped, 'wrench', 10)
deadline = time.monotonic() + 60
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.01)        # (polling the match)
msg = WrenchStamped()
msg.header.frame_id = 'Core'
# A loss is a gap between two messages received: the first one sets the baseline (a
# message sent before the node's reader had matched would be unseen), so the flood waits
# until the node has taken it (the test says so on stdin); the last one is kept by every
# history (the newest), and acknowledged before this process leaves.
pub.publish(msg)
print('first sent', flush=True)
assert sys.stdin.readline().strip() == 'taken'
for i in range({n} - 2):
    pub.publish(msg)
pub.publish(msg)
assert pub.wait_for_all_acked(Duration(seconds=60))
node.destroy_node()
rclpy.try_shutdown()
"""
    flood = subprocess.Popen([sys.executable, '-c', code], env=dict(os.environ), text=True,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    try:
        assert flood.stdout.readline().strip() == 'first sent', flood.stderr.read()
        assert wait_for(lambda: node.counters['accepted'] == 1, 30.0), node.counters
        flood.stdin.write('taken\n')
        flood.stdin.flush()
        assert flood.wait(timeout=180) == 0, flood.stderr.read()
    finally:
        if flood.poll() is None:
            flood.kill()
            flood.wait()

    def total():
        c = node.counters
        return c['accepted'] + c['lost'] + sum(v for k, v in c.items() if k.startswith('dropped'))
    assert wait_for(lambda: total() == n, 20.0), (total(), node.counters)
    assert node.counters['lost'] > 0                # some were lost (and counted), none unseen


def test_best_effort_wrench_publisher_is_reported(ros):
    """Issue 11.7: a sensor-data QoS publisher cannot reach the reliable subscription."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data
    response(ros)
    probe = ros.node('probe')
    diagnostics = Collector(probe, DiagnosticArray, '/diagnostics')
    probe.create_publisher(WrenchStamped, 'wrench', qos_profile_sensor_data)
    status = status_of(diagnostics, 'modal_response', lambda s: 'incompatible QoS' in s.message)
    assert status and status.level == b'\x01', status
    got = values(status)
    assert int(got['incompatible_publishers']) == 1 and int(got['incompatible_qos_events']) >= 1


# ---------------------------------------------------------------------------- graph

def test_second_node_of_the_same_name_is_reported(ros):
    """Issue 11.8: two response nodes in one namespace are detected from the graph."""
    from diagnostic_msgs.msg import DiagnosticArray
    response(ros)
    other = RosHarness()
    try:
        response(other)
        diagnostics = Collector(ros.node('probe'), DiagnosticArray, '/diagnostics')
        status = status_of(diagnostics, 'modal_response',
                           lambda s: 'other node(s) named /modal_response' in s.message)
        assert status and status.level == b'\x01'
        assert values(status)['same_name_nodes'] == '1'
    finally:
        other.close()


def test_sim_time_without_clock_says_waiting(ros):
    """Issue 11.9: use_sim_time and no /clock: WARN 'waiting for /clock', not 'running'."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from discus_ros.ros.convert import seconds_stamp
    response(ros, use_sim_time=True)
    probe = ros.node('probe')
    diagnostics = Collector(probe, DiagnosticArray, '/diagnostics')
    status = status_of(diagnostics, 'modal_response', lambda s: s.level == b'\x01')
    assert status and status.message == 'waiting for /clock (no publisher)', status.message
    clock = probe.create_publisher(Clock, '/clock', 10)
    assert wait_for(lambda: clock.get_subscription_count() > 0, 10.0)
    clock.publish(Clock(clock=seconds_stamp(3.0)))
    assert status_of(diagnostics, 'modal_response', lambda s: s.message == 'running')


def test_get_modes_answers_fifty_concurrent_callers(ros, processes):
    """
    Issue 11.5: 50 callers with a call in flight each, 92 kB answers: all answered.

    Both histories count (docs/robustness.md): the server's request history (100,
    GET_MODES_QOS) and each caller's response history, which rmw_fastrtps fills with the
    answers to every caller of the service; callers in flight together use a depth of at
    least their number (the default 10 loses answers beyond about 10 in flight).
    """
    from std_srvs.srv import Trigger
    from discus_ros.nodes.modal_server import GET_MODES_QOS
    proc = processes.start('run', 'modal_server', '--ros-args', '-r', '__ns:=/fleet')
    fleet = ros.node('fleet')
    clients = [fleet.create_client(Trigger, '/fleet/get_modes', qos_profile=GET_MODES_QOS)
               for _ in range(50)]
    assert wait_for(lambda: all(c.service_is_ready() for c in clients), 30.0), \
        processes.output(proc)
    futures = [c.call_async(Trigger.Request()) for c in clients]
    assert wait_for(lambda: all(f.done() for f in futures), 60.0), \
        f'{sum(f.done() for f in futures)} of 50 answered'
    answers = [f.result() for f in futures]
    assert all(a.success for a in answers) and len({a.message for a in answers}) == 1
    assert len(answers[0].message) > 50000
    assert stop_process(proc) == 0


# ---------------------------------------------------------------------------- processes

def test_sigint_during_fast_publication_logs_no_failure(ros, processes):
    """Issue 11.9: SIGINT while the integration thread publishes is a clean stop."""
    from geometry_msgs.msg import WrenchStamped
    loads = Collector(ros.node('probe'), WrenchStamped, '/sigint/interface_loads/Lab', 100)
    for _ in range(3):
        proc = processes.start('run', 'response_node', '--ros-args', '-p',
                               f'model_file:={EXAMPLE_MODEL}', '-p', 'rate_hz:=2000.0',
                               '-p', 'publish_rate_hz:=2000.0', '-r', '__ns:=/sigint')
        count = loads.count()
        # Publishing at 2 kHz, seen here: the signal comes in the middle of it.
        assert wait_for(lambda: loads.count() > count + 100, 60.0), processes.output(proc)
        assert stop_process(proc) == 0
        out = processes.output(proc)
        assert 'tick failed' not in out and 'Traceback' not in out, out


def _children(pid):
    path = f'/proc/{pid}/task/{pid}/children'
    with open(path) as f:
        return [int(p) for p in f.read().split()]


def _gone(pid):
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] in ('Z', 'X')
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_sigkill_of_discus_launch_takes_the_nodes_with_it(ros, processes):
    """Issue 11.9: the nodes die with their launcher (they were left orphaned)."""
    from std_srvs.srv import Trigger
    proc = processes.start('launch', '--ros-args', '-p', f'model_file:={EXAMPLE_MODEL}',
                           '-r', '__ns:=/orphans')
    probe = ros.node('probe')
    answer = ros.call(probe.create_client(Trigger, '/orphans/get_modes'), Trigger.Request(),
                      timeout=30.0)
    assert answer.success
    children = _children(proc.pid)
    assert len(children) == 2, children
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10.0)
    assert wait_for(lambda: all(_gone(c) for c in children), 30.0), children


def test_demo_uses_an_exported_domain_id(monkeypatch):
    from discus_ros.commands.demo import choose_domain
    from discus_ros.core.errors import InputError
    assert choose_domain(None, {'ROS_DOMAIN_ID': '42'}) == (42, False)
    assert choose_domain(7, {'ROS_DOMAIN_ID': '42'}) == (7, False)
    domain, private = choose_domain(None, {})
    assert private and 1 <= domain <= 100
    with pytest.raises(InputError, match='ROS_DOMAIN_ID: a ROS domain id is a whole number '
                                         'from 0 to 232'):
        choose_domain(None, {'ROS_DOMAIN_ID': '500'})


@pytest.mark.parametrize('args, needle', [
    (['--domain-id', '999'], 'from 0 to 232'), (['--force', '1e308'], 'max_force_n'),
    (['--force', 'nan'], 'finite'), (['--duration', '1e300'], 'at most 3600 s'),
])
def test_demo_refuses_absurd_values_in_one_line(args, needle):
    from conftest import discus_command
    done = subprocess.run(discus_command() + ['demo', EXAMPLE_MODEL] + args,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and needle in done.stderr, done.stderr
    assert 'Traceback' not in done.stderr
