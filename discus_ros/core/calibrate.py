r"""
Calibration of a station model to target natural frequencies (and mode shapes).

Parameters. Every parameter is a scale factor :math:`s` (1 = the model as
given), fitted in :math:`\ln s` within bounds. A NAME is a component's name
(that component alone) or a group name (every component of the group); a
name that is one component's and also the group of other components is
refused as ambiguous. The kinds:

* ``stiffness:MODULE`` -- the whole interface stiffness of a secondary module
  or a vehicle: :math:`K \to s K`.
* ``stiffness:MODULE:DOF`` (DOF one of ``x y z rx ry rz``) -- one relative DOF:
  :math:`K \to D K D` with :math:`D = \mathrm{diag}(1, .., \sqrt{s}, .., 1)`, so
  the diagonal term scales by *s*, its couplings by :math:`\sqrt{s}`; a
  congruence, so *K* stays positive semi-definite.
* ``stiffness:MODULE:DOF1,DOF2`` -- the off-diagonal coupling
  :math:`K_{ij} = K_{ji} \to s K_{ij}`, the diagonal unchanged. With
  :math:`\Delta = \mathrm{diag}(K)` and the normalised stiffness
  :math:`R = \Delta^{-1/2} K \Delta^{-1/2}` (unit diagonal, couplings
  :math:`\rho_{ij} = K_{ij} / \sqrt{K_{ii} K_{jj}}`), *K* is positive
  semi-definite iff *R* is, and the two kinds above leave *R* unchanged, so
  which coupling factors are admissible does not depend on them. The set of
  admissible couplings is convex (:math:`\lambda_{min}(R)` is concave in the
  couplings), for one coupling an interval inside :math:`|\rho_{ij}| < 1`.
  :func:`resolve_parameters` tightens the bounds of coupling factors so that
  :math:`\lambda_{min}(R) \ge \delta = \min(10^{-3}, \lambda_{min}(R_0)/2)` at
  every corner of the bounds box (then everywhere inside it, by convexity):
  *K* stays positive definite during the fit (no mechanism appears) and the
  report says so. :func:`apply_parameters` refuses values that make *K*
  indefinite, naming the admissible interval. A zero coupling cannot be
  scaled (refused: give the model a nonzero coupling to scale).
* ``frequency:NAME`` -- every cantilever frequency of the appendage NAME, or
  of every appendage of the group NAME (one factor shared by the group: a
  group parameter keeps identical appendages identical, a per-appendage one
  lets them differ); ``frequency:NAME:N`` -- the N-th mode only (for a beam
  appendage this multiplies ``beam.frequency_scale``; the mode shapes, hence
  the participation factors, are unchanged).
* ``mass:NAME`` -- the rigid mass properties of a module, a vehicle or an
  appendage, or of every component of a group. A module or vehicle:
  :math:`m \to s m`, :math:`I_O \to s I_O` (inertia about its frame origin;
  the centre of mass is unchanged), i.e. :math:`M_6 \to s M_6`. An appendage,
  consistently with its modes: with :math:`M_6` its rigid mass matrix about
  the mount, :math:`L` the participation factors, :math:`\mu` the modal
  masses, :math:`\omega` the cantilever frequencies and :math:`\psi` the node
  shapes,

  .. math:: M_6 \to s M_6, \quad L \to \sqrt{s}\, L, \quad \mu,\ \omega
            \text{ unchanged}, \quad \psi \to \psi / \sqrt{s}.

  This is the appendage with its mass and stiffness matrices both scaled
  (:math:`M \to sM`, :math:`K \to sK`): the physical shapes :math:`\phi` are
  unchanged, the shapes normalised to :math:`\mu` become
  :math:`\phi/\sqrt{s}`, so :math:`L = \phi^T M R \to \sqrt{s} L` and the
  modal stiffness :math:`\mu\omega^2` is unchanged. The residual mass
  :math:`M_6 - L^T\mu^{-1}L \to s\,(M_6 - L^T\mu^{-1}L)` stays positive
  semi-definite and the cantilever frequencies are unchanged. To scale the
  mass at a fixed stiffness, add ``frequency:NAME`` (at :math:`1/\sqrt{s}`).
  A beam appendage scales ``mass_per_length``, ``mass_moments_per_length``,
  ``tip_mass``, ``tip_inertia`` and ``EI_in_plane``, ``EI_out_of_plane``,
  ``GJ``, ``EA`` by *s* (the beam then computes exactly the above); an
  ``fe:`` appendage is written out with its computed modes and scaled so.
* ``beam:NAME:FIELD`` -- a numeric field of a beam idealisation (e.g. ``GJ``).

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
  (:mod:`discus_ros.core.station_frames`). The assignment is one-to-one and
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

import copy
from dataclasses import dataclass
import itertools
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
DEFAULT_MAC_THRESHOLD = 0.5
PAIRINGS = ('description', 'order', 'mac')
KINDS = ('stiffness', 'frequency', 'mass', 'beam')
_TARGET_KEYS = {'format_version', 'name', 'notes', 'description', 'pairing', 'modes',
                'parameters', 'max_evaluations', 'tolerance', 'measured', 'mac_threshold'}
_MODE_KEYS = {'mode', 'frequency_hz', 'description', 'weight', 'shape', 'notes'}
_MEASURED_KEYS = {'frame', 'dofs', 'notes'}
_PARAM_KEYS = {'name', 'bounds', 'initial', 'notes'}
_MAX_ROUNDS = 12
#: Smallest eigenvalue of the normalised interface stiffness kept by the coupling bounds.
COUPLING_MARGIN = 1e-3
_BEAM_MASS_FIELDS = ('mass_per_length', 'tip_mass')
_BEAM_MASS_LISTS = ('mass_moments_per_length', 'tip_inertia')
_BEAM_STIFFNESS_FIELDS = ('EI_in_plane', 'EI_out_of_plane', 'GJ', 'EA')


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter: a scale factor with bounds."""

    name: str
    kind: str                 # 'stiffness', 'frequency', 'mass' or 'beam'
    target: str               # module, vehicle, appendage or group name
    sub: object               # DOF index, (i, j) coupling, mode index (0-based), field, None
    initial: float = 1.0
    lower: float = DEFAULT_BOUNDS[0]
    upper: float = DEFAULT_BOUNDS[1]
    members: tuple = ()       # the components it scales
    note: str = ''            # e.g. bounds tightened to keep K positive definite


