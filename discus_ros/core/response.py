r"""
Forced modal response of a station: the response model and the simulator.

The station's motion is expanded on its free-free modes (:mod:`discus_ros.core.modes`),

.. math:: q = \Phi_r \xi + \Phi_e \eta \;(+\; q_{res}),

with :math:`\Phi_r` the ``n0`` mass-normalised zero-frequency modes (the 6
rigid-body modes first, then one per mechanism DOF of a singular interface) and
:math:`\Phi_e` the ``k`` retained elastic modes. Every modal coordinate obeys

.. math:: \ddot y_m + d_m \dot y_m + \omega_m^2 y_m = \phi_m^T f, \qquad
          f = \sum_{\text{frames}} J_F^T w_F,

where :math:`w_F` is a wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` at the origin of frame
*F*, in *F*'s axes, and :math:`J_F` maps the coordinates to the frame's small
motion (:mod:`discus_ros.core.station_frames`). The pieces, one module each:

* damping :math:`d_m` (modal ratios plus projected component damping):
  :mod:`discus_ros.core.damping`;
* the exact zero-order-hold step of every mode: :mod:`discus_ros.core.discretisation`;
* interface loads, poses and the primary's motion as linear maps of the
  modal state and the wrenches (with the static correction of the truncated
  modes): :mod:`discus_ros.core.recovery`.

:class:`ResponseModel` puts them together for one station; a wrench enters
through :meth:`ResponseModel.wrench` (the one check) as an
:class:`AppliedWrench`. :class:`ResponseSimulator` holds a state and steps it;
:meth:`ResponseSimulator.run` integrates a run of constant wrenches
vectorised over time and returns a :class:`RunResult`.

Poses are relative to the primary module's body by default
(``pose_reference='primary'``: the primary's own pose is the identity; the
primary's motion is :meth:`ResponseSimulator.rigid_body`), or the elastic
motion in the station's mean axes (``'mean_axes'``; ``rigid_body`` is then the
drift along the rigid-body modes). Small-motion (linear) theory throughout:
poses are the nominal ones composed with the small motion.

Modal damping forces are not located anywhere in the structure, so they are
not part of a rigid interface's load (only its own damper is); at a steady
state they vanish.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .assembly import assemble, System
from .damping import DEFAULT_DAMPING_RATIO, modal_damping, modal_damping_ratios  # noqa: F401
from .discretisation import step_table, StepCache, zoh_discretise
from .errors import InputError
from .frames import quaternion_left_matrices, small_rotation_quaternions
from .modes import ModalResult, solve_modes
from .recovery import (build_recovery, FLOAT64_RECOVERY_LIMIT, interface_load_maps,  # noqa: F401
                       POSE_REFERENCES, residual_flexibility)
from .station_frames import station_frames

__all__ = ['AppliedWrench', 'DEFAULT_DAMPING_RATIO', 'FLOAT64_RECOVERY_LIMIT',
           'ResponseModel', 'ResponseSimulator', 'RunResult', 'zoh_discretise']

_IDENTITY_QUATERNION = np.array([[0.0, 0.0, 0.0, 1.0]])
#: Default bound on a wrench's force (N): 100 MN, three times a Saturn V first stage's thrust,
#: orders of magnitude above any thruster, arm or docking load on a station.
MAX_FORCE_N = 1.0e8
#: Default bound on a wrench's torque (N m): that force at 10 m.
MAX_TORQUE_NM = 1.0e9
#: A modal coordinate or output beyond this is not a physical state (products with omega^2
#: and the recovery maps would overflow): the state is reported unhealthy.
STATE_LIMIT = 1.0e100


@dataclass(frozen=True)
class AppliedWrench:
    """
    A wrench checked at the edge: a known frame and 6 finite numbers.

    Made by :meth:`ResponseModel.wrench`, the one place a wrench is validated;
    everything downstream (:class:`ResponseSimulator`,
    :class:`~discus_ros.core.realtime.GridIntegrator`) takes it as it is.

    Attributes
    ----------
    frame : str
        The frame it acts at (module, ``<appendage>/<node>`` or load point).
    index : int
        That frame's index in :attr:`ResponseModel.frame_names`.
    value : ndarray (6,)
        ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m) at the frame origin, in its axes
        (read-only).

    """

    frame: str
    index: int
    value: np.ndarray


class ResponseModel:
    r"""
    Precomputed modal response model of a station.

    Parameters
    ----------
    station : Station
        A validated model.
    damping_ratio : float or array_like, optional
        Modal damping ratio of every retained elastic mode (or one per mode).
        None: the model file's ``damping`` spec, else
        :data:`~discus_ros.core.damping.DEFAULT_DAMPING_RATIO`.
    max_modes : int, optional
        Retain at most this many elastic modes (default: all, or the lowest
        100 for models on the sparse solver path).
    max_frequency_hz : float, optional
        Retain only elastic modes up to this frequency (Hz).
    residual_correction : bool
        Add the static response of the truncated modes to loads and poses
        (mode-acceleration method); False gives mode-displacement estimates.
    component_damping : bool
        Add the model's interface and appendage damping (projected on the modes).
    modes : ModalResult, optional
        Reuse an eigen-solution (its lowest modes are retained).
    recovery_dtype : numpy dtype, optional
        Precision of the maps from the modal state to loads and poses. None
        (default): ``float64`` while the maps have at most
        :data:`~discus_ros.core.recovery.FLOAT64_RECOVERY_LIMIT` entries, else
        ``float32``, which halves the memory traffic of a large model's step
        (it is memory bound) at a relative cost of about 1e-7 in the elastic
        part of the outputs. The modal state, the integration and the wrench
        feed-through stay float64.
    pose_reference : {'primary', 'mean_axes'}
        Poses relative to the primary module's body (default) or in the
        station's mean axes (module docstring).
    max_force_n, max_torque_nm : float
        Bounds on the force and torque magnitudes of one wrench
        (:data:`MAX_FORCE_N`, :data:`MAX_TORQUE_NM`): a larger wrench is refused
        where it enters (:meth:`wrench`), so that no finite but absurd input
        can overflow the state. Public attributes of the same names: they may be
        changed at run time (the response node does when its parameters change);
        the maps do not depend on them.
    solver : {'auto', 'dense', 'sparse'}
        The eigen-solver when ``modes`` is not given (:func:`~discus_ros.core.modes.solve_modes`).

    Attributes
    ----------
    frame_names : list of str
        Frames a wrench may act at: module frames, appendage nodes
        (``'<appendage>/<node>'``), load points.
    interface_names : list of str
        Children whose interface load is recovered: the non-primary modules,
        then the appendages, in model order.
    pose_names : list of str
        Frames whose pose is recovered: module frames, appendage mounts (named
        after the appendage), appendage nodes.
    mode_count : int
        Number of retained elastic modes.
    frequencies_hz : ndarray (k,)
        Their frequencies (Hz).
    damping_ratios : ndarray (k,)
        Their modal damping ratios (without the component damping).
    rigid_body_modes : int
        Number of zero-frequency modes (6, plus mechanisms).
    basis : ndarray (n, N)
        The retained modes :math:`[\Phi_r, \Phi_e]` (mass-normalised), read-only use.
    omega_rad_s, damping : ndarray (N,)
        :math:`\omega_m` and :math:`d_m` of every retained mode, zero-frequency modes first.
    frames : StationFrames
        The station's named frames and their maps.
    recovery : Recovery
        The output maps: rows ``[loads | poses | rigid body]``.
    input_maps : ndarray (F, N + rows, 6)
        Per wrench frame: its modal input :math:`\Phi^T J_F^T` and the outputs'
        feed-through.

    """

    def __init__(self, station, damping_ratio=None, max_modes=None, max_frequency_hz=None,
                 residual_correction=True, component_damping=True, modes=None,
                 recovery_dtype=None, pose_reference='primary', max_force_n=MAX_FORCE_N,
                 max_torque_nm=MAX_TORQUE_NM, solver='auto'):
        for name, bound in (('max_force_n', max_force_n), ('max_torque_nm', max_torque_nm)):
            if not (isinstance(bound, (int, float)) and math.isfinite(bound) and bound > 0):
                raise InputError(f'{name} must be a finite number > 0, got {bound!r}')
        self.max_force_n = float(max_force_n)
        self.max_torque_nm = float(max_torque_nm)
        if pose_reference not in POSE_REFERENCES:
            raise InputError(f'pose reference must be one of {", ".join(POSE_REFERENCES)}, '
                             f'got {pose_reference!r}')
        if modes is None:
            modes = solve_modes(station, count=max_modes, max_frequency_hz=max_frequency_hz,
                                method=solver)
        elif max_modes is not None or max_frequency_hz is not None:
            keep = np.ones(modes.count, dtype=bool)
            if max_modes is not None:
                keep[int(max_modes):] = False
            if max_frequency_hz is not None:
                keep &= modes.frequencies_hz <= max_frequency_hz
            modes = ModalResult(modes.system, modes.frequencies_hz[keep], modes.shapes[:, keep],
                                modes.rigid_body_shapes, modes.method)
        system = modes.system if isinstance(modes.system, System) else assemble(station)
        self.station = station
        self.system = system
        self.modes = modes
        self.residual_correction = bool(residual_correction)
        self.component_damping = bool(component_damping)
        self.pose_reference = pose_reference
        self.frequencies_hz = np.array(modes.frequencies_hz)
        self.mode_count = len(self.frequencies_hz)
        self.rigid_body_modes = n0 = modes.rigid_body_modes
        self.damping_ratios = modal_damping_ratios(station.damping, self.mode_count,
                                                   damping_ratio)
        self.basis = np.hstack([modes.rigid_body_shapes, modes.shapes])     # n x N
        self.omega_rad_s = np.concatenate([np.zeros(n0), 2.0 * np.pi * self.frequencies_hz])
        self.omega_squared = self.omega_rad_s ** 2
        self.damping = modal_damping(
            self.basis, self.omega_rad_s, self.damping_ratios, n0,
            system.component_damping if self.component_damping else None)
        self.n_modal = self.basis.shape[1]

        frames = self.frames = station_frames(station, system)
        self.frame_names = list(frames.wrench_names)
        self.pose_names = list(frames.pose_names)
        self.interface_names = list(frames.interface_names)
        self.nominal_rotations = frames.nominal_rotations
        self.nominal_positions = frames.nominal_positions
        self.nominal_quaternions = frames.nominal_quaternions
        self.quaternion_left = quaternion_left_matrices(frames.nominal_quaternions)

        n = system.dof
        unit_loads = frames.wrench_maps.reshape(-1, n).T                  # n x 6F
        resid = None
        if self.residual_correction:
            resid = residual_flexibility(station, system, modes.rigid_body_shapes, modes.shapes,
                                         self.frequencies_hz, unit_loads)
        load_maps = interface_load_maps(station, system, frames, self.basis, self.damping,
                                        self.residual_correction, self.component_damping)
        self.recovery, feed = build_recovery(
            station, system, frames, load_maps, self.basis, self.omega_squared, self.damping,
            n0, resid, pose_reference, recovery_dtype)
        self.recovery_dtype = self.recovery.dtype
        self.n_load_rows = 6 * len(self.interface_names)
        self.n_pose_rows = 6 * len(self.pose_names)
        n_frames = len(self.frame_names)
        full = np.vstack([self.basis.T @ unit_loads, feed])       # (N + rows) x 6F
        self.input_maps = np.ascontiguousarray(
            full.reshape(full.shape[0], n_frames, 6).transpose(1, 0, 2))

    # ------------------------------------------------------------------ frames and wrenches

    @property
    def pose_frame_id(self):
        """Return the frame the poses are given in: ``<primary>`` or ``<primary>/mean_axes``."""
        primary = self.station.primary.name
        return primary if self.pose_reference == 'primary' else f'{primary}/mean_axes'

    def frame_index(self, name):
        """Return the index of wrench frame ``name`` (InputError if unknown)."""
        index = self.frames.wrench_index(name)
        if index is None:
            raise InputError(f'wrench at {name!r}: unknown frame (frames: '
                             + ', '.join(self.frame_names) + ')')
        return index

    def wrench(self, frame, value):
        """
        Check a wrench at ``frame``; return it as an :class:`AppliedWrench`.

        Raises
        ------
        InputError
            Unknown frame, not 6 finite numbers, or a force or torque beyond
            ``max_force_n`` / ``max_torque_nm``.

        """
        index = self.frame_index(frame)
        w = _wrench_value(frame, value)
        for part, bound, unit, name in ((w[:3], self.max_force_n, 'N', 'force'),
                                        (w[3:], self.max_torque_nm, 'N m', 'torque')):
            size = math.hypot(*part)            # scaled: no overflow for finite parts
            if not size <= bound:
                raise InputError(f'wrench at {frame!r}: {name} {size:.3g} {unit} exceeds the '
                                 f'bound {bound:.3g} {unit} (max_{name}_'
                                 f'{"n" if name == "force" else "nm"})')
        w.flags.writeable = False
        return AppliedWrench(frame, index, w)

    def wrenches(self, wrenches):
        """Check a mapping frame -> 6 numbers; return a tuple of :class:`AppliedWrench`."""
        if not wrenches:
            return ()
        return tuple(self.wrench(name, w) for name, w in wrenches.items())

    def input_vector(self, wrenches):
        r"""
        Return the input vector of checked wrenches: modal forces, then feed-through.

        Parameters
        ----------
        wrenches : iterable of AppliedWrench
            Wrenches acting together (made by :meth:`wrench`).

        Returns
        -------
        ndarray (N + output rows,)
            :math:`[\Phi^T f;\; D w]`: the modal forces of the retained modes and the
            wrenches' direct contribution to the outputs.

        """
        u = np.zeros(self.input_maps.shape[1])
        for w in wrenches:
            u += self.input_maps[w.index] @ w.value
        return u

    def generalised_force(self, wrenches):
        """Return f = sum J_F^T w_F (n,) in the paper's coordinates (a mapping frame -> 6)."""
        f = np.zeros(self.system.dof)
        for w in self.wrenches(wrenches):
            f += self.frames.wrench_maps[w.index].T @ w.value
        return f

    def rigid_body_acceleration(self, wrenches):
        """Return the primary's rigid-body (drift) acceleration (6,) under ``wrenches``."""
        n6 = min(6, self.rigid_body_modes)
        u = self.input_vector(self.wrenches(wrenches))[:n6]
        return self.basis[:6, :n6] @ u

    def frame_map(self, name):
        """Return J_F (6, n): small motion of frame ``name`` from the paper's coordinates."""
        return self.frames.wrench_maps[self.frame_index(name)].copy()

    def shapes(self):
        """Return the retained modal basis [Phi_r, Phi_e] (n, n0 + k)."""
        return self.basis.copy()


