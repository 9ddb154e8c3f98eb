r"""
The campaign file: model, dispersions, cases, samples and what to record.

A YAML mapping (read by :func:`~discus_ros.core.scenario.file.load_document`, checked with the
validators of :mod:`discus_ros.core.inputs.schema`; docs/campaigns.md has the full description):

.. code-block:: yaml

    format_version: 1
    model: skylab.yaml            # relative to this file
    seed: 20261215                # the campaign seed (run i's seed derives from it and i)
    samples: 100                  # dispersed runs per case
    duration: 100.0               # s, each run
    dt: 0.01                      # s, output and peak step
    damping: 0.005                # modal damping ratio (null: the model file's)
    dispersions:
      - {parameter: 'stiffness:CSM', distribution: normal, mean: 1.0, sigma: 0.1}
      - {parameter: 'frequency:OWS_SA_1:1', distribution: uniform, low: 0.9, high: 1.1}
      - {parameter: 'frequency:ATM_SA', distribution: log-normal, median: 1.0, sigma: 0.05}
    cases:
      - {name: nominal, scenario: skylab_docking.yaml}
      - name: capture
        grid: {speed: [0.02, 0.03], lateral: [0.0, 0.005]}
        events:
          - {time: 10.0, dock: Rescue_CSM, velocity: ['-${speed}', '${lateral}', 0, 0, 0, 0]}
    record: {frequencies: 10, interface_loads: true, pose_deflections: [OWS_SA_1/tip]}

A parameter is any name :func:`~discus_ros.core.model.parameters.resolve_parameters` accepts; its
sampled value is the scale factor applied by
:func:`~discus_ros.core.model.parameters.apply_parameters` (1: the model as given). A case's
``grid`` expands it into one case per point of the product of its lists (in the order of the
keys), named ``name/key=value/...``; ``${key}`` in any string of the case's events (inline or
read from its scenario file) is replaced by the point's value: a string that is exactly
``${key}`` becomes the value itself (a number, a list), any other string with a placeholder is
re-read as a YAML scalar after the replacement (``'-${speed}'`` becomes the number -0.03).

:func:`load_campaign` checks everything that can be checked before a run: the fields, the
model, the parameter names against the model, every case's scenario against the model, the
recorded frames, the mode count. An error is one
:class:`~discus_ros.core.errors.ModelError` line naming the file and the field, e.g.
``camp.yaml: dispersions[1], field 'sigma': must be >= 0, got -0.1``.
"""

from dataclasses import dataclass, replace
import hashlib
import itertools
import json
import os
import re

from .record import parse_record, Record, with_internal_loads
from ..core.errors import DiscusError, ModelError
from ..core.inputs import check_bytes, Location, schema
from ..core.scenario import load_document

FORMAT_VERSION = 1
#: Distributions of a dispersed scale factor and their numbers (defaults where optional).
DISTRIBUTIONS = {
    'normal': (('mean', 1.0), ('sigma', None)),
    'uniform': (('low', None), ('high', None)),
    'log-normal': (('median', 1.0), ('sigma', None)),
}
_ALIASES = {'lognormal': 'log-normal', 'gaussian': 'normal'}
#: A normal factor must stay positive: its mean must be this many sigmas above zero.
NORMAL_MARGIN = 5.0
#: Load components, in the wrench order (columns ``peak_<child>_<component>``).
COMPONENTS = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
#: Most runs a campaign may hold.
MAX_RUNS = 10 ** 7
#: Most cases a campaign may hold (its grids expanded); counted before any grid is expanded.
MAX_CASES = 10 ** 5
#: Bytes a case keeps per event and per grid point: its events as data and as a scenario,
#: and their share of the fingerprint (measured about 1.6 kB).
CASE_BYTES = 2500
#: Most integration steps of one run (as ``discus simulate``).
MAX_STEPS = 10 ** 9
_TOP_KEYS = {'format_version', 'name', 'model', 'seed', 'samples', 'duration', 'dt', 'damping',
             'modes', 'articulation_step', 'batch', 'dispersions', 'cases', 'record'}
_TOP_REQUIRED = ('model', 'seed', 'samples', 'duration', 'dt', 'cases')
_CASE_KEYS = {'name', 'scenario', 'events', 'grid'}
_PLACEHOLDER = re.compile(r'\$\{([^}]*)\}')