@dataclass(frozen=True)
class Target:
    """One target mode: frequency, and optionally description and shape."""

    mode: int
    frequency_hz: float
    description: str = ''
    weight: float = 1.0
    shape: tuple = None       # one value per measured DOF (Targets.measured), or None


@dataclass(frozen=True)
class Targets:
    """A parsed targets file."""

    modes: tuple
    parameters: tuple         # of (name, bounds or None, initial or None)
    pairing: str = 'description'
    max_evaluations: int = 2000
    tolerance: float = 1e-10
    source: str = '<dict>'
    measured: tuple = ()      # of (frame name, tuple of DOF indices)
    mac_threshold: float = DEFAULT_MAC_THRESHOLD

    @property
    def measured_count(self):
        """Return the number of measured DOF (the length of every target shape)."""
        return sum(len(dofs) for _, dofs in self.measured)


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


# --------------------------------------------------------------------------- targets file

def load_targets(path):
    """Read and validate a targets file (YAML); raise ModelError naming the file."""
    source = os.fspath(path)
    return targets_from_dict(load_yaml(source, 'targets'), source)


def _positive(value, where, fld):
    """Return a finite number > 0 (the targets' wording: one message for every failure)."""
    return schema.number(value, where, fld, positive=True, expected='a finite number > 0')


def _measured(data, top):
    """Parse the ``measured`` list: ((frame, (dof indices)), ...)."""
    items = data.get('measured')
    if items is None:
        return ()
    if not isinstance(items, list) or not items:
        raise top.error('measured', 'expected a non-empty list of {frame, dofs}')
    out, seen = [], set()
    for i, item in enumerate(items):
        fld = f'measured[{i}]'
        if not isinstance(item, dict):
            raise top.error(fld, 'expected a mapping with frame and dofs')
        schema.check_keys(item, _MEASURED_KEYS, ('frame', 'dofs'), top, fld + '.')
        frame = item['frame']
        if not isinstance(frame, str) or not frame.strip():
            raise top.error(fld + '.frame', 'expected a frame name (module, appendage or '
                                            'APPENDAGE/node)')
        frame = frame.strip()
        if frame in seen:
            raise top.error(fld + '.frame', f"frame '{frame}' given twice")
        seen.add(frame)
        dofs = item['dofs']
        if isinstance(dofs, str):
            dofs = [dofs]
        if not isinstance(dofs, list) or not dofs or len(set(map(str, dofs))) != len(dofs) \
                or any(d not in DOF_NAMES for d in dofs):
            raise top.error(fld + '.dofs', 'expected distinct DOF names of x y z rx ry rz')
        out.append((frame, tuple(DOF_NAMES.index(d) for d in dofs)))
    return tuple(out)


