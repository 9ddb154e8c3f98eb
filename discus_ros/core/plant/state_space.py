r"""
The flexible plant: a station's forced response as a linear state-space model.

The retained modes of a :class:`~discus_ros.core.response.ResponseModel` obey

.. math::

    \ddot y_m + d_m \dot y_m + \omega_m^2 y_m = b_m^T w, \qquad
    B_m = \Phi^T J_w^T ,

with *w* the chosen wrench components at the chosen frames and
:math:`J_w` their frames' motion maps (:mod:`discus_ros.core.response.frame_maps`).
With the state ordered per mode, :math:`x = [y_1, \dot y_1, y_2, \dot y_2, \dots]`
(zero-frequency modes first), the plant is

.. math::

    \dot x = A x + B w, \qquad z = C x + D w, \qquad
    A = \operatorname{blkdiag}\begin{bmatrix} 0 & 1 \\ -\omega_m^2 & -d_m \end{bmatrix},
    \quad B_{2m+1} = b_m^T,

and every output is the output map of the integrator
(:class:`~discus_ros.core.response.recovery.Recovery`),
:math:`z = C_y y + C_v \dot y + C_a \ddot y_h + D w` with
:math:`\ddot y_h = -(\Omega^2 y + d\,\dot y)`, so that
:math:`C = [C_y - C_a\Omega^2,\; C_v - C_a d]` (interleaved per mode). The
feed-through *D* is the integrator's: the input part of the accelerations and
the static (mode-acceleration) response of the truncated modes, so a plant with
few modes still has the right low-frequency loads.

Outputs (rows named ``<kind>:<name>.<component>``):

* ``load:<child>`` -- the interface load on a child, ``fx, fy, fz, mx, my, mz``
  (N, N m; the parent on the child, at the interface, in the child's axes);
* ``pose:<frame>`` -- small translation ``x, y, z`` (m, primary axes) and
  rotation ``rx, ry, rz`` (rad, the frame's own axes);
* ``velocity:<frame>`` -- their rates ``vx, vy, vz, wx, wy, wz``;
* ``acceleration:<frame>`` -- their second derivatives ``ax, ay, az,
  alpha_x, alpha_y, alpha_z``.

Pose reference. With the rigid-body modes kept (attitude design) the pose,
velocity and acceleration outputs are **inertial**: the frame's pose as
``module_poses`` gives it composed (to first order) with the reference's own
motion ``rigid_body()``,

.. math:: v_F^{in} = v_F^{ref} + T_F\,v_{ref}, \qquad
          T_F = \begin{bmatrix} I & -[p_F]_\times \\ 0 & R_F^T \end{bmatrix},

which is the same for both references. With the rigid-body modes removed
(flex-only plant) they are the pose relative to the reference exactly as
``module_poses`` gives it: relative to the primary module's body
(``pose_reference='primary'``) or the elastic motion in the station's mean axes
(``'mean_axes'``). The rigid-body modes are the 6 zero-frequency modes of the
free station; mechanism modes (a pin) are physical relative motions and always
stay. Removing the rigid-body modes is exact for loads: their accelerations
enter through *D* (inertia relief), never through the state.

Velocities and accelerations are the pose rows applied to :math:`\dot y` and
:math:`\ddot y = B_m w - \Omega^2 y - d\,\dot y`; the static part of the
truncated modes enters the poses only (its rate would need the rate of the
input).

Discrete form (:meth:`Plant.discretise`): the exact zero-order hold of
:func:`~discus_ros.core.response.discretisation.zoh_discretise`, the integrator's own,
so the discrete plant is the simulator step by step.
"""

from dataclasses import dataclass, replace
import math
from typing import Optional

import numpy as np

from .frequency_response import FrequencyResponse
from .output_rows import dense_rows, listed_specs, output_rows, output_units, rigid_rows
from .signals import parse_input, parse_output, WRENCH_COMPONENTS
from ..errors import InputError

