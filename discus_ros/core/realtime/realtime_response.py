r"""
Stepping a forced response on a fixed time grid from wrenches that arrive at any time.

The pieces, each with its rules in its own docstring: the time grid (per-period stepping of a
:class:`~discus_ros.core.response.ResponseSimulator` from wrenches that arrive at any time,
catch-up, clock jumps, the output schedule) in :mod:`~discus_ros.core.realtime.time_grid`; the
admission of wrench messages and the count of those lost on the way in
:mod:`~discus_ros.core.realtime.wrench_admission`; configuration changes on a clock in
:mod:`~discus_ros.core.realtime.live_configuration`. Times are integer nanoseconds of one
clock, the caller's (ROS time in the node: wall or simulated).

The whole of it (:class:`RealtimeResponse`): a simulator on a clock, for the
node, in one object: wrenches received (admission, held on the grid), ticks
(the output due published, the state checked), counters.

State health. After every advance the simulator's state is checked
(:meth:`ResponseSimulator.health`); one that is not physical (not finite, or
beyond the state limit) is reset to rest with the held wrenches forgotten
before anything is published, counted, and its reason kept: a poisoned state
never reaches an output and never outlives the tick that found it.

Load peaks (:attr:`RealtimeResponse.peaks`, a :class:`~discus_ros.core.peaks.LoadPeaks`).
The loads of every state the integration passes (:meth:`GridIntegrator.sample_loads`),
across configuration changes, are folded into running peaks once the state is found
healthy; they start again with a new model and on :meth:`RealtimeResponse.reset_peaks`.
A peak therefore does not depend on the output rate, nor on outputs late or skipped.

:class:`RealtimeResponse` combines the other modules of :mod:`discus_ros.core.realtime`
(its face names them all).
"""

from collections import deque

import numpy as np

from .time_grid import GridIntegrator, OutputSchedule, positive_int
from .wrench_admission import Drop, SequenceGaps, WrenchAdmission
from ..peaks import LoadPeaks


def exact_seconds(time_ns):
    """Return integer nanoseconds as seconds with all nine decimals, exactly (no float)."""
    sec, nanosec = divmod(int(time_ns), 1000000000)
    return f'{sec}.{nanosec:09d}'


#: A wrench-to-output latency (p99) this much beyond two output periods is a WARN: the node
#: falls behind its input (a full subscription history, a thread starved of the CPU).
BEHIND_NS = 50000000


class InputLatency:
    """
    The node's share of a wrench's latency: its reception to the first output reflecting it.

    A wrench accepted with its arrival (the time it counts from on the grid) and its
    reception (the time the middleware received it, no later than the arrival) is
    reflected in the first output whose grid time is at or after the arrival; the
    latency is the clock just after that output was published minus the reception.
    It leaves out the transport on either side and the receiver, which the node does
    not see. Wall clock only: on simulated time nothing is recorded.
    """

    def __init__(self, pending=10000, window=100000):
        self._pending = deque(maxlen=pending)     # (arrival_ns, received_ns), arrival order
        self._done = deque(maxlen=window)

    def accepted(self, arrival_ns, received_ns):
        """Record a wrench held from ``arrival_ns`` and received at ``received_ns``."""
        self._pending.append((int(arrival_ns), int(min(received_ns, arrival_ns))))

    def published(self, grid_ns, clock_ns):
        """Record the wrenches an output at ``grid_ns`` reflects, published by ``clock_ns``."""
        pending, done = self._pending, self._done
        while pending and pending[0][0] <= grid_ns:
            done.append(clock_ns - pending.popleft()[1])

    def clear(self):
        """Forget the wrenches waiting for an output (a reset, a new model)."""
        self._pending.clear()

    def take(self):
        """Return {p50, p99, max (ms), count} since the previous call (empty strings: none)."""
        done, self._done = self._done, deque(maxlen=self._done.maxlen)
        if not done:
            return {'wrench_to_output_p50_ms': '', 'wrench_to_output_p99_ms': '',
                    'wrench_to_output_max_ms': '', 'wrench_to_output_count': 0}
        ms = np.asarray(done, dtype=float) * 1e-6
        p50, p99 = np.percentile(ms, [50, 99])
        return {'wrench_to_output_p50_ms': f'{p50:.3f}', 'wrench_to_output_p99_ms': f'{p99:.3f}',
                'wrench_to_output_max_ms': f'{ms.max():.3f}', 'wrench_to_output_count': len(ms)}