def targets_from_dict(data, source='<dict>'):
    """Validate parsed targets data and return :class:`Targets`."""
    top = Location(source)
    if not isinstance(data, dict):
        raise top.error(None, 'expected a mapping at the top level')
    schema.check_keys(data, _TARGET_KEYS, (), top)
    if data.get('format_version', FORMAT_VERSION) != FORMAT_VERSION:
        raise top.error('format_version', f'unsupported version {data["format_version"]!r}')
    pairing = data.get('pairing', 'description')
    if pairing not in PAIRINGS:
        raise top.error('pairing', f"expected 'description', 'order' or 'mac', got {pairing!r}")
    measured = _measured(data, top)
    n_measured = sum(len(d) for _, d in measured)
    threshold = data.get('mac_threshold', DEFAULT_MAC_THRESHOLD)
    threshold = schema.number(threshold, top, 'mac_threshold', nonnegative=True,
                              expected='a number in [0, 1]')
    if threshold > 1.0:
        raise top.error('mac_threshold', f'expected a number in [0, 1], got {threshold:g}')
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
        shape = item.get('shape')
        if shape is not None:
            if not measured:
                raise where.error('shape', "a shape needs the top-level 'measured' list of "
                                           'the measured frames and DOF')
            shape = schema.vector(shape, n_measured, where, 'shape')
            if not np.any(shape):
                raise where.error('shape', 'all zero (a mode shape cannot be paired by MAC)')
            shape = tuple(float(v) for v in shape)
        targets.append(Target(mode, _positive(item['frequency_hz'], where, 'frequency_hz'),
                              desc.strip(), _positive(item.get('weight', 1.0), where, 'weight'),
                              shape))
    targets.sort(key=lambda t: t.mode)
    if pairing == 'mac' and not any(t.shape is not None for t in targets):
        raise top.error('pairing', "'mac' needs target mode shapes ('measured' and a "
                                   "'shape' per target)")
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
    return Targets(tuple(targets), tuple(params), pairing, max_eval, tol, source, measured,
                   float(threshold))


# --------------------------------------------------------------------------- parameters

_UNKNOWN = ('unknown parameter (expected stiffness:MODULE[:DOF[,DOF2]], '
            'frequency:APPENDAGE_OR_GROUP[:MODE], mass:COMPONENT_OR_GROUP or '
            'beam:APPENDAGE_OR_GROUP:FIELD)')


def _select(station, name, kinds, where):
    """
    Return the names of the components that ``name`` designates.

    ``kinds`` is a subset of ``('module', 'vehicle', 'appendage')``. A component's
    name designates that component alone, a group name every component of the
    group; a name that is both is refused unless it designates the same set.
    """
    comps = []
    if 'module' in kinds:
        comps += list(station.modules)
    if 'vehicle' in kinds:
        comps += list(station.vehicles)
    if 'appendage' in kinds:
        comps += list(station.appendages)
    by_name = [c.name for c in comps if c.name == name]
    by_group = [c.name for c in comps if c.group == name]
    if by_name and by_group and set(by_group) != set(by_name):
        raise where.error('name', f"'{name}' is both a component and the group of "
                                  + ', '.join(by_group) + ': ambiguous (rename one)')
    return tuple(by_name or by_group)


def _normalised_stiffness(k):
    r"""Return :math:`R = \Delta^{-1/2} K \Delta^{-1/2}` on the DOF with K_ii > 0."""
    d = np.sqrt(np.maximum(np.diag(k), 0.0))
    keep = d > 0.0
    r = k[np.ix_(keep, keep)] / np.outer(d[keep], d[keep])
    return r, np.flatnonzero(keep)


