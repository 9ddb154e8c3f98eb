r"""
Calibration of a station model to target natural frequencies.

Chosen model parameters are scale factors :math:`s_i` (1 = the model as
given) on:

* ``stiffness:MODULE`` -- the whole interface stiffness of a secondary module;
  ``stiffness:MODULE:DOF`` (DOF one of ``x y z rx ry rz``) -- one relative DOF:
  :math:`K \to D K D` with :math:`D = \mathrm{diag}(1, .., \sqrt{s}, .., 1)`, so
  the diagonal term scales by *s*, its couplings by :math:`\sqrt{s}` and *K*
  stays positive semi-definite;
* ``frequency:NAME`` -- every cantilever frequency of the appendage NAME, or of
  every appendage of the group NAME; ``frequency:NAME:N`` -- its N-th mode only
  (for a beam appendage this multiplies ``beam.frequency_scale``; the mode
  shapes, hence the participation factors, are unchanged);
* ``beam:NAME:FIELD`` -- a numeric field of a beam idealisation (e.g. ``GJ``).

The residual of target *k* is :math:`w_k \ln(f_{model} / f_{target})`; the
parameters are fitted in :math:`\ln s` within bounds by
``scipy.optimize.least_squares`` (trust-region reflective). Modes are paired
without mode shapes (no MAC):

* ``pairing: order`` -- target mode *n* is the model's elastic mode *n*;
* ``pairing: description`` -- within each description, the *j*-th target is
  paired with the *j*-th model mode of that description (a target that names
  only a group, e.g. ``Canister``, matches any mode whose dominant group it
  is); targets left over are paired in order with the model modes left over.

The pairing is fixed during a least-squares run (so the residual is a smooth
function of the parameters), then recomputed from the fitted model; this is
repeated until it no longer changes. The targets file format is documented in
docs/skylab.md ("Calibration").
"""

import copy
from dataclasses import dataclass
import math
import os

import numpy as np
import scipy.linalg as sla

from . import schema
from .assembly import assemble
from .errors import CalibrationError, DiscusError
from .model import model_from_dict
from .modes import DENSE_LIMIT, solve_modes
from .schema import Location
from .yamlio import dump, load_yaml

FORMAT_VERSION = 1
DOF_NAMES = ('x', 'y', 'z', 'rx', 'ry', 'rz')
DEFAULT_BOUNDS = (0.1, 10.0)
_TARGET_KEYS = {'format_version', 'name', 'notes', 'description', 'pairing', 'modes',
                'parameters', 'max_evaluations', 'tolerance'}
_MODE_KEYS = {'mode', 'frequency_hz', 'description', 'weight'}
_PARAM_KEYS = {'name', 'bounds', 'initial', 'notes'}
_MAX_ROUNDS = 12


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter: a scale factor with bounds."""

    name: str
    kind: str                 # 'stiffness', 'frequency' or 'beam'
    target: str               # module, appendage or group name
    sub: object               # DOF index, mode index (0-based), beam field, or None
    initial: float = 1.0
    lower: float = DEFAULT_BOUNDS[0]
    upper: float = DEFAULT_BOUNDS[1]


@dataclass(frozen=True)
class Target:
    """One target frequency."""

    mode: int
    frequency_hz: float
    description: str = ''
    weight: float = 1.0


@dataclass(frozen=True)
class Targets:
    """A parsed targets file."""

    modes: tuple
    parameters: tuple         # of (name, bounds or None, initial or None)
    pairing: str = 'description'
    max_evaluations: int = 2000
    tolerance: float = 1e-10
    source: str = '<dict>'


@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate`."""

    parameters: tuple
    values: np.ndarray        # fitted scale factors
    targets: Targets
    before: list              # rows: (target, paired mode, frequency, description)
    after: list
    raw: dict                 # the calibrated model data
    station: object
    evaluations: int
    rounds: int

    def rms_percent(self, rows):
        """Return the RMS of the percent differences of a row list."""
        diffs = [100.0 * (f / t.frequency_hz - 1.0) for t, _, f, _ in rows]
        return float(np.sqrt(np.mean(np.square(diffs)))) if diffs else 0.0


# --------------------------------------------------------------------------- targets file

