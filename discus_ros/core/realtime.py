r"""
Stepping a forced response on a fixed time grid from wrenches that arrive at any time.

A :class:`GridIntegrator` drives a :class:`~discus_ros.core.response.ResponseSimulator`
for a caller that lives on a clock (the ROS node, a test, a co-simulation): wrenches
arrive at arbitrary times and the caller asks, whenever it wakes up, for the
response at the present time. Times are integer nanoseconds of one clock, the
caller's (ROS time in the node: wall or simulated).

Grid. The integration runs on :math:`t_k = t_0 + k\,h`, *h* the ``period_ns``,
:math:`t_0` the time of the first :meth:`GridIntegrator.advance`. Every period is
integrated on its own with the one cached exact discretisation of the step *h*
(:meth:`ResponseSimulator.step`), however late or early the caller wakes up:
``advance(now)`` integrates every period that has ended by *now*, so the result
is a function of the wrench arrival times only, not of when the caller ran.

Input sampling (zero-order hold). Over the period :math:`[t_k, t_{k+1}]` each frame
carries the latest wrench that arrived at or before :math:`t_k`, unless that
wrench's stamp is older than ``timeout_ns`` at :math:`t_k` (it then stops acting).
After advancing to :math:`t_n` the simulator holds the wrenches sampled at
:math:`t_n` (:meth:`ResponseSimulator.hold_input`), so an output at :math:`t_n`
is :math:`y = C x(t_n) + D u(t_n)`: a wrench that arrived by :math:`t_n` shows at
once in the feed-through (the static residual part of the loads) and in the
dynamics from :math:`t_n` on. A wrench whose arrival time is at or before the last
integrated grid time (the caller was busy when it came) counts as arriving at
that grid time. Arrival times of one frame never go backwards (a later call with
an earlier time is taken at the time of the previous one).

Catch-up. A caller that wakes late gets every missed period integrated, each
with its own input sample, up to ``max_catch_up`` periods; beyond that the
older periods are merged into exact steps that each span a run of periods with
the same input sample (so a wrench still stops at its timeout), counted in
:attr:`GridIntegrator.merged`: a stall (a debugger, a suspended process, a jump
of the clock) costs bounded time, and the result differs from period-by-period
stepping by rounding only.

Clock jumps back. When *now* is before the last integrated grid time (a
simulation restarted its /clock), the grid restarts at *now*, the state is
kept and the held wrenches are forgotten (their times belong to the old
timeline).

Outputs (:class:`OutputSchedule`). Outputs are due at the ideal times
:math:`s_0 + m\,T` (*T* the output period, :math:`s_0` the grid origin), each
published at the first grid time at or after it, so a period that does not
divide the grid's keeps its mean. A caller waking when several are due gets
the latest one (the earlier ones are skipped and counted); the lateness of an
output is the time from the oldest output due to its publication, and it is
late when that exceeds *T* (the deadline of an output is the next one's time).

Admission (:class:`WrenchAdmission`). One message is checked in this order:
its frame (one of the model's), its values (six finite numbers within the
model's force and torque bounds, :meth:`ResponseModel.wrench`), its stamp (a
valid time: ``sec >= 0`` and ``nanosec < 1e9``), then its time: a wrench
stamped more than ``max_lead_ns`` ahead of the clock, or older than
``timeout_ns``, is refused; a zero stamp means "now" (the arrival time). A
refusal is a :class:`Drop`, counted by reason; its message quotes at most
:data:`QUOTE_CHARS` characters of what the peer sent (:func:`clipped`).

The whole of it (:class:`RealtimeResponse`): a simulator on a clock, for the
node, in one object: wrenches received (admission, held on the grid), ticks
(the output due published, the state checked), counters.

State health. After every advance the simulator's state is checked
(:meth:`ResponseSimulator.health`); one that is not physical (not finite, or
beyond the state limit) is reset to rest with the held wrenches forgotten
before anything is published, counted, and its reason kept: a poisoned state
never reaches an output and never outlives the tick that found it.

Lost messages (:class:`SequenceGaps`). The middleware gives each message the
sequence number its publisher wrote it with but not the publisher; gaps in
the runs of increasing numbers estimate the messages lost on the way (a flood
beyond what the subscriber takes, a full history).
"""

from collections import OrderedDict
from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .configuration import (carry_state, ConfigurationCache, DEFAULT_ARTICULATION_STEP,
                            slew_impulse)
from .errors import InputError
from .response import AppliedWrench

#: Periods a late :meth:`GridIntegrator.advance` integrates one by one (beyond: merged).
DEFAULT_MAX_CATCH_UP = 20000
#: Characters of a peer's text (a frame id) quoted in a message or used as a key.
QUOTE_CHARS = 80


def clipped(text, limit=QUOTE_CHARS):
    """Return ``text`` cut to ``limit`` characters, saying how long it was when cut."""
    text = str(text)
    if len(text) <= limit:
        return text
    return f'{text[:limit]}... ({len(text)} characters)'


