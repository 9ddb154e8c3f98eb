"""
The ``modal_server`` node: free-free modes of a station model on request.

Node name ``modal_server``. All names are relative (namespaces and remaps
apply), except the standard ``/diagnostics``.

Node parameters
    ``model_file`` (string, default: the packaged Skylab model),
    ``max_modes`` (int, 0 = all), ``max_frequency_hz`` (double, 0 = no limit).
    Changing any of them at run time loads the new model, or rejects the
    change with the one-line error and keeps the old one.
    Animation (RViz): ``animate_mode`` (int, 0 = off, elastic modes numbered
    from 1), ``animation_rate_hz`` (double, 10), ``animation_period_s``
    (double, 2: one oscillation cycle shown over this time, whatever the
    mode's frequency), ``animation_scale`` (double, 0 = automatic).
Services (std_srvs/srv/Trigger)
    ``get_modes``: ``message`` is the JSON document of ``discus modes --json``.
    ``reload_model``: re-read ``model_file``; on error the old model stays in
    service and the answer is ``success=false`` with the one-line error.
Topics (reliable, transient local, depth 1: late joiners get the last value)
    ``mode_frequencies``, ``mode_shapes`` (std_msgs/Float64MultiArray, layouts
    in :mod:`discus_ros.ros_convert`), republished on every (re)load;
    ``station_markers`` (visualization_msgs/MarkerArray): the undeformed
    station, namespaces ``station/<component>`` and ``station/frames``;
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz).
Topic ``mode_markers`` (MarkerArray, reliable, volatile, depth 1)
    While ``animate_mode`` is N > 0: the shape of mode N, ``phi_N sin(2 pi t /
    animation_period_s)`` magnified by ``animation_scale``, at
    ``animation_rate_hz``, namespaces ``mode/<component>`` and ``mode/frames``,
    stamp zero; the cycle is drawn as round(rate x period) phases, each
    built and serialised once; a DELETEALL marker when the animation stops.
    Every marker is in the frame of the primary module (its name).

A loaded model is one immutable snapshot (result, JSON, messages) swapped in
by a single reference assignment, so a service call never sees half of it.
"""

import json
import math
import sys
import threading
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from discus_ros import ros_convert
from discus_ros.core.errors import DiscusError
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

#: QoS of the latched topics: late subscribers get the last message.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def default_model_file():
    """Return the packaged default model path as a string."""
    from discus_ros.core.resources import default_model_path
    return str(default_model_path())


#: QoS of the animated mode: the latest shape only, nothing kept for late joiners.
ANIMATION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)


#: Animation frames are cached (serialised, 24 bytes a point) up to this many points in all.
MAX_CACHED_POINTS = 4000000


#: The parameters of the node that define the model.
PARAMETERS = ('model_file', 'max_modes', 'max_frequency_hz')
#: The animation parameters (default, description).
ANIMATION_PARAMETERS = {
    'animate_mode': (0, 'Elastic mode (numbered from 1) animated on mode_markers (0: off)'),
    'animation_rate_hz': (10.0, 'Rate of the mode_markers animation (Hz)'),
    'animation_period_s': (2.0, 'One oscillation cycle of the animated mode is shown over this '
                                'time (s), whatever its frequency'),
    'animation_scale': (0.0, 'Magnification of the mass-normalised mode shape (0: automatic, '
                             'largest displacement 12 % of the station size)'),
}


def invalid_parameter(name, value):
    """Return why ``value`` is not valid for parameter ``name``, or None."""
    if name == 'max_modes' and not (isinstance(value, int) and value >= 0):
        return 'max_modes must be an integer >= 0 (0: all)'
    if name == 'max_frequency_hz' and not (isinstance(value, float) and math.isfinite(value)
                                           and value >= 0):
        return 'max_frequency_hz must be a finite number >= 0 (0: no limit)'
    if name == 'model_file' and not (isinstance(value, str) and value):
        return 'model_file must be a file name'
    finite = isinstance(value, float) and math.isfinite(value)
    if name == 'animate_mode' and not (isinstance(value, int) and not isinstance(value, bool)
                                       and value >= 0):
        return 'animate_mode must be an integer >= 0 (0: off; elastic modes from 1)'
    if name == 'animation_rate_hz' and not (finite and 0 < value <= 100):
        return 'animation_rate_hz must be a number in (0, 100]'
    if name == 'animation_period_s' and not (finite and value > 0):
        return 'animation_period_s must be a finite number > 0'
    if name == 'animation_scale' and not (finite and value >= 0):
        return 'animation_scale must be a finite number >= 0 (0: automatic)'
    return None


