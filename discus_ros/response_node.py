"""
The ``response_node`` executable (node ``modal_response``): forced response to wrench topics.

Parameters, topics, timekeeping and counters are documented in docs/ros.md
("response_node"). The numerical work is :class:`~discus_ros.core.response.ResponseSimulator`,
the timekeeping :mod:`discus_ros.core.realtime` (grid integration, output schedule, wrench
admission), the markers :class:`discus_ros.markers.DeformationMarkers`; this node moves
messages in and out, ticked by :class:`~discus_ros.node_common.Ticker` (on the wall clock a
thread waking at each output's grid time; with ``use_sim_time`` a ROS-clock timer at
``rate_hz``).
"""

import math
import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray
from discus_ros import ros_convert
from discus_ros.core.errors import DiscusError, InputError
from discus_ros.core.realtime import GridIntegrator, OutputSchedule, WrenchAdmission
from discus_ros.markers import DeformationMarkers
from discus_ros.node_common import (choice, default_model_file, duration_s, error_line, flag,
                                    integer, KeyedWarnings, load_station, nanoseconds, Param,
                                    ParameterTable, rate_hz, real, run_node, text, Ticker)
from geometry_msgs.msg import PoseArray, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

#: Every parameter of the node: (name, default, description, check).
PARAMETERS = ParameterTable([
    Param('model_file', default_model_file(),
          'Station model file (YAML); default: the packaged Skylab model', text()),
    Param('rate_hz', 100.0, 'Integration rate (Hz, node clock)', rate_hz()),
    Param('publish_rate_hz', 0.0, 'Output rate (Hz, at most rate_hz; 0: rate_hz)',
          rate_hz(zero='0: same as rate_hz')),
    Param('damping_ratio', -1.0,
          "Modal damping ratio of every elastic mode (negative: the model file's damping)",
          real(note='negative: from the model file')),
    Param('max_modes', 0, 'Number of retained elastic modes (0: all)', integer(note='0: all')),
    Param('max_frequency_hz', 0.0, 'Retain modes up to this frequency in Hz (0: no limit)',
          real(0.0, note='0: no limit')),
    Param('residual_correction', True,
          'Add the static (residual) contribution of the truncated modes to the loads', flag()),
    Param('pose_reference', 'primary', "Frame of module_poses: 'primary' (the primary "
          "module's body frame) or 'mean_axes' (the station's mean axes)",
          choice('primary', 'mean_axes')),
    Param('wrench_timeout_s', 1.0, 'A wrench older than this (s) stops acting', duration_s()),
    Param('max_stamp_lead_s', 1.0,
          'A wrench stamped further than this (s) ahead of the node clock is dropped',
          duration_s()),
    Param('marker_rate_hz', 0.0, 'Rate of deformation_markers (Hz, steady clock; 0: off)',
          rate_hz(high=100.0, zero='0: off')),
    Param('deformation_scale', 100.0,
          'Magnification of the elastic deformation drawn on deformation_markers', real()),
    Param('marker_surfaces', False,
          'Draw the triangle meshes of panels and flexible bodies on deformation_markers '
          '(costly for meshed models; false: outlines, primitives and frames only)', flag()),
], constraints=[lambda v: ('publish_rate_hz', 'publish_rate_hz must not exceed rate_hz')
                if v['publish_rate_hz'] > v['rate_hz'] else None])
#: Parameters that define the response model (a change rebuilds it).
MODEL_PARAMETERS = ('model_file', 'damping_ratio', 'max_modes', 'max_frequency_hz',
                    'residual_correction', 'pose_reference')


def build_model(model_file, damping_ratio, max_modes, max_frequency_hz, residual_correction,
                pose_reference):
    """Load a station; return it and its :class:`~discus_ros.core.response.ResponseModel`."""
    from discus_ros.core.response import ResponseModel
    station = load_station(model_file)
    return station, ResponseModel(station,
                                  damping_ratio=None if damping_ratio < 0 else damping_ratio,
                                  max_modes=max_modes or None,
                                  max_frequency_hz=max_frequency_hz or None,
                                  residual_correction=residual_correction,
                                  pose_reference=pose_reference)


