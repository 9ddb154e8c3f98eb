"""
Joint states out of range never stop the response node (its own process, as deployed).

Before, a joint_states position of 1e300 (or 1000) rad made the node stop publishing and
grow by 50-80 MB/s until MemoryError (a step of 1e300 rad in sub-steps of 0.0175 rad). Now
a position beyond 1e9 rad or a velocity beyond 10 rad/s is dropped and counted
(``dropped_joint_out_of_range``) with a warning at most once a second, a large position
within the bound is an angle (wrapped, a step of at most half a turn), and the node goes on
publishing at its rate in bounded memory.
"""

import os
import time

from conftest import Collector, diagnostic_values, wait_for

#: A body and an array on the x axis, the array articulated about x (two_bodies_harness).
MODEL = """name: body and array
modules:
  - {name: A, mass: 1000.0, center_of_mass: [0, 0, 0], inertia: [3000.0, 2000.0, 2000.0, 0, 0, 0]}
appendages:
  - name: W
    parent: A
    mount: {position: [0, 0, 0]}
    mass: 50.0
    center_of_mass: [4.0, 0, 0]
    inertia: [400.0, 1200.0, 1200.0, 0, 0, 0]
    articulation: {axis: [1.0, 0.0, 0.0]}
    modes: {frequencies_hz: [20.0], labels: [Twisting], participation: [[0, 0, 0, 16.0, 0, 0]]}
"""


def rss_mb(pid):
    with open(f'/proc/{pid}/status') as f:
        return next(int(line.split()[1]) for line in f if line.startswith('VmRSS:')) / 1024


def test_joint_states_out_of_range_keep_the_node_publishing(ros, processes, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from discus_ros.ros.convert import joint_state_message
    model = tmp_path / 'model.yaml'
    model.write_text(MODEL)
    proc = processes.start('run', 'response_node', '--ros-args', '-p', f'model_file:={model}',
                           '-p', 'publish_rate_hz:=20.0', '-p', 'rate_hz:=200.0')
    probe = ros.node('joint_peer')
    loads = Collector(probe, WrenchStamped, '/interface_loads/W')
    diagnostics = Collector(probe, DiagnosticArray, '/diagnostics')
    joints = probe.create_publisher(JointState, '/joint_states', 10)
    assert wait_for(lambda: joints.get_subscription_count() > 0, 20.0), processes.output(proc)
    assert wait_for(lambda: loads.count() >= 2, 20.0), processes.output(proc)

    def counters():
        msg = diagnostics.last()
        values = msg and diagnostic_values(msg, 'response')
        return {k: int(v) for k, v in values.items() if v.lstrip('-').isdigit()} \
            if values else {}

    rss = rss_mb(proc.pid)
    start = time.monotonic()
    bad = [([1e300], []), ([-1e300], []), ([0.1], [1e4]), ([0.1], [-1e300]), ([2e9], [])]
    sent = 0
    while time.monotonic() - start < 3.0:          # a flood of bad joint states, 3 s long
        for positions, velocities in bad:
            joints.publish(joint_state_message(['W'], positions, velocities))
            sent += 1
        before = loads.count()
        assert wait_for(lambda: loads.count() > before, 10.0), 'the node stopped publishing'
    assert wait_for(lambda: counters().get('dropped_joint_out_of_range', 0) >= len(bad), 10.0)
    assert counters().get('configuration_changes') == 0
    # A large position within the bound is an angle: a step of at most half a turn.
    joints.publish(joint_state_message(['W'], [1000.0], []))
    assert wait_for(lambda: counters().get('configuration_changes') == 1, 60.0), \
        processes.output(proc)[-3000:]
    before = loads.count()
    assert wait_for(lambda: loads.count() > before + 5, 10.0)
    assert proc.poll() is None
    assert rss_mb(proc.pid) - rss < 50.0
    # Throttled: at most one warning a second per message kind (5 kinds, about 3 s).
    out = processes.output(proc)
    warnings = [line for line in out.splitlines() if 'dropped: position' in line]
    elapsed = time.monotonic() - start
    assert 1 <= len(warnings) <= len(bad) * (elapsed + 2), (sent, len(warnings))
    assert sent > 10 * len(warnings)
    assert 'Traceback' not in out and os.path.exists(f'/proc/{proc.pid}')


def test_modal_server_follows_joints_as_angles_and_drops_out_of_range(ros, tmp_path):
    import math
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger
    from discus_ros.nodes.modal_server import ModalServer
    from discus_ros.ros.convert import joint_state_message
    model = tmp_path / 'model.yaml'
    model.write_text(MODEL)
    server = ros.add(ModalServer(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=str(model))]))
    probe = ros.node('joint_peer')
    joints = probe.create_publisher(JointState, '/joint_states', 10)
    get_modes = probe.create_client(Trigger, '/get_modes')
    assert wait_for(lambda: joints.get_subscription_count() > 0, 20.0)
    for position in (1e300, -1e300, 2e9, math.inf):
        joints.publish(joint_state_message(['W'], [position]))
    assert wait_for(lambda: server.dropped_joints == 4, 10.0)
    assert server.get_parameter('configuration').value == ''
    # 1000 rad is the angle 1000 - 159 (2 pi): followed there, and answered.
    joints.publish(joint_state_message(['W'], [1000.0]))
    want = 1000.0 - 159 * 2 * math.pi
    assert wait_for(lambda: server.get_parameter('configuration').value.startswith(
        'angle:W='), 30.0)
    got = float(server.get_parameter('configuration').value.split('=')[1])
    assert abs(got - want) < 1e-9
    assert wait_for(lambda: server.snapshot.configuration.angle('W') == got, 30.0)
    assert ros.call(get_modes, Trigger.Request()).success
    # The same angle a turn later: within the step, nothing changes.
    joints.publish(joint_state_message(['W'], [1000.0 + 2 * math.pi]))
    joints.publish(joint_state_message(['W'], [1e300]))
    assert wait_for(lambda: server.dropped_joints == 5, 10.0)
    assert server.get_parameter('configuration').value == f'angle:W={got!r}'