def load_targets(path):
    """Read and validate a targets file (YAML); raise ModelError naming the file."""
    source = os.fspath(path)
    return targets_from_dict(load_yaml(source, 'targets'), source)


def _positive(value, where, fld):
    """Return a finite number > 0 (the targets' wording: one message for every failure)."""
    return schema.number(value, where, fld, positive=True, expected='a finite number > 0')


def targets_from_dict(data, source='<dict>'):
    """Validate parsed targets data and return :class:`Targets`."""
    top = Location(source)
    if not isinstance(data, dict):
        raise top.error(None, 'expected a mapping at the top level')
    schema.check_keys(data, _TARGET_KEYS, (), top)
    if data.get('format_version', FORMAT_VERSION) != FORMAT_VERSION:
        raise top.error('format_version', f'unsupported version {data["format_version"]!r}')
    pairing = data.get('pairing', 'description')
    if pairing not in ('description', 'order'):
        raise top.error('pairing', f"expected 'description' or 'order', got {pairing!r}")
    modes = data.get('modes')
    if not isinstance(modes, list) or not modes:
        raise top.error('modes', 'expected a non-empty list of target modes')
    targets, seen = [], set()
    for i, item in enumerate(modes):
        where = top.sub(f'modes[{i}]')
        if not isinstance(item, dict):
            raise where.error(None, 'expected a mapping with mode and frequency_hz')
        schema.check_keys(item, _MODE_KEYS, ('mode', 'frequency_hz'), where)
        mode = schema.integer(item['mode'], where, 'mode', lo=1, what='an elastic mode number')
        if mode in seen:
            raise where.error('mode', f'mode {mode} given twice')
        seen.add(mode)
        desc = item.get('description', '')
        if not isinstance(desc, str):
            raise where.error('description', 'expected a string')
        targets.append(Target(mode, _positive(item['frequency_hz'], where, 'frequency_hz'),
                              desc.strip(), _positive(item.get('weight', 1.0), where, 'weight')))
    targets.sort(key=lambda t: t.mode)
    params = []
    for i, item in enumerate(data.get('parameters') or []):
        where = top.sub(f'parameters[{i}]')
        if isinstance(item, str):
            item = {'name': item}
        if not isinstance(item, dict) or 'name' not in item:
            raise where.error('name', 'expected a parameter name or a mapping with name')
        schema.check_keys(item, _PARAM_KEYS, (), where)
        bounds = item.get('bounds')
        if bounds is not None:
            if not isinstance(bounds, list) or len(bounds) != 2:
                raise where.error('bounds', 'expected [lower, upper] scale factors')
            bounds = tuple(_positive(b, where, f'bounds[{j}]') for j, b in enumerate(bounds))
            if bounds[0] >= bounds[1]:
                raise where.error('bounds', f'lower {bounds[0]:g} is not below upper '
                                            f'{bounds[1]:g}')
        initial = item.get('initial')
        if initial is not None:
            initial = _positive(initial, where, 'initial')
        if not isinstance(item['name'], str):
            raise where.error('name', 'expected a string')
        params.append((item['name'].strip(), bounds, initial))
    max_eval = schema.integer(data.get('max_evaluations', 2000), top, 'max_evaluations', lo=1)
    tol = _positive(data.get('tolerance', 1e-10), top, 'tolerance')
    return Targets(tuple(targets), tuple(params), pairing, max_eval, tol, source)


# --------------------------------------------------------------------------- parameters

def _members(raw, station, name):
    """Return the indices in raw['appendages'] of appendage ``name`` or of group ``name``."""
    return [j for j, a in enumerate(station.appendages) if name in (a.name, a.group)]


