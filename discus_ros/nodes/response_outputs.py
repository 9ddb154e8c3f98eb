"""
The publications of ``response_node``: interface loads, module poses, modal state.

:class:`ResponseOutputs` takes a node, as the :mod:`discus_ros.ros.marker_publishers` helpers
do: it creates the publishers (``interface_loads/<child>`` per interface of the
model in service, ``module_poses``, ``modal_state``, and with ``load_array``
``interface_loads_array``; reliable, volatile, depth 10; a configuration
change's new ones made ahead by :meth:`ResponseOutputs.prepare`, the old ones
destroyed after it by :meth:`ResponseOutputs.release`) and keeps each topic's
message serialized (:class:`~discus_ros.ros.cdr.SerializedMessage`): an output
rewrites its stamp and values in place and publishes the bytes, which subscribers
read as the message filled with those values, without a message object
(a third of the cost of refilling and publishing one for the loads, a quarter
for the poses). Layouts and frames: docs/ros.md ("response_node").

What an output publishes (:data:`OUTPUT_PARAMETERS`, :meth:`ResponseOutputs.configure`).
Publishing costs about 3 us per WrenchStamped and 20 us for the PoseArray of
Skylab's poses (docs/performance.md; 9 and 85 us as refilled message objects):
at a 1 kHz output the per-message cost of 11 messages is still much of what an
output costs. ``load_array`` publishes every interface load of an output in one
std_msgs/Float64MultiArray (:func:`~discus_ros.ros.convert.load_array_message`,
about 4 us, published first); ``loads_every``, ``poses_every`` and
``state_every`` publish the per-child WrenchStamped topics, the poses and the
modal state at every N-th output only (0: never), staggered so that their costs
fall on different outputs: with N = 10, the loads at outputs 0, 10, 20, ...
(counted from the node's first output), the poses at 3, 13, ...
and the state at 6, 16, ... (offsets N // 3 and 2N // 3). The defaults publish
everything at every output, as before these parameters.

The running peaks of the loads (:meth:`ResponseOutputs.publish_peaks`) go on the latched
``interface_load_peaks`` (std_msgs/Float64MultiArray, reliable, transient local, depth
1: a subscriber joining late gets the last; :func:`~discus_ros.ros.convert.load_peaks_message`),
when they changed, at most at ``load_peaks_rate_hz`` of grid time, and at least once a
second of grid time.

A model whose appendages have internal loads (a load recovery matrix, docs/fe-import.md)
also has ``internal_loads`` (std_msgs/Float64MultiArray,
:func:`~discus_ros.ros.convert.internal_loads_message`: the stamp, then every internal load),
published with the per-child loads (every ``loads_every``-th output); a model without them
has no such publisher.

A model with ``sensors:`` also has, per sensor, ``sensors/<name>`` (sensor_msgs/Imu) and
``station_odometry`` (nav_msgs/Odometry, the primary's inertial motion), published at every
``sensors_every``-th output (offset 0: with the loads, what a controller reads at the same
instant) from :class:`~discus_ros.core.control.SensorMap` of the simulator's state
(:class:`SensorOutputs`; one map per configuration, built when its topics are prepared). A
model without sensors has none of these publishers and pays nothing for them.
"""

from discus_ros.core.control import SensorMap
from discus_ros.core.frames import quaternion_left_matrices, small_rotation_quaternions
from discus_ros.ros import convert as ros_convert, sensor_messages
from discus_ros.ros.cdr import SerializedMessage
from discus_ros.ros.parameters import choice, flag, integer, Param, rate_hz
from discus_ros.ros.qos import LATCHED_QOS
from geometry_msgs.msg import PoseArray, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

#: Topic of the aggregated interface loads (``load_array``).
LOAD_ARRAY_TOPIC = 'interface_loads_array'
#: Topic of the appendages' internal loads (a model with a load recovery matrix).
INTERNAL_LOADS_TOPIC = 'internal_loads'
#: Topic of the running peaks of the interface loads (latched).
PEAKS_TOPIC = 'interface_load_peaks'
#: The peaks are published at least this often (ns of grid time), changed or not.
PEAKS_HEARTBEAT_NS = 1000000000

