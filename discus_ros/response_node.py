"""
The ``response_node`` executable (node ``modal_response``): forced response to wrench topics.

All names are relative (namespaces and remaps apply), except the standard
``/diagnostics``. The numerical work is done by
:class:`discus_ros.core.response.ResponseSimulator`; this node only moves
messages in and out and keeps time.

Node parameters
    ``model_file`` (string, default: the packaged Skylab model);
    ``rate_hz`` (double, 100): integration rate; ``publish_rate_hz`` (double,
    0 = same as ``rate_hz``): output rate, at most ``rate_hz``;
    ``damping_ratio`` (double, -1 = the model file's damping, else 0.005);
    ``max_modes`` (int, 0 = all) and ``max_frequency_hz`` (double, 0 = no
    limit): retained elastic modes; ``residual_correction`` (bool, true);
    ``wrench_timeout_s`` (double, 1): a wrench older than this stops acting;
    ``max_stamp_lead_s`` (double, 1): a wrench stamped further than this in
    the future is dropped; ``marker_rate_hz`` (double, 0 = off, the default),
    ``deformation_scale`` (double, 100) and ``marker_surfaces`` (bool, false):
    rate, magnification and meshes of ``deformation_markers``.
Subscription
    ``wrench`` (geometry_msgs/WrenchStamped): ``header.frame_id`` names the
    module, appendage node (``<appendage>/<node>``) or load point it acts at,
    in that frame's axes. Each frame keeps its latest message; all act at once.
    The age of a wrench counts from its stamp (from its arrival when the stamp
    is zero).
Publications (at ``publish_rate_hz``; the state at their grid time, stamped with it)
    ``interface_loads/<child>`` (geometry_msgs/WrenchStamped, frame ``<child>``):
    wrench the parent exerts on each non-primary module and appendage at its
    interface point, in the child's frame; ``module_poses``
    (geometry_msgs/PoseArray, frame: the primary module): elastic poses in the
    order of ``ResponseModel.pose_names``, listed on /diagnostics;
    ``modal_state`` (std_msgs/Float64MultiArray, layout in
    :mod:`discus_ros.ros_convert`); ``/diagnostics`` (1 Hz, steady clock).
Publication ``deformation_markers`` (visualization_msgs/MarkerArray, at ``marker_rate_hz``)
    The live elastic deformation (generalised coordinates of the retained
    modes, free-body drift excluded) magnified by ``deformation_scale``, in
    the primary module's frame, namespaces ``deformed/<component>`` and
    ``deformed/frames``; parameter ``marker_surfaces`` (bool, false) adds the
    triangle meshes. On the wall clock the integration thread draws them in
    the slack after an output (no thread contends with it for the GIL); on
    sim time a steady-clock timer of the executor does.
Service
    ``reset`` (std_srvs/srv/Trigger): state at rest, held wrenches cleared.

Timekeeping (:class:`discus_ros.core.realtime.GridIntegrator`). Integration runs on
the node clock (with ``use_sim_time`` and a /clock publisher it follows
simulated time), on the grid t_k = t_0 + k / ``rate_hz``. Each tick advances the
response by the clock time since the previous tick, as every whole period
elapsed, each period stepped on its own with the one cached exact
discretisation and with its own input sample: the wrench each frame received
last at or before the period's start (arrival on the node clock; zero-order
hold), unless its stamp is older than ``wrench_timeout_s``. The response is
therefore the same whenever the node happens to wake up: a late wake-up is
latency, never lost or merged periods. Outputs are the state at their grid
time t_n, stamped t_n, with the wrenches sampled at t_n in their feed-through.
On the wall clock a dedicated thread wakes at the output grid (every
1 / ``publish_rate_hz``, on the integration grid) and integrates the periods
up to it; on sim time a timer of the node clock at ``rate_hz`` does, and the
integration follows the clock between outputs too. /diagnostics counts
``ticks`` (periods integrated one by one), ``missed_ticks`` (periods merged
into longer exact steps of unchanged input after a stall of more than 20,000
periods), ``outputs``,
``missed_outputs`` (output times skipped because the node woke more than an
output period late), ``late_outputs`` (outputs published after the deadline of
the oldest output due, one output period after its grid time) and
``output_lateness_max_ms`` (the largest lateness of an output due, skipped ones
included, since the previous /diagnostics message), the last three on the
wall clock only.
"""

