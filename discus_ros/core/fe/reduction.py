r"""
From FE matrices to an appendage's cantilever description (SI, appendage frame).

The appendage frame has the axes of the FE component frame and its origin at
the mount point *o* (the boundary grid, or the centre of the boundary grids,
or a given reference point). Matrices are first converted to SI
(:mod:`discus_ros.core.fe.units`). With *R* the rigid-body vectors about *o*
(:mod:`discus_ros.core.fe.rigid`: each grid's DOF in its own output frame):

Full matrices (:func:`reduce_matrices`). The boundary grids are tied rigidly
to the mount (RBE2) and the mount is clamped, so the boundary DOF are held and
the cantilever modes solve :math:`K_{ff}\phi = \omega^2 M_{ff}\phi`
(:mod:`discus_ros.core.fe.eigen`), the same for one boundary grid or several. With
:math:`\Phi` the mass-normalised modes padded with zeros on the boundary,

.. math::

    L = \Phi^T M R \;\;(\text{participation rows}), \qquad
    M_6 = R^T M R \;\;(\text{rigid mass about } o),

and the checks: modal mass :math:`\Phi^T M \Phi`, boundary-modal stiffness
coupling :math:`\Phi^T K R`, residual stiffness of the rigid tie
:math:`R^T K R` (both vanish when a rigid motion is strain-free).

Craig-Bampton matrices (:func:`reduce_craig_bampton`): boundary DOF first
(6 per boundary grid, in the grid table's order), then the modal DOF *q*.
With *T* the rigid tie of the boundary grids to the mount, the clamped modes
are those of :math:`(K_{qq}, M_{qq})` (the modal DOF themselves when
:math:`M_{qq} = I`, :math:`K_{qq}` diagonal) and

.. math::

    L = \Phi_q^T M_{qb} T, \qquad M_6 = T^T M_{bb} T, \qquad
    \text{coupling } \Phi_q^T K_{qb} T, \qquad \text{tie residual } T^T K_{bb} T .

Mode labels come from the shapes (full matrices) or the participation
(Craig-Bampton), :mod:`discus_ros.core.fe.labels`.
"""

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .eigen import check_mass, clamped_modes
from .labels import labels_from_participation, labels_from_shapes
from .rigid import residual_ratio, rigid_body_vectors
from ..errors import ModelError

_DOF = ('x', 'y', 'z', 'rx', 'ry', 'rz')
#: Default number of automatically chosen recovery nodes.
AUTO_NODES = 4
#: Largest constraint-mode matrix (free DOF x boundary DOF) of the Craig-Bampton form of a
#: full model (16 MB); above, the checks use the form of the boundary tied to the mount.
CB_FORM_MAX_ENTRIES = 2_000_000