def _lambda_min(r, pairs, couplings):
    """Return the smallest eigenvalue of ``r`` with the couplings of ``pairs`` set."""
    m = r.copy()
    for (i, j), t in zip(pairs, couplings):
        m[i, j] = m[j, i] = t
    return float(np.linalg.eigvalsh(0.5 * (m + m.T))[0])


def _coupling_bounds(station, module, items, where):
    """
    Tighten the bounds of the coupling factors of one interface (see the module docstring).

    ``items`` are ``[name, (i, j), lower, upper, initial]`` lists, changed in place
    (the bounds); returns one note per item ('' if unchanged).
    """
    k = np.array(module.interface.stiffness, dtype=float)
    r, keep = _normalised_stiffness(k)
    pos = {int(d): n for n, d in enumerate(keep)}
    pairs, rho = [], []
    for name, (i, j), _, _, _ in items:
        if k[i, j] == 0.0 or i not in pos or j not in pos:
            raise where(name).error('name', f'K[{DOF_NAMES[i]}][{DOF_NAMES[j]}] of '
                                            f"'{module.name}' is 0: a scale factor cannot "
                                            'create a coupling (give the model a nonzero '
                                            'coupling to scale)')
        pairs.append((pos[i], pos[j]))
        rho.append(r[pos[i], pos[j]])
    rho = np.array(rho)
    t0 = rho * np.array([it[4] for it in items])
    lam0 = _lambda_min(r, pairs, t0)
    if lam0 <= 1e-9:
        raise where(items[0][0]).error(
            'initial', f"the interface stiffness of '{module.name}' is "
                       + ('singular' if lam0 > -1e-9 else 'indefinite') + ' at the initial '
                       f'values (smallest eigenvalue of the normalised stiffness {lam0:.3g}): '
                       'its couplings cannot be scaled')
    delta = min(COUPLING_MARGIN, 0.5 * lam0)
    # In t = s rho the bounds are a box; its corners are admissible => all of it is.
    lo_t = np.minimum(rho * [it[2] for it in items], rho * [it[3] for it in items])
    hi_t = np.maximum(rho * [it[2] for it in items], rho * [it[3] for it in items])
    # One coupling at a time (the others at their initial values): the interval around t0.
    for n in range(len(items)):
        def ok(t, n=n):
            tt = t0.copy()
            tt[n] = t
            return _lambda_min(r, pairs, tt) >= delta
        for far in (lo_t, hi_t):
            if ok(far[n]):
                continue
            a, b = t0[n], far[n]
            for _ in range(60):
                mid = 0.5 * (a + b)
                a, b = (mid, b) if ok(mid) else (a, mid)
            far[n] = a
    corners = list(itertools.product(*zip(lo_t, hi_t))) if len(items) <= 10 else \
        [lo_t, hi_t]
    if not all(_lambda_min(r, pairs, np.array(c)) >= delta for c in corners):
        a, b = 0.0, 1.0
        for _ in range(50):
            mid = 0.5 * (a + b)
            if all(_lambda_min(r, pairs, t0 + mid * (np.array(c) - t0)) >= delta
                   for c in corners):
                a = mid
            else:
                b = mid
        lo_t, hi_t = t0 + a * (lo_t - t0), t0 + a * (hi_t - t0)
    notes = []
    for n, it in enumerate(items):
        lo_s, hi_s = sorted((lo_t[n] / rho[n], hi_t[n] / rho[n]))
        lo_s, hi_s = max(lo_s, it[2]), min(hi_s, it[3])
        changed = not (math.isclose(lo_s, it[2]) and math.isclose(hi_s, it[3]))
        notes.append(f'bounds tightened from [{it[2]:g}, {it[3]:g}] to [{lo_s:.4g}, '
                     f'{hi_s:.4g}] to keep K positive definite (coupling '
                     f'{rho[n]:+.3g} sqrt(K_ii K_jj) as given)' if changed else '')
        it[2], it[3] = lo_s, hi_s
    return notes


