r"""
Scenarios: a timeline of loads and configuration changes in simulated time.

The scenario file (its events, read and checked) is :mod:`discus_ros.core.scenario.file`.

The configuration physics (how the state is carried over) is
:mod:`discus_ros.core.response.configuration`. Between changes the input is constant and the
response exact (zero-order hold, :class:`~discus_ros.core.response.ResponseSimulator`): events
fall at their exact times, not on the output grid. A linear history is held over each step at
its value at the step's middle (the exact mean of a linear segment: its sample times are
breakpoints); a held history changes at its sample times.

:func:`run_scenario` returns a :class:`ScenarioResult`: the final state, each interface load's
peak magnitude per component with the time it was reached (over every step, across the
changes), and the changes as they happened (with the re-synthesis time of each new
configuration); samples on the output grid go to a ``sink`` (e.g. a CSV writer).

Before anything runs, every articulation is checked against the re-synthesis budget of one
change (:data:`~discus_ros.core.response.configuration.MAX_ARTICULATION_SUBSTEPS`): a step's
sub-steps (``|angle - angle before| / articulation_step``, the angle as written: a step of 7
rad turns the appendage more than a turn) and a drive's sub-intervals within the run (``|rate|
(min(until, duration) - time) / articulation_step``); more is one line naming the event and the
field.
"""

from dataclasses import dataclass, field
import itertools
import math

import numpy as np

from .file import check_against
from ..errors import InputError
from ..inputs import Location
from ..peaks import NamedPeaks
from ..response import (carry_state, ConfigurationCache, configured_station,
                        DEFAULT_ARTICULATION_STEP, initial_configuration,
                        MAX_ARTICULATION_SUBSTEPS, slew_impulse, substep_count)


def vehicles_in_order(scenario):
    """Return the vehicles docked at some time, in the order they first dock."""
    out = []
    for e in scenario.events:
        if e.action == 'dock' and e.target not in out:
            out.append(e.target)
    return out


@dataclass
class ScenarioResult:
    """
    What :func:`run_scenario` reports.

    Attributes
    ----------
    simulator : ResponseSimulator
        At the final time, on the final configuration's model.
    configuration : Configuration
        The final configuration.
    load_peaks : dict
        Child -> (peak magnitude of each load component (6,), time of each peak (6,)), over
        every step of the run, across the configuration changes.
    events : list of dict
        The changes as they happened: ``time_s``, ``event`` (its index in the file),
        ``action``, ``target``, ``configuration`` (after it), ``resynthesis_s`` (seconds to
        build a new configuration's model, 0 when it was cached) and details.
    interface_names, pose_names : list of str
        Every child and pose frame that existed during the run (the CSV columns).
    internal_load_peaks : dict
        ``'<appendage>.<load>'`` -> (peak magnitude, its time), over every step.
    internal_load_names : list of str
        Every appendage internal load that existed during the run.

    """

    simulator: object
    configuration: object
    load_peaks: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    interface_names: list = field(default_factory=list)
    pose_names: list = field(default_factory=list)
    internal_load_peaks: dict = field(default_factory=dict)
    internal_load_names: list = field(default_factory=list)


