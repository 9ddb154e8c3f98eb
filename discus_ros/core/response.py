r"""
Forced modal response: damping, exact discretisation, interface loads and poses.

The station's motion is expanded on its free-free modes (:mod:`discus_ros.core.modes`),

.. math:: q = \Phi_r \xi + \Phi_e \eta \;(+\; q_{res}),

with :math:`\Phi_r` the ``n0`` mass-normalised zero-frequency modes (the 6
rigid-body modes first, then one per mechanism DOF of a singular interface) and
:math:`\Phi_e` the ``k`` retained elastic modes. Every modal coordinate obeys

.. math:: \ddot y_m + d_m \dot y_m + \omega_m^2 y_m = \phi_m^T f, \qquad
          f = \sum_{\text{frames}} J_F^T w_F,

where :math:`w_F` is a wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` at the origin of frame
*F*, in *F*'s axes, and :math:`J_F` (6 x n) maps the generalised coordinates to
the small motion of that frame (:mod:`discus_ros.core.frames` conventions).

Damping. :math:`d_m = 2\zeta_m\omega_m + \phi_m^T C \phi_m`: a modal damping
ratio :math:`\zeta_m` for every elastic mode (``damping_ratio``, else the model
file's ``damping`` spec, else 0.5 %), *plus* the component damping *C*
(interface damping matrices and appendage damping ratios, ``System.
component_damping``) projected on each mode. The off-diagonal terms of
:math:`\Phi^T C \Phi` are dropped (classical normal-mode damping), which keeps
the modes uncoupled; for light damping the error is of second order in the
damping. The zero-frequency modes get only the projected component damping
(zero for the 6 rigid-body modes, possibly not for a damped mechanism).

Integration. Over a step *h* the wrenches are held constant (zero-order hold),
so each mode advances exactly by

.. math::

    \begin{bmatrix} y \\ \dot y \end{bmatrix}_{t+h} = e^{A h}
    \begin{bmatrix} y \\ \dot y \end{bmatrix}_t + \int_0^h e^{A s}\,ds\, b\, u,
    \qquad A = \begin{bmatrix} 0 & 1 \\ -\omega^2 & -d \end{bmatrix},
    \; b = \begin{bmatrix} 0 \\ 1 \end{bmatrix}.

The 2 x 2 exponential and its integral are evaluated for all modes at once
(:func:`zoh_discretise`) by a balanced Taylor series with scaling and squaring,
which is exact to rounding in every regime (undamped, under-, critically and
over-damped, rigid-body double integrators, damped mechanisms) and for any
step; the result is cached per step size, so a constant step costs a few
element-wise vector operations.

Outputs. Every output is linear in the modal state and the held wrenches, so
it is one product of a precomputed map with the state:

* interface loads, for every non-primary module and every appendage: the
  wrench the parent exerts on the child at the interface point (child frame
  origin, or appendage mount), in the child's axes. Rigid interfaces:
  :math:`-(K_i q_i + C_i \dot q_i)`, *q_i* the child-minus-parent relative
  motion (the spring is stretched by *q_i*, so it pulls the child back).
  Appendages: the rate of change of the appendage's momentum about the mount
  minus the external wrenches on it (force summation).
  With ``residual_correction`` (the mode-acceleration method) the
  displacement includes the static response of the truncated elastic modes,
  :math:`q_{res} = (G_e - \Phi_e\Omega_e^{-2}\Phi_e^T) f`, where
  :math:`G_e = E^T G_c E` is the inertia-relief flexibility of the free
  station (:math:`E = I - M\Phi_r\Phi_r^T` balances the load by rigid-body
  inertia, :math:`G_c` is the block-diagonal flexibility with the primary
  held). Without it, the loads are the mode-displacement estimates (the
  appendage root from its modal equation, :math:`-L^T\Omega_a^2 a` and
  inertia terms). With all modes kept both agree with the full model.
* poses of the module frames, appendage mounts and appendage nodes in the
  primary module's frame, position and quaternion ``[x, y, z, w]``, from the
  elastic (and mechanism) motion only. The rigid-body drift of the free
  station, the part of the motion along the 6 rigid-body modes, is reported
  separately as the translation and rotation of the primary's frame
  (:meth:`ResponseSimulator.rigid_body`). Small-motion (linear) theory
  throughout: poses are the nominal ones composed with the small motion.

Modal damping forces are not located anywhere in the structure, so they are
not part of a rigid interface's load (only its own damper is); at a steady
state they vanish.
"""

from dataclasses import dataclass
import math

import numpy as np

from .assembly import assemble, System
from .errors import InputError
from .frames import matrix_to_quaternion, motion_transform, rotation_vector_to_matrix
from .modes import ModalResult, solve_modes

#: Modal damping ratio of every elastic mode when neither the caller nor the model gives one.
DEFAULT_DAMPING_RATIO = 0.005

