r"""
Recovery: interface loads, poses and the primary's motion from the modal state.

The station's motion is expanded on its retained modes,
:math:`q = \Phi y\;(+\,q_{res})`, :math:`\Phi = [\Phi_r, \Phi_e]` (the ``n0``
zero-frequency modes, 6 rigid-body modes first, then the *k* retained elastic
modes), with the modal equations
:math:`\ddot y + d\,\dot y + \Omega^2 y = \Phi^T f` and
:math:`f = \sum_F J_F^T w_F` (:mod:`discus_ros.core.response.frame_maps`). Every
output is linear in the modal state and the acting wrenches *w*:

.. math:: z = C_y\,y + C_a\,\ddot y_h + C_v\,\dot y + D\,w, \qquad
          \ddot y_h = -(\Omega^2 y + d\,\dot y),

where :math:`\ddot y_h` is the modal acceleration without the input (the
input part :math:`\Phi^T f` is folded into the feed-through *D*).

Interface loads (:class:`LoadMaps`), for every non-primary module and every
appendage: the wrench the parent exerts on the child at the interface point
(child frame origin, or appendage mount), in the child's axes.

* Rigid interface: :math:`-(K_i q_i + C_i \dot q_i)`, :math:`q_i` the
  child-minus-parent relative motion (the spring is stretched by
  :math:`q_i`, so it pulls the child back).
* Appendage, force summation (``residual_correction``): the rate of change of
  its momentum about the mount less the external wrenches on it,
  :math:`M_{6} X \ddot q_p + L^T \ddot a - \sum_{nodes} T_n^T w_n`.
* Appendage, mode displacement (no residual correction): its modal equation
  solved for the accelerations, :math:`(M_6 - L^T \mu^{-1} L) X\ddot q_p
  - L^T \Omega_a^2 a - L^T\mu^{-1}(\text{modal damping} - \text{node wrenches})`.

Residual correction (mode acceleration). The displacement includes the static
response of the truncated elastic modes,
:math:`q_{res} = (G_e - \Phi_e\Omega_e^{-2}\Phi_e^T) f`, where
:math:`G_e = E^T G_c E` is the inertia-relief flexibility of the free station
(:math:`E = I - M\Phi_r\Phi_r^T` balances the load by rigid-body inertia,
:math:`G_c` the block-diagonal flexibility with the primary held)
(:func:`residual_flexibility`). With all modes kept both forms agree with the
full model.

Poses of the pose frames, position (m, primary axes) and small rotation
(rad, the frame's own axes), added to the nominal pose:

* ``pose_reference='primary'`` (default): relative to the primary module's
  body, :math:`J_F^{rel} q` (a sensor on the primary sees these); the primary's
  own pose is the identity. The primary's motion :math:`q_{0..5}` (drift and
  elastic motion) is the *rigid-body* output.
* ``pose_reference='mean_axes'``: the motion in the station's mean axes, from
  the elastic (and mechanism) modes only, :math:`J_F \Phi_{e} y_e`; the
  rigid-body output is then the drift along the 6 rigid-body modes.

Internal loads of the appendages (``Appendage.internal_loads``, read from a load
transformation matrix, :mod:`discus_ros.core.fe.recovery`): :math:`\ell^T \eta`, linear in
the appendage's cantilever modal coordinates :math:`\eta` (the displacement form of the
matrix: its boundary part times a rigid motion is zero); with ``residual_correction`` the
truncated modes add their static part, as for the poses.

Output rows: ``[loads (6 per child) | poses (6 per pose frame) | rigid body (6) |
internal loads (one per appendage internal load)]``.
A :class:`Recovery` holds them as a few dense blocks and applies them in one
routine (:meth:`Recovery.apply`), for one state or a batch of states.
"""

from dataclasses import dataclass, replace
from typing import Optional, Union

import numpy as np

from ..frames import motion_transform

#: Largest set of output maps (entries) kept in float64 by default; larger ones are float32.
FLOAT64_RECOVERY_LIMIT = 200000
#: Pose references: relative to the primary's body, or in the station's mean axes.
POSE_REFERENCES = ('primary', 'mean_axes')