def resolve_parameters(station, specs, source='<targets>'):
    """
    Check parameter names against ``station``; return a tuple of :class:`Parameter`.

    ``specs`` is a sequence of ``(name, bounds or None, initial or None)``. The
    bounds of coupling factors (``stiffness:MODULE:DOF1,DOF2``) are tightened so
    that the interface stiffness stays positive definite everywhere within them
    (:attr:`Parameter.note` says so).

    Raises
    ------
    ModelError
        An unknown or ambiguous name, bad bounds or initial value, a zero
        coupling, no parameters.

    """
    rows, seen = [], set()
    modules = {m.name: m for m in station.modules + tuple(station.vehicles)}

    def where_of(name):
        return Location(source, f"parameter '{name}'")

    for name, bounds, initial in specs:
        where = where_of(name)
        if name in seen:
            raise where.error('name', 'given twice')
        seen.add(name)
        parts = name.split(':')
        kind = parts[0]
        if kind not in KINDS or len(parts) not in (2, 3) or not parts[1] or \
                (kind == 'mass' and len(parts) != 2):
            raise where.error('name', _UNKNOWN)
        target = parts[1]
        sub = parts[2] if len(parts) == 3 else None
        if kind == 'stiffness':
            if target not in modules or modules[target].parent is None:
                raise where.error('name', f"unknown secondary module '{target}' "
                                          '(only modules and vehicles with an interface)')
            members = (target,)
            if sub is not None:
                dofs = [d.strip() for d in sub.split(',')]
                if len(dofs) > 2 or any(d not in DOF_NAMES for d in dofs):
                    raise where.error('name', f"unknown DOF '{sub}' (x y z rx ry rz, or "
                                              'two of them for a coupling: x,ry)')
                if len(dofs) == 2:
                    i, j = sorted(DOF_NAMES.index(d) for d in dofs)
                    if i == j:
                        raise where.error('name', f"coupling '{sub}' of a DOF with itself "
                                                  f'(use stiffness:{target}:{dofs[0]})')
                    sub = (i, j)
                else:
                    sub = DOF_NAMES.index(dofs[0])
        elif kind == 'mass':
            members = _select(station, target, ('module', 'vehicle', 'appendage'), where)
            if not members:
                raise where.error('name', f"no module, vehicle, appendage or group '{target}'")
        else:
            members = _select(station, target, ('appendage',), where)
            if not members:
                raise where.error('name', f"no appendage or appendage group '{target}'")
            apps = [station.component(n) for n in members]
            if kind == 'frequency' and sub is not None:
                try:
                    sub = int(sub) - 1
                except ValueError:
                    raise where.error('name', f"mode '{parts[2]}' is not a number") \
                        from None
                for app in apps:
                    if not 0 <= sub < app.mode_count:
                        raise where.error('name', f"appendage '{app.name}' has no mode "
                                                  f'{sub + 1}')
            if kind == 'beam':
                from .beam import BEAM_KEYS
                numeric = sorted(BEAM_KEYS - {'elements', 'mode_count', 'labels', 'nodes',
                                              'frequency_scale', 'mass_moments_per_length',
                                              'tip_inertia'})
                if sub not in numeric:
                    fields = ', '.join(numeric)
                    raise where.error('name', 'expected beam:NAME:FIELD with FIELD one '
                                              f'of {fields}')
                raw_apps = {a['name']: a for a in station.raw.get('appendages') or []}
                for n in members:
                    beam = raw_apps[n].get('beam')
                    if not isinstance(beam, dict) or beam.get(sub) is None:
                        raise where.error('name', f"appendage '{n}' has no beam.{sub}")
        lo, hi = bounds if bounds is not None else DEFAULT_BOUNDS
        x0 = 1.0 if initial is None else initial
        if not lo <= x0 <= hi:
            raise where.error('initial', f'{x0:g} is outside the bounds [{lo:g}, {hi:g}]')
        rows.append([name, kind, target, sub, x0, lo, hi, members, ''])
    if not rows:
        raise Location(source).error('parameters', 'no parameters to fit (give them in the '
                                                   'targets file or with --params)')
    # Coupling factors: bounds that keep each interface positive definite.
    by_module = {}
    for row in rows:
        if row[1] == 'stiffness' and isinstance(row[3], tuple):
            by_module.setdefault(row[2], []).append(row)
    for module, group in by_module.items():
        items = [[r[0], r[3], r[5], r[6], r[4]] for r in group]
        notes = _coupling_bounds(station, modules[module], items, where_of)
        for r, it, note in zip(group, items, notes):
            r[5], r[6], r[8] = it[2], it[3], note
    return tuple(Parameter(name, kind, target, sub, x0, lo, hi, members, note)
                 for name, kind, target, sub, x0, lo, hi, members, note in rows)


