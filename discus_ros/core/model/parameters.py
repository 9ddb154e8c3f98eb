r"""
Model parameters: the scale factors a calibration fits and a campaign disperses.

Every parameter is a scale factor :math:`s` (1 = the model as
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
* ``control:LOOP`` -- the output of a control loop (docs/model-format.md, "Control"): an
  attitude law's three gains together, a linear controller's output (its ``gain``);
  ``control:LOOP:kp`` (``kd``, ``ki``) -- one gain vector of an attitude law,
  ``control:LOOP:gain`` -- the loop's ``gain`` factor.

:func:`resolve_parameters` turns names into :class:`Parameter` (members, bounds);
:func:`apply_parameters` writes the scaled raw model. Used by
:func:`discus_ros.core.calibration.fit.calibrate` and the campaigns (``discus_ros.campaign``).
"""

import copy
from dataclasses import dataclass
import itertools
import math

import numpy as np

from ..errors import CalibrationError
from ..inputs import Location

DOF_NAMES = ('x', 'y', 'z', 'rx', 'ry', 'rz')
DEFAULT_BOUNDS = (0.1, 10.0)
KINDS = ('stiffness', 'frequency', 'mass', 'beam', 'control')
#: The gains a ``control:LOOP:FIELD`` parameter scales.
CONTROL_FIELDS = ('kp', 'kd', 'ki', 'gain')
#: Smallest eigenvalue of the normalised interface stiffness kept by the coupling bounds.
COUPLING_MARGIN = 1e-3
_BEAM_MASS_FIELDS = ('mass_per_length', 'tip_mass')
_BEAM_MASS_LISTS = ('mass_moments_per_length', 'tip_inertia')
_BEAM_STIFFNESS_FIELDS = ('EI_in_plane', 'EI_out_of_plane', 'GJ', 'EA')


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter: a scale factor with bounds."""

    name: str
    kind: str                 # 'stiffness', 'frequency', 'mass', 'beam' or 'control'
    target: str               # module, vehicle, appendage, group or control loop name
    sub: object               # DOF index, (i, j) coupling, mode index (0-based), field, None
    initial: float = 1.0
    lower: float = DEFAULT_BOUNDS[0]
    upper: float = DEFAULT_BOUNDS[1]
    members: tuple = ()       # the components it scales
    note: str = ''            # e.g. bounds tightened to keep K positive definite


_UNKNOWN = ('unknown parameter (expected stiffness:MODULE[:DOF[,DOF2]], '
            'frequency:APPENDAGE_OR_GROUP[:MODE], mass:COMPONENT_OR_GROUP, '
            'beam:APPENDAGE_OR_GROUP:FIELD or control:LOOP[:kp|kd|ki|gain])')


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
        members, sub = _TARGETS[kind](station, modules, target, sub, where)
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


def _stiffness_target(station, modules, target, sub, where):
    """Check ``stiffness:MODULE[:DOF[,DOF]]``; return ((module,), DOF index, pair or None)."""
    if target not in modules or modules[target].parent is None:
        raise where.error('name', f"unknown secondary module '{target}' "
                                  '(only modules and vehicles with an interface)')
    if sub is None:
        return (target,), None
    dofs = [d.strip() for d in sub.split(',')]
    if len(dofs) > 2 or any(d not in DOF_NAMES for d in dofs):
        raise where.error('name', f"unknown DOF '{sub}' (x y z rx ry rz, or "
                                  'two of them for a coupling: x,ry)')
    if len(dofs) == 1:
        return (target,), DOF_NAMES.index(dofs[0])
    i, j = sorted(DOF_NAMES.index(d) for d in dofs)
    if i == j:
        raise where.error('name', f"coupling '{sub}' of a DOF with itself "
                                  f'(use stiffness:{target}:{dofs[0]})')
    return (target,), (i, j)


def _mass_target(station, modules, target, sub, where):
    """Check ``mass:NAME`` (a module, vehicle, appendage or group); return (members, None)."""
    members = _select(station, target, ('module', 'vehicle', 'appendage'), where)
    if not members:
        raise where.error('name', f"no module, vehicle, appendage or group '{target}'")
    return members, sub


def _appendages(station, target, where):
    members = _select(station, target, ('appendage',), where)
    if not members:
        raise where.error('name', f"no appendage or appendage group '{target}'")
    return members


def _frequency_target(station, modules, target, sub, where):
    """Check ``frequency:APPENDAGE[:MODE]``; return (members, mode index or None)."""
    members = _appendages(station, target, where)
    if sub is None:
        return members, None
    try:
        mode = int(sub) - 1
    except ValueError:
        raise where.error('name', f"mode '{sub}' is not a number") from None
    for app in (station.component(n) for n in members):
        if not 0 <= mode < app.mode_count:
            raise where.error('name', f"appendage '{app.name}' has no mode {mode + 1}")
    return members, mode


def _beam_target(station, modules, target, sub, where):
    """Check ``beam:APPENDAGE:FIELD`` (a numeric beam field it has); return (members, FIELD)."""
    from .beam import BEAM_KEYS
    members = _appendages(station, target, where)
    numeric = sorted(BEAM_KEYS - {'elements', 'mode_count', 'labels', 'nodes',
                                  'frequency_scale', 'mass_moments_per_length',
                                  'tip_inertia'})
    if sub not in numeric:
        fields = ', '.join(numeric)
        raise where.error('name', f'expected beam:NAME:FIELD with FIELD one of {fields}')
    raw_apps = {a['name']: a for a in station.raw.get('appendages') or []}
    for n in members:
        beam = raw_apps[n].get('beam')
        if not isinstance(beam, dict) or beam.get(sub) is None:
            raise where.error('name', f"appendage '{n}' has no beam.{sub}")
    return members, sub


def _control_parameter(station, modules, target, sub, where):
    """Check ``control:LOOP[:FIELD]``; return ((loop,), FIELD or None)."""
    return _control_target(station, target, sub, where)


#: The check of each kind of parameter name: (station, modules, target, field, where) ->
#: (members, field).
_TARGETS = {'stiffness': _stiffness_target, 'frequency': _frequency_target,
            'mass': _mass_target, 'beam': _beam_target, 'control': _control_parameter}


def _control_target(station, loop_name, field, where):
    """Check a ``control:LOOP[:FIELD]`` parameter; return ((loop,), field or None)."""
    loops = {lp.name: lp for lp in getattr(station, 'control', ())}
    if loop_name not in loops:
        raise where.error('name', f"no control loop '{loop_name}' (loops: "
                                  + (', '.join(loops) or 'none') + ')')
    attitude = hasattr(loops[loop_name], 'kp')
    if field is not None and field not in (CONTROL_FIELDS if attitude else ('gain',)):
        allowed = ', '.join(CONTROL_FIELDS) if attitude else 'gain'
        raise where.error('name', f"loop '{loop_name}' has no gain '{field}' ({allowed})")
    if attitude and field == 'ki' and not loops[loop_name].ki.any():
        raise where.error('name', f"loop '{loop_name}' has no integral gain to scale (ki 0)")
    return (loop_name,), field


def _scale_control(entry, field, s):
    """Scale a control loop entry in place: its gains (all, or one field) or its gain."""
    attitude = 'controller' not in entry
    if field is None and attitude:
        fields = [f for f in ('kp', 'kd', 'ki') if f in entry]
    else:
        fields = [field or 'gain']
    for f in fields:
        value = entry.get(f, 1.0)
        entry[f] = ([float(v) * s for v in value] if isinstance(value, (list, tuple))
                    else float(value) * s)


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
    if app.internal_loads:
        out['internal_loads'] = [{'name': ld.name, 'quantity': ld.quantity,
                                  'modes': [float(v) for v in ld.coefficients]}
                                 for ld in app.internal_loads]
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
    # The frequencies kept, the stiffness scales with the mass: a load per unit of the
    # modal coordinate (whose shapes shrink by 1/root) grows by s / root.
    for ld in entry.get('internal_loads') or []:
        ld['modes'] = [float(v) * root for v in ld['modes']]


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
    # A frequency scaled is a modal stiffness scaled by s^2, the shape kept: a stiffness-based
    # internal load per unit of that modal coordinate scales with it.
    for ld in entry.get('internal_loads') or []:
        coefficients = [float(v) for v in ld['modes']]
        for i in idx:
            coefficients[i] *= s * s
        ld['modes'] = coefficients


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
    loops = {entry.get('name'): entry for entry in data.get('control') or []
             if isinstance(entry, dict)}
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
        if par.kind == 'control':
            _scale_control(loops[par.target], par.sub, s)
            continue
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


__all__ = ['CONTROL_FIELDS', 'COUPLING_MARGIN', 'DEFAULT_BOUNDS', 'DOF_NAMES', 'KINDS',
           'Parameter', 'apply_parameters', 'coupling_interval', 'resolve_parameters']