#: Frequencies evaluated at once by :meth:`Plant.frequency_response` (bounds the memory).
_FREQUENCY_CHUNK = 64


# ---------------------------------------------------------------------------- results
# (FrequencyResponse: core/plant/frequency_response.py)

@dataclass(frozen=True)
class Plant:
    r"""
    The station as a linear plant, in state-space and modal form (module docstring).

    Attributes
    ----------
    A, B, C, D : ndarray
        ``(2N, 2N)``, ``(2N, inputs)``, ``(outputs, 2N)``, ``(outputs, inputs)``:
        continuous, or discrete (zero-order hold) when :attr:`dt` is set.
    state_names, input_names, output_names : tuple of str
        ``q<m>`` / ``qd<m>`` (elastic mode *m* numbered from 1 as in
        ``discus modes``; ``q_rigid<k>`` and ``q_mech<k>`` for the zero-frequency
        modes), ``<frame>.fx`` .. ``.mz``, ``<kind>:<name>.<component>``.
    mode_names, mode_descriptions : tuple of str
        Per retained mode: ``rigid<k>``, ``mech<k>`` or ``mode<m>``, and a line
        with its frequency and description (``discus modes``).
    omega_rad_s, damping : ndarray (N,)
        :math:`\omega_m` and :math:`d_m` (1/s) of the retained modes.
    modal_input : ndarray (N, inputs)
        :math:`B_m`: modal force per unit input.
    modal_output_displacement, modal_output_velocity : ndarray (outputs, N)
        :math:`C_q` and :math:`C_{\dot q}`: *C* is them interleaved per mode.
    rigid_body_modes : int
        Zero-frequency modes among the states (6 + mechanisms, or only the
        mechanisms for a flex-only plant).
    dt : float or None
        Sample time (s) of the discrete form; None: continuous.
    pose_reference : str
        ``'primary'`` or ``'mean_axes'`` (module docstring).
    inertial_poses : bool
        Pose kinds are inertial (rigid-body modes kept) or relative to the reference.
    station_name : str
        The model's name.
    output_units : tuple of str
        The SI unit of each output (``N``, ``N m``, ``m``, ``rad``, ``m/s^2``, ...; an internal
        load's by its quantity).

    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    mode_names: tuple
    mode_descriptions: tuple
    omega_rad_s: np.ndarray
    damping: np.ndarray
    modal_input: np.ndarray
    modal_output_displacement: np.ndarray
    modal_output_velocity: np.ndarray
    rigid_body_modes: int
    dt: Optional[float]
    pose_reference: str
    inertial_poses: bool
    station_name: str
    output_units: tuple = ()

    @property
    def frequencies_hz(self):
        """Return the retained modes' frequencies (Hz), zero-frequency modes first."""
        return self.omega_rad_s / (2.0 * np.pi)

    @property
    def damping_ratios(self):
        r"""
        Return :math:`d_m / (2\omega_m)` (0 for the zero-frequency modes).

        The modal ratio plus the projected component damping, when there is any.
        """
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.where(self.omega_rad_s > 0.0,
                            self.damping / (2.0 * np.maximum(self.omega_rad_s, 1e-300)), 0.0)

    @property
    def mode_count(self):
        """Return the number of retained modes (states / 2)."""
        return len(self.omega_rad_s)

    def discretise(self, dt):
        r"""
        Return the exact zero-order-hold discrete plant for sample time ``dt`` (s).

        Per mode, :math:`x^+ = \Phi_m x + \Gamma_m b_m^T w` with the integrator's coefficients
        (:func:`~discus_ros.core.response.discretisation.zoh_discretise`); *C* and *D* are
        unchanged, so ``z[k] = C x[k] + D w[k]``.
        """
        from ..response import zoh_discretise
        if self.dt is not None:
            raise InputError('discretise: the plant is already discrete')
        try:
            h = float(dt)
        except (TypeError, ValueError):
            raise InputError(f'sample time must be a number of seconds, got {dt!r}') from None
        if not (math.isfinite(h) and h > 0.0):
            raise InputError(f'sample time must be a finite number > 0 s, got {dt!r}')
        with np.errstate(over='ignore', invalid='ignore'):
            a11, a12, a21, a22, g1, g2 = zoh_discretise(self.omega_rad_s, self.damping, h)
            n = self.mode_count
            ad = np.zeros((2 * n, 2 * n))
            i = np.arange(n)
            ad[2 * i, 2 * i], ad[2 * i, 2 * i + 1] = a11, a12
            ad[2 * i + 1, 2 * i], ad[2 * i + 1, 2 * i + 1] = a21, a22
            bd = np.empty_like(self.B)
            bd[0::2] = g1[:, None] * self.modal_input
            bd[1::2] = g2[:, None] * self.modal_input
        if not (np.isfinite(ad).all() and np.isfinite(bd).all()):
            # A zero-frequency mode's hold grows as dt^2 (B) and dt (A): a huge dt overflows.
            raise InputError(f'sample time {h:g} s: the zero-order-hold plant overflows (not '
                             'finite); use a shorter sample time')
        return replace(self, A=ad, B=bd, dt=h)

    def frequency_response(self, frequencies_hz):
        r"""
        Return the :class:`FrequencyResponse` at ``frequencies_hz``, in modal form.

        Continuous: :math:`H(i\omega) = (C_q + i\omega C_{\dot q})\,
        \operatorname{diag}(g)\, B_m + D`, :math:`g_m = 1/(\omega_m^2 - \omega^2 +
        i\omega d_m)`; discrete: the same with each mode's 2 x 2
        :math:`(zI - \Phi_m)^{-1}\Gamma_m`, :math:`z = e^{i\omega T}`. No matrix is
        factorised; a rigid-body mode is infinite at 0 Hz.
        """
        f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
        if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0):
            raise InputError('frequencies must be finite numbers >= 0 Hz')
        omega = 2.0 * np.pi * f
        cq, cv, bm = self.modal_output_displacement, self.modal_output_velocity, self.modal_input
        rows_q = np.flatnonzero(np.any(cq != 0.0, axis=1))
        rows_v = np.flatnonzero(np.any(cv != 0.0, axis=1))
        n_out, n_in = self.D.shape
        out = np.empty((len(f), n_out, n_in), dtype=complex)
        disc = None
        if self.dt is not None:
            from ..response import zoh_discretise
            disc = zoh_discretise(self.omega_rad_s, self.damping, self.dt)
        for start in range(0, len(f), _FREQUENCY_CHUNK):
            w = omega[start:start + _FREQUENCY_CHUNK]
            hq, hv = self._modal_gains(w, disc)                 # (F_c, N) complex
            h = np.zeros((len(w), n_out, n_in), dtype=complex)
            h += self.D
            for rows, cmat, gain in ((rows_q, cq, hq), (rows_v, cv, hv)):
                if len(rows):
                    h[:, rows] += _modal_product(cmat[rows], gain, bm)
            out[start:start + len(w)] = h
        return FrequencyResponse(f, out, self.output_names, self.input_names)

    def _modal_gains(self, w, disc):
        """Return the per-mode gains from modal force to y and y' at circular frequencies w."""
        with np.errstate(divide='ignore', invalid='ignore'):
            if disc is None:
                hq = 1.0 / (self.omega_rad_s ** 2 - w[:, None] ** 2
                            + 1j * w[:, None] * self.damping)
                return hq, 1j * w[:, None] * hq
            a11, a12, a21, a22, g1, g2 = disc
            z = np.exp(1j * w * self.dt)[:, None]
            det = (z - a11) * (z - a22) - a12 * a21
            return ((z - a22) * g1 + a12 * g2) / det, (a21 * g1 + (z - a11) * g2) / det

    def to_control(self):
        """
        Return a ``control.StateSpace`` with the state, input and output names set.

        Needs python-control (``pip install control``, the ``control`` extra),
        imported only here. python-control keeps ``.`` for ``system.signal`` in
        its interconnections, so every ``.`` of a name becomes ``_`` there
        (``Core.fx`` -> ``Core_fx``, ``load:Lab.mx`` -> ``load:Lab_mx``).
        """
        try:
            import control
        except ImportError:
            raise InputError('to_control needs python-control (pip install control)') from None
        return control.StateSpace(self.A, self.B, self.C, self.D,
                                  0 if self.dt is None else self.dt,
                                  states=_control_names(self.state_names),
                                  inputs=_control_names(self.input_names),
                                  outputs=_control_names(self.output_names),
                                  name=_control_name(self.station_name))

    def to_dict(self):
        """Return the plant as plain lists (the ``discus plant`` JSON document)."""
        return {
            'model': self.station_name,
            'dt': self.dt,
            'pose_reference': self.pose_reference,
            'inertial_poses': self.inertial_poses,
            'A': self.A.tolist(), 'B': self.B.tolist(), 'C': self.C.tolist(),
            'D': self.D.tolist(),
            'state_names': list(self.state_names), 'input_names': list(self.input_names),
            'output_names': list(self.output_names),
            'mode_names': list(self.mode_names),
            'mode_descriptions': list(self.mode_descriptions),
            'frequencies_hz': self.frequencies_hz.tolist(),
            'damping_ratios': self.damping_ratios.tolist(),
            'damping': self.damping.tolist(),
            'modal_input': self.modal_input.tolist(),
            'modal_output_displacement': self.modal_output_displacement.tolist(),
            'modal_output_velocity': self.modal_output_velocity.tolist(),
        }