@dataclass(frozen=True)
class CantileverModel:
    """
    The cantilever description of an FE component and the data of its checks.

    Everything is SI in the appendage frame (axes of the FE component frame,
    origin at the mount point). ``nodes`` are ``(name, grid id, position,
    shapes)`` with ``shapes`` one ``[t(3), r(3)]`` row per mode.
    ``cb_mass``, ``cb_stiffness`` are the Craig-Bampton form (SI, boundary DOF
    first, 6 per grid of ``cb_grids``; then the modal DOF) that
    :mod:`discus_ros.core.fe.cbcheck` checks, ``boundary_positions`` (m, component
    frame, not moved to the mount) and ``boundary_rotations`` those grids'
    positions and output frames. ``cb_grids`` are the boundary grids, or
    ``('mount',)`` when the constraint modes of a large full model would
    exceed :data:`CB_FORM_MAX_ENTRIES`: then the form is that of the boundary
    tied to the mount (M_bb = R^T M R, M_qb = L, K_bb = R^T K R,
    K_qb = Phi^T K R). ``recovery_check`` is the rigid-body check of a
    displacement recovery matrix (:mod:`discus_ros.core.fe.recovery`) whose
    recovered grids became the ``nodes``; ``internal_loads`` ``(name, quantity,
    coefficients (k,))`` and ``load_check`` those of a load recovery matrix. ``extent``
    (m) is the largest distance of a known grid (every grid; of a Craig-Bampton file, its
    boundary grids and the grids its DTM recovers) from the mount point.
    """

    kind: str
    frequencies_hz: np.ndarray
    modal_masses: np.ndarray
    participation: np.ndarray
    rigid_mass: np.ndarray
    labels: tuple
    modal_mass_matrix: np.ndarray
    coupling: np.ndarray
    coupling_ratio: float
    tie_residual: np.ndarray
    tie_ratio: float
    units: object
    reference_point_fe: np.ndarray
    boundary: tuple
    dof: int
    method: str
    sources: dict = field(default_factory=dict)
    nodes: tuple = ()
    modal_stiffness_matrix: Optional[np.ndarray] = None
    mass_min_eigenvalue: Optional[float] = None
    cb_mass: Optional[np.ndarray] = None
    cb_stiffness: Optional[np.ndarray] = None
    cb_grids: tuple = ()
    recovery_check: Optional[dict] = None
    internal_loads: tuple = ()
    load_check: Optional[dict] = None
    boundary_positions: Optional[np.ndarray] = None
    boundary_rotations: Optional[np.ndarray] = None
    extent: float = 0.0

    @property
    def mass(self):
        """Return the total rigid mass of the component (kg)."""
        return float(self.rigid_mass[0, 0])

    @property
    def center_of_mass(self):
        """Return the centre of mass relative to the mount (m, appendage frame)."""
        cx = self.rigid_mass[3:, :3] / self.mass
        return np.array([cx[2, 1], cx[0, 2], cx[1, 0]])

    @property
    def inertia(self):
        """Return the inertia tensor about the mount (kg m^2, appendage frame)."""
        return self.rigid_mass[3:, 3:]

    @property
    def effective_mass(self):
        """Return the (modes, 6) effective masses L_nj^2 / mu_n (kg, kg m^2)."""
        return self.participation ** 2 / self.modal_masses[:, None]


def _reference(grids, rows, reference, length_m):
    if reference is not None:
        return np.asarray(reference, dtype=float)
    return grids.positions[rows].mean(axis=0) if len(rows) else np.zeros(3)


def _boundary_rows(grids, boundary):
    rows = []
    for b in boundary:
        r = grids.index(int(b), 'boundary grid')
        if r in rows:
            raise ModelError(f'boundary grid {b} given twice', grids.source)
        rows.append(r)
    if not rows:
        raise ModelError('no boundary grid given', grids.source)
    return rows


