"""
``discus replay``: a bag recorded by ``discus simulate --bag`` drives a response node again.

A response node runs in-process on the system clock; ``discus replay`` runs as a real
subprocess (cross-process discovery) and publishes the bag's wrenches; the node's
interface loads must settle to the final loads of the offline run that recorded the bag
(heavy damping, so that the transient has died out well within the run). Every wait is
on a condition with a timeout. The plan (spacing, rate, republication of held wrenches)
is checked without ROS, and the recorded modal_state's layout against
:func:`discus_ros.ros.convert.state_message`.
"""

import glob
import json
import os
import threading

from conftest import EXAMPLE_MODEL, stop_process, wait_for
from discus_ros.cli import main as cli_main
from discus_ros.history.replay import replay_plan
from discus_ros.recording import read_wrenches
import numpy as np
import rosbags  # noqa: F401 - the bag extra is installed by the test command, never skipped

FORCE = [400.0, -250.0, 600.0, 0.0, 0.0, 0.0]     # N at the docking port
DAMPING = 0.7          # the lowest mode (0.5 Hz) decays as exp(-2.2 t): 1e-3 after 3 s


def record(tmp_path, capsys, *args):
    """Run ``discus simulate ... --bag DIR --json``; return (bag, the JSON document)."""
    bag = str(tmp_path / 'bag')
    assert cli_main(['simulate', EXAMPLE_MODEL, *map(str, args), '--bag', bag, '--json']) == 0
    return bag, json.loads(capsys.readouterr().out)


def test_plan_keeps_the_recorded_spacing_and_holds_wrenches():
    one, two, zero = np.ones(6), 2 * np.ones(6), np.zeros(6)
    messages = [(1_000_000_000, 'A', one), (1_300_000_000, 'B', two),
                (1_500_000_000, 'A', zero)]
    plan = replay_plan(messages, 1_000_000_000, 1_800_000_000, rate=2.0, hold_ns=0)
    assert [(t, f, v.tolist()) for t, f, v in plan] == [
        (0, 'A', one.tolist()), (150_000_000, 'B', two.tolist()),
        (250_000_000, 'A', zero.tolist())]
    held = replay_plan(messages, 1_000_000_000, 1_800_000_000, rate=1.0, hold_ns=200_000_000)
    assert [(t // 1_000_000, f) for t, f, _ in held] == [
        (0, 'A'), (200, 'A'), (300, 'B'), (400, 'A'), (500, 'A'), (500, 'B'), (700, 'B')]
    # A held wrench is republished with its own value; a zero wrench is not held.
    assert [v.tolist() for t, f, v in held if f == 'A'] == [one.tolist()] * 3 + [zero.tolist()]


def test_recorded_modal_state_has_the_layout_of_ros_convert(tmp_path, capsys):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from discus_ros.ros import convert as ros_convert
    bag, _ = record(tmp_path, capsys, '--wrench', 'Core=0,0,0,0,0,3', '--duration', '0.1')
    with open(glob.glob(os.path.join(bag, '*.mcap'))[0], 'rb') as f:
        states = [d for _, ch, _, d in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
            if ch.topic == '/modal_state']
    assert len(states) == 10                    # one per sample: 0.01 s steps to 0.1 s
    for state in states:
        want = ros_convert.state_message(np.asarray(state.data)).layout
        got = state.layout
        assert [(d.label, d.size, d.stride) for d in got.dim] == [
            (d.label, d.size, d.stride) for d in want.dim]
        assert got.data_offset == want.data_offset == 0


class Loads:
    """The latest interface load of every child of a node, thread-safe."""

    def __init__(self, probe, children):
        from geometry_msgs.msg import WrenchStamped
        self._lock = threading.Lock()
        self.latest = {}
        for child in children:
            probe.create_subscription(WrenchStamped, f'interface_loads/{child}',
                                      lambda msg, c=child: self._store(c, msg), 10)

    def _store(self, child, msg):
        from discus_ros.ros.convert import wrench_from_message
        with self._lock:
            self.latest[child] = wrench_from_message(msg)[1]

    def get(self):
        """Return child -> (6,) loads received last."""
        with self._lock:
            return dict(self.latest)


def test_replayed_bag_drives_the_node_to_the_offline_loads(ros, processes, tmp_path, capsys):
    from rclpy.parameter import Parameter
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.nodes.response_node import ResponseNode
    bag, doc = record(tmp_path, capsys, '--wrench', 'docking_port=' + ','.join(map(str, FORCE)),
                      '--duration', '6', '--dt', '0.05', '--damping', DAMPING)
    offline = {c: np.array(w['force'] + w['torque']) for c, w in doc['interface_loads'].items()}
    scale = max(np.abs(w).max() for w in offline.values())
    assert scale > 10.0                                     # the check is not vacuous
    node = ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL), Parameter('damping_ratio', value=DAMPING),
        Parameter('rate_hz', value=200.0), Parameter('publish_rate_hz', value=20.0)]))
    assert sorted(node.model.interface_names) == sorted(offline)
    probe = ros.node('replay_probe')
    loads = Loads(probe, offline)
    received = []
    probe.create_subscription(WrenchStamped, 'wrench', received.append, 100)

    proc = processes.start('replay', bag, '--wait', '20')

    def settled():
        got = loads.get()
        return len(got) == len(offline) and all(
            np.abs(got[c] - w).max() < 2e-3 * scale for c, w in offline.items())
    # Within the 6 s the replay holds the wrench; the station settles after about 3 s.
    assert wait_for(settled, 30.0, 0.02), \
        {c: (loads.get().get(c), w) for c, w in offline.items()}
    assert wait_for(lambda: proc.poll() is not None, 30.0), processes.output(proc)
    assert proc.returncode == 0, processes.output(proc)
    out = processes.output(proc)
    assert '1 wrench messages at 1 frames' in out and 'published on /wrench' in out
    # The recorded wrench, republished every 0.1 s with stamps 0.1 s apart (re-based; the
    # probe may have matched the replay a little after the node did).
    assert {m.header.frame_id for m in received} == {'docking_port'}
    assert {(m.wrench.force.x, m.wrench.force.y, m.wrench.force.z) for m in received} == {
        tuple(FORCE[:3])}
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in received]
    assert 50 <= len(received) <= 61 and set(np.diff(stamps)) == {100_000_000}