def _control_names(names):
    """Return signal names python-control accepts: ``.`` replaced by ``_``."""
    return [n.replace('.', '_') for n in names]


def _control_name(name):
    """Return a system name python-control accepts (letters, digits, underscores)."""
    out = ''.join(c if c.isalnum() else '_' for c in name).strip('_')
    return out or 'station'


def _modal_product(cmat, gain, bm):
    r"""
    Return :math:`C\,\operatorname{diag}(g_k)\,B` for every frequency *k*: (F, rows, inputs).

    One real matrix product for the whole chunk: ``C @ [Re(g B), Im(g B)]`` with
    the frequencies side by side in the columns.
    """
    n_f, n = gain.shape
    gb = gain.T[:, :, None] * bm[:, None, :]                         # (N, F, inputs)
    stacked = np.concatenate([gb.real, gb.imag], axis=1).reshape(n, -1)
    prod = (cmat @ stacked).reshape(cmat.shape[0], 2, n_f, bm.shape[1])
    return (prod[:, 0] + 1j * prod[:, 1]).transpose(1, 0, 2)


# ---------------------------------------------------------------------------- building

def plant(model, inputs, outputs, max_modes=None, max_frequency_hz=None, damping_ratio=None,
          rigid_body=True, pose_reference=None, residual_correction=None,
          component_damping=None, dt=None, modes=None):
    """
    Return the flexible :class:`Plant` of a station from chosen inputs to chosen outputs.

    Parameters
    ----------
    model : Station or ResponseModel
        A validated station (a float64 :class:`ResponseModel` is built with the
        options below), or a response model to use as it is (the model options
        must then be left at None).
    inputs : iterable of str or tuple
        Wrench inputs (:func:`parse_input`): ``'FRAME'`` or ``'FRAME:fx,mz'``
        at any wrench frame (modules, ``<appendage>/<node>``, load points).
    outputs : iterable of str or tuple
        Outputs (:func:`parse_output`): ``'load:CHILD'``, ``'pose:FRAME:rx'``,
        ``'velocity:FRAME'``, ``'acceleration:FRAME'``.
    max_modes, max_frequency_hz : optional
        Retained elastic modes (count, frequency in Hz), as for ``ResponseModel``.
    damping_ratio : float or array_like, optional
        Modal damping ratio (default: the model file's, else 0.5 %).
    rigid_body : bool
        Keep the 6 rigid-body modes (attitude design: inertial poses) or remove
        them (flex-only plant: poses relative to ``pose_reference``).
    pose_reference : {'primary', 'mean_axes'}, optional
        As for ``ResponseModel`` (default ``'primary'``).
    residual_correction, component_damping : bool, optional
        As for ``ResponseModel`` (default True: the static correction of the
        truncated modes is in *D*).
    dt : float, optional
        Return the exact zero-order-hold discrete plant of this sample time (s).
    modes : ModalResult, optional
        Reuse an eigen-solution.

    Returns
    -------
    Plant

    Raises
    ------
    InputError
        An unknown frame, child or component, a duplicated signal, no input or
        no output, or model options given with a ResponseModel.

    """
    # The signal names first: a typo is refused before the model is built.
    in_specs = [parse_input(s) for s in listed_specs(inputs, 'inputs')]
    out_specs = [parse_output(s) for s in listed_specs(outputs, 'outputs')]
    rm = _response_model(model, {
        'max_modes': max_modes, 'max_frequency_hz': max_frequency_hz,
        'damping_ratio': damping_ratio, 'pose_reference': pose_reference,
        'residual_correction': residual_correction, 'component_damping': component_damping,
        'modes': modes})
    bm, feed, input_names = _input_maps(rm, in_specs)
    cq, cqd, dmat, output_names = _output_maps(rm, out_specs, rigid_body, bm, feed)
    result = _state_space(rm, rigid_body, bm, cq, cqd, dmat, input_names, output_names)
    _check_unique(result)
    return result if dt is None else result.discretise(dt)