class ResponseNode(Node):
    """Node integrating the station response to wrench messages."""

    def __init__(self, **kwargs):
        super().__init__('modal_response', **kwargs)
        self._params = PARAMETERS.declare(self)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._lock = threading.RLock()      # the simulator, held wrenches, schedule, params
        self._warnings = KeyedWarnings(self, period_s=1.0)   # per (reason, frame)
        self._load_pubs, self._last_tick_ns = {}, None
        self._step_errors = 0
        self._admission = WrenchAdmission(nanoseconds(self._params['wrench_timeout_s']),
                                          nanoseconds(self._params['max_stamp_lead_s']))
        self._schedule = OutputSchedule(None, self._publish_period_ns())
        try:
            loaded = build_model(*(self._params[n] for n in MODEL_PARAMETERS))
        except DiscusError:
            raise
        except Exception as exc:  # noqa: B902 - one line at start, not a traceback
            raise DiscusError(error_line(exc)) from None
        self._install(*loaded)
        self._pose_pub = self.create_publisher(PoseArray, 'module_poses', 10)
        self._state_pub = self.create_publisher(Float64MultiArray, 'modal_state', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._markers = DeformationMarkers(self, self._deformation)
        self._ticker = Ticker(self, self._tick, self._next_output_ns, self._markers.in_slack)
        self.create_subscription(WrenchStamped, 'wrench', self.on_wrench, 100)
        self.create_service(Trigger, 'reset', self.on_reset)
        self._start_integration()
        self._configure_markers()
        self.create_timer(1.0, self.on_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.get_logger().info(
            f'{self._station_name}: {self._model.mode_count} elastic modes, '
            f'{self._params["rate_hz"]:g} Hz integration, {self._publish_rate():g} Hz output, '
            f'frames: {", ".join(self._model.frame_names)}')

    # ------------------------------------------------------------------ read-only state

    @property
    def model(self):
        """Return the :class:`~discus_ros.core.response.ResponseModel` in service."""
        return self._model

    @property
    def simulator(self):
        """Return the :class:`~discus_ros.core.response.ResponseSimulator` in service."""
        return self._sim

    @property
    def last_tick_ns(self):
        """Return the node clock time (ns) of the last integration tick (None: none yet)."""
        return self._last_tick_ns

    @property
    def wall_clock_thread_running(self):
        """Return whether the wall-clock integration thread runs (False with use_sim_time)."""
        return self._ticker.thread_running

    @property
    def counters(self):
        """Return the counters reported on /diagnostics (dict of int)."""
        out = {f'dropped_{k}': v for k, v in self._admission.dropped.items()}
        out.update(accepted=self._admission.accepted, ticks=self._integ.ticks,
                   missed_ticks=self._integ.merged, outputs=self._schedule.outputs,
                   missed_outputs=self._schedule.missed, late_outputs=self._schedule.late,
                   step_errors=self._step_errors)
        return out

    # ------------------------------------------------------------------ setup

    def _install(self, station, model):
        """Put a model in service: a simulator at rest, a new grid, the load publishers."""
        from discus_ros.core.response import ResponseSimulator
        from discus_ros.scene import Scene
        self._model, self._sim, self._scene = model, ResponseSimulator(model), Scene(model.system)
        self._station_name = station.name
        self._integ = GridIntegrator(self._sim, self._period_ns(), self._admission.timeout_ns)
        self._schedule.follow(self._integ)
        for child in set(self._load_pubs) - set(model.interface_names):
            self.destroy_publisher(self._load_pubs.pop(child))
        for child in model.interface_names:
            if child not in self._load_pubs:
                self._load_pubs[child] = self.create_publisher(
                    WrenchStamped, f'interface_loads/{child}', 10)
        # One message per topic, refilled at each output (publish copies it).
        zero = ros_convert.nanoseconds_stamp(0)
        self._load_msgs = [(self._load_pubs[c], ros_convert.wrench_message([0.0] * 6, c, zero))
                           for c in model.interface_names]
        self._pose_msg = ros_convert.pose_array_message([], [], model.pose_frame_id, zero)

    def _publish_rate(self):
        return self._params['publish_rate_hz'] or self._params['rate_hz']

    def _period_ns(self):
        return nanoseconds(1.0 / self._params['rate_hz'])

    def _publish_period_ns(self):
        return nanoseconds(1.0 / self._publish_rate())

    def _start_integration(self):
        """Start or re-time the integration: a ROS timer on sim time, else a thread."""
        with self._lock:
            self._integ.retime(self._period_ns())
            self._schedule.retime(self._publish_period_ns())
        self._ticker.start(self._params['rate_hz'], self._sim_time)

    def _configure_markers(self, retime=True):
        """Draw the markers in the integration thread's slack (wall clock), else on a timer."""
        self._markers.scale = self._params['deformation_scale']
        self._markers.surfaces = self._params['marker_surfaces']
        if retime:
            self._markers.configure(self._params['marker_rate_hz'], timer=self._sim_time)

    def destroy_node(self):
        """Stop the integration thread, then destroy the node."""
        self._ticker.stop()
        return super().destroy_node()

    # ------------------------------------------------------------------ callbacks

    def _drop(self, reason, frame, message):
        count = self._admission.drop(reason)
        self._warnings.warn((reason, frame), f'wrench dropped ({count} so far): {message}')

    def on_wrench(self, msg):
        """Hold a valid wrench for its frame; drop and count an invalid one."""
        try:
            frame, values = ros_convert.wrench_from_message(msg)
            if frame not in self._model.frame_names:
                return self._drop('unknown_frame', frame, f'unknown frame {frame!r} (frames: '
                                  + ', '.join(self._model.frame_names) + ')')
            try:
                applied = self._model.wrench(frame, values)
            except InputError as exc:      # not 6 finite numbers, or beyond the bounds
                finite = all(math.isfinite(v) for v in values)
                return self._drop('out_of_bounds' if finite else 'non_finite', frame,
                                  error_line(exc))
            now_ns = self.get_clock().now().nanoseconds
            stamp_ns = ros_convert.stamp_nanoseconds(msg.header.stamp)
            reason, stamp_ns = self._admission.check_stamp(stamp_ns, now_ns)
            if reason:
                lead = (stamp_ns - now_ns) * 1e-9
                return self._drop(reason, frame, f'frame {frame!r}: stamp ' + (
                    f'{lead:.3f} s ahead of the node clock' if reason == 'future_stamp' else
                    f'{-lead:.3f} s old, older than wrench_timeout_s'))
            with self._lock:
                self._integ.hold(applied, now_ns, stamp_ns)
                self._admission.accept()
        except Exception as exc:  # noqa: B902 - the node never dies on input
            self._warnings.warn('error', f'wrench ignored: {error_line(exc)}')

    def _next_output_ns(self):
        with self._lock:
            return self._schedule.next_output_ns()

    def _tick(self, now_ns):
        """Integrate to the node clock time ``now_ns``, publishing the output due by then."""
        with self._lock:
            try:
                if self.get_clock().ros_time_is_active != self._sim_time:
                    return      # use_sim_time is changing; the clock follows after this callback
                self._last_tick_ns = now_ns
                if now_ns == 0:
                    return      # use_sim_time before the first /clock message
                output = self._schedule.advance(now_ns)
                if output is not None:
                    self._publish(ros_convert.nanoseconds_stamp(output.time_ns))
                    self._schedule.published(
                        output, None if self._sim_time else self.get_clock().now().nanoseconds)
                if self._sim_time:
                    self._integ.advance(now_ns)      # on sim time the state follows the clock
            except Exception as exc:  # noqa: B902 - nothing may escape into spin
                self._step_errors += 1
                self._warnings.warn('tick', f'tick failed: {error_line(exc)}')
            for frame in self._integ.pop_expired():
                self.get_logger().info(f'wrench at {frame!r} timed out')

    def _publish(self, stamp):
        sim = self._sim
        for (pub, msg), wrench in zip(self._load_msgs, sim.interface_load_array().tolist()):
            pub.publish(ros_convert.fill_wrench_message(msg, wrench, stamp))
        positions, quaternions = sim.pose_arrays()
        self._pose_pub.publish(ros_convert.fill_pose_array_message(
            self._pose_msg, positions, quaternions, stamp))
        self._state_pub.publish(ros_convert.state_message(sim.modal_state))

    def _deformation(self):
        """Return (scene, generalised coordinates) for the markers, a copy under the lock."""
        with self._lock:
            return self._scene, self._sim.coordinates()

    def on_reset(self, request, response):
        """Put the station at rest and forget the held wrenches."""
        with self._lock:
            self._sim.reset()
            self._integ.clear()
        response.success, response.message = True, 'state reset'
        return response

    def on_set_parameters(self, params):
        """Validate parameter changes; rebuild the model or re-time the integration as needed."""
        new, refused = PARAMETERS.update(self._params, params)
        sim_time = next((p.value for p in params if p.name == 'use_sim_time'), self._sim_time)
        if refused or not isinstance(sim_time, bool):
            return refused or SetParametersResult(successful=False,
                                                  reason='use_sim_time must be true or false')
        loaded = None
        if any(new[n] != self._params[n] for n in MODEL_PARAMETERS):
            try:
                loaded = build_model(*(new[n] for n in MODEL_PARAMETERS))
            except Exception as exc:  # noqa: B902 - rejected, the old model stays
                self.get_logger().error(f'model not changed: {error_line(exc)}')
                return SetParametersResult(successful=False, reason=error_line(exc))
        old, switch = self._params, sim_time != self._sim_time
        with self._lock:
            self._params = new
            self._admission.timeout_ns = nanoseconds(new['wrench_timeout_s'])
            self._admission.max_lead_ns = nanoseconds(new['max_stamp_lead_s'])
            if loaded is not None:
                self._install(*loaded)
                self.get_logger().info(f'model in service: {new["model_file"]}, '
                                       f'{self._model.mode_count} elastic modes')
            self._integ.timeout_ns = self._admission.timeout_ns
            if switch:
                # A new timeline: a new grid, without the held wrenches.
                self._sim_time = sim_time
                self._schedule.restart()
                self.get_logger().info(f'integrating on {"/clock" if sim_time else "the system"}'
                                       ' clock from the next tick (held wrenches forgotten)')
        if switch or any(new[n] != old[n] for n in ('rate_hz', 'publish_rate_hz')):
            self._start_integration()
        self._configure_markers(switch or new['marker_rate_hz'] != old['marker_rate_hz'])
        return SetParametersResult(successful=True)

    def on_diagnostics(self):
        """Publish the status and the counters on /diagnostics."""
        with self._lock:
            fresh = self._admission.take_new_drops()
            values = {'model_file': self._params['model_file'],
                      'elastic_modes': self._model.mode_count,
                      'sim_time_s': f'{self._sim.time:.6f}',
                      'active_wrenches': ', '.join(sorted(self._integ.active())),
                      'frames': ', '.join(self._model.frame_names),
                      'pose_order': ', '.join(self._model.pose_names), **self.counters,
                      'output_lateness_max_ms':
                          f'{self._schedule.take_max_lateness_ns() * 1e-6:.3f}'}
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [ros_convert.diagnostic_status(
            f'{self.get_fully_qualified_name()}: response',
            ros_convert.WARN if fresh or self._step_errors else ros_convert.OK,
            f'{fresh} wrenches dropped in the last second' if fresh else 'running',
            self._station_name, values)]
        self._diag_pub.publish(msg)


def main(args=None):
    """Run the ``response_node`` executable until shutdown."""
    # Callbacks share the node's default group (integration has its own thread): one BLAS
    # thread and a short GIL switch interval keep that thread on time (node_common).
    return run_node('response_node', ResponseNode, SingleThreadedExecutor, args,
                    blas_threads=1, switch_interval_s=0.0002)


if __name__ == '__main__':
    sys.exit(main())
