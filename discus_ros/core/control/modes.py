r"""
Closed-loop modes: the eigenvalues of the station with its control loops.

The closed loop :math:`\dot X = A X` of :class:`~discus_ros.core.control.loop.ClosedLoop`
(structure, control stiffness and damping, controller states) is solved as a dense
eigenproblem. The rigid-body directions the loops neither see nor drive (the free
translations of an attitude loop: a pure torque moves no centre of mass, a rotation sensor
sees no translation) are split off first, exactly (they are decoupled both ways), and stay
rigid-body modes (:attr:`ClosedLoopModes.rigid_body_modes`).

Every other eigenvalue :math:`\lambda` (one per conjugate pair, :math:`\Im\lambda \ge 0`;
a real one is its own entry) is reported with its natural frequency
:math:`|\lambda| / 2\pi`, its damping ratio :math:`-\Re\lambda / |\lambda|` and a
description. The description comes from the mode's shape: its modal coordinates *y* (the
open-loop modes' amplitudes) weighted by energy, :math:`e_m = (|\lambda|^2 + \omega_m^2)
|y_m|^2` (kinetic plus strain energy of open-loop mode *m* in the closed-loop motion), give
the open-loop mode it continues (the largest :math:`e_m`; :attr:`ClosedLoopMode.mac` is its
share, the mass-weighted modal assurance criterion of the two shapes). A mode continuing the
rigid-body motion is named by the primary's motion (``Rigid-body rotation about x``); one
continuing an elastic mode by the paper's energy naming of its elastic shape
(:func:`~discus_ros.core.modes.naming.describe_modes` of the phase-aligned real shape).

Stability: every eigenvalue has :math:`\Re\lambda \le` a tolerance of rounding
(:data:`STABILITY_RTOL` of :math:`|\lambda|`, plus :data:`STABILITY_ATOL` of the largest
:math:`\omega_m^2`); eigenvalues within it are marginal (a rigid-body rotation with no
attitude gain, an undamped mode the loops do not touch).
"""

from dataclasses import dataclass, field

import numpy as np

from .loop import ClosedLoop
from ..modes import describe_modes

__all__ = ['ClosedLoopMode', 'ClosedLoopModes', 'STABILITY_ATOL', 'STABILITY_RTOL',
           'closed_loop_modes', 'free_rigid_directions']

#: An eigenvalue whose real part is below this fraction of its magnitude counts as marginal.
STABILITY_RTOL = 1.0e-9
#: ... or below this fraction of the largest omega^2 (the eigen-solution's rounding).
STABILITY_ATOL = 1.0e-12
#: Singular value (of the row-normalised couplings) below which a rigid direction is free.
FREE_RTOL = 1.0e-9
_AXES = 'xyz'


@dataclass(frozen=True)
class ClosedLoopMode:
    r"""
    One closed-loop mode (a conjugate pair, or a real eigenvalue).

    Attributes
    ----------
    eigenvalue : complex
        :math:`\lambda` (1/s), :math:`\Im \ge 0`.
    frequency_hz : float
        :math:`|\lambda| / 2\pi`.
    damping_ratio : float
        :math:`-\Re\lambda / |\lambda|` (negative: growing).
    description : str
        The name of its shape (module docstring).
    open_loop_mode : int or None
        The elastic mode (numbered from 1, ``discus modes``) it continues; None for the
        rigid-body motion or a controller state.
    mac : float
        The share of its energy in that open-loop mode (or in the rigid-body motion).
    kind : str
        ``'rigid'``, ``'mechanism'``, ``'elastic'`` or ``'controller'``.

    """

    eigenvalue: complex
    frequency_hz: float
    damping_ratio: float
    description: str
    open_loop_mode: object
    mac: float
    kind: str

    @property
    def stable_margin(self):
        r"""Return :math:`-\Re\lambda` (1/s)."""
        return -self.eigenvalue.real