@dataclass(frozen=True)
class Dispersion:
    """
    One dispersed parameter.

    Attributes
    ----------
    parameter : str
        A ``discus calibrate`` parameter name (the table's column).
    distribution : str
        ``'normal'``, ``'uniform'`` or ``'log-normal'``.
    numbers : tuple of (str, float)
        Its numbers: ``mean, sigma``; ``low, high``; ``median, sigma`` (of the factor's
        natural log).

    """

    parameter: str
    distribution: str
    numbers: tuple

    def value(self, key):
        """Return the number called ``key``."""
        return dict(self.numbers)[key]


@dataclass(frozen=True)
class Case:
    """
    One case: a named scenario (after the grid substitution).

    Attributes
    ----------
    name : str
        The table's ``case`` value.
    scenario : Scenario
        The checked timeline.
    events : list
        The events as data (what the campaign's fingerprint hashes).

    """

    name: str
    scenario: object
    events: list


@dataclass(frozen=True)
class Campaign:
    """
    A checked campaign: everything a worker needs to run any of its runs.

    Attributes
    ----------
    source : str
        The campaign file.
    name : str
        A title (the file's ``name``, else its base name).
    station : Station
        The model as read.
    seed, samples : int
        The campaign seed and the runs per case.
    duration, dt : float
        Length and output step of a run (s).
    model_options : dict
        Keyword arguments of the response model (damping, retained modes).
    articulation_step : float
        Largest angle between two re-syntheses of a driven articulation (rad).
    batch : int or None
        Runs per task (None: chosen by the executor).
    dispersions : tuple of Dispersion
    parameters : tuple of Parameter
        The dispersions' parameters, resolved against the model.
    cases : tuple of Case
    record : Record
    interfaces : tuple of str
        Every interface child some case's run has (the load columns).
    fingerprint : str
        SHA-256 of what determines the table (checked by ``--resume``).

    """

    source: str
    name: str
    station: object
    seed: int
    samples: int
    duration: float
    dt: float
    model_options: dict
    articulation_step: float
    batch: object
    dispersions: tuple
    parameters: tuple
    cases: tuple
    record: Record
    interfaces: tuple
    fingerprint: str

    @property
    def total_runs(self):
        """Return the number of runs: samples times cases."""
        return self.samples * len(self.cases)

    def case_of(self, run):
        """Return the index of the case of run ``run`` (runs are numbered case by case)."""
        return run // self.samples

    @property
    def columns(self):
        """Return the columns of the table, in order."""
        cols = ['run', 'case', 'seed'] + [d.parameter for d in self.dispersions]
        cols += [f'frequency_hz_{k}' for k in range(1, self.record.frequencies + 1)]
        if self.record.interface_loads:
            cols += [f'peak_{c}_{x}' for c in self.interfaces for x in COMPONENTS]
            if self.record.peak_times:
                cols += [f'peak_time_{c}_{x}' for c in self.interfaces for x in COMPONENTS]
        for frame in self.record.pose_deflections:
            cols += [f'deflection_{frame}_m', f'rotation_{frame}_rad']
        cols += [f'peak_{name}' for name in self.record.internal_loads]
        if self.record.peak_times:
            cols += [f'peak_time_{name}' for name in self.record.internal_loads]
        if self.record.random is not None:
            cols += self.record.random.columns
        return cols

    def describe(self):
        """Return what the table's reader needs to know (``campaign.json``)."""
        return {
            'format_version': FORMAT_VERSION, 'name': self.name, 'source': self.source,
            'model': self.station.source, 'seed': self.seed, 'samples': self.samples,
            'cases': [c.name for c in self.cases], 'total_runs': self.total_runs,
            'duration_s': self.duration, 'dt_s': self.dt,
            'parameters': [{'parameter': d.parameter, 'distribution': d.distribution,
                            **dict(d.numbers)} for d in self.dispersions],
            'frequencies': self.record.frequencies, 'interfaces': list(self.interfaces)
            if self.record.interface_loads else [],
            'pose_deflections': list(self.record.pose_deflections),
            'internal_loads': list(self.record.internal_loads),
            'columns': self.columns, 'fingerprint': self.fingerprint,
        }


def load_campaign(path):
    """
    Read and check a campaign file; return a :class:`Campaign`.

    Raises
    ------
    ModelError
        One line naming the file (the campaign's, the model's or a scenario's) and the field.

    """
    source = os.fspath(path)
    return campaign_from_dict(load_document(source, 'campaign'), source)