def reduce_matrices(mass, stiffness, grids, boundary, units, reference=None, count=None,
                    max_frequency_hz=None, node_ids=None, sources=None):
    """
    Return the :class:`CantileverModel` of a component given by full M and K.

    Parameters
    ----------
    mass, stiffness : scipy.sparse matrices
        FE units, 6 DOF per grid ``[x, y, z, rx, ry, rz]`` in the grid table's
        order, each grid's DOF in its output frame.
    grids : GridTable
        The grid table (FE length unit).
    boundary : sequence of int
        Grid ids clamped to the mount (tied rigidly to it).
    units : UnitSystem
        The FE unit system.
    reference : array (3,), optional
        Mount point in the component frame, FE length unit (default: the
        mean position of the boundary grids).
    count, max_frequency_hz : optional
        Truncation of the cantilever modes.
    node_ids : sequence of int, optional
        Recovery nodes (default: :data:`AUTO_NODES` grids spread from the
        mount to the farthest grid).
    sources : dict
        ``{'mass': file, 'stiffness': file}`` named in errors.

    """
    import scipy.sparse as sp
    sources = dict(sources or {})
    src_m = sources.get('mass', '<mass>')
    src_k = sources.get('stiffness', '<stiffness>')
    n = mass.shape[0]
    if stiffness.shape != mass.shape:
        raise ModelError(f'stiffness matrix is {stiffness.shape[0]} x {stiffness.shape[1]} '
                         f'but the mass matrix ({src_m}) is {n} x {n}', src_k)
    if n != 6 * len(grids):
        raise ModelError(f'{len(grids)} grids give {6 * len(grids)} DOF (6 per grid) but the '
                         f'matrices have {n}', grids.source)
    rows = _boundary_rows(grids, boundary)
    ref_fe = _reference(grids, rows, reference, units.length_m)

    ng = len(grids)
    s = units.dof_scale(np.tile([0, 0, 0, 1, 1, 1], ng))
    scale = sp.diags(s)
    m = sp.csc_matrix(scale @ mass @ scale)
    k = sp.csc_matrix(scale @ stiffness @ scale)
    pos = grids.positions * units.length_m
    ref = ref_fe * units.length_m
    m_min = check_mass(m, src_m)

    bdof = np.concatenate([6 * r + np.arange(6) for r in rows])
    free = np.setdiff1d(np.arange(n), bdof)
    if free.size == 0:
        raise ModelError('every grid is a boundary grid: nothing is left to vibrate',
                         grids.source)
    kff = k[free][:, free]
    mff = m[free][:, free]

    def dof_name(i):
        g = free[i]
        return f'grid {grids.ids[g // 6]} DOF {_DOF[g % 6]}'

    factor = []
    lam, phi_f, method = clamped_modes(kff, mff, count, max_frequency_hz, src_k, dof_name,
                                       factor)
    phi = np.zeros((n, lam.size))
    phi[free] = phi_f
    rig = rigid_body_vectors(pos, grids.rotations, ref)
    mr = m @ rig
    kr = k @ rig
    part = phi.T @ mr
    m6 = rig.T @ mr
    coupling = phi.T @ kr
    residual = rig.T @ kr
    q_scale = rig.T @ (np.abs(k.diagonal())[:, None] * rig)
    coupling_ratio = float(np.max(np.abs(coupling) / np.sqrt(
        np.outer(np.maximum(lam, 1e-300), np.maximum(np.diag(q_scale), 1e-300)))))

    # Shapes per grid in the appendage frame (output frames rotated to component axes).
    per_grid = phi.reshape(ng, 6, -1)
    shapes = np.concatenate([np.einsum('gij,gjm->mgi', grids.rotations, per_grid[:, :3]),
                             np.einsum('gij,gjm->mgi', grids.rotations, per_grid[:, 3:])],
                            axis=2)
    diag = m.diagonal().reshape(ng, 6)
    grid_mass = diag[:, :3].mean(axis=1)
    rot_inertia = np.einsum('gij,gj,gkj->gik', grids.rotations, diag[:, 3:], grids.rotations)
    labels = labels_from_shapes(shapes, pos - ref, grid_mass, rot_inertia)

    nodes = _nodes(grids, rows, pos - ref, shapes, node_ids)
    if free.size * bdof.size <= CB_FORM_MAX_ENTRIES:
        cb_m, cb_k = _craig_bampton_form(m, k, bdof, free, phi_f, factor[0])
        cb_ids, cb_pos, cb_rot = tuple(int(grids.ids[r]) for r in rows), pos[rows], \
            grids.rotations[rows]
    else:
        # Constraint modes too large to hold: the form of the boundary tied to the mount.
        cb_m = np.block([[m6, part.T], [part, phi_f.T @ (mff @ phi_f)]])
        cb_k = np.block([[residual, coupling.T], [coupling, phi_f.T @ (kff @ phi_f)]])
        cb_m, cb_k = 0.5 * (cb_m + cb_m.T), 0.5 * (cb_k + cb_k.T)
        cb_ids, cb_pos, cb_rot = ('mount',), ref[None, :], np.eye(3)[None]
    return CantileverModel(
        kind='matrices', frequencies_hz=np.sqrt(lam) / (2.0 * np.pi),
        modal_masses=np.ones(lam.size), participation=part, rigid_mass=0.5 * (m6 + m6.T),
        labels=tuple(labels), modal_mass_matrix=phi_f.T @ (mff @ phi_f), coupling=coupling,
        coupling_ratio=coupling_ratio, tie_residual=residual,
        tie_ratio=residual_ratio(residual, q_scale), units=units, reference_point_fe=ref_fe,
        boundary=tuple(int(grids.ids[r]) for r in rows), dof=n, method=method,
        sources=dict(sources, grids=grids.source), nodes=nodes, mass_min_eigenvalue=m_min,
        cb_mass=cb_m, cb_stiffness=cb_k, cb_grids=cb_ids, boundary_positions=cb_pos,
        boundary_rotations=cb_rot,
        extent=float(np.max(np.linalg.norm(pos - ref, axis=1))))