@dataclass
class ClosedLoopModes:
    """
    The closed-loop modes of a station (:func:`closed_loop_modes`).

    Attributes
    ----------
    model : str
        The model's name.
    loops : tuple of str
        The loops closed.
    modes : list of ClosedLoopMode
        Sorted by frequency.
    rigid_body_modes : int
        Rigid-body directions the loops leave free (zero eigenvalues, not listed).
    stable : bool
        No eigenvalue with a real part beyond the rounding tolerance.
    tolerances : ndarray
        The tolerance of each mode's real part (1/s).

    """

    model: str
    loops: tuple
    modes: list
    rigid_body_modes: int
    stable: bool
    tolerances: np.ndarray = field(repr=False, default=None)

    @property
    def unstable(self):
        """Return the modes whose real part is positive beyond the tolerance."""
        return [m for m, t in zip(self.modes, self.tolerances) if m.eigenvalue.real > t]

    @property
    def marginal(self):
        """Return the modes whose real part is zero within the tolerance."""
        return [m for m, t in zip(self.modes, self.tolerances) if abs(m.eigenvalue.real) <= t]

    def verdict(self):
        """Return a one-line stability verdict."""
        bad = self.unstable
        if bad:
            worst = max(bad, key=lambda m: m.eigenvalue.real)
            return (f'UNSTABLE: {len(bad)} mode{"s" if len(bad) > 1 else ""} growing; the '
                    f'fastest {worst.description} at {worst.frequency_hz:.4g} Hz, '
                    f'Re = {worst.eigenvalue.real:.3g} 1/s (doubling in '
                    f'{np.log(2) / worst.eigenvalue.real:.3g} s)')
        marginal = self.marginal
        if marginal:
            return (f'stable, {len(marginal)} marginal (zero real part: undamped or a '
                    'rigid-body motion the loops do not hold)')
        return 'stable (every closed-loop mode decays)'

    def to_dict(self):
        """Return the ``closed_loop`` document of ``discus modes --closed-loop --json``."""
        return {
            'stable': bool(self.stable),
            'loops': list(self.loops),
            'rigid_body_modes': int(self.rigid_body_modes),
            'verdict': self.verdict(),
            'modes': [{
                'eigenvalue': [float(m.eigenvalue.real), float(m.eigenvalue.imag)],
                'frequency_hz': float(m.frequency_hz),
                'damping_ratio': float(m.damping_ratio),
                'description': m.description,
                'open_loop_mode': m.open_loop_mode,
                'mac': float(m.mac),
            } for m in self.modes],
        }


def free_rigid_directions(loop):
    """
    Return ``(free, coupled)``: orthonormal bases of the rigid-body coordinates (6, k).

    ``free`` spans the rigid-body modal coordinates no loop sees (:math:`C_q, C_v`) and no
    loop drives (:math:`G_m`), ``coupled`` the rest.
    """
    n6 = min(6, loop.model.rigid_body_modes)
    cq, cv = loop.signal_rows
    rows = np.vstack([cq[:, :n6], cv[:, :n6], loop.modal_input[:n6].T])
    norms = np.linalg.norm(rows, axis=1)
    rows = rows[norms > 0.0] / norms[norms > 0.0, None]
    if not rows.shape[0]:
        return np.eye(n6), np.zeros((n6, 0))
    _, s, vt = np.linalg.svd(rows)
    rank = int(np.sum(s > FREE_RTOL * max(s[0], 1e-300)))
    return vt[rank:].T, vt[:rank].T


