"""
Recorded time histories of a run: the signals and the configuration changes, read from files.

A :class:`History` holds named series, each with its own sample times (a vehicle's interface
load exists only while it is docked; the applied wrenches change at their own times), and the
configuration changes of the run (:class:`Mark`). Readers:

* :func:`read_csv` -- ``discus simulate --csv``: columns ``time``, ``rigid_x..rigid_qw``,
  ``<child>.fx..tz``, ``<frame>.x..qw`` (docs/response.md); an empty cell is a sample where
  the column does not exist (a vehicle not docked). Dockings and undockings are inferred
  from the load columns that start or stop (:attr:`Mark.exact` false: within one sample).
* :func:`read_bag` -- ``discus simulate --bag`` or ``ros2 bag record`` (docs/recordings.md):
  ``/interface_loads/<child>`` as ``<child>.fx..tz``, ``/module_poses`` as
  ``module_poses[k].x..qw`` (the PoseArray has no names: ``k`` in its order), ``/wrench`` as
  ``wrench:<frame>.fx..tz`` (held between messages); namespaced topics too. Times are the
  header stamps (a bag stamped in wall-clock time is counted from its first message).
  Dockings and undockings are inferred from the load topics that start or stop.
* :func:`read_json_events` -- the ``events`` of ``discus simulate --json`` (exact changes).
* :class:`Collector` -- a ``sink`` of :func:`~discus_ros.core.scenario.run_scenario`: the
  series of a run, named as in the CSV.

:func:`select` picks series by name (``Cargo.fx``; ``.mx .my .mz`` are accepted for the CSV's
``.tx .ty .tz``) over a time range: the numbers a picture draws. An unknown name is one
InputError line listing the names available. No matplotlib, no ROS here.
"""

from dataclasses import dataclass, field
import json
import math
import os

import numpy as np

from ..core.errors import InputError

#: Components of a wrench series, as the CSV names them, and their units.
LOAD_COMPONENTS = ('fx', 'fy', 'fz', 'tx', 'ty', 'tz')
#: Other spellings accepted for the torque components (the plant's and the issue tracker's).
TORQUE_ALIASES = {'mx': 'tx', 'my': 'ty', 'mz': 'tz'}
POSE_COMPONENTS = ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')
RIGID_COLUMNS = ('rigid_x', 'rigid_y', 'rigid_z', 'rigid_qx', 'rigid_qy', 'rigid_qz',
                 'rigid_qw')
#: The configuration changes marked (actions of ``discus simulate --json``'s events).
CHANGES = ('dock', 'undock', 'articulate', 'articulation_end')
#: Stamps later than this (s) are wall-clock times: counted from the first message.
WALL_CLOCK_S = 1.0e6


def unit_of(name, units=None):
    """
    Return the unit of a series: ``units[name]`` where given, else by its name.

    By name: ``N`` (``fx``, ``fy``, ``fz``), ``N m`` (``tx``, ``ty``, ``tz``), ``m``
    (positions), ``1`` (quaternion components); ``?`` for any other name, such as an
    appendage's internal load ``'<appendage>.<load>'`` read from a CSV file alone (its unit,
    N, N m or Pa, is in the run's ``--json`` document, :attr:`History.units`).
    """
    if units and name in units:
        return units[name]
    comp = name.rsplit('.', 1)[-1] if '.' in name else name
    if comp in ('fx', 'fy', 'fz'):
        return 'N'
    if comp in ('tx', 'ty', 'tz'):
        return 'N m'
    if comp in ('x', 'y', 'z', 'rigid_x', 'rigid_y', 'rigid_z'):
        return 'm'
    if comp in POSE_COMPONENTS[3:] or comp in RIGID_COLUMNS[3:]:
        return '1'
    return '?'


@dataclass(frozen=True)
class Mark:
    """
    A configuration change of a run.

    Attributes
    ----------
    time_s : float
        When (s).
    action : str
        ``dock``, ``undock``, ``articulate`` or ``articulation_end``.
    target : str
        The vehicle or appendage.
    exact : bool
        False when inferred from the samples (the change happened in the sample interval
        before ``time_s``).

    """

    time_s: float
    action: str
    target: str
    exact: bool = True

    def label(self):
        """Return the text drawn beside the mark (``dock Rescue_CSM``)."""
        action = 'drive end' if self.action == 'articulation_end' else self.action
        return f'{action} {self.target}'


