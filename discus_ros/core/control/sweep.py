r"""
Control-structure interaction: a loop's gain swept, and its margins at the actuator.

:func:`gain_sweep` scales one loop (:func:`~discus_ros.core.control.loop.controller_of`:
its output, or an attitude law's bandwidth) over a list of factors, the other loops at their
own gains, and solves the closed-loop modes at each (:func:`closed_loop_modes`). It follows
the lowest elastic modes and the controlled rigid-body modes through the sweep (each
closed-loop mode by the open-loop mode it continues, :attr:`ClosedLoopMode.open_loop_mode`)
and finds the first factor at which the loop goes unstable, refined by bisection between the
grid points around it, and which mode goes.

:func:`loop_margins` breaks the loop at each of its actuator's wrench components in turn
(the loop's other channels and the other loops closed) and gives python-control's gain and
phase margins of that loop transfer :math:`L_i(i\omega)`, from the frequency response of the
plant (:meth:`~discus_ros.core.plant.Plant.frequency_response`, modal form) and of the
controller on a frequency grid dense around every mode. Convention: the loops are positive
feedback (*w* = the controller's output is the applied wrench), so the loop transfer with
unit negative feedback is :math:`L = -K P` (closing the other channels first). Of the
crossings of the negative real axis, the nearest above 1 is the gain margin (the loop goes
unstable when that channel's gain is multiplied by it), the nearest below 1 the lower gain
margin (a conditionally stable loop: an integral on the rigid-body double integrator).
"""

from dataclasses import dataclass, field
import math

import numpy as np

from .loop import closed_loop_plant, ClosedLoop, controller_of
from .modes import closed_loop_modes
from ..errors import InputError

__all__ = ['ChannelMargin', 'GainSweep', 'gain_sweep', 'loop_margins', 'parse_factors']

#: Relative width of the bracket the first unstable factor is refined to.
REFINE_RTOL = 1.0e-4
#: Points per decade of the margins' frequency grid, and per mode half-power band.
GRID_PER_DECADE = 400
GRID_PER_MODE = 9
#: Most factors of one sweep.
MAX_FACTORS = 10000


def parse_factors(text):
    """
    Return the factors of ``LOW:HIGH:COUNT`` (log-spaced, both ends) or ``F1,F2,...``.

    Raises
    ------
    InputError
        Not that form, a factor not finite and > 0, fewer than 1 or more than
        :data:`MAX_FACTORS` factors.

    """
    text = str(text).strip()
    try:
        if ':' in text:
            low, high, count = text.split(':')
            low, high, count = float(low), float(high), int(count)
            if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high
                    and 2 <= count <= MAX_FACTORS):
                raise ValueError
            return np.geomspace(low, high, count)
        values = np.array([float(v) for v in text.split(',')])
    except ValueError:
        raise InputError(f'--gain-factor {text!r}: expected LOW:HIGH:COUNT (0 < LOW < HIGH, '
                         f'2 <= COUNT <= {MAX_FACTORS}) or F1,F2,... (each > 0)') from None
    if not values.size or values.size > MAX_FACTORS or not np.all(np.isfinite(values)) \
            or np.any(values <= 0):
        raise InputError(f'--gain-factor {text!r}: every factor must be a finite number > 0')
    return np.sort(values)


