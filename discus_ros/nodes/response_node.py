"""
The ``response_node`` executable (node ``modal_response``): forced response to wrench topics.

Parameters, topics, timekeeping and counters are documented in docs/ros.md ("response_node"),
what the node defends against in docs/robustness.md. The numerical work is
:class:`~discus_ros.core.response.ResponseSimulator` (with the model's ``control:`` loops
closed, :mod:`discus_ros.core.control`), the timekeeping and the wrench admission
:mod:`discus_ros.core.realtime`, the publications
:class:`~discus_ros.nodes.response_outputs.ResponseOutputs`, the markers
:class:`~discus_ros.ros.marker_publishers.DeformationMarkers`, model changes
:class:`~discus_ros.ros.loader.BackgroundLoader` (a worker thread), the graph checks
:class:`~discus_ros.ros.graph_watch.GraphWatch`, configuration changes (``dock``, ``undock``,
``joint_states``) :class:`~discus_ros.core.realtime.LiveConfiguration` (re-synthesised in a
worker process, :class:`~discus_ros.core.realtime.resynthesis_worker.ModelWorker`, waited for
on a second loader's thread, swapped in at a grid time by
:class:`~discus_ros.core.realtime.RealtimeResponse`); this node moves messages in and out,
ticked by :class:`~discus_ros.ros.ticker.Ticker` (on the wall clock a thread waking at each
output's grid time; with ``use_sim_time`` a ROS-clock timer at ``rate_hz``).
"""

import functools
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from discus_ros.core.realtime import exact_seconds, ModelWorker, RealtimeResponse
from discus_ros.nodes.response_configuration import ConfigurationRequests
from discus_ros.nodes.response_outputs import (OUTPUT_PARAMETERS, output_settings,
                                               ResponseOutputs)
from discus_ros.nodes.response_params import (build_model, catch_up_count, control_values,
                                              model_key, MODEL_PARAMETERS, PARAMETERS,
                                              WRENCH_QOS)
from discus_ros.ros import convert as ros_convert
from discus_ros.ros.cdr import wrench_from_cdr
from discus_ros.ros.diagnostics import KeyedWarnings, summarise
from discus_ros.ros.failures import at_start, error_line, failed_response, guarded, refused
from discus_ros.ros.graph_watch import GraphWatch
from discus_ros.ros.loader import BackgroundLoader, model_file_problem
from discus_ros.ros.main import run_node
from discus_ros.ros.managed_node import fresh_qos, lifecycle_status, ManagedNode
from discus_ros.ros.marker_publishers import DeformationMarkers
from discus_ros.ros.parameters import nanoseconds
from discus_ros.ros.taken_input import TakenInput
from discus_ros.ros.ticker import FairLock, Ticker
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger


#: Outputs published under one hold of the node's lock when several are due (see _tick).
BURST_OUTPUTS = 10


