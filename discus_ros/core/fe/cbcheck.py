r"""
The checks of a Craig-Bampton component, to the level of pyYeti's ``cbcheck`` and beyond.

Input: the Craig-Bampton mass and stiffness (SI), boundary DOF first (6 per
boundary grid, each grid's DOF in its output frame), then the modal DOF *q*;
the boundary grids' positions and output frames and the mount point. A full
FE model is brought to this form by :func:`~discus_ros.core.fe.reduction.reduce_matrices`
(constraint modes :math:`\Psi = -K_{ff}^{-1} K_{fb}` and the kept clamped
modes). The reference DOF *r* are the six DOF of the first boundary grid, the
other boundary DOF *o* (cbcheck's ``bref = b[:6]``).

Matrix contents. Symmetry (checked to 1e-6 when the files are read),
definiteness of *M* (smallest eigenvalue of :math:`D^{-1/2} M D^{-1/2}`,
:math:`D = \mathrm{diag}\,M`), :math:`\max|\mathrm{diag}(M_{qq}) - 1|`, the
largest off-diagonal of :math:`M_{qq}` and :math:`K_{qq}`, the largest
:math:`|K_{bb}|` and :math:`|K_{bq}|`, the smallest :math:`\mathrm{diag}\,K_{qq}`
(:math:`\omega^2` of the lowest fixed-base mode).

Statical determinacy of the reference DOF. With :math:`K_{bb}` split into
*r* and *o*, the reference DOF restrain the rigid-body motion and nothing more
when the stiffness condensed to them vanishes:
:math:`K_{rr} - K_{ro} K_{oo}^{-1} K_{or} = 0` (measured as
:math:`\max_{ij} |\cdot|_{ij} / \sqrt{|K_{rr,ii} K_{rr,jj}|}`).

Three sets of rigid-body modes (6 columns each):

* stiffness-based :math:`R_s`: unit motions of the reference DOF, the other
  boundary DOF following statically, :math:`R_{s,o} = -K_{oo}^{-1} K_{or}`,
  modal rows 0 (about the reference grid, in its output axes);
* geometry-based :math:`R_g`: the rigid-body vectors of the boundary grids
  about the mount point (:func:`~discus_ros.core.fe.rigid.rigid_body_vectors`);
* eigensolution-based :math:`R_e = V_{:,1..6} (V_{r,1..6})^{-1}` from the six
  lowest free-free modes *V* of :math:`(K, M)` (about the reference grid).

From :math:`R_s`, each boundary grid's coordinates relative to the reference
grid (its axes): a grid's translation rows are :math:`[T \;\; -T [c]_\times]`
with *T* the rotation between the two grids' output frames, so
:math:`T^{-1}` times the rotation block is :math:`-[c]_\times`; its departure from a
skew matrix is the pattern error, *c* is compared with the grid file's
:math:`R_r^T (r_j - r_r)` and *T* with its :math:`R_j^T R_r` (an output frame left
out of the grid file shows there). Movement checks: the root-sum-square of each
column's translation (rotation) at each grid is 1 for a rigid motion. Mass
properties of :math:`R^T M R` for each set (:func:`~discus_ros.core.fe.massprops.cg_properties`).
Grounding: :math:`K R` per DOF and :math:`R^T K R` (zero for a free component).
Free-free modes: all of :math:`(K, M)` (dense), of which exactly six near 0 Hz
(below :data:`RIGID_FREQUENCY_RATIO` times the lowest fixed-base frequency)
prove the component is not grounded and has no mechanism.
"""

import numpy as np

from .massprops import cg_properties
from .rigid import rigid_body_vectors

#: Relative tolerance of the 'should be zero' checks (as :data:`.checks.TOLERANCE`).
TOLERANCE = 1e-6
#: A free-free mode counts as rigid below this fraction of the lowest fixed-base frequency.
RIGID_FREQUENCY_RATIO = 1e-3
#: Tolerance of the coordinate, pattern and movement checks (relative: of the boundary extent,
#: of 1).
GEOMETRY_TOLERANCE = 1e-4
#: Largest problem whose free-free modes are solved (dense).
FREE_FREE_MAX = 3000
RB_KINDS = ('stiffness', 'geometry', 'eigensolution')


def _gid(grid):
    """Return a grid id for JSON: an int, or a name (``'mount'``)."""
    return grid if isinstance(grid, str) else int(grid)