@dataclass(frozen=True)
class RunResult:
    """
    What :meth:`ResponseSimulator.run` recorded.

    Samples are taken every ``every`` steps (at ``every * dt``, ``2 every * dt``, ...);
    the peaks are over every step of the run.

    Attributes
    ----------
    times : ndarray (L,)
        Sample times (s).
    interface_loads : ndarray (L, C, 6)
        Interface loads (N, N m), children in ``interface_names`` order.
    positions : ndarray (L, P, 3) or None
        Pose positions (m, primary axes), ``pose_names`` order (None: not recorded).
    quaternions : ndarray (L, P, 4) or None
        Pose orientations ``[x, y, z, w]``.
    rigid_positions : ndarray (L, 3) or None
        :meth:`ResponseSimulator.rigid_body` position at the samples.
    rigid_quaternions : ndarray (L, 4) or None
        Its orientation.
    load_peaks : ndarray (C, 6)
        Largest magnitude of each load component over the run.
    load_peak_times : ndarray (C, 6)
        The time of each peak (s; the first time it was reached).
    interface_names, pose_names : tuple of str
        Row names.
    modal_states : ndarray (L, 2 (n0 + k)) or None
        The modal state at the samples, in the layout of
        :attr:`ResponseSimulator.modal_state` (with ``poses``).

    """

    times: np.ndarray
    interface_loads: np.ndarray
    positions: Optional[np.ndarray]
    quaternions: Optional[np.ndarray]
    rigid_positions: Optional[np.ndarray]
    rigid_quaternions: Optional[np.ndarray]
    load_peaks: np.ndarray
    load_peak_times: np.ndarray
    interface_names: tuple
    pose_names: tuple
    modal_states: Optional[np.ndarray] = None