@dataclass
class GainSweep:
    """
    What :func:`gain_sweep` found.

    Attributes
    ----------
    loop : str
        The loop swept.
    scale : str
        ``'gain'`` or ``'bandwidth'``.
    factors : ndarray (F,)
        The factors.
    results : list of ClosedLoopModes
        The closed-loop modes at each factor.
    tracked : list of str
        The modes followed: ``'mode <k>'`` (elastic, open-loop numbering) and the
        rigid-body motions (``Rigid-body rotation about x``, ...).
    labels : list of str
        Their descriptions (open-loop names).
    eigenvalues : ndarray (F, T) complex
        Each tracked mode's eigenvalue at each factor (NaN where none continues it).
    first_unstable : dict or None
        ``factor`` (refined), ``grid_factor`` (the first unstable grid factor),
        ``mode`` (description), ``open_loop_mode``, ``frequency_hz``, ``growth_rate``
        (1/s); None if stable over the whole sweep.
    unstable_factors : ndarray (F,) bool
        Whether the closed loop is unstable at each factor.

    """

    loop: str
    scale: str
    factors: np.ndarray
    results: list
    tracked: list
    labels: list
    eigenvalues: np.ndarray
    first_unstable: object = None
    unstable_factors: np.ndarray = field(default=None)
    margins: list = field(default_factory=list)

    @property
    def damping_ratios(self):
        """Return (F, T) damping ratios of the tracked modes (NaN where untracked)."""
        lam = self.eigenvalues
        with np.errstate(invalid='ignore', divide='ignore'):
            return -lam.real / np.abs(lam)

    @property
    def frequencies_hz(self):
        """Return (F, T) natural frequencies |lambda| / 2 pi of the tracked modes (Hz)."""
        return np.abs(self.eigenvalues) / (2.0 * np.pi)

    def to_dict(self):
        """Return the ``discus csi --json`` document."""
        def num(v):
            return None if not np.isfinite(v) else float(v)
        return {
            'loop': self.loop, 'scale': self.scale,
            'factors': [float(f) for f in self.factors],
            'stable': [not bool(u) for u in self.unstable_factors],
            'first_unstable': self.first_unstable,
            'tracked': [{'mode': t, 'description': d,
                         'damping_ratio': [num(z) for z in self.damping_ratios[:, j]],
                         'frequency_hz': [num(f) for f in self.frequencies_hz[:, j]]}
                        for j, (t, d) in enumerate(zip(self.tracked, self.labels))],
            'margins': [m.to_dict() for m in self.margins],
        }


@dataclass(frozen=True)
class ChannelMargin:
    r"""
    The margins of a loop broken at one wrench component of its actuator.

    Attributes
    ----------
    channel : str
        ``FRAME.COMPONENT``.
    gain_margin : float
        The smallest factor > 1 on the channel's gain at which :math:`L` crosses -1: the
        loop goes unstable there (inf: none).
    lower_gain_margin : float
        The largest factor < 1 at which it crosses (0: none): a conditionally stable loop
        (an integral on the rigid-body double integrator) goes unstable below it.
    phase_margin_deg : float
        The phase margin at the gain crossover nearest (deg; inf: no gain crossover).
    phase_crossover_hz, gain_crossover_hz : float
        The frequencies of :attr:`gain_margin` and of the phase margin (Hz; NaN: none).
    stability_margin : float
        Smallest distance of :math:`L(i\omega)` to -1.

    """

    channel: str
    gain_margin: float
    lower_gain_margin: float
    phase_margin_deg: float
    phase_crossover_hz: float
    gain_crossover_hz: float
    stability_margin: float

    @property
    def gain_margin_db(self):
        """Return the gain margin in dB."""
        return 20.0 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf

    def to_dict(self):
        """Return the margin as plain numbers (None for infinite or missing)."""
        def num(v):
            return float(v) if np.isfinite(v) else None
        return {'channel': self.channel, 'gain_margin': num(self.gain_margin),
                'gain_margin_db': num(self.gain_margin_db),
                'lower_gain_margin': num(self.lower_gain_margin),
                'phase_margin_deg': num(self.phase_margin_deg),
                'phase_crossover_hz': num(self.phase_crossover_hz),
                'gain_crossover_hz': num(self.gain_crossover_hz),
                'stability_margin': num(self.stability_margin)}