class _Runner:
    """The state of a scenario run (one use)."""

    def __init__(self, station, scenario, dt, model_options, articulation_step, sink):
        self.cache = ConfigurationCache(station, model_options)
        self.scenario = scenario
        self.dt = dt
        self.step = float(articulation_step)
        self.sink = sink
        self.conf = self.cache.initial
        self.model = self.cache.model(self.conf)
        # The model's control loops stay closed through every change (core/control).
        from ..control import simulator_for
        self.sim = simulator_for(self.model)
        self.wrenches = {}          # frame -> Event acting there (constant or history)
        self.rates = {}             # appendage -> (rate, until) of the drives running
        # The angles of the driven appendages now (the model in use is at the middle angle of
        # the last sub-interval, within articulation_step / 2 of these).
        self.angles = dict(self.conf.angles)
        self.peaks = {}
        self.internal_peaks = NamedPeaks()
        self.log = []
        self.input_key = None
        union = configured_station(station, self.conf.__class__(
            tuple(vehicles_in_order(scenario)), self.conf.angles))
        frames = _StationNames(union)
        self.interface_names, self.pose_names = frames.interfaces, frames.poses
        self.internal_load_names = frames.internal_loads

    # -------------------------------------------------------------- configuration

    def switch(self, conf, capture=None, old_rates=None):
        """Carry the state to ``conf``; return the seconds its model took to build (0: cached)."""
        cached = self.cache.cached(conf)
        new = self.cache.model(conf)
        built = 0.0 if cached else self.cache.build_seconds.get(conf, 0.0)
        rates = {a: r for a, (r, _) in self.rates.items()}
        x, v = carry_state(self.model, new, *self.sim.modal_coordinates(),
                           rates if old_rates is None else old_rates, rates, capture)
        self.sim.reconfigure(new, x, v)
        self.model, self.conf = new, conf
        self.input_key = None
        return built

    def true_configuration(self):
        """Return the configuration with the driven appendages at their angles now."""
        conf = self.conf
        for appendage in self.rates:
            conf = conf.with_angle(appendage, self.angles[appendage])
        return conf

    def record(self, time, event, **details):
        entry = {'time_s': time, 'event': event.index, 'action': event.action,
                 'target': event.target}
        entry.update(details)
        entry['configuration'] = self.conf.describe()
        self.log.append(entry)

    # -------------------------------------------------------------- events

    def apply(self, e, t):
        if e.action == 'dock':
            conf = self.true_configuration().with_vehicle(e.target)
            built = self.switch(conf, capture={e.target: e.value})
            self.record(t, e, velocity=e.value.tolist(), resynthesis_s=built)
        elif e.action == 'undock':
            stopped = [f for f, w in self.wrenches.items()
                       if f not in self._frames_after_undock(e.target)]
            for f in stopped:
                del self.wrenches[f]
            built = self.switch(self.true_configuration().with_vehicle(e.target, docked=False))
            self.record(t, e, resynthesis_s=built, wrenches_stopped=stopped)
        elif e.action == 'wrench':
            if e.target not in self.model.frame_names:
                raise InputError(f'{self.scenario.source}: events[{e.index}]: wrench at '
                                 f'{e.target!r} at {t:g} s: no such frame in this '
                                 f'configuration ({self.conf.describe()})')
            self.wrenches[e.target] = e
            self.input_key = None
            self.record(t, e, until_s=e.until, history=e.history is not None)
        elif e.rate is None:
            self.slew(e.target, e.angle)
            self.record(t, e, angle=e.angle)
        else:
            old = {a: r for a, (r, _) in self.rates.items()}
            conf = self.true_configuration()
            self.rates[e.target] = (e.rate, e.until)
            built = self.switch(conf, old_rates=old)      # the drive's start: p kept
            self.record(t, e, rate=e.rate, until_s=e.until, resynthesis_s=built)

    def _frames_after_undock(self, vehicle):
        conf = self.true_configuration().with_vehicle(vehicle, docked=False)
        return set(self.cache.model(conf).frame_names)

    def slew(self, appendage, angle):
        """Step ``appendage`` to ``angle``: a fast slew in sub-steps of ``articulation_step``."""
        if appendage in self.rates:
            raise InputError(f'articulate {appendage!r}: a step while it is driven at a rate')
        start = self.conf.angle(appendage)
        count = substep_count(angle - start, self.step)        # checked before the run
        for k in range(count):
            a0 = start + (angle - start) * k / count
            a1 = start + (angle - start) * (k + 1) / count
            self.switch(self.conf.with_angle(appendage, 0.5 * (a0 + a1)))
            x, v = self.sim.modal_coordinates()
            self.sim.reconfigure(self.model, x + slew_impulse(self.model, appendage, a1 - a0),
                                 v)
        self.switch(self.conf.with_angle(appendage, angle))
        self.angles[appendage] = angle

    # -------------------------------------------------------------- input

    def input_vector(self, t0, t1):
        """Return the input vector over [t0, t1] (wrenches acting; histories sampled)."""
        mid = 0.5 * (t0 + t1)
        values = []
        for frame, e in self.wrenches.items():
            at = mid if e.interpolation == 'linear' else t0
            value = e.value if e.history is None else history_value(e, at)
            if value is not None:
                values.append(self.model.wrench(frame, value))
        return self.model.input_vector(values)

    def varying(self):
        """Return whether a history acts (the input changes every step)."""
        return any(e.history is not None for e in self.wrenches.values())

    def expire(self, t):
        """Stop the wrenches whose ``until`` (or history) ended at ``t``."""
        for frame, e in list(self.wrenches.items()):
            end = e.until if e.until is not None else (
                e.time + e.history[0][-1] if e.history is not None else None)
            if end is not None and end <= t + 1e-12:
                del self.wrenches[frame]

    # -------------------------------------------------------------- peaks

    def peak(self, t, loads):
        for child, load in zip(self.model.interface_names, loads):
            peaks, times = self.peaks.setdefault(child, (np.zeros(6), np.zeros(6)))
            mag = np.abs(load)
            better = mag > peaks
            peaks[better] = mag[better]
            times[better] = t
        if self.model.n_internal_rows:
            self.internal_peaks.raise_to(self.model.internal_load_names,
                                         np.abs(self.sim.internal_load_array()), t)

    def merge_peaks(self, result):
        for child, peaks, times in zip(result.interface_names, result.load_peaks,
                                       result.load_peak_times):
            old, old_t = self.peaks.setdefault(child, (np.zeros(6), np.zeros(6)))
            better = peaks > old
            old[better] = peaks[better]
            old_t[better] = times[better]
        if result.internal_load_names:
            self.internal_peaks.raise_to(result.internal_load_names, result.internal_load_peaks,
                                         result.internal_load_peak_times)