@dataclass
class History:
    """
    Named series with their own sample times, and the configuration changes.

    Attributes
    ----------
    source : str
        Where it was read from (file names).
    series : dict
        Name -> ``(times (s), values)``, both float arrays of one length, times ascending.
    held : set of str
        Series that hold their value between samples (the applied wrenches): drawn as steps.
    marks : list of Mark
        Configuration changes, in time order.
    title : str
        A name for the run (the model's, when known).
    units : dict
        Name -> unit of the series whose name does not tell it (:func:`unit_of`): the
        appendages' internal loads, from the run's ``--json`` document or the model.

    """

    source: str
    series: dict = field(default_factory=dict)
    held: set = field(default_factory=set)
    marks: list = field(default_factory=list)
    title: str = ''
    units: dict = field(default_factory=dict)

    def names(self):
        """Return the series names, in file order."""
        return list(self.series)

    def time_range(self):
        """Return (first, last) sample time over all series (0, 0 when empty)."""
        spans = [(t[0], t[-1]) for t, _ in self.series.values() if len(t)]
        if not spans:
            return 0.0, 0.0
        return min(a for a, _ in spans), max(b for _, b in spans)


#: Other series (the rigid body's, internal loads) an error line lists by name; beyond, counted.
LISTED_OTHER = 20


def available_text(names):
    """
    Return the series ``names`` compactly, for one error line.

    Load and pose series are listed once per child or frame with their components.
    """
    loads, poses, wrenches, other = {}, {}, {}, []
    for name in names:
        base, _, comp = name.rpartition('.')
        if base.startswith('wrench:') and comp in LOAD_COMPONENTS:
            wrenches.setdefault(base[len('wrench:'):], None)
        elif base and comp in LOAD_COMPONENTS:
            loads.setdefault(base, None)
        elif base and comp in POSE_COMPONENTS:
            poses.setdefault(base, None)
        else:
            other.append(name)
    parts = []
    if loads:
        parts.append(f'loads {", ".join(loads)} (.fx .fy .fz .tx .ty .tz; .mx .my .mz too)')
    if wrenches:
        parts.append(f'applied wrenches wrench:{", wrench:".join(wrenches)} (.fx ... .tz)')
    if poses:
        parts.append(f'poses {", ".join(poses)} (.x .y .z .qx .qy .qz .qw)')
    if other:
        shown = other[:LISTED_OTHER]
        parts.append(', '.join(shown) + (f', ... ({len(other) - len(shown)} more)'
                                         if len(other) > len(shown) else ''))
    return '; '.join(parts) or 'none'


def _canonical(name, known):
    """Return the series name ``name`` stands for in ``known``, or None."""
    if name in known:
        return name
    base, _, comp = name.rpartition('.')
    if base and comp in TORQUE_ALIASES:
        alias = f'{base}.{TORQUE_ALIASES[comp]}'
        if alias in known:
            return alias
    return None


def parse_series(text):
    """Return the names of a ``--series`` value (comma-separated, blanks dropped)."""
    names = [n.strip() for n in str(text).split(',') if n.strip()]
    if not names:
        raise InputError(f'--series: expected comma-separated series names, got {text!r}')
    return names


def select(history, names, start=None, end=None):
    """
    Return the series ``names`` of ``history`` over ``[start, end]`` s.

    Returns
    -------
    list of (name, times, values)
        ``name`` as the history spells it; samples with ``start <= t <= end`` whose value
        exists (empty cells left out).

    Raises
    ------
    InputError
        An unknown name (one line listing the available series), or ``start >= end``.

    """
    if start is not None and end is not None and not start < end:
        raise InputError(f'--from {start:g} s must be before --to {end:g} s')
    out = []
    for name in names:
        key = _canonical(name, history.series)
        if key is None:
            raise InputError(f'{history.source}: no series {name!r} (available: '
                             f'{available_text(history.names())})')
        times, values = history.series[key]
        keep = np.isfinite(values)
        if start is not None:
            keep &= times >= start
        if end is not None:
            keep &= times <= end
        out.append((key, times[keep], values[keep]))
    return out