#: The node parameters of what an output publishes (the response node's table includes them).
OUTPUT_PARAMETERS = (
    Param('load_array', False,
          'Also publish every interface load in one std_msgs/Float64MultiArray on '
          'interface_loads_array at every output (first)', flag()),
    Param('loads_every', 1, 'Publish the interface_loads/<child> WrenchStamped topics at every '
          'N-th output (1: every output; 0: never)', integer(note='0: never')),
    Param('poses_every', 1, 'Publish module_poses at every N-th output (0: never)',
          integer(note='0: never')),
    Param('state_every', 1, 'Publish modal_state at every N-th output (0: never)',
          integer(note='0: never')),
    Param('load_peaks_rate_hz', 10.0, 'Most often the running load peaks are published on '
          'interface_load_peaks when they changed (Hz of grid time, at an output; at most '
          '10 kHz)', rate_hz(high=1e4)),
    Param('sensors_every', 1, 'Publish the sensors/<name> Imu topics and station_odometry at '
          'every N-th output (0: never; only for a model with sensors)',
          integer(note='0: never')),
    Param('output_profile', 'auto', "What an output publishes: 'full' (as the parameters "
          "say), 'lean' (interface_loads_array at every output; the per-child loads, the "
          'poses and the state every 10th output where they are asked at every one; a '
          "catch-up of 10 where it is automatic) or 'auto' (lean for outputs faster than "
          '500 Hz, else full)', choice('auto', 'full', 'lean')),
)

#: ``output_profile`` ``auto`` is lean for an output period shorter than this (ns): 500 Hz.
LEAN_BELOW_NS = 2000000
#: What the lean profile publishes every N-th output instead of at every one.
LEAN_EVERY = 10
#: The output catch-up of the lean profile where ``output_catch_up`` is automatic (0).
LEAN_CATCH_UP = 10


def output_settings(values, publish_period_ns):
    """
    Return (values in effect, profile, why) of the output parameters ``values``.

    ``full`` keeps ``values``; ``lean`` turns ``load_array`` on and the per-child loads, the
    poses and the state asked at every output (``*_every`` 1) to every :data:`LEAN_EVERY`-th
    (staggered), and an automatic catch-up (0) to :data:`LEAN_CATCH_UP`; a value set
    otherwise (0: never, or every N-th) is kept. ``auto`` is lean for outputs faster than
    every :data:`LEAN_BELOW_NS`: what a 1 kHz output needs on two cores (docs/performance.md,
    "1 kHz output"; the lean values are those of config/response_1khz.yaml).
    """
    asked = values['output_profile']
    lean = asked == 'lean' or (asked == 'auto' and publish_period_ns < LEAN_BELOW_NS)
    rate = f'{1e9 / publish_period_ns:g} Hz outputs'
    if not lean:
        return dict(values), 'full', ('asked' if asked == 'full' else f'auto: {rate}')
    out = dict(values)
    out['load_array'] = True
    for name in ('loads_every', 'poses_every', 'state_every'):
        if int(values[name]) == 1:
            out[name] = LEAN_EVERY
    if 'output_catch_up' in values and int(values['output_catch_up']) == 0:
        out['output_catch_up'] = LEAN_CATCH_UP
    return out, 'lean', ('asked' if asked == 'lean' else f'auto: {rate}')


#: Topic of the primary module's inertial motion (nav_msgs/Odometry), with ``sensors:``.
ODOMETRY_TOPIC = 'station_odometry'
#: Prefix of the sensor topics (sensor_msgs/Imu), ``sensors/<name>``.
SENSOR_PREFIX = 'sensors/'