@dataclass
class _StationNames:
    """Interface children and pose frames of a station, in the response model's order."""

    station: object
    interfaces: list = field(init=False)
    poses: list = field(init=False)
    internal_loads: list = field(init=False)

    def __post_init__(self):
        st = self.station
        self.interfaces = [m.name for m in st.modules[1:]] + [a.name for a in st.appendages]
        self.poses = ([m.name for m in st.modules] + [a.name for a in st.appendages]
                      + [f'{a.name}/{nd.name}' for a in st.appendages for nd in a.nodes])
        self.internal_loads = [f'{a.name}.{ld.name}' for a in st.appendages
                               for ld in a.internal_loads]


def history_value(event, t):
    """Return a history's value at scenario time ``t`` (None after its last sample)."""
    times, values = event.history
    s = t - event.time
    if s > times[-1] or s < times[0]:
        return None if s > times[-1] else np.zeros(6)
    if event.interpolation == 'held':
        k = int(np.searchsorted(times, s, side='right')) - 1
        return values[k]
    return np.array([np.interp(s, times, values[:, c]) for c in range(6)])


def _drive_intervals(event, duration, step):
    """Return (sub-intervals of a drive, how many start within ``duration``)."""
    span = event.until - event.time
    ratio = abs(event.rate) * span / step
    if not math.isfinite(ratio):
        return math.inf, math.inf
    count = max(1, int(math.ceil(ratio)))
    within = count if event.until <= duration else min(
        count, int(math.floor(max(0.0, duration - event.time) / span * count)) + 1)
    return count, within


def check_articulations(scenario, station, duration, step):
    """
    Check every articulation against the re-synthesis budget of one change (before the run).

    Raises
    ------
    ModelError
        Naming the scenario file, the event and ``articulate.angle`` (a step) or
        ``articulate.rate`` (a drive): the sub-steps it needs, the budget.

    """
    angles = dict(initial_configuration(station).angles)
    drives = {}                 # appendage -> (rate, start, until)
    for e in scenario.events:
        if e.action != 'articulate' or e.time > duration or e.target not in angles:
            continue
        where = Location(scenario.source, f'events[{e.index}]')
        if e.target in drives:                  # a drive before this event: its angle now
            rate, start, until = drives.pop(e.target)
            angles[e.target] += rate * (min(until, e.time) - start)
        try:
            if e.rate is None:
                substep_count(e.angle - angles[e.target], step)
                angles[e.target] = e.angle
            elif e.rate != 0.0:
                _, within = _drive_intervals(e, duration, step)
                if within > MAX_ARTICULATION_SUBSTEPS:
                    raise InputError(
                        f'a drive at {e.rate:.6g} rad/s from {e.time:g} s to '
                        f'{min(e.until, duration):g} s in sub-intervals of at most the '
                        f'articulation step {step:.6g} rad takes {float(within):.3g} '
                        f're-syntheses, more than the {MAX_ARTICULATION_SUBSTEPS} of one '
                        'change (a larger articulation step, or a shorter drive)')
                drives[e.target] = (e.rate, e.time, e.until)
        except InputError as exc:
            field = 'articulate.angle' if e.rate is None else 'articulate.rate'
            raise where.error(field, f'articulate {e.target!r}: {exc}') from None


def _change_times(scenario, duration, step):
    """Return the sorted times at which the input or the configuration may change."""
    out = {0.0, duration}
    for e in scenario.events:
        out.add(e.time)
        if e.until is not None:
            out.add(e.until)
        if e.history is not None:
            out.update(e.time + e.history[0])
        if e.rate is not None and e.rate != 0.0 and e.time <= duration:
            count, within = _drive_intervals(e, duration, step)
            span = e.until - e.time
            # Only the sub-intervals starting within the run (at most the budget, checked).
            out.update(e.time + span * k / count for k in range(1, min(count, within + 1)))
    return sorted(t for t in out if 0.0 <= t <= duration)