def _track(results, count, extra=()):
    """Return (tracked keys, labels, eigenvalues (F, T)) of the lowest elastic and rigid modes."""
    rigid = []
    for res in results:
        for m in res.modes:
            if m.kind == 'rigid' and m.description not in rigid:
                rigid.append(m.description)
    rigid.sort()
    elastic = list(range(1, count + 1)) + [k for k in extra if k and k > count]
    keys = rigid + [f'mode {k}' for k in elastic]
    lam = np.full((len(results), len(keys)), np.nan + 0j)
    labels = list(rigid) + [''] * len(elastic)
    for i, res in enumerate(results):
        best = {}
        for m in res.modes:
            key = m.description if m.kind == 'rigid' else (
                f'mode {m.open_loop_mode}' if m.open_loop_mode is not None else None)
            if key is None or key not in keys:
                continue
            # An elastic mode: its closest continuation. A rigid-body motion: the slowest
            # oscillating mode named so, else the slowest (an integral's real mode, or an
            # overdamped pair's slow one; a fast mode named by its rigid-body share is
            # another mode).
            score = (-m.mac, m.damping_ratio) if m.kind != 'rigid' else (
                m.eigenvalue.imag <= 0.0, m.frequency_hz)
            if key not in best or score < best[key][0]:
                best[key] = (score, m)
        for key, (_, m) in best.items():
            j = keys.index(key)
            lam[i, j] = m.eigenvalue
            if not labels[j]:
                labels[j] = m.description
    return keys, labels, lam


def gain_sweep(rm, loop_name, factors, scale='gain', track=6, refine=True, loop=None):
    """
    Sweep the factor of loop ``loop_name``; return a :class:`GainSweep` (module docstring).

    Parameters
    ----------
    rm : ResponseModel
        The response model.
    loop_name : str
        A loop of the model, active in this configuration.
    factors : array_like
        The factors (> 0), ascending.
    scale : {'gain', 'bandwidth'}
        What the factor scales.
    track : int
        Number of lowest elastic modes followed.
    refine : bool
        Refine the first unstable factor by bisection to :data:`REFINE_RTOL`.
    loop : ClosedLoop, optional
        The closed loop at the model's gains (its signal maps are reused).

    """
    base = loop if loop is not None else ClosedLoop(rm)
    names = [lp.name for lp in base.loops]
    if loop_name not in names:
        known = ', '.join(lp.name for lp in base.all_loops) or 'none'
        raise InputError(f'--loop {loop_name!r}: not a loop active in this configuration '
                         f'(loops: {known})')
    factors = np.asarray(factors, dtype=float)
    if factors.ndim != 1 or not factors.size or np.any(~np.isfinite(factors)) or \
            np.any(factors <= 0):
        raise InputError('gain factors must be finite numbers > 0')

    def at(f):
        return closed_loop_modes(rm, loop=base.rescaled({loop_name: float(f)}, scale))

    results = [at(f) for f in factors]
    unstable = np.array([not r.stable for r in results])
    first = None
    if unstable.any():
        i = int(np.argmax(unstable))
        lo = factors[i - 1] if i > 0 else 0.0
        hi = factors[i]
        bad = results[i]
        while refine and i > 0 and hi - lo > REFINE_RTOL * hi:
            mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
            res = at(mid)
            if res.stable:
                lo = mid
            else:
                hi, bad = mid, res
        worst = max(bad.unstable, key=lambda m: m.eigenvalue.real)
        first = {'factor': float(hi), 'grid_factor': float(factors[i]),
                 'stable_below': float(lo) if i > 0 else None,
                 'mode': worst.description, 'open_loop_mode': worst.open_loop_mode,
                 'frequency_hz': float(worst.frequency_hz),
                 'growth_rate': float(worst.eigenvalue.real)}
    extra = () if first is None else (first['open_loop_mode'],)
    keys, labels, lam = _track(results, int(track), extra)
    return GainSweep(loop_name, scale, factors, results, keys, labels, lam, first, unstable)


# ---------------------------------------------------------------------------- margins

def _frequency_grid(rm):
    """Return a grid (rad/s) from far below the lowest mode to far above the highest."""
    omega = rm.omega_rad_s[rm.omega_rad_s > 0]
    if not omega.size:
        lo, hi = 1e-3, 1e2
    else:
        lo, hi = omega.min() / 1e3, omega.max() * 10.0
    decades = math.log10(hi / lo)
    grid = [np.geomspace(lo, hi, int(decades * GRID_PER_DECADE) + 1)]
    zeta = rm.damping[rm.omega_rad_s > 0] / (2.0 * np.maximum(omega, 1e-300))
    band = np.maximum(zeta, 1e-4)
    offsets = np.linspace(-2.0, 2.0, GRID_PER_MODE)
    grid.append((omega[:, None] * (1.0 + band[:, None] * offsets[None, :])).ravel())
    out = np.unique(np.concatenate(grid))
    return out[out > 0]