def _craig_bampton_form(m, k, bdof, free, phi_f, factor):
    r"""
    Return the Craig-Bampton mass and stiffness (dense, boundary DOF first) of a full model.

    Constraint modes :math:`\Psi = -K_{ff}^{-1} K_{fb}` (``factor`` solves with
    :math:`K_{ff}`) and the kept clamped modes :math:`\Phi_f`; with
    :math:`T = [I; \Psi]` on the boundary coordinates and :math:`[0; \Phi_f]`
    on the modal ones, :math:`M_{cb} = [T, \Phi]^T M [T, \Phi]` and likewise
    :math:`K_{cb}` (whose :math:`K_{qb}` vanishes to rounding).
    """
    kfb = k[free][:, bdof]
    mfb = m[free][:, bdof]
    mff = m[free][:, free]
    kff = k[free][:, free]
    psi = -factor.solve(np.asarray(kfb.toarray(), order='F'))
    m_psi = mff @ psi
    mbb = m[bdof][:, bdof].toarray() + mfb.T @ psi + psi.T @ mfb + psi.T @ m_psi
    mqb = phi_f.T @ (mfb.toarray() + m_psi)
    mqq = phi_f.T @ (mff @ phi_f)
    kbb = k[bdof][:, bdof].toarray() + kfb.T @ psi
    kqb = phi_f.T @ (kfb.toarray() + kff @ psi)
    kqq = phi_f.T @ (kff @ phi_f)
    mass = np.block([[mbb, mqb.T], [mqb, mqq]])
    stiffness = np.block([[kbb, kqb.T], [kqb, kqq]])
    return 0.5 * (mass + mass.T), 0.5 * (stiffness + stiffness.T)


def _nodes(grids, rows, rel, shapes, node_ids):
    """Return the recovery nodes: given grid ids, or grids spread out from the mount."""
    if node_ids is None:
        dist = np.linalg.norm(rel, axis=1)
        dist[rows] = -1.0
        far = float(dist.max())
        if far <= 0.0:
            return ()
        picked = []
        for frac in np.linspace(1.0, 0.0, AUTO_NODES, endpoint=False)[::-1]:
            r = int(np.argmin(np.abs(dist - frac * far) + (dist < 0) * 1e300))
            if r not in picked:
                picked.append(r)
    else:
        picked = [grids.index(int(g), 'node grid') for g in node_ids]
    return tuple((f'g{grids.ids[r]}', int(grids.ids[r]), rel[r], shapes[:, r, :])
                 for r in picked)


