"""
In-process response nodes with the probes the node tests drive them with.

``Station``: the example station on simulated time, the test's /clock, a wrench publisher
and the interface loads and poses received. ``SimStation``: Skylab on simulated time at the
grid ``DT``, with the docking, undocking and joint-state publishers and the captured loads
of ``Rescue_CSM`` (``CAPTURE`` a closing velocity). ``wall_clock_node``: a node on the
system clock. ``Recorder`` stores the messages of one topic by stamp (``array_stamp`` reads
an ``interface_loads_array``'s), ``record_stamps`` the stamps of a WrenchStamped topic.
"""

import threading

from conftest import EXAMPLE_MODEL, wait_for
from repo_paths import SKYLAB


class Station:
    """In-process response node on simulated time, with the test's /clock and probes."""

    def __init__(self, ros, **params):
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSProfile
        from geometry_msgs.msg import PoseArray, WrenchStamped
        from rosgraph_msgs.msg import Clock
        from discus_ros.nodes.response_node import ResponseNode
        params.setdefault('model_file', EXAMPLE_MODEL)
        params.setdefault('use_sim_time', True)
        self.ros = ros
        self.node = ros.add(ResponseNode(
            context=ros.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]))
        self.probe = ros.node('probe')
        self.clock_pub = self.probe.create_publisher(Clock, '/clock', QoSProfile(depth=10))
        self.wrench_pub = self.probe.create_publisher(WrenchStamped, 'wrench', 10)
        self.loads, self.poses = {}, []
        self._lock = threading.Lock()
        for child in self.node.model.interface_names:
            self.probe.create_subscription(
                WrenchStamped, f'interface_loads/{child}',
                lambda msg, c=child: self._store(c, msg), 10)
        self.probe.create_subscription(PoseArray, 'module_poses', self.poses.append, 10)
        self.now_ns = 0
        assert wait_for(lambda: self.wrench_pub.get_subscription_count() > 0, 10.0)

    def _store(self, child, msg):
        with self._lock:
            self.loads[child] = msg

    def load(self, child):
        """Return the last interface load of ``child`` as (stamp ns, (6,))."""
        from discus_ros.ros.convert import stamp_nanoseconds, wrench_from_message
        with self._lock:
            msg = self.loads[child]
        return stamp_nanoseconds(msg.header.stamp), wrench_from_message(msg)[1]

    def advance_to(self, seconds):
        """Publish /clock = ``seconds`` and wait until the node has ticked at that time."""
        from rosgraph_msgs.msg import Clock
        from discus_ros.ros.convert import seconds_stamp
        self.now_ns = int(round(seconds * 1e9))
        self.clock_pub.publish(Clock(clock=seconds_stamp(seconds)))
        assert wait_for(lambda: self.node.last_tick_ns == self.now_ns, 10.0), \
            f'no tick at t = {seconds} s'

    def send(self, frame, wrench, stamp_s=None):
        """Publish a wrench (stamped with the current simulated time unless told)."""
        from discus_ros.ros.convert import seconds_stamp, wrench_message
        stamp = seconds_stamp(self.now_ns * 1e-9 if stamp_s is None else stamp_s)
        self.wrench_pub.publish(wrench_message(wrench, frame, stamp))

    def wait_accepted(self, count):
        assert wait_for(lambda: self.node.counters['accepted'] >= count, 10.0)


def record_stamps(probe, topic):
    """Subscribe ``probe`` to a WrenchStamped topic; return the list its stamps (ns) go to."""
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.convert import stamp_nanoseconds
    stamps = []
    probe.create_subscription(WrenchStamped, topic,
                              lambda msg: stamps.append(stamp_nanoseconds(msg.header.stamp)), 100)
    return stamps


def wall_clock_node(ros, **params):
    """Return an in-process response node on the system clock (example model)."""
    from rclpy.parameter import Parameter
    from discus_ros.nodes.response_node import ResponseNode
    params.setdefault('model_file', EXAMPLE_MODEL)
    return ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()]))


DT = 0.005                       # s: the grid of the node (200 Hz) and of the scenario
CAPTURE = [-0.03, 0.0, 0.0, 0.0, 0.0, 0.0]


class SimStation:
    """An in-process response node on Skylab and simulated time, with the test's probes."""

    def __init__(self, ros, **params):
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from rclpy.parameter import Parameter
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from discus_ros.nodes.response_node import ResponseNode
        params.setdefault('model_file', SKYLAB)
        params.setdefault('use_sim_time', True)
        params.setdefault('rate_hz', 1.0 / DT)
        self.node = ros.add(ResponseNode(context=ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()]))
        self.probe = ros.node('probe')
        self.clock_pub = self.probe.create_publisher(Clock, '/clock', 10)
        self.dock_pub = self.probe.create_publisher(TwistStamped, 'dock', 10)
        self.undock_pub = self.probe.create_publisher(String, 'undock', 10)
        self.joint_pub = self.probe.create_publisher(JointState, 'joint_states', 10)
        self.wrench_pub = self.probe.create_publisher(WrenchStamped, 'wrench', 10)
        self._lock = threading.Lock()
        self.captured = []
        self.capture_sub = self.probe.create_subscription(
            WrenchStamped, 'interface_loads/Rescue_CSM', self._store, 1000)
        self.now_ns = 0
        for pub in (self.clock_pub, self.dock_pub, self.undock_pub, self.joint_pub,
                    self.wrench_pub):
            assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0), pub.topic_name

    def _store(self, msg):
        from discus_ros.ros.convert import stamp_nanoseconds, wrench_from_message
        with self._lock:
            self.captured.append((stamp_nanoseconds(msg.header.stamp),
                                  wrench_from_message(msg)[1]))

    def loads(self):
        """Return {stamp ns: (6,)} of interface_loads/Rescue_CSM received."""
        with self._lock:
            return dict(self.captured)

    def advance_to(self, seconds):
        """Publish /clock = ``seconds`` and wait until the node has ticked at that time."""
        from rosgraph_msgs.msg import Clock
        from discus_ros.ros.convert import seconds_stamp
        self.now_ns = int(round(seconds * 1e9))
        self.clock_pub.publish(Clock(clock=seconds_stamp(seconds)))
        assert wait_for(lambda: self.node.last_tick_ns == self.now_ns, 10.0), \
            f'no tick at t = {seconds} s'

    def dock(self, vehicle, velocity, stamp_s=0.0):
        from discus_ros.ros.convert import seconds_stamp, twist_message
        self.dock_pub.publish(twist_message(velocity, vehicle, seconds_stamp(stamp_s)))

    def joints(self, names, positions, velocities=()):
        from discus_ros.ros.convert import joint_state_message
        self.joint_pub.publish(joint_state_message(names, positions, velocities))

    def settled(self):
        """Wait until no change is pending nor prepared (each applied or refused)."""
        live = self.node.response.live
        run = self.node.response
        assert wait_for(lambda: live.pending is None and run.change_due_ns is None, 60.0)


class Recorder:
    """Messages of one topic by stamp (ns), from the probe node."""

    def __init__(self, probe, msg_type, topic, stamp_of):
        self.by_stamp = {}
        self._lock = threading.Lock()
        self._stamp_of = stamp_of
        probe.create_subscription(msg_type, topic, self._store, 100)

    def _store(self, msg):
        with self._lock:
            self.by_stamp[self._stamp_of(msg)] = msg

    def stamps(self):
        with self._lock:
            return sorted(self.by_stamp)


def array_stamp(msg):
    from discus_ros.ros.convert import load_array_from_message
    return load_array_from_message(msg)[2]
