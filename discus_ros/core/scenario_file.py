r"""
Scenario files: the timeline of events, read and checked.

A scenario file (YAML, read by :func:`~discus_ros.core.yamlio.load_yaml`) is a mapping with
``events``, a list of mappings, each with ``time`` (s, >= 0) and one action:

* ``wrench: {frame: F, value: [6]}`` -- a constant wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` (N,
  N m) at frame *F* (its axes) from ``time``, held to the end or to ``until: T`` (a pulse);
  ``wrench: {frame: F, file: CSV}`` -- a time history: a CSV file (relative to the scenario
  file) with the header ``time,fx,fy,fz,mx,my,mz``, times (s) counted from the event's
  ``time``, ``interpolation: linear`` (default) or ``held``; it stops after its last sample.
  A wrench at a frame replaces the one acting there; wrenches at different frames add up.
* ``dock: VEHICLE`` with ``velocity: [vx, vy, vz, wx, wy, wz]`` -- the vehicle (a ``vehicles``
  entry of the model) captures at its port with that velocity relative to the port, in the
  interface frame (m/s, rad/s; default zero).
* ``undock: VEHICLE`` -- the vehicle is released (a wrench at its load points stops).
* ``articulate: {appendage: A, angle: RAD}`` -- a step to ``angle`` (the limit of a fast
  slew); ``articulate: {appendage: A, rate: RAD_S, until: T}`` -- driven at ``rate`` from
  ``time`` to ``until`` (re-synthesised at least every ``articulation_step`` rad, at the
  middle angle of each sub-interval; ``|rate|`` at most
  :data:`~discus_ros.core.configuration.MAX_ARTICULATION_RATE`).

:func:`load_scenario` reads a file, :func:`scenario_from_dict` a parsed mapping (one-line
ModelError naming the file, the event and the field); :func:`check_against` checks the
events against a station. The run is :func:`discus_ros.core.scenario.run_scenario`.
"""

from dataclasses import dataclass
import math
import os
from typing import Optional

import numpy as np

from . import schema
from .configuration import MAX_ARTICULATION_RATE
from .errors import ModelError
from .schema import Location
from .yamlio import load_yaml, read_bytes

_EVENT_ACTIONS = ('wrench', 'dock', 'undock', 'articulate')
_WRENCH_KEYS = {'frame', 'value', 'file', 'interpolation', 'until'}
_ARTICULATE_KEYS = {'appendage', 'angle', 'rate', 'until'}
_HISTORY_COLUMNS = ['time', 'fx', 'fy', 'fz', 'mx', 'my', 'mz']
#: Most samples a wrench history file may hold.
MAX_HISTORY_SAMPLES = 10 ** 7


@dataclass(frozen=True)
class Event:
    """
    One event of a scenario (see the module docstring).

    Attributes
    ----------
    index : int
        Its position in the file (events at the same time happen in file order).
    time : float
        When (s).
    action : str
        ``'wrench'``, ``'dock'``, ``'undock'`` or ``'articulate'``.
    target : str
        The frame, vehicle or appendage.
    value : ndarray, optional
        Wrench value (6,), or capture velocity (6,).
    history : tuple of ndarray, optional
        ``(times (s, from ``time``), values (S, 6))`` of a wrench history.
    interpolation : str
        ``'linear'`` or ``'held'`` (histories).
    angle, rate, until : float, optional
        Articulation step angle (rad), drive rate (rad/s), end time (s; also of a wrench).

    """

    index: int
    time: float
    action: str
    target: str
    value: Optional[np.ndarray] = None
    history: Optional[tuple] = None
    interpolation: str = 'linear'
    angle: Optional[float] = None
    rate: Optional[float] = None
    until: Optional[float] = None


@dataclass(frozen=True)
class Scenario:
    """A checked timeline: events sorted by time (file order within a time)."""

    events: tuple
    source: str = '<dict>'


def load_scenario(path, station=None):
    """
    Read a scenario file; check it (and against ``station`` when given).

    Raises
    ------
    ModelError
        One line naming the file, the event and the field.

    """
    source = os.fspath(path)
    return scenario_from_dict(load_yaml(source, 'scenario'), source, station)