def mode_out_of_range(mode, snapshot):
    """Return why ``animate_mode`` = ``mode`` does not fit ``snapshot``, or None."""
    count = snapshot.result.count
    if mode > count:
        return (f'animate_mode {mode}: out of range, {snapshot.model_file} has {count} elastic '
                f'modes (numbered 1 to {count}; 0: off)')
    return None


def error_line(exc):
    """Return the one-line message of an exception (core errors carry their own)."""
    if isinstance(exc, DiscusError):
        text = str(exc)
    else:
        text = f'{type(exc).__name__}: {exc}'
    return ' '.join(text.split())


class ModalSnapshot:
    """
    One loaded model: modal result, JSON document and the latched messages.

    Parameters
    ----------
    model_file : str
        Station model file (YAML).
    max_modes : int
        Number of elastic modes (0: all).
    max_frequency_hz : float
        Frequency cut-off (Hz, 0: none).

    """

    def __init__(self, model_file, max_modes, max_frequency_hz):
        from discus_ros.core.model import load_model
        from discus_ros.core.modes import solve_modes
        from discus_ros.scene import marker_data, Scene
        station = load_model(model_file)
        self.model_file = model_file
        self.result = solve_modes(station, count=max_modes or None,
                                  max_frequency_hz=max_frequency_hz or None)
        # Byte for byte what `discus modes --json` prints.
        self.json = json.dumps(self.result.to_dict(), indent=2)
        self.frequencies_msg = ros_convert.frequencies_message(self.result.frequencies_hz)
        self.shapes_msg = ros_convert.shapes_message(self.result.shapes)
        # Markers: zero stamp (RViz takes the latest transform), so the latched message stays
        # valid; the DELETEALL first clears a previous model's components.
        self.scene = Scene(self.result.system)
        self.station_markers_msg = ros_convert.marker_array_message(
            marker_data(self.scene), Time(), delete_all=True)
        self._auto_scales = {}

    def mode_scale(self, mode):
        """Return the automatic magnification of elastic mode ``mode`` (from 1), cached."""
        scale = self._auto_scales.get(mode)
        if scale is None:
            scale = self._auto_scales[mode] = self.scene.auto_scale(
                self.result.shapes[:, mode - 1])
        return scale


