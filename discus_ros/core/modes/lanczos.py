r"""
Single-shift Lanczos on the assembled absolute-coordinate matrices, and Sturm counts.

ARPACK's shift-invert Lanczos with a negative shift (a shift of exactly zero would be
singular for a free station); the factorisation of :math:`K - \sigma M` has almost no fill
(appendage modes couple only to their parent's 6 DOF, the modules form a tree). It is the
fallback of the structured path
(``discus_ros.core.modes.slicing``). :func:`count_below` is the Sturm count that certifies
both.
"""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .dense import solve_dense
from ..errors import SolverError


def negative_shift(system):
    """Negative shift of the order of the lowest elastic eigenvalue (never exactly 0)."""
    kd = system.stiffness_absolute.diagonal()
    md = system.mass_absolute.diagonal()
    ratios = kd[kd > 0] / md[kd > 0]
    scale = np.min(ratios) if ratios.size else 1.0
    return -0.01 * scale


def factorise(matrix):
    """Sparse LU of a symmetric matrix with symmetric (diagonal) pivoting."""
    try:
        return spla.splu(matrix.tocsc(), permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0.0,
                         options={'SymmetricMode': True})
    except RuntimeError as exc:
        raise SolverError(f'sparse factorisation failed: {exc}') from None


def count_below(system, lam):
    r"""
    Count the eigenvalues of (K, M) below ``lam`` (Sylvester's law of inertia).

    The number of negative pivots of a symmetric factorisation of
    :math:`A = K - \lambda M` (absolute coordinates, as assembled) equals the number of
    eigenvalues below :math:`\lambda`. The appendage modal block :math:`A_{aa}` is
    diagonal there (an appendage mode couples only to its parent's DOF), so by
    Haynsworth's inertia additivity the count is the negative entries of :math:`A_{aa}`
    plus the negative pivots of the Schur complement
    :math:`A_{rr} - A_{ra} A_{aa}^{-1} A_{ar}` on the module DOF (a small sparse
    factorisation); the whole matrix is factorised where that block is not diagonal or
    has a zero. Returns None if the factorisation pivoted off the diagonal (then the pivots
    do not give the inertia).
    """
    nr = system.n_rigid
    k, m = system.stiffness_absolute.tocsr(), system.mass_absolute.tocsr()
    k_aa, m_aa = k[nr:, nr:], m[nr:, nr:]
    d = k_aa.diagonal() - lam * m_aa.diagonal()
    diagonal = (np.count_nonzero(k_aa.data) == np.count_nonzero(k_aa.diagonal())
                and np.count_nonzero(m_aa.data) == np.count_nonzero(m_aa.diagonal()))
    if system.dof > nr and diagonal and np.all(d != 0.0):
        a_ra = k[:nr, nr:] - lam * m[:nr, nr:]
        schur = ((k[:nr, :nr] - lam * m[:nr, :nr])
                 - a_ra @ sp.diags(1.0 / d) @ a_ra.T)
        lu = factorise(schur)
        if not np.array_equal(lu.perm_r, lu.perm_c):
            return None
        return int(np.count_nonzero(d < 0.0)) + int(np.count_nonzero(lu.U.diagonal() < 0.0))
    lu = factorise(k - lam * m)
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    return int(np.count_nonzero(lu.U.diagonal() < 0.0))


def solve_lanczos(system, n0, k, max_frequency_hz):
    """Return the lowest ``k`` elastic (lambda, absolute shapes, details), one shift."""
    n = system.dof
    if k == 0:
        return np.zeros(0), np.zeros((n, 0)), {}
    if n0 + k >= n - 1:
        # ARPACK finds at most n - 1 eigenpairs: all of them is a dense problem anyway.
        return solve_dense(system, n0, k, max_frequency_hz) + ({'path': 'dense'},)
    kabs = system.stiffness_absolute.tocsc()
    mabs = system.mass_absolute.tocsc()
    sigma = negative_shift(system)
    lu = factorise(kabs - sigma * mabs)
    opinv = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
    want, extra = n0 + k, 0
    for _attempt in range(6):
        nev = min(want + extra, n - 1)
        ncv = min(n, max(2 * nev + 1, nev + 32))
        rng = np.random.default_rng(12345 + _attempt)
        try:
            lam, vec = spla.eigsh(kabs, k=nev, M=mabs, sigma=sigma, which='LM', OPinv=opinv,
                                  ncv=ncv, v0=rng.standard_normal(n), tol=0.0)
        except spla.ArpackError as exc:
            raise SolverError(f'Lanczos eigen-solution failed: {exc}') from None
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        # A single-vector Lanczos can miss copies of a repeated eigenvalue: count the
        # eigenvalues below the highest one found (Sturm sequence) and ask for more if needed.
        top = lam[min(want, nev) - 1]
        below = count_below(system, top * (1.0 - 1e-8)) if top > 0 else None
        found = int(np.count_nonzero(lam < top * (1.0 - 1e-8)))
        if below is not None and below > found:
            extra += below - found + 8
            continue
        lam, vec = lam[n0:want], vec[:, n0:want]
        # With a frequency cut-off, ask for more until the cut-off is passed.
        if (max_frequency_hz is None or want >= n - 1 or
                np.sqrt(max(lam[-1], 0.0)) / (2 * np.pi) > max_frequency_hz):
            return lam, system.from_absolute(vec), {'path': 'lanczos'}
        want = min(n - 1, 2 * want)
    raise SolverError('Lanczos eigen-solution did not find every eigenvalue below '
                      f'{np.sqrt(max(top, 0.0)) / (2 * np.pi):.6g} Hz')