def reduce_craig_bampton(mass, stiffness, grids, units, reference=None, count=None,
                         max_frequency_hz=None, source='<op4>', names=('MAA', 'KAA'),
                         recovery=None, loads=None):
    """
    Return the :class:`CantileverModel` of a Craig-Bampton component.

    Parameters
    ----------
    mass, stiffness : ndarray (n, n)
        Craig-Bampton matrices, FE units: 6 DOF per boundary grid (in the
        order of ``grids``, each in its output frame), then the modal DOF.
    grids : GridTable
        The boundary grids (FE length unit).
    units : UnitSystem
        The FE unit system (the modal coordinates are rescaled to keep their
        modal masses).
    reference : array (3,), optional
        Mount point, component frame, FE length unit (default: the mean
        position of the boundary grids).
    count, max_frequency_hz : optional
        Truncation of the fixed-interface modes.
    source : str
        The OP4 file, named in errors.
    names : (str, str)
        The matrix names, for messages.
    recovery : dict, optional
        A displacement recovery matrix: ``{'dtm': ndarray, 'name': str, 'grids':
        GridTable of the recovered grids, 'nodes': grid ids or None}``; its
        recovered grids become the nodes (:func:`~discus_ros.core.fe.recovery.dtm_nodes`).
    loads : dict, optional
        A load recovery matrix: ``{'ltm': ndarray, 'name': str, 'rows': [(name,
        quantity), ...]}``; its rows become the internal loads
        (:func:`~discus_ros.core.fe.recovery.ltm_loads`).

    """
    import scipy.linalg as sla
    import scipy.sparse as sp
    n = mass.shape[0]
    ng = len(grids)
    nb = 6 * ng
    nq = n - nb
    if nq < 1:
        raise ModelError(f'{names[0]} and {names[1]} are {n} x {n}: the {ng} boundary grids of '
                         f'{grids.source} take {nb} DOF, which leaves no modal DOF', source)
    rows = list(range(ng))
    ref_fe = _reference(grids, rows, reference, units.length_m)
    s = units.dof_scale(np.concatenate([np.tile([0, 0, 0, 1, 1, 1], ng), np.full(nq, 2)]))
    m = s[:, None] * mass * s[None, :]
    k = s[:, None] * stiffness * s[None, :]
    m_min = check_mass(sp.csc_matrix(m), source)
    b, q = slice(0, nb), slice(nb, n)
    kqq, mqq = k[q, q], m[q, q]
    bad = np.nonzero(np.diag(kqq) <= 0.0)[0]
    if bad.size:
        raise ModelError(f'{names[1]}: modal stiffness of modal DOF {bad[0] + 1} is '
                         f'{kqq[bad[0], bad[0]]:.6g} <= 0 (a rigid-body or negative eigenvalue '
                         'among the fixed-interface modes)', source)
    lam, phi = sla.eigh(kqq, mqq)
    if lam[0] <= 0.0:
        raise ModelError(f'{names[1]}: the fixed-interface problem has a non-positive '
                         f'eigenvalue {lam[0]:.6g}', source)
    big = np.argmax(np.abs(phi), axis=0)
    phi = phi * np.sign(phi[big, np.arange(nq)])
    keep = np.arange(nq)
    if max_frequency_hz is not None:
        keep = keep[lam <= (2.0 * np.pi * max_frequency_hz) ** 2]
    if count is not None:
        keep = keep[:count]
    if keep.size == 0:
        raise ModelError(f'no fixed-interface mode below {max_frequency_hz:g} Hz (lowest '
                         f'{np.sqrt(lam[0]) / (2 * np.pi):.6g} Hz)', source)
    lam, phi = lam[keep], phi[:, keep]
    tie = rigid_body_vectors(grids.positions * units.length_m, grids.rotations,
                             ref_fe * units.length_m)
    part = phi.T @ m[q, b] @ tie
    m6 = tie.T @ m[b, b] @ tie
    coupling = phi.T @ k[q, b] @ tie
    residual = tie.T @ k[b, b] @ tie
    q_scale = tie.T @ (np.abs(np.diag(k[b, b]))[:, None] * tie)
    coupling_ratio = float(np.max(np.abs(coupling) / np.sqrt(
        np.outer(lam, np.maximum(np.diag(q_scale), 1e-300)))))
    modal_masses = np.einsum('ij,ij->j', phi, mqq @ phi)
    nodes, recovery_check = (), None
    if recovery is not None:
        from .recovery import dtm_nodes
        # Shapes per unit amplitude of the same modal coordinates as the participation.
        nodes, recovery_check = dtm_nodes(recovery['dtm'], recovery['grids'], grids, units,
                                          ref_fe, phi, recovery.get('nodes'), source,
                                          recovery.get('name', 'DTM'))
    internal, load_check = (), None
    if loads is not None:
        from .recovery import ltm_loads
        internal, load_check = ltm_loads(loads['ltm'], loads['rows'], grids, units, ref_fe, phi,
                                         source, loads.get('name', 'LTM'))
    return CantileverModel(
        kind='op4', frequencies_hz=np.sqrt(lam) / (2.0 * np.pi), modal_masses=modal_masses,
        participation=part, rigid_mass=0.5 * (m6 + m6.T),
        labels=tuple(labels_from_participation(part, modal_masses, m6)),
        modal_mass_matrix=mqq, coupling=coupling, coupling_ratio=coupling_ratio,
        tie_residual=residual, tie_ratio=residual_ratio(residual, q_scale), units=units,
        reference_point_fe=ref_fe, boundary=tuple(int(g) for g in grids.ids), dof=n,
        method=f'Craig-Bampton {names[0]}/{names[1]}',
        sources={'op4': source, 'boundary_grids': grids.source}, modal_stiffness_matrix=kqq,
        mass_min_eigenvalue=m_min, cb_mass=m, cb_stiffness=k, nodes=nodes,
        recovery_check=recovery_check, internal_loads=internal, load_check=load_check,
        cb_grids=tuple(int(g) for g in grids.ids),
        boundary_positions=grids.positions * units.length_m, boundary_rotations=grids.rotations,
        extent=float(max([np.max(np.linalg.norm((grids.positions - ref_fe) * units.length_m,
                                                axis=1))] +
                         [np.linalg.norm(pos) for _, _, pos, _ in nodes])))
