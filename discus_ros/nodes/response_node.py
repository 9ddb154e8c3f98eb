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
``joint_states``) :class:`~discus_ros.nodes.response_configuration.ConfigurationRequests`, the
wrench input and the ticks :class:`~discus_ros.nodes.response_integration.Integration`. This
module is the node's parameters, QoS, lifecycle and callbacks.
"""

import functools
import sys

from diagnostic_msgs.msg import DiagnosticArray
from discus_ros.core.realtime import exact_seconds, ModelWorker, RealtimeResponse
from discus_ros.nodes.response_configuration import ConfigurationRequests
from discus_ros.nodes.response_integration import Integration
from discus_ros.nodes.response_outputs import OUTPUT_PARAMETERS, ResponseOutputs
from discus_ros.nodes.response_params import (build_model, control_values, model_key,
                                              MODEL_PARAMETERS, outputs_in_effect, PARAMETERS,
                                              periods_ns, wrench_limits, WRENCH_QOS)
from discus_ros.ros import convert as ros_convert
from discus_ros.ros.diagnostics import KeyedWarnings, summarise
from discus_ros.ros.failures import at_start, failed_response, guarded, refused
from discus_ros.ros.graph_watch import GraphWatch
from discus_ros.ros.loader import BackgroundLoader, model_file_problem
from discus_ros.ros.main import run_node
from discus_ros.ros.managed_node import fresh_qos, lifecycle_status, ManagedNode
from discus_ros.ros.marker_publishers import DeformationMarkers
from discus_ros.ros.ticker import FairLock
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger


class ResponseNode(ManagedNode):
    """Node integrating the station response to wrench messages (a managed node)."""

    def __init__(self, **kwargs):
        super().__init__('modal_response', PARAMETERS, **kwargs)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        # The response, held wrenches, schedule, params; fair: see Integration.tick.
        self._lock = FairLock()
        self._warnings = KeyedWarnings(self, period_s=1.0)   # per (reason, frame)
        self._is_active, self._ignored_inactive = False, 0   # wrenches received while inactive
        self._run = self._station_name = self.scene = self._outputs = self._markers = None
        self._loader = self._builder = None
        self._requests = ConfigurationRequests(self)
        self.integration = Integration(self)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._watch = GraphWatch(self)
        self.create_timer(1.0, self.on_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.start()

    # ------------------------------------------------------------------ read-only state
    # What tests, the node's helpers (ConfigurationRequests, Integration) and users read.

    model = property(lambda self: None if self._run is None else self._run.simulator.model,
                     doc='The ResponseModel in service (None: no model).')
    response = property(lambda self: self._run,
                        doc='The model in service on its clock, a RealtimeResponse (or None).')
    loader = property(lambda self: self._loader, doc='The BackgroundLoader of model changes.')
    change_loader = property(lambda self: self._requests.loader,
                             doc='The BackgroundLoader of the re-syntheses.')
    lock = property(lambda self: self._lock,
                    doc='The FairLock of the response, the held wrenches, the parameters.')
    params = property(lambda self: self._params, doc='The parameter values in service.')
    sim_time = property(lambda self: self._sim_time, doc='Whether the node runs on /clock.')
    warnings = property(lambda self: self._warnings, doc="The node's KeyedWarnings.")
    active = property(lambda self: self._is_active, doc='Whether the node integrates.')
    outputs = property(lambda self: self._outputs, doc='The ResponseOutputs (or None).')
    markers = property(lambda self: self._markers, doc='The DeformationMarkers (or None).')
    last_tick_ns = property(lambda self: self.integration.last_tick_ns,
                            doc='Node clock time (ns) of the last tick (None: none yet).')
    wall_clock_thread_running = property(
        lambda self: self.integration.ticker.thread_running,
        doc='Whether the wall-clock integration thread runs (False with use_sim_time).')

    @property
    def counters(self):
        """Return the counters reported on /diagnostics (dict of int)."""
        return {**self._run.counters(), 'step_errors': self.integration.step_errors}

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
        self._run = RealtimeResponse(*periods_ns(params), *wrench_limits(params))
        self._run.on_swap = self._requests.on_swap
        self._outputs = ResponseOutputs(
            self, create=functools.partial(self.create_managed_publisher, overrides=True),
            destroy=self.destroy_managed_publisher)
        self._outputs.configure(outputs_in_effect(params)[0])
        self._install(loaded)
        self._loader = self.own(BackgroundLoader(self, self._on_loaded, model_key(params)),
                                BackgroundLoader.close)
        # A thread of its own waits for the re-syntheses (a model reload has the other).
        self._requests.configure()
        self._markers = DeformationMarkers(self, self._deformation)
        qos = fresh_qos(WRENCH_QOS)     # the watch keeps this profile: overridden in place
        # The integration thread may take the wrenches itself (wrench_input).
        self.integration.attach(lambda group: self.create_managed_subscription(
            WrenchStamped, 'wrench', self.on_wrench, qos, overrides=True,
            event_callbacks=self._watch.subscription_events('wrench', qos),
            callback_group=group), qos)
        self.own(self.create_service(Trigger, 'reset', self.on_reset), self.destroy_service)
        self.own(self.create_service(Trigger, 'reset_load_peaks', self.on_reset_load_peaks),
                 self.destroy_service)
        self.get_logger().info(
            f'{self._station_name}: {self.model.mode_count} elastic modes, '
            f'{params["rate_hz"]:g} Hz integration, {1e9 / periods_ns(params)[1]:g} Hz '
            f'output ({outputs_in_effect(params)[1]}), frames: '
            f'{", ".join(self.model.frame_names)}')

    def _activate(self):
        """Start integrating at the node clock's present (the state kept, no wrench held)."""
        with self._lock:
            self._run.schedule.restart()
            self._is_active = True
        self.integration.start()
        self._configure_markers()

    def _deactivate(self):
        """Stop integrating and drawing; the response's state is kept."""
        self._is_active = False
        self.integration.stop()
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

    def _configure_markers(self, retime=True):
        """Draw the markers in the integration thread's slack (wall clock), else on a timer."""
        self._markers.scale = self._params['deformation_scale']
        self._markers.surfaces = self._params['marker_surfaces']
        if retime:
            self._markers.configure(self._params['marker_rate_hz'], timer=self._sim_time)

    # ------------------------------------------------------------------ callbacks

    def on_wrench(self, msg, info):
        """Hold a valid wrench for its frame; drop and count an invalid one (executor)."""
        if not self._is_active:
            self._ignored_inactive += 1     # inactive: nothing integrated, nothing held
            return
        self.integration.receive(msg, info, self.get_clock().now().nanoseconds)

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
                periods_ns(new)[1] != periods_ns(old)[1]):
            # A publisher made now declares its QoS-override parameters: not from this callback.
            self.after_parameters_set(functools.partial(self._configure_outputs, new))
        with self._lock:
            self._params = new
            self._run.set_limits(*wrench_limits(new))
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
                self._run.retime(*periods_ns(new))
            return SetParametersResult(successful=True)     # markers and clock: at activate
        timing = ('rate_hz', 'publish_rate_hz', 'integration_priority', 'integration_spin_us',
                  'wrench_input', 'output_catch_up', 'output_profile')
        if switch or any(new[n] != old[n] for n in timing):
            self.integration.start()
        self._configure_markers(switch or new['marker_rate_hz'] != old['marker_rate_hz'])
        return SetParametersResult(successful=True)

    def _configure_outputs(self, values):
        """Apply the output parameters (once they are stored)."""
        with self._lock:
            if self._outputs is not None:
                self._outputs.configure(outputs_in_effect(values)[0])

    def _load(self, key, articulation_step):
        """Load the model of ``key`` in the background (once its parameters are stored)."""
        if self._loader is not None and self._loader.request(key, functools.partial(
                build_model, *key, articulation_step, self._builder)):
            self.get_logger().info(f'loading {key[0]} (the model in service stays until then)')

    @guarded(lambda self, exc: None)
    def on_diagnostics(self):
        """Publish the status and the counters on /diagnostics."""
        # The wrench subscription's events, while the integration thread takes its messages.
        self.integration.wrench_input.poll_events()
        problems, values = self._watch.check(self._sim_time)
        values.update(lifecycle_state=self.lifecycle_state,
                      wrenches_ignored_inactive=self._ignored_inactive)
        if not self.configured:
            self._publish_status(*lifecycle_status(self), '', values)
            return
        self._requests.loader.poll()    # a prepared change whose delivery trigger was lost
        with self._lock:
            parts = [self._run.status(), self._loader.status(), self.integration.status(),
                     self._requests.status()]
        values['model_file'] = self._loader.in_service[0]
        _, profile, why = outputs_in_effect(self._params)
        values['output_profile'] = f'{profile} ({why})'
        values.update(control_values(self._run.simulator))
        for more, more_values in parts:
            problems += more
            values.update(more_values)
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