def _response_model(model, options):
    """Return ``model`` if it is a ResponseModel (no options then), else its float64 model."""
    from ..response import ResponseModel
    given = {k: v for k, v in options.items() if v is not None}
    if isinstance(model, ResponseModel):
        if given:
            raise InputError('plant: model options (' + ', '.join(given) + ') are given with a '
                             'ResponseModel; pass the station instead')
        return model
    return ResponseModel(model, recovery_dtype=np.float64, **given)


def _input_maps(rm, in_specs):
    """Return the modal input matrix, the feed-through rows and the input names."""
    frame_cols = []
    input_names = []
    for frame, comps in in_specs:
        index = rm.frames.wrench_index(frame)
        if index is None:
            raise InputError(f'input {frame!r}: unknown frame (frames: '
                             + ', '.join(rm.frame_names) + '; components after the frame: '
                             + ','.join(WRENCH_COMPONENTS) + ')')
        for c in comps:
            frame_cols.append((index, c))
            input_names.append(f'{frame}.{WRENCH_COMPONENTS[c]}')
    fi = np.array([i for i, _ in frame_cols], dtype=int)
    ci = np.array([c for _, c in frame_cols], dtype=int)
    full_input = rm.input_maps[fi, :, ci].T                    # (N + rows, inputs)
    n = rm.n_modal
    return full_input[:n], full_input[n:], input_names