def closed_loop_modes(rm, factors=None, scale='gain', loops=None, loop=None):
    """
    Return the :class:`ClosedLoopModes` of a response model with its loops closed.

    Parameters
    ----------
    rm : ResponseModel
        The response model (retained modes, damping).
    factors, scale, loops : optional
        As for :class:`~discus_ros.core.control.loop.ClosedLoop`.
    loop : ClosedLoop, optional
        A closed loop already built (the other options are then ignored).

    """
    cl = loop if loop is not None else ClosedLoop(rm, loops, factors, scale)
    n, nc = cl.n_modal, cl.n_controller
    n0 = rm.rigid_body_modes
    n6 = min(6, n0)
    free, coupled = free_rigid_directions(cl)
    # The reduced coordinates: coupled rigid directions, the other modes, per y and y'.
    k = coupled.shape[1]
    t = np.zeros((n, n - n6 + k))
    t[:n6, :k] = coupled
    t[n6:, k:] = np.eye(n - n6)
    m = t.shape[1]
    big = np.zeros((2 * n + nc, 2 * m + nc))
    big[:n, :m] = t
    big[n:2 * n, m:2 * m] = t
    big[2 * n:, 2 * m:] = np.eye(nc)
    a = big.T @ cl.A @ big
    lam, vec = np.linalg.eig(a) if a.size else (np.zeros(0, complex), np.zeros((0, 0)))
    y = t @ vec[:m]                                         # modal amplitudes (N, modes)
    scale_w2 = max(float(np.max(rm.omega_squared, initial=0.0)), 1.0)
    tol = STABILITY_RTOL * np.abs(lam) + STABILITY_ATOL * scale_w2
    keep = lam.imag >= -tol
    # A real eigenvalue shows once; of a pair, the one with Im > 0.
    keep &= ~((np.abs(lam.imag) <= tol) & (lam.imag < 0.0))
    lam, y, tol = lam[keep], y[:, keep], tol[keep]
    modes = _describe(rm, lam, y)
    order = sorted(range(len(modes)),
                   key=lambda i: (modes[i].frequency_hz, modes[i].damping_ratio))
    modes = [modes[i] for i in order]
    tol = tol[order] if len(order) else tol
    stable = not np.any(np.array([md.eigenvalue.real for md in modes]) > tol)
    return ClosedLoopModes(rm.station.name, tuple(lp.name for lp in cl.loops), modes,
                           free.shape[1], bool(stable), tol)


def _describe(rm, lam, y):
    """Return a :class:`ClosedLoopMode` per eigenvalue (unsorted)."""
    n0 = rm.rigid_body_modes
    n6 = min(6, n0)
    w2 = rm.omega_squared
    absl = np.abs(lam)
    energy = (absl[None, :] ** 2 + w2[:, None]) * np.abs(y) ** 2         # (N, modes)
    # A zero eigenvalue on a zero-frequency mode has no energy: its amplitudes name it.
    still = energy.sum(axis=0) == 0.0
    energy[:, still] = np.abs(y[:, still]) ** 2
    groups = np.vstack([energy[:n6].sum(axis=0), energy[n6:]])          # rigid, then each
    total = groups.sum(axis=0)
    try:
        open_desc = [d.description for d in rm.modes.descriptions()]
    except Exception:           # a description is a convenience, never a reason to fail
        open_desc = []
    elastic_shapes, elastic_index = [], []
    out = []
    for j, value in enumerate(lam):
        mag = float(absl[j])
        freq = mag / (2.0 * np.pi)
        zeta = float(-value.real / mag) if mag > 0.0 else 0.0
        if not total[j] > 0.0:
            out.append(ClosedLoopMode(complex(value), freq, zeta, 'Controller state', None,
                                      0.0, 'controller'))
            continue
        g = int(np.argmax(groups[:, j]))
        mac = float(groups[g, j] / total[j])
        if g == 0:
            out.append(ClosedLoopMode(complex(value), freq, zeta, 'Rigid-body motion', None,
                                      mac, 'rigid'))
            continue
        m = g - 1 + n6                                     # column in the basis
        if m < n0:
            out.append(ClosedLoopMode(complex(value), freq, zeta,
                                      f'Mechanism mode {m - n6 + 1}', None, mac, 'mechanism'))
            continue
        number = m - n0 + 1
        # The elastic part of the shape, phase-aligned on its largest amplitude.
        ye = y[n6:, j]
        big = ye[np.argmax(np.abs(ye))]
        real = (ye * np.conj(big) / abs(big)).real
        elastic_shapes.append(rm.basis[:, n6:] @ real)
        elastic_index.append(len(out))
        fallback = open_desc[number - 1] if number - 1 < len(open_desc) else f'Mode {number}'
        out.append(ClosedLoopMode(complex(value), freq, zeta, fallback, number, mac,
                                  'elastic'))
    out = _name_rigid(rm, out, y)
    if elastic_shapes:
        try:
            named = describe_modes(rm.system, np.array([out[i].frequency_hz
                                                        for i in elastic_index]),
                                   np.array(elastic_shapes).T)
        except Exception:       # the open-loop mode's name stays
            named = None
        if named is not None:
            for i, d in zip(elastic_index, named):
                if d.description:
                    mode = out[i]
                    out[i] = ClosedLoopMode(mode.eigenvalue, mode.frequency_hz,
                                            mode.damping_ratio, d.description,
                                            mode.open_loop_mode, mode.mac, mode.kind)
    return out