class ResponseOutputs:
    """
    Publishers of a response and the serialized messages they rewrite.

    Parameters
    ----------
    node : rclpy.node.Node
        Node the publishers belong to.
    qos : int or QoSProfile
        QoS of every output topic.
    create, destroy : callable, optional
        ``create(msg_type, topic, qos)`` -> publisher and ``destroy(publisher)``
        (default: the node's ``create_publisher``, ``destroy_publisher``; the
        managed nodes pass their lifecycle publishers').

    """

    def __init__(self, node, qos=10, create=None, destroy=None):
        self._node = node
        self._qos = qos
        self._create = create or node.create_publisher
        self._destroy = destroy or node.destroy_publisher
        self._load_pubs = {}
        self._loads = []            # (publisher, SerializedMessage) per child, in order
        self._pose_pub = self._create(PoseArray, 'module_poses', qos)
        self._state_pub = self._create(Float64MultiArray, 'modal_state', qos)
        self._pose_frame = ''
        self._poses = None          # made at the first output (the number of poses)
        self._state = None          # the same (the state's size)
        self._children = set()
        self._interfaces = []       # the installed model's children, in order
        self._array_pub = None
        self._array = None
        self._every = (1, 1, 1)     # loads, poses, state
        self._count = 0             # outputs published
        self._peaks_pub = self._create(Float64MultiArray, PEAKS_TOPIC, LATCHED_QOS)
        self._peaks_period_ns = 100000000
        self._peaks_last_ns = None  # grid time of the last peaks published
        self._sensors = SensorOutputs(node, qos, self._create, self._destroy)
        self._sensors_every = 1
        self._internal_pub = None   # made for the first model with internal loads
        self._internal = None       # the serialized message of the model in service

    def configure(self, values):
        """
        Choose what an output publishes from the values of :data:`OUTPUT_PARAMETERS`.

        ``values`` is a mapping with (at least) those names. Call it where outputs
        are not being published (the node: under its lock): turning ``load_array``
        on creates the ``interface_loads_array`` publisher, off destroys it.
        """
        self._every = (int(values['loads_every']), int(values['poses_every']),
                       int(values['state_every']))
        self._peaks_period_ns = max(1, int(round(1e9 / values['load_peaks_rate_hz'])))
        self._sensors_every = int(values['sensors_every'])
        if values['load_array'] and self._array_pub is None:
            self._array_pub = self._create(Float64MultiArray, LOAD_ARRAY_TOPIC, self._qos)
            self._array = load_array_serialized(self._interfaces)
        elif not values['load_array'] and self._array_pub is not None:
            self._destroy(self._array_pub)
            self._array_pub = self._array = None

    def prepare(self, model):
        """Create the load publishers ``model`` needs and that do not exist yet (no message)."""
        for child in model.interface_names:
            if child not in self._load_pubs:
                self._load_pubs[child] = self._create(
                    WrenchStamped, f'interface_loads/{child}', self._qos)
        if model.n_internal_rows and self._internal_pub is None:
            self._internal_pub = self._create(Float64MultiArray, INTERNAL_LOADS_TOPIC,
                                              self._qos)
        self._sensors.prepare(model)

    def install(self, model):
        """
        Follow a model: its load publishers (made if missing), fresh messages.

        Publishers of interfaces the model lacks are kept until :meth:`release` (a
        configuration change installs on the integration thread; the executor releases).
        """
        self.prepare(model)
        zero = ros_convert.nanoseconds_stamp(0)
        self._loads = [(self._load_pubs[c],
                        SerializedMessage(ros_convert.wrench_message([0.0] * 6, c, zero), 6))
                       for c in model.interface_names]
        self._pose_frame = model.pose_frame_id
        self._poses = self._state = None
        self._children = set(model.interface_names)
        self._interfaces = list(model.interface_names)
        if self._array_pub is not None:
            self._array = load_array_serialized(self._interfaces)
        self._internal = None
        if model.n_internal_rows:
            msg = ros_convert.internal_loads_message(model.internal_load_names, zero)
            self._internal = SerializedMessage(msg, len(msg.data), stamped=False)
        self._sensors.install(model)

    def release(self, keep=()):
        """Destroy the load publishers of interfaces neither installed nor in ``keep``."""
        wanted = self._children | set(keep)
        for child in set(self._load_pubs) - wanted:
            self._destroy(self._load_pubs.pop(child))
        self._sensors.release()

    @property
    def sensors(self):
        """Return the :class:`SensorOutputs` (the sensor topics of the model in service)."""
        return self._sensors

    @property
    def children(self):
        """Return the children whose load topics exist (sorted)."""
        return sorted(self._load_pubs)

    def publish(self, sim, time_ns):
        """Publish the outputs of ``sim`` (a ResponseSimulator of the model) at ``time_ns``."""
        count, self._count = self._count, self._count + 1
        loads_every, poses_every, state_every = self._every
        sec, nanosec = divmod(int(time_ns), 1000000000)
        loads = sim.interface_load_array()
        if self._array_pub is not None:
            array = self._array
            array.put((sec, nanosec))       # data[0], data[1]: the stamp
            array.put(loads, 2)
            self._array_pub.publish(array.data())
        if loads_every and count % loads_every == 0:
            for (pub, wrench), values in zip(self._loads, loads):
                wrench.stamp(sec, nanosec)
                wrench.put(values)
                pub.publish(wrench.data())
            internal = self._internal
            if internal is not None:
                internal.put((sec, nanosec))
                internal.put(sim.internal_load_array(), 2)
                self._internal_pub.publish(internal.data())
        if poses_every and count % poses_every == poses_every // 3:
            positions, quaternions = sim.pose_arrays()
            block = np.concatenate((positions, quaternions), axis=1)   # a Pose: 7 float64
            poses = self._poses
            if poses is None or poses.doubles_count != block.size:
                poses = self._poses = SerializedMessage(ros_convert.pose_array_message(
                    positions, quaternions, self._pose_frame, ros_convert.nanoseconds_stamp(0)),
                    block.size)
            poses.stamp(sec, nanosec)
            poses.put(block)
            self._pose_pub.publish(poses.data())
        if state_every and count % state_every == 2 * state_every // 3:
            values = sim.modal_state
            state = self._state
            if state is None or state.doubles_count != values.size:
                state = self._state = SerializedMessage(ros_convert.state_message(values),
                                                        values.size, stamped=False)
            state.put(values)
            self._state_pub.publish(state.data())
        sensors_every = self._sensors_every
        if sensors_every and self._sensors.active and count % sensors_every == 0:
            self._sensors.publish(sim, ros_convert.nanoseconds_stamp(time_ns))

    def publish_peaks(self, peaks, time_ns, force=False):
        """
        Publish ``peaks`` (a LoadPeaks) if they changed, at most once a peaks period.

        ``time_ns`` is the grid time of the output they go with. Unchanged, they are
        published once a second of grid time all the same (their ``through`` time says
        how current they are); ``force`` publishes at once.
        """
        last = self._peaks_last_ns
        since = None if last is None or time_ns < last else time_ns - last
        if not (force or since is None or since >= PEAKS_HEARTBEAT_NS
                or peaks.changed and since >= self._peaks_period_ns):
            return False
        peaks.changed = False
        self._peaks_last_ns = int(time_ns)
        self._peaks_pub.publish(ros_convert.load_peaks_message(
            peaks.children, peaks.values, peaks.times_ns, peaks.start_ns, peaks.through_ns))
        return True


