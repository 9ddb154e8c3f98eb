r"""
The time grid: per-period stepping of a response, and the output times on that grid.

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

Load samples (:meth:`GridIntegrator.sample_loads`, for the running peaks of
:mod:`discus_ros.core.peaks`; the bookkeeping is
:class:`~discus_ros.core.peaks.LoadSampler`'s). The integrator can take the interface
loads of every state it passes, not only of those an output publishes: at every grid time
:math:`t_{k+1}` the loads :math:`C x(t_{k+1}) + D u_k` with the input held over
the period that ends there (what ``discus simulate`` takes its peaks from), and,
where the input sample changes at a grid time, also :math:`C x + D u` with the new
one; the state at the end of an advance with the input then held is the
simulator's own outputs (those an output there publishes). Over periods merged
after a stall only the ends of the merged steps are taken. The samples wait in
:meth:`GridIntegrator.take_loads` for the caller, which keeps them only once the
state is found healthy.

Outputs (:class:`OutputSchedule`). Outputs are due at the ideal times
:math:`s_0 + m\,T` (*T* the output period, :math:`s_0` the grid origin), each
published at the first grid time at or after it, so a period that does not
divide the grid's keeps its mean. A caller waking when several are due gets
them oldest first, each the state at its own grid time, up to
:attr:`OutputSchedule.catch_up` of them (1, the default: the latest only); the
earlier ones are skipped and counted. With a catch-up of a few outputs a wake-up
a few periods late costs no output: the late ones go out at once, in order, and
a stream of outputs (a recorded time series, a filter downstream) has no hole
where the loads peaked; beyond it (a stall, or outputs that cost more than
their period) the older ones are skipped, so the node never falls further
behind than the catch-up. The lateness of an output is the time from the
oldest output due to its publication, and it is late when that exceeds *T*
(the deadline of an output is the next one's time).
"""

from dataclasses import dataclass
import math

from ..errors import InputError
from ..peaks import LoadSampler
from ..response import AppliedWrench