def _rigid_motion(rm, yr):
    """
    Return ``(kind, weights)`` of a rigid-body motion of modal amplitudes ``yr``.

    ``kind`` is ``'rotation'`` or ``'translation'`` (the larger kinetic energy of the whole
    station's motion, about its centre of mass, of the primary's phase-aligned motion);
    ``weights`` (3,) that energy per axis of the primary frame.
    """
    q0 = rm.basis[:6, :len(yr)] @ yr                        # the primary's motion (complex)
    big = q0[np.argmax(np.abs(q0))]
    v = (q0 * np.conj(big) / abs(big)).real if abs(big) > 0 else np.zeros(6)
    m6 = rm.system.mass[:6, :6]
    m6 = m6.toarray() if hasattr(m6, 'toarray') else np.asarray(m6)
    mass = m6[0, 0]
    c = np.array([m6[5, 1], m6[3, 2], m6[4, 0]]) / mass      # m6[3:, :3] = m [c]x
    d_com = v[:3] + np.cross(v[3:], c)
    i_c = m6[3:, 3:] - mass * (c @ c * np.eye(3) - np.outer(c, c))
    rot = np.diag(i_c) * v[3:] ** 2
    trans = mass * d_com ** 2
    if v[3:] @ i_c @ v[3:] >= trans.sum():
        return 'rotation', rot
    return 'translation', trans


def _name_rigid(rm, modes, amplitudes):
    """
    Name the rigid-body modes: ``Rigid-body rotation about x`` (or ``translation along``).

    Each mode is named by the axis holding most of its kinetic energy; the oscillating
    rotations (at most three: one per axis the loops hold) are assigned the axes one to one,
    maximising the energy named (rotations coupled through a product of inertia would
    otherwise share a name).
    """
    from scipy.optimize import linear_sum_assignment
    n6 = min(6, rm.rigid_body_modes)
    found = {}
    for j, mode in enumerate(modes):
        if mode.kind == 'rigid':
            kind, weights = _rigid_motion(rm, amplitudes[:n6, j])
            group = (kind, mode.eigenvalue.imag > 0.0)
            found.setdefault(group, []).append((j, weights / max(weights.sum(), 1e-300)))
    out = list(modes)
    for (kind, oscillating), items in found.items():
        share = np.array([w for _, w in items])
        if oscillating and len(items) <= 3:
            rows, cols = linear_sum_assignment(-share)
            axes = dict(zip(rows, cols))
        else:
            axes = {r: int(np.argmax(share[r])) for r in range(len(items))}
        word = 'rotation about' if kind == 'rotation' else 'translation along'
        for r, (j, _) in enumerate(items):
            m = out[j]
            out[j] = ClosedLoopMode(m.eigenvalue, m.frequency_hz, m.damping_ratio,
                                    f'Rigid-body {word} {_AXES[axes[r]]}', None, m.mac,
                                    m.kind)
    return out