class SensorOutputs:
    """
    The ``sensors/<name>`` Imu publishers and ``station_odometry`` of a model with sensors.

    The publishers of a model's sensors are made by :meth:`prepare` (a configuration
    change's ahead of its swap) and kept while a model in service or prepared has that
    sensor (:meth:`release`); the :class:`~discus_ros.core.control.SensorMap` of each
    model is built once, by :meth:`prepare` (the executor, not the integration thread).
    """

    def __init__(self, node, qos, create, destroy):
        self._qos, self._create, self._destroy = qos, create, destroy
        self._pubs = {}             # sensor name -> publisher
        self._odometry = None
        self._maps = {}             # id(model) -> (model, SensorMap), the last few
        self._map = None            # of the model in service (None: no sensors)
        self._messages = []         # (publisher, Imu) per sensor read, in order
        self._odometry_msg = None
        self._prepared = set()      # the sensors of the model prepared last
        self._base = self._left = None  # identity quaternions and their left matrices

    @property
    def active(self):
        """Return whether the model in service has sensors to publish."""
        return self._map is not None

    @property
    def topics(self):
        """Return the sensor names whose topics exist (sorted)."""
        return sorted(self._pubs)

    def _sensor_map(self, model):
        if not model.station.sensors:
            return None
        found = self._maps.get(id(model))
        if found is None or found[0] is not model:
            if len(self._maps) >= 4:
                self._maps.pop(next(iter(self._maps)))
            found = self._maps[id(model)] = (model, SensorMap(model))
        return found[1]

    def prepare(self, model):
        """Build the sensor map of ``model`` and create the publishers it needs."""
        sensors = self._sensor_map(model)
        if sensors is None:
            self._prepared = set()
            return
        for s in sensors.sensors:
            if s.name not in self._pubs:
                self._pubs[s.name] = self._create(Imu, SENSOR_PREFIX + s.name, self._qos)
        self._prepared = {s.name for s in sensors.sensors}
        if self._odometry is None:
            self._odometry = self._create(Odometry, ODOMETRY_TOPIC, self._qos)

    def install(self, model):
        """Follow ``model``: its sensor map and messages (the publishers made if missing)."""
        self.prepare(model)
        self._map = sensors = self._sensor_map(model)
        if sensors is None:
            self._messages, self._odometry_msg = [], None
            return
        zero = ros_convert.nanoseconds_stamp(0)
        rest = ([0.0, 0.0, 0.0, 1.0], [0.0] * 3, [0.0] * 3)
        self._messages = [(self._pubs[s.name], sensor_messages.imu_message(s.name, *rest, zero))
                          for s in sensors.sensors]
        self._odometry_msg = sensor_messages.odometry_message(
            sensors.primary, [0.0] * 3, [0.0, 0.0, 0.0, 1.0], [0.0] * 3, [0.0] * 3, zero)

    def release(self):
        """Destroy the publishers of sensors neither in service nor prepared (and odometry)."""
        wanted = set(self._prepared)
        if self._map is not None:
            wanted |= {s.name for s in self._map.sensors}
        for name in set(self._pubs) - wanted:
            self._destroy(self._pubs.pop(name))
        if not wanted and self._map is None and self._odometry is not None:
            self._destroy(self._odometry)
            self._odometry = None

    def publish(self, sim, stamp):
        """Publish what the sensors of the model in service read in ``sim``'s state."""
        # SensorMap.read's values, its rows applied once and every quaternion in one call
        # (a tenth of the cost of the per-sensor readings).
        sensors = self._map
        x, v = sim.modal_coordinates()
        out = sensors.values(x, v, sim.held_input)
        count = len(sensors.sensors)
        rows = out[:9 * count].reshape(count, 3, 3)     # per sensor: attitude, rate, accel.
        primary = out[9 * count:]
        if self._left is None or self._left.shape[0] != count + 1:
            self._base = np.tile([0.0, 0.0, 0.0, 1.0], (count + 1, 1))
            self._left = quaternion_left_matrices(self._base)
        quats = small_rotation_quaternions(
            self._base, np.concatenate([rows[:, 0], primary[None, 3:6]]), self._left)
        for (pub, msg), row, quat in zip(self._messages, rows, quats):
            pub.publish(sensor_messages.fill_imu_message(msg, quat, row[1], row[2], stamp))
        self._odometry.publish(sensor_messages.fill_odometry_message(
            self._odometry_msg, primary[0:3], quats[count], primary[6:9], primary[9:12], stamp))


def load_array_serialized(children):
    """Return the serialized ``interface_loads_array`` message of ``children`` (loads zero)."""
    msg = ros_convert.load_array_message(children, ros_convert.nanoseconds_stamp(0))
    return SerializedMessage(msg, len(msg.data), stamped=False)
