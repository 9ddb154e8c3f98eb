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
motion (:mod:`discus_ros.core.response.frame_maps`). The pieces, one module each:

* damping :math:`d_m` (modal ratios plus projected component damping):
  :mod:`discus_ros.core.response.damping`;
* the exact zero-order-hold step of every mode: :mod:`discus_ros.core.response.discretisation`;
* interface loads, poses and the primary's motion as linear maps of the
  modal state and the wrenches (with the static correction of the truncated
  modes): :mod:`discus_ros.core.response.recovery`.

:class:`ResponseModel` puts them together for one station; a wrench enters
through :meth:`ResponseModel.wrench` (the one check) as an
:class:`AppliedWrench`. :class:`ResponseSimulator` holds a state and steps it;
:meth:`ResponseSimulator.run` integrates a run of constant wrenches
vectorised over time and returns a :class:`RunResult` (both in
:mod:`discus_ros.core.response.simulator`).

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

import numpy as np

from .damping import modal_damping, modal_damping_ratios
from .frame_maps import station_frames
from .recovery import (build_recovery, interface_load_maps, internal_load_names,
                       INTERNAL_LOAD_UNITS, POSE_REFERENCES, residual_flexibility)
from ..errors import InputError
from ..frames import quaternion_left_matrices
from ..modes import assemble, ModalResult, solve_modes, System

#: Default bound on a wrench's force (N): 100 MN, three times a Saturn V first stage's thrust,
#: orders of magnitude above any thruster, arm or docking load on a station.
MAX_FORCE_N = 1.0e8
#: Default bound on a wrench's torque (N m): that force at 10 m.
MAX_TORQUE_NM = 1.0e9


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
        :data:`~discus_ros.core.response.damping.DEFAULT_DAMPING_RATIO`.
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
        :data:`~discus_ros.core.response.recovery.FLOAT64_RECOVERY_LIMIT` entries, else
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
    internal_load_names, internal_load_quantities, internal_load_units : list of str
        The appendages' internal loads, ``'<appendage>.<load>'`` in model order, their
        quantities (``force``, ``moment``, ``stress``) and SI units (N, N m, Pa).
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
        The output maps: rows ``[loads | poses | rigid body | internal loads]``.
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
        self.internal_load_names, self.internal_load_quantities = internal_load_names(station)
        self.internal_load_units = [INTERNAL_LOAD_UNITS[q] for q in self.internal_load_quantities]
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
        self.n_internal_rows = len(self.internal_load_names)
        self.internal_start = self.n_load_rows + self.n_pose_rows + 6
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