# ---------------------------------------------------------------------------- loads

@dataclass(frozen=True)
class LoadMaps:
    r"""
    The interface loads in physical coordinates, 6 rows per child.

    .. math:: l = D q + V \dot q + A \ddot q + E w + V_m \dot y

    Attributes
    ----------
    displacement : ndarray (6C, n)
        *D*: interface springs (and appendage modal stiffness without residual correction).
    velocity : ndarray (6C, n)
        *V*: interface dampers.
    acceleration : ndarray (6C, n)
        *A*: appendage momentum rates.
    external : ndarray (6C, 6F)
        *E*: wrenches at appendage nodes carried to the mount (and their modal part).
    modal_velocity : ndarray (6C, N)
        :math:`V_m`: the appendage modal damping (mode-displacement form only).

    """

    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    external: np.ndarray
    modal_velocity: np.ndarray


def interface_load_maps(station, system, frames, shapes, damping, residual_correction=True,
                        component_damping=True):
    r"""
    Return the :class:`LoadMaps` of every interface child.

    Parameters
    ----------
    station, system : Station, System
        The model and its assembly.
    frames : StationFrames
        Its frames (:func:`~discus_ros.core.response.frame_maps.station_frames`).
    shapes : ndarray (n, N)
        Retained modes :math:`\Phi`, zero-frequency modes first.
    damping : ndarray (N,)
        Modal damping coefficients (1/s).
    residual_correction : bool
        Force summation (True) or mode displacement (False) for the appendages.
    component_damping : bool
        Include the interface dampers.

    Returns
    -------
    LoadMaps

    """
    n = system.dof
    rows = 6 * len(frames.interface_names)
    d = np.zeros((rows, n))
    v = np.zeros((rows, n))
    a = np.zeros((rows, n))
    e = np.zeros((rows, 6 * len(frames.wrench_names)))
    vm = np.zeros((rows, shapes.shape[1]))
    row = 0
    for i, m in enumerate(station.modules[1:], start=1):
        d[row:row + 6, 6 * i:6 * i + 6] = -m.interface.stiffness
        if component_damping and m.interface.damping is not None:
            v[row:row + 6, 6 * i:6 * i + 6] = -m.interface.damping
        row += 6
    mphi = system.mass @ shapes
    for j, app in enumerate(station.appendages):
        xg = frames.mount_maps[j]
        cols = system.components[system.n_modules + j].dofs
        lt = app.participation.T                                  # 6 x modes
        r = slice(row, row + 6)
        nodes = [(6 * frames.wrench_index(f'{app.name}/{nd.name}'), nd) for nd in app.nodes]
        for f, nd in nodes:      # external wrenches on the appendage, carried to the mount
            e[r, f:f + 6] -= motion_transform(np.eye(3), nd.position).T
        if residual_correction:
            a[r] = app.mass_matrix @ xg
            a[r, cols] += lt
        else:
            lmu = lt / app.modal_masses
            a[r] = (app.mass_matrix - lmu @ app.participation) @ xg
            d[r, cols] = -lt * app.omega_rad_s ** 2
            vm[r] = -lmu @ (mphi[cols] * damping)
            for f, nd in nodes:
                e[r, f:f + 6] += lmu @ nd.shapes
        row += 6
    return LoadMaps(d, v, a, e, vm)


def residual_flexibility(station, system, rigid_shapes, elastic_shapes, frequencies_hz, y):
    r"""
    Return :math:`(G_e - \Phi_e\Omega_e^{-2}\Phi_e^T)\,y` for load columns *y* (n, c).

    The static response of the truncated elastic modes to the loads *y*:
    inertia relief (:math:`E = I - M\Phi_r\Phi_r^T`), the block-diagonal
    flexibility :math:`G_c` with the primary held (interface pseudo-inverses,
    appendage modal flexibilities :math:`1/(\mu\omega^2)`), the part
    M-orthogonal to the rigid-body modes, less the retained modes' own static
    response.
    """
    mass = system.mass
    ey = y - mass @ (rigid_shapes @ (rigid_shapes.T @ y))
    z = np.zeros_like(ey)
    for i, m in enumerate(station.modules[1:], start=1):
        z[6 * i:6 * i + 6] = _pseudo_inverse(m.interface.stiffness) @ ey[6 * i:6 * i + 6]
    for j, a in enumerate(station.appendages):
        cols = system.components[system.n_modules + j].dofs
        z[cols] = ey[cols] / (a.modal_masses * a.omega_rad_s ** 2)[:, None]
    z = z - rigid_shapes @ (rigid_shapes.T @ (mass @ z))
    if elastic_shapes.shape[1]:
        lam = (2.0 * np.pi * np.asarray(frequencies_hz)) ** 2
        z = z - elastic_shapes @ ((elastic_shapes.T @ y) / lam[:, None])
    return z


