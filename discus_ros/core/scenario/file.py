r"""
Scenario files: the timeline of events, read and checked.

A scenario file (YAML, read by :func:`load_document`) is a mapping with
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
  :data:`~discus_ros.core.response.configuration.MAX_ARTICULATION_RATE`).

:func:`load_scenario` reads a file, :func:`scenario_from_dict` a parsed mapping (one-line
ModelError naming the file, the event and the field); :func:`check_against` checks the
events against a station. The run is :func:`discus_ros.core.scenario.run_scenario`.

Sizes. A scenario holds at most :data:`MAX_EVENTS` events and a history at most
:data:`MAX_HISTORY_SAMPLES` samples; before a file is parsed, and before a history's rows or a
run are allocated, their memory is estimated and checked against the memory guard
(:func:`~discus_ros.core.inputs.memory.check_bytes`; :func:`run_memory_bytes` for a run, which
keeps nothing per integration step).
"""

import array
from dataclasses import dataclass
import io
import math
import os
from typing import Optional
import warnings

import numpy as np

from ..errors import ModelError
from ..inputs import (check_bytes, check_file, format_bytes, Location, max_file_bytes, parse_yaml,
                      read_bytes, schema)
from ..response import MAX_ARTICULATION_RATE

_EVENT_ACTIONS = ('wrench', 'dock', 'undock', 'articulate')
_WRENCH_KEYS = {'frame', 'value', 'file', 'interpolation', 'until'}
_ARTICULATE_KEYS = {'appendage', 'angle', 'rate', 'until'}
_HISTORY_COLUMNS = ['time', 'fx', 'fy', 'fz', 'mx', 'my', 'mz']
#: Most samples a wrench history file may hold.
MAX_HISTORY_SAMPLES = 10 ** 7
#: Bytes of reading a history, per line (the array and its copies; measured 134).
HISTORY_BYTES_PER_ROW = 160
#: Most events a scenario may hold (a dense time series is a wrench history file).
MAX_EVENTS = 100_000
#: Peak bytes of parsing a YAML file of events, per byte of the file (measured 54).
YAML_BYTES_PER_BYTE = 64
#: Largest file of events (scenario, campaign) parsed: 100,000 events take about 10 MB.
MAX_EVENT_FILE_BYTES = 32 * 2 ** 20
#: Bytes a run keeps per event: the event, its log entry, its change time (measured 1 kB).
RUN_BYTES_PER_EVENT = 1500
#: Bytes a run keeps per history sample: its change time in the timeline (measured 90).
RUN_BYTES_PER_SAMPLE = 120
#: Bytes of one message of a bag's /wrench topic before it is written (measured 280).
BAG_BYTES_PER_WRENCH = 400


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
    return scenario_from_dict(load_document(source, 'scenario'), source, station)


def load_document(path, what):
    """
    Read a YAML file whose document is a mapping, the memory of its parse checked first.

    As :func:`~discus_ros.core.inputs.yamlio.load_yaml`, for files of events (scenarios,
    campaigns): at most :data:`MAX_EVENT_FILE_BYTES` (checked before the file is read); their
    mappings are parsed node by node, about :data:`YAML_BYTES_PER_BYTE` bytes per byte of the
    file, which is checked against the memory guard before parsing.
    """
    source = os.fspath(path)
    check_file(source)
    size = os.stat(source).st_size
    if size > MAX_EVENT_FILE_BYTES:
        raise ModelError(f'{what} file of {format_bytes(size)} is larger than '
                         f'{format_bytes(MAX_EVENT_FILE_BYTES)} (at most {MAX_EVENTS} events '
                         'take far less; a dense time series is a wrench history file)', source)
    data = read_bytes(source, limit=min(max_file_bytes(), MAX_EVENT_FILE_BYTES))
    check_bytes(YAML_BYTES_PER_BYTE * len(data),
                f'parsing the {what} file ({format_bytes(len(data))})',
                lambda message: ModelError(message, source),
                'fewer events (a dense time series is a wrench history file)')
    doc = parse_yaml(data, source)
    if not isinstance(doc, dict):
        raise ModelError(f'expected a mapping at the top level, got {schema.kind(doc)} '
                         f'(not a {what} file)', source)
    return doc