import math
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from discus_ros import ros_convert
from discus_ros.core.errors import DiscusError
from discus_ros.core.realtime import GridIntegrator
from discus_ros.modal_server import default_model_file, error_line, run_node
from geometry_msgs.msg import PoseArray, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

#: Parameters that define the response model (a change rebuilds it).
MODEL_PARAMETERS = ('model_file', 'damping_ratio', 'max_modes', 'max_frequency_hz',
                    'residual_correction')
#: Reasons a wrench message is dropped (keys of the drop counters on /diagnostics).
DROP_REASONS = ('unknown_frame', 'non_finite', 'future_stamp', 'stale')
#: Seconds between two warnings about the same frame and reason.
WARN_PERIOD_S = 1.0


def build_model(model_file, damping_ratio, max_modes, max_frequency_hz, residual_correction):
    """Load a station; return it and its :class:`~discus_ros.core.response.ResponseModel`."""
    from discus_ros.core.model import load_model
    from discus_ros.core.response import ResponseModel
    station = load_model(model_file)
    model = ResponseModel(station,
                          damping_ratio=None if damping_ratio < 0 else damping_ratio,
                          max_modes=max_modes or None,
                          max_frequency_hz=max_frequency_hz or None,
                          residual_correction=residual_correction)
    return station, model


def limit_blas_threads(threads=1):
    """
    Set the thread count of every loaded OpenBLAS library; return how many were set.

    The per-tick products are small: BLAS worker threads only add wake-up latency and fight the
    integration thread for the cores (5x slower outputs for 1,000 modes on 2 cores).
    """
    import ctypes
    names = ('scipy_openblas_set_num_threads64_', 'scipy_openblas_set_num_threads',
             'openblas_set_num_threads64_', 'openblas_set_num_threads')
    try:
        with open('/proc/self/maps') as f:
            paths = sorted({line.split()[-1] for line in f if 'openblas' in line.lower()})
    except OSError:
        return 0
    done = 0
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in names:
            if hasattr(lib, name):
                getattr(lib, name)(int(threads))
                done += 1
                break
    return done


def _check(name, value):
    """Return the reason a parameter value is invalid, or None."""
    finite = isinstance(value, float) and math.isfinite(value)
    if name == 'rate_hz' and not (finite and value > 0):
        return 'rate_hz must be a finite number > 0'
    if name == 'publish_rate_hz' and not (finite and value >= 0):
        return 'publish_rate_hz must be a finite number >= 0 (0: same as rate_hz)'
    if name == 'damping_ratio' and not finite:
        return 'damping_ratio must be a finite number (negative: from the model file)'
    if name == 'max_modes' and not (isinstance(value, int) and value >= 0):
        return 'max_modes must be an integer >= 0 (0: all)'
    if name == 'max_frequency_hz' and not (finite and value >= 0):
        return 'max_frequency_hz must be a finite number >= 0 (0: no limit)'
    if name in ('wrench_timeout_s', 'max_stamp_lead_s') and not (finite and value > 0):
        return f'{name} must be a finite number > 0'
    if name == 'model_file' and not (isinstance(value, str) and value):
        return 'model_file must be a file name'
    if name == 'marker_rate_hz' and not (finite and 0 <= value <= 100):
        return 'marker_rate_hz must be a number in [0, 100] (0: off)'
    if name == 'deformation_scale' and not finite:
        return 'deformation_scale must be a finite number'
    if name == 'marker_surfaces' and not isinstance(value, bool):
        return 'marker_surfaces must be true or false'
    return None


