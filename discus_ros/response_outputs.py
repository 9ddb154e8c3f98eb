"""
The publications of ``response_node``: interface loads, module poses, modal state.

:class:`ResponseOutputs` takes a node, as the :mod:`discus_ros.markers` helpers
do: it creates the publishers (``interface_loads/<child>`` per interface of the
model in service, ``module_poses``, ``modal_state``, and with ``load_array``
``interface_loads_array``; reliable, volatile, depth 10; a configuration
change's new ones made ahead by :meth:`ResponseOutputs.prepare`, the old ones
destroyed after it by :meth:`ResponseOutputs.release`) and keeps one message
per topic, refilled at each output (rclpy copies a message when it is
published, and refilling costs about a tenth of building one). Layouts and
frames: docs/ros.md ("response_node").

What an output publishes (:data:`OUTPUT_PARAMETERS`, :meth:`ResponseOutputs.configure`).
Publishing costs about 10 us per WrenchStamped, 65 us for the PoseArray of
Skylab's 24 poses and 25 us for its modal state (docs/performance.md): at a 1 kHz
output the per-message Python cost of 11 messages is most of what an output
costs. ``load_array`` publishes every interface load of an output in one
std_msgs/Float64MultiArray (:func:`~discus_ros.ros_convert.load_array_message`,
about 10 us, published first); ``loads_every``, ``poses_every`` and
``state_every`` publish the per-child WrenchStamped topics, the poses and the
modal state at every N-th output only (0: never), staggered so that their costs
fall on different outputs: with N = 10, the loads at outputs 0, 10, 20, ...
(counted from the node's first output), the poses at 3, 13, ...
and the state at 6, 16, ... (offsets N // 3 and 2N // 3). The defaults publish
everything at every output, as before these parameters.
"""

from discus_ros import ros_convert
from discus_ros.node_params import flag, integer, Param
from geometry_msgs.msg import PoseArray, WrenchStamped
from std_msgs.msg import Float64MultiArray

#: Topic of the aggregated interface loads (``load_array``).
LOAD_ARRAY_TOPIC = 'interface_loads_array'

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
)


class ResponseOutputs:
    """
    Publishers of a response and the messages they refill.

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
        self._load_msgs = []
        self._pose_pub = self._create(PoseArray, 'module_poses', qos)
        self._state_pub = self._create(Float64MultiArray, 'modal_state', qos)
        self._pose_msg = None
        self._state_msg = None
        self._children = set()
        self._interfaces = []       # the installed model's children, in order
        self._array_pub = None
        self._array_msg = None
        self._every = (1, 1, 1)     # loads, poses, state
        self._count = 0             # outputs published

    def configure(self, values):
        """
        Choose what an output publishes from the values of :data:`OUTPUT_PARAMETERS`.

        ``values`` is a mapping with (at least) those names. Call it where outputs
        are not being published (the node: under its lock): turning ``load_array``
        on creates the ``interface_loads_array`` publisher, off destroys it.
        """
        self._every = (int(values['loads_every']), int(values['poses_every']),
                       int(values['state_every']))
        if values['load_array'] and self._array_pub is None:
            self._array_pub = self._create(Float64MultiArray, LOAD_ARRAY_TOPIC, self._qos)
            self._array_msg = ros_convert.load_array_message(
                self._interfaces, ros_convert.nanoseconds_stamp(0))
        elif not values['load_array'] and self._array_pub is not None:
            self._destroy(self._array_pub)
            self._array_pub = self._array_msg = None

    def prepare(self, model):
        """Create the load publishers ``model`` needs and that do not exist yet (no message)."""
        for child in model.interface_names:
            if child not in self._load_pubs:
                self._load_pubs[child] = self._create(
                    WrenchStamped, f'interface_loads/{child}', self._qos)

    def install(self, model):
        """
        Follow a model: its load publishers (made if missing), fresh messages.

        Publishers of interfaces the model lacks are kept until :meth:`release` (a
        configuration change installs on the integration thread; the executor releases).
        """
        self.prepare(model)
        zero = ros_convert.nanoseconds_stamp(0)
        self._load_msgs = [(self._load_pubs[c], ros_convert.wrench_message([0.0] * 6, c, zero))
                           for c in model.interface_names]
        self._pose_msg = ros_convert.pose_array_message([], [], model.pose_frame_id, zero)
        self._state_msg = None
        self._children = set(model.interface_names)
        self._interfaces = list(model.interface_names)
        if self._array_pub is not None:
            self._array_msg = ros_convert.load_array_message(self._interfaces, zero)

    def release(self, keep=()):
        """Destroy the load publishers of interfaces neither installed nor in ``keep``."""
        wanted = self._children | set(keep)
        for child in set(self._load_pubs) - wanted:
            self._destroy(self._load_pubs.pop(child))

    @property
    def children(self):
        """Return the children whose load topics exist (sorted)."""
        return sorted(self._load_pubs)

    def publish(self, sim, stamp):
        """Publish the outputs of ``sim`` (a ResponseSimulator of the model) stamped ``stamp``."""
        count, self._count = self._count, self._count + 1
        loads_every, poses_every, state_every = self._every
        loads = sim.interface_load_array()
        if self._array_pub is not None:
            self._array_pub.publish(ros_convert.fill_load_array_message(
                self._array_msg, loads, stamp))
        if loads_every and count % loads_every == 0:
            for (pub, msg), wrench in zip(self._load_msgs, loads.tolist()):
                pub.publish(ros_convert.fill_wrench_message(msg, wrench, stamp))
        if poses_every and count % poses_every == poses_every // 3:
            positions, quaternions = sim.pose_arrays()
            self._pose_pub.publish(ros_convert.fill_pose_array_message(
                self._pose_msg, positions, quaternions, stamp))
        if state_every and count % state_every == 2 * state_every // 3:
            state = sim.modal_state
            if self._state_msg is None or len(self._state_msg.data) != state.size:
                self._state_msg = ros_convert.state_message(state)
            else:
                self._state_msg.data = state.tolist()
            self._state_pub.publish(self._state_msg)
