"""
RViz marker publishers for the nodes: helpers that take a node, as tf2's broadcasters do.

:class:`DeformationMarkers` publishes the live elastic deformation of
``response_node`` on ``deformation_markers``; :class:`ModeAnimation` the
animated mode shape of ``modal_server`` on ``mode_markers``. Each creates its
own publisher (and timer) on the node it is given. The drawing itself is
:func:`discus_ros.scene.marker_data` (no ROS) and
:func:`discus_ros.ros.marker_messages.marker_array_message`; docs/ros.md ("RViz")
describes topics, namespaces and costs.
"""

import math
import threading
import time

from builtin_interfaces.msg import Time
from discus_ros.ros import marker_messages
from discus_ros.ros.failures import error_line
from discus_ros.scene import marker_data
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from visualization_msgs.msg import MarkerArray

#: QoS of the animated mode: the latest shape only, nothing kept for late joiners.
ANIMATION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
#: Animation frames are cached (serialised, 24 bytes a point) up to this many points in all.
MAX_CACHED_POINTS = 4000000
#: First estimate of the cost of one deformation message (ns), refined as they are drawn.
INITIAL_MARKER_COST_NS = 5000000


def _steady_clock():
    return Clock(clock_type=ClockType.STEADY_TIME)


class DeformationMarkers:
    """
    The live deformation of a response on ``deformation_markers`` (MarkerArray, depth 10).

    Parameters
    ----------
    node : rclpy.node.Node
        Node the publisher (and, on a timer, the timer) belong to.
    source : callable
        ``source()`` -> (scene, q): the :class:`~discus_ros.scene.Scene` in service and
        a copy of its generalised coordinates (taken under the caller's lock).

    Attributes
    ----------
    scale : float
        Magnification of the deformation drawn.
    surfaces : bool
        Whether the triangle meshes of panels and flexible bodies are drawn.

    Notes
    -----
    Two ways to draw at ``rate_hz`` (:meth:`configure`): a steady-clock timer of
    the node's executor, or the caller's own thread calling :meth:`in_slack`
    after its work, which draws when the measured cost fits before its next
    deadline, else (once a marker period overdue) anyway.

    """

    def __init__(self, node, source, topic='deformation_markers', qos=10):
        self._node = node
        self._source = source
        self._pub = node.create_publisher(MarkerArray, topic, qos)
        self._timer = None
        self._period_ns = 0         # drawn by the caller's thread (in_slack) when > 0
        self._next_ns = 0
        self._cost_ns = INITIAL_MARKER_COST_NS
        self._scene = None          # scene drawn last: a new one is led by a DELETEALL
        self.scale = 1.0
        self.surfaces = False

    def configure(self, rate_hz, timer):
        """Draw at ``rate_hz`` (0: off) on a steady-clock timer, or through :meth:`in_slack`."""
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
        self._period_ns = int(round(1e9 / rate_hz)) if rate_hz > 0 and not timer else 0
        if rate_hz > 0 and timer:
            self._timer = self._node.create_timer(1.0 / rate_hz, self.publish,
                                                  clock=_steady_clock())

    def close(self):
        """Stop drawing and destroy the publisher (not used afterwards)."""
        self.configure(0.0, False)
        self._node.destroy_publisher(self._pub)

    def in_slack(self, deadline_ns):
        """Draw if due and the cost fits before ``deadline_ns`` (``time.monotonic_ns``)."""
        period = self._period_ns
        if not period:
            return
        start = time.monotonic_ns()
        due = start - self._next_ns
        if due < 0 or (deadline_ns - start < 1.25 * self._cost_ns and due < period):
            return
        self.publish()
        cost = time.monotonic_ns() - start
        self._cost_ns = cost if cost > self._cost_ns else 0.5 * (self._cost_ns + cost)
        self._next_ns = max(self._next_ns + period, start)

    def publish(self):
        """Draw the current deformation now."""
        try:
            scene, q = self._source()
            specs = marker_data(scene, q, self.scale)
            if not self.surfaces:
                specs = [s for s in specs if s.kind != 'triangle_list']
            fresh = scene is not self._scene
            self._scene = scene
            self._pub.publish(marker_messages.marker_array_message(
                specs, self._node.get_clock().now().to_msg(), delete_all=fresh))
        except Exception as exc:  # noqa: B902 - nothing may escape into spin
            self._node.get_logger().warning(f'markers not published: {error_line(exc)}',
                                            throttle_duration_sec=1.0)