class ResponseSimulator:
    """
    State of a forced response and its exact stepping.

    Parameters
    ----------
    model : ResponseModel
        The precomputed model; the simulator starts at rest.

    """

    def __init__(self, model):
        self.model = model
        self._steps = StepCache(model.omega_rad_s, model.damping)
        self._n = model.n_modal
        self._feed = np.zeros(model.input_maps.shape[1])
        self._x = np.zeros(self._n)
        self._v = np.zeros(self._n)
        self.time = 0.0
        self._out = None

    def reset(self):
        """Put the station at rest at time 0 with no wrench."""
        self._x[:] = 0.0
        self._v[:] = 0.0
        self._feed = np.zeros_like(self._feed)
        self.time = 0.0
        self._out = None

    @property
    def modal_state(self):
        """Return [rigid q (n0), rigid q_dot (n0), elastic eta (k), eta_dot (k)] (copy)."""
        n0 = self.model.rigid_body_modes
        x, v = self._x, self._v
        return np.concatenate([x[:n0], v[:n0], x[n0:], v[n0:]])

    def set_modal_state(self, state):
        """Set the modal state (the layout of :attr:`modal_state`); keeps the held wrenches."""
        n0 = self.model.rigid_body_modes
        k = self.model.mode_count
        s = np.asarray(state, dtype=float)
        if s.shape != (2 * (n0 + k),) or not np.all(np.isfinite(s)):
            raise InputError(f'modal state: expected {2 * (n0 + k)} finite numbers')
        self._x = np.concatenate([s[:n0], s[2 * n0:2 * n0 + k]])
        self._v = np.concatenate([s[n0:2 * n0], s[2 * n0 + k:]])
        self._out = None

    def health(self):
        """
        Return None when the state is a physical one, else the reason it is not (one line).

        Unhealthy: a non-finite modal coordinate or output, or one beyond
        :data:`STATE_LIMIT` (the squares and map products would overflow). A
        caller that finds it unhealthy resets the simulator (the node does,
        with an ERROR on /diagnostics): a non-finite state never recovers.
        """
        for name, vec in (('modal state', self._x), ('modal velocity', self._v),
                          ('outputs', self._outputs())):
            with np.errstate(invalid='ignore'):
                big = np.max(np.abs(vec)) if vec.size else 0.0
            if not np.isfinite(big):
                return f'{name} not finite'
            if big > STATE_LIMIT:
                return f'{name} beyond {STATE_LIMIT:g}'
        return None

    def modal_coordinates(self):
        """Return (x, v): modal displacements and velocities in the basis order (copies)."""
        return self._x.copy(), self._v.copy()

    def reconfigure(self, model, x, v):
        """
        Continue on another model (a new configuration) from the modal state ``(x, v)``.

        The time is kept; the held input is cleared (the caller sets the wrenches acting
        in the new configuration). :func:`discus_ros.core.configuration.carry_state`
        gives ``(x, v)`` from the physical state.
        """
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        if x.shape != (model.n_modal,) or v.shape != (model.n_modal,):
            raise InputError(f'reconfigure: expected {model.n_modal} modal coordinates, got '
                             f'{x.shape} and {v.shape}')
        self.model = model
        self._steps = StepCache(model.omega_rad_s, model.damping)
        self._n = model.n_modal
        self._feed = np.zeros(model.input_maps.shape[1])
        self._x, self._v = x.copy(), v.copy()
        self._out = None

    def coordinates(self, drift=False):
        """
        Return the paper's generalised coordinates q = Phi x of the retained modes (n,).

        Parameters
        ----------
        drift : bool
            Include the free-body drift (the first six rigid-body modes).
            By default it is left out, as in the poses: q is then the elastic
            deformation (mechanism modes, if any, included). The static part of
            truncated modes (residual correction) is not included.

        Returns
        -------
        ndarray (n,)

        """
        shapes = self.model.basis
        if drift:
            return shapes @ self._x
        n6 = min(6, self.model.rigid_body_modes)
        return shapes[:, n6:] @ self._x[n6:]

    # ------------------------------------------------------------------ stepping

    def set_wrenches(self, wrenches=None):
        """
        Set the wrenches acting now, without advancing (their feed-through shows in outputs).

        :meth:`step` holds its wrenches over the step and leaves them acting at
        its end; a caller whose input changes exactly at the current time sets
        the new value here, so that the outputs at this instant are
        ``C x + D u`` with the new ``u``. The state is unchanged.

        Raises
        ------
        InputError
            Unknown frame or not 6 finite numbers; nothing is changed.

        """
        self.hold_input(self.model.input_vector(self.model.wrenches(wrenches)))

    def hold_input(self, u):
        """
        Set the input acting now, without advancing: see :meth:`set_wrenches`.

        ``u`` is an input vector of :meth:`ResponseModel.input_vector` (not checked).
        """
        self._feed = u
        self._out = None

    def step(self, dt, wrenches=None):
        """
        Advance by ``dt`` seconds with ``wrenches`` held constant over the step.

        Parameters
        ----------
        dt : float
            Step (s), finite and > 0; may differ from call to call.
        wrenches : dict, optional
            Frame name -> ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m) in that frame's
            axes. Frames not named carry no wrench.

        Raises
        ------
        InputError
            Unknown frame, not 6 finite numbers, or a bad ``dt``; the state is
            then unchanged.

        """
        h = _check_dt(dt)
        self.step_input(h, self.model.input_vector(self.model.wrenches(wrenches)))

    def step_input(self, dt, u):
        """
        Advance by ``dt`` seconds with the input vector ``u`` held over the step.

        The per-period path of a caller that has already checked its wrenches
        (:meth:`ResponseModel.input_vector`); ``dt`` is not checked either.
        """
        c_y, c_v, c_u = self._steps(dt)
        new = c_y * self._x
        new += c_v * self._v
        new += c_u * u[:self._n]
        self._x, self._v = new
        self._feed = u
        self.time += dt
        self._out = None

    # ------------------------------------------------------------------ outputs

    def _outputs(self):
        if self._out is None:
            self._out = self.model.recovery.apply(self._x, self._v, self._feed[self._n:])
        return self._out

    def interface_load_array(self):
        """Return the interface loads as an array (children, 6), order of interface_names."""
        return self._outputs()[:self.model.n_load_rows].reshape(-1, 6)

    def pose_arrays(self):
        """Return (positions (P, 3), quaternions (P, 4)) in the order of pose_names."""
        return _poses(self.model, self._outputs())

    def interface_loads(self):
        """Return dict child -> (6,) wrench the parent exerts on it (interface, child axes)."""
        return dict(zip(self.model.interface_names, self.interface_load_array()))

    def poses(self):
        """Return dict frame -> (position (3,), quaternion xyzw (4,)), see ``pose_reference``."""
        pos, quat = self.pose_arrays()
        return dict(zip(self.model.pose_names, zip(pos, quat)))

    def rigid_body(self):
        """
        Return (position (3,), quaternion xyzw (4,)) of the primary's motion.

        With ``pose_reference='primary'``: the primary module's whole motion
        (drift and elastic motion), so that a frame's inertial pose is this
        pose composed with the frame's pose. With ``'mean_axes'``: the drift
        along the 6 rigid-body modes.
        """
        return _rigid(self.model, self._outputs())

    # ------------------------------------------------------------------ batch runs

    def run(self, dt, steps, wrenches=None, every=1, poses=True, chunk=256, sink=None):
        """
        Advance ``steps`` steps of ``dt`` under constant wrenches, vectorised over time.

        The result equals ``steps`` calls of :meth:`step` (the discretisation is
        exact, so the state after step *j* is the exact response at ``j * dt``).

        Parameters
        ----------
        dt : float
            Step (s), > 0.
        steps : int
            Number of steps.
        wrenches : dict, optional
            Held over the whole run.
        every : int
            Record every ``every``-th step (the peaks are over every step).
        poses : bool
            Recover the poses and the rigid body at the samples too.
        chunk : int
            Steps computed at once (small enough for the arrays to stay in cache).
        sink : callable, optional
            Called with a :class:`RunResult` per chunk of samples (to stream a
            long run); the returned result then holds the peaks and no samples.

        Returns
        -------
        RunResult

        """
        h = _check_dt(dt)
        steps = int(steps)
        every = max(1, int(every))
        chunk = max(1, int(chunk))
        m = self.model
        u = m.input_vector(m.wrenches(wrenches))
        n, n_loads = self._n, m.n_load_rows
        loads_rec = m.recovery.select(0, n_loads).without_acceleration()
        rest_rec = m.recovery.select(n_loads, m.recovery.rows).without_acceleration()
        feed_loads, feed_rest = u[n:n + n_loads], u[n + n_loads:]
        peaks = np.zeros(n_loads)
        peak_times = np.zeros(n_loads)
        kept = []
        t0 = self.time
        length = min(chunk, max(steps, 1))
        a11, a12, a21, a22, g1, g2 = step_table(m.omega_rad_s, m.damping, h, length)
        g1 = g1 * u[:n]             # the input is constant over the run
        g2 = g2 * u[:n]
        done = 0
        while done < steps:
            count = min(length, steps - done)
            x, v = self._x, self._v
            xs = a11[:count] * x
            xs += a12[:count] * v
            xs += g1[:count]
            vs = a21[:count] * x
            vs += a22[:count] * v
            vs += g2[:count]
            index = np.arange(done + 1, done + count + 1)
            times = t0 + h * index
            loads = loads_rec.apply(xs, vs, feed_loads)
            mag = np.abs(loads)
            best = np.argmax(mag, axis=0)
            top = mag[best, np.arange(n_loads)]
            better = top > peaks
            peaks[better] = top[better]
            peak_times[better] = times[best[better]]
            pick = index % every == 0
            if pick.any():
                rec = _record(m, times[pick], loads[pick],
                              rest_rec.apply(xs[pick], vs[pick], feed_rest) if poses else None,
                              (xs[pick], vs[pick]) if poses else None)
                if sink is not None:
                    sink(rec)
                else:
                    kept.append(rec)
            self._x, self._v = xs[-1].copy(), vs[-1].copy()
            done += count
        self.time = t0 + h * steps
        self._feed = u
        self._out = None
        return _concatenate(m, kept, peaks, peak_times, poses)