def default_series(history, count=4):
    """
    Return the names a picture shows when none are asked for: the largest loads.

    For every interface child, its force and its torque component with the largest peak
    magnitude; the ``count`` children with the largest force peaks and the ``count`` with
    the largest torque peaks.
    """
    best = {'N': {}, 'N m': {}}
    for name, (_, values) in history.series.items():
        base, _, comp = name.rpartition('.')
        if not base or base.startswith('wrench:') or comp not in LOAD_COMPONENTS:
            continue
        finite = values[np.isfinite(values)]
        peak = float(np.max(np.abs(finite))) if finite.size else 0.0
        table = best[unit_of(name)]
        if peak > table.get(base, ('', -1.0))[1]:
            table[base] = (name, peak)
    out = []
    for table in best.values():
        ranked = sorted(table.values(), key=lambda item: -item[1])[:count]
        out += [name for name, peak in ranked if peak > 0.0]
    return out


# --------------------------------------------------------------------------- readers

def read_csv(path):
    """Return the :class:`History` of a ``discus simulate --csv`` file (module docstring)."""
    source = os.fspath(path)
    try:
        with open(source, encoding='utf-8') as fh:
            header = fh.readline().strip().split(',')
            if header[:1] != ['time']:
                raise InputError(f'{source}: not a discus simulate --csv file (its first '
                                 f'column is {header[0]!r}, expected time)')
            data = np.genfromtxt(fh, delimiter=',', dtype=float, ndmin=2)
    except OSError as exc:
        raise InputError(f'{source}: cannot read: {exc.strerror or exc}') from None
    except ValueError as exc:
        raise InputError(f'{source}: not a table of numbers: '
                         + ' '.join(str(exc).split())) from None
    if data.size == 0:
        data = np.zeros((0, len(header)))
    if data.shape[1] != len(header):
        raise InputError(f'{source}: {data.shape[1]} values a row for {len(header)} columns')
    times = data[:, 0]
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        raise InputError(f'{source}: the time column must be finite and ascending')
    history = History(source)
    for k, name in enumerate(header[1:], start=1):
        history.series[name] = (times, data[:, k])
    history.marks = _inferred_marks(history)
    return history


def _inferred_marks(history):
    """
    Return the dockings and undockings the load series show (inexact marks).

    On the grid of every load sample of the run, a child whose loads appear at a sample
    docked in the interval before it; one whose loads stop undocked in the interval before
    the first sample without them: each is marked at that sample.
    """
    present, grids = {}, []
    for name, (times, values) in history.series.items():
        base, _, comp = name.rpartition('.')
        if comp == 'fx' and base and not base.startswith('wrench:'):
            present[base] = times[np.isfinite(values)]
            grids.append(times)
    if not present:
        return []
    grid = np.unique(np.concatenate(grids))
    marks = []
    for child, on in present.items():
        inside = np.isin(grid, on)
        for k in np.flatnonzero(np.diff(inside.astype(np.int8))):
            marks.append(Mark(float(grid[k + 1]), 'dock' if inside[k + 1] else 'undock',
                              child, False))
    return sorted(marks, key=lambda m: (m.time_s, m.action, m.target))


