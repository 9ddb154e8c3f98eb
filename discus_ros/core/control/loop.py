r"""
The closed loop: a station's modal equations with its control loops, in state-space form.

The retained modes of a :class:`~discus_ros.core.response.ResponseModel` obey
:math:`\ddot y + d\,\dot y + \Omega^2 y = u_m` with the modal forces :math:`u_m` of the
input vector *u* (:meth:`~discus_ros.core.response.ResponseModel.input_vector`: modal
forces, then the outputs' feed-through). Every loop is a linear controller from plant
output signals *s* to wrench inputs *w* (:func:`controller_of`; an attitude law is one with
the integrals of the attitude as its states):

.. math::

    \dot x_c = A_k x_c + B_k s, \qquad w = C_k x_c + D_k s, \qquad
    s = C_q y + C_v \dot y + F\,(u + G w),

where :math:`C_q, C_v` are the signals' modal rows (:func:`~discus_ros.core.plant.plant`,
inertial poses), *F* their direct part from an input vector
(:func:`~discus_ros.core.plant.input_feedthrough`: the static correction of the truncated
modes, the input part of an acceleration) and *G* the input vectors of the controller's
wrench components (:attr:`ResponseModel.input_maps`). The algebraic loop through
:math:`F G` is solved once, :math:`L = (I - D_k F G)^{-1}`, so that

.. math::

    w = U_x X + U_r r, \qquad X = [y;\ \dot y;\ x_c], \qquad r = [u_m;\ F u],

and the closed loop is :math:`\dot X = A X + B r` (the paper's "linearized control force
laws in the system mass and damping matrices": :math:`G_m D_k C_q` is the control
stiffness, :math:`G_m D_k C_v` the control damping, in modal coordinates). Every output of
the response model is then its recovery with the total input :math:`u + G w`.

:func:`close_loop` is the interconnection itself (any plant, any controller): it also makes
the closed-loop plant of ``discus plant --closed-loop`` (:func:`closed_loop_plant`).
:meth:`ClosedLoop.discretise` is the exact zero-order hold of the closed loop (one matrix
exponential of the augmented matrix), the step of
:class:`~discus_ros.core.control.simulator.ClosedLoopSimulator`.

Loops are active in a configuration when every frame they use exists there (a loop on a
vehicle's frame closes when it docks); the others are left open.
"""

from dataclasses import dataclass, replace
import math
from typing import Optional

import numpy as np

from .modal_step import modal_recovery, ModalStep
from .spec import AttitudeLaw
from ..errors import InputError
from ..plant import input_feedthrough, OUTPUT_KINDS, plant, WRENCH_COMPONENTS

__all__ = ['ClosedLoop', 'ClosedLoopPlant', 'Controller', 'GAIN_SCALES', 'close_loop',
           'closed_loop_plant', 'controller_of', 'frame_rotation', 'loop_active']

#: How a factor scales a loop: ``gain`` multiplies its output (every gain); ``bandwidth``
#: scales an attitude law's rigid-body loop in frequency (kp s^2, kd s, ki s^3: the same
#: damping ratio at s times the natural frequency).
GAIN_SCALES = ('gain', 'bandwidth')
#: Condition number beyond which the algebraic loop :math:`I - D_k F G` is refused.
ALGEBRAIC_LOOP_LIMIT = 1.0e12