def _offdiag_max(mat):
    if mat.shape[0] < 2:
        return 0.0
    return float(np.max(np.abs(mat - np.diag(np.diag(mat)))))


def _scaled_max(mat, diag):
    d = np.sqrt(np.maximum(np.abs(diag), 1e-300))
    return float(np.max(np.abs(mat) / np.outer(d, d)))


def _stiffness_rb(kbb):
    """Return (R_s on the boundary (nb, 6), determinacy dict) from K_bb (reference: rows 0-5)."""
    nb = kbb.shape[0]
    rbs = np.zeros((nb, 6))
    rbs[:6] = np.eye(6)
    live = np.any(kbb != 0.0, axis=0)
    live[:6] = True
    other = np.nonzero(live[6:])[0] + 6
    krr = kbb[:6, :6]
    info = {'reference_dof': 6, 'other_dof': int(other.size),
            'zero_stiffness_dof': int(nb - 6 - other.size)}
    if other.size == 0:
        # One grid: its six DOF are the determinate support; K_bb is then the rigid tie's
        # residual (checked against the component's own stiffness scale by the tie check).
        info.update(ratio=None, condensed=krr.tolist(), passed=True,
                    note='one boundary grid: determinate by construction')
        return rbs, info
    kor = kbb[np.ix_(other, np.arange(6))]
    koo = kbb[np.ix_(other, other)]
    try:
        rbs[other] = -np.linalg.solve(koo, kor)
    except np.linalg.LinAlgError:
        info.update(ratio=None, condensed=None, passed=False,
                    note='K_oo is singular: the other boundary DOF are not restrained by the '
                         'reference DOF')
        return rbs, info
    condensed = krr + kor.T @ rbs[other]
    ratio = _scaled_max(condensed, np.diag(krr))
    info.update(ratio=ratio, condensed=condensed.tolist(), passed=bool(ratio <= TOLERANCE),
                note='K_rr - K_ro K_oo^-1 K_or')
    return rbs, info


def _coordinates(rbs, positions, rotations):
    """
    Return (coords (g, 3), pattern errors (g,), frame errors (g,)) from stiffness-based modes.

    The frame error is the largest difference between the rotation *T* the stiffness
    shows between a grid's output axes and the reference grid's, and the grid file's
    :math:`R_j^T R_r`.
    """
    coords, errors, frames = [], [], []
    for j in range(len(positions)):
        t = rbs[6 * j:6 * j + 3, :3]
        frames.append(float(np.max(np.abs(t - rotations[j].T @ rotations[0]))))
        try:
            rb = np.linalg.solve(t, rbs[6 * j:6 * j + 3, 3:])
        except np.linalg.LinAlgError:
            coords.append([np.inf] * 3)
            errors.append(np.inf)
            continue
        c = [rb[1, 2], rb[2, 0], rb[0, 1]]
        err = max(np.max(np.abs(np.diag(rb))), abs(rb[1, 2] + rb[2, 1]),
                  abs(rb[2, 0] + rb[0, 2]), abs(rb[0, 1] + rb[1, 0]))
        coords.append(c)
        errors.append(err)
    return np.array(coords, dtype=float), np.array(errors, dtype=float), np.array(frames)


def _rss(rb_b, ng):
    """Return (translation, rotation) root-sum-squares (g, 3) of rigid-body modes per grid."""
    per = rb_b.reshape(ng, 6, 6)
    return (np.sqrt(np.sum(per[:, :3, :3] ** 2, axis=1)),
            np.sqrt(np.sum(per[:, 3:, 3:] ** 2, axis=1)))


def _free_free(m, k):
    """
    Return (omega^2 ascending, modes (n, p)) of (K, M), null and massless DOF handled.

    DOF with no mass and no stiffness are left out (mode rows 0); DOF with
    stiffness but no mass are condensed statically, as pyYeti's cbcheck does.
    """
    import scipy.linalg as sla
    n = m.shape[0]
    live = np.any(m != 0.0, axis=0) | np.any(k != 0.0, axis=0)
    mm, kk = m[np.ix_(live, live)], k[np.ix_(live, live)]
    massless = ~np.any(mm != 0.0, axis=0)
    psi = None
    if np.any(massless):
        z, x = np.nonzero(massless)[0], np.nonzero(~massless)[0]
        psi = -np.linalg.solve(kk[np.ix_(z, z)], kk[np.ix_(z, x)])
        kk = kk[np.ix_(x, x)] + kk[np.ix_(x, z)] @ psi
        mm = mm[np.ix_(x, x)]
    lam, vec = sla.eigh(0.5 * (kk + kk.T), 0.5 * (mm + mm.T))
    if psi is not None:
        full = np.zeros((massless.size, vec.shape[1]))
        full[~massless] = vec
        full[massless] = psi @ vec
        vec = full
    out = np.zeros((n, vec.shape[1]))
    out[live] = vec
    return lam, out