def loop_margins(rm, loop_name, loop=None, factor=1.0, scale='gain'):
    """
    Return a :class:`ChannelMargin` per actuator wrench component of loop ``loop_name``.

    The loop at ``factor`` (:func:`~discus_ros.core.control.loop.controller_of`), the other
    loops closed at their own gains. The margins say where the loop goes unstable when the
    closed loop at ``factor`` is stable (:func:`closed_loop_modes`). Needs python-control
    (imported here).
    """
    try:
        import control
    except ImportError:
        raise InputError('margins need python-control (pip install control)') from None
    base = loop if loop is not None else ClosedLoop(rm)
    mine = [lp for lp in base.loops if lp.name == loop_name]
    if not mine:
        raise InputError(f'--loop {loop_name!r}: not a loop active in this configuration')
    k = controller_of(mine[0], rm, factor, scale)
    others = [lp for lp in base.loops if lp.name != loop_name]
    omega = _frequency_grid(rm)
    if others:
        pl = closed_loop_plant(rm, list(k.outputs), list(k.inputs), loops=others)
        ps = control.ss(pl.A, pl.B, pl.C, pl.D)
        p_resp = np.moveaxis(np.asarray(control.frequency_response(ps, omega).complex), -1, 0)
    else:
        from ..plant import plant
        pl = plant(rm, list(k.outputs), list(k.inputs))
        p_resp = pl.frequency_response(omega / (2.0 * np.pi)).response    # (F, p, m)
    p_resp = p_resp.reshape(len(omega), len(k.inputs), len(k.outputs))
    nc = k.A.shape[0]
    s = 1j * omega
    if nc:
        k_resp = np.array([k.C @ np.linalg.solve(si * np.eye(nc) - k.A, k.B) + k.D
                           for si in s])
    else:
        k_resp = np.broadcast_to(k.D, (len(omega),) + k.D.shape)
    h = k_resp @ p_resp                                            # (F, m, m): u -> w
    m = h.shape[1]
    # A channel whose loop transfer is rounding next to the others' carries no loop.
    size = float(np.abs(h).max()) if h.size else 0.0
    out = []
    for i in range(m):
        rest = [j for j in range(m) if j != i]
        if rest:
            h_oo = h[:, rest][:, :, rest]
            h_oi = h[:, rest, i][:, :, None]
            h_io = h[:, i, rest][:, None, :]
            closed = np.linalg.solve(np.eye(m - 1) - h_oo, h_oi)
            hi = h[:, i, i] + (h_io @ closed)[:, 0, 0]
        else:
            hi = h[:, 0, 0]
        ell = -hi
        if not np.abs(ell).max() > 1e-12 * size:
            out.append(ChannelMargin(k.output_names[i], math.inf, 0.0, math.inf, math.nan,
                                     math.nan, 1.0))
            continue
        mag, phase = np.abs(ell), np.unwrap(np.angle(ell)) * 180.0 / math.pi
        gms, pms, sms, w180, wc, _ = control.stability_margins((mag, phase, omega),
                                                               returnall=True)
        gms, w180 = np.atleast_1d(gms), np.atleast_1d(w180)
        up, low = gms > 1.0, gms < 1.0
        upper = int(np.argmin(np.where(up, gms, np.inf))) if up.any() else None
        lower = float(gms[low].max()) if low.any() else 0.0
        pms, wc = np.atleast_1d(pms), np.atleast_1d(wc)
        p = int(np.argmin(np.abs(pms))) if pms.size else None
        out.append(ChannelMargin(
            k.output_names[i], float(gms[upper]) if upper is not None else math.inf, lower,
            float(pms[p]) if p is not None else math.inf,
            _hz(w180[upper]) if upper is not None else math.nan,
            _hz(wc[p]) if p is not None else math.nan,
            float(np.min(sms)) if np.size(sms) else math.inf))
    return out


def _hz(w):
    w = float(w)
    return w / (2.0 * math.pi) if np.isfinite(w) else math.nan