def _pseudo_inverse(stiffness, rtol=1e-10):
    """Return the pseudo-inverse of a symmetric PSD 6x6 (zero on its null space)."""
    w, v = np.linalg.eigh(stiffness)
    keep = w > rtol * max(w[-1], 0.0)
    return (v[:, keep] / w[keep]) @ v[:, keep].T


# ---------------------------------------------------------------------------- recovery

@dataclass(frozen=True)
class RecoveryBlock:
    r"""
    One dense block of output rows: ``out[rows] += matrix @ source``.

    Attributes
    ----------
    rows : slice or ndarray of int
        Output rows it adds to.
    matrix : ndarray
        (len(rows), N) for the modal sources; for ``'coordinates'`` the map
        *Q* (n_r, N) from the modal displacement to the module coordinates.
    source : str
        ``'displacement'`` (*y*), ``'velocity'`` (:math:`\dot y`),
        ``'acceleration'`` (:math:`\ddot y_h = -(\Omega^2 y + d\dot y)`) or
        ``'coordinates'`` (``out[rows] += post @ (matrix @ y)``: cheaper when
        many rows depend on the modules' coordinates only).
    post : ndarray, optional
        (len(rows), n_r) for ``'coordinates'``.

    """

    rows: Union[slice, np.ndarray]
    matrix: np.ndarray
    source: str
    post: Optional[np.ndarray] = None


@dataclass(frozen=True)
class Recovery:
    r"""
    Output maps from the modal state: :math:`z = \sum_{blocks} + D w` (module docstring).

    Attributes
    ----------
    blocks : tuple of RecoveryBlock
    rows : int
        Number of output rows.
    omega_squared, damping : ndarray (N,)
        :math:`\Omega^2` and *d*, for the acceleration source.
    dtype : numpy dtype
        Precision of the maps (the state is cast to it; outputs are float64).

    """

    blocks: tuple
    rows: int
    omega_squared: np.ndarray
    damping: np.ndarray
    dtype: np.dtype

    def apply(self, y, v, feed):
        """
        Return the outputs ``(..., rows)`` for modal states ``y``, ``v`` (..., N).

        ``feed`` (rows,) is the wrenches' direct part :math:`D w`, added to every state.
        """
        out = np.empty(np.shape(y)[:-1] + (self.rows,))
        out[...] = feed
        cast = {}
        for b in self.blocks:
            key = 'displacement' if b.source == 'coordinates' else b.source
            vec = cast.get(key)
            if vec is None:
                if key == 'displacement':
                    vec = y
                elif key == 'velocity':
                    vec = v
                else:
                    vec = -(self.omega_squared * y + self.damping * v)
                vec = cast[key] = vec.astype(self.dtype, copy=False)
            prod = vec @ b.matrix.T
            out[..., b.rows] += prod if b.post is None else prod @ b.post.T
        return out

    def select(self, start, stop):
        """Return the recovery of the rows ``start:stop`` only (renumbered from 0)."""
        blocks = []
        for b in self.blocks:
            rows = np.arange(self.rows)[b.rows]
            keep = (rows >= start) & (rows < stop)
            if not keep.any():
                continue
            new_rows = _as_slice(rows[keep] - start)
            if b.post is None:
                blocks.append(replace(b, rows=new_rows,
                                      matrix=np.ascontiguousarray(b.matrix[keep])))
            else:
                blocks.append(replace(b, rows=new_rows, post=np.ascontiguousarray(b.post[keep])))
        return replace(self, blocks=tuple(blocks), rows=stop - start)

    def without_acceleration(self):
        r"""
        Return the same recovery with the acceleration blocks split into y and y' blocks.

        :math:`C_a \ddot y_h = -C_a\Omega^2 y - C_a d\,\dot y`: a batch of
        states then needs no element-wise pass (batch runs).
        """
        blocks = []
        for b in self.blocks:
            if b.source == 'acceleration':
                mat = b.matrix.astype(float)
                blocks.append(RecoveryBlock(b.rows, np.ascontiguousarray(
                    -(mat * self.omega_squared), dtype=self.dtype), 'displacement'))
                blocks.append(RecoveryBlock(b.rows, np.ascontiguousarray(
                    -(mat * self.damping), dtype=self.dtype), 'velocity'))
            else:
                blocks.append(b)
        return replace(self, blocks=tuple(blocks))

    @property
    def size(self):
        """Return the number of map entries (a measure of a step's cost)."""
        return sum(b.matrix.size + (0 if b.post is None else b.post.size) for b in self.blocks)