def read_bag(path):
    """Return the :class:`History` of a rosbag2 bag (module docstring)."""
    from .. import recording
    source = os.fspath(path)
    messages = recording.read_bag(source)
    stamps = [_stamp(msg) for topic, items in messages.items() for _, msg in items
              if hasattr(msg, 'header')]
    base = min(stamps) if stamps and min(stamps) > WALL_CLOCK_S else 0.0
    history = History(source)
    for topic in sorted(messages, key=_topic_order):
        items = messages[topic]
        msgs = [m for _, m in items]
        kind = type(msgs[0]).__name__ if msgs else ''
        if '/interface_loads/' in topic and kind == 'geometry_msgs__msg__WrenchStamped':
            child = topic.split('/interface_loads/', 1)[1]
            _add_wrenches(history, child, msgs, base)
        elif topic.endswith('/wrench') and kind == 'geometry_msgs__msg__WrenchStamped':
            frames = {}
            for m in msgs:
                frames.setdefault(m.header.frame_id, []).append(m)
            for frame, group in frames.items():
                _add_wrenches(history, f'wrench:{frame}', group, base, held=True)
        elif topic.endswith('/module_poses') and kind == 'geometry_msgs__msg__PoseArray':
            _add_poses(history, msgs, base)
        elif (topic.endswith('/internal_loads')
              and kind == 'std_msgs__msg__Float64MultiArray'):
            _add_internal_loads(history, topic, msgs, base)
    if not history.series:
        raise InputError(f'{source}: no interface_loads, module_poses, internal_loads or '
                         'wrench topics in the bag (topics: '
                         f'{", ".join(sorted(messages)) or "none"})')
    history.marks = _inferred_marks(history)
    return history


def _topic_order(topic):
    """Sort the bag's topics: loads, then poses, then the applied wrenches."""
    rank = 0 if '/interface_loads/' in topic else 1 if topic.endswith('/module_poses') else 2
    return rank, topic


def _stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _add_wrenches(history, name, msgs, base, held=False):
    times = np.array([_stamp(m) for m in msgs]) - base
    values = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                        m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]
                       for m in msgs], dtype=float).reshape(-1, 6)
    order = np.argsort(times, kind='stable')
    for k, comp in enumerate(LOAD_COMPONENTS):
        key = f'{name}.{comp}'
        history.series[key] = (times[order], values[order, k])
        if held:
            history.held.add(key)


def _add_internal_loads(history, topic, msgs, base):
    """Add the series of an ``internal_loads`` topic (response_node's layout, docs/ros.md)."""
    from ..ros.convert import internal_loads_from_message
    parts = {}
    for k, m in enumerate(msgs):
        try:
            names, values, stamp_ns = internal_loads_from_message(m)
        except ValueError as exc:
            raise InputError(f'{history.source}: {topic}, message {k}: {exc}') from None
        for name, value in zip(names, values):
            t = stamp_ns // 1000000000 + 1e-9 * (stamp_ns % 1000000000)    # as _stamp
            parts.setdefault(name, []).append((t - base, float(value)))
    for name, samples in parts.items():
        samples.sort(key=lambda s: s[0])
        history.series[name] = (np.array([t for t, _ in samples]),
                                np.array([v for _, v in samples]))


def _add_poses(history, msgs, base):
    times = np.array([_stamp(m) for m in msgs]) - base
    width = max((len(m.poses) for m in msgs), default=0)
    values = np.full((len(msgs), width, 7), np.nan)
    for j, m in enumerate(msgs):
        for k, p in enumerate(m.poses):
            values[j, k] = (p.position.x, p.position.y, p.position.z, p.orientation.x,
                            p.orientation.y, p.orientation.z, p.orientation.w)
    for k in range(width):
        for c, comp in enumerate(POSE_COMPONENTS):
            history.series[f'module_poses[{k}].{comp}'] = (times, values[:, k, c])


def read_json_events(path):
    """
    Return ``(marks, model name)`` of a ``discus simulate --json`` document.

    The configuration changes of its ``events`` (exact times).
    """
    marks, model, _ = _read_json(path)
    return marks, model


def _read_json(path):
    """Return ``(marks, model name, internal load units)`` of a ``discus simulate --json``."""
    source = os.fspath(path)
    try:
        with open(source, encoding='utf-8') as fh:
            doc = json.load(fh)
    except OSError as exc:
        raise InputError(f'{source}: cannot read: {exc.strerror or exc}') from None
    except ValueError as exc:
        raise InputError(f'{source}: not JSON: {exc}') from None
    if not isinstance(doc, dict) or not isinstance(doc.get('events'), list):
        raise InputError(f'{source}: not a discus simulate --json document (no events list)')
    marks = []
    for k, e in enumerate(doc['events']):
        try:
            action, time_s, target = e['action'], float(e['time_s']), str(e['target'])
        except (KeyError, TypeError, ValueError):
            raise InputError(f'{source}: events[{k}]: expected time_s, action and '
                             'target') from None
        if action in CHANGES and math.isfinite(time_s):
            marks.append(Mark(time_s, action, target))
    units = doc.get('internal_load_units')
    units = {str(k): str(v) for k, v in units.items()} if isinstance(units, dict) else {}
    return marks, str(doc.get('model', '')), units