def craig_bampton_checks(m, k, grid_ids, positions, rotations, reference, lowest_fixed_hz):
    """
    Return the cbcheck-grade checks of a Craig-Bampton component as a dict (SI).

    Parameters
    ----------
    m, k : ndarray (n, n)
        Craig-Bampton mass and stiffness, SI, boundary DOF first.
    grid_ids : sequence of int
        The boundary grids, in the order of the boundary DOF (or ``('mount',)``
        for a boundary tied to the mount).
    positions, rotations : ndarray (g, 3), (g, 3, 3)
        The boundary grids' positions (m, component frame) and output frames.
    reference : ndarray (3,)
        The mount point (m, component frame): the geometry-based modes' origin.
    lowest_fixed_hz : float
        The lowest fixed-base frequency (the scale of 'near 0 Hz').

    Returns
    -------
    dict
        Plain lists and numbers (JSON); ``failures`` lists what failed.

    """
    m = np.asarray(m, dtype=float)
    k = np.asarray(k, dtype=float)
    positions = np.asarray(positions, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    ng = len(grid_ids)
    nb = 6 * ng
    n = m.shape[0]
    b, q = slice(0, nb), slice(nb, n)
    mqq, kqq, kbb, kbq = m[q, q], k[q, q], k[b, b], k[b, q]
    out = {'reference_grid': _gid(grid_ids[0]), 'boundary_dof': nb, 'modal_dof': n - nb}

    dm = np.sqrt(np.maximum(np.abs(np.diag(m)), 1e-300))
    m_eig = np.linalg.eigvalsh(m / np.outer(dm, dm))
    out['mass_min_scaled_eigenvalue'] = float(m_eig[0])
    out['mass_positive_definite'] = bool(m_eig[0] > 1e-12)
    out['values'] = {
        'diag_mqq_minus_1_max': float(np.max(np.abs(np.diag(mqq) - 1.0))) if n > nb else 0.0,
        'mqq_offdiagonal_max': _offdiag_max(mqq),
        'kbb_max': float(np.max(np.abs(kbb))),
        'kbq_max': float(np.max(np.abs(kbq))) if n > nb else 0.0,
        'kqq_offdiagonal_max': _offdiag_max(kqq),
        'kqq_diagonal_min': float(np.min(np.diag(kqq))) if n > nb else float('nan')}

    rbs_b, determinacy = _stiffness_rb(kbb)
    out['determinacy'] = determinacy
    rbs = np.zeros((n, 6))
    rbs[b] = rbs_b
    rbg = rigid_body_vectors(positions, rotations, reference)

    coords, pattern, frame_err = _coordinates(rbs_b, positions, rotations)
    r_ref = rotations[0]
    expected = (positions - positions[0]) @ r_ref          # R_ref^T (r_j - r_ref), row-wise
    extent = float(np.max(np.linalg.norm(positions - positions[0], axis=1)))
    diff = np.linalg.norm(coords - expected, axis=1)
    out['coordinates'] = [{'grid': _gid(g), 'stiffness_m': [float(v) for v in c],
                           'geometry_m': [float(v) for v in e], 'pattern_error_m': float(p),
                           'difference_m': float(d), 'frame_difference': float(f)}
                          for g, c, e, p, d, f in zip(grid_ids, coords, expected, pattern, diff,
                                                      frame_err)]
    out['coordinate_error_max_m'] = float(np.max(pattern))
    out['coordinate_difference_max_m'] = float(np.max(diff))
    out['frame_difference_max'] = float(np.max(frame_err))
    out['boundary_extent_m'] = extent

    ff = None
    if n <= FREE_FREE_MAX:
        lam, vec = _free_free(m, k)
        ff = np.sqrt(np.abs(lam)) / (2.0 * np.pi)
        out['free_free_hz'] = [float(v) for v in ff]
        out['free_free_min_eigenvalue'] = float(lam[0])
        near = ff < RIGID_FREQUENCY_RATIO * lowest_fixed_hz
        out['free_free_rigid_count'] = int(np.sum(near))
        try:
            rbe = vec[:, :6] @ np.linalg.inv(vec[:6, :6])
        except np.linalg.LinAlgError:
            rbe = None
    else:
        rbe = None
        out['free_free_hz'] = None
        out['free_free_rigid_count'] = None
    sets = {'stiffness': (rbs, m, k), 'geometry': (rbg, m[b, b], kbb)}
    if rbe is not None:
        sets['eigensolution'] = (rbe, m, k)

    movement, mass, grounding = {}, {}, {}
    for kind, (rb, mass_mat, stiff) in sets.items():
        trans, rot = _rss(rb[:nb], ng)
        movement[kind] = {'translation': trans.tolist(), 'rotation': rot.tolist()}
        m6 = rb.T @ mass_mat @ rb
        props = cg_properties(0.5 * (m6 + m6.T))
        props['rigid_mass_matrix'] = m6.tolist()
        props['about'] = ('the mount point, component axes' if kind == 'geometry' else
                          (f'grid {grid_ids[0]}, its output axes' if ng > 1 or
                           not isinstance(grid_ids[0], str) else 'the mount point'))
        mass[kind] = props
        forces = stiff @ rb
        grounding[kind] = {'forces': forces.tolist(), 'sum': (rb.T @ forces).tolist(),
                           'max': float(np.max(np.abs(forces)))}
    out['movement'] = movement
    out['mass_properties'] = mass
    out['grounding'] = grounding

    failures = []
    if not determinacy['passed']:
        ratio = determinacy['ratio']
        failures.append(f'the reference DOF (grid {grid_ids[0]}) are not a statically '
                        'determinate support (' + (
                            determinacy['note'] if ratio is None else
                            f'condensed boundary stiffness ratio {ratio:.3g}: it restrains more '
                            'than the rigid-body motion, grounded or a wrong boundary set') + ')')
    scale = max(extent, 1e-300)
    if ng > 1 and out['coordinate_error_max_m'] > GEOMETRY_TOLERANCE * scale:
        failures.append('boundary-grid coordinates from the stiffness do not fit a rigid '
                        f'pattern (error {out["coordinate_error_max_m"]:.3g} m)')
    if ng > 1 and out['coordinate_difference_max_m'] > GEOMETRY_TOLERANCE * scale:
        worst = int(np.argmax(diff))
        failures.append(f'boundary grid {grid_ids[worst]} is {diff[worst]:.6g} m from where the '
                        'stiffness puts it (wrong grid coordinates or output frames)')
    if out['frame_difference_max'] > GEOMETRY_TOLERANCE:
        worst = int(np.argmax(frame_err))
        failures.append(f'the output frame of boundary grid {grid_ids[worst]} in the grid file is '
                        'not the one the stiffness shows (largest direction-cosine difference '
                        f'{frame_err[worst]:.3g}): its CD frame left out or wrong?')
    live = np.any(kbb != 0.0, axis=0).reshape(ng, 6)
    for kind in ('stiffness', 'geometry', 'eigensolution'):
        if kind not in movement:
            continue
        trans = np.array(movement[kind]['translation'])
        rot = np.array(movement[kind]['rotation'])
        bad = (np.abs(trans - 1.0) > GEOMETRY_TOLERANCE) & (live[:, :3] | (kind != 'stiffness'))
        bad |= (np.abs(rot - 1.0) > GEOMETRY_TOLERANCE) & (live[:, 3:] | (kind != 'stiffness'))
        if np.any(bad):
            g = int(np.nonzero(np.any(bad, axis=1))[0][0])
            failures.append(f'{kind}-based rigid-body movement at grid {grid_ids[g]} is not 1 '
                            f'(translation {np.round(trans[g], 4).tolist()}, rotation '
                            f'{np.round(rot[g], 4).tolist()})')
    if ff is not None:
        count = out['free_free_rigid_count']
        if count != 6:
            why = ('grounded: the boundary stiffness holds the component' if count < 6 else
                   'a mechanism or a part not connected')
            failures.append(f'{count} free-free modes near 0 Hz (6 expected): {why}')
        if out['free_free_min_eigenvalue'] < -1e-6 * (2 * np.pi * lowest_fixed_hz) ** 2:
            failures.append('the stiffness has a negative free-free eigenvalue '
                            f'({out["free_free_min_eigenvalue"]:.3g}): not positive '
                            'semi-definite')
    out['failures'] = failures
    return out