def build_recovery(station, system, frames, load_maps, shapes, omega_squared, damping,
                   rigid_body_modes, residual=None, pose_reference='primary', dtype=None):
    """
    Compile the outputs into a :class:`Recovery` and its feed-through.

    Parameters
    ----------
    station, system, frames : Station, System, StationFrames
        The model, its assembly and frames.
    load_maps : LoadMaps
        The interface loads in physical coordinates.
    shapes : ndarray (n, N)
        Retained modes, zero-frequency modes first.
    omega_squared, damping : ndarray (N,)
        Modal stiffness and damping coefficients.
    rigid_body_modes : int
        Number of zero-frequency modes (the first 6 are rigid-body).
    residual : ndarray (n, 6F), optional
        :func:`residual_flexibility` of every wrench frame's unit wrenches.
    pose_reference : {'primary', 'mean_axes'}
        See the module docstring.
    dtype : numpy dtype, optional
        Precision of the maps; None: float64 up to :data:`FLOAT64_RECOVERY_LIMIT`
        entries, else float32.

    Returns
    -------
    recovery : Recovery
        Output rows ``[loads | poses | rigid body | internal loads]``.
    feed : ndarray (rows, 6F)
        Direct part of the outputs per unit wrench at each frame.

    """
    n = system.dof
    n6 = min(6, rigid_body_modes)
    n_modes = shapes.shape[1]
    y = frames.wrench_maps.reshape(-1, n).T                       # J^T of all frames, n x 6F
    modal_input = shapes.T @ y

    lm = load_maps
    aphi = lm.acceleration @ shapes
    lx = lm.displacement @ shapes
    lv = lm.velocity @ shapes + lm.modal_velocity
    lw = aphi @ modal_input + lm.external
    if residual is not None:
        lw += lm.displacement @ residual
    lx[:, :n6] = 0.0                    # rigid-body motion strains nothing

    # Poses: position rows in the primary frame, rotation rows in the frame's own axes.
    primary = pose_reference == 'primary'
    pm = frames.relative_pose_maps() if primary else frames.pose_maps
    rot = frames.nominal_rotations
    phys = np.concatenate([np.einsum('pij,pjn->pin', rot, pm[:, :3]), pm[:, 3:]],
                          axis=1).reshape(-1, n)                    # physical pose rows
    pose_x = phys @ shapes
    pose_x[:, :n6] = 0.0                # relative coordinates: zero; mean axes: reported apart
    pose_w = phys @ residual if residual is not None else np.zeros((len(phys), y.shape[1]))
    # The rigid-body rows: the primary's motion q_0..5, or its drift along the rigid modes.
    rigid_x = shapes[:6].copy()
    if primary:
        rigid_w = residual[:6] if residual is not None else np.zeros((6, y.shape[1]))
    else:
        rigid_x[:, n6:] = 0.0
        rigid_w = np.zeros((6, y.shape[1]))

    # Internal loads of the appendages: their coefficients on each one's modal coordinates.
    internal = internal_load_map(station, system)
    int_x = np.asarray(internal @ shapes)
    int_w = (np.asarray(internal @ residual) if residual is not None
             else np.zeros((internal.shape[0], y.shape[1])))

    x_rows = np.vstack([lx, pose_x, rigid_x, int_x])
    n_rows = x_rows.shape[0]
    n_loads = lx.shape[0]
    # Rows that depend on the modules' coordinates only (rigid-interface loads, module and
    # mount poses) are cheaper through those coordinates when they outnumber them:
    # rows = P (Q y), Q the modal rows of the module coordinates (drift removed).
    n_r = 6 * system.n_modules
    on_modules = np.vstack([lm.displacement, phys])
    module_only = (np.any(on_modules[:, :n_r] != 0.0, axis=1)
                   & ~np.any(on_modules[:, n_r:] != 0.0, axis=1))
    module_only = np.concatenate([module_only, np.zeros(6 + len(int_x), dtype=bool)])
    blocks = []
    if np.count_nonzero(module_only) > n_r:
        q_map = shapes[:n_r].copy()
        q_map[:, :n6] = 0.0
        rows = np.flatnonzero(module_only)
        blocks.append(RecoveryBlock(_as_slice(rows), q_map, 'coordinates',
                                    on_modules[rows, :n_r]))
        x_rows = np.where(module_only[:, None], 0.0, x_rows)
    a_rows = np.zeros((n_rows, n_modes))
    a_rows[:n_loads] = aphi
    v_rows = np.zeros((n_rows, n_modes))
    v_rows[:n_loads] = lv
    for mat, source in ((x_rows, 'displacement'), (a_rows, 'acceleration'),
                        (v_rows, 'velocity')):
        rows, sub = _compact(mat)
        if sub.shape[0]:
            blocks.append(RecoveryBlock(rows, sub, source))
    if dtype is None:
        size = sum(b.matrix.size for b in blocks)
        dtype = np.float64 if size <= FLOAT64_RECOVERY_LIMIT else np.float32
    dtype = np.dtype(dtype)
    blocks = tuple(replace(b, matrix=np.ascontiguousarray(b.matrix, dtype=dtype))
                   for b in blocks)
    recovery = Recovery(blocks, n_rows, np.asarray(omega_squared), np.asarray(damping), dtype)
    feed = np.vstack([lw, pose_w, rigid_w, int_w])
    return recovery, feed