def _explicit_appendage(entry, app):
    """Return an ``fe:`` appendage entry written out with its computed (parsed) data."""
    out = {k: v for k, v in entry.items() if k != 'fe'}
    inertia = app.inertia
    out['mass'] = float(app.mass)
    out['center_of_mass'] = [float(v) for v in app.center_of_mass]
    out['inertia'] = [float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]),
                      float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])]
    modes = {'frequencies_hz': [float(f) for f in app.frequencies_hz],
             'modal_masses': [float(m) for m in app.modal_masses],
             'participation': [[float(v) for v in row] for row in app.participation],
             'labels': list(app.labels)}
    if app.damping_ratios is not None:
        modes['damping_ratios'] = [float(z) for z in app.damping_ratios]
    out['modes'] = modes
    if app.nodes:
        out['nodes'] = [{'name': nd.name, 'position': [float(v) for v in nd.position],
                         'shapes': [[float(v) for v in row] for row in nd.shapes]}
                        for nd in app.nodes]
    return out


def _scale_mass(entry, s, appendage):
    """Scale the rigid mass properties of a module, vehicle or appendage entry in place."""
    if appendage and 'beam' in entry:
        beam = entry['beam']
        for key in _BEAM_MASS_FIELDS + _BEAM_STIFFNESS_FIELDS:
            if beam.get(key) is not None:
                beam[key] = float(beam[key]) * s
        for key in _BEAM_MASS_LISTS:
            if beam.get(key) is not None:
                beam[key] = [float(v) * s for v in beam[key]]
        return
    entry['mass'] = float(entry['mass']) * s
    entry['inertia'] = [float(v) * s for v in entry['inertia']]
    if not appendage:
        return
    root = math.sqrt(s)
    modes = entry['modes']
    modes['participation'] = [[float(v) * root for v in row] for row in modes['participation']]
    for nd in entry.get('nodes') or []:
        nd['shapes'] = [[float(v) / root for v in row] for row in nd['shapes']]


def _scale_frequency(entry, n, sub, s):
    """Scale the cantilever frequencies (all, or mode ``sub``) of an appendage entry."""
    idx = range(n) if sub is None else [sub]
    if 'beam' in entry:
        scale = entry['beam'].get('frequency_scale', 1.0)
        scale = list(scale) if isinstance(scale, list) else [float(scale)] * n
        for i in idx:
            scale[i] = float(scale[i]) * s
        entry['beam']['frequency_scale'] = scale
    else:
        freqs = list(entry['modes']['frequencies_hz'])
        for i in idx:
            freqs[i] = float(freqs[i]) * s
        entry['modes']['frequencies_hz'] = freqs


def _scale_stiffness(itf, sub, s):
    """Scale an interface stiffness in place: whole (None), one DOF (int), a coupling."""
    k = np.array(itf['stiffness'], dtype=float)
    diagonal = k.ndim == 1
    if diagonal:
        k = np.diag(k)
    if isinstance(sub, tuple):
        i, j = sub
        if k[i, j] == 0.0:
            raise CalibrationError(f'the coupling K[{DOF_NAMES[i]}][{DOF_NAMES[j]}] is 0: a '
                                   'scale factor cannot create it')
        k[i, j] *= s
        k[j, i] = k[i, j]
        diagonal = False
    else:
        d = np.full(6, math.sqrt(s)) if sub is None else np.ones(6)
        if sub is not None:
            d[sub] = math.sqrt(s)
        k = d[:, None] * k * d[None, :]
    itf['stiffness'] = [float(v) for v in np.diag(k)] if diagonal else \
        [[float(v) for v in row] for row in k]


def coupling_interval(stiffness, dofs):
    """
    Return the scale factors of coupling ``dofs`` = (i, j) that keep ``stiffness`` PSD.

    The other entries are held; the interval ``(lower, upper)`` of positive factors
    (``lower`` may be 0, i.e. any factor down to 0 is admissible).
    """
    k = np.array(stiffness, dtype=float)
    k = np.diag(k) if k.ndim == 1 else k
    i, j = dofs
    if k[i, j] == 0.0:
        return (0.0, math.inf)
    r, keep = _normalised_stiffness(k)
    pos = {int(d): n for n, d in enumerate(keep)}
    pair = [(pos[i], pos[j])]
    rho = r[pos[i], pos[j]]

    def ok(t):
        return _lambda_min(r, pair, [t]) >= -1e-12

    ends = []
    for far in (0.0, math.copysign(1.0, rho)):
        if ok(far):
            ends.append(far / rho)
            continue
        a, b = rho, far
        for _ in range(60):
            mid = 0.5 * (a + b)
            a, b = (mid, b) if ok(mid) else (a, mid)
        ends.append(a / rho)
    return (max(ends[0], 0.0), ends[1])