# Taylor degree and the norm of the scaled step matrix: remainder < 0.5**17 / 17! ~ 2e-20.
_TAYLOR_DEGREE = 16
_SCALED_NORM = 0.5
#: Largest output map (entries) kept in float64 by default; larger ones are float32.
FLOAT64_RECOVERY_LIMIT = 200000
#: Number of step sizes whose discretisation a simulator keeps.
_CACHE_SIZE = 16


# ---------------------------------------------------------------------------- discretisation

def zoh_discretise(omega, damping, dt):
    r"""
    Return the exact zero-order-hold discretisation of uncoupled 2nd-order modes.

    For :math:`\ddot y + d\,\dot y + \omega^2 y = u` with *u* constant over a
    step *dt*, returns ``(a11, a12, a21, a22, g1, g2)`` such that

    .. math::

        y^+ = a_{11} y + a_{12} \dot y + g_1 u, \qquad
        \dot y^+ = a_{21} y + a_{22} \dot y + g_2 u .

    Parameters
    ----------
    omega : array_like
        Natural circular frequencies (rad/s), >= 0 (0: a free integrator).
    damping : array_like
        Damping coefficients *d* (1/s), >= 0 (:math:`2\zeta\omega` for a mode).
    dt : float or array_like
        Step sizes (s), > 0; broadcast against ``omega``.

    Returns
    -------
    tuple of ndarray
        The six coefficient arrays, of the broadcast shape.

    Notes
    -----
    The state is balanced (:math:`x = \omega y`) so that the step matrix is
    :math:`\begin{bmatrix}0&\omega\\-\omega&-d\end{bmatrix}`; with
    :math:`\psi(X) = \sum_j X^j/(j+1)!`, :math:`e^X = I + X\psi(X)` and the
    input integral is :math:`h\,\psi(X)\,b`. The step is divided by
    :math:`2^s` until the norm is below 1/2, the series summed by Horner's
    rule, and the result squared back *s* times
    (:math:`\Gamma_{2h} = \Gamma_h + e^{Ah}\Gamma_h`). A rigid mode (nilpotent
    *A*) needs no squaring and gives :math:`h^2/2` and *h* exactly.

    """
    w = np.asarray(omega, dtype=float)
    d = np.asarray(damping, dtype=float)
    h = np.asarray(dt, dtype=float)
    w, d, h = np.broadcast_arrays(w, d, h)
    c = np.where(w > 0.0, w, 1.0)
    ww = w * w / c
    norm = (np.maximum(c, ww + d)) * h
    with np.errstate(divide='ignore'):
        s = np.ceil(np.log2(np.maximum(norm, 1e-300) / _SCALED_NORM))
    s = np.clip(s, 0, None).astype(int)
    tau = h / np.exp2(s)
    x12 = c * tau
    x21 = -ww * tau
    x22 = -d * tau
    # Horner: psi = I + X psi / j for j = degree+1 .. 2.
    p11 = np.ones_like(tau)
    p12 = np.zeros_like(tau)
    p21 = np.zeros_like(tau)
    p22 = np.ones_like(tau)
    for j in range(_TAYLOR_DEGREE + 1, 1, -1):
        inv = 1.0 / j
        n11 = 1.0 + x12 * p21 * inv
        n12 = x12 * p22 * inv
        n21 = (x21 * p11 + x22 * p21) * inv
        n22 = 1.0 + (x21 * p12 + x22 * p22) * inv
        p11, p12, p21, p22 = n11, n12, n21, n22
    a11 = 1.0 + x12 * p21
    a12 = x12 * p22
    a21 = x21 * p11 + x22 * p21
    a22 = 1.0 + x21 * p12 + x22 * p22
    g1 = tau * p12
    g2 = tau * p22
    smax = int(s.max()) if s.size else 0
    for i in range(smax):
        m = s > i
        n_g1 = g1 + a11 * g1 + a12 * g2
        n_g2 = g2 + a21 * g1 + a22 * g2
        n11 = a11 * a11 + a12 * a21
        n12 = a11 * a12 + a12 * a22
        n21 = a21 * a11 + a22 * a21
        n22 = a21 * a12 + a22 * a22
        if m.all():
            a11, a12, a21, a22, g1, g2 = n11, n12, n21, n22, n_g1, n_g2
        else:
            a11, a12, a21, a22 = (np.where(m, n11, a11), np.where(m, n12, a12),
                                  np.where(m, n21, a21), np.where(m, n22, a22))
            g1, g2 = np.where(m, n_g1, g1), np.where(m, n_g2, g2)
    # Undo the balancing x = c y.
    return a11, a12 / c, a21 * c, a22, g1 / c, g2


# ---------------------------------------------------------------------------- damping