class ResponseNode(ManagedNode):
    """Node integrating the station response to wrench messages (a managed node)."""

    def __init__(self, **kwargs):
        super().__init__('modal_response', PARAMETERS, **kwargs)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        # The response, held wrenches, schedule, params; fair: see _tick.
        self._lock = FairLock()
        self._warnings = KeyedWarnings(self, period_s=1.0)   # per (reason, frame)
        self._last_tick_ns, self._step_errors, self._is_active = None, 0, False
        self._ignored_inactive = 0          # wrenches received while not active
        self._run = self._station_name = self.scene = self._outputs = self._markers = None
        self._loader = self._builder = None
        self._wrench_input = TakenInput()   # attached to the subscription at configure
        self._requests = ConfigurationRequests(self)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._ticker = Ticker(self, self._tick, self._next_output_ns, self._in_slack,
                              self._take_wrenches)
        self._watch = GraphWatch(self)
        self.create_timer(1.0, self.on_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.start()

    # ------------------------------------------------------------------ read-only state

    @property
    def model(self):
        """Return the :class:`~discus_ros.core.response.ResponseModel` in service (or None)."""
        return None if self._run is None else self._run.simulator.model

    @property
    def loader(self):
        """Return the :class:`~discus_ros.ros.loader.BackgroundLoader` of model changes."""
        return self._loader

    @property
    def last_tick_ns(self):
        """Return the node clock time (ns) of the last integration tick (None: none yet)."""
        return self._last_tick_ns

    @property
    def wall_clock_thread_running(self):
        """Return whether the wall-clock integration thread runs (False with use_sim_time)."""
        return self._ticker.thread_running

    @property
    def change_loader(self):
        """Return the :class:`~discus_ros.ros.loader.BackgroundLoader` of re-syntheses."""
        return self._requests.loader

    # What the node's helpers (:class:`ConfigurationRequests`) work with.

    @property
    def lock(self):
        """Return the node's FairLock (the response, the held wrenches, the parameters)."""
        return self._lock

    @property
    def response(self):
        """Return the model in service on its clock, a ``RealtimeResponse`` (None: no model)."""
        return self._run

    @property
    def params(self):
        """Return the parameter values in service (dict)."""
        return self._params

    @property
    def warnings(self):
        """Return the node's :class:`~discus_ros.ros.diagnostics.KeyedWarnings`."""
        return self._warnings

    @property
    def active(self):
        """Return whether the node integrates (lifecycle state active)."""
        return self._is_active

    @property
    def outputs(self):
        """Return the :class:`~discus_ros.nodes.response_outputs.ResponseOutputs` (or None)."""
        return self._outputs

    @property
    def counters(self):
        """Return the counters reported on /diagnostics (dict of int)."""
        return {**self._run.counters(), 'step_errors': self._step_errors}

    # ------------------------------------------------------------------ lifecycle

    def _configure(self):
        """Load the model; create the outputs, the inputs and the workers (configure)."""
        params = self._params
        # Re-syntheses of configurations in a worker process (no GIL shared with the
        # integration), started when the model can change; closed at cleanup.
        self._builder = self.own(ModelWorker(local=not params['resynthesis_process']),
                                 ModelWorker.close)
        loaded = at_start(build_model, *model_key(params), params['articulation_step'],
                          self._builder)
        self._run = RealtimeResponse(*self._periods_ns(), *self._limits(params))
        self._run.on_swap = self._requests.on_swap
        self._outputs = ResponseOutputs(
            self, create=functools.partial(self.create_managed_publisher, overrides=True),
            destroy=self.destroy_managed_publisher)
        self._outputs.configure(self._output_settings(params)[0])
        self._install(loaded)
        self._loader = self.own(BackgroundLoader(self, self._on_loaded, model_key(params)),
                                BackgroundLoader.close)
        # A thread of its own waits for the re-syntheses (a model reload has the other).
        self._requests.configure()
        self._markers = DeformationMarkers(self, self._deformation)
        qos = fresh_qos(WRENCH_QOS)     # the watch keeps this profile: overridden in place
        # The integration thread may take the wrenches itself (wrench_input, node_input).
        wake = self.own(self.create_guard_condition(lambda: None), self.destroy_guard_condition)
        self._wrench_input = TakenInput(wake.trigger, raw=True)
        self._wrench_input.attach(self.create_managed_subscription(
            WrenchStamped, 'wrench', self.on_wrench, qos, overrides=True,
            event_callbacks=self._watch.subscription_events('wrench', qos),
            callback_group=self._wrench_input))
        self._wrench_depth = max(1, qos.depth)
        self.own(self.create_service(Trigger, 'reset', self.on_reset), self.destroy_service)
        self.own(self.create_service(Trigger, 'reset_load_peaks', self.on_reset_load_peaks),
                 self.destroy_service)
        self.get_logger().info(
            f'{self._station_name}: {self.model.mode_count} elastic modes, '
            f'{params["rate_hz"]:g} Hz integration, {1e9 / self._periods_ns()[1]:g} Hz '
            f'output ({self._output_settings()[1]}), frames: '
            f'{", ".join(self.model.frame_names)}')

    def _activate(self):
        """Start integrating at the node clock's present (the state kept, no wrench held)."""
        with self._lock:
            self._run.schedule.restart()
            self._is_active = True
        self._start_integration()
        self._configure_markers()

    def _deactivate(self):
        """Stop integrating and drawing; the response's state is kept."""
        self._is_active = False
        self._ticker.stop()
        self._wrench_input.hand_back()      # counted as ignored by the executor again
        if self._markers is not None:
            self._markers.configure(0.0, False)

    def _release(self):
        """Drop the model and the outputs (cleanup, or a configure that failed half-way)."""
        with self._lock:
            self._run = self.scene = self._station_name = None
            self._requests.release()
        markers, self._markers, self._outputs = self._markers, None, None
        self._loader = self._builder = None   # closed with the owned entities
        if markers is not None:
            markers.close()     # a plain publisher (the outputs' are owned, destroyed after)

    # ------------------------------------------------------------------ setup

    def _install(self, loaded):
        """Put a model in service: a simulator at rest, a new grid, the load publishers."""
        self._station_name, model, sim, self.scene, live = loaded
        self._run.install(sim, live)
        self._outputs.install(model)
        self._outputs.release()

    def _on_loaded(self, key, loaded, error):
        """Put a model loaded in the background in service; else restore its parameters."""
        if error:
            self.get_logger().error(f'model not loaded, the one in service stays: {error}')
            self.set_parameters([Parameter(n, value=v)
                                 for n, v in zip(MODEL_PARAMETERS, self._loader.in_service)])
            return
        with self._lock:
            self._install(loaded)
        self.get_logger().info(f'model in service: {key[0]}, {self.model.mode_count} elastic '
                               'modes (the station restarts at rest)')

    @staticmethod
    def _limits(params):
        """Return the wrench timeout and stamp lead (ns), the force and torque bounds."""
        return (nanoseconds(params['wrench_timeout_s']), nanoseconds(params['max_stamp_lead_s']),
                params['max_force_n'], params['max_torque_nm'])

    def _periods_ns(self, params=None):
        """Return the integration and output periods (ns) of ``params`` (the node's)."""
        params = self._params if params is None else params
        rate = params['rate_hz']
        publish = params['publish_rate_hz'] or rate
        return nanoseconds(1.0 / rate), nanoseconds(1.0 / publish)

    def _output_settings(self, params=None):
        """Return (values in effect, profile, why) of the output parameters (output_profile)."""
        params = self._params if params is None else params
        return output_settings(params, self._periods_ns(params)[1])

    def _start_integration(self):
        """Start or re-time the integration: a ROS timer on sim time, else a thread."""
        with self._lock:
            self._run.retime(*self._periods_ns())
            self._run.schedule.catch_up = catch_up_count(
                self._output_settings()[0]['output_catch_up'], self._periods_ns()[1])
        self._ticker.spin_ns = 1000 * self._params['integration_spin_us']
        if self._ticker.priority != self._params['integration_priority']:
            self._ticker.stop()     # a new thread takes the new priority
            self._ticker.priority = self._params['integration_priority']
        self._ticker.start(self._params['rate_hz'], self._sim_time)
        self._wrench_input.taken = (not self._sim_time
                                    and self._params['wrench_input'] == 'integration_thread')

    def _configure_markers(self, retime=True):
        """Draw the markers in the integration thread's slack (wall clock), else on a timer."""
        self._markers.scale = self._params['deformation_scale']
        self._markers.surfaces = self._params['marker_surfaces']
        if retime:
            self._markers.configure(self._params['marker_rate_hz'], timer=self._sim_time)

    def _in_slack(self, deadline_ns):
        markers = self._markers
        if markers is not None and self._is_active:
            markers.in_slack(deadline_ns)

    # ------------------------------------------------------------------ callbacks

    def on_wrench(self, msg, info):
        """Hold a valid wrench for its frame; drop and count an invalid one (executor)."""
        if not self._is_active:
            self._ignored_inactive += 1     # inactive: nothing integrated, nothing held
            return
        self._receive_wrench(msg, info, self.get_clock().now().nanoseconds)

    def _receive_wrench(self, msg, info, arrival_ns):
        """
        Hold a wrench arrived at ``arrival_ns`` (node clock); drop and count an invalid one.

        ``msg``: a WrenchStamped, or its serialized bytes (the integration thread's raw take).
        """
        try:
            if isinstance(msg, bytes):
                frame, values, stamp = wrench_from_cdr(msg)
            else:
                frame, values = ros_convert.wrench_from_message(msg)
                stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            # The middleware's reception time (system clock), for the latency on /diagnostics.
            received = None if self._sim_time else info.get('received_timestamp') or None
            with self._lock:
                drop = self._run.receive(frame, values, stamp, arrival_ns,
                                         info.get('publication_sequence_number'), received)
            if drop is not None:
                self._warnings.warn((drop.reason, drop.frame),
                                    f'wrench dropped ({drop.count} so far): {drop.message}')
        except Exception as exc:  # noqa: B902 - the node never dies on input
            self._warnings.warn('error', f'wrench ignored: {error_line(exc)}')

    def _next_output_ns(self):
        with self._lock:
            return self._run.schedule.next_output_ns()

    def _tick(self, now_ns):
        """Integrate to the node clock time ``now_ns``, publishing the outputs due by then."""
        # A burst of late outputs (after a stall: up to output_catch_up of them) goes out
        # BURST_OUTPUTS at a time, the lock released in between: a callback waiting for it
        # (a service, a parameter change) gets it then (FairLock), not after the burst.
        behind = True
        while behind:
            with self._lock:
                behind = self._tick_part(now_ns)

    def _tick_part(self, now_ns):
        """Publish up to BURST_OUTPUTS of the outputs due (under the lock); return if more."""
        if self._run is None:
            return False
        behind = False
        try:
            if self.get_clock().ros_time_is_active != self._sim_time:
                return False    # use_sim_time is changing; the clock follows after this callback
            if now_ns == 0:
                self._last_tick_ns = now_ns
                return False    # use_sim_time before the first /clock message
            self._take_wrenches(now_ns)
            # On the wall clock the node clock is the system clock: time.time_ns.
            for reason in self._run.tick(now_ns, self._publish,
                                         None if self._sim_time else time.time_ns,
                                         limit=BURST_OUTPUTS):
                self.get_logger().error(f'state reset to rest: {reason} (held wrenches '
                                        'forgotten)', throttle_duration_sec=1.0)
            behind = self._run.behind
        except Exception as exc:  # noqa: B902 - nothing may escape into spin
            if not self.context.ok():
                return False    # SIGINT while publishing: shutting down, not a failure
            self._step_errors += 1
            self._warnings.warn('tick', f'tick failed: {error_line(exc)}')
        for frame in self._run.integrator.pop_expired():
            self.get_logger().info(f'wrench at {frame!r} timed out')
        # Once the tick's work is done: a reader that saw it finds the state it left.
        self._last_tick_ns = now_ns
        return behind

    def _take_wrenches(self, now_ns):
        """Take the wrenches waiting, at their reception times (integration thread, node_input)."""
        with self._lock:
            if self._run is not None and self._wrench_input.taken and not self._sim_time:
                self._wrench_input.take(self._receive_wrench, self._wrench_depth, now_ns)

    def _publish(self, output):
        self._outputs.publish(self._run.simulator, output.time_ns)
        self._outputs.publish_peaks(self._run.peaks, output.time_ns)

    def _deformation(self):
        """Return (scene, generalised coordinates) for the markers, a copy under the lock."""
        with self._lock:
            if self.scene is None:         # a change prepared while the markers were off
                from discus_ros.scene import Scene
                self.scene = Scene(self.model.system)
            return self.scene, self._run.simulator.coordinates()

    @guarded(failed_response)
    def on_reset(self, request, response):
        """Put the station at rest, forget the held wrenches, start the load peaks again."""
        with self._lock:
            self._run.reset()
            start = self._restart_peaks()
        response.success = True
        response.message = 'state reset' + ('' if start is None else
                                            f' at {exact_seconds(start)} s')
        return response

    @guarded(failed_response)
    def on_reset_load_peaks(self, request, response):
        """Start the running load peaks again from the present state (published at once)."""
        with self._lock:
            start = self._restart_peaks()
        response.success = True
        response.message = 'load peaks reset' + ('' if start is None else
                                                 f' at {exact_seconds(start)} s')
        return response

    def _restart_peaks(self):
        """Restart the peaks and publish them (under the lock); return the start (ns)."""
        self._run.reset_peaks()
        start = self._run.integrator.grid_ns
        self._outputs.publish_peaks(self._run.peaks, start or 0, force=True)
        return start

    @guarded(refused)
    def on_set_parameters(self, params):
        """Validate parameter changes; load a model in the background or re-time as needed."""
        new, refusal = PARAMETERS.update(self._params, params)
        sim_time = next((p.value for p in params if p.name == 'use_sim_time'), self._sim_time)
        if refusal or not isinstance(sim_time, bool):
            return refusal or SetParametersResult(successful=False,
                                                  reason='use_sim_time must be true or false')
        if not self.configured:         # kept for the next configure
            with self._lock:
                self._params, self._sim_time = new, sim_time
            return SetParametersResult(successful=True)
        key, changed = model_key(new), model_key(new) != model_key(self._params)
        # Only the file's metadata here: it is read on the loader's thread.
        problem = changed and key != self._loader.in_service and model_file_problem(key[0])
        if problem:
            return SetParametersResult(successful=False, reason=problem)
        old, switch = self._params, sim_time != self._sim_time
        if any(new[p.name] != old[p.name] for p in OUTPUT_PARAMETERS) or (
                self._periods_ns(new)[1] != self._periods_ns(old)[1]):
            # A publisher made now declares its QoS-override parameters: not from this callback.
            self.after_parameters_set(functools.partial(self._configure_outputs, new))
        with self._lock:
            self._params = new
            self._run.set_limits(*self._limits(new))
            self._builder.local = not new['resynthesis_process']
            if switch:
                # A new timeline: a new grid, without the held wrenches.
                self._sim_time = sim_time
                self._run.schedule.restart()
                self.get_logger().info(f'integrating on {"/clock" if sim_time else "the system"}'
                                       ' clock from the next tick (held wrenches forgotten)')
        if new['articulation_step'] != old['articulation_step']:
            with self._lock:
                self._run.live.step = new['articulation_step']
        if changed:
            self.after_parameters_set(functools.partial(self._load, key, new['articulation_step']))
        if not self._is_active:
            with self._lock:
                self._run.retime(*self._periods_ns())
            return SetParametersResult(successful=True)     # markers and clock: at activate
        timing = ('rate_hz', 'publish_rate_hz', 'integration_priority', 'integration_spin_us',
                  'wrench_input', 'output_catch_up', 'output_profile')
        if switch or any(new[n] != old[n] for n in timing):
            self._start_integration()
        self._configure_markers(switch or new['marker_rate_hz'] != old['marker_rate_hz'])
        return SetParametersResult(successful=True)

    def _configure_outputs(self, values):
        """Apply the output parameters (once they are stored)."""
        with self._lock:
            if self._outputs is not None:
                self._outputs.configure(self._output_settings(values)[0])

    def _load(self, key, articulation_step):
        """Load the model of ``key`` in the background (once its parameters are stored)."""
        if self._loader is not None and self._loader.request(key, functools.partial(
                build_model, *key, articulation_step, self._builder)):
            self.get_logger().info(f'loading {key[0]} (the model in service stays until then)')

    @guarded(lambda self, exc: None)
    def on_diagnostics(self):
        """Publish the status and the counters on /diagnostics."""
        self._wrench_input.poll_events()    # while the integration thread takes the wrenches
        problems, values = self._watch.check(self._sim_time)
        values.update(lifecycle_state=self.lifecycle_state,
                      wrenches_ignored_inactive=self._ignored_inactive)
        if not self.configured:
            self._publish_status(*lifecycle_status(self), '', values)
            return
        self._requests.loader.poll()    # a prepared change whose delivery trigger was lost
        with self._lock:
            parts = [self._run.status(), self._loader.status(), ([('WARN', (
                f'{self._step_errors} ticks failed'))] if self._step_errors else [], {}),
                self._requests.status(),
                ([('WARN', self._ticker.priority_error)] if self._ticker.priority_error else [],
                 {'integration_priority': self._ticker.priority})]
        values['model_file'] = self._loader.in_service[0]
        _, profile, why = self._output_settings()
        values['output_profile'] = f'{profile} ({why})'
        values.update(control_values(self._run.simulator))
        for more, more_values in parts:
            problems += more
            values.update(more_values, step_errors=self._step_errors)
        level, message = summarise(problems, 'running' if self._is_active else 'inactive')
        self._publish_status(level, message, self._station_name, values)

    def _publish_status(self, level, message, hardware_id, values):
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [ros_convert.diagnostic_status(
            f'{self.get_fully_qualified_name()}: response', level, message, hardware_id or '',
            values)]
        self._diag_pub.publish(msg)


def main(args=None):
    """Run the ``response_node`` executable until shutdown."""
    # Callbacks share the node's default group (integration has its own thread): one BLAS
    # thread and a short GIL switch interval keep that thread on time (node_common).
    return run_node('response_node', ResponseNode, SingleThreadedExecutor, args,
                    blas_threads=1, switch_interval_s=0.0002)


if __name__ == '__main__':
    sys.exit(main())