def resolve_parameters(station, specs, source='<targets>'):
    """
    Check parameter names against ``station``; return a tuple of :class:`Parameter`.

    ``specs`` is a sequence of ``(name, bounds or None, initial or None)``.
    """
    out, seen = [], set()
    modules = {m.name: m for m in station.modules}
    for name, bounds, initial in specs:
        where = Location(source, f"parameter '{name}'")
        if name in seen:
            raise where.error('name', 'given twice')
        seen.add(name)
        parts = name.split(':')
        kind = parts[0]
        if kind not in ('stiffness', 'frequency', 'beam') or len(parts) not in (2, 3) or \
                not parts[1]:
            raise where.error('name', 'unknown parameter (expected stiffness:MODULE[:DOF], '
                                      'frequency:APPENDAGE_OR_GROUP[:MODE] or '
                                      'beam:APPENDAGE_OR_GROUP:FIELD)')
        target = parts[1]
        sub = parts[2] if len(parts) == 3 else None
        if kind == 'stiffness':
            if target not in modules or modules[target].parent is None:
                raise where.error('name', f"unknown secondary module '{target}' "
                                          '(only modules with an interface)')
            if sub is not None:
                if sub not in DOF_NAMES:
                    raise where.error('name', f"unknown DOF '{sub}' (x y z rx ry rz)")
                sub = DOF_NAMES.index(sub)
        else:
            members = _members(None, station, target)
            if not members:
                raise where.error('name', f"no appendage or appendage group '{target}'")
            if kind == 'frequency' and sub is not None:
                try:
                    sub = int(sub) - 1
                except ValueError:
                    raise where.error('name', f"mode '{parts[2]}' is not a number") \
                        from None
                for j in members:
                    if not 0 <= sub < station.appendages[j].mode_count:
                        raise where.error('name', f"appendage '{station.appendages[j].name}' "
                                                  f'has no mode {sub + 1}')
            if kind == 'beam':
                from .beam import BEAM_KEYS
                numeric = sorted(BEAM_KEYS - {'elements', 'mode_count', 'labels', 'nodes',
                                              'frequency_scale', 'mass_moments_per_length',
                                              'tip_inertia'})
                if sub not in numeric:
                    fields = ', '.join(numeric)
                    raise where.error('name', 'expected beam:NAME:FIELD with FIELD one '
                                              f'of {fields}')
                for j in members:
                    beam = station.raw['appendages'][j].get('beam')
                    if not isinstance(beam, dict) or beam.get(sub) is None:
                        raise where.error('name', f"appendage '{station.appendages[j].name}' "
                                                  f'has no beam.{sub}')
        lo, hi = bounds if bounds is not None else DEFAULT_BOUNDS
        x0 = 1.0 if initial is None else initial
        if not lo <= x0 <= hi:
            raise where.error('initial', f'{x0:g} is outside the bounds [{lo:g}, {hi:g}]')
        out.append(Parameter(name, kind, target, sub, x0, lo, hi))
    if not out:
        raise Location(source).error('parameters', 'no parameters to fit (give them in the '
                                                   'targets file or with --params)')
    return tuple(out)


def apply_parameters(raw, station, parameters, values):
    """Return a deep copy of model data ``raw`` with the scale factors applied."""
    data = copy.deepcopy(raw)
    mod_index = {m['name']: i for i, m in enumerate(data['modules'])}
    for par, s in zip(parameters, values):
        s = float(s)
        if par.kind == 'stiffness':
            itf = data['modules'][mod_index[par.target]]['interface']
            k = np.array(itf['stiffness'], dtype=float)
            diagonal = k.ndim == 1
            if diagonal:
                k = np.diag(k)
            d = np.full(6, math.sqrt(s)) if par.sub is None else np.ones(6)
            if par.sub is not None:
                d[par.sub] = math.sqrt(s)
            k = d[:, None] * k * d[None, :]
            itf['stiffness'] = [float(v) for v in np.diag(k)] if diagonal else \
                [[float(v) for v in row] for row in k]
            continue
        for j in _members(raw, station, par.target):
            app = data['appendages'][j]
            if par.kind == 'beam':
                app['beam'][par.sub] = float(app['beam'][par.sub]) * s
                continue
            n = station.appendages[j].mode_count
            if 'beam' in app:
                scale = app['beam'].get('frequency_scale', 1.0)
                scale = list(scale) if isinstance(scale, list) else [float(scale)] * n
                idx = range(n) if par.sub is None else [par.sub]
                for i in idx:
                    scale[i] = float(scale[i]) * s
                app['beam']['frequency_scale'] = scale
            else:
                freqs = list(app['modes']['frequencies_hz'])
                idx = range(n) if par.sub is None else [par.sub]
                for i in idx:
                    freqs[i] = float(freqs[i]) * s
                app['modes']['frequencies_hz'] = freqs
    return data