@dataclass(frozen=True)
class Controller:
    r"""
    A loop as a linear controller on plant signals (continuous).

    Attributes
    ----------
    name : str
        The loop's name.
    A, B, C, D : ndarray
        :math:`\dot x_c = A x_c + B s`, :math:`w = C x_c + D s`.
    inputs : tuple of (str, str, tuple)
        Plant output specs ``(kind, name, (component,))`` of *s*.
    outputs : tuple of (str, tuple)
        Wrench input specs ``(frame, (component,))`` of *w*.
    state_names : tuple of str
        ``<loop>.<state>`` (an attitude law: ``<loop>.int_x`` .. ``int_z``).

    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple
    outputs: tuple
    state_names: tuple

    @property
    def input_names(self):
        """Return the input signals as ``KIND:NAME.COMPONENT`` (plant output names)."""
        return tuple(f'{k}:{n}.{OUTPUT_KINDS[k][c[0]]}' for k, n, c in self.inputs)

    @property
    def output_names(self):
        """Return the output signals as ``FRAME.COMPONENT`` (plant input names)."""
        return tuple(f'{f}.{WRENCH_COMPONENTS[c[0]]}' for f, c in self.outputs)


def frame_rotation(rm, name):
    r"""
    Return ``(R, pose_frame, Q)`` of a frame of the response model ``rm``.

    ``R`` is the frame's nominal orientation in the primary frame; ``pose_frame`` the pose
    frame it moves with (itself, or a load point's module) and ``Q`` the rotation from
    that frame's axes to its own (a small rotation :math:`\theta = Q\,\theta_{pose}`).
    None if the frame does not exist in this configuration.
    """
    if name in rm.pose_names:
        return rm.nominal_rotations[rm.pose_names.index(name)], name, np.eye(3)
    for lp in rm.station.load_points:
        if lp.name == name:
            parent = rm.nominal_rotations[rm.pose_names.index(lp.parent)]
            return parent @ lp.rotation, lp.parent, lp.rotation.T
    return None


def loop_active(loop, rm):
    """Return whether every frame of ``loop`` exists in the configuration of ``rm``."""
    if isinstance(loop, AttitudeLaw):
        return (frame_rotation(rm, loop.sensor) is not None
                and loop.actuator in rm.frame_names)
    return (all((n in rm.interface_names) if k == 'load' else (n in rm.pose_names)
                for k, n, _ in loop.inputs)
            and all(f in rm.frame_names for f, _ in loop.outputs))


def controller_of(loop, rm, factor=1.0, scale='gain'):
    r"""
    Return the :class:`Controller` of ``loop`` on the response model ``rm``.

    An attitude law reads the inertial rotation and rate of its sensor's pose frame
    (``pose:P.rx..rz``, ``velocity:P.wx..wz``, turned into the sensor's axes by *Q*,
    :func:`frame_rotation`), integrates the attitude on the axes with :math:`k_i > 0`,
    and drives ``A.mx..mz`` at the actuator with
    :math:`\tau_a = -R_a^T R_s (K_p\theta + K_d\omega + K_i\xi)`.

    Parameters
    ----------
    loop : AttitudeLaw or LinearController
        A loop of the model (active in ``rm``'s configuration).
    rm : ResponseModel
        The response model.
    factor : float
        Scale factor, >= 0, times the loop's own ``gain``.
    scale : {'gain', 'bandwidth'}
        What the factor scales (:data:`GAIN_SCALES`; ``bandwidth`` for attitude laws only).

    """
    if scale not in GAIN_SCALES:
        raise InputError(f'gain scale must be one of {", ".join(GAIN_SCALES)}, got {scale!r}')
    factor = float(factor)
    if not (math.isfinite(factor) and factor >= 0.0):
        raise InputError(f'loop {loop.name!r}: gain factor must be a finite number >= 0, '
                         f'got {factor!r}')
    if not isinstance(loop, AttitudeLaw):
        if scale == 'bandwidth':
            raise InputError(f'loop {loop.name!r}: bandwidth scaling is for attitude laws '
                             '(a linear controller is scaled by its gain)')
        n = loop.A.shape[0]
        g = loop.gain * factor
        return Controller(loop.name, loop.A.copy(), loop.B.copy(), g * loop.C, g * loop.D,
                          tuple((k, nm, (c,)) for k, nm, c in loop.inputs),
                          tuple((f, (c,)) for f, c in loop.outputs),
                          tuple(f'{loop.name}.x{i + 1}' for i in range(n)))
    found = frame_rotation(rm, loop.sensor)
    if found is None or loop.actuator not in rm.frame_names:
        raise InputError(f'loop {loop.name!r}: frame not in this configuration')
    r_s, pose_frame, q = found
    r_a = frame_rotation(rm, loop.actuator)[0]
    r_as = r_a.T @ r_s
    if scale == 'gain':
        kp, kd, ki = (loop.gain * factor * k for k in (loop.kp, loop.kd, loop.ki))
    else:
        kp, kd, ki = (loop.gain * k * factor ** e for k, e in ((loop.kp, 2), (loop.kd, 1),
                                                               (loop.ki, 3)))
    axes = np.flatnonzero(loop.ki > 0.0)
    e = np.eye(3)[:, axes]                                  # 3 x states
    a = np.zeros((len(axes), len(axes)))
    b = np.hstack([e.T @ q, np.zeros((len(axes), 3))])      # int' = theta_s on those axes
    c = -r_as @ (ki[:, None] * e)
    d = -r_as @ np.hstack([kp[:, None] * q, kd[:, None] * q])
    inputs = tuple(('pose', pose_frame, (i,)) for i in (3, 4, 5)) + tuple(
        ('velocity', pose_frame, (i,)) for i in (3, 4, 5))
    outputs = tuple((loop.actuator, (i,)) for i in (3, 4, 5))
    names = tuple(f'{loop.name}.int_{"xyz"[i]}' for i in axes)
    return Controller(loop.name, a, b, c, d, inputs, outputs, names)


def close_loop(a, b_w, b_u, c_y, d_yw, d_yu, k, c_z=None, d_zw=None, d_zu=None):
    r"""
    Return the interconnection of a plant and a controller (positive feedback: u = w).

    Plant :math:`\dot x = a x + b_w r + b_u u`, :math:`s = c_y x + d_{yw} r + d_{yu} u`
    (:math:`z = c_z x + d_{zw} r + d_{zu} u`); controller *k* (:class:`Controller`-like
    ``A, B, C, D``) from *s* to *u*. With :math:`L = (I - D_k d_{yu})^{-1}`,
    :math:`u = U_x [x; x_c] + U_r r`.

    Returns
    -------
    dict
        ``A``, ``B`` (closed loop, state ``[x; x_c]``), ``Ux``, ``Ur``, the signals read
        :math:`s = Y_x [x; x_c] + Y_r r` (``Yx``, ``Yr``) and, with ``c_z``, ``C``, ``D``.

    Raises
    ------
    InputError
        The algebraic loop :math:`I - D_k d_{yu}` is singular (an improper loop).

    """
    nx, nc, m = a.shape[0], k.A.shape[0], b_u.shape[1]
    lmat = np.eye(m) - k.D @ d_yu
    if m and np.linalg.cond(lmat) > ALGEBRAIC_LOOP_LIMIT:
        raise InputError('the loops form a singular algebraic loop (I - D_k F G is singular: '
                         'a controller feed-through cancels the plant feed-through)')
    lin = np.linalg.inv(lmat) if m else np.zeros((0, 0))
    ux = lin @ np.hstack([k.D @ c_y, k.C])
    ur = lin @ k.D @ d_yw
    yx = np.hstack([c_y, np.zeros((c_y.shape[0], nc))]) + d_yu @ ux
    yr = d_yw + d_yu @ ur
    big_a = np.zeros((nx + nc, nx + nc))
    big_a[:nx, :nx] = a
    big_a[nx:, nx:] = k.A
    big_a[:nx] += b_u @ ux
    big_a[nx:] += k.B @ yx
    big_b = np.vstack([b_w + b_u @ ur, k.B @ yr])
    out = {'A': big_a, 'B': big_b, 'Ux': ux, 'Ur': ur, 'Yx': yx, 'Yr': yr}
    if c_z is not None:
        out['C'] = np.hstack([c_z, np.zeros((c_z.shape[0], nc))]) + d_zu @ ux
        out['D'] = d_zw + d_zu @ ur
    return out


def _stack(controllers):
    """
    Return one controller of all loops, from the union of their signals to the union.

    Signals read by several loops are read once; wrench components driven by several
    loops receive the sum.
    """
    inputs, outputs = [], []
    for c in controllers:
        inputs += [s for s in c.inputs if s not in inputs]
        outputs += [s for s in c.outputs if s not in outputs]
    nc = sum(c.A.shape[0] for c in controllers)
    a = np.zeros((nc, nc))
    b = np.zeros((nc, len(inputs)))
    cm = np.zeros((len(outputs), nc))
    d = np.zeros((len(outputs), len(inputs)))
    at = 0
    for c in controllers:
        n = c.A.shape[0]
        rows = [outputs.index(s) for s in c.outputs]
        cols = [inputs.index(s) for s in c.inputs]
        a[at:at + n, at:at + n] = c.A
        b[at:at + n, cols] = c.B
        cm[rows, at:at + n] += c.C
        d[np.ix_(rows, cols)] += c.D
        at += n
    names = tuple(s for c in controllers for s in c.state_names)
    return Controller('+'.join(c.name for c in controllers), a, b, cm, d, tuple(inputs),
                      tuple(outputs), names)


class ClosedLoop:
    r"""
    The closed loop of a response model and its active loops (module docstring).

    Parameters
    ----------
    rm : ResponseModel
        The response model (a station configuration).
    loops : sequence, optional
        The loops (default: the model's ``control``); inactive ones are left open.
    factors : dict, optional
        Loop name -> scale factor (default 1), see :func:`controller_of`.
    scale : {'gain', 'bandwidth'}
        What the factors scale.
    signals : tuple, optional
        The :attr:`signals` of another closed loop of the same model and signals (reused).

    Attributes
    ----------
    model : ResponseModel
    loops : tuple
        The active loops.
    all_loops : tuple
        The loops given (active or not).
    signals : tuple
        ``(key, (C_q, C_v, F, G))``: the signal maps, reusable by :meth:`rescaled`.
    controller : Controller
        All active loops as one controller (:func:`controller_of`, stacked).
    n_modal, n_controller : int
        *N* retained modes, controller states.
    A, B : ndarray
        :math:`\dot X = A X + B r`, ``(2N + n_c)`` states, ``N + p`` inputs *r*.
    Ux, Ur : ndarray
        The loops' wrench components :math:`w = U_x X + U_r r`.
    Yx, Yr : ndarray
        The signals they read, :math:`s = Y_x X + Y_r r`.
    modal_input : ndarray (N, m)
        :math:`G_m`: modal force per unit wrench component.
    signal_rows : tuple of ndarray
        :math:`(C_q, C_v)` (p, N) of the signals read.
    feedthrough : ndarray (p, N + rows)
        *F*.
    input_columns : ndarray (N + rows, m)
        *G*: the input vector of a unit wrench component.
    state_names : tuple of str

    """

    def __init__(self, rm, loops=None, factors=None, scale='gain', signals=None):
        self.model = rm
        loops = tuple(rm.station.control if loops is None else loops)
        self.all_loops = loops
        factors = dict(factors or {})
        unknown = set(factors) - {lp.name for lp in loops}
        if unknown:
            raise InputError(f'gain factor for unknown loop {sorted(unknown)[0]!r} (loops: '
                             + (', '.join(lp.name for lp in loops) or 'none') + ')')
        self.loops = tuple(lp for lp in loops if loop_active(lp, rm))
        self.scale = scale
        self.factors = factors
        controllers = [controller_of(lp, rm, factors.get(lp.name, 1.0), scale)
                       for lp in self.loops]
        k = self.controller = _stack(controllers)
        n = self.n_modal = rm.n_modal
        self.n_controller = k.A.shape[0]
        p, m = len(k.inputs), len(k.outputs)
        key = (k.inputs, k.outputs)
        if signals is not None and signals[0] == key:
            cq, cv, f, g = signals[1]
        elif m:
            fi = np.array([rm.frame_index(f) for f, _ in k.outputs])
            ci = np.array([c[0] for _, c in k.outputs])
            g = np.ascontiguousarray(rm.input_maps[fi, :, ci].T)
            pl = plant(rm, list(k.outputs), list(k.inputs))
            cq, cv = pl.modal_output_displacement, pl.modal_output_velocity
            f = input_feedthrough(rm, list(k.inputs))
        else:
            g = np.zeros((rm.input_maps.shape[1], 0))
            cq = cv = np.zeros((0, n))
            f = np.zeros((0, rm.input_maps.shape[1]))
        self.signals = (key, (cq, cv, f, g))
        self.input_columns = g
        self.signal_rows = (cq, cv)
        self.feedthrough = f
        self.modal_input = g[:n]
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -np.diag(rm.omega_squared)
        a[n:, n:] = -np.diag(rm.damping)
        b_w = np.zeros((2 * n, n + p))
        b_w[n:, :n] = np.eye(n)
        b_u = np.vstack([np.zeros((n, m)), g[:n]])
        d_yw = np.hstack([np.zeros((p, n)), np.eye(p)])
        cl = close_loop(a, b_w, b_u, np.hstack([cq, cv]), d_yw, f @ g, k)
        self.A, self.B, self.Ux, self.Ur = cl['A'], cl['B'], cl['Ux'], cl['Ur']
        self.Yx, self.Yr = cl['Yx'], cl['Yr']
        self.state_names = tuple(f'y{i}' for i in range(n)) + tuple(
            f'yd{i}' for i in range(n)) + k.state_names
        self._steps = {}
        self._modal = self._modal_recovery = None

    def rescaled(self, factors, scale=None):
        """Return the closed loop with other gain factors (the signal maps reused)."""
        return ClosedLoop(self.model, self.all_loops, factors,
                          self.scale if scale is None else scale, self.signals)

    @property
    def is_open(self):
        """Return whether no loop is active (the closed loop is the open one)."""
        return not self.loops

    def reduced_input(self, u):
        r"""Return :math:`r = [u_m;\ F u]` of an input vector *u* (N + rows,)."""
        return np.concatenate([u[:self.n_modal], self.feedthrough @ u])

    def wrench(self, state, r):
        """Return the loops' wrench components *w* (m,) (or (..., m)) at ``state`` and *r*."""
        return state @ self.Ux.T + self.Ur @ r

    def total_input(self, u, state, r=None):
        """Return the input vector acting: *u* plus the loops' :math:`G w` (N + rows,)."""
        if r is None:
            r = self.reduced_input(u)
        return u + self.input_columns @ self.wrench(state, r)

    def discretise(self, dt):
        r"""
        Return :math:`(\Phi, \Gamma)`: the exact zero-order hold of the closed loop over ``dt``.

        :math:`X^+ = \Phi X + \Gamma r` with *r* held: the exponential of
        :math:`\begin{bmatrix} A & B \\ 0 & 0\end{bmatrix} dt`
        (:func:`scipy.linalg.expm`), kept for the last 16 step sizes.
        """
        found = self._steps.get(dt)
        if found is None:
            from scipy.linalg import expm
            n, w = self.A.shape[0], self.B.shape[1]
            big = np.zeros((n + w, n + w))
            big[:n, :n] = self.A * dt
            big[:n, n:] = self.B * dt
            e = expm(big)
            found = (np.ascontiguousarray(e[:n, :n]), np.ascontiguousarray(e[:n, n:]))
            if len(self._steps) >= 16:
                self._steps.pop(next(iter(self._steps)))
            self._steps[dt] = found
        return found

    def modal_step(self):
        """
        Return the closed loop's :class:`~.modal_step.ModalStep` (None: keep the dense step).

        Formed at the first call (a real Schur form, a Sylvester equation and an eigenproblem
        of the ``2N + n_c`` states: about 50 ms for Skylab), None where it would be ill
        conditioned (:meth:`ModalStep.of <discus_ros.core.control.modal_step.ModalStep.of>`).
        """
        if self._modal is None:
            self._modal = ModalStep.of(self.A, self.B) or False
        return self._modal or None

    def modal_recovery(self):
        """
        Return the model's recovery read from the modal step's coordinates (cached).

        :func:`~.modal_step.modal_recovery` of :meth:`modal_step`: ``apply(s, s, feed)``
        with ``feed`` the input vector's feed plus :math:`G_{out} U_r r`.
        """
        if self._modal_recovery is None:
            n = self.n_modal
            self._modal_recovery = modal_recovery(self.model.recovery, self.modal_step().W, n,
                                                  self.Ux, self.input_columns[n:])
        return self._modal_recovery


# ---------------------------------------------------------------------------- plant

@dataclass(frozen=True)
class ClosedLoopPlant:
    r"""
    The station with its loops closed, from disturbance inputs to outputs (state space).

    Attributes
    ----------
    A, B, C, D : ndarray
        Continuous, or discrete (zero-order hold) when :attr:`dt` is set.
    state_names, input_names, output_names : tuple of str
        The open-loop plant's states, then the controller states (``<loop>.<state>``).
    loops : tuple of str
        The loops closed.
    dt : float or None
        Sample time of the discrete form (s).
    station_name : str

    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    loops: tuple
    dt: Optional[float]
    station_name: str

    def discretise(self, dt):
        """Return the exact zero-order-hold discrete form of sample time ``dt`` (s)."""
        from scipy.linalg import expm
        if self.dt is not None:
            raise InputError('discretise: the plant is already discrete')
        h = float(dt)
        if not (math.isfinite(h) and h > 0.0):
            raise InputError(f'sample time must be a finite number > 0 s, got {dt!r}')
        n, w = self.A.shape[0], self.B.shape[1]
        big = np.zeros((n + w, n + w))
        big[:n, :n] = self.A * h
        big[:n, n:] = self.B * h
        e = expm(big)
        return replace(self, A=e[:n, :n], B=e[:n, n:], dt=h)

    def poles(self):
        """Return the eigenvalues of *A*."""
        return np.linalg.eigvals(self.A)

    def to_control(self):
        """Return a ``control.StateSpace`` (python-control, imported here; ``.`` -> ``_``)."""
        try:
            import control
        except ImportError:
            raise InputError('to_control needs python-control (pip install control)') from None

        def names(seq):
            return [s.replace('.', '_') for s in seq]
        return control.StateSpace(self.A, self.B, self.C, self.D,
                                  0 if self.dt is None else self.dt,
                                  states=names(self.state_names), inputs=names(self.input_names),
                                  outputs=names(self.output_names))

    def to_dict(self):
        """Return the plant as plain lists (the JSON document)."""
        return {'model': self.station_name, 'dt': self.dt, 'closed_loop': list(self.loops),
                'A': self.A.tolist(), 'B': self.B.tolist(), 'C': self.C.tolist(),
                'D': self.D.tolist(), 'state_names': list(self.state_names),
                'input_names': list(self.input_names),
                'output_names': list(self.output_names)}


def closed_loop_plant(rm, inputs, outputs, factors=None, scale='gain', dt=None, loops=None):
    """
    Return the :class:`ClosedLoopPlant` from disturbance ``inputs`` to ``outputs``.

    The open-loop plant (:func:`~discus_ros.core.plant.plant`, rigid-body modes kept,
    inertial poses) from the disturbances and the loops' wrench components to the outputs
    and the loops' signals, closed by the loops (:func:`close_loop`). ``inputs`` and
    ``outputs`` are the specs of :func:`~discus_ros.core.plant.plant`.

    Raises
    ------
    InputError
        A bad signal, or no loop active in this configuration.

    """
    from ..plant import parse_input, parse_output
    loop = ClosedLoop(rm, loops, factors, scale)
    if loop.is_open:
        raise InputError('--closed-loop: the model has no control loop active in this '
                         'configuration (docs/model-format.md, "Control")')
    k = loop.controller
    ins = [parse_input(s) for s in ([inputs] if isinstance(inputs, (str, tuple)) else inputs)]
    outs = [parse_output(s) for s in ([outputs] if isinstance(outputs, (str, tuple))
                                      else outputs)]
    if not ins or not outs:
        raise InputError('plant: give at least one input and one output')
    # Disturbances and actuators may share a component: the plant takes each once.
    full_in = ins + list(k.outputs)
    full_out = outs + list(k.inputs)
    open_in = plant(rm, ins, outs)
    p_in = len(open_in.input_names)
    p_out = len(open_in.output_names)
    pl = _plant_allowing_repeats(rm, full_in, full_out)
    m, p = len(k.outputs), len(k.inputs)
    a, b, c, d = pl.A, pl.B, pl.C, pl.D
    res = close_loop(a, b[:, :p_in], b[:, p_in:], c[p_out:], d[p_out:, :p_in], d[p_out:, p_in:],
                     k, c[:p_out], d[:p_out, :p_in], d[:p_out, p_in:])
    assert b.shape[1] == p_in + m and c.shape[0] == p_out + p
    result = ClosedLoopPlant(res['A'], res['B'], res['C'], res['D'],
                             open_in.state_names + k.state_names, open_in.input_names,
                             open_in.output_names, tuple(lp.name for lp in loop.loops), None,
                             rm.station.name)
    return result if dt is None else result.discretise(dt)


def _plant_allowing_repeats(rm, inputs, outputs):
    """Return :func:`plant` for signals that may repeat (each computed once, then copied)."""
    def expand(specs):
        unique, index = [], []
        for s in specs:
            for c in s[-1]:
                one = s[:-1] + ((c,),)
                if one not in unique:
                    unique.append(one)
                index.append(unique.index(one))
        return unique, index
    u_in, i_in = expand(inputs)
    u_out, i_out = expand(outputs)
    pl = plant(rm, u_in, u_out)
    b = pl.B[:, i_in]
    c = pl.C[i_out]
    d = pl.D[np.ix_(i_out, i_in)]
    return replace(pl, B=b, C=c, D=d)
