r"""
Calibration of a station model to target natural frequencies (and mode shapes).

Parameters are the scale factors of
:mod:`discus_ros.core.model.parameters` (their kinds and equations are there),
the targets file is read by :mod:`discus_ros.core.calibration.targets`.

Fit. The residual of target *k* is :math:`w_k \ln(f_{model} / f_{target})`;
the parameters are fitted in :math:`\ln s` within bounds by
``scipy.optimize.least_squares`` (trust-region reflective). Pairing of targets
with model modes:

* ``pairing: order`` -- target mode *n* is the model's elastic mode *n*;
* ``pairing: description`` -- within each description, the *j*-th target is
  paired with the *j*-th model mode of that description (a target that names
  only a group, e.g. ``Canister``, matches any mode whose dominant group it
  is); targets left over are paired in order with the model modes left over;
* ``pairing: mac`` -- by the modal assurance criterion over the measured DOF
  (``measured`` in the targets file: pose frames of the station, i.e. module
  frames, appendage mounts and appendage nodes ``APP/node``, and their DOF;
  each target's ``shape`` gives one value per measured DOF):

  .. math:: \mathrm{MAC}(t, m) = \frac{|\phi_t^T \phi_m|^2}
            {(\phi_t^T \phi_t)(\phi_m^T \phi_m)},

  :math:`\phi_m = J \Phi_m` the model mode's motion at the measured DOF
  (:mod:`discus_ros.core.response.frame_maps`). The assignment is one-to-one and
  maximises the total MAC (``scipy.optimize.linear_sum_assignment`` on
  :math:`1 - \mathrm{MAC}`); a target whose assigned MAC is below
  ``mac_threshold`` (default 0.5) is left unpaired: it takes no part in the
  fit and the report says so. Targets without a shape take the model modes
  left over, in order.

When targets give shapes, the report shows the MAC of every pair whatever the
pairing. The pairing is fixed during a least-squares run (so the residual is
a smooth function of the parameters), then recomputed from the fitted model;
this is repeated until it no longer changes. The targets file format is
documented in docs/skylab.md ("Calibration").
"""

from dataclasses import dataclass
import math
import os

import numpy as np
import scipy.linalg as sla

from .targets import (DEFAULT_MAC_THRESHOLD, load_targets, PAIRINGS, Target, Targets,
                      targets_from_dict)
from ..errors import CalibrationError, DiscusError
from ..inputs import dump, Location
from ..model import (apply_parameters, coupling_interval, DOF_NAMES, KINDS, model_from_dict,
                     Parameter, resolve_parameters)
from ..modes import assemble, DENSE_LIMIT, solve_modes


_MAX_ROUNDS = 12


@dataclass
class CalibrationResult:
    """
    Outcome of :func:`calibrate`.

    ``before`` and ``after`` hold one row per target, ``(target, paired mode
    number or None, frequency or nan, model description)``; ``mac_before`` and
    ``mac_after`` one entry per target: the MAC with the paired mode (with the
    best mode if it is unpaired), or None when the target gives no shape.
    """

    parameters: tuple
    values: np.ndarray        # fitted scale factors
    targets: Targets
    before: list
    after: list
    raw: dict                 # the calibrated model data
    station: object
    evaluations: int
    rounds: int
    mac_before: list = None
    mac_after: list = None

    def rms_percent(self, rows):
        """Return the RMS of the percent differences of the paired rows of a row list."""
        diffs = [100.0 * (f / t.frequency_hz - 1.0) for t, i, f, _ in rows if i is not None]
        return float(np.sqrt(np.mean(np.square(diffs)))) if diffs else 0.0

    def unpaired(self, rows=None):
        """Return the targets without a paired mode: their MAC is below the threshold."""
        return [t for t, i, _, _ in (self.after if rows is None else rows) if i is None]


# --------------------------------------------------------------------------- pairing and fit