def marks_of_events(events):
    """Return the :class:`Mark` list of :func:`run_scenario`'s event log."""
    return [Mark(float(e['time_s']), e['action'], str(e['target'])) for e in events
            if e['action'] in CHANGES]


def read_history(paths):
    """
    Return the :class:`History` of the files ``paths``: a CSV file or a bag, and JSON.

    The series come from the one CSV file (``.csv``) or bag (a directory); a ``discus
    simulate --json`` document beside it gives the exact configuration changes, which then
    replace those inferred from the samples.
    """
    tables = [p for p in paths if os.path.isdir(p) or not str(p).lower().endswith('.json')]
    documents = [p for p in paths if p not in tables]
    if len(tables) != 1:
        if not tables and documents:
            raise InputError(f'{documents[0]}: a discus simulate --json document holds the '
                             'final state and the changes, not a time series: give the '
                             "run's --csv file or --bag directory with it")
        raise InputError('plot history: give one --csv file or --bag directory of the run '
                         f'(got {len(tables)}: {", ".join(map(str, tables))})')
    table = os.fspath(tables[0])
    if os.path.isdir(table):
        history = read_bag(table)
    elif os.path.exists(table):
        history = read_csv(table)
    else:
        raise InputError(f'{table}: no such file or bag directory')
    for doc in documents:
        marks, model, units = _read_json(doc)
        history.marks = sorted(marks, key=lambda m: m.time_s)
        history.title = model or history.title
        history.units.update(units)
        history.source += f' + {os.fspath(doc)}'
    return history


class Collector:
    """
    A ``sink`` of :func:`~discus_ros.core.scenario.run_scenario` keeping the series.

    Names as :func:`read_csv` gives them (``rigid_x``, ``<child>.fx``, ``<frame>.x``,
    ``<appendage>.<load>``); a child or frame present in part of the run has the samples of
    that part.
    """

    def __init__(self):
        self._parts = {}
        self._units = {}

    def __call__(self, model, rec):
        """Store a chunk of samples of the run (the sink's signature)."""
        times = np.asarray(rec.times, dtype=float)
        if rec.rigid_positions is not None:
            rigid = np.hstack([rec.rigid_positions, rec.rigid_quaternions])
            for c, name in enumerate(RIGID_COLUMNS):
                self._parts.setdefault(name, []).append((times, rigid[:, c]))
        for k, child in enumerate(rec.interface_names):
            for c, comp in enumerate(LOAD_COMPONENTS):
                self._parts.setdefault(f'{child}.{comp}', []).append(
                    (times, rec.interface_loads[:, k, c]))
        if rec.positions is not None:
            poses = np.concatenate([rec.positions, rec.quaternions], axis=2)
            for k, frame in enumerate(rec.pose_names):
                for c, comp in enumerate(POSE_COMPONENTS):
                    self._parts.setdefault(f'{frame}.{comp}', []).append(
                        (times, poses[:, k, c]))
        names = getattr(rec, 'internal_load_names', None) or ()
        if names:                       # the appendages' internal loads, in their units
            self._units.update(zip(model.internal_load_names, model.internal_load_units))
            for k, name in enumerate(names):
                self._parts.setdefault(name, []).append((times, rec.internal_loads[:, k]))

    def history(self, source, marks=(), title=''):
        """Return the :class:`History` of the samples stored."""
        series = {}
        for name, parts in self._parts.items():
            series[name] = (np.concatenate([t for t, _ in parts]),
                            np.concatenate([v for _, v in parts]))
        return History(source, series, set(), sorted(marks, key=lambda m: m.time_s), title,
                       dict(self._units))