def run_scenario(station, scenario, duration, dt, model_options=None,
                 articulation_step=DEFAULT_ARTICULATION_STEP, sink=None, poses=True):
    """
    Run a scenario from rest for ``duration`` seconds; samples every ``dt`` go to ``sink``.

    Parameters
    ----------
    station : Station
        The model as read (nothing docked, the initial angles).
    scenario : Scenario
        The timeline (checked against ``station`` here).
    duration, dt : float
        Run length and output step (s).
    model_options : dict, optional
        Keyword arguments of :class:`~discus_ros.core.response.ResponseModel`.
    articulation_step : float
        Largest angle (rad) between two re-syntheses of a driven articulation.
    sink : callable, optional
        Called as ``sink(model, result)`` per recorded chunk: the ResponseModel in use and
        the :class:`~discus_ros.core.response.RunResult` of output samples on it
        (``result.interface_names`` / ``pose_names`` say which columns they fill).
    poses : bool
        Recover the poses at the samples (for the sink).

    Returns
    -------
    ScenarioResult

    """
    check_against(scenario, station)
    if not (articulation_step > 0.0 and math.isfinite(articulation_step)):
        raise InputError(f'articulation step must be a finite number > 0 rad, got '
                         f'{articulation_step!r}')
    check_articulations(scenario, station, duration, articulation_step)
    run = _Runner(station, scenario, dt, model_options, articulation_step, sink)
    changes = _change_times(scenario, duration, articulation_step)
    pending = list(scenario.events)
    t = 0.0
    for c_next in changes[1:] + [None]:
        # Events at t, in file order; expired wrenches and drives first.
        run.expire(t)
        for appendage, (rate, until) in list(run.rates.items()):
            if until <= t + 1e-12:
                old = {a: r for a, (r, _) in run.rates.items()}
                conf = run.true_configuration()
                del run.rates[appendage]
                built = run.switch(conf, old_rates=old)  # the drive stops at its angle: p kept
                run.log.append({'time_s': t, 'event': None, 'action': 'articulation_end',
                                'target': appendage, 'angle': conf.angle(appendage),
                                'resynthesis_s': built, 'configuration': conf.describe()})
        while pending and pending[0].time <= t + 1e-12:
            run.apply(pending.pop(0), t)
        if c_next is None:
            break
        _integrate(run, t, c_next, poses)
        t = c_next
    result = ScenarioResult(run.sim, run.conf, run.peaks, run.log, run.interface_names,
                            run.pose_names, run.internal_peaks.as_dict(),
                            run.internal_load_names)
    return result


def _integrate(run, t0, t1, poses):
    """Advance from ``t0`` to ``t1`` (no change in between), recording the output grid."""
    dt = run.dt
    if t1 <= t0:
        return
    if run.rates:
        # A driven articulation: the configuration at the middle angle of this sub-interval.
        conf = run.conf
        for appendage, (rate, _) in run.rates.items():
            conf = conf.with_angle(appendage, run.angles[appendage] + 0.5 * rate * (t1 - t0))
        run.switch(conf)
    grid = _grid_times(t0, t1, dt)
    t = t0
    if run.varying():
        tail = [t1] if not grid or grid[-1] < t1 - 1e-12 else []
        for g in itertools.chain(grid, tail):
            u = run.input_vector(t, g)
            run.sim.step_input(g - t, u)
            run.peak(g, run.sim.interface_load_array())
            if _on_grid(g, dt) and run.sink is not None:
                _sink_state(run, g, poses)
            t = g
    else:
        u = run.input_vector(t0, t1)
        if grid and grid[0] > t + 1e-12:
            run.sim.step_input(grid[0] - t, u)
            run.peak(grid[0], run.sim.interface_load_array())
            if run.sink is not None:
                _sink_state(run, grid[0], poses)
            t = grid[0]
        full = max(0, len(grid) - 1)
        if full:
            # Without a sink nothing is recorded (every > steps): only the peaks, over every
            # step, so the memory of a run does not grow with its length.
            result = run.sim.run(dt, full, _active(run), every=1 if run.sink else full + 1,
                                 poses=poses, sink=None if run.sink is None else
                                 (lambda chunk: run.sink(run.model, chunk)))
            run.merge_peaks(result)
            t = run.sim.time
        if t1 > t + 1e-12:
            run.sim.step_input(t1 - t, u)
            run.peak(t1, run.sim.interface_load_array())
            if _on_grid(t1, dt) and run.sink is not None:
                _sink_state(run, t1, poses)
        run.sim.hold_input(u)
    # Keep the clock exact at the change time (the steps add up to it within rounding).
    run.sim.time = t1
    for appendage, (rate, _) in run.rates.items():
        run.angles[appendage] += rate * (t1 - t0)


