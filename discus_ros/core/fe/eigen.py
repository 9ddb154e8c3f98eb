r"""
The clamped (fixed-interface) eigenproblem of an FE component, with its checks.

With the boundary DOF held, the cantilever modes solve

.. math:: K_{ff} \phi = \omega^2 M_{ff} \phi, \qquad \phi^T M_{ff} \phi = 1 .

Up to :data:`DENSE_MAX` free DOF the problem is solved densely (LAPACK
``eigh``; with a singular mass, e.g. massless rotations, as
:math:`M \phi = \omega^{-2} K \phi`); above, by sparse shift-invert Lanczos
(``scipy.sparse.linalg.eigsh``, shift 0, reusing the factorisation below).

Before solving, :math:`K_{ff}` is factorised as :math:`P K_{ff} P^T = L D L^T`
(SuperLU in symmetric mode, diagonal pivots). By Sylvester's law of inertia
the number of negative pivots in *D* is the number of negative eigenvalues
(the Sturm count of FE codes), and a pivot far below its matrix diagonal,
:math:`K_{ii} / D_{ii} >` :data:`MAX_PIVOT_RATIO` (NASTRAN's MAXRATIO), marks a
rigid-body or mechanism eigenvalue: the boundary does not restrain the
component. The mass matrix is checked the same way, on :math:`M + \delta I`
with :math:`\delta = 10^{-9} \max M_{ii}` (negative pivots: negative
eigenvalues of *M*).
"""

import numpy as np

from ..errors import ModelError

#: Largest number of free DOF solved densely.
DENSE_MAX = 1500
#: Pivot ratio K_ii / D_ii beyond which the clamped stiffness counts as singular.
MAX_PIVOT_RATIO = 1e10