def campaign_from_dict(data, source='<dict>'):
    """Build a :class:`Campaign` from parsed data (see :func:`load_campaign`)."""
    from ..core.model import resolve_parameters
    from ..core.modes import check_memory
    from ..core.model import load_model

    top = Location(source)
    schema.check_keys(data, _TOP_KEYS, _TOP_REQUIRED, top, '', schema.FREE_KEYS)
    if data.get('format_version', FORMAT_VERSION) != FORMAT_VERSION:
        raise top.error('format_version', f'unsupported version {data["format_version"]!r} '
                                          f'(this discus_ros reads {FORMAT_VERSION})')
    base = os.path.dirname(os.path.abspath(source)) if source != '<dict>' else os.getcwd()
    model_path = _path(schema.text(data['model'], top, 'model'), base)
    seed = schema.integer(data['seed'], top, 'seed', lo=0)
    samples = schema.integer(data['samples'], top, 'samples', lo=1)
    duration = schema.number(data['duration'], top, 'duration', positive=True)
    dt = schema.number(data['dt'], top, 'dt', positive=True)
    steps = duration / dt                       # inf for duration 1e308, dt 1e-308
    if not steps <= MAX_STEPS:
        raise top.error('dt', f'{steps:.3g} steps per run, more than {MAX_STEPS:.0e} (raise dt: '
                              'the integration is exact for any step)')
    damping = data.get('damping')
    if damping is not None:
        damping = schema.number(damping, top, 'damping', nonnegative=True)
    modes = data.get('modes')
    if modes is not None:
        modes = schema.integer(modes, top, 'modes', lo=1)
    from ..core.response import DEFAULT_ARTICULATION_STEP
    step = schema.number(data.get('articulation_step', DEFAULT_ARTICULATION_STEP), top,
                         'articulation_step', positive=True)
    batch = data.get('batch')
    if batch is not None:
        batch = schema.integer(batch, top, 'batch', lo=1)
    name = data.get('name', os.path.splitext(os.path.basename(source))[0])
    name = schema.text(name, top, 'name')

    station = _load(load_model, check_memory, model_path, top)
    dispersions = _dispersions(data.get('dispersions') or [], top)
    parameters = ()
    if dispersions:
        parameters = _resolve(resolve_parameters, station, dispersions, source)
    cases = _cases(data['cases'], top, base, station, samples, duration)
    record = parse_record(data.get('record') or {}, top)
    interfaces, poses, internal = _names(station, cases)
    record = with_internal_loads(data.get('record') or {}, record, internal, top)
    for k, frame in enumerate(record.pose_deflections):
        if frame not in poses:
            raise top.error(f'record.pose_deflections[{k}]',
                            f"unknown frame '{frame}' (pose frames: {', '.join(poses)})")
    if record.pose_deflections == ('*',):
        record = replace(record, pose_deflections=tuple(poses))
    if record.frequencies:
        _check_mode_count(station, record.frequencies, top)
    options = {'damping_ratio': damping, 'max_modes': modes, 'residual_correction': True,
               'pose_reference': 'primary'}
    if (data.get('record') or {}).get('random') is not None:
        from .vibration import parse_random
        record = replace(record, random=parse_random(data['record']['random'], top, base,
                                                     station, options))
    fingerprint = _fingerprint(station.raw, seed, samples, duration, dt, options, step,
                               dispersions, cases, record)
    return Campaign(source, name, station, seed, samples, duration, dt, options, step, batch,
                    dispersions, parameters, cases, record, tuple(interfaces), fingerprint)


def _path(path, base):
    return path if os.path.isabs(path) else os.path.join(base, path)


def _load(load_model, check_memory, path, top):
    """Read the model file; a missing file is named with the campaign's field."""
    if not os.path.exists(path):
        raise top.error('model', f'no such file: {path}')
    station = load_model(path)
    check_memory(station)
    return station