def _poses(model, out):
    """Return (positions, quaternions) (..., P, 3/4) from output rows (..., rows)."""
    start = model.n_load_rows
    d = out[..., start:start + model.n_pose_rows].reshape(out.shape[:-1] + (-1, 6))
    return (model.nominal_positions + d[..., :3],
            small_rotation_quaternions(model.nominal_quaternions, d[..., 3:],
                                       model.quaternion_left))


def _rigid(model, out):
    """Return (position, quaternion) (..., 3/4) of the rigid-body rows of the outputs."""
    d = out[..., model.n_load_rows + model.n_pose_rows:]
    quat = small_rotation_quaternions(_IDENTITY_QUATERNION, d[..., None, 3:])[..., 0, :]
    return d[..., :3].copy(), quat


def _record(model, times, loads, rest, states=None):
    """Return the samples of one chunk (``rest``: the pose and rigid rows, or None)."""
    names = (tuple(model.interface_names), tuple(model.pose_names))
    pos = quat = rpos = rquat = modal = None
    if rest is not None:
        full = np.concatenate([loads, rest], axis=1)
        pos, quat = _poses(model, full)
        rpos, rquat = _rigid(model, full)
    if states is not None:
        n0 = model.rigid_body_modes
        x, v = states
        modal = np.concatenate([x[:, :n0], v[:, :n0], x[:, n0:], v[:, n0:]], axis=1)
    return RunResult(times, loads.reshape(len(times), -1, 6), pos, quat, rpos, rquat,
                     None, None, *names, modal_states=modal)