class ResponseNode(Node):
    """Node integrating the station response to wrench messages."""

    def __init__(self, **kwargs):
        super().__init__('modal_response', **kwargs)
        declare = [
            ('model_file', default_model_file(),
             'Station model file (YAML); default: the packaged Skylab model'),
            ('rate_hz', 100.0, 'Integration rate (Hz, node clock)'),
            ('publish_rate_hz', 0.0, 'Output rate (Hz, at most rate_hz; 0: rate_hz)'),
            ('damping_ratio', -1.0,
             "Modal damping ratio of every elastic mode (negative: the model file's damping)"),
            ('max_modes', 0, 'Number of retained elastic modes (0: all)'),
            ('max_frequency_hz', 0.0, 'Retain modes up to this frequency in Hz (0: no limit)'),
            ('residual_correction', True,
             'Add the static (residual) contribution of the truncated modes to the loads'),
            ('wrench_timeout_s', 1.0, 'A wrench older than this (s) stops acting'),
            ('max_stamp_lead_s', 1.0,
             'A wrench stamped further than this (s) ahead of the node clock is dropped'),
            ('marker_rate_hz', 0.0, 'Rate of deformation_markers (Hz, steady clock; 0: off)'),
            ('deformation_scale', 100.0,
             'Magnification of the elastic deformation drawn on deformation_markers'),
            ('marker_surfaces', False,
             'Draw the triangle meshes of panels and flexible bodies on deformation_markers '
             '(costly for meshed models; false: outlines, primitives and frames only)'),
        ]
        for name, default, description in declare:
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
        self._params = {name: self.get_parameter(name).value for name, _, _ in declare}
        for name, value in self._params.items():
            reason = _check(name, value)
            if reason:
                raise DiscusError(f'parameter {name}: {reason}')
        if self._params['publish_rate_hz'] > self._params['rate_hz']:
            raise DiscusError('parameter publish_rate_hz: must not exceed rate_hz')
        self._drops = dict.fromkeys(DROP_REASONS, 0)
        self._drops_reported = 0
        self._accepted = 0
        self._outputs = 0
        self._missed_outputs = 0
        self._late_outputs = 0
        self._max_lateness_ns = 0
        self._step_errors = 0
        self._last_tick_ns = None       # node clock at the last tick (read by tests)
        self._last_warning = {}
        self._load_pubs = {}
        self._timer = None
        self._marker_timer = None
        self._marker_scene = None       # scene drawn last on deformation_markers
        self._marker_period_ns = 0      # wall clock: markers drawn by the integration thread
        self._next_marker_ns = 0
        self._marker_cost_ns = 5000000  # estimate of one marker message (ns), updated
        self._thread = None
        self._stop = threading.Event()
        # Guards the simulator, the held wrenches and the parameters (the integration thread).
        self._lock = threading.RLock()
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        try:
            loaded = build_model(*(self._params[n] for n in MODEL_PARAMETERS))
        except DiscusError:
            raise
        except Exception as exc:  # noqa: B902 - one line at start, not a traceback
            raise DiscusError(error_line(exc)) from None
        self._install(loaded)
        self._pose_pub = self.create_publisher(PoseArray, 'module_poses', 10)
        self._state_pub = self.create_publisher(Float64MultiArray, 'modal_state', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._marker_pub = self.create_publisher(MarkerArray, 'deformation_markers', 10)
        self.create_subscription(WrenchStamped, 'wrench', self.on_wrench, 100)
        self.create_service(Trigger, 'reset', self.on_reset)
        self._start_timer()
        self._start_marker_timer()
        self.create_timer(1.0, self.on_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.get_logger().info(
            f'{self._station_name}: {self._model.mode_count} elastic modes, '
            f'{self._params["rate_hz"]:g} Hz integration, {self._publish_rate():g} Hz output, '
            f'frames: {", ".join(self._model.frame_names)}')

    # ------------------------------------------------------------------ setup

    def _install(self, loaded):
        """Put a (station, model) in service with a simulator at rest and load publishers."""
        from discus_ros.core.response import ResponseSimulator
        from discus_ros.scene import Scene
        station, model = loaded
        self._model = model
        self._sim = ResponseSimulator(model)
        self._scene = Scene(model.system)
        self._frames = frozenset(model.frame_names)
        self._primary = station.primary.name
        self._station_name = station.name
        self._integ = GridIntegrator(self._sim, self._period(),
                                     int(round(self._params['wrench_timeout_s'] * 1e9)))
        self._next_out_ns = None        # ideal time of the next output (on the node clock)
        for child in list(self._load_pubs):
            if child not in model.interface_names:
                self.destroy_publisher(self._load_pubs.pop(child))
        for child in model.interface_names:
            if child not in self._load_pubs:
                self._load_pubs[child] = self.create_publisher(
                    WrenchStamped, f'interface_loads/{child}', 10)
        # One message per topic, refilled at each output (publish copies it).
        zero = ros_convert.nanoseconds_stamp(0)
        self._load_msgs = [(self._load_pubs[c], ros_convert.wrench_message([0.0] * 6, c, zero))
                           for c in model.interface_names]
        self._pose_msg = ros_convert.pose_array_message([], [], self._primary, zero)

    def _publish_rate(self):
        return self._params['publish_rate_hz'] or self._params['rate_hz']

    def _period(self):
        return max(1, int(round(1e9 / self._params['rate_hz'])))

    def _start_timer(self):
        """Start (or re-time) the integration: a ROS timer on sim time, else a thread."""
        with self._lock:
            self._integ.retime(self._period())
            self._publish_period_ns = max(1, int(round(1e9 / self._publish_rate())))
            if self._integ.started:
                self._next_out_ns = self._integ.grid_ns + self._publish_period_ns
        if self._sim_time:
            self._stop_thread()
            if self._timer is not None:
                self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / self._params['rate_hz'], self.on_tick)
            return
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if self._thread is None:
            # On the wall clock a plain thread sleeping to the next grid time keeps the rate far
            # better than an rclpy timer (executor overhead and jitter per wake-up).
            self._thread = threading.Thread(target=self._run, args=(self._stop,),
                                            name='integration', daemon=True)
            self._thread.start()

    def _start_marker_timer(self):
        """
        Start, re-time or stop the deformation_markers.

        On the wall clock the integration thread draws them in the slack after a tick (no
        second thread contending for the GIL while it integrates); on sim time a steady-clock
        timer of the executor does.
        """
        if self._marker_timer is not None:
            self.destroy_timer(self._marker_timer)
            self._marker_timer = None
        rate = self._params['marker_rate_hz']
        self._marker_period_ns = int(round(1e9 / rate)) if rate > 0 and not self._sim_time \
            else 0
        if rate > 0 and self._sim_time:
            self._marker_timer = self.create_timer(
                1.0 / rate, self.on_markers, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _markers_in_slack(self, next_ns):
        """Draw the markers if due and the time to the next tick ``next_ns`` allows it."""
        period = self._marker_period_ns
        if not period:
            return
        start = time.monotonic_ns()
        due = start - self._next_marker_ns
        if due < 0:
            return
        # When it fits before the next tick; once a marker period overdue, anyway (a late tick).
        if next_ns - start < 1.25 * self._marker_cost_ns and due < period:
            return
        self.on_markers()
        cost = time.monotonic_ns() - start
        est = self._marker_cost_ns
        self._marker_cost_ns = cost if cost > est else 0.5 * (est + cost)
        self._next_marker_ns = max(self._next_marker_ns + period, start)

    def on_markers(self):
        """Publish the live deformation on ``deformation_markers``."""
        from discus_ros.scene import marker_data
        try:
            with self._lock:      # a copy of the state: the drawing is done outside the lock
                q = self._sim.coordinates()
                scene = self._scene
                scale = self._params['deformation_scale']
                surfaces = self._params['marker_surfaces']
            stamp = self.get_clock().now().to_msg()
            fresh = scene is not self._marker_scene
            self._marker_scene = scene
            specs = marker_data(scene, q, scale)
            if not surfaces:
                specs = [s for s in specs if s.kind != 'triangle_list']
            self._marker_pub.publish(ros_convert.marker_array_message(specs, stamp,
                                                                      delete_all=fresh))
        except Exception as exc:  # noqa: B902 - nothing may escape into spin
            self._warn('markers', '', f'markers not published: {error_line(exc)}')

    def _run(self, stop):
        """Integration thread: wake at each output's grid time and tick, until ``stop``."""
        clock = self.get_clock()
        while not stop.is_set():
            if clock.ros_time_is_active:
                time.sleep(0.001)     # use_sim_time is being set: this thread is about to stop
                continue
            with self._lock:
                wake = self._next_output_grid_ns()
            now = clock.now().nanoseconds
            if wake is not None and now < wake:
                # Sleep to the output time (a bounded nap: stop and re-timing are seen).
                time.sleep(min(wake - now, 50000000) * 1e-9)
                continue
            if not self.context.ok():
                break
            self._tick(now)
            with self._lock:
                wake = self._next_output_grid_ns()
            if wake is not None:
                self._markers_in_slack(time.monotonic_ns() + wake - clock.now().nanoseconds)

    def _stop_thread(self):
        """Stop the wall-clock integration thread, if running."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._thread = None
            self._stop = threading.Event()

    def _switch_clock(self, sim_time):
        """Follow a change of ``use_sim_time``: a new timeline, so a new grid without wrenches."""
        with self._lock:
            self._sim_time = sim_time
            self._integ.restart()
            self._next_out_ns = None
        self._start_timer()
        self._start_marker_timer()
        self.get_logger().info(f'integrating on {"/clock" if sim_time else "the system clock"}'
                               ' from the next tick (held wrenches forgotten)')

    def destroy_node(self):
        """Stop the integration thread, then destroy the node."""
        self._stop_thread()
        return super().destroy_node()

    @property
    def model(self):
        """Return the :class:`~discus_ros.core.response.ResponseModel` in service."""
        return self._model

    @property
    def simulator(self):
        """Return the :class:`~discus_ros.core.response.ResponseSimulator` in service."""
        return self._sim

    @property
    def counters(self):
        """Return the counters reported on /diagnostics (dict of int)."""
        out = {f'dropped_{k}': v for k, v in self._drops.items()}
        out.update(accepted=self._accepted, ticks=self._integ.ticks,
                   missed_ticks=self._integ.merged, outputs=self._outputs,
                   missed_outputs=self._missed_outputs, late_outputs=self._late_outputs,
                   step_errors=self._step_errors)
        return out

    # ------------------------------------------------------------------ callbacks

    def _warn(self, reason, frame, text):
        """Log a warning at most every WARN_PERIOD_S per (reason, frame)."""
        now = time.monotonic()
        key = (reason, frame)
        if now - self._last_warning.get(key, -math.inf) >= WARN_PERIOD_S:
            self._last_warning[key] = now
            self.get_logger().warning(text)

    def _drop(self, reason, frame, text):
        self._drops[reason] += 1
        self._warn(reason, frame, f'wrench dropped ({self._drops[reason]} so far): {text}')

    def on_wrench(self, msg):
        """Hold a valid wrench for its frame; drop and count an invalid one."""
        try:
            frame, wrench = ros_convert.wrench_from_message(msg)
            if frame not in self._frames:
                self._drop('unknown_frame', frame, f'unknown frame {frame!r} (frames: '
                           + ', '.join(self._model.frame_names) + ')')
                return
            if not all(math.isfinite(v) for v in wrench):
                self._drop('non_finite', frame, f'frame {frame!r}: non-finite component')
                return
            applied = self._model.wrench(frame, wrench)
            now_ns = self.get_clock().now().nanoseconds
            stamp_ns = ros_convert.stamp_nanoseconds(msg.header.stamp)
            if stamp_ns == 0:
                stamp_ns = now_ns
            lead_s = (stamp_ns - now_ns) * 1e-9
            if lead_s > self._params['max_stamp_lead_s']:
                self._drop('future_stamp', frame,
                           f'frame {frame!r}: stamp {lead_s:.3f} s ahead of the node clock')
                return
            if -lead_s > self._params['wrench_timeout_s']:
                self._drop('stale', frame,
                           f'frame {frame!r}: stamp {-lead_s:.3f} s old, older than '
                           f'wrench_timeout_s')
                return
            with self._lock:
                self._integ.hold(applied, now_ns, stamp_ns)
                self._accepted += 1
        except Exception as exc:  # noqa: B902 - the node never dies on input
            self._warn('error', '', f'wrench ignored: {error_line(exc)}')

    def on_tick(self):
        """Advance the response to the (simulated) clock time of this tick."""
        self._tick(self.get_clock().now().nanoseconds)

    def _next_output_grid_ns(self):
        """Return the grid time of the next output (None before the first tick)."""
        integ = self._integ
        if not integ.started or self._next_out_ns is None:
            return None
        return integ.time_of(integ.index_at_or_after(self._next_out_ns))

    def _tick(self, now_ns):
        """Integrate to the node clock time ``now_ns``, publishing the output due by then."""
        with self._lock:
            try:
                self._tick_locked(now_ns)
            except Exception as exc:  # noqa: B902 - nothing may escape into spin
                self._step_errors += 1
                self._warn('tick', '', f'tick failed: {error_line(exc)}')
            for frame in self._integ.pop_expired():
                self.get_logger().info(f'wrench at {frame!r} timed out')

    def _tick_locked(self, now_ns):
        integ = self._integ
        if self.get_clock().ros_time_is_active != self._sim_time:
            return  # use_sim_time is changing and the clock follows after this callback
        self._last_tick_ns = now_ns
        if now_ns == 0:
            return  # use_sim_time before the first /clock message
        if not integ.started or now_ns < integ.grid_ns:
            # First tick, or the clock jumped back (a restarted simulation): new time grid,
            # whose origin gets the first output.
            integ.advance(now_ns)
            self._next_out_ns = now_ns
        k_now = integ.index_at(now_ns)
        if integ.index_at_or_after(self._next_out_ns) <= k_now:
            # The last output time due by now; earlier ones not yet published are skipped.
            out_period = self._publish_period_ns
            first_ns = integ.time_of(integ.index_at_or_after(self._next_out_ns))
            skipped = (integ.time_of(k_now) - self._next_out_ns) // out_period
            due = self._next_out_ns + skipped * out_period
            integ.advance_index(integ.index_at_or_after(due))
            self._next_out_ns = due + out_period
            self._publish(ros_convert.nanoseconds_stamp(integ.grid_ns))
            self._outputs += 1
            if not self._sim_time:
                # Lateness of the oldest output due (skipped ones included); the deadline of an
                # output is the next one's time.
                self._missed_outputs += skipped
                lateness = self.get_clock().now().nanoseconds - first_ns
                self._max_lateness_ns = max(self._max_lateness_ns, lateness)
                if lateness > out_period:
                    self._late_outputs += 1
        if self._sim_time:
            integ.advance(now_ns)      # on sim time the state follows the clock

    def _publish(self, stamp):
        sim = self._sim
        loads = sim.interface_load_array().tolist()
        for (pub, msg), wrench in zip(self._load_msgs, loads):
            pub.publish(ros_convert.fill_wrench_message(msg, wrench, stamp))
        positions, quaternions = sim.pose_arrays()
        self._pose_pub.publish(ros_convert.fill_pose_array_message(
            self._pose_msg, positions, quaternions, stamp))
        self._state_pub.publish(ros_convert.state_message(sim.modal_state))

    def on_reset(self, request, response):
        """Put the station at rest and forget the held wrenches."""
        with self._lock:
            self._sim.reset()
            self._integ.clear()
        response.success = True
        response.message = 'state reset'
        return response

    def on_set_parameters(self, params):
        """Validate parameter changes; rebuild the model or the timer as needed."""
        new = dict(self._params)
        sim_time = self._sim_time
        for p in params:
            if p.name == 'use_sim_time':
                if not isinstance(p.value, bool):
                    return SetParametersResult(successful=False,
                                               reason='use_sim_time must be true or false')
                sim_time = p.value
            if p.name in new:
                reason = _check(p.name, p.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                new[p.name] = p.value
        publish_rate = new['publish_rate_hz'] or new['rate_hz']
        if publish_rate > new['rate_hz']:
            return SetParametersResult(successful=False,
                                       reason='publish_rate_hz must not exceed rate_hz')
        model = None
        if any(new[n] != self._params[n] for n in MODEL_PARAMETERS):
            try:
                model = build_model(*(new[n] for n in MODEL_PARAMETERS))
            except Exception as exc:  # noqa: B902 - rejected, the old model stays
                reason = error_line(exc)
                self.get_logger().error(f'model not changed: {reason}')
                return SetParametersResult(successful=False, reason=reason)
        timing = any(new[n] != self._params[n] for n in ('rate_hz', 'publish_rate_hz'))
        old_marker_rate = self._params['marker_rate_hz']
        with self._lock:
            self._params = new
            if model is not None:
                self._install(model)
            self._integ.timeout_ns = int(round(new['wrench_timeout_s'] * 1e9))
        if model is not None:
            self.get_logger().info(f'model in service: {new["model_file"]}, '
                                   f'{self._model.mode_count} elastic modes')
        if sim_time != self._sim_time:
            self._switch_clock(sim_time)
        elif timing:
            self._start_timer()
        if new['marker_rate_hz'] != old_marker_rate:
            self._start_marker_timer()
        return SetParametersResult(successful=True)

    def on_diagnostics(self):
        """Publish the status and the counters on /diagnostics."""
        with self._lock:
            self._diagnostics()

    def _diagnostics(self):
        drops = sum(self._drops.values())
        fresh = drops - self._drops_reported
        self._drops_reported = drops
        level = ros_convert.WARN if fresh or self._step_errors else ros_convert.OK
        message = f'{fresh} wrenches dropped in the last second' if fresh else 'running'
        values = {'model_file': self._params['model_file'],
                  'elastic_modes': self._model.mode_count,
                  'sim_time_s': f'{self._sim.time:.6f}',
                  'active_wrenches': ', '.join(sorted(self._integ.active())),
                  'frames': ', '.join(self._model.frame_names),
                  'pose_order': ', '.join(self._model.pose_names)}
        values.update(self.counters)
        values['output_lateness_max_ms'] = f'{self._max_lateness_ns * 1e-6:.3f}'
        self._max_lateness_ns = 0
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [ros_convert.diagnostic_status(
            f'{self.get_fully_qualified_name()}: response', level, message,
            self._station_name, values)]
        self._diag_pub.publish(msg)


def main(args=None):
    """Run the ``response_node`` executable until shutdown."""
    def make_executor():
        limit_blas_threads(1)
        # Callbacks share the node's default group (integration has its own thread); a short
        # GIL switch interval keeps that thread on time while a callback runs.
        sys.setswitchinterval(0.0002)
        return SingleThreadedExecutor()

    return run_node('response_node', ResponseNode, make_executor, args)


if __name__ == '__main__':
    sys.exit(main())
