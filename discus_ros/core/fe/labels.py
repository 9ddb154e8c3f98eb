r"""
Mode labels of imported cantilever modes: bending, twisting or axial, with the axis.

From the shapes (:func:`labels_from_shapes`). The component's long axis *a* is
the principal direction of the grids' second moment of mass about the mount,
:math:`\sum m_i (r_i - o)(r_i - o)^T`. A mode's kinetic energy, lumped per
grid (mass :math:`m_i` = mean of the grid's translational diagonal, rotary
inertia from its rotational diagonal), is split into

* axial: :math:`\sum m_i (u_i \cdot a)^2`;
* twisting: :math:`\sum J_{a,i} (\theta_i \cdot a)^2` plus, for sections of
  several grids (plates, shells, solids: grids grouped by their coordinate
  along *a*), the motion tangential to the axis left after removing each
  section's mean transverse translation;
* bending: the rest of the transverse translation; its direction is the
  principal direction of :math:`\sum m_i u_{\perp i} u_{\perp i}^T`.

The largest share names the mode: ``Bending z`` (deflection along z),
``Twisting x`` or ``Axial x`` (about / along the long axis x); an axis is
named when it lies within 8 degrees of a frame axis.

From the participation only (:func:`labels_from_participation`, a
Craig-Bampton model without physical shapes): the long axis is the principal
axis of least inertia about the centre of mass, and the mode's effective-mass
fractions decide: along the axis, axial; about it, twisting; a transverse
translation along *b*, or a rotation about *c* (deflection along
:math:`a \times c`), bending. A mode with less than 1e-4 of every effective
mass is ``Local``.
"""

import numpy as np

from ..frames import inertia_about_com

_AXES = 'xyz'
_SNAP = np.cos(np.radians(8.0))


def _axis_name(v):
    k = int(np.argmax(np.abs(v)))
    return _AXES[k] if abs(v[k]) >= _SNAP * np.linalg.norm(v) else None


def _label(kind, direction):
    name = _axis_name(direction)
    return f'{kind} {name}' if name else kind


def long_axis(points, weights):
    """Return the unit principal direction of sum w (r r^T) (largest moment)."""
    pts = np.asarray(points, dtype=float)
    tensor = (pts * np.asarray(weights)[:, None]).T @ pts
    if not np.any(tensor):
        return np.array([1.0, 0.0, 0.0])
    _, vec = np.linalg.eigh(tensor)
    a = vec[:, -1]
    return a * np.sign(a[int(np.argmax(np.abs(a)))])


def labels_from_shapes(shapes, positions, grid_mass, grid_rot_inertia):
    """
    Return one label per mode from its grid shapes.

    Parameters
    ----------
    shapes : array (modes, grids, 6)
        Per mode and grid ``[t(3), r(3)]`` in the appendage frame.
    positions : array (grids, 3)
        Grid positions relative to the mount, appendage frame.
    grid_mass : array (grids,)
        Lumped translational mass per grid.
    grid_rot_inertia : array (grids, 3, 3)
        Lumped rotary inertia per grid, appendage frame.

    """
    pos = np.asarray(positions, dtype=float)
    m = np.maximum(np.asarray(grid_mass, dtype=float), 0.0)
    a = long_axis(pos, m)
    s = pos @ a
    extent = max(float(np.ptp(s)), float(np.max(np.linalg.norm(pos, axis=1))), 1e-300)
    sections = np.unique(np.round(s / (1e-6 * extent)), return_inverse=True)[1].ravel()
    count = np.bincount(sections)
    sec_mass = np.bincount(sections, weights=m)
    multi = (count[sections] >= 2) & (sec_mass[sections] > 0.0)
    w = np.where(multi, m / np.where(sec_mass > 0.0, sec_mass, 1.0)[sections], 0.0)

    def section_mean(v):
        """Return, per grid, the mass-weighted mean of ``v`` (grids, ...) over its section."""
        flat = v.reshape(len(m), -1)
        sums = np.stack([np.bincount(sections, weights=w * c, minlength=count.size)
                         for c in flat.T], axis=1)
        return sums[sections].reshape(v.shape)

    perp = pos - np.outer(s, a)
    rho = perp - section_mean(perp)
    norm = np.linalg.norm(rho, axis=1)
    ok = multi & (norm > 1e-9 * extent)
    tang = np.zeros_like(rho)
    tang[ok] = np.cross(a, rho[ok] / norm[ok, None])
    j_a = np.einsum('i,gij,j->g', a, grid_rot_inertia, a)
    shapes = np.asarray(shapes, dtype=float)
    u, th = shapes[:, :, :3], shapes[:, :, 3:]
    ua = u @ a
    u_perp = u - ua[:, :, None] * a
    # Per mode: motion tangential to the axis after removing each section's mean translation.
    rest = u_perp - np.moveaxis(section_mean(np.moveaxis(u_perp, 0, 1)), 1, 0)
    along = np.einsum('mgi,gi->mg', rest, tang)
    transverse = u_perp - along[:, :, None] * tang
    axial = np.sum(m * ua ** 2, axis=1)
    twist = np.sum(j_a * (th @ a) ** 2, axis=1) + np.sum(m * along ** 2, axis=1)
    tensors = np.einsum('mgi,g,mgj->mij', transverse, m, transverse)
    bending = np.trace(tensors, axis1=1, axis2=2)
    labels = []
    for i, kind in enumerate(np.argmax(np.stack([bending, twist, axial], axis=1), axis=1)):
        if kind == 0:
            labels.append(_label('Bending', np.linalg.eigh(tensors[i])[1][:, -1]))
        elif kind == 1:
            labels.append(_label('Twisting', a))
        else:
            labels.append(_label('Axial', a))
    return labels


def labels_from_participation(participation, modal_masses, rigid_mass):
    """Return one label per mode from its effective-mass fractions (no shapes needed)."""
    m6 = np.asarray(rigid_mass, dtype=float)
    mass = m6[0, 0]
    cx = m6[3:, :3] / mass                  # [c]x
    com = np.array([cx[2, 1], cx[0, 2], cx[1, 0]])
    i_c = inertia_about_com(mass, com, m6[3:, 3:])
    vals, vecs = np.linalg.eigh(i_c)
    a = vecs[:, 0] * np.sign(vecs[int(np.argmax(np.abs(vecs[:, 0]))), 0])
    labels = []
    for row, mu in zip(np.asarray(participation, dtype=float), modal_masses):
        frac = row ** 2 / mu / np.maximum(np.diag(m6), 1e-300)
        if frac.max() < 1e-4:
            labels.append('Local')
            continue
        # Fractions along / about the long axis and the transverse directions.
        t, r = frac[:3], frac[3:]
        axial = float(t @ a ** 2)
        twist = float(r @ a ** 2)
        trans = t - axial * a ** 2
        rot = r - twist * a ** 2
        # A rotation about c bends the axis along a x c.
        bend_dir = trans + np.abs(np.cross(a, np.eye(3)) ** 2).T @ rot
        bending = float(np.sum(trans) + np.sum(rot))
        kind = int(np.argmax([bending, twist, axial]))
        if kind == 0:
            labels.append(_label('Bending', np.sqrt(np.maximum(bend_dir, 0.0))))
        elif kind == 1:
            labels.append(_label('Twisting', a))
        else:
            labels.append(_label('Axial', a))
    return labels
