"""
The integration of ``response_node``: wrenches in, ticks of the response, the outputs due out.

:class:`Integration` takes the node, as
:class:`~discus_ros.nodes.response_configuration.ConfigurationRequests` does. It owns the
:class:`~discus_ros.ros.ticker.Ticker` (on the wall clock a thread waking at each output's
grid time, with ``use_sim_time`` a ROS-clock timer at ``rate_hz``) and the wrench input
(:class:`~discus_ros.ros.taken_input.TakenInput`: the integration thread takes the waiting
wrenches itself when ``wrench_input`` is ``integration_thread``). Each tick integrates the
node's :class:`~discus_ros.core.realtime.RealtimeResponse` to the node clock and publishes the
outputs due through the node's
:class:`~discus_ros.nodes.response_outputs.ResponseOutputs`, under the node's lock. A bad
wrench is dropped and counted, a failed tick counted: nothing escapes into the executor.
Docs: docs/ros.md ("response_node", "Timekeeping").
"""

import time

from discus_ros.nodes.response_params import catch_up_count, outputs_in_effect, periods_ns
from discus_ros.ros import convert as ros_convert
from discus_ros.ros.cdr import wrench_from_cdr
from discus_ros.ros.failures import error_line
from discus_ros.ros.taken_input import TakenInput
from discus_ros.ros.ticker import Ticker


#: Outputs published under one hold of the node's lock when several are due (see tick).
BURST_OUTPUTS = 10


class Integration:
    """
    The response node's integration loop and wrench input.

    Attributes
    ----------
    ticker : Ticker
        Wakes the integration (thread or timer).
    wrench_input : TakenInput
        The wrench subscription's input (attached at configure).
    step_errors : int
        Ticks that failed.
    last_tick_ns : int or None
        Node clock time (ns) of the last tick (None: none yet).

    """

    def __init__(self, node):
        self._node = node
        self.ticker = Ticker(node, self.tick, self.next_output_ns, self.in_slack,
                             self.take_wrenches)
        self.wrench_input = TakenInput()
        self.step_errors = 0
        self.last_tick_ns = None
        self._depth = 1

    def attach(self, subscribe, qos):
        """Create the wrench subscription with ``subscribe(callback_group)`` (configure)."""
        node = self._node
        wake = node.own(node.create_guard_condition(lambda: None), node.destroy_guard_condition)
        self.wrench_input = TakenInput(wake.trigger, raw=True)
        self.wrench_input.attach(subscribe(self.wrench_input))
        self._depth = max(1, qos.depth)

    def start(self):
        """Start or re-time the integration with the node's parameters."""
        node, params = self._node, self._node.params
        periods = periods_ns(params)
        with node.lock:
            node.response.retime(*periods)
            node.response.schedule.catch_up = catch_up_count(
                outputs_in_effect(params)[0]['output_catch_up'], periods[1])
        self.ticker.spin_ns = 1000 * params['integration_spin_us']
        if self.ticker.priority != params['integration_priority']:
            self.ticker.stop()     # a new thread takes the new priority
            self.ticker.priority = params['integration_priority']
        self.ticker.start(params['rate_hz'], node.sim_time)
        self.wrench_input.taken = (not node.sim_time
                                   and params['wrench_input'] == 'integration_thread')

    def stop(self):
        """Stop integrating; the wrenches go back to the executor (counted as ignored)."""
        self.ticker.stop()
        self.wrench_input.hand_back()

    def in_slack(self, deadline_ns):
        """Draw the markers in the time left before ``deadline_ns`` (integration thread)."""
        markers = self._node.markers
        if markers is not None and self._node.active:
            markers.in_slack(deadline_ns)

    def receive(self, msg, info, arrival_ns):
        """
        Hold a wrench arrived at ``arrival_ns`` (node clock); drop and count an invalid one.

        ``msg``: a WrenchStamped, or its serialized bytes (the integration thread's raw take).
        """
        node = self._node
        try:
            if isinstance(msg, bytes):
                frame, values, stamp = wrench_from_cdr(msg)
            else:
                frame, values = ros_convert.wrench_from_message(msg)
                stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            # The middleware's reception time (system clock), for the latency on /diagnostics.
            received = None if node.sim_time else info.get('received_timestamp') or None
            with node.lock:
                drop = node.response.receive(frame, values, stamp, arrival_ns,
                                             info.get('publication_sequence_number'), received)
            if drop is not None:
                node.warnings.warn((drop.reason, drop.frame),
                                   f'wrench dropped ({drop.count} so far): {drop.message}')
        except Exception as exc:  # noqa: B902 - the node never dies on input
            node.warnings.warn('error', f'wrench ignored: {error_line(exc)}')

    def next_output_ns(self):
        """Return the node clock time (ns) of the next output due."""
        with self._node.lock:
            return self._node.response.schedule.next_output_ns()

    def tick(self, now_ns):
        """Integrate to the node clock time ``now_ns``, publishing the outputs due by then."""
        # A burst of late outputs (after a stall: up to output_catch_up of them) goes out
        # BURST_OUTPUTS at a time, the lock released in between: a callback waiting for it
        # (a service, a parameter change) gets it then (FairLock), not after the burst.
        behind = True
        while behind:
            with self._node.lock:
                behind = self._tick_part(now_ns)

    def _tick_part(self, now_ns):
        """Publish up to BURST_OUTPUTS of the outputs due (under the lock); return if more."""
        node, run = self._node, self._node.response
        if run is None:
            return False
        behind = False
        try:
            if node.get_clock().ros_time_is_active != node.sim_time:
                return False    # use_sim_time is changing; the clock follows after this callback
            if now_ns == 0:
                self.last_tick_ns = now_ns
                return False    # use_sim_time before the first /clock message
            self.take_wrenches(now_ns)
            # On the wall clock the node clock is the system clock: time.time_ns.
            for reason in run.tick(now_ns, self._publish,
                                   None if node.sim_time else time.time_ns,
                                   limit=BURST_OUTPUTS):
                node.get_logger().error(f'state reset to rest: {reason} (held wrenches '
                                        'forgotten)', throttle_duration_sec=1.0)
            behind = run.behind
        except Exception as exc:  # noqa: B902 - nothing may escape into spin
            if not node.context.ok():
                return False    # SIGINT while publishing: shutting down, not a failure
            self.step_errors += 1
            node.warnings.warn('tick', f'tick failed: {error_line(exc)}')
        for frame in run.integrator.pop_expired():
            node.get_logger().info(f'wrench at {frame!r} timed out')
        # Once the tick's work is done: a reader that saw it finds the state it left.
        self.last_tick_ns = now_ns
        return behind

    def take_wrenches(self, now_ns):
        """Take the wrenches waiting, at their reception times (integration thread)."""
        node = self._node
        with node.lock:
            if node.response is not None and self.wrench_input.taken and not node.sim_time:
                self.wrench_input.take(self.receive, self._depth, now_ns)

    def _publish(self, output):
        run = self._node.response
        self._node.outputs.publish(run.simulator, output.time_ns)
        self._node.outputs.publish_peaks(run.peaks, output.time_ns)

    def status(self):
        """Return (problems, values) for /diagnostics: failed ticks, the thread's priority."""
        problems = [('WARN', f'{self.step_errors} ticks failed')] if self.step_errors else []
        if self.ticker.priority_error:
            problems.append(('WARN', self.ticker.priority_error))
        return problems, {'integration_priority': self.ticker.priority,
                          'step_errors': self.step_errors}