def _concatenate(model, parts, peaks, peak_times, poses):
    """Return one :class:`RunResult` from the chunks kept and the peaks."""
    def cat(attr, shape):
        if not poses and attr not in ('times', 'interface_loads'):
            return None
        if not parts:
            return np.zeros(shape)
        return np.concatenate([getattr(p, attr) for p in parts])

    c, p = len(model.interface_names), len(model.pose_names)
    return RunResult(cat('times', (0,)), cat('interface_loads', (0, c, 6)),
                     cat('positions', (0, p, 3)), cat('quaternions', (0, p, 4)),
                     cat('rigid_positions', (0, 3)), cat('rigid_quaternions', (0, 4)),
                     peaks.reshape(-1, 6), peak_times.reshape(-1, 6),
                     tuple(model.interface_names), tuple(model.pose_names),
                     modal_states=cat('modal_states', (0, 2 * model.n_modal)))


def _wrench_value(name, value):
    """Return one wrench as a float array (6,): 6 finite numbers (InputError naming the frame)."""
    try:
        w = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f'wrench at {name!r}: expected 6 numbers') from None
    if w.shape != (6,):
        raise InputError(f'wrench at {name!r}: expected 6 numbers [Fx, Fy, Fz, Mx, My, Mz], '
                         f'got shape {w.shape}')
    if not np.all(np.isfinite(w)):
        raise InputError(f'wrench at {name!r}: non-finite component')
    return w


def _check_dt(dt):
    try:
        h = float(dt)
    except (TypeError, ValueError):
        raise InputError(f'step: dt must be a number of seconds, got {dt!r}') from None
    if not math.isfinite(h) or h <= 0.0:
        raise InputError(f'step: dt must be a finite number > 0 s, got {dt!r}')
    return h