# --------------------------------------------------------------------------- pairing and fit

def pair_modes(targets, descriptions, pairing):
    """
    Return the 0-based model mode index paired with each target.

    ``descriptions`` are the model's :class:`~discus_ros.core.modes.ModeDescription`
    of its lowest modes.
    """
    n = len(descriptions)
    if pairing == 'order':
        return [t.mode - 1 for t in targets]
    index = [None] * len(targets)
    used = set()
    for k, t in enumerate(targets):
        if not t.description:
            continue
        for i, d in enumerate(descriptions):
            if i not in used and t.description in (d.description, d.dominant):
                index[k] = i
                used.add(i)
                break
    rest = iter(i for i in range(n) if i not in used)
    for k in range(len(targets)):
        if index[k] is None:
            index[k] = next(rest)
    return index


class _Evaluator:
    """Model evaluation for the fit: parameters -> lowest elastic frequencies."""

    def __init__(self, raw, station, parameters, count):
        self.raw = raw
        self.station = station
        self.parameters = parameters
        self.count = count
        self.evaluations = 0

    def model(self, values):
        data = apply_parameters(self.raw, self.station, self.parameters, values)
        return data, model_from_dict(data, self.station.source)

    def solve(self, values):
        """Return the model data, Station and ModalResult for scale factors ``values``."""
        self.evaluations += 1
        data, station = self.model(values)
        result = solve_modes(station, count=self.count)
        if result.count < self.count:
            raise CalibrationError(f'the model has {result.count} elastic modes, the targets '
                                   f'need {self.count}')
        return data, station, result

    def frequencies(self, values):
        """Return only the lowest elastic frequencies in Hz (dense eigenvalues, no shapes)."""
        self.evaluations += 1
        _, station = self.model(values)
        system = assemble(station)
        if system.dof > DENSE_LIMIT:
            return solve_modes(system, count=self.count).frequencies_hz
        n0 = system.zero_mode_basis().shape[1]
        lam = sla.eigh(system.stiffness.toarray(), system.mass.toarray(), eigvals_only=True)
        return np.sqrt(np.maximum(lam[n0:n0 + self.count], 0.0)) / (2.0 * np.pi)