def _dispersions(items, top):
    if not isinstance(items, list):
        raise top.error('dispersions', f'expected a list, got {schema.kind(items)}')
    out, seen = [], set()
    for i, item in enumerate(items):
        where = top.sub(f'dispersions[{i}]')
        if not isinstance(item, dict):
            raise where.error(None, 'expected a mapping with parameter and distribution')
        dist = item.get('distribution')
        dist = _ALIASES.get(dist, dist)
        if dist not in DISTRIBUTIONS:
            raise where.error('distribution', f'expected one of {", ".join(DISTRIBUTIONS)}, '
                                              f'got {item.get("distribution")!r}')
        keys = DISTRIBUTIONS[dist]
        allowed = {'parameter', 'distribution'} | {k for k, _ in keys}
        schema.check_keys(item, allowed, ('parameter',) + tuple(k for k, d in keys if d is None),
                          where, '', schema.FREE_KEYS)
        parameter = schema.text(item['parameter'], where, 'parameter')
        if parameter in seen:
            raise where.error('parameter', f"'{parameter}' is dispersed twice")
        seen.add(parameter)
        numbers = {}
        for key, default in keys:
            value = item.get(key, default)
            positive = key in ('mean', 'median', 'low', 'high')
            numbers[key] = schema.number(value, where, key, positive=positive,
                                         nonnegative=not positive)
        if dist == 'uniform' and numbers['high'] < numbers['low']:
            raise where.error('high', f"{numbers['high']:g} is below low {numbers['low']:g}")
        if dist == 'normal' and numbers['mean'] <= NORMAL_MARGIN * numbers['sigma']:
            raise where.error('sigma', f"{numbers['sigma']:g}: a normal scale factor must stay "
                                       f'> 0 (mean > {NORMAL_MARGIN:g} sigma); use log-normal')
        out.append(Dispersion(parameter, dist, tuple(numbers.items())))
    return tuple(out)


def _resolve(resolve_parameters, station, dispersions, source):
    """Resolve the names like ``discus calibrate``; errors name ``dispersions[i]``."""
    out = []
    for i, d in enumerate(dispersions):
        try:
            (par,) = resolve_parameters(station, [(d.parameter, None, None)], source)
        except ModelError as exc:
            raise ModelError(f"'{d.parameter}': {exc.message}", source, f'dispersions[{i}]',
                             'parameter') from None
        out.append(par)
    return tuple(out)


def _cases(items, top, base, station, samples=1, duration=None):
    from ..core.scenario import check_run_memory, scenario_from_dict

    if not isinstance(items, list) or not items:
        raise top.error('cases', 'expected a non-empty list of cases')
    counts = [_grid_size(item.get('grid') if isinstance(item, dict) else None,
                         top.sub(f'cases[{i}]')) for i, item in enumerate(items)]
    total = sum(counts)             # the cases, counted before any grid is expanded
    if total > MAX_CASES or samples * total > MAX_RUNS:
        biggest = max(range(len(counts)), key=counts.__getitem__)
        where = top.sub(f'cases[{biggest}]') if counts[biggest] > 1 else top
        raise where.error('grid' if counts[biggest] > 1 else 'cases',
                          f'{total:.4g} cases (the grids expanded) x {samples} samples: more '
                          f'than {MAX_CASES:.0e} cases or {MAX_RUNS:.0e} runs')
    out, names = [], set()
    for i, item in enumerate(items):
        where = top.sub(f'cases[{i}]')
        schema.check_keys(item, _CASE_KEYS, ('name',), where, '', schema.FREE_KEYS)
        name = schema.text(item['name'], where, 'name')
        if ',' in name or '/' in name or '\n' in name:
            raise where.error('name', f"{name!r}: no ',', '/' or line breaks in a case name")
        if ('scenario' in item) == ('events' in item):
            raise where.error('scenario', 'expected one of scenario (a file) or events')
        if 'scenario' in item:
            path = _path(schema.text(item['scenario'], where, 'scenario'), base)
            if not os.path.exists(path):
                raise where.error('scenario', f'no such file: {path}')
            data, scenario_source = load_document(path, 'scenario'), path
        else:
            data = {'events': item['events']}
            # Errors read "camp.yaml: cases[i]: events[j], field ..."; history files are
            # relative to the campaign file (the directory of this source).
            scenario_source = f'{top.source}: cases[{i}]'
        events = data.get('events') if isinstance(data, dict) else None
        size = len(events) if isinstance(events, list) else 0
        check_bytes(CASE_BYTES * counts[i] * (size + 1),
                    f'cases[{i}]: {counts[i]} grid points of {size} events',
                    lambda message: ModelError(message, top.source),
                    'fewer grid points or events')
        for point in _grid(item.get('grid'), where):
            label = name + ''.join(f'/{k}={_label(v)}' for k, v in point)
            if label in names:
                raise where.error('name', f"case '{label}' given twice")
            names.add(label)
            bound = _substitute(data, dict(point), where) if point else data
            try:
                scenario = scenario_from_dict(bound, scenario_source, station)
            except ModelError as exc:
                if not point:
                    raise
                raise ModelError(f'{exc} (grid point {label})') from None
            if duration is not None:
                check_run_memory(scenario, duration,
                                 error=lambda message: ModelError(message, top.source))
            out.append(Case(label, scenario, bound.get('events')))
    return tuple(out)