def test_replay_rate_topic_and_remap(ros, processes, tmp_path, capsys):
    from geometry_msgs.msg import WrenchStamped
    history = tmp_path / 'h.csv'
    history.write_text('time,fx,fy,fz,mx,my,mz\n0,1,0,0,0,0,0\n0.2,2,0,0,0,0,0\n'
                       '0.3,2,0,0,0,0,0\n')
    scenario = tmp_path / 's.yaml'
    scenario.write_text('events:\n'
                        '  - {time: 0.1, wrench: {frame: Lab, value: [0, 5, 0, 0, 0, 0], '
                        'until: 0.4}}\n'
                        f'  - {{time: 0.2, wrench: {{frame: Core, file: {history}, '
                        'interpolation: held}}\n')
    bag, _ = record(tmp_path, capsys, '--scenario', scenario, '--duration', '0.6')
    messages, start, end = read_wrenches(bag)
    assert [(t // 1_000_000, f, v[:2].tolist()) for t, f, v in messages] == [
        (100, 'Lab', [0, 5]), (200, 'Core', [1, 0]), (400, 'Lab', [0, 0]),
        (400, 'Core', [2, 0]), (500, 'Core', [0, 0])]
    assert (start, end) == (10_000_000, 600_000_000)      # the first and last samples
    probe = ros.node('rate_probe')
    received = []
    probe.create_subscription(WrenchStamped, '/elsewhere/wrench', received.append, 100)
    proc = processes.start('replay', bag, '--rate', '2', '--hold', '0', '--topic', '/wrench',
                           '--ros-args', '-r', 'wrench:=/elsewhere/wrench')
    assert wait_for(lambda: proc.poll() is not None, 30.0), processes.output(proc)
    assert proc.returncode == 0, processes.output(proc)
    assert wait_for(lambda: len(received) == 5, 10.0), len(received)
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in received]
    assert [s - stamps[0] for s in stamps] == [0, 50_000_000, 150_000_000, 150_000_000,
                                               200_000_000]       # spacing / 2
    assert [m.header.frame_id for m in received] == ['Lab', 'Core', 'Lab', 'Core', 'Core']


def test_replay_stops_on_sigint_and_refuses_a_bag_without_the_topic(ros, processes, tmp_path,
                                                                    capsys):
    from geometry_msgs.msg import WrenchStamped
    bag, _ = record(tmp_path, capsys, '--wrench', 'Core=1,0,0,0,0,0', '--duration', '60',
                    '--dt', '1')
    received = []
    ros.node('stop_probe').create_subscription(WrenchStamped, 'wrench', received.append, 10)
    proc = processes.start('replay', bag)
    assert wait_for(lambda: received, 20.0), processes.output(proc)     # it is running
    assert stop_process(proc) == 0
    assert '(stopped)' in processes.output(proc)
    assert cli_main(['replay', bag, '--topic', 'module_poses']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'is geometry_msgs/msg/PoseArray, expected' in err[0]