def _active(run):
    """Return {frame: value} of the constant wrenches acting (for ResponseSimulator.run)."""
    return {f: e.value for f, e in run.wrenches.items() if e.history is None}


class _GridTimes:
    """The output grid times ``k dt``, ``first <= k <= last``, as a sequence without a list."""

    __slots__ = ('first', 'last', 'dt')

    def __init__(self, first, last, dt):
        self.first, self.last, self.dt = first, last, dt

    def __len__(self):
        """Return the number of grid times."""
        return max(0, self.last - self.first + 1)

    def __getitem__(self, i):
        """Return the ``i``-th time (negative ``i`` from the end)."""
        n = len(self)
        if not -n <= i < n:
            raise IndexError(i)
        return (self.first + (i % n)) * self.dt

    def __iter__(self):
        """Iterate over the times, in order."""
        dt = self.dt
        return (k * dt for k in range(self.first, self.last + 1))


def _grid_times(t0, t1, dt):
    """Return the output grid times k dt in (t0, t1] (a sequence: a run may have 1e9)."""
    first = int(math.floor(t0 / dt + 1e-9)) + 1
    last = int(math.floor(t1 / dt + 1e-9))
    return _GridTimes(first, last, dt)


def _on_grid(t, dt):
    return abs(t / dt - round(t / dt)) < 1e-9


def _sink_state(run, t, poses):
    """Send the present state (one sample at time ``t``) to the sink."""
    run.sink(run.model, sink_state_of(run.sim, t, poses))


def sink_state_of(sim, t, poses=True):
    """Return the present state of ``sim`` as a one-sample RunResult at time ``t``."""
    from ..response import RunResult
    loads = sim.interface_load_array()[None]
    pos = quat = rpos = rquat = None
    if poses:
        p, q = sim.pose_arrays()
        r, rq = sim.rigid_body()
        pos, quat, rpos, rquat = p[None], q[None], r[None], rq[None]
    return RunResult(np.array([t]), loads, pos, quat, rpos, rquat, None, None,
                     tuple(sim.model.interface_names), tuple(sim.model.pose_names),
                     modal_states=sim.modal_state[None] if poses else None,
                     internal_loads=sim.internal_load_array()[None].copy(),
                     internal_load_names=tuple(sim.model.internal_load_names))


def configuration_at(station, scenario, time):
    """
    Return the configuration of a scenario at ``time`` (s): docked vehicles and angles.

    The events at or before ``time`` are applied in order (events at ``time`` included):
    dockings and undockings, angle steps, and drives, whose appendage is at its angle at the
    drive's start plus ``rate`` times the time driven (up to ``until``). This is the
    configuration the run is in at ``time`` (the run re-synthesises a drive at the middle
    angles of its sub-intervals; this gives the exact angle).

    Raises
    ------
    InputError
        A name unknown to ``station``, or an angle step while the appendage is driven (as
        the run refuses it).

    """
    from ..response import initial_configuration
    conf = initial_configuration(station)
    drives = {}

    def angle(appendage, t):
        if appendage not in drives:
            return conf.angle(appendage)
        t0, a0, rate, until = drives[appendage]
        return a0 + rate * (min(t, until) - t0)

    for e in scenario.events:
        if e.time > time:
            break
        if e.action == 'dock':
            conf = conf.with_vehicle(e.target)
        elif e.action == 'undock':
            conf = conf.with_vehicle(e.target, docked=False)
        elif e.action == 'articulate':
            if e.rate is None:
                if e.target in drives and drives[e.target][3] > e.time:
                    raise InputError(f'{scenario.source}: events[{e.index}]: articulate '
                                     f'{e.target!r}: a step while it is driven at a rate')
                drives.pop(e.target, None)
                conf = conf.with_angle(e.target, e.angle)
            else:
                start = angle(e.target, e.time)
                conf = conf.with_angle(e.target, start)
                drives[e.target] = (e.time, start, e.rate, e.until)
    for appendage in drives:
        conf = conf.with_angle(appendage, angle(appendage, time))
    return conf