def scenario_from_dict(data, source='<dict>', station=None):
    """Build a :class:`Scenario` from parsed data (see :func:`load_scenario`)."""
    where = Location(source)
    schema.check_keys(data, {'events', 'format_version'}, ('events',), where, '',
                      schema.FREE_KEYS)
    items = data['events']
    if not isinstance(items, list):
        raise where.error('events', f'expected a list, got {schema.kind(items)}')
    base = os.path.dirname(os.path.abspath(source)) if source != '<dict>' else os.getcwd()
    events = [_event(item, i, where.sub(f'events[{i}]'), base) for i, item in enumerate(items)]
    events.sort(key=lambda e: (e.time, e.index))
    scenario = Scenario(tuple(events), source)
    if station is not None:
        check_against(scenario, station)
    return scenario


def _event(item, index, where, base):
    if not isinstance(item, dict):
        raise where.error(None, f'expected a mapping, got {schema.kind(item)}')
    actions = [a for a in _EVENT_ACTIONS if a in item]
    if len(actions) != 1:
        raise where.error(None, 'expected exactly one action of ' + ', '.join(_EVENT_ACTIONS)
                          + (f', got {", ".join(actions)}' if actions else ''))
    action = actions[0]
    allowed = {'time', action} | ({'velocity'} if action == 'dock' else set())
    schema.check_keys(item, allowed, ('time',), where, '', schema.FREE_KEYS)
    time = schema.number(item['time'], where, 'time', nonnegative=True)
    body = item[action]
    if action in ('dock', 'undock'):
        target = schema.name(body, where, action)
        velocity = (schema.vector(item['velocity'], 6, where, 'velocity')
                    if action == 'dock' and 'velocity' in item else np.zeros(6))
        return Event(index, time, action, target,
                     value=velocity if action == 'dock' else None)
    if action == 'wrench':
        schema.check_keys(body, _WRENCH_KEYS, ('frame',), where, 'wrench.', schema.FREE_KEYS)
        frame = _frame_name(body['frame'], where, 'wrench.frame')
        until = _until(body, time, where, 'wrench.until')
        if ('value' in body) == ('file' in body):
            raise where.error('wrench', 'expected one of value or file')
        if 'value' in body:
            return Event(index, time, action, frame, value=schema.vector(
                body['value'], 6, where, 'wrench.value'), until=until)
        interpolation = body.get('interpolation', 'linear')
        if interpolation not in ('linear', 'held'):
            raise where.error('wrench.interpolation',
                              f'expected linear or held, got {interpolation!r}')
        path = schema.text(body['file'], where, 'wrench.file')
        path = path if os.path.isabs(path) else os.path.join(base, path)
        return Event(index, time, action, frame, history=read_history(path), until=until,
                     interpolation=interpolation)
    schema.check_keys(body, _ARTICULATE_KEYS, ('appendage',), where, 'articulate.',
                      schema.FREE_KEYS)
    target = schema.name(body['appendage'], where, 'articulate.appendage')
    if ('angle' in body) == ('rate' in body):
        raise where.error('articulate', 'expected one of angle (a step) or rate (a drive)')
    if 'angle' in body:
        angle = schema.number(body['angle'], where, 'articulate.angle')
        if 'until' in body:
            raise where.error('articulate.until', 'only with rate (a step has no end)')
        return Event(index, time, action, target, angle=angle)
    rate = schema.number(body['rate'], where, 'articulate.rate')
    if abs(rate) > MAX_ARTICULATION_RATE:
        raise where.error('articulate.rate', f'{rate:g} rad/s is beyond '
                          f'{MAX_ARTICULATION_RATE:g} rad/s (a drive, not a spin: the linear '
                          "theory leaves out the drive's centrifugal terms)")
    until = _until(body, time, where, 'articulate.until')
    if until is None:
        raise where.error('articulate.until', 'missing (a drive at a rate needs an end time)')
    return Event(index, time, action, target, rate=rate, until=until)