def _output_maps(rm, out_specs, rigid_body, bm, feed):
    """Return the output maps on the modal displacements and rates, D, the output names."""
    rows, post, kinds, output_names = output_rows(rm, out_specs, rigid_body)
    cy, cv, ca = dense_rows(rm.recovery, rows)
    # Inertial poses: the reference's motion (the rigid-body rows) carried to each frame.
    cy, cv, ca = (post @ np.vstack([m, r]) for m, r in
                  zip((cy, cv, ca), dense_rows(rm.recovery, rigid_rows(rm))))
    d_feed = post @ np.vstack([feed[rows], feed[rigid_rows(rm)]])
    w2, damp = rm.omega_squared, rm.damping
    cq = cy - ca * w2
    cqd = cv - ca * damp
    dmat = d_feed
    for kind, sl in kinds:
        if kind == 'velocity':
            cqd[sl], cq[sl], dmat[sl] = cq[sl], 0.0, 0.0
        elif kind == 'acceleration':
            p = cq[sl].copy()
            cq[sl] = -p * w2
            cqd[sl] = -p * damp
            dmat[sl] = p @ bm
    return cq, cqd, dmat, output_names


def _state_space(rm, rigid_body, bm, cq, cqd, dmat, input_names, output_names):
    """Return the continuous :class:`Plant` of the kept modes (state pairs q, q_dot)."""
    n = rm.n_modal
    n0 = rm.rigid_body_modes
    n6 = min(6, n0)
    keep = np.arange(n) if rigid_body else np.arange(n6, n)
    names, descriptions = _mode_names(rm)
    omega = rm.omega_rad_s[keep]
    damping = rm.damping[keep]
    k = len(keep)
    a = np.zeros((2 * k, 2 * k))
    i = np.arange(k)
    a[2 * i, 2 * i + 1] = 1.0
    a[2 * i + 1, 2 * i] = -omega ** 2
    a[2 * i + 1, 2 * i + 1] = -damping
    bmk = np.ascontiguousarray(bm[keep])
    b = np.zeros((2 * k, bm.shape[1]))
    b[1::2] = bmk
    cqk, cvk = np.ascontiguousarray(cq[:, keep]), np.ascontiguousarray(cqd[:, keep])
    c = np.empty((len(output_names), 2 * k))
    c[:, 0::2], c[:, 1::2] = cqk, cvk
    mode_names = tuple(names[j] for j in keep)
    state_names = tuple(s for m in mode_names for s in _state_pair(m))
    return Plant(
        A=a, B=b, C=c, D=dmat, state_names=state_names, input_names=tuple(input_names),
        output_names=tuple(output_names), mode_names=mode_names,
        mode_descriptions=tuple(descriptions[j] for j in keep), omega_rad_s=omega.copy(),
        damping=damping.copy(), modal_input=bmk, modal_output_displacement=cqk,
        modal_output_velocity=cvk, rigid_body_modes=int(n0 - (0 if rigid_body else n6)),
        dt=None, pose_reference=rm.pose_reference, inertial_poses=bool(rigid_body),
        station_name=rm.station.name, output_units=output_units(rm, output_names))