def modal_damping_ratios(spec, count, damping_ratio=None):
    """
    Return the modal damping ratio of each of ``count`` elastic modes.

    Parameters
    ----------
    spec : DampingSpec
        The model file's ``damping`` (default ratio and per-range overrides,
        elastic modes numbered from 1).
    count : int
        Number of retained elastic modes.
    damping_ratio : float or array_like, optional
        Replaces the model's spec: one ratio for every mode, or one per mode.

    Returns
    -------
    ndarray (count,)

    """
    if damping_ratio is not None:
        zeta = np.broadcast_to(np.asarray(damping_ratio, dtype=float), (count,)).copy()
        if not np.all(np.isfinite(zeta)) or np.any(zeta < 0):
            raise InputError(f'damping ratio must be finite and >= 0, got {damping_ratio!r}')
        return zeta
    base = DEFAULT_DAMPING_RATIO if spec is None or spec.ratio is None else spec.ratio
    zeta = np.full(count, float(base))
    for first, last, ratio in (spec.overrides if spec is not None else ()):
        zeta[first - 1:min(last, count)] = ratio
    return zeta


# ---------------------------------------------------------------------------- model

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
    """
    Precomputed modal response model of a station.

    Parameters
    ----------
    station : Station
        A validated model.
    damping_ratio : float or array_like, optional
        Modal damping ratio of every retained elastic mode (or one per mode).
        None: the model file's ``damping`` spec, else
        :data:`DEFAULT_DAMPING_RATIO`.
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
        (default): ``float64`` while the map has at most
        :data:`FLOAT64_RECOVERY_LIMIT` entries, else ``float32``, which halves
        the memory traffic of a large model's step (it is memory bound) at a
        relative cost of about 1e-7 in the elastic part of the outputs. The
        modal state, the integration and the wrench feed-through stay float64.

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

    """

    def __init__(self, station, damping_ratio=None, max_modes=None, max_frequency_hz=None,
                 residual_correction=True, component_damping=True, modes=None,
                 recovery_dtype=None):
        if modes is None:
            modes = solve_modes(station, count=max_modes, max_frequency_hz=max_frequency_hz)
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
        self.recovery_dtype = None if recovery_dtype is None else np.dtype(recovery_dtype)
        self.frequencies_hz = np.array(modes.frequencies_hz)
        self.mode_count = len(self.frequencies_hz)
        self.rigid_body_modes = modes.rigid_body_modes
        self.damping_ratios = modal_damping_ratios(station.damping, self.mode_count,
                                                   damping_ratio)
        n0 = self.rigid_body_modes
        phi = np.hstack([modes.rigid_body_shapes, modes.shapes])     # n x N
        self._phi = phi
        omega = np.concatenate([np.zeros(n0), 2.0 * np.pi * self.frequencies_hz])
        damp = np.concatenate([np.zeros(n0), 2.0 * self.damping_ratios * omega[n0:]])
        if self.component_damping and system.component_damping.nnz:
            cphi = system.component_damping @ phi
            damp = damp + np.maximum(np.einsum('ij,ij->j', phi, cphi), 0.0)
        damp[:min(6, n0)] = 0.0      # C annihilates rigid-body motion
        self.omega_rad_s = omega
        self.omega_squared = omega ** 2
        self.damping = damp           # d_m of every mode (1/s), rigid-body modes first
        self._build_frames()
        self._build_maps()

    # ------------------------------------------------------------------ geometry

    def _module_rows(self, i):
        return self.system.kinematic_map[6 * i:6 * i + 6].toarray()

    def _build_frames(self):
        st, sysm = self.station, self.system
        n = sysm.dof
        mods = [self._module_rows(i) for i in range(sysm.n_modules)]
        self._module_maps = mods
        names, maps = [], []
        pose_names, pose_maps, pose_rot, pose_pos = [], [], [], []
        for i, m in enumerate(st.modules):
            names.append(m.name)
            maps.append(mods[i])
            pose_names.append(m.name)
            pose_maps.append(mods[i])
            pose_rot.append(sysm.rotation[i])
            pose_pos.append(sysm.position[i])
        mounts, nodes = [], []
        for j, a in enumerate(st.appendages):
            p = sysm.appendage_parent[j]
            x = sysm.mount_transform[j] @ mods[p]
            rot = sysm.rotation[p] @ a.mount_rotation
            pos = sysm.position[p] + sysm.rotation[p] @ a.mount_position
            mounts.append((a.name, x, rot, pos))
            sl = sysm.components[sysm.n_modules + j].dofs
            for nd in a.nodes:
                jn = motion_transform(np.eye(3), nd.position) @ x
                jn[:, sl] += nd.shapes.T
                nodes.append((f'{a.name}/{nd.name}', jn, rot, pos + rot @ nd.position))
        for name, jn, _, _ in nodes:
            names.append(name)
            maps.append(jn)
        index = {m.name: i for i, m in enumerate(st.modules)}
        for lp in st.load_points:
            names.append(lp.name)
            maps.append(motion_transform(lp.rotation, lp.position) @ mods[index[lp.parent]])
        for name, mp, rot, pos in mounts + nodes:
            pose_names.append(name)
            pose_maps.append(mp)
            pose_rot.append(rot)
            pose_pos.append(pos)
        self.frame_names = names
        self._frame_index = {nm: f for f, nm in enumerate(names)}
        self._frame_maps = np.array(maps).reshape(len(names), 6, n)
        self.pose_names = pose_names
        self._pose_maps = np.array(pose_maps).reshape(len(pose_names), 6, n)
        self.nominal_rotations = np.array(pose_rot).reshape(-1, 3, 3)
        self.nominal_positions = np.array(pose_pos).reshape(-1, 3)
        self.nominal_quaternions = np.array([matrix_to_quaternion(r)
                                             for r in self.nominal_rotations]).reshape(-1, 4)
        self._quaternion_left = quaternion_left_matrices(self.nominal_quaternions)
        self.interface_names = ([m.name for m in st.modules[1:]]
                                + [a.name for a in st.appendages])

    def _residual_flexibility(self, y):
        """Return (G_e - Phi_e Omega^-2 Phi_e^T) y for load columns y (n, c)."""
        sysm = self.system
        mass = sysm.mass
        phir = self.modes.rigid_body_shapes
        phie = self.modes.shapes
        # Inertia relief: balance the load by rigid-body inertia.
        ey = y - mass @ (phir @ (phir.T @ y))
        z = np.zeros_like(ey)
        for i, m in enumerate(self.station.modules[1:], start=1):
            z[6 * i:6 * i + 6] = _pseudo_inverse(m.interface.stiffness) @ ey[6 * i:6 * i + 6]
        for j, a in enumerate(self.station.appendages):
            sl = sysm.components[sysm.n_modules + j].dofs
            z[sl] = ey[sl] / (a.modal_masses * a.omega_rad_s ** 2)[:, None]
        # Keep the elastic part (M-orthogonal to the rigid-body modes).
        z = z - phir @ (phir.T @ (mass @ z))
        if phie.shape[1]:
            lam = (2.0 * np.pi * self.frequencies_hz) ** 2
            z = z - phie @ ((phie.T @ y) / lam[:, None])
        return z

    def _build_maps(self):
        st, sysm = self.station, self.system
        n = sysm.dof
        phi = self._phi
        n_modes = phi.shape[1]
        n0 = self.rigid_body_modes
        n_frames = len(self.frame_names)
        y = self._frame_maps.reshape(-1, n).T                      # n x 6F: J^T of all frames
        b = phi.T @ y                                              # modal input, N x 6F
        resid = self._residual_flexibility(y) if self.residual_correction else None

        # Exact loads l = D q + V qdot + A qddot + Ew w (+ Vm modal velocity), per child.
        n_out = 6 * len(self.interface_names)
        dmat = np.zeros((n_out, n))
        vmat = np.zeros((n_out, n))
        amat = np.zeros((n_out, n))
        ew = np.zeros((n_out, 6 * n_frames))
        vm = np.zeros((n_out, n_modes))
        row = 0
        for i, m in enumerate(st.modules[1:], start=1):
            dmat[row:row + 6, 6 * i:6 * i + 6] = -m.interface.stiffness
            if self.component_damping and m.interface.damping is not None:
                vmat[row:row + 6, 6 * i:6 * i + 6] = -m.interface.damping
            row += 6
        mphi = sysm.mass @ phi
        for j, a in enumerate(st.appendages):
            p = sysm.appendage_parent[j]
            xg = sysm.mount_transform[j] @ self._module_maps[p]    # mount motion, 6 x n
            sl = sysm.components[sysm.n_modules + j].dofs
            lt = a.participation.T                                  # 6 x modes
            r = slice(row, row + 6)
            # External wrenches on the appendage, carried to the mount.
            for nd in a.nodes:
                f = self._frame_index[f'{a.name}/{nd.name}']
                ew[r, 6 * f:6 * f + 6] -= motion_transform(np.eye(3), nd.position).T
            if self.residual_correction:
                # Force summation: momentum rate about the mount minus external wrenches.
                amat[r] = a.mass_matrix @ xg
                amat[r, sl] += lt
            else:
                # Mode displacement: the appendage's modal equation solved for its accelerations.
                lmu = lt / a.modal_masses
                amat[r] = (a.mass_matrix - lmu @ a.participation) @ xg
                dmat[r, sl] = -lt * a.omega_rad_s ** 2
                vm[r] = -lmu @ (mphi[sl] * self.damping)
                for nd in a.nodes:
                    f = self._frame_index[f'{a.name}/{nd.name}']
                    ew[r, 6 * f:6 * f + 6] += lmu @ nd.shapes
            row += 6
        # l = D Phi y + V Phi y' + A Phi y'' + ..., with y'' = u + z and z = -(w^2 y + d y'):
        # the u part is feed-through, so each output row needs at most y, z and y'.
        aphi = amat @ phi
        lx = dmat @ phi
        lv = vmat @ phi + vm
        lw = aphi @ b + ew
        if resid is not None:
            lw += dmat @ resid
        lx[:, :min(6, n0)] = 0.0        # rigid-body motion strains nothing

        # Poses: position rows in the primary frame, rotation rows in the frame's own axes.
        pm = self._pose_maps                                        # P x 6 x n
        rot = self.nominal_rotations
        px = np.einsum('pij,pjn->pin', rot, pm[:, :3] @ phi)
        rx = pm[:, 3:] @ phi
        pose_x = np.concatenate([px, rx], axis=1).reshape(-1, n_modes)
        pose_x[:, :min(6, n0)] = 0.0    # rigid-body drift is reported apart
        if resid is not None:
            pr = pm.reshape(-1, n) @ resid
            pr = pr.reshape(len(self.pose_names), 6, -1)
            pose_w = np.concatenate([np.einsum('pij,pjc->pic', rot, pr[:, :3]), pr[:, 3:]],
                                    axis=1).reshape(-1, 6 * n_frames)
        else:
            pose_w = np.zeros((pose_x.shape[0], 6 * n_frames))

        self.n_modal = n_modes
        self.n_load_rows = n_out
        x_rows = np.vstack([lx, pose_x])
        n_rows = x_rows.shape[0]
        # Rows that depend on the modules' coordinates only (rigid-interface loads, module and
        # mount poses) are cheaper through those coordinates when they outnumber them:
        # rows = P (Q y), Q = the modal rows of the module coordinates (drift removed).
        n_r = 6 * sysm.n_modules
        phys = np.vstack([dmat, np.concatenate([np.einsum('pij,pjn->pin', rot, pm[:, :3]),
                                                pm[:, 3:]], axis=1).reshape(-1, n)])
        rigid = np.any(phys[:, :n_r] != 0.0, axis=1) & ~np.any(phys[:, n_r:] != 0.0, axis=1)
        blocks = []
        if np.count_nonzero(rigid) > n_r:
            q_map = phi[:n_r].copy()
            q_map[:, :min(6, n0)] = 0.0
            rows = np.flatnonzero(rigid)
            blocks.append((_as_slice(rows), q_map, 'q', phys[rows, :n_r]))
            x_rows = np.where(rigid[:, None], 0.0, x_rows)
        for (idx, mat), src in ((_compact(x_rows), 'x'), (_compact(aphi), 'z'),
                                (_compact(lv), 'v')):
            if mat.shape[0]:
                blocks.append((idx, mat, src, None))
        if self.recovery_dtype is None:
            size = sum(mat.size for _, mat, _, _ in blocks)
            self.recovery_dtype = np.dtype(np.float64 if size <= FLOAT64_RECOVERY_LIMIT
                                           else np.float32)
        dtype = self.recovery_dtype
        #: [(rows, map, source, post)]: output rows += map @ (y, z or y') for source 'x', 'z'
        #: or 'v'; for source 'q', rows += post @ (map @ y).
        self.recovery_maps = [(idx, np.ascontiguousarray(mat, dtype=dtype), src, post)
                              for idx, mat, src, post in blocks]
        self.load_recovery_maps = []
        for idx, mat, src, post in self.recovery_maps:
            rows = np.arange(n_rows)[idx]
            keep = rows < n_out
            if keep.any():
                if post is None:
                    self.load_recovery_maps.append((_as_slice(rows[keep]),
                                                    np.ascontiguousarray(mat[keep]), src, None))
                else:
                    self.load_recovery_maps.append((_as_slice(rows[keep]), mat, src,
                                                    np.ascontiguousarray(post[keep])))
        # Per frame: modal input, load feed-through and pose feed-through of its wrench.
        full = np.vstack([b, lw, pose_w])                           # (N + outputs) x 6F
        self.input_maps = np.ascontiguousarray(
            full.reshape(full.shape[0], n_frames, 6).transpose(1, 0, 2))
        # The primary's motion along the 6 rigid-body modes (its drift).
        self.drift_map = np.ascontiguousarray(phi[:6, :min(6, n0)])

    # ------------------------------------------------------------------ helpers

    def wrench(self, frame, value):
        """
        Check a wrench at ``frame``; return it as an :class:`AppliedWrench`.

        Raises
        ------
        InputError
            Unknown frame, or not 6 finite numbers.

        """
        index = self.frame_index(frame)
        w = _wrench(frame, value).copy()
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
        ndarray (n_modal + output rows,)
            :math:`[\Phi^T f;\; D u]`: the modal forces of the retained modes and the
            wrenches' direct contribution to the outputs.

        """
        u = np.zeros(self.input_maps.shape[1])
        for w in wrenches:
            u += self.input_maps[w.index] @ w.value
        return u

    def frame_index(self, name):
        """Return the index of wrench frame ``name`` (InputError if unknown)."""
        try:
            return self._frame_index[name]
        except (KeyError, TypeError):
            raise InputError(f'wrench at {name!r}: unknown frame (frames: '
                             + ', '.join(self.frame_names) + ')') from None

    def generalised_force(self, wrenches):
        """Return f = sum J_F^T w_F (n,) in the paper's coordinates."""
        f = np.zeros(self.system.dof)
        for name, w in wrenches.items():
            f += self._frame_maps[self.frame_index(name)].T @ _wrench(name, w)
        return f

    def rigid_body_acceleration(self, wrenches):
        """Return the primary's rigid-body (drift) acceleration (6,) under ``wrenches``."""
        n6 = self.drift_map.shape[1]
        u = np.zeros(n6)
        for name, w in wrenches.items():
            u += self.input_maps[self.frame_index(name), :n6] @ _wrench(name, w)
        return self.drift_map @ u

    def frame_map(self, name):
        """Return J_F (6, n): small motion of frame ``name`` from the paper's coordinates."""
        return self._frame_maps[self.frame_index(name)].copy()

    def shapes(self):
        """Return the retained modal basis [Phi_r, Phi_e] (n, n0 + k)."""
        return self._phi.copy()