def _frame_name(value, where, field):
    """Check a wrench frame: a name, or ``<appendage>/<node>``."""
    text = schema.text(value, where, field)
    for part in text.split('/'):
        if not schema.NAME_PATTERN.match(part):
            raise where.error(field, f'not a frame name: {text!r}')
    return text


def _until(body, time, where, field):
    if body.get('until') is None:
        return None
    until = schema.number(body['until'], where, field, nonnegative=True)
    if until <= time:
        raise where.error(field, f'{until:g} s is not after the event time {time:g} s')
    return until


def read_history(path):
    """
    Read a wrench history CSV (header ``time,fx,fy,fz,mx,my,mz``); return (times, values).

    Raises
    ------
    ModelError
        One line naming the file and the row: a wrong header, a non-number, times not
        increasing, fewer than 2 rows.

    """
    text = read_bytes(path).decode('utf-8', errors='replace')
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith('#')]
    if not lines:
        raise ModelError('empty wrench history', path)
    header = [c.strip().lower() for c in lines[0].split(',')]
    if header != _HISTORY_COLUMNS:
        raise ModelError(f'expected the header {",".join(_HISTORY_COLUMNS)}, got '
                         f'{lines[0].strip()!r}', path)
    if len(lines) - 1 > MAX_HISTORY_SAMPLES:
        raise ModelError(f'more than {MAX_HISTORY_SAMPLES} samples', path)
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        parts = line.split(',')
        try:
            row = [float(p) for p in parts]
        except ValueError:
            raise ModelError(f'line {k}: expected 7 numbers, got {line.strip()!r}', path) \
                from None
        if len(row) != 7 or not all(math.isfinite(v) for v in row):
            raise ModelError(f'line {k}: expected 7 finite numbers', path)
        rows.append(row)
    data = np.array(rows)
    if len(data) < 2:
        raise ModelError('a history needs at least 2 samples', path)
    if np.any(np.diff(data[:, 0]) <= 0):
        k = int(np.argmax(np.diff(data[:, 0]) <= 0)) + 3
        raise ModelError(f'line {k}: times must increase', path)
    if data[0, 0] < 0:
        raise ModelError('line 2: times are counted from the event time and must be >= 0',
                         path)
    return data[:, 0].copy(), data[:, 1:].copy()


def check_against(scenario, station):
    """
    Check a scenario's names against a station and its timeline of docked vehicles.

    Raises
    ------
    ModelError
        An unknown vehicle, appendage or frame, a vehicle docked twice or undocked while
        not docked, an articulation of an appendage without one (naming the event).

    """
    vehicles = {v.name for v in station.vehicles}
    articulated = {a.name for a in station.appendages if a.articulation is not None}
    frames = _all_frames(station)
    docked = set()
    for e in scenario.events:
        where = Location(scenario.source, f'events[{e.index}]')
        if e.action == 'dock':
            if e.target not in vehicles:
                raise where.error('dock', f"unknown vehicle '{e.target}' (vehicles: "
                                  f"{', '.join(sorted(vehicles)) or 'none'})")
            if e.target in docked:
                raise where.error('dock', f"'{e.target}' is already docked at {e.time:g} s")
            docked.add(e.target)
        elif e.action == 'undock':
            if e.target not in docked:
                raise where.error('undock', f"'{e.target}' is not docked at {e.time:g} s")
            docked.discard(e.target)
        elif e.action == 'articulate' and e.target not in articulated:
            raise where.error('articulate.appendage', f"'{e.target}' has no articulation "
                              f"(articulated: {', '.join(sorted(articulated)) or 'none'})")
        elif e.action == 'wrench' and e.target not in frames:
            raise where.error('wrench.frame', f"unknown frame '{e.target}'")


def _all_frames(station):
    names = {m.name for m in station.modules + station.vehicles}
    names |= {p.name for p in station.load_points + station.vehicle_load_points}
    for a in station.appendages:
        names |= {f'{a.name}/{nd.name}' for nd in a.nodes}
    return names