def _mode_names(rm):
    """Return (names, descriptions) of every retained mode, zero-frequency modes first."""
    n0 = rm.rigid_body_modes
    n6 = min(6, n0)
    names = [f'rigid{k + 1}' for k in range(n6)] + [f'mech{k + 1}' for k in range(n0 - n6)]
    descriptions = [f'rigid-body mode {k + 1}' for k in range(n6)]
    descriptions += [f'mechanism mode {k + 1} (zero-frequency)' for k in range(n0 - n6)]
    try:
        desc = rm.modes.descriptions()
    except Exception:           # a description is a convenience, never a reason to fail
        desc = None
    for m, f in enumerate(rm.frequencies_hz, start=1):
        names.append(f'mode{m}')
        text = f'mode {m}, {f:.4g} Hz'
        if desc is not None and m <= len(desc) and desc[m - 1].description:
            text += f', {desc[m - 1].description}'
        descriptions.append(text)
    return names, descriptions


def _state_pair(mode_name):
    """Return the two state names of a mode: ``q<m>``/``qd<m>`` (``q_rigid1``, ``q_mech1``)."""
    if mode_name.startswith('mode'):
        tag = mode_name[4:]
    else:
        tag = '_' + mode_name
    return f'q{tag}', f'qd{tag}'


def _check_unique(p):
    for what, names in (('input', p.input_names), ('output', p.output_names)):
        seen = set()
        for s in names:
            if s in seen:
                raise InputError(f'plant: {what} {s!r} given twice')
            seen.add(s)
