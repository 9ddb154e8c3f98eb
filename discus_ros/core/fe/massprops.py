r"""
Mass properties of a 6x6 rigid-body mass matrix, and of a whole station (NASTRAN's GPWG).

A rigid-body mass matrix about a reference point *o* (axes of some frame) is

.. math::

    M_6 = \begin{bmatrix} m I & -m [c]_\times \\ m [c]_\times & I_o \end{bmatrix},
    \qquad I_o = I_c + m \left(|c|^2 I - c c^T\right),

with *c* the centre of mass relative to *o* and :math:`I_c` the inertia tensor
about the centre of mass (tensor components: products of inertia
:math:`-\int x y\,dm`). :func:`cg_properties` reads *c* and :math:`I_c` back
from any :math:`M_6`, direction by direction as pyYeti's ``cgmass`` does (so
a matrix whose three masses differ, the sign of a wrong stiffness or geometry,
still gives its numbers): :math:`c_x = M_{1,5}/M_{1,1}`, :math:`c_y =
M_{2,3}/M_{2,2}`, :math:`c_z = M_{0,4}/M_{0,0}` (zero-based) and :math:`I_c =
I_o` less the parallel-axis terms of each direction's own mass. Principal
moments are the eigenvalues of :math:`I_c` (ascending), principal axes its
eigenvectors (columns, each with its largest component positive, the third the
cross product of the first two: a right-handed frame), radii of gyration
:math:`\sqrt{I_{ii}/m}` about the axes through the centre of mass and
:math:`\sqrt{I_k/m}` about the principal axes.

Station (:func:`station_mass_properties`): every rigid module and every
appendage, placed by its pose in the primary module's frame (*R*, *p*:
:meth:`~discus_ros.core.modes.assembly.System.module_pose`,
:meth:`~discus_ros.core.modes.assembly.System.appendage_pose`), contributes its mass,
its centre of mass :math:`R c + p` and its inertia about its own centre of
mass :math:`R I_c R^T`; the station's centre of mass is the mass-weighted mean
and its inertia about it the sum of the parts' inertias about their own centres
plus :math:`m_k (|d_k|^2 I - d_k d_k^T)`, :math:`d_k` the part's centre less the
station's: what NASTRAN's grid point weight generator (GPWG) prints about the
reference point (the primary's origin, its axes) and about the centre of mass.
"""

import numpy as np

from ..frames import rigid_mass_matrix


def principal_axes(inertia):
    """
    Return (moments ascending, axes as columns, right-handed) of a 3x3 inertia tensor.

    Each axis has its largest component positive; the third axis is the cross
    product of the first two.
    """
    moments, axes = np.linalg.eigh(0.5 * (inertia + np.transpose(inertia)))
    for k in range(2):
        col = axes[:, k]
        if col[np.argmax(np.abs(col))] < 0.0:
            axes[:, k] = -col
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    return moments, axes


def _radii(moments, masses):
    # None (JSON null) where a moment is negative: no real radius (a wrong rigid-body set).
    return [float(np.sqrt(i / m)) if i >= 0.0 and m > 0.0 else None
            for i, m in zip(moments, masses)]


def cg_properties(m6):
    """
    Return the mass properties of a 6x6 rigid-body mass matrix (see the module docstring).

    Returns
    -------
    dict
        ``mass_kg`` (the x mass, :math:`M_{0,0}`), ``masses_kg`` (the three
        diagonal masses), ``center_of_mass_m`` (relative to the matrix's
        reference point, its axes), ``inertia_cg_kg_m2`` (3x3, about the centre
        of mass), ``principal_moments_kg_m2`` (ascending),
        ``principal_axes`` (3x3, columns), ``radii_of_gyration_m`` (about the
        axes through the centre of mass) and ``principal_radii_of_gyration_m``
        (None where a moment is negative).

    """
    m = np.asarray(m6, dtype=float)
    mx, my, mz = np.diag(m)[:3]
    dx, dy, dz = m[1, 5] / my, m[2, 3] / mz, m[0, 4] / mx
    parallel = np.array([[mz * dy ** 2 + my * dz ** 2, -mz * dx * dy, -my * dx * dz],
                         [-mz * dx * dy, mz * dx ** 2 + mx * dz ** 2, -mx * dy * dz],
                         [-my * dx * dz, -mx * dy * dz, mx * dy ** 2 + my * dx ** 2]])
    inertia = m[3:, 3:] - parallel
    moments, axes = principal_axes(inertia)
    masses = np.array([mx, my, mz])
    along = np.einsum('ik,i,ik->k', axes, masses, axes)      # mass seen along each axis
    return {'mass_kg': float(mx), 'masses_kg': [float(v) for v in masses],
            'center_of_mass_m': [float(dx), float(dy), float(dz)],
            'inertia_cg_kg_m2': inertia.tolist(),
            'principal_moments_kg_m2': [float(v) for v in moments],
            'principal_axes': axes.tolist(),
            'radii_of_gyration_m': _radii(np.diag(inertia), masses),
            'principal_radii_of_gyration_m': _radii(moments, along)}