def _ldl_pivots(mat):
    """Return (pivots per original DOF, factor) of ``mat``, or (None, None) if singular."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    a = sp.csc_matrix(mat)
    try:
        lu = spla.splu(a, permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0.0,
                       options={'SymmetricMode': True})
    except RuntimeError:          # 'Factor is exactly singular'
        return None, None
    if not np.array_equal(lu.perm_r, lu.perm_c):   # pragma: no cover - off-diagonal pivot
        return 'unsymmetric', lu
    return lu.U.diagonal()[lu.perm_c], lu


def check_mass(mass, source):
    """
    Raise a ModelError naming ``source`` if the mass matrix has negative eigenvalues.

    Returns the smallest eigenvalue when it is cheap (dense size), else None.
    """
    n = mass.shape[0]
    top = float(np.max(np.abs(mass.diagonal())))
    if n <= DENSE_MAX:
        eig = np.linalg.eigvalsh(mass.toarray())
        if eig[0] < -1e-9 * max(top, eig[-1]):
            neg = int(np.sum(eig < -1e-9 * max(top, eig[-1])))
            raise ModelError(f'mass matrix has {neg} negative eigenvalue'
                             f'{"s" if neg > 1 else ""} (smallest {eig[0]:.6g})', source)
        return float(eig[0])
    import scipy.sparse as sp
    pivots, _ = _ldl_pivots(mass + 1e-9 * top * sp.identity(n, format='csc'))
    if pivots is None or isinstance(pivots, str):
        raise ModelError('mass matrix: the factorisation used to check its definiteness '
                         'failed', source)
    neg = int(np.sum(pivots < 0.0))
    if neg:
        raise ModelError(f'mass matrix has {neg} negative eigenvalue{"s" if neg > 1 else ""} '
                         '(negative pivots of M)', source)
    return None


def clamped_modes(kff, mff, count=None, max_frequency_hz=None, source=None, dof_name=str,
                  factor=None):
    """
    Return (omega^2, mass-normalised shapes) of the lowest clamped modes.

    Parameters
    ----------
    kff, mff : sparse matrices
        Stiffness and mass of the free (non-boundary) DOF, SI.
    count : int, optional
        Number of modes (the lowest).
    max_frequency_hz : float, optional
        Keep the modes up to this frequency (with ``count``, both apply).
    source : str
        The stiffness file, named in errors.
    dof_name : callable
        ``dof_name(i)`` describes free DOF ``i`` in messages (grid and direction).
    factor : list, optional
        If given, the factorisation of ``kff`` (a ``scipy.sparse.linalg.SuperLU``,
        whose ``solve`` applies :math:`K_{ff}^{-1}`) is appended to it, for the
        constraint modes of the Craig-Bampton form.

    Returns
    -------
    (lam, phi, method) : (ndarray (k,), ndarray (nf, k), str)

    Raises
    ------
    ModelError
        Negative or rigid-body eigenvalues of the clamped problem, no mode
        below ``max_frequency_hz``.

    """
    n = kff.shape[0]
    pivots, lu = _ldl_pivots(kff)
    if factor is not None and lu is not None:
        factor.append(lu)
    if pivots is None:
        raise ModelError('the clamped stiffness matrix is exactly singular: the boundary does '
                         'not restrain the component (rigid-body or mechanism eigenvalue in the '
                         'clamped problem)', source)
    if not isinstance(pivots, str):
        diag = np.abs(kff.diagonal())
        ratio = diag / np.maximum(np.abs(pivots), 1e-300)
        worst = int(np.argmax(ratio))
        # A pivot lost in rounding is a zero eigenvalue (whatever its sign), not a negative one.
        if ratio[worst] > MAX_PIVOT_RATIO:
            raise ModelError(f'the clamped stiffness is singular (pivot ratio '
                             f'{ratio[worst]:.3g} at {dof_name(worst)}): the boundary does not '
                             'restrain the component (rigid-body or mechanism eigenvalue in '
                             'the clamped problem)', source)
        neg = np.nonzero(pivots < 0.0)[0]
        if neg.size:
            raise ModelError(f'the clamped stiffness has {neg.size} negative eigenvalue'
                             f'{"s" if neg.size > 1 else ""} (negative pivot at '
                             f'{dof_name(int(neg[0]))}): not positive definite', source)
    lam_max = None if max_frequency_hz is None else (2.0 * np.pi * max_frequency_hz) ** 2
    if n <= DENSE_MAX:
        lam, phi = _dense(kff, mff)
        method = 'dense'
    else:
        lam, phi = _sparse(kff, mff, lu, count, lam_max, n)
        method = 'sparse'
    if lam.size and lam[0] <= 0.0:
        raise ModelError(f'the clamped problem has a non-positive eigenvalue {lam[0]:.6g} '
                         '(the boundary does not restrain the component)', source)
    keep = np.arange(lam.size)
    if lam_max is not None:
        keep = keep[lam <= lam_max]
    if count is not None:
        keep = keep[:count]
    if keep.size == 0:
        lowest = np.sqrt(lam[0]) / (2 * np.pi) if lam.size else float('nan')
        raise ModelError(f'no clamped mode below {max_frequency_hz:g} Hz (lowest '
                         f'{lowest:.6g} Hz)', source)
    phi = phi[:, keep]
    # Mass normalisation and a deterministic sign: the largest entry of each shape > 0.
    phi = phi / np.sqrt(np.einsum('ij,ij->j', phi, mff @ phi))
    big = np.argmax(np.abs(phi), axis=0)
    phi = phi * np.sign(phi[big, np.arange(phi.shape[1])])
    return lam[keep], phi, method


def _dense(kff, mff):
    import scipy.linalg as sla
    kd, md = kff.toarray(), mff.toarray()
    try:
        lam, phi = sla.eigh(kd, md)
    except (np.linalg.LinAlgError, ValueError):
        # Singular mass (massless DOF): M phi = mu K phi, omega^2 = 1 / mu for mu > 0.
        mu, phi = sla.eigh(md, kd)
        pos = mu > 1e-12 * max(mu[-1], 1e-300)
        mu, phi = mu[pos][::-1], phi[:, pos][:, ::-1]
        lam = 1.0 / mu
    return lam, phi


def _sparse(kff, mff, lu, count, lam_max, n):
    import scipy.sparse.linalg as spla
    op = None
    if lu is not None:
        op = spla.LinearOperator(kff.shape, matvec=lu.solve, dtype=float)
    k = min(count if count is not None else 20, n - 2)
    while True:
        lam, phi = spla.eigsh(kff, k=k, M=mff, sigma=0.0, which='LM', OPinv=op)
        order = np.argsort(lam)
        lam, phi = lam[order], phi[:, order]
        if lam_max is None or lam[-1] > lam_max or k >= n - 2 or \
                (count is not None and k >= count):
            return lam, phi
        k = min(2 * k, n - 2)
