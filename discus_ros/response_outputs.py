"""
The publications of ``response_node``: interface loads, module poses, modal state.

:class:`ResponseOutputs` takes a node, as the :mod:`discus_ros.markers` helpers
do: it creates the publishers (``interface_loads/<child>`` per interface of the
model in service, ``module_poses``, ``modal_state``; reliable, volatile, depth
10; a configuration change's new ones made ahead by
:meth:`ResponseOutputs.prepare`, the old ones destroyed after it by
:meth:`ResponseOutputs.release`) and keeps one message per topic, refilled at
each output (rclpy copies a message when it is published, and refilling costs
about a tenth of building one). Layouts and frames: docs/ros.md ("response_node").
"""

from discus_ros import ros_convert
from geometry_msgs.msg import PoseArray, WrenchStamped
from std_msgs.msg import Float64MultiArray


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
        self._children = set()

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
        self._children = set(model.interface_names)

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
        for (pub, msg), wrench in zip(self._load_msgs, sim.interface_load_array().tolist()):
            pub.publish(ros_convert.fill_wrench_message(msg, wrench, stamp))
        positions, quaternions = sim.pose_arrays()
        self._pose_pub.publish(ros_convert.fill_pose_array_message(
            self._pose_msg, positions, quaternions, stamp))
        self._state_pub.publish(ros_convert.state_message(sim.modal_state))