class ModeAnimation:
    """
    An animated mode shape on ``mode_markers`` (MarkerArray, :data:`ANIMATION_QOS`).

    Parameters
    ----------
    node : rclpy.node.Node
        Node the publisher and the steady-clock timer belong to.
    source : callable
        ``source()`` -> (scene, shapes): the :class:`~discus_ros.scene.Scene` of the model
        in service and its mass-normalised elastic shapes (n, k); read at every frame,
        so a model switch shows at once.

    Notes
    -----
    While the mode N > 0, the frames show ``q = phi_N sin(2 pi t / period_s)``
    magnified by ``scale`` (0: automatic) at ``rate_hz``, stamp zero; the cycle
    is round(rate x period) phases, each built and serialised once (while the
    store holds at most :data:`MAX_CACHED_POINTS` points). A DELETEALL leads the
    first frame of a new mode or model and ends the animation.

    """

    def __init__(self, node, source, topic='mode_markers', qos=ANIMATION_QOS):
        self._node = node
        self._source = source
        self._pub = node.create_publisher(MarkerArray, topic, qos)
        self._group = MutuallyExclusiveCallbackGroup()
        self._lock = threading.Lock()
        self._timer = None
        self._settings = (0, 10.0, 2.0, 0.0)
        self._start = None
        self._animated = None       # (scene, mode) last drawn
        self._key = None            # what the cached frames show
        self._cache = {}            # phase index -> serialised MarkerArray
        self._auto_scales = {}      # (scene, mode) -> automatic magnification

    @property
    def cached_phases(self):
        """Return how many phases of the cycle are stored (serialised) for reuse."""
        return len(self._cache)

    def configure(self, mode, rate_hz, period_s, scale):
        """(Re)start the animation of elastic ``mode`` (from 1; 0: stop it)."""
        with self._lock:
            old, self._timer = self._timer, None
            self._settings = (mode, rate_hz, period_s, scale)
            if mode <= 0:
                self._key, self._cache = None, {}
                if self._animated is not None:
                    self._animated = None
                    self._pub.publish(marker_messages.marker_array_message(
                        [], Time(), delete_all=True))
            else:
                if self._start is None:
                    self._start = time.monotonic()
                self._timer = self._node.create_timer(1.0 / rate_hz, self.on_timer,
                                                      callback_group=self._group,
                                                      clock=_steady_clock())
        # Outside the lock: destroying a timer whose callback waits for the lock would deadlock.
        if old is not None:
            self._node.destroy_timer(old)

    def close(self):
        """Stop the animation and destroy the publisher (not used afterwards)."""
        self.configure(0, *self._settings[1:])
        self._node.destroy_publisher(self._pub)

    def on_timer(self):
        """Publish the frame of the present phase."""
        # Only while this is the live timer: a frame built while the animation is switched
        # off must not follow the DELETEALL that ends it.
        with self._lock:
            if self._timer is not None and self._settings[0] > 0:
                try:
                    self._frame()
                except Exception as exc:  # noqa: B902 - nothing may escape into spin
                    if self._node.context.ok():     # (not a shutdown racing the timer)
                        self._node.get_logger().error(f'animation failed: {error_line(exc)}',
                                                      throttle_duration_sec=5.0)

    def _frame(self):
        mode, rate, period, scale = self._settings
        scene, shapes = self._source()
        if not 1 <= mode <= shapes.shape[1]:
            return      # a reload gave fewer modes; the next valid change resumes
        if not scale:
            if (scene, mode) not in self._auto_scales:
                self._auto_scales = {(scene, mode): scene.auto_scale(shapes[:, mode - 1])}
            scale = self._auto_scales[(scene, mode)]
        frames = max(2, int(round(rate * period)))
        key = (scene, mode, scale, frames)
        if self._key != key:
            self._key, self._cache = key, {}
        k = int(round((time.monotonic() - self._start) * rate)) % frames
        data = self._cache.get(k)
        if data is not None and self._animated == (scene, mode):
            self._pub.publish(data)          # serialised once, sent as is
            return
        q = shapes[:, mode - 1] * math.sin(2.0 * math.pi * k / frames)
        msg = marker_messages.marker_array_message(
            marker_data(scene, q, scale, prefix='mode'), Time())
        points = sum(len(m.points) for m in msg.markers)
        if (len(self._cache) + 1) * points <= MAX_CACHED_POINTS:
            self._cache[k] = serialize_message(msg)
        if self._animated != (scene, mode):
            # First frame of a new mode or model: clear the display's previous shape.
            self._animated = (scene, mode)
            msg.markers = [marker_messages.delete_all_marker()] + list(msg.markers)
        self._pub.publish(msg)