#: Periods a late :meth:`GridIntegrator.advance` integrates one by one (beyond: merged).
DEFAULT_MAX_CATCH_UP = 20000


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
        self.period_ns = positive_int('period_ns', period_ns)
        self.timeout_ns = None if timeout_ns is None else positive_int('timeout_ns', timeout_ns)
        self.max_catch_up = positive_int('max_catch_up', max_catch_up)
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
        #: The loads of every state passed (:meth:`sample_loads`; None: not taken).
        self.sampler = None
        self._held = None       # the input held at the end of the last advance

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
        period_ns = positive_int('period_ns', period_ns)
        if self.origin_ns is not None:
            self.origin_ns = self.grid_ns
            self.index = 0
        self.period_ns = period_ns
        if self.sampler is not None:
            self.sampler.period_ns = period_ns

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
        new.sample_loads(self.sampler is not None)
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
            new._held = new._input(new._sample(new.origin_ns)[0])
            simulator.hold_input(new._held)
            if new.sampler is not None:
                new.sampler.final(new.origin_ns)    # the state carried over, on the new model
        else:
            simulator.hold_input(new._input({}))
        return new, stopped

    def clear(self):
        """Forget every held and pending wrench (the simulator then holds none)."""
        self._events.clear()
        self._held = self._input({})
        self.simulator.hold_input(self._held)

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

    # ------------------------------------------------------------------ load samples

    @property
    def sampling(self):
        """Return whether the loads of every state passed are taken (:meth:`sample_loads`)."""
        return self.sampler is not None

    def sample_loads(self, on=True):
        """Take (or stop taking) the loads of every state passed (module docstring)."""
        self.sampler = LoadSampler(self.simulator, self.period_ns) if on else None

    def take_loads(self):
        """Return the load samples since the last call (:meth:`LoadSampler.take`)."""
        if self.sampler is None:
            return None, [], None
        return self.sampler.take()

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
            self._held = self._input(self._sample(now)[0])
            self.simulator.hold_input(self._held)
            if self.sampler is not None:
                self.sampler.final(now)
            return 0
        return self.advance_index(self.index_at(now))

    def advance_index(self, target):
        """Integrate up to grid point ``target`` (an index); return the periods integrated."""
        steps = int(target) - self.index
        if steps <= 0 or self.origin_ns is None:
            return 0
        sim, period = self.simulator, self.period_ns
        keep = self.sampler
        h = period * 1e-9
        t = self.grid_ns
        u = self._held
        if keep:
            keep.settle(u)
        merge = steps - self.max_catch_up
        if merge > 0:
            self.merged += merge
            while merge > 0:
                # One exact step to the next period whose input sample differs (an arrival or
                # a timeout): the same input as period by period, in far fewer steps.
                self._prune(t)
                wrenches, change = self._sample(t)
                new = self._input(wrenches)
                if keep and new is not u:
                    keep.state(t, new)              # the loads once the input changed
                u = new
                n = merge if change == math.inf else min(merge, -((t - change) // period))
                sim.step_input(n * h, u)
                t += n * period
                merge -= n
                if keep:
                    keep.state(t, u)
        wrenches, change = self._sample(t)
        new = self._input(wrenches)
        # (An input changed at the start, as a wrench that came while the caller was busy
        # counts from this grid time: the loads there once it acts are a sample.)
        segment = keep.start(t, new, new is not u) if keep else None
        u = new
        for _ in range(min(steps, self.max_catch_up)):
            if t >= change:
                self._prune(t)      # keeps the event lists short: a sample looks at the head
                wrenches, change = self._sample(t)
                new = self._input(wrenches)
                if keep and new is not u:
                    keep.close(segment, t)
                    segment = keep.start(t, new, True)
                u = new
            sim.step_input(h, u)
            t += period
        self.ticks += min(steps, self.max_catch_up)
        self.index = int(target)
        self._prune(t)
        held = self._held = self._input(self._sample(t)[0])
        sim.hold_input(held)
        if keep:
            # Up to the end of the last period; that one is the final sample (the
            # simulator's outputs) unless the input changes here.
            keep.close(segment, t, final=held is u)
            keep.final(t)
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
    catch_up : int
        Most outputs one wake-up gets when several are due (>= 1; see the module
        docstring).

    Attributes
    ----------
    outputs, missed, late : int
        Outputs published, output times skipped, outputs published late
        (:meth:`published` with a clock time).

    """

    def __init__(self, integrator, period_ns, catch_up=1):
        self.integrator = integrator
        self.period_ns = positive_int('period_ns', period_ns)
        self._catch_up = positive_int('catch_up', catch_up)
        self.next_ns = None     # ideal time of the next output (None: at the first advance)
        self.outputs = 0
        self.missed = 0
        self.late = 0
        self._max_lateness_ns = 0

    @property
    def catch_up(self):
        """Most outputs one wake-up gets when several are due (>= 1; module docstring)."""
        return self._catch_up

    @catch_up.setter
    def catch_up(self, value):
        self._catch_up = positive_int('catch_up', value)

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
        self.period_ns = positive_int('period_ns', period_ns)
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
        Integrate to the next output due by ``now_ns``; return it (:class:`Output`), or None.

        That is the oldest output due, or when more than :attr:`catch_up` are due the
        oldest of the last :attr:`catch_up` (the earlier ones skipped); call again with
        the same ``now_ns`` for the next one, until None. The first call, or one with
        ``now_ns`` before the grid time (the clock jumped back), starts a new grid at
        ``now_ns`` whose origin is the first output. Periods after the output returned
        are not integrated (see :meth:`GridIntegrator.advance`).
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
        # Output times due: next_ns, next_ns + T, ..., the last at or before grid point k_now.
        due_count = (integ.time_of(k_now) - self.next_ns) // period + 1
        skipped = max(0, due_count - self.catch_up)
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


def positive_int(name, value):
    """Return ``value`` as a positive int; an InputError naming ``name`` otherwise."""
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise InputError(f'{name} must be a positive integer, got {value!r}') from None
    if v <= 0 or v != value:
        raise InputError(f'{name} must be a positive integer, got {value!r}')
    return v
