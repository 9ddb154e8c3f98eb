r"""
Displacement recovery of a Craig-Bampton component: node shapes from its DTM.

A displacement transformation matrix (DTM: NASTRAN's ``MUG1`` of an EXTSEOUT
run, or the DTM of a coupled-loads data-recovery set) maps the Craig-Bampton
coordinates :math:`[x_b; q]` (6 boundary DOF per boundary grid in each grid's
output frame, then the modal DOF) to the displacements of the recovered grids,
6 rows per grid ``[x, y, z, rx, ry, rz]`` in the grid's output frame:
:math:`u = D_b x_b + D_q q`.

Node shapes. With the boundary tied to the mount (:math:`x_b = T v`) and the
mount held, cantilever mode *n* (:math:`\phi_n` of :math:`(K_{qq}, M_{qq})`)
moves recovered grid *g* by :math:`u_g = (D_q \phi_n)_g`; in the appendage
frame (:math:`R_g` the grid's output axes) its node shape is
:math:`[R_g u_t;\ R_g u_r]` at the grid's position less the mount point. In SI
(:mod:`discus_ros.core.fe.units`: a translation scales by :math:`\ell`, a modal
coordinate by :math:`\sqrt{m_u}\,\ell`)
:math:`u_{SI} = C_{out} D\, C_{in}^{-1} x_{SI}`, :math:`C_{out}` :math:`\ell` on
translation rows and 1 on rotation rows, :math:`C_{in}` :math:`\ell`, 1,
:math:`\sqrt{m_u}\,\ell` on boundary translations, rotations and modal columns.

Rigid-body check (what pyYeti's ``rbmultchk`` checks of a DRM): moving the
boundary rigidly must move every recovered grid rigidly, :math:`D_b T = R_{rec}`
with :math:`R_{rec}` the rigid-body vectors of the recovered grids about the
mount (:func:`~discus_ros.core.fe.rigid.rigid_body_vectors`); the largest
difference over the largest term of :math:`R_{rec}` must stay below
:data:`RIGID_TOLERANCE`, else the DTM does not belong to these grids (their
order, output frames or units). The recovered grids are those of a grid table
(CSV or NASTRAN bulk data, :mod:`discus_ros.core.fe.readers`), 6 DTM rows each in
increasing grid id (NASTRAN's order of ``MUG1`` for a set of grids).
"""

import numpy as np

from .rigid import rigid_body_vectors
from ..errors import ModelError

#: Largest relative difference between D_b T and the recovered grids' rigid-body vectors
#: (NASTRAN's own rounding: 1.1e-7 on the outboard MUG1; a wrong order or frame gives ~1).
RIGID_TOLERANCE = 1e-5


def dtm_nodes(dtm, grids, boundary, units, reference_fe, phi_q, node_ids=None,
              source='<op4>', name='DTM'):
    """
    Return (nodes, rigid-body check) of a DTM; nodes as ``CantileverModel.nodes``.

    Parameters
    ----------
    dtm : ndarray (6 g, nb + nq)
        The DTM, FE units, rows 6 per recovered grid in increasing id.
    grids : GridTable
        The recovered grids (FE length unit, output frames).
    boundary : GridTable
        The boundary grids, in the order of the boundary DOF.
    units : UnitSystem
        The FE unit system.
    reference_fe : ndarray (3,)
        The mount point (FE frame, FE length unit).
    phi_q : ndarray (nq, k)
        The kept cantilever modes, per unit amplitude of the component's modal
        coordinates, on the modal DOF in SI (those of the converted matrices).
    node_ids : sequence of int, optional
        The recovered grids made nodes (default: every one that is not a
        boundary grid), named ``g<id>``.
    source, name : str
        The OP4 file and the DTM's name, for messages.

    Returns
    -------
    (tuple, dict)
        The nodes ``(name, grid id, position (m, appendage frame), shapes (k, 6))``
        and ``{'name', 'grids', 'rigid_error', 'passed'}``.

    """
    dtm = np.asarray(dtm, dtype=float)
    order = np.argsort(grids.ids, kind='stable')
    ids = grids.ids[order]
    nb = 6 * len(boundary)
    nq = phi_q.shape[0]
    if dtm.shape != (6 * len(ids), nb + nq):
        raise ModelError(f'{name} is {dtm.shape[0]} x {dtm.shape[1]}; the {len(ids)} recovered '
                         f'grids of {grids.source} need {6 * len(ids)} rows (6 per grid) and the '
                         f'Craig-Bampton model {nb + nq} columns', source)
    if not np.all(np.isfinite(dtm)):
        raise ModelError(f'{name} has non-finite entries', source)
    ell, root = units.length_m, np.sqrt(units.mass_kg)
    c_out = np.tile([ell, ell, ell, 1.0, 1.0, 1.0], len(ids))
    c_in = np.concatenate([np.tile([ell, ell, ell, 1.0, 1.0, 1.0], len(boundary)),
                           np.full(nq, root * ell)])
    d_si = c_out[:, None] * dtm / c_in[None, :]
    pos = grids.positions[order] * ell
    rot = grids.rotations[order]
    ref = np.asarray(reference_fe, dtype=float) * ell
    tie = rigid_body_vectors(boundary.positions * ell, boundary.rotations, ref)
    rigid = rigid_body_vectors(pos, rot, ref)
    scale = max(float(np.max(np.abs(rigid))), 1e-300)
    error = float(np.max(np.abs(d_si[:, :nb] @ tie - rigid))) / scale
    check = {'name': name, 'grids': [int(g) for g in ids], 'rigid_error': error,
             'passed': bool(error <= RIGID_TOLERANCE)}
    per = (d_si[:, nb:] @ phi_q).reshape(len(ids), 6, -1)          # grid, dof, mode
    shapes = np.concatenate([np.einsum('gij,gjm->gmi', rot, per[:, :3]),
                             np.einsum('gij,gjm->gmi', rot, per[:, 3:])], axis=2)
    if node_ids is None:
        skip = {int(g) for g in boundary.ids}
        rows = [r for r, g in enumerate(ids) if int(g) not in skip]
    else:
        rows = []
        for g in node_ids:
            hit = np.nonzero(ids == int(g))[0]
            if hit.size == 0:
                raise ModelError(f'node grid {g} is not a recovered grid of {name} (grids '
                                 f'{ids.min()} to {ids.max()})', grids.source)
            rows.append(int(hit[0]))
    nodes = tuple((f'g{ids[r]}', int(ids[r]), pos[r] - ref, shapes[r]) for r in rows)
    return nodes, check