class GridIntegrator:
    """
    Advance a simulator on a fixed grid, sampling time-stamped wrenches per period.

    Parameters
    ----------
    simulator : ResponseSimulator
        The state to advance (shared: the caller reads its outputs).
    period_ns : int
        Grid period (ns), > 0.
    timeout_ns : int or None
        A wrench whose stamp is older than this stops acting; None: never.
    max_catch_up : int
        Periods integrated one by one in one :meth:`advance`; older ones are merged.

    """

    def __init__(self, simulator, period_ns, timeout_ns=None, max_catch_up=DEFAULT_MAX_CATCH_UP):
        self.simulator = simulator
        self.period_ns = _positive_int('period_ns', period_ns)
        self.timeout_ns = None if timeout_ns is None else _positive_int('timeout_ns', timeout_ns)
        self.max_catch_up = _positive_int('max_catch_up', max_catch_up)
        self._frames = frozenset(simulator.model.frame_names)
        self._events = {}       # frame -> [(arrival_ns, stamp_ns, wrench tuple)], by arrival
        self._expired = []
        self.origin_ns = None
        self.index = 0
        #: Periods integrated one by one since construction.
        self.ticks = 0
        #: Periods merged into longer steps after a stall (see the module docstring).
        self.merged = 0
        #: Times the input vector was recomputed (the held set changed).
        self.input_updates = 0
        self._input_key = None
        self._input_value = None

    # ------------------------------------------------------------------ grid

    @property
    def started(self):
        """Return whether the grid has an origin (an :meth:`advance` happened)."""
        return self.origin_ns is not None

    @property
    def grid_ns(self):
        """Return the grid time the simulator is at (None before the first advance)."""
        if self.origin_ns is None:
            return None
        return self.time_of(self.index)

    def time_of(self, index):
        """Return the time of grid point ``index`` (grid started)."""
        return self.origin_ns + index * self.period_ns

    def index_at(self, time_ns):
        """Return the index of the last grid point at or before ``time_ns`` (grid started)."""
        return (int(time_ns) - self.origin_ns) // self.period_ns

    def index_at_or_after(self, time_ns):
        """Return the index of the first grid point at or after ``time_ns`` (grid started)."""
        return -((self.origin_ns - int(time_ns)) // self.period_ns)

    def restart(self):
        """Forget the grid and every wrench: the next :meth:`advance` starts a new grid."""
        self.clear()
        self.origin_ns = None
        self.index = 0

    def retime(self, period_ns):
        """Change the period; the new grid starts at the current grid time."""
        period_ns = _positive_int('period_ns', period_ns)
        if self.origin_ns is not None:
            self.origin_ns = self.grid_ns
            self.index = 0
        self.period_ns = period_ns

    # ------------------------------------------------------------------ wrenches

    def hold(self, wrench, arrival_ns, stamp_ns=None):
        """
        Record a wrench arriving at ``arrival_ns`` (replaces its frame's last).

        Parameters
        ----------
        wrench : AppliedWrench
            Checked at the edge by ``ResponseModel.wrench`` (not checked again).
        arrival_ns : int
            Clock time it starts to count from (see the module docstring).
        stamp_ns : int, optional
            Its stamp, from which the timeout counts; default ``arrival_ns``.

        Raises
        ------
        InputError
            Not an :class:`AppliedWrench` of a frame of this model; nothing is recorded.

        """
        if not isinstance(wrench, AppliedWrench) or wrench.frame not in self._frames:
            raise InputError(f'hold: expected a wrench checked by the model, got {wrench!r}')
        arrival = int(arrival_ns)
        grid = self.grid_ns
        if grid is not None and arrival < grid:
            arrival = grid
        events = self._events.setdefault(wrench.frame, [])
        if events and arrival < events[-1][0]:
            arrival = events[-1][0]
        stamp = arrival if stamp_ns is None else int(stamp_ns)
        events.append((arrival, stamp, wrench))

    def transfer(self, simulator):
        """
        Return a GridIntegrator on ``simulator`` (a new configuration) continuing this grid.

        The new one starts at this one's grid time with the same period, timeout and
        counters; each held or pending wrench is re-made on the new model
        (:meth:`ResponseModel.wrench`) and kept with its arrival and stamp, except at
        the frames the new model lacks (a vehicle's, once it undocked), whose wrenches
        stop: they are returned.

        Returns
        -------
        (GridIntegrator, list of str)
            The new integrator (its simulator holding the input sampled at the grid time)
            and the frames whose wrenches stopped.

        """
        new = GridIntegrator(simulator, self.period_ns, self.timeout_ns, self.max_catch_up)
        new.ticks, new.merged, new.input_updates = self.ticks, self.merged, self.input_updates
        stopped = []
        model = simulator.model
        for frame, events in self._events.items():
            if frame not in new._frames:
                stopped.append(frame)
                continue
            try:
                new._events[frame] = [(a, s, model.wrench(frame, w.value)) for a, s, w in events]
            except InputError:          # beyond the new model's bounds: it stops too
                stopped.append(frame)
        if self.origin_ns is not None:
            new.origin_ns, new.index = self.grid_ns, 0
            simulator.hold_input(new._input(new._sample(new.origin_ns)[0]))
        else:
            simulator.hold_input(new._input({}))
        return new, stopped

    def clear(self):
        """Forget every held and pending wrench (the simulator then holds none)."""
        self._events.clear()
        self.simulator.hold_input(self._input({}))

    def active(self, time_ns=None):
        """Return {frame: wrench} acting at ``time_ns`` (default: the current grid time)."""
        if time_ns is None:
            time_ns = self.grid_ns
        if time_ns is None:
            return {}
        return {f: tuple(w.value.tolist()) for f, w in self._sample(int(time_ns))[0].items()}

    def pop_expired(self):
        """Return and forget the frames whose wrench timed out since the last call."""
        out, self._expired = self._expired, []
        return out

    def _sample(self, t):
        """Return ({frame: wrench} at time ``t``, next time > t at which it may change)."""
        wrenches, change = {}, math.inf
        timeout = self.timeout_ns
        for frame, events in self._events.items():
            held = None
            for arrival, stamp, w in events:
                if arrival > t:
                    change = min(change, arrival)
                    break
                held = (stamp, w)
            if held is None:
                continue
            if timeout is None:
                wrenches[frame] = held[1]
            elif t - held[0] <= timeout:
                wrenches[frame] = held[1]
                change = min(change, held[0] + timeout + 1)
        return wrenches, change

    def _input(self, wrenches):
        """Return the input vector of the sampled wrenches (recomputed only when they change)."""
        key = tuple(id(w) for w in wrenches.values())
        if key != self._input_key:
            self._input_key = key
            self._input_value = self.simulator.model.input_vector(wrenches.values())
            self.input_updates += 1
        return self._input_value

    def _prune(self, t):
        """Drop events superseded at ``t``; note frames whose held wrench expired."""
        timeout = self.timeout_ns
        for frame in list(self._events):
            events = self._events[frame]
            last = None
            for i, (arrival, _, _) in enumerate(events):
                if arrival > t:
                    break
                last = i
            if last is None:
                continue
            if last:
                del events[:last]
            stamp = events[0][1]
            if timeout is not None and t - stamp > timeout:
                del events[0]
                if not events:
                    del self._events[frame]
                    self._expired.append(frame)

    # ------------------------------------------------------------------ stepping

    def advance(self, now_ns):
        """
        Integrate every period that has ended by ``now_ns``; return how many.

        The first call only sets the grid origin at ``now_ns``. See the module
        docstring for the input sampling, catch-up and clock jumps.
        """
        now = int(now_ns)
        if self.origin_ns is not None and now < self.grid_ns:
            self.restart()      # the clock jumped back: a new timeline
        if self.origin_ns is None:
            self.origin_ns, self.index = now, 0
            self.simulator.hold_input(self._input(self._sample(now)[0]))
            return 0
        return self.advance_index(self.index_at(now))

    def advance_index(self, target):
        """Integrate up to grid point ``target`` (an index); return the periods integrated."""
        steps = int(target) - self.index
        if steps <= 0 or self.origin_ns is None:
            return 0
        sim, period = self.simulator, self.period_ns
        h = period * 1e-9
        t = self.grid_ns
        merge = steps - self.max_catch_up
        if merge > 0:
            self.merged += merge
            while merge > 0:
                # One exact step to the next period whose input sample differs (an arrival or
                # a timeout): the same input as period by period, in far fewer steps.
                self._prune(t)
                wrenches, change = self._sample(t)
                n = merge if change == math.inf else min(merge, -((t - change) // period))
                sim.step_input(n * h, self._input(wrenches))
                t += n * period
                merge -= n
        wrenches, change = self._sample(t)
        u = self._input(wrenches)
        for _ in range(min(steps, self.max_catch_up)):
            if t >= change:
                self._prune(t)      # keeps the event lists short: a sample looks at the head
                wrenches, change = self._sample(t)
                u = self._input(wrenches)
            sim.step_input(h, u)
            t += period
        self.ticks += min(steps, self.max_catch_up)
        self.index = int(target)
        self._prune(t)
        sim.hold_input(self._input(self._sample(t)[0]))
        return steps


@dataclass(frozen=True)
class Output:
    """
    An output due: the grid time it is the state at, and its lateness bookkeeping.

    Attributes
    ----------
    time_ns : int
        Grid time of the output (its stamp).
    first_ns : int
        Grid time of the oldest output due (``time_ns`` unless some were skipped).
    skipped : int
        Output times passed over for this one.

    """

    time_ns: int
    first_ns: int
    skipped: int


class OutputSchedule:
    """
    Output times on the grid of a :class:`GridIntegrator`, and their counters.

    Parameters
    ----------
    integrator : GridIntegrator
        The integration the outputs sample (advanced by :meth:`advance`).
    period_ns : int
        Output period (ns), > 0; see the module docstring.

    Attributes
    ----------
    outputs, missed, late : int
        Outputs published, output times skipped, outputs published late
        (:meth:`published` with a clock time).

    """

    def __init__(self, integrator, period_ns):
        self.integrator = integrator
        self.period_ns = _positive_int('period_ns', period_ns)
        self.next_ns = None     # ideal time of the next output (None: at the first advance)
        self.outputs = 0
        self.missed = 0
        self.late = 0
        self._max_lateness_ns = 0

    def restart(self):
        """Forget the grid (:meth:`GridIntegrator.restart`): the next advance starts anew."""
        self.integrator.restart()
        self.next_ns = None

    def follow(self, integrator):
        """Sample another integrator (a new model; the counters go on), from its first advance."""
        self.integrator = integrator
        self.next_ns = None

    def retime(self, period_ns):
        """Change the output period; the next output is one period after the grid time."""
        self.period_ns = _positive_int('period_ns', period_ns)
        if self.integrator.started:
            self.next_ns = self.integrator.grid_ns + self.period_ns

    def next_output_ns(self):
        """Return the grid time of the next output (None before the first advance)."""
        integ = self.integrator
        if not integ.started or self.next_ns is None:
            return None
        return integ.time_of(integ.index_at_or_after(self.next_ns))

    def advance(self, now_ns):
        """
        Integrate to the latest output due by ``now_ns``; return it (:class:`Output`) or None.

        The first call, or one with ``now_ns`` before the grid time (the clock jumped
        back), starts a new grid at ``now_ns`` whose origin is the first output. Periods
        after the output returned are not integrated (see :meth:`GridIntegrator.advance`).
        """
        integ, now = self.integrator, int(now_ns)
        if not integ.started or self.next_ns is None or now < integ.grid_ns:
            integ.advance(now)
            self.next_ns = now
        k_now = integ.index_at(now)
        first = integ.index_at_or_after(self.next_ns)
        if first > k_now:
            return None
        period = self.period_ns
        skipped = (integ.time_of(k_now) - self.next_ns) // period
        due = self.next_ns + skipped * period
        integ.advance_index(integ.index_at_or_after(due))
        self.next_ns = due + period
        return Output(integ.grid_ns, integ.time_of(first), skipped)

    def published(self, output, now_ns=None):
        """
        Count ``output`` as published; with the clock time ``now_ns``, its lateness too.

        Without ``now_ns`` (simulated time, where lateness means nothing) only
        :attr:`outputs` counts.
        """
        self.outputs += 1
        if now_ns is None:
            return
        self.missed += output.skipped
        lateness = int(now_ns) - output.first_ns
        self._max_lateness_ns = max(self._max_lateness_ns, lateness)
        if lateness > self.period_ns:
            self.late += 1

    def take_max_lateness_ns(self):
        """Return the largest lateness (ns) since the previous call, and start anew."""
        value, self._max_lateness_ns = self._max_lateness_ns, 0
        return value


#: Reasons :class:`WrenchAdmission` counts a wrench dropped for.
DROP_REASONS = ('unknown_frame', 'non_finite', 'out_of_bounds', 'invalid_stamp', 'future_stamp',
                'stale')


@dataclass(frozen=True)
class Drop:
    """
    A wrench refused by :meth:`WrenchAdmission.admit`.

    Attributes
    ----------
    reason : str
        One of :data:`DROP_REASONS`.
    frame : str
        The frame id, :func:`clipped`.
    message : str
        Why, in one line (the frame quoted clipped).
    count : int
        Wrenches dropped for this reason so far, this one included.

    """

    reason: str
    frame: str
    message: str
    count: int


class WrenchAdmission:
    """
    Admission of wrenches (frame, values, stamp), and the counts of accepted and dropped ones.

    Parameters
    ----------
    timeout_ns : int
        A wrench whose stamp is older than this is stale (> 0).
    max_lead_ns : int
        A wrench stamped further than this ahead of the clock is refused (> 0).

    Attributes
    ----------
    accepted : int
        Wrenches counted by :meth:`accept`.
    dropped : dict
        Reason (:data:`DROP_REASONS`) -> wrenches counted by :meth:`drop`.

    """

    def __init__(self, timeout_ns, max_lead_ns):
        self.timeout_ns = _positive_int('timeout_ns', timeout_ns)
        self.max_lead_ns = _positive_int('max_lead_ns', max_lead_ns)
        self.accepted = 0
        self.dropped = dict.fromkeys(DROP_REASONS, 0)
        self._reported = 0

    def admit(self, model, frame, values, stamp, now_ns):
        """
        Check one wrench message; return ``(wrench, stamp_ns)`` or a :class:`Drop` (counted).

        Parameters
        ----------
        model : ResponseModel
            The model in service (frames and bounds).
        frame : str
            ``header.frame_id``.
        values : sequence of 6 float
            ``[Fx, Fy, Fz, Mx, My, Mz]``.
        stamp : (int, int)
            ``header.stamp`` as ``(sec, nanosec)``.
        now_ns : int
            Clock time of the arrival.

        Returns
        -------
        (AppliedWrench, int) or Drop
            The checked wrench and the stamp it counts from (module docstring),
            else the refusal. Accepted wrenches are counted by :meth:`accept`.

        """
        quoted = clipped(frame)
        if frame not in model.frame_names:
            return self._drop('unknown_frame', quoted, f'unknown frame {quoted!r} (frames: '
                              + ', '.join(model.frame_names) + ')')
        try:
            wrench = model.wrench(frame, values)
        except InputError as exc:       # not 6 finite numbers, or beyond the bounds
            finite = all(math.isfinite(v) for v in values)
            return self._drop('out_of_bounds' if finite else 'non_finite', quoted,
                              ' '.join(str(exc).split()))
        sec, nanosec = (int(v) for v in stamp)
        if sec < 0 or not 0 <= nanosec < 1000000000:
            return self._drop('invalid_stamp', quoted, f'frame {quoted!r}: stamp sec={sec}, '
                              f'nanosec={nanosec} is not a time (sec >= 0, nanosec < 1e9)')
        reason, stamp_ns = self.check_stamp(sec * 1000000000 + nanosec, now_ns)
        if reason:
            lead = (stamp_ns - int(now_ns)) * 1e-9
            return self._drop(reason, quoted, f'frame {quoted!r}: stamp ' + (
                f'{lead:.3f} s ahead of the clock' if reason == 'future_stamp' else
                f'{-lead:.3f} s old, older than the wrench timeout'))
        return wrench, stamp_ns

    def _drop(self, reason, frame, message):
        return Drop(reason, frame, message, self.drop(reason))

    def check_stamp(self, stamp_ns, now_ns):
        """
        Return (reason, stamp): reason None or ``'future_stamp'`` / ``'stale'``.

        ``stamp`` is the stamp the wrench counts from: ``stamp_ns``, or ``now_ns``
        when the stamp is zero (the arrival time). Nothing is counted here.
        """
        stamp, now = int(stamp_ns), int(now_ns)
        if stamp == 0:
            stamp = now
        if stamp - now > self.max_lead_ns:
            return 'future_stamp', stamp
        if now - stamp > self.timeout_ns:
            return 'stale', stamp
        return None, stamp

    def accept(self):
        """Count an accepted wrench."""
        self.accepted += 1

    def drop(self, reason):
        """Count a wrench dropped for ``reason``; return the count for that reason."""
        self.dropped[reason] += 1
        return self.dropped[reason]

    def take_new_drops(self):
        """Return the number of wrenches dropped since the previous call."""
        total = sum(self.dropped.values())
        fresh, self._reported = total - self._reported, total
        return fresh


class SequenceGaps:
    """
    Messages lost on the way, estimated from the publishers' sequence numbers.

    Each message carries the number its publisher wrote it with (1, 2, 3, ...
    per publisher; rmw's ``publication_sequence_number``) but not which
    publisher sent it. The numbers are sorted into at most ``runs`` runs: a
    number continues the run whose last number is the largest below it, and a
    jump in that run counts the numbers skipped as lost; a number that
    continues no run (a new or restarted publisher) starts one, replacing the
    run used least long ago. Exact for one publisher (of any number of
    frames); with several publishers a loss may be counted in another's run,
    so the total is an estimate. Memory: ``runs`` integers.

    Attributes
    ----------
    lost : int
        Messages counted as lost.

    """

    def __init__(self, runs=8):
        self._runs = OrderedDict()          # run id -> last number, least recently used first
        self._max_runs = _positive_int('runs', runs)
        self._next_id = 0
        self.lost = 0
        self._reported = 0

    @property
    def runs(self):
        """Return the number of runs followed (at most ``runs``)."""
        return len(self._runs)

    def record(self, number):
        """Record a message's sequence number (None or < 1: unknown, ignored); return its gap."""
        if number is None or number < 1:
            return 0
        number = int(number)
        best = max(((last, run) for run, last in self._runs.items() if last < number),
                   default=None)
        if best is None:
            if len(self._runs) >= self._max_runs:
                self._runs.popitem(last=False)
            self._runs[self._next_id] = number
            self._next_id += 1
            return 0
        last, run = best
        self._runs[run] = number
        self._runs.move_to_end(run)
        gap = number - last - 1
        self.lost += gap
        return gap

    def take_new_losses(self):
        """Return the messages counted as lost since the previous call."""
        fresh, self._reported = self.lost - self._reported, self.lost
        return fresh


#: Reasons :class:`LiveConfiguration` counts a joint state or a docking request dropped for.
CHANGE_DROP_REASONS = ('unknown_joint', 'non_finite_joint', 'malformed_joints', 'refused_change')


@dataclass(frozen=True)
class Stage:
    """
    One step of a :class:`Change`: a configuration, its drive rates, an optional slew.

    Attributes
    ----------
    configuration : Configuration
        The configuration of this step's model.
    rates : tuple of (str, float)
        Drive rates (rad/s) in the state's momentum after this step.
    slew : tuple or None
        ``(appendage, delta angle)``: after the carry-over, the displacement of a fast
        slew of that angle (:func:`~discus_ros.core.configuration.slew_impulse`).

    """

    configuration: object
    rates: tuple = ()
    slew: Optional[tuple] = None


@dataclass(eq=False)
class Change:
    """
    A configuration change requested, prepared off the integration path, applied at a grid time.

    Attributes
    ----------
    time_ns : int
        Earliest clock time it applies at (its grid time is the first at or after it,
        and after the models are ready).
    docking : tuple or None
        ``('dock', vehicle, velocity (6,))`` or ``('undock', vehicle, None)``.
    joints : dict
        Appendage -> ``(angle, rate)`` commanded (see :meth:`LiveConfiguration.joints`).
    stages : tuple of Stage
        The carry-overs, in order (the last one is the configuration after the change).
    models : tuple
        The ResponseModel of each stage (:meth:`LiveConfiguration.prepare`; empty before).
    resynthesis_s : float
        Seconds the models not cached took to build.

    """

    time_ns: int
    docking: Optional[tuple]
    joints: dict
    stages: tuple
    models: tuple = ()
    resynthesis_s: float = 0.0

    @property
    def configuration(self):
        """Return the configuration after the change."""
        return self.stages[-1].configuration

    @property
    def ready(self):
        """Return whether the models are built (:meth:`LiveConfiguration.prepare`)."""
        return len(self.models) == len(self.stages)

    def describe(self):
        """Return a one-line description: what changes, and the configuration after."""
        what = []
        if self.docking is not None:
            what.append(f'{self.docking[0]} {self.docking[1]}')
        for name, (angle, rate) in self.joints.items():
            what.append(f'{name} to {angle:.6g} rad' + (f' at {rate:.6g} rad/s' if rate else ''))
        return ', '.join(what) + ' -> ' + self.configuration.describe()


class LiveConfiguration:
    r"""
    The configuration of a station in a run on a clock: requests, their models, the carry-over.

    The ROS-free part of following docking, undocking and articulation commands in the
    response node (docs/ros.md, "Configuration changes"). A request (:meth:`dock`,
    :meth:`undock`, :meth:`joints`) makes a :class:`Change`, the latest pending one; a
    request made while a change is pending replaces it by one that includes both (an
    articulation command supersedes the pending articulation; one docking or undocking
    is pending at a time). :meth:`prepare` builds the change's models (the re-synthesis,
    on a worker thread: :class:`~discus_ros.core.configuration.ConfigurationCache` keeps
    them, and it is the only thread that uses the cache); :meth:`carry` carries a state
    over it at a grid time (:class:`RealtimeResponse` calls it).

    Joints. An articulated appendage is driven when its joint has a velocity: a rate
    :math:`\dot\theta \ne 0` is in the state's momentum :math:`p = M\dot q + \sum m_j
    \dot\theta_j` (kept by every carry-over), and the model in use is at the middle angle
    of the sub-interval of ``articulation_step`` the position starts, :math:`\theta +
    \mathrm{sign}(\dot\theta)\,s/2`; it is re-synthesised when a position reported leaves
    that sub-interval or the rate changes. A rate back to 0 stops the drive at the
    position (momentum kept). Without a velocity (or 0, the drive stopped), a position
    more than ``articulation_step`` from the model's angle is a step: the limit of a
    fast slew, :math:`\Delta q = -M^{-1} m_j \Delta\theta` in sub-steps of at most the
    articulation step at their middle angles (as a scenario's ``articulate: angle``);
    a smaller change is left until it adds up to more. Positions are not extrapolated.

    Parameters
    ----------
    station : Station
        The model as read (nothing docked, the file's angles).
    model_options : dict, optional
        Keyword arguments of :class:`~discus_ros.core.response.ResponseModel`.
    articulation_step : float
        Largest angle (rad) between two re-syntheses of a driven appendage (> 0).

    Attributes
    ----------
    configuration : Configuration
        The configuration of the model in service.
    rates : dict
        Appendage -> drive rate (rad/s) in the state's momentum.
    model : ResponseModel
        The model of ``configuration``.
    pending : Change or None
        The change requested and not yet applied.
    changes : int
        Changes applied.
    last_change : Change or None
        The last change applied (its ``resynthesis_s``).
    dropped : dict
        Reason (:data:`CHANGE_DROP_REASONS`) -> joints or requests dropped.

    """

    def __init__(self, station, model_options=None, articulation_step=DEFAULT_ARTICULATION_STEP):
        step = float(articulation_step)
        if not (math.isfinite(step) and step > 0.0):
            raise InputError(f'articulation step must be > 0 rad, got {articulation_step!r}')
        self.step = step
        self.cache = ConfigurationCache(station, model_options)
        self.configuration = self.cache.initial
        self.model = self.cache.model(self.configuration)
        self.rates = {}
        self.pending = None
        self.changes = 0
        self.last_change = None
        self.vehicles = tuple(v.name for v in station.vehicles)
        self.articulated = tuple(a.name for a in station.appendages
                                 if a.articulation is not None)
        self.dropped = dict.fromkeys(CHANGE_DROP_REASONS, 0)
        self._reported = 0

    # ------------------------------------------------------------------ requests

    def _refuse(self, reason, message):
        self.dropped[reason] += 1
        return InputError(message)

    def _base(self):
        """Return (docked vehicles after the pending docking, joints pending)."""
        pending = self.pending
        docked = self.configuration.docked
        if pending is not None and pending.docking is not None:
            docked = pending.stages[0].configuration.docked
        return docked, dict(pending.joints) if pending is not None else {}

    def dock(self, vehicle, velocity, time_ns):
        """
        Request the capture of ``vehicle`` at ``velocity`` (6,) from ``time_ns``; return a Change.

        Raises
        ------
        InputError
            Not a vehicle of the model, already docked, a docking or undocking pending,
            or a velocity not 6 finite numbers (counted as ``refused_change``).

        """
        values = [float(c) for c in velocity]
        if len(values) != 6 or not all(math.isfinite(c) for c in values):
            raise self._refuse('refused_change', f'dock {clipped(vehicle)!r}: the capture '
                               'velocity must be 6 finite numbers')
        return self._docking('dock', vehicle, values, time_ns)

    def undock(self, vehicle, time_ns):
        """Request the release of ``vehicle`` from ``time_ns``; return the change (see dock)."""
        return self._docking('undock', vehicle, None, time_ns)

    def _docking(self, action, vehicle, velocity, time_ns):
        quoted = clipped(vehicle)
        if vehicle not in self.vehicles:
            raise self._refuse('refused_change', f'{action} {quoted!r}: not a vehicle of the '
                               f'model (vehicles: {", ".join(self.vehicles) or "none"})')
        if self.pending is not None and self.pending.docking is not None:
            raise self._refuse('refused_change', f'{action} {quoted!r}: refused, '
                               f'{" ".join(self.pending.docking[:2])} is pending (one docking '
                               'or undocking at a time)')
        docked, joints = self._base()
        if (vehicle in docked) == (action == 'dock'):
            raise self._refuse('refused_change', f'{action} {quoted!r}: '
                               + ('already docked' if action == 'dock' else 'not docked'))
        when = int(time_ns) if self.pending is None else max(int(time_ns), self.pending.time_ns)
        return self._make(when, (action, vehicle, None if velocity is None else
                                 np.array(velocity)), joints)

    def joints(self, names, positions, velocities, time_ns):
        """
        Take one joint state (sensor_msgs/JointState's arrays); return (change or None, drops).

        ``velocities`` may be empty (positions only). A joint that is not an articulated
        appendage, or whose position or velocity is not finite, is dropped; a message
        whose arrays do not match is dropped whole. ``drops`` is [(reason, message)],
        counted. The change (None: nothing to change) replaces the pending one.
        """
        names, positions, velocities = list(names), list(positions), list(velocities)
        if len(positions) != len(names) or (velocities and len(velocities) != len(names)):
            self.dropped['malformed_joints'] += 1
            return None, [('malformed_joints', f'joint state dropped: {len(names)} names, '
                           f'{len(positions)} positions, {len(velocities)} velocities')]
        drops, wanted = [], {}
        for i, name in enumerate(names):
            quoted = clipped(name)
            if name not in self.articulated:
                self.dropped['unknown_joint'] += 1
                drops.append(('unknown_joint', f'joint {quoted!r} dropped: not an articulated '
                              f'appendage (articulated: {", ".join(self.articulated) or "none"})'))
                continue
            angle = float(positions[i])
            rate = float(velocities[i]) if velocities else 0.0
            if not (math.isfinite(angle) and math.isfinite(rate)):
                self.dropped['non_finite_joint'] += 1
                drops.append(('non_finite_joint', f'joint {quoted!r} dropped: position '
                              f'{angle!r}, velocity {rate!r} (finite numbers expected)'))
                continue
            wanted[name] = (angle, rate)
        docked, joints = self._base()
        changed = False
        for name, (angle, rate) in wanted.items():
            model_angle, model_rate = self._target(name, joints)
            if rate != 0.0:
                half = math.copysign(0.5 * self.step, rate)
                if rate != model_rate or abs(angle - model_angle) > 0.5 * self.step:
                    joints[name] = (angle + half, rate)
                    changed = True
            elif model_rate != 0.0 or abs(angle - model_angle) > self.step:
                joints[name] = (angle, 0.0)
                changed = True
        if not changed:
            return None, drops
        pending = self.pending
        when = int(time_ns) if pending is None else max(int(time_ns), pending.time_ns)
        return self._make(when, None if pending is None else pending.docking, joints), drops

    def _target(self, name, joints):
        """Return (model angle, rate) of appendage ``name`` once ``joints`` are applied."""
        if name in joints:
            return joints[name]
        return self.configuration.angle(name), self.rates.get(name, 0.0)

    def _make(self, time_ns, docking, joints):
        """Make the change from the configuration in service; it becomes the pending one."""
        conf, rates = self.configuration, dict(self.rates)
        stages = []
        if docking is not None:
            conf = conf.with_vehicle(docking[1], docked=docking[0] == 'dock')
            stages.append(Stage(conf, tuple(rates.items())))
        for name, (angle, rate) in joints.items():
            start = conf.angle(name)
            if rate == 0.0 and rates.get(name, 0.0) == 0.0 and angle != start:
                # A step: a fast slew in sub-steps of at most the articulation step.
                count = max(1, int(math.ceil(abs(angle - start) / self.step)))
                for k in range(count):
                    a0 = start + (angle - start) * k / count
                    a1 = start + (angle - start) * (k + 1) / count
                    stages.append(Stage(conf.with_angle(name, 0.5 * (a0 + a1)),
                                        tuple(rates.items()), (name, a1 - a0)))
            conf = conf.with_angle(name, angle)
            if rate:
                rates[name] = rate
            else:
                rates.pop(name, None)
        stages.append(Stage(conf, tuple(rates.items())))
        self.pending = Change(int(time_ns), docking, dict(joints), tuple(stages))
        return self.pending

    # ------------------------------------------------------------------ models and carry-over

    def prepare(self, change):
        """
        Build the models of ``change`` (the re-synthesis: worker thread); return it, ready.

        Only this method and the constructor use the cache.
        """
        models, built = [], 0.0
        for stage in change.stages:
            cached = self.cache.cached(stage.configuration)
            models.append(self.cache.model(stage.configuration))
            if not cached:
                built += self.cache.build_seconds.get(stage.configuration, 0.0)
        change.models, change.resynthesis_s = tuple(models), built
        return change

    def carry(self, change, x, v):
        """
        Carry the modal state (x, v) over ``change`` (prepared); return (model, x, v).

        The change is then in service: ``configuration``, ``rates`` and ``model`` follow
        it, and it is no longer pending.
        """
        if not change.ready:
            raise InputError('carry: the change is not prepared')
        model, rates = self.model, self.rates
        for i, (stage, new) in enumerate(zip(change.stages, change.models)):
            new_rates = dict(stage.rates)
            capture = None
            if i == 0 and change.docking is not None and change.docking[0] == 'dock':
                capture = {change.docking[1]: change.docking[2]}
            x, v = carry_state(model, new, x, v, rates, new_rates, capture)
            if stage.slew is not None:
                x = x + slew_impulse(new, *stage.slew)
            model, rates = new, new_rates
        self.configuration, self.rates, self.model = change.configuration, rates, model
        self.changes += 1
        self.last_change = change
        if self.pending is change:
            self.pending = None
        return model, x, v

    def take_new_drops(self):
        """Return the joints and requests dropped since the previous call."""
        total = sum(self.dropped.values())
        fresh, self._reported = total - self._reported, total
        return fresh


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
    resets : int
        States found not physical and reset to rest.
    unhealthy : str
        Reason of the last reset ('' before any).

    """

    def __init__(self, period_ns, publish_period_ns, timeout_ns, max_lead_ns, max_force_n=None,
                 max_torque_nm=None):
        self.admission = WrenchAdmission(timeout_ns, max_lead_ns)
        self.gaps = SequenceGaps()
        self.schedule = OutputSchedule(None, publish_period_ns)
        self.period_ns = _positive_int('period_ns', period_ns)
        self.simulator = self.integrator = self.live = None
        self._ready = None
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
        self.schedule.follow(self.integrator)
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
        """Integrate to the grid time of the change ready, if due by ``now_ns``, and swap."""
        if self._ready is None:
            return
        change, due = self._ready
        integ = self.integrator
        if not integ.started or due > int(now_ns):
            return
        target = max(integ.index_at_or_after(due), integ.index)
        if integ.time_of(target) > int(now_ns):
            return
        upcoming = self.schedule.next_output_ns()
        if upcoming is not None and upcoming < integ.time_of(target):
            # An output due before the change: published first, as it would have been.
            output = self.schedule.advance(integ.time_of(target) - 1)
            self._check_health(reasons)
            if output is not None:
                self._publish(output, publish, clock_ns)
        integ.advance_index(target)
        self._ready = None
        self.swap(change)
        self._check_health(reasons)

    def swap(self, change):
        """
        Carry the state over ``change`` now, at the integrator's grid time; return it applied.

        The simulator goes on on the new model (same time); the grid, the output schedule
        and the counters go on; the held wrenches are re-made on the new model, those at
        frames it lacks stop (:attr:`stopped_frames`). ``on_swap(change)``, when set, is
        called then (the node installs its outputs for the new model).
        """
        sim = self.simulator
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
        self.period_ns = _positive_int('period_ns', period_ns)
        self.integrator.retime(period_ns)
        self.schedule.retime(publish_period_ns)

    def set_limits(self, timeout_ns, max_lead_ns, max_force_n=None, max_torque_nm=None):
        """
        Change the wrench timeout and the largest stamp lead (ns), and the wrench bounds.

        The bounds (N, N m; None: unchanged) apply to the model in service at once and
        to every model installed later (``ResponseModel.max_force_n``, ``max_torque_nm``).
        """
        self.admission.timeout_ns = _positive_int('timeout_ns', timeout_ns)
        self.admission.max_lead_ns = _positive_int('max_lead_ns', max_lead_ns)
        if max_force_n is not None:
            self._bounds = (float(max_force_n), float(max_torque_nm))
        if self.integrator is not None:
            self.integrator.timeout_ns = self.admission.timeout_ns
            self._apply_bounds()

    def _apply_bounds(self):
        if self._bounds is not None:
            self.simulator.model.max_force_n, self.simulator.model.max_torque_nm = self._bounds

    def reset(self):
        """Put the station at rest and forget the held wrenches."""
        self.simulator.reset()
        self.integrator.clear()

    def receive(self, frame, values, stamp, now_ns, sequence=None):
        """
        Take one wrench message arriving at ``now_ns``; return None (held) or its :class:`Drop`.

        ``stamp`` is ``(sec, nanosec)``, ``sequence`` the publisher's sequence number
        (:class:`SequenceGaps`; None: unknown). See :meth:`WrenchAdmission.admit`.
        """
        self.gaps.record(sequence)
        result = self.admission.admit(self.simulator.model, frame, values, stamp, now_ns)
        if isinstance(result, Drop):
            return result
        self.integrator.hold(result[0], now_ns, result[1])
        self.admission.accept()
        return None

    def tick(self, now_ns, publish, clock_ns=None):
        """
        Integrate to the latest output due by ``now_ns`` and ``publish(output)`` it.

        Parameters
        ----------
        now_ns : int
            Clock time of the tick.
        publish : callable
            ``publish(output)`` (:class:`Output`), the state then at ``output.time_ns``.
        clock_ns : callable, optional
            The clock after publishing, for the lateness counters (wall clock). None
            (simulated time): the state then follows the clock up to ``now_ns``.

        Returns
        -------
        list of str
            Reasons of the states reset to rest in this tick (module docstring).

        """
        reasons = []
        if not self.integrator.started:
            self.integrator.advance(now_ns)         # the grid's origin
        self._apply_change(now_ns, publish, clock_ns, reasons)
        output = self.schedule.advance(now_ns)
        self._check_health(reasons)
        if output is not None:
            self._publish(output, publish, clock_ns)
        if clock_ns is None:
            self.integrator.advance(now_ns)
            self._check_health(reasons)
        return reasons

    def _publish(self, output, publish, clock_ns):
        publish(output)
        self.schedule.published(output, None if clock_ns is None else clock_ns())

    def _check_health(self, reasons):
        reason = self.simulator.health()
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
        ``'WARN'`` for wrenches dropped or lost before reception; ``values`` the
        counters, the response time, the wrenches acting, the frames, the pose order
        and the largest output lateness since the previous call.
        """
        sim, model = self.simulator, self.simulator.model
        values = {'elastic_modes': model.mode_count, 'sim_time_s': f'{sim.time:.6f}',
                  'active_wrenches': ', '.join(sorted(self.integrator.active())),
                  'frames': ', '.join(model.frame_names),
                  'pose_order': ', '.join(model.pose_names),
                  **self.counters(), 'output_lateness_max_ms':
                      f'{self.schedule.take_max_lateness_ns() * 1e-6:.3f}'}
        problems = self._take_problems()
        live = self.live
        if live is not None:
            last = live.last_change
            values.update(
                configuration=live.configuration.describe(),
                drive_rates=', '.join(f'{n} {r:.6g} rad/s' for n, r in live.rates.items()),
                configuration_pending='' if live.pending is None else live.pending.describe(),
                last_change='' if last is None else last.describe(),
                last_change_time_s='' if self.last_swap_ns is None else
                f'{self.last_swap_ns * 1e-9:.9f}',
                last_resynthesis_s='' if last is None else f'{last.resynthesis_s:.6f}')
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


def _positive_int(name, value):
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise InputError(f'{name} must be a positive integer, got {value!r}') from None
    if v <= 0 or v != value:
        raise InputError(f'{name} must be a positive integer, got {value!r}')
    return v