def _as_slice(rows):
    """Return a slice for a contiguous ascending run of row indices, else the indices."""
    if len(rows) and rows[-1] - rows[0] + 1 == len(rows):
        return slice(int(rows[0]), int(rows[-1]) + 1)
    return rows


def _compact(mat):
    """Return (rows, mat[rows]) for the rows of ``mat`` that are not all zero."""
    rows = np.flatnonzero(np.any(mat != 0.0, axis=1))
    return _as_slice(rows), mat[rows]


def _pseudo_inverse(stiffness, rtol=1e-10):
    """Return the pseudo-inverse of a symmetric PSD 6x6 (zero on its null space)."""
    w, v = np.linalg.eigh(stiffness)
    scale = max(w[-1], 0.0)
    keep = w > rtol * scale
    return (v[:, keep] / w[keep]) @ v[:, keep].T


def _wrench(name, value):
    """Validate one wrench: 6 finite numbers (InputError naming the frame)."""
    try:
        w = np.asarray(value, dtype=float)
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


def quaternion_left_matrices(base):
    """Return (P, 4, 4) matrices L with L @ p = base * p (Hamilton product, [x, y, z, w])."""
    b = np.asarray(base, dtype=float).reshape(-1, 4)
    x, y, z, w = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.stack([np.stack([w, -z, y, x], axis=-1),
                     np.stack([z, w, -x, y], axis=-1),
                     np.stack([-y, x, w, z], axis=-1),
                     np.stack([-x, -y, -z, w], axis=-1)], axis=1)