def _grid_size(grid, where):
    """Return the number of points of a case's grid (the product of its lists' lengths)."""
    if grid is None:
        return 1
    if not isinstance(grid, dict) or not grid:
        raise where.error('grid', 'expected a mapping of names to lists of values')
    size = 1
    for key, values in grid.items():
        schema.name(key, where, 'grid')
        if not isinstance(values, list) or not values:
            raise where.error(f'grid.{key}', 'expected a non-empty list of values')
        size *= len(values)
    return size


def _grid(grid, where):
    """Return the grid's points: lists of (key, value) in key order ([[]] without a grid)."""
    if grid is None:
        return [[]]
    if not isinstance(grid, dict) or not grid:
        raise where.error('grid', 'expected a mapping of names to lists of values')
    for key, values in grid.items():
        schema.name(key, where, 'grid')
        if not isinstance(values, list) or not values:
            raise where.error(f'grid.{key}', 'expected a non-empty list of values')
    keys = list(grid)
    return [list(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def _label(value):
    if isinstance(value, float):
        return f'{value:g}'
    if isinstance(value, (int, str)):
        return str(value)
    return json.dumps(value, separators=(',', ':')).replace(',', ' ')


def _substitute(value, point, where):
    """Return ``value`` with ``${key}`` replaced by the grid point's values (module docstring)."""
    if isinstance(value, dict):
        return {k: _substitute(v, point, where) for k, v in value.items()}
    if isinstance(value, list):
        return [_substitute(v, point, where) for v in value]
    if not isinstance(value, str) or '${' not in value:
        return value
    for key in _PLACEHOLDER.findall(value):
        if key not in point:
            raise where.error('grid', f"'${{{key}}}' in the events is not a grid key "
                                      f"(keys: {', '.join(point)})")
    whole = _PLACEHOLDER.fullmatch(value.strip())
    if whole:
        return point[whole.group(1)]
    text = _PLACEHOLDER.sub(lambda m: _text(point[m.group(1)]), value)
    from ..core.inputs import parse_yaml
    try:
        return parse_yaml(text)
    except DiscusError:
        return text


def _text(value):
    return repr(value) if isinstance(value, float) else str(value)


def _names(station, cases):
    """Return (children, pose frames, internal loads) of every configuration some case reaches."""
    from ..core.response import Configuration, configured_station, initial_configuration
    from ..core.scenario import vehicles_in_order

    angles = initial_configuration(station).angles
    children, frames, internal = [], [], []
    for case in cases:
        union = configured_station(station, Configuration(
            tuple(vehicles_in_order(case.scenario)), angles))
        kids = [m.name for m in union.modules[1:]] + [a.name for a in union.appendages]
        poses = ([m.name for m in union.modules] + [a.name for a in union.appendages]
                 + [f'{a.name}/{nd.name}' for a in union.appendages for nd in a.nodes])
        children += [c for c in kids if c not in children]
        frames += [f for f in poses if f not in frames]
        internal += [n for n in (f'{a.name}.{ld.name}' for a in union.appendages
                                 for ld in a.internal_loads) if n not in internal]
    return children, frames, internal


def _check_mode_count(station, count, top):
    from ..core.modes import solve_modes
    found = solve_modes(station, count=count).count
    if found < count:
        raise top.error('record.frequencies', f'the model has {found} elastic modes, '
                                              f'not {count}')


def _fingerprint(raw, seed, samples, duration, dt, options, step, dispersions, cases, record):
    """Return the SHA-256 of what determines the table's rows."""
    doc = {'format_version': FORMAT_VERSION, 'model': raw, 'seed': seed, 'samples': samples,
           'duration': duration, 'dt': dt, 'options': options, 'articulation_step': step,
           'dispersions': [[d.parameter, d.distribution, list(d.numbers)] for d in dispersions],
           'cases': [[c.name, c.events] for c in cases],
           'record': [record.frequencies, record.interface_loads, record.peak_times,
                      list(record.pose_deflections)]}
    if record.random is not None:
        doc['random'] = record.random.fingerprint()
    if record.internal_loads:           # absent before: older tables keep their fingerprint
        doc['internal_loads'] = list(record.internal_loads)
    text = json.dumps(doc, sort_keys=True, default=str, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()