class ModalServer(Node):
    """Node serving the free-free modes of a station model."""

    def __init__(self, **kwargs):
        super().__init__('modal_server', **kwargs)
        self._load_lock = threading.Lock()
        self._reloads = 0
        self._failures = 0
        self._last_error = ''
        self.declare_parameter(
            'model_file', default_model_file(),
            ParameterDescriptor(description='Station model file (YAML); default: the packaged '
                                            'Skylab model'))
        self.declare_parameter(
            'max_modes', 0,
            ParameterDescriptor(description='Number of elastic modes computed (0: all)'))
        self.declare_parameter(
            'max_frequency_hz', 0.0,
            ParameterDescriptor(description='Only modes up to this frequency in Hz (0: no limit)'))
        for name, (default, description) in ANIMATION_PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
        for name in PARAMETERS + tuple(ANIMATION_PARAMETERS):
            reason = invalid_parameter(name, self.get_parameter(name).value)
            if reason:
                raise DiscusError(f'parameter {name}: {reason}')
        self._animation = {name: self.get_parameter(name).value
                           for name in ANIMATION_PARAMETERS}
        # Fails loudly at start (a node without a model is useless); later loads never do.
        self._snapshot = ModalSnapshot(*self._settings({}))
        reason = mode_out_of_range(self._animation['animate_mode'], self._snapshot)
        if reason:
            raise DiscusError(f'parameter {reason}')
        self._freq_pub = self.create_publisher(Float64MultiArray, 'mode_frequencies',
                                               LATCHED_QOS)
        self._shape_pub = self.create_publisher(Float64MultiArray, 'mode_shapes', LATCHED_QOS)
        self._station_marker_pub = self.create_publisher(MarkerArray, 'station_markers',
                                                         LATCHED_QOS)
        self._mode_marker_pub = self.create_publisher(MarkerArray, 'mode_markers',
                                                      ANIMATION_QOS)
        self._animation_group = MutuallyExclusiveCallbackGroup()
        self._animation_timer = None
        self._animation_lock = threading.Lock()
        self._animation_start = None
        self._animated = None        # (snapshot, mode) last drawn on mode_markers
        self._frame_key = None       # what the cached animation frames show
        self._frame_cache = {}       # phase index -> serialised MarkerArray
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # get_modes may answer while a reload runs (it reads one snapshot reference).
        self._query_group = ReentrantCallbackGroup()
        self._load_group = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, 'get_modes', self.on_get_modes,
                            callback_group=self._query_group)
        self.create_service(Trigger, 'reload_model', self.on_reload,
                            callback_group=self._load_group)
        self.create_timer(1.0, self.on_diagnostics, callback_group=self._query_group,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self._publish_model()
        self._restart_animation()
        self.get_logger().info(
            f'{self._snapshot.result.system.station.name}: {self._snapshot.result.count} '
            f'elastic modes from {self._snapshot.model_file}')

    @property
    def snapshot(self):
        """Return the model in service (:class:`ModalSnapshot`)."""
        return self._snapshot

    def _settings(self, changes):
        """Return (model_file, max_modes, max_frequency_hz) with ``changes`` applied."""
        values = {name: self.get_parameter(name).value for name in PARAMETERS}
        values.update(changes)
        return values['model_file'], values['max_modes'], values['max_frequency_hz']

    def _load(self, changes, animate_mode=None):
        """
        Load a snapshot with ``changes``; return None on success or the error line.

        With ``animate_mode`` given, a model without that mode is rejected too.
        """
        with self._load_lock:
            try:
                snapshot = ModalSnapshot(*self._settings(changes))
                reason = None if animate_mode is None else mode_out_of_range(animate_mode,
                                                                             snapshot)
                if reason:
                    raise DiscusError(reason)
            except Exception as exc:  # noqa: B902 - nothing may escape into spin
                self._failures += 1
                self._last_error = error_line(exc)
                self.get_logger().error(f'model not loaded: {self._last_error}')
                return self._last_error
            self._snapshot = snapshot
            self._reloads += 1
            self._last_error = ''
            self._publish_model()
        self.get_logger().info(f'loaded {snapshot.model_file}: {snapshot.result.count} modes')
        return None

    def _publish_model(self):
        snap = self._snapshot
        self._freq_pub.publish(snap.frequencies_msg)
        self._shape_pub.publish(snap.shapes_msg)
        self._station_marker_pub.publish(snap.station_markers_msg)

    def on_set_parameters(self, params):
        """Validate parameter changes and load the model they describe."""
        changes = {}
        animation = dict(self._animation)
        for p in params:
            if p.name not in PARAMETERS and p.name not in animation:
                continue
            reason = invalid_parameter(p.name, p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            if p.name in animation:
                animation[p.name] = p.value
            else:
                changes[p.name] = p.value
        mode = animation['animate_mode']
        if changes:
            error = self._load(changes, animate_mode=mode)
            if error is not None:
                return SetParametersResult(successful=False, reason=error)
        else:
            reason = mode_out_of_range(mode, self._snapshot)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        if animation != self._animation:
            self._animation = animation
            self._restart_animation()
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ animation

    def _restart_animation(self):
        """(Re)create the animation timer for the current animation parameters."""
        with self._animation_lock:
            old, self._animation_timer = self._animation_timer, None
            if self._animation['animate_mode'] <= 0:
                self._frame_key, self._frame_cache = None, {}
                if self._animated is not None:
                    self._animated = None
                    self._mode_marker_pub.publish(
                        ros_convert.marker_array_message([], Time(), delete_all=True))
            else:
                if self._animation_start is None:
                    self._animation_start = time.monotonic()
                self._animation_timer = self.create_timer(
                    1.0 / self._animation['animation_rate_hz'], self.on_animate,
                    callback_group=self._animation_group,
                    clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Outside the lock: destroying a timer whose callback waits for the lock would deadlock.
        if old is not None:
            self.destroy_timer(old)

    def on_animate(self):
        """Publish the animated mode shape on ``mode_markers``."""
        # Under the animation lock, and only while this is the live timer: a frame built while
        # the animation is switched off must not follow the DELETEALL that ends it.
        with self._animation_lock:
            if self._animation_timer is not None and self._animation['animate_mode'] > 0:
                self._animate_frame()

    def _animate_frame(self):
        """Build (or take from the cache) and publish one frame of the animation."""
        from discus_ros.scene import marker_data
        try:
            snap = self._snapshot
            anim = self._animation
            mode = anim['animate_mode']
            if not 1 <= mode <= snap.result.count:
                return      # a reload_model gave fewer modes; the next valid change resumes
            rate = anim['animation_rate_hz']
            # The cycle is drawn as `frames` phases, each built once and then reused.
            frames = max(2, int(round(rate * anim['animation_period_s'])))
            scale = anim['animation_scale'] or snap.mode_scale(mode)
            key = (snap, mode, scale, frames)
            if self._frame_key != key:
                self._frame_key, self._frame_cache = key, {}
            k = int(round((time.monotonic() - self._animation_start) * rate)) % frames
            data = self._frame_cache.get(k)
            if data is not None and self._animated == (snap, mode):
                self._mode_marker_pub.publish(data)       # serialised once, sent as is
                return
            q = snap.result.shapes[:, mode - 1] * math.sin(2.0 * math.pi * k / frames)
            msg = ros_convert.marker_array_message(
                marker_data(snap.scene, q, scale, prefix='mode'), Time())
            points = sum(len(m.points) for m in msg.markers)
            if (len(self._frame_cache) + 1) * points <= MAX_CACHED_POINTS:
                self._frame_cache[k] = serialize_message(msg)
            if self._animated != (snap, mode):
                # First frame of a new mode or model: clear the display's previous shape.
                self._animated = (snap, mode)
                msg.markers = [ros_convert.delete_all_marker()] + list(msg.markers)
            self._mode_marker_pub.publish(msg)
        except Exception as exc:  # noqa: B902 - nothing may escape into spin
            if self.context.ok():       # (not a shutdown racing the timer)
                self.get_logger().error(f'animation failed: {error_line(exc)}',
                                        throttle_duration_sec=5.0)

    def on_get_modes(self, request, response):
        """Answer ``get_modes`` with the JSON of ``discus modes --json``."""
        response.success = True
        response.message = self._snapshot.json
        return response

    def on_reload(self, request, response):
        """Re-read ``model_file``; keep the old model when it fails."""
        error = self._load({})
        response.success = error is None
        response.message = error or f'loaded {self._snapshot.model_file}'
        return response

    def on_diagnostics(self):
        """Publish the node status on /diagnostics."""
        snap = self._snapshot
        res = snap.result
        level = ros_convert.WARN if self._last_error else ros_convert.OK
        message = f'last load failed: {self._last_error}' if self._last_error else 'model loaded'
        freqs = ', '.join(f'{f:.4g}' for f in res.frequencies_hz[:6])
        status = ros_convert.diagnostic_status(
            f'{self.get_fully_qualified_name()}: model', level, message,
            res.system.station.name,
            {'model_file': snap.model_file, 'dof': res.system.dof,
             'rigid_body_modes': res.rigid_body_modes, 'elastic_modes': res.count,
             'first_frequencies_hz': freqs, 'reloads': self._reloads,
             'failed_loads': self._failures})
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [status]
        self._diag_pub.publish(msg)


def run_node(name, make_node, make_executor, args=None):
    """
    Run a node until shutdown: the Jazzy ``main()`` pattern shared by both executables.

    A start-up :class:`DiscusError` (bad model file or parameter) is one line on
    stderr and exit status 2; SIGINT/SIGTERM end it with status 0.
    """
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        executor = make_executor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except DiscusError as exc:
        print(f'{name}: error: {error_line(exc)}', file=sys.stderr)
        return 2
    except RuntimeError:
        # A signal shut the context down while the executor was taking a message.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(args=None):
    """Run the ``modal_server`` node until shutdown."""
    # Several threads: get_modes answers while a reload is running.
    return run_node('modal_server', ModalServer, lambda: MultiThreadedExecutor(num_threads=2),
                    args)


if __name__ == '__main__':
    sys.exit(main())