def small_rotation_quaternions(base, theta, left=None):
    """
    Return base * q(theta): quaternions [x, y, z, w] of R_base exp([theta]x).

    ``base`` is (P, 4), ``theta`` (..., P, 3) rotation vectors in the rotated
    frame's own axes; ``left`` optionally the precomputed
    :func:`quaternion_left_matrices` of ``base``. The result has w >= 0.
    """
    theta = np.asarray(theta, dtype=float)
    if left is None:
        left = quaternion_left_matrices(base)
    angle = np.sqrt(np.einsum('...i,...i->...', theta, theta))
    half = 0.5 * angle
    q = np.empty(theta.shape[:-1] + (4, 1))
    # sin(angle / 2) / angle; at angle 0 theta is 0 and the factor does not matter.
    k = np.sin(half)
    k /= np.maximum(angle, 1e-300)
    np.multiply(theta, k[..., None], out=q[..., :3, 0])
    np.cos(half, out=q[..., 3, 0])
    out = np.matmul(left, q)[..., 0]
    out *= np.copysign(1.0, out[..., 3:])
    return out


# ---------------------------------------------------------------------------- simulator

def _step_table(omega, damping, h, length):
    r"""
    Return the discretisation coefficients for the steps h, 2 h, ..., length h.

    Arrays (length, N) like :func:`zoh_discretise`'s, built by composing exact
    steps (:math:`\Phi_{a+b} = \Phi_b\Phi_a`, :math:`\Gamma_{a+b} = \Phi_b\Gamma_a +
    \Gamma_b`), doubling the filled part each time.
    """
    first = zoh_discretise(omega, damping, h)
    table = [np.empty((length, len(omega))) for _ in range(6)]
    for t, c in zip(table, first):
        t[0] = c
    a11, a12, a21, a22, g1, g2 = table
    filled = 1
    while filled < length:
        k = min(filled, length - filled)
        a = filled - 1                       # row of the step filled * h
        b = slice(0, k)                      # rows of the steps h .. k h
        r = slice(filled, filled + k)
        p11, p12, p21, p22, q1, q2 = a11[a], a12[a], a21[a], a22[a], g1[a], g2[a]
        g1[r] = a11[b] * q1 + a12[b] * q2 + g1[b]
        g2[r] = a21[b] * q1 + a22[b] * q2 + g2[b]
        n11 = a11[b] * p11 + a12[b] * p21
        n12 = a11[b] * p12 + a12[b] * p22
        n21 = a21[b] * p11 + a22[b] * p21
        a22[r] = a21[b] * p12 + a22[b] * p22
        a11[r], a12[r], a21[r] = n11, n12, n21
        filled += k
    return a11, a12, a21, a22, g1, g2