#: Quantities of an appendage's internal load and their SI units (the model file's
#: ``quantity``).
INTERNAL_LOAD_UNITS = {'force': 'N', 'moment': 'N m', 'stress': 'Pa'}


def internal_load_names(station):
    """Return (names ``'<appendage>.<load>'``, quantities) of the appendages' internal loads."""
    names, quantities = [], []
    for a in station.appendages:
        for ld in a.internal_loads:
            names.append(f'{a.name}.{ld.name}')
            quantities.append(ld.quantity)
    return names, quantities


def internal_load_map(station, system):
    r"""
    Return the map (r, n) from the coordinates to the appendages' internal loads.

    An appendage's internal load is :math:`\ell^T \eta` with :math:`\eta` its
    cantilever modal coordinates and :math:`\ell` the load per unit of each
    (``Appendage.internal_loads``); rows in the order of :func:`internal_load_names`.
    """
    import scipy.sparse as sp
    data, rows, cols = [], [], []
    for j, a in enumerate(station.appendages):
        dofs = np.arange(system.dof)[system.components[system.n_modules + j].dofs]
        for ld in a.internal_loads:
            data.append(ld.coefficients)
            cols.append(dofs)
            rows.append(np.full(len(dofs), len(rows)))
    if not rows:
        return sp.csr_matrix((0, system.dof))
    return sp.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(len(rows), system.dof))


def _as_slice(rows):
    """Return a slice for a contiguous ascending run of row indices, else the indices."""
    if len(rows) and rows[-1] - rows[0] + 1 == len(rows):
        return slice(int(rows[0]), int(rows[-1]) + 1)
    return rows


def _compact(mat):
    """Return (rows, mat[rows]) for the rows of ``mat`` that are not all zero."""
    rows = np.flatnonzero(np.any(mat != 0.0, axis=1))
    return _as_slice(rows), mat[rows]