def scenario_from_dict(data, source='<dict>', station=None):
    """Build a :class:`Scenario` from parsed data (see :func:`load_scenario`)."""
    where = Location(source)
    schema.check_keys(data, {'events', 'format_version'}, ('events',), where, '',
                      schema.FREE_KEYS)
    items = data['events']
    if not isinstance(items, list):
        raise where.error('events', f'expected a list, got {schema.kind(items)}')
    if len(items) > MAX_EVENTS:
        raise where.error('events', f'{len(items)} events, more than {MAX_EVENTS} (a dense '
                                    'time series is a wrench history file: wrench.file)')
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

    The lines are counted and the memory of their rows checked
    (:func:`~discus_ros.core.inputs.memory.check_bytes`) before they are parsed, straight into one
    array (``numpy.loadtxt``; a line-by-line pass names the line of a problem).

    Raises
    ------
    ModelError
        One line naming the file and the line: a wrong header, a non-number, times not
        increasing, fewer than 2 rows, more than :data:`MAX_HISTORY_SAMPLES`, a binary file.

    """
    data = read_bytes(path)
    nul = data.find(b'\0')
    if nul >= 0:
        raise ModelError(f'not a text file (a NUL byte at offset {nul}: binary data?)', path)
    lines = data.count(b'\n') + 1
    check_bytes(HISTORY_BYTES_PER_ROW * min(lines, MAX_HISTORY_SAMPLES + 1),
                f'a wrench history of {lines} lines', lambda message: ModelError(message, path),
                'a history with fewer samples (or several shorter ones)')
    start, number = _history_header(data, path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')     # loadtxt warns of an empty input
            table = np.loadtxt(io.BytesIO(data[start:]), delimiter=',', comments='#',
                               ndmin=2, dtype=float)
        fast = table.shape[1:] == (7,) and bool(np.isfinite(table).all())
    except ValueError:
        fast = False
    if not fast:
        table = _history_rows(data, start, number, path)[0]
    if len(table) > MAX_HISTORY_SAMPLES:
        raise ModelError(f'more than {MAX_HISTORY_SAMPLES} samples', path)
    if len(table) < 2:
        raise ModelError('a history needs at least 2 samples', path)
    bad = np.diff(table[:, 0]) <= 0
    if bad.any() or table[0, 0] < 0:
        where = _history_rows(data, start, number, path)[1]     # the file line of each row
        if table[0, 0] < 0:
            raise ModelError(f'line {where[0]}: times are counted from the event time and '
                             'must be >= 0', path)
        raise ModelError(f'line {where[int(np.argmax(bad)) + 1]}: times must increase', path)
    return table[:, 0].copy(), table[:, 1:].copy()


def _history_header(data, path):
    """Return (offset, line number) after the header line of a history; check the header."""
    pos, number = 0, 0
    while pos < len(data):
        stop = data.find(b'\n', pos)
        stop = len(data) if stop < 0 else stop
        line = data[pos:stop].strip()
        pos, number = stop + 1, number + 1
        if line and not line.startswith(b'#'):
            header = [c.strip().lower() for c in line.decode('utf-8', 'replace').split(',')]
            if header != _HISTORY_COLUMNS:
                shown = line.decode('utf-8', 'replace')
                shown = shown if len(shown) <= 80 else shown[:77] + '...'
                raise ModelError(f'expected the header {",".join(_HISTORY_COLUMNS)}, got '
                                 f'{shown!r}', path)
            return pos, number
    raise ModelError('empty wrench history', path)


def _history_rows(data, pos, number, path):
    """Return (rows (n, 7), file line of each row) of a history's body, line by line."""
    flat = array.array('d')                     # the rows, one after the other
    where = array.array('q')
    while pos < len(data):
        stop = data.find(b'\n', pos)
        stop = len(data) if stop < 0 else stop
        line = data[pos:stop].strip()
        pos, number = stop + 1, number + 1
        if not line or line.startswith(b'#'):
            continue
        if len(where) == MAX_HISTORY_SAMPLES:
            raise ModelError(f'more than {MAX_HISTORY_SAMPLES} samples', path)
        try:
            row = [float(p) for p in line.split(b',')]
        except ValueError:
            shown = line.decode('utf-8', 'replace')
            shown = shown if len(shown) <= 80 else shown[:77] + '...'
            raise ModelError(f'line {number}: expected 7 numbers, got {shown!r}', path) \
                from None
        if len(row) != 7 or not all(math.isfinite(v) for v in row):
            raise ModelError(f'line {number}: expected 7 finite numbers', path)
        flat.extend(row)
        where.append(number)
    return np.frombuffer(flat, dtype=float).reshape(-1, 7), where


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


def run_memory_bytes(scenario, duration, dt=None, bag=False):
    """
    Return (bytes, wrench messages): the memory a run of ``scenario`` keeps, and for a bag.

    A run keeps nothing per integration step (samples go to the sink as they are computed):
    its memory grows with the events (:data:`RUN_BYTES_PER_EVENT`) and the history samples
    in ``[0, duration]`` (:data:`RUN_BYTES_PER_SAMPLE`). With ``bag``, the messages of the
    applied wrenches are prepared before the run (:data:`BAG_BYTES_PER_WRENCH` each): one
    per change of a wrench, a linear history's one per output step ``dt`` it spans.
    """
    events = len(scenario.events)
    samples = messages = 0
    for e in scenario.events:
        messages += 2
        if e.history is None or e.time > duration:
            continue
        times = e.history[0]
        inside = int(np.searchsorted(times, duration - e.time, side='right'))
        samples += inside
        messages += inside
        if dt and e.interpolation == 'linear':
            end = min(duration, e.time + float(times[-1]), math.inf if e.until is None
                      else e.until)
            messages += int(max(0.0, end - e.time) / dt) + 1
    need = RUN_BYTES_PER_EVENT * events + RUN_BYTES_PER_SAMPLE * samples
    if bag:
        need += BAG_BYTES_PER_WRENCH * messages
    return need, messages


def check_run_memory(scenario, duration, dt=None, bag=False, error=None):
    """
    Refuse in one line a run of ``scenario`` whose memory (:func:`run_memory_bytes`) is too much.

    The message says what takes the memory and which option or field reduces it.
    """
    from ..errors import InputError
    need, messages = run_memory_bytes(scenario, duration, dt, bag)
    samples = sum(len(e.history[0]) for e in scenario.events if e.history is not None)
    what = (f'{scenario.source}: a run of {len(scenario.events)} events and {samples} history '
            'samples' + (f' with {messages} wrench messages for the bag' if bag else ''))
    hint = 'fewer events or history samples'
    if bag:
        hint += ('; for --bag a larger --dt or interpolation: held (a linear history is '
                 'written at every step)')
    check_bytes(need, what, error or InputError, hint)


def _all_frames(station):
    names = {m.name for m in station.modules + station.vehicles}
    names |= {p.name for p in station.load_points + station.vehicle_load_points}
    for a in station.appendages:
        names |= {f'{a.name}/{nd.name}' for nd in a.nodes}
    return names