class RealtimeResponse:
    """
    A response on a clock: admission, grid integration, output schedule, state health.

    Parameters
    ----------
    period_ns, publish_period_ns : int
        Integration and output periods (ns).
    timeout_ns, max_lead_ns : int
        Wrench timeout and largest stamp lead (ns), :class:`WrenchAdmission`.
    max_force_n, max_torque_nm : float, optional
        Wrench bounds applied to every model installed (None: the model's own).

    Attributes
    ----------
    admission : WrenchAdmission
    gaps : SequenceGaps
    schedule : OutputSchedule
    simulator : ResponseSimulator
        The state (None before :meth:`install`).
    integrator : GridIntegrator
    latency : InputLatency
        Reception to the first output reflecting it, per wrench (wall clock).
    peaks : LoadPeaks
        The running peaks of the interface loads over every state integrated (module
        docstring).
    resets : int
        States found not physical and reset to rest.
    unhealthy : str
        Reason of the last reset ('' before any).

    """

    def __init__(self, period_ns, publish_period_ns, timeout_ns, max_lead_ns, max_force_n=None,
                 max_torque_nm=None):
        self.admission = WrenchAdmission(timeout_ns, max_lead_ns)
        self.gaps = SequenceGaps()
        self.latency = InputLatency()
        self.peaks = LoadPeaks()
        self.schedule = OutputSchedule(None, publish_period_ns)
        self.period_ns = positive_int('period_ns', period_ns)
        self.simulator = self.integrator = self.live = None
        self._ready = None
        #: Whether the last :meth:`tick` left outputs due for the next call (its ``limit``).
        self.behind = False
        self._budget = None
        self.resets, self.unhealthy = 0, ''
        #: Configuration changes applied, the grid time of the last (ns), its stopped frames.
        self.swaps, self.last_swap_ns, self.stopped_frames = 0, None, []
        #: Called as ``on_swap(change)`` right after a configuration change (under the lock).
        self.on_swap = None
        self._reported_resets = 0
        self._bounds = None
        self.set_limits(timeout_ns, max_lead_ns, max_force_n, max_torque_nm)

    def install(self, simulator, live=None):
        """
        Put ``simulator`` in service (a new model): a new grid, no held wrenches.

        ``live`` (:class:`LiveConfiguration`, optional) follows the configuration changes
        of that model; a change ready for the previous one is forgotten.
        """
        self.simulator = simulator
        self.live = live
        self._ready = None
        self.integrator = GridIntegrator(simulator, self.period_ns, self.admission.timeout_ns)
        self.integrator.sample_loads()
        self.schedule.follow(self.integrator)
        self.latency.clear()
        self.peaks.reset()
        self._apply_bounds()

    def change_ready(self, change, now_ns):
        """
        Apply ``change`` (prepared by :meth:`LiveConfiguration.prepare`) at a grid time.

        It applies at the first grid time at or after both ``change.time_ns`` and
        ``now_ns`` (when it became ready), as the integration reaches it (:meth:`tick`);
        it replaces a change ready and not yet applied.
        """
        self._ready = (change, max(int(change.time_ns), int(now_ns)))

    @property
    def change_due_ns(self):
        """Return the clock time the change ready applies at or after (None: none ready)."""
        return None if self._ready is None else self._ready[1]

    def _apply_change(self, now_ns, publish, clock_ns, reasons):
        """
        Integrate to the grid time of the change ready, if due by ``now_ns``, and swap.

        Returns whether outputs due before it are left for the next call (a budget).
        """
        if self._ready is None:
            return False
        change, due = self._ready
        integ = self.integrator
        if not integ.started or due > int(now_ns):
            return False
        target = max(integ.index_at_or_after(due), integ.index)
        if integ.time_of(target) > int(now_ns):
            return False
        upcoming = self.schedule.next_output_ns()
        if upcoming is not None and upcoming < integ.time_of(target):
            # Outputs due before the change: published first, as they would have been.
            if self._publish_due(integ.time_of(target) - 1, publish, clock_ns, reasons):
                return True
        integ.advance_index(target)
        self._check_health(reasons)     # (and its load samples taken, on the old model)
        self._ready = None
        self.swap(change)
        self._check_health(reasons)
        return False

    def swap(self, change):
        """
        Carry the state over ``change`` now, at the integrator's grid time; return it applied.

        The simulator goes on on the new model (same time); the grid, the output schedule
        and the counters go on; the held wrenches are re-made on the new model, those at
        frames it lacks stop (:attr:`stopped_frames`). ``on_swap(change)``, when set, is
        called then (the node installs its outputs for the new model).
        """
        sim = self.simulator
        self._take_loads(sim.health() is None)      # the old model's, before it goes
        model, x, v = self.live.carry(change, *sim.modal_coordinates())
        sim.reconfigure(model, x, v)
        self.integrator, self.stopped_frames = self.integrator.transfer(sim)
        self.schedule.integrator = self.integrator
        self._apply_bounds()
        self.swaps += 1
        self.last_swap_ns = self.integrator.grid_ns
        if self.on_swap is not None:
            self.on_swap(change)
        return change

    def retime(self, period_ns, publish_period_ns):
        """Change the integration and output periods (the grid goes on from its time)."""
        self.period_ns = positive_int('period_ns', period_ns)
        self.integrator.retime(period_ns)
        self.schedule.retime(publish_period_ns)

    def set_limits(self, timeout_ns, max_lead_ns, max_force_n=None, max_torque_nm=None):
        """
        Change the wrench timeout and the largest stamp lead (ns), and the wrench bounds.

        The bounds (N, N m; None: unchanged) apply to the model in service at once and
        to every model installed later (``ResponseModel.max_force_n``, ``max_torque_nm``).
        """
        self.admission.timeout_ns = positive_int('timeout_ns', timeout_ns)
        self.admission.max_lead_ns = positive_int('max_lead_ns', max_lead_ns)
        if max_force_n is not None:
            self._bounds = (float(max_force_n), float(max_torque_nm))
        if self.integrator is not None:
            self.integrator.timeout_ns = self.admission.timeout_ns
            self._apply_bounds()

    def _apply_bounds(self):
        if self._bounds is not None:
            self.simulator.model.max_force_n, self.simulator.model.max_torque_nm = self._bounds

    def reset(self):
        """Put the station at rest and forget the held wrenches (the peaks are kept)."""
        self.simulator.reset()
        self.integrator.clear()
        self.latency.clear()

    def reset_peaks(self):
        """Start the load peaks again from the state at the current grid time."""
        self.integrator.take_loads()        # samples before now: not part of the new peaks
        start = self.integrator.grid_ns
        self.peaks.reset(start)
        if start is not None and self.simulator.health() is None:
            self.peaks.observe(self.simulator.model.interface_names, start,
                               self.simulator.interface_load_array())

    def _take_loads(self, healthy):
        """Fold the integrator's load samples into :attr:`peaks` (dropped if not healthy)."""
        folded, samples, final = self.integrator.take_loads()
        if not healthy:
            return
        names = self.simulator.model.interface_names
        if folded is not None:
            self.peaks.merge(folded)
        for times, loads in samples:
            self.peaks.observe(names, times, loads)
        if final is not None:
            self.peaks.observe_one(names, *final)

    def receive(self, frame, values, stamp, now_ns, sequence=None, received_ns=None):
        """
        Take one wrench message arriving at ``now_ns``; return None (held) or its :class:`Drop`.

        ``stamp`` is ``(sec, nanosec)``, ``sequence`` the publisher's sequence number
        (:class:`SequenceGaps`; None: unknown). See :meth:`WrenchAdmission.admit`.
        ``received_ns``: when the middleware received it (default ``now_ns``), for
        :attr:`latency`.
        """
        self.gaps.record(sequence)
        result = self.admission.admit(self.simulator.model, frame, values, stamp, now_ns)
        if isinstance(result, Drop):
            return result
        self.integrator.hold(result[0], now_ns, result[1])
        self.admission.accept()
        self.latency.accepted(now_ns, now_ns if received_ns is None else received_ns)
        return None

    def tick(self, now_ns, publish, clock_ns=None, limit=None):
        """
        Integrate to the outputs due by ``now_ns`` and ``publish(output)`` each, oldest first.

        When more are due than ``schedule.catch_up`` the older ones are skipped
        (:class:`OutputSchedule`).

        Parameters
        ----------
        now_ns : int
            Clock time of the tick.
        publish : callable
            ``publish(output)`` (:class:`Output`), the state then at ``output.time_ns``.
        clock_ns : callable, optional
            The clock after publishing, for the lateness counters (wall clock). None
            (simulated time): the state then follows the clock up to ``now_ns``.
        limit : int, optional
            On the wall clock, publish at most this many outputs in this call (a caller
            holding a lock over it releases the lock between calls, so that a burst of
            late outputs does not keep everyone else out); :attr:`behind` then says
            whether to call again with the same ``now_ns`` for the rest (the result is
            that of one call without a limit). None: every output due.

        Returns
        -------
        list of str
            Reasons of the states reset to rest in this tick (module docstring).

        """
        reasons = []
        self.behind = False
        self._budget = None if clock_ns is None else limit
        if not self.integrator.started:
            self.integrator.advance(now_ns)         # the grid's origin
        if self._apply_change(now_ns, publish, clock_ns, reasons):
            return reasons                          # outputs before the change still due
        if self._publish_due(now_ns, publish, clock_ns, reasons):
            return reasons
        if clock_ns is None:
            self.integrator.advance(now_ns)
            self._check_health(reasons)
        return reasons

    def _publish_due(self, now_ns, publish, clock_ns, reasons):
        """
        Publish the outputs due by ``now_ns``, oldest first, at most ``schedule.catch_up``.

        Returns whether the call's budget of outputs ran out first (:attr:`behind`).
        """
        for _ in range(self.schedule.catch_up):
            if self._budget is not None:
                if self._budget <= 0:
                    self.behind = True
                    return True
                self._budget -= 1
            output = self.schedule.advance(now_ns)
            if output is None:
                return False    # nothing integrated
            self._check_health(reasons)
            self._publish(output, publish, clock_ns)
        return False

    def _publish(self, output, publish, clock_ns):
        publish(output)
        if clock_ns is None:
            self.schedule.published(output, None)
            return
        now = clock_ns()
        self.schedule.published(output, now)
        self.latency.published(output.time_ns, now)

    def _check_health(self, reasons):
        reason = self.simulator.health()
        self._take_loads(not reason)
        if reason:
            self.reset()
            self.resets += 1
            self.unhealthy = reason
            reasons.append(reason)

    def counters(self):
        """Return the counters as a dict of int (drops by reason, accepted, lost, ticks, ...)."""
        integ, schedule = self.integrator, self.schedule
        out = {f'dropped_{k}': v for k, v in self.admission.dropped.items()}
        out.update(accepted=self.admission.accepted, lost=self.gaps.lost, ticks=integ.ticks,
                   missed_ticks=integ.merged, outputs=schedule.outputs,
                   missed_outputs=schedule.missed, late_outputs=schedule.late,
                   state_resets=self.resets)
        if self.live is not None:
            out.update({f'dropped_{k}': v for k, v in self.live.dropped.items()},
                       configuration_changes=self.live.changes)
        return out

    def status(self):
        """
        Return (problems, values) since the previous call, for a status report.

        ``problems`` is [(level, text)]: ``'ERROR'`` for states reset to rest,
        ``'WARN'`` for wrenches dropped or lost before reception, or held so long before
        the first output reflecting them (p99 beyond two output periods and
        :data:`BEHIND_NS`) that the node falls behind its input; ``values`` the
        counters, the response time, the wrenches acting, the frames, the pose order
        and the largest output lateness since the previous call; with a live
        configuration, the configuration values and where re-syntheses run
        (``resynthesis_worker``: ``thread``, or ``process <pid>`` and the workers
        restarted after one died).
        """
        sim, model = self.simulator, self.simulator.model
        values = {'elastic_modes': model.mode_count, 'sim_time_s': f'{sim.time:.6f}',
                  'active_wrenches': ', '.join(sorted(self.integrator.active())),
                  'frames': ', '.join(model.frame_names),
                  'pose_order': ', '.join(model.pose_names),
                  **self.counters(), 'output_lateness_max_ms':
                      f'{self.schedule.take_max_lateness_ns() * 1e-6:.3f}',
                  **self.latency.take()}
        problems = self._take_problems()
        p99 = values['wrench_to_output_p99_ms']
        if p99 and float(p99) * 1e6 > 2 * self.schedule.period_ns + BEHIND_NS:
            problems.append(('WARN', f'wrenches wait {p99} ms (p99) for the first output '
                             'reflecting them: the node falls behind its input'))
        live = self.live
        if live is not None:
            last = live.last_change
            values.update(
                configuration=live.configuration.describe(),
                drive_rates=', '.join(f'{n} {r:.6g} rad/s' for n, r in live.rates.items()),
                configuration_pending='' if live.pending is None else live.pending.describe(),
                last_change='' if last is None else last.describe(),
                last_change_time_s='' if self.last_swap_ns is None else
                exact_seconds(self.last_swap_ns),
                last_resynthesis_s='' if last is None else f'{last.resynthesis_s:.6f}')
            builder = live.cache.builder
            if builder is None or builder.local:
                values['resynthesis_worker'] = 'thread'
            else:
                pid = builder.pid
                values.update(resynthesis_worker=f'process {pid}' if pid else 'process (none)',
                              resynthesis_worker_restarts=builder.restarts)
            drops = live.take_new_drops()
            if drops:
                problems.append(('WARN', f'{drops} joint states or docking requests dropped '
                                 'in the last second'))
        return problems, values

    def _take_problems(self):
        drops, lost = self.admission.take_new_drops(), self.gaps.take_new_losses()
        resets, self._reported_resets = self.resets - self._reported_resets, self.resets
        problems = []
        if resets:
            problems.append(('ERROR', f'state reset to rest {resets} time(s): {self.unhealthy}'))
        if drops:
            problems.append(('WARN', f'{drops} wrenches dropped in the last second'))
        if lost:
            problems.append(('WARN', f'{lost} wrenches lost before reception in the last second'))
        return problems