def apply_parameters(raw, station, parameters, values):
    """
    Return a deep copy of model data ``raw`` with the scale factors applied.

    ``parameters`` come from :func:`resolve_parameters` on ``station`` (the model
    ``raw`` describes); the scale factors are those of the module docstring.

    Raises
    ------
    CalibrationError
        A coupling factor that makes an interface stiffness indefinite (the
        message names the parameter, the value and the admissible interval).

    """
    data = copy.deepcopy(raw)
    index = {}
    for key in ('modules', 'vehicles', 'appendages'):
        for i, comp in enumerate(data.get(key) or []):
            index[comp['name']] = (key, i)
    # An fe: appendage whose modes are scaled is written out with its computed modes.
    for par in parameters:
        if par.kind in ('frequency', 'mass'):
            for name in par.members:
                key, i = index[name]
                if key == 'appendages' and 'fe' in data[key][i]:
                    data[key][i] = _explicit_appendage(data[key][i], station.component(name))
    coupled = {}
    for par, s in zip(parameters, values):
        s = float(s)
        if par.kind == 'stiffness':
            key, i = index[par.target]
            itf = data[key][i]['interface']
            try:
                _scale_stiffness(itf, par.sub, s)
            except CalibrationError as exc:
                raise CalibrationError(f"parameter '{par.name}': {exc}") from None
            if isinstance(par.sub, tuple):
                coupled.setdefault(par.target, []).append((par, s))
            continue
        for name in par.members:
            key, i = index[name]
            entry = data[key][i]
            if par.kind == 'mass':
                _scale_mass(entry, s, key == 'appendages')
            elif par.kind == 'beam':
                entry['beam'][par.sub] = float(entry['beam'][par.sub]) * s
            else:
                _scale_frequency(entry, station.component(name).mode_count, par.sub, s)
    for module, pars in coupled.items():
        key, i = index[module]
        k = np.array(data[key][i]['interface']['stiffness'], dtype=float)
        r, _ = _normalised_stiffness(k)
        lam = float(np.linalg.eigvalsh(r)[0])
        if lam < -1e-12:
            par, s = pars[-1]
            lo, hi = coupling_interval(_k_without(k, par.sub, s), par.sub)
            listed = ', '.join(f'{p.name} = {v:.6g}' for p, v in pars)
            raise CalibrationError(f"{listed}: the interface stiffness of '{module}' would be "
                                   f'indefinite (smallest eigenvalue of the normalised '
                                   f'stiffness {lam:.3g}); with the other values held, '
                                   f"'{par.name}' must lie in [{lo:.6g}, {hi:.6g}]")
    return data


def _k_without(k, dofs, s):
    """Return ``k`` with coupling ``dofs`` divided by ``s`` (the value before the factor)."""
    k = k.copy()
    i, j = dofs
    k[i, j] /= s
    k[j, i] = k[i, j]
    return k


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
    from .station_frames import station_frames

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
    n_elastic = station.dof - 6
    highest = max(t.mode for t in tlist)
    if targets.pairing == 'mac':
        # Mode numbers only label the targets: the candidates are the lowest modes.
        if len(tlist) > n_elastic:
            raise CalibrationError(f'{targets.source}: {len(tlist)} targets, the model '
                                   f'{station.source} has at most {n_elastic} elastic modes')
        highest = min(highest, n_elastic)
    if highest > n_elastic:
        raise CalibrationError(f'{targets.source}: target mode {highest} asked, the model '
                               f'{station.source} has at most {n_elastic} elastic modes')
    n_elastic = _elastic_count(station)
    if targets.pairing == 'mac':
        highest = min(highest, n_elastic)
    ev = _Evaluator(station.raw, station, params, min(n_elastic, highest + max(10, highest // 4)))
    if highest > n_elastic:
        raise CalibrationError(f'{targets.source}: target mode {highest} asked, the model '
                               f'{station.source} has {ev.count} elastic modes')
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
