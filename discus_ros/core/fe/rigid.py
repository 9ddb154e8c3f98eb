r"""
Rigid-body vectors of FE grids about a mount point, and the rigid (RBE2) tie.

A small rigid motion :math:`[d; \theta]` of the appendage frame (origin at the
mount point :math:`o`, axes of the component frame) moves grid *i* at
:math:`r_i` by :math:`d + \theta \times (r_i - o)` and turns it by
:math:`\theta`. NASTRAN writes a grid's DOF in the grid's own output frame
(CD), whose axes are the columns of :math:`R_i`, so in the grid's DOF

.. math::

    T_i = \begin{bmatrix} R_i^T & -R_i^T [r_i - o]_\times \\ 0 & R_i^T \end{bmatrix},
    \qquad u_i = T_i \, [d; \theta] .

Stacked over the boundary grids, :math:`T` is the RBE2 tie of several
boundary grids to the one mount (the boundary DOF follow the mount's 6 DOF);
stacked over every grid it is the matrix *R* of the component's rigid-body
vectors. A rigid motion costs no strain energy, so for a component that is
free apart from its boundary the tie's residual stiffness
:math:`T^T K_{bb} T` (Craig-Bampton: :math:`K_{bb}` the boundary stiffness)
or :math:`R^T K R` (full matrices) vanishes. :func:`residual_ratio` measures
it against the stiffness the same motion meets DOF by DOF,
:math:`Q = T^T |\mathrm{diag}\,K| T`: a wrong output frame or a grounded
component gives a ratio of order one, rounding about 1e-12.
"""

import numpy as np

from ..frames import skew


def rigid_body_vectors(positions, rotations, reference):
    """
    Return the (6n, 6) rigid-body vectors of grids about ``reference``.

    Parameters
    ----------
    positions : array (n, 3)
        Grid positions in the component frame.
    rotations : array (n, 3, 3)
        Output frame axes of each grid (columns) in the component frame.
    reference : array (3,)
        The mount point (same frame and unit as ``positions``).

    """
    positions = np.asarray(positions, dtype=float)
    n = len(positions)
    out = np.zeros((6 * n, 6))
    ref = np.asarray(reference, dtype=float)
    for i in range(n):
        rt = np.asarray(rotations[i]).T
        out[6 * i:6 * i + 3, :3] = rt
        out[6 * i:6 * i + 3, 3:] = -rt @ skew(positions[i] - ref)
        out[6 * i + 3:6 * i + 6, 3:] = rt
    return out


def residual_ratio(residual, scale):
    """
    Return max_ij |P_ij| / sqrt(Q_ii Q_jj): a residual stiffness against its scale.

    ``residual`` is :math:`P = T^T K T`, ``scale`` :math:`Q = T^T |diag K| T`.
    """
    d = np.sqrt(np.maximum(np.diag(scale), 1e-300))
    return float(np.max(np.abs(residual) / np.outer(d, d)))