def _recover(model, maps, x, v, feed):
    """Return the outputs (..., rows): feed + sum of the recovery maps applied to x, z, v."""
    dtype = model.recovery_dtype
    out = np.empty(x.shape[:-1] + feed.shape)
    out[...] = feed
    vecs = {}
    for idx, mat, src, post in maps:
        key = 'x' if src == 'q' else src
        vec = vecs.get(key)
        if vec is None:
            if key == 'x':
                vec = x
            elif key == 'v':
                vec = v
            else:
                vec = -(model.omega_squared * x + model.damping * v)
            vec = vecs[key] = vec.astype(dtype, copy=False)
        if post is None:
            out[..., idx] += vec @ mat.T
        else:
            out[..., idx] += (vec @ mat.T) @ post.T
    return out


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
        self._cache = {}
        n = model.n_modal
        self._n = n
        self._feed = np.zeros(model.input_maps.shape[1])
        self._x = np.zeros(n)
        self._v = np.zeros(n)
        self.time = 0.0
        self._out = None

    def reset(self):
        """Put the station at rest at time 0 with no wrench."""
        self._x[:] = 0.0
        self._v[:] = 0.0
        self._feed[:] = 0.0
        self.time = 0.0
        self._out = None

    @property
    def modal_state(self):
        """Return [rigid q (n0), rigid q_dot (n0), elastic eta (k), eta_dot (k)] (copy)."""
        n0 = self.model.rigid_body_modes
        x, v = self._x, self._v
        return np.concatenate([x[:n0], v[:n0], x[n0:], v[n0:]])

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
        phi = self.model._phi
        if drift:
            return phi @ self._x
        n6 = min(6, self.model.rigid_body_modes)
        return phi[:, n6:] @ self._x[n6:]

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

    def _discretisation(self, h):
        disc = self._cache.get(h)
        if disc is None:
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.pop(next(iter(self._cache)))
            a11, a12, a21, a22, g1, g2 = zoh_discretise(self.model.omega_rad_s,
                                                        self.model.damping, h)
            # Columns of the step map on [y; y'] and the input column, each (2, N).
            disc = (np.stack([a11, a21]), np.stack([a12, a22]), np.stack([g1, g2]))
            self._cache[h] = disc
        return disc

    def _feed_of(self, wrenches):
        return self.model.input_vector(self.model.wrenches(wrenches))

    def hold_input(self, u):
        """
        Set the input acting now, without advancing: see :meth:`set_wrenches`.

        ``u`` is an input vector of :meth:`ResponseModel.input_vector` (not checked).
        """
        self._feed = u
        self._out = None

    def step_input(self, dt, u):
        """
        Advance by ``dt`` seconds with the input vector ``u`` held over the step.

        The per-period path of a caller that has already checked its wrenches
        (:meth:`ResponseModel.input_vector`); ``dt`` is not checked either.
        """
        c_y, c_v, c_u = self._discretisation(dt)
        new = c_y * self._x
        new += c_v * self._v
        new += c_u * u[:self._n]
        self._x, self._v = new
        self._feed = u
        self.time += dt
        self._out = None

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
        self._feed = self._feed_of(wrenches)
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
        self.step_input(_check_dt(dt), self._feed_of(wrenches))

    # ------------------------------------------------------------------ outputs

    def _outputs(self):
        if self._out is None:
            self._out = _recover(self.model, self.model.recovery_maps, self._x, self._v,
                                 self._feed[self._n:])
        return self._out

    def interface_load_array(self):
        """Return the interface loads as an array (children, 6), order of interface_names."""
        return self._outputs()[:self.model.n_load_rows].reshape(-1, 6)

    def pose_arrays(self):
        """Return (positions (P, 3), quaternions (P, 4)) in the order of pose_names."""
        m = self.model
        d = self._outputs()[m.n_load_rows:].reshape(-1, 6)
        return (m.nominal_positions + d[:, :3],
                small_rotation_quaternions(m.nominal_quaternions, d[:, 3:],
                                           m._quaternion_left))

    def interface_loads(self):
        """Return dict child -> (6,) wrench the parent exerts on it (interface, child axes)."""
        return dict(zip(self.model.interface_names, self.interface_load_array()))

    def poses(self):
        """Return dict frame -> (position (3,), quaternion xyzw (4,)) in the primary frame."""
        pos, quat = self.pose_arrays()
        return dict(zip(self.model.pose_names, zip(pos, quat)))

    def rigid_body(self):
        """Return (position (3,), quaternion xyzw (4,)): the primary's rigid-body drift."""
        d = self.model.drift_map @ self._x[:self.model.drift_map.shape[1]]
        quat = matrix_to_quaternion(rotation_vector_to_matrix(d[3:]))
        return d[:3].copy(), quat

    # ------------------------------------------------------------------ batch runs

    def run(self, dt, steps, wrenches=None, every=1, chunk=256, callback=None, poses=True):
        """
        Advance ``steps`` steps of ``dt`` under constant wrenches, vectorised over time.

        The result equals ``steps`` calls of :meth:`step` (the discretisation is
        exact, so the state at sample *j* is the exact response at ``j * dt``).

        Parameters
        ----------
        dt : float
            Step (s), > 0.
        steps : int
            Number of steps.
        wrenches : dict, optional
            Held over the whole run.
        every : int
            Record every ``every``-th step.
        chunk : int
            Recorded samples computed at once (small enough for the arrays to stay in cache).
        callback : callable, optional
            Called per chunk as ``callback(times, loads, positions, quaternions)``
            with arrays (L,), (L, children, 6), (L, P, 3) and (L, P, 4).
        poses : bool
            Recover the poses at every sample (else ``positions`` and
            ``quaternions`` are None).

        """
        h = _check_dt(dt)
        steps = int(steps)
        every = max(1, int(every))
        feed = self._feed_of(wrenches)
        if steps <= 0:
            return
        m = self.model
        n = self._n
        u = feed[:n]
        samples = steps // every
        if samples and callback is not None:
            length = min(chunk, samples)
            a11, a12, a21, a22, g1, g2 = _step_table(m.omega_rad_s, m.damping, h * every,
                                                     length)
            g1 *= u             # the input is constant over the run
            g2 *= u
            # Acceleration rows split into y and y' maps: no element-wise pass over the samples.
            maps = []
            for idx, mat, src, post in (m.recovery_maps if poses else m.load_recovery_maps):
                post_t = None if post is None else np.ascontiguousarray(post.T)
                if src == 'z':
                    maps.append((idx, np.ascontiguousarray(-(mat * m.omega_squared).T), 'x',
                                 None))
                    maps.append((idx, np.ascontiguousarray(-(mat * m.damping).T), 'v', None))
                else:
                    maps.append((idx, np.ascontiguousarray(mat.T), 'v' if src == 'v' else 'x',
                                 post_t))
            base = feed[n:] if poses else feed[n:n + m.n_load_rows]
            dtype = m.recovery_dtype
            t0 = self.time
            done = 0
            while done < samples:
                count = min(length, samples - done)
                x, v = self._x, self._v
                xs = a11[:count] * x
                xs += a12[:count] * v
                xs += g1[:count]
                vs = a21[:count] * x
                vs += a22[:count] * v
                vs += g2[:count]
                out = np.empty((count, len(base)))
                out[...] = base
                xr, vr = xs.astype(dtype, copy=False), vs.astype(dtype, copy=False)
                for idx, mat_t, src, post_t in maps:
                    prod = (xr if src == 'x' else vr) @ mat_t
                    out[:, idx] += prod if post_t is None else prod @ post_t
                loads = out[:, :m.n_load_rows].reshape(count, -1, 6)
                pos = quat = None
                if poses:
                    d = out[:, m.n_load_rows:].reshape(count, -1, 6)
                    pos = m.nominal_positions + d[..., :3]
                    quat = small_rotation_quaternions(m.nominal_quaternions, d[..., 3:],
                                                      m._quaternion_left)
                done += count
                self._x, self._v = xs[-1].copy(), vs[-1].copy()
                times = t0 + h * every * np.arange(done - count + 1, done + 1)
                callback(times, loads, pos, quat)
            self.time = t0 + h * every * samples
            rest = steps - samples * every
        else:
            rest = steps
        if rest:
            a11, a12, a21, a22, g1, g2 = zoh_discretise(m.omega_rad_s, m.damping, h * rest)
            x, v = self._x, self._v
            self._x = a11 * x + a12 * v + g1 * u
            self._v = a21 * x + a22 * v + g2 * u
            self.time += h * rest
        self._feed = feed
        self._out = None