def _parts(station, system):
    """Yield (name, kind, component, rotation, position) of each part, pose in the primary."""
    for i, mod in enumerate(station.modules):
        rot, pos = system.module_pose(i)
        yield mod.name, 'module', mod, rot, pos
    for j, app in enumerate(station.appendages):
        rot, pos = system.appendage_pose(j)
        yield app.name, 'appendage', app, rot, pos


def station_mass_properties(station, system=None):
    """
    Return the station's mass summary about the primary's origin and about its centre of mass.

    Parameters
    ----------
    station : Station
        A (configured) station: its modules, then its appendages.
    system : System, optional
        Its assembly (built if not given); only its poses are used.

    Returns
    -------
    dict
        ``mass_kg``, ``center_of_mass_m`` (primary frame), ``inertia_origin_kg_m2``
        (3x3 about the primary's origin, primary axes), ``inertia_cg_kg_m2`` (3x3
        about the centre of mass, primary axes), ``principal_moments_kg_m2``,
        ``principal_axes`` (columns, primary axes), ``radii_of_gyration_m``,
        ``principal_radii_of_gyration_m``, ``rigid_mass_matrix`` (6x6 about the
        primary's origin: GPWG's MO) and ``components``: per module and
        appendage its ``mass_kg``, ``mass_fraction``, ``center_of_mass_m``
        (primary frame) and ``inertia_cg_fraction`` (the diagonal of its share
        of the inertia about the station's centre of mass, as fractions).

    """
    if system is None:
        from ..modes import System
        system = System(station)
    parts = []
    for name, kind, comp, rot, pos in _parts(station, system):
        c_own = np.asarray(comp.center_of_mass, dtype=float)
        i_own = np.asarray(comp.inertia, dtype=float) - comp.mass * (
            np.dot(c_own, c_own) * np.eye(3) - np.outer(c_own, c_own))
        parts.append((name, kind, float(comp.mass), rot @ c_own + pos, rot @ i_own @ rot.T))
    mass = sum(p[2] for p in parts)
    com = sum(p[2] * p[3] for p in parts) / mass

    def about(point, m_k, c_k, i_k):
        d = c_k - point
        return i_k + m_k * (np.dot(d, d) * np.eye(3) - np.outer(d, d))

    shares = [about(com, p[2], p[3], p[4]) for p in parts]
    inertia_cg = sum(shares)
    inertia_o = sum(about(np.zeros(3), p[2], p[3], p[4]) for p in parts)
    moments, axes = principal_axes(inertia_cg)
    diag = np.diag(inertia_cg)
    return {
        'mass_kg': float(mass), 'center_of_mass_m': [float(v) for v in com],
        'inertia_origin_kg_m2': inertia_o.tolist(), 'inertia_cg_kg_m2': inertia_cg.tolist(),
        'principal_moments_kg_m2': [float(v) for v in moments],
        'principal_axes': axes.tolist(),
        'radii_of_gyration_m': _radii(diag, [mass] * 3),
        'principal_radii_of_gyration_m': _radii(moments, [mass] * 3),
        'rigid_mass_matrix': rigid_mass_matrix(mass, com, inertia_o).tolist(),
        'components': [{'name': p[0], 'kind': p[1], 'mass_kg': p[2],
                        'mass_fraction': p[2] / mass,
                        'center_of_mass_m': [float(v) for v in p[3]],
                        'inertia_cg_fraction': [float(v) for v in np.diag(s) / diag]}
                       for p, s in zip(parts, shares)]}