def pair_modes(targets, descriptions, pairing):
    """
    Return the 0-based model mode index paired with each target (order or description).

    ``descriptions`` are the model's :class:`~discus_ros.core.modes.ModeDescription`
    of its lowest modes. MAC pairing is :func:`pair_by_mac`.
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


def mac_matrix(phi_t, phi_m):
    r"""
    Return the modal assurance criterion of every pair of columns.

    ``phi_t`` (m, a) and ``phi_m`` (m, b) hold shapes at the same m DOF;
    entry (p, q) is :math:`|\phi_p^T \phi_q|^2 / ((\phi_p^T \phi_p)(\phi_q^T \phi_q))`
    (0 where a shape is zero).
    """
    a = np.asarray(phi_t, dtype=float).reshape(len(phi_t), -1)
    b = np.asarray(phi_m, dtype=float).reshape(len(phi_m), -1)
    num = np.abs(a.T @ b) ** 2
    den = np.outer(np.sum(a * a, axis=0), np.sum(b * b, axis=0))
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0.0)


def pair_by_mac(targets, model_shapes, threshold=DEFAULT_MAC_THRESHOLD):
    """
    Pair targets with model modes by MAC, one-to-one.

    Parameters
    ----------
    targets : sequence of Target
        Targets with ``shape`` (those without one take the model modes left
        over, in order).
    model_shapes : ndarray (m, k)
        The model's k lowest elastic modes at the measured DOF.
    threshold : float
        A target whose assigned MAC is below it is left unpaired.

    Returns
    -------
    index : list
        The 0-based model mode of each target, or None (unpaired).
    macs : list
        The MAC with the paired mode (the best one if unpaired), None without a shape.

    """
    from scipy.optimize import linear_sum_assignment

    k = model_shapes.shape[1]
    index, macs = [None] * len(targets), [None] * len(targets)
    rows = [n for n, t in enumerate(targets) if t.shape is not None]
    used = set()
    if rows:
        phi_t = np.array([targets[n].shape for n in rows]).T
        mac = mac_matrix(phi_t, model_shapes)
        r, c = linear_sum_assignment(1.0 - mac)
        assigned = dict(zip(r, c))
        for p, n in enumerate(rows):
            q = assigned.get(p)
            if q is not None and mac[p, q] >= threshold:
                index[n], macs[n] = int(q), float(mac[p, q])
                used.add(int(q))
            else:
                macs[n] = float(np.max(mac[p])) if k else 0.0
    rest = iter(i for i in range(k) if i not in used)
    for n, t in enumerate(targets):
        if t.shape is None:
            index[n] = next(rest, None)
    return index, macs


def measured_map(station, system, measured, source='<targets>'):
    """
    Return the rows (m, n) mapping the coordinates to the measured DOF.

    ``measured`` is :attr:`Targets.measured`: pose frames (module frames,
    appendage mounts named after the appendage, nodes ``APPENDAGE/node``) and
    their DOF, each in the frame's own axes.
    """
    from ..response import station_frames

    frames = station_frames(station, system)
    names = {n: f for f, n in enumerate(frames.pose_names)}
    rows = []
    for i, (frame, dofs) in enumerate(measured):
        if frame not in names:
            raise Location(source).error(f'measured[{i}].frame',
                                         f"unknown frame '{frame}' (a module, an appendage "
                                         'mount or APPENDAGE/node of the model)')
        rows.append(frames.pose_maps[names[frame]][list(dofs)])
    return np.vstack(rows)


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


def _pairing(targets, station, result):
    """Return (index, macs) of the targets against a solved model."""
    tlist = targets.modes
    macs = [None] * len(tlist)
    shaped = any(t.shape is not None for t in tlist)
    if shaped:
        shapes = measured_map(station, result.system, targets.measured,
                              targets.source) @ result.shapes
    if targets.pairing == 'mac':
        return pair_by_mac(tlist, shapes, targets.mac_threshold)
    index = pair_modes(tlist, result.descriptions(), targets.pairing)
    if shaped:
        mac = mac_matrix(np.array([t.shape if t.shape is not None else
                                   np.zeros(len(shapes)) for t in tlist]).T, shapes)
        macs = [float(mac[n, i]) if t.shape is not None else None
                for n, (t, i) in enumerate(zip(tlist, index))]
    return index, macs


def calibrate(station, targets, parameters=None):
    """
    Fit scale factors of ``station`` to ``targets``.

    Parameters
    ----------
    station : Station
        The model to calibrate (left unchanged).
    targets : Targets
        Target frequencies (and shapes), pairing and (default) parameters.
    parameters : sequence of (name, bounds, initial), optional
        Overrides the targets file's parameters.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ModelError
        Unknown parameter, unknown measured frame or bad targets.
    CalibrationError
        Too few modes or paired targets, or no convergence.

    """
    from scipy.optimize import least_squares

    specs = targets.parameters if parameters is None else parameters
    params = resolve_parameters(station, specs, targets.source)
    tlist = targets.modes
    if len(tlist) < len(params):
        raise CalibrationError(f'{targets.source}: {len(tlist)} target frequencies cannot '
                               f'determine {len(params)} parameters')
    n_elastic = _elastic_count(station)
    highest = _highest_mode(targets, station, n_elastic)
    ev = _Evaluator(station.raw, station, params, min(n_elastic, highest + max(10, highest // 4)))
    if targets.measured:
        measured_map(station, assemble(station), targets.measured, targets.source)
    x0 = np.log([p.initial for p in params])
    lo = np.log([p.lower for p in params])
    hi = np.log([p.upper for p in params])

    _, first_station, first = ev.solve(np.exp(x0))
    index, macs = _pairing(targets, first_station, first)
    before, mac_before = _rows(tlist, index, first), macs

    # Start strictly inside the bounds (a start on a bound stalls the trust region).
    x = np.clip(x0, lo + 1e-6 * (hi - lo), hi - 1e-6 * (hi - lo))
    rounds = 0
    for rounds in range(1, _MAX_ROUNDS + 1):
        paired = [n for n, i in enumerate(index) if i is not None]
        if len(paired) < len(params):
            raise CalibrationError(f'{targets.source}: {len(paired)} paired targets (MAC '
                                   f'threshold {targets.mac_threshold:g}) cannot determine '
                                   f'{len(params)} parameters')
        idx = np.array([index[n] for n in paired])
        f_t = np.array([tlist[n].frequency_hz for n in paired])
        w = np.array([tlist[n].weight for n in paired])

        def residual(logs, idx=idx, f_t=f_t, w=w):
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
        new_index, macs = _pairing(targets, fitted, result)
        if new_index == index:
            break
        index = new_index
    else:
        raise CalibrationError(f'mode pairing did not settle within {_MAX_ROUNDS} rounds')
    after = _rows(tlist, index, result)
    return CalibrationResult(params, np.exp(x), targets, before, after, data, fitted,
                             ev.evaluations, rounds, mac_before, macs)


def _highest_mode(targets, station, n_elastic):
    """
    Return the highest elastic mode the targets need, or raise if the model has too few.

    With MAC pairing the mode numbers only label the targets: the candidates are the
    lowest ``len(targets)`` modes, so the number of targets is what must fit.
    """
    tlist = targets.modes
    highest = max(t.mode for t in tlist)
    if targets.pairing == 'mac':
        if len(tlist) > n_elastic:
            raise CalibrationError(f'{targets.source}: {len(tlist)} targets, the model '
                                   f'{station.source} has {n_elastic} elastic modes')
        return min(highest, n_elastic)
    if highest > n_elastic:
        raise CalibrationError(f'{targets.source}: target mode {highest} asked, the model '
                               f'{station.source} has {n_elastic} elastic modes')
    return highest


def _elastic_count(station):
    return station.dof - assemble(station).zero_mode_basis().shape[1]


def _rows(targets, index, result):
    desc = result.descriptions()
    return [(t, None, math.nan, '') if i is None else
            (t, i + 1, float(result.frequencies_hz[i]), desc[i].description)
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
        lines.append(f'{p.name:<34} {p.initial:>9.4g} {v:>9.5g}   [{p.lower:.4g}, '
                     f'{p.upper:.4g}]{flag}')
    notes = [f'  {p.name}: {p.note}' for p in result.parameters if p.note]
    groups = [f'  {p.name}: one factor for {", ".join(p.members)}'
              for p in result.parameters if len(p.members) > 1]
    if notes or groups:
        lines += [''] + notes + groups
    shaped = result.mac_after is not None and any(m is not None for m in result.mac_after)
    mac_head = f' {"MAC":>5}' if shaped else ''
    lines += ['', f'Targets ({result.targets.pairing} pairing):', '',
              f'{"mode":>4} {"target Hz":>9} {"before":>8} {"%":>7} {"after":>8} {"%":>7}'
              f'{mac_head}  {"target description":<26} {"model description (after)"}']
    for k, ((t, _, fb, _), (_, i, fa, da)) in enumerate(zip(result.before, result.after)):
        mac = ''
        if shaped:
            m = result.mac_after[k]
            mac = f' {m:>5.3f}' if m is not None else f' {"":>5}'
        before = (f'{fb:>8.4f} {100 * (fb / t.frequency_hz - 1):>+7.2f}'
                  if not math.isnan(fb) else f'{"-":>8} {"":>7}')
        if i is None:
            lines.append(f'{t.mode:>4} {t.frequency_hz:>9.4f} {before} {"-":>8} {"":>7}{mac}  '
                         f'{t.description:<26} unpaired (MAC below '
                         f'{result.targets.mac_threshold:g})')
            continue
        lines.append(f'{t.mode:>4} {t.frequency_hz:>9.4f} {before} {fa:>8.4f} '
                     f'{100 * (fa / t.frequency_hz - 1):>+7.2f}{mac}  {t.description:<26} '
                     f'{da} (mode {i})')
    unpaired = result.unpaired()
    lines += ['', f'RMS difference: before {result.rms_percent(result.before):.2f} %, after '
                  f'{result.rms_percent(result.after):.2f} % ({result.evaluations} model '
                  f'evaluations, {result.rounds} pairing round(s))']
    if unpaired:
        lines.append(f'Unpaired targets (MAC below {result.targets.mac_threshold:g}, not '
                     f'fitted): {", ".join(str(t.mode) for t in unpaired)}')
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


__all__ = ['CalibrationError', 'CalibrationResult', 'DOF_NAMES', 'KINDS', 'PAIRINGS',
           'Parameter', 'Target', 'Targets', 'apply_parameters', 'calibrate',
           'coupling_interval', 'format_report', 'load_targets', 'mac_matrix', 'measured_map',
           'pair_by_mac', 'pair_modes', 'resolve_parameters', 'targets_from_dict',
           'write_model']