def calibrate(station, targets, parameters=None):
    """
    Fit scale factors of ``station`` to ``targets``.

    Parameters
    ----------
    station : Station
        The model to calibrate (left unchanged).
    targets : Targets
        Target frequencies, pairing and (default) parameters.
    parameters : sequence of (name, bounds, initial), optional
        Overrides the targets file's parameters.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ModelError
        Unknown parameter or bad targets.
    CalibrationError
        Too few modes or targets, or no convergence.

    """
    from scipy.optimize import least_squares

    specs = targets.parameters if parameters is None else parameters
    params = resolve_parameters(station, specs, targets.source)
    tlist = targets.modes
    if len(tlist) < len(params):
        raise CalibrationError(f'{targets.source}: {len(tlist)} target frequencies cannot '
                               f'determine {len(params)} parameters')
    n_elastic = station.dof - 6
    highest = max(t.mode for t in tlist)
    if highest > n_elastic:
        raise CalibrationError(f'{targets.source}: target mode {highest} asked, the model '
                               f'{station.source} has at most {n_elastic} elastic modes')
    n_elastic = _elastic_count(station)
    ev = _Evaluator(station.raw, station, params, min(n_elastic, highest + max(10, highest // 4)))
    if highest > n_elastic:
        raise CalibrationError(f'{targets.source}: target mode {highest} asked, the model '
                               f'{station.source} has {ev.count} elastic modes')
    f_t = np.array([t.frequency_hz for t in tlist])
    w = np.array([t.weight for t in tlist])
    x0 = np.log([p.initial for p in params])
    lo = np.log([p.lower for p in params])
    hi = np.log([p.upper for p in params])

    _, _, first = ev.solve(np.exp(x0))
    first_desc = first.descriptions()
    index = pair_modes(tlist, first_desc, targets.pairing)
    before = _rows(tlist, index, first, first_desc)

    # Start strictly inside the bounds (a start on a bound stalls the trust region).
    x = np.clip(x0, lo + 1e-6 * (hi - lo), hi - 1e-6 * (hi - lo))
    rounds = 0
    for rounds in range(1, _MAX_ROUNDS + 1):
        idx = np.array(index)

        def residual(logs, idx=idx):
            return w * np.log(ev.frequencies(np.exp(logs))[idx] / f_t)

        try:
            fit = least_squares(residual, x, bounds=(lo, hi), method='trf', x_scale=1.0,
                                ftol=targets.tolerance, xtol=targets.tolerance,
                                gtol=targets.tolerance, diff_step=1e-6,
                                max_nfev=targets.max_evaluations)
        except (DiscusError, np.linalg.LinAlgError, ValueError) as exc:
            raise CalibrationError(f'calibration failed: {exc}') from None
        if fit.status == 0:
            raise CalibrationError(f'calibration did not converge within '
                                   f'{targets.max_evaluations} evaluations (RMS log residual '
                                   f'{np.sqrt(np.mean(fit.fun ** 2)):.3g})')
        if fit.status < 0:
            raise CalibrationError(f'calibration failed: {fit.message}')
        x = fit.x
        data, fitted, result = ev.solve(np.exp(x))
        desc = result.descriptions()
        new_index = pair_modes(tlist, desc, targets.pairing)
        if new_index == index:
            break
        index = new_index
    else:
        raise CalibrationError(f'mode pairing did not settle within {_MAX_ROUNDS} rounds')
    after = _rows(tlist, index, result, desc)
    return CalibrationResult(params, np.exp(x), targets, before, after, data, fitted,
                             ev.evaluations, rounds)


def _elastic_count(station):
    return station.dof - assemble(station).zero_mode_basis().shape[1]


def _rows(targets, index, result, desc):
    return [(t, i + 1, float(result.frequencies_hz[i]), desc[i].description)
            for t, i in zip(targets, index)]


# --------------------------------------------------------------------------- report

def format_report(result):
    """Return the text report: parameters, then targets before and after."""
    lines = ['Parameters (scale factors on the input model):', '',
             f'{"parameter":<34} {"initial":>9} {"fitted":>9}   bounds']
    for p, v in zip(result.parameters, result.values):
        flag = ''
        if math.isclose(v, p.lower, rel_tol=1e-6) or math.isclose(v, p.upper, rel_tol=1e-6):
            flag = '  (at bound)'
        lines.append(f'{p.name:<34} {p.initial:>9.4g} {v:>9.5g}   [{p.lower:g}, {p.upper:g}]'
                     f'{flag}')
    lines += ['', f'Targets ({result.targets.pairing} pairing):', '',
              f'{"mode":>4} {"target Hz":>9} {"before":>8} {"%":>7} {"after":>8} {"%":>7}  '
              f'{"target description":<26} {"model description (after)"}']
    for (t, _, fb, _), (_, i, fa, da) in zip(result.before, result.after):
        lines.append(f'{t.mode:>4} {t.frequency_hz:>9.4f} {fb:>8.4f} '
                     f'{100 * (fb / t.frequency_hz - 1):>+7.2f} {fa:>8.4f} '
                     f'{100 * (fa / t.frequency_hz - 1):>+7.2f}  {t.description:<26} '
                     f'{da} (mode {i})')
    lines += ['', f'RMS difference: before {result.rms_percent(result.before):.2f} %, after '
                  f'{result.rms_percent(result.after):.2f} % ({result.evaluations} model '
                  f'evaluations, {result.rounds} pairing round(s))']
    return '\n'.join(lines)


def write_model(raw, path, header=''):
    """Write model data as YAML to ``path`` atomically (nothing is left on failure)."""
    import tempfile

    text = dump(raw)
    directory = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(prefix='.discus-', suffix='.yaml', dir=directory)
    except OSError as exc:
        raise CalibrationError(f'{path}: cannot write: {exc.strerror or exc}') from None
    try:
        with os.fdopen(fd, 'w') as handle:
            handle.write(header + text)
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise CalibrationError(f'{path}: cannot write: {exc.strerror or exc}') from None


__all__ = ['CalibrationError', 'CalibrationResult', 'Parameter', 'Target', 'Targets',
           'apply_parameters', 'calibrate', 'format_report', 'load_targets', 'pair_modes',
           'resolve_parameters', 'targets_from_dict', 'write_model']
