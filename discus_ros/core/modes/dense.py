r"""
Dense eigen-solution of a station: LAPACK ``eigh`` on M and K in the paper's coordinates.

The path for models up to :data:`DENSE_LIMIT` DOF (as the paper's Householder solution);
the low modes of a model with a very wide spectrum are recomputed in flexibility form
(:func:`refine_low_modes`).
"""

import numpy as np
import scipy.linalg as sla

from .assembly import interface_null_space
from ..errors import SolverError

#: Models with at most this many DOF use the dense solver.
DENSE_LIMIT = 800


def solve_dense(system, n0, k, max_frequency_hz):
    """Return the lowest ``k`` elastic (lambda, shapes) by LAPACK (paper's coordinates)."""
    m = system.mass.toarray()
    kk = system.stiffness.toarray()
    if k == 0:
        return np.zeros(0), np.zeros((system.dof, 0))
    hi = n0 + k - 1
    n = system.dof
    try:
        if n <= 400 or 2 * (hi + 1) > n:
            # The full solution, sliced: LAPACK's subset driver (gvx) is an order of magnitude
            # slower on small dense models here (about 30 ms against 2 ms at 96 DOF).
            lam_all = sla.eigh(kk, m)
            lam, vec = lam_all[0][:hi + 1], lam_all[1][:, :hi + 1]
            lam_max = lam_all[0][-1]
        else:
            lam, vec = sla.eigh(kk, m, subset_by_index=[0, hi])
            lam_max = sla.eigh(kk, m, eigvals_only=True, subset_by_index=[n - 1, n - 1])[0]
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f'dense eigen-solution failed: {exc}') from None
    lam, vec = lam[n0:], vec[:, n0:]
    lam_min = lam[0] if len(lam) else 0.0
    if lam_min > 0.0 and lam_max / lam_min > SPREAD_LIMIT:
        lam, vec = refine_low_modes(system, m, lam, vec, np.sqrt(lam_max * lam_min))
    return lam, vec


#: Eigenvalue spread (largest / lowest elastic) beyond which the dense path recomputes the low
#: modes in flexibility form: LAPACK's absolute error eps * lambda_max would exceed 1e-7 of the
#: lowest eigenvalue (a "rigid" interface of 1e18 N/m on modules of 1e8 N/m).
SPREAD_LIMIT = 1.0e8


def refine_low_modes(system, m, lam, vec, crossover):
    r"""
    Recompute the elastic modes below ``crossover`` in flexibility form; keep the others.

    K is block diagonal in the paper's coordinates, so its square-root flexibility is exact
    block by block: :math:`S = \mathrm{blockdiag}(V_b \Lambda_b^{-1/2})` over the range of
    every block (:math:`S^T K S = I`). With the zero-frequency basis *N* and the projection
    :math:`P = I - N (N^T M N)^{-1} N^T M` (elastic modes are M-orthogonal to *N*),
    :math:`\phi = P S z` turns :math:`K\phi = \lambda M\phi` into the standard problem

    .. math:: C z = \mu z, \qquad C = S^T P^T M P S, \quad \mu = 1/\lambda .

    The lowest modes are the largest :math:`\mu`, accurate to :math:`\epsilon\,\|C\| =
    \epsilon/\lambda_{min}`: a very stiff interface only adds tiny entries to *C* (its
    flexibility), where in the stiffness form it sets the error of every eigenvalue to
    :math:`\epsilon\,\lambda_{max}`. Above ``crossover`` (the geometric mean of the two
    ends, where both forms are equally accurate) the stiffness form's modes are kept.
    """
    station = system.station
    n = system.dof
    cols = []
    for i, mod in enumerate(station.modules[1:], start=1):
        w, v = np.linalg.eigh(mod.interface.stiffness)
        keep = w > 0.0
        keep[:interface_null_space(mod.interface.stiffness).shape[1]] = False
        block = np.zeros((n, int(keep.sum())))
        block[6 * i:6 * i + 6] = v[:, keep] / np.sqrt(w[keep])
        cols.append(block)
    for j, app in enumerate(station.appendages):
        rows = np.arange(n)[system.components[system.n_modules + j].dofs]
        block = np.zeros((n, app.mode_count))
        block[rows, np.arange(app.mode_count)] = 1.0 / np.sqrt(app.modal_masses
                                                               * app.omega_rad_s ** 2)
        cols.append(block)
    s = np.hstack(cols) if cols else np.zeros((n, 0))
    null = system.zero_mode_basis()
    mn = m @ null
    ms = m @ s
    gram = null.T @ mn
    coupling = np.linalg.solve(gram, mn.T @ s)                    # (N^T M N)^-1 N^T M S
    c = s.T @ ms - (mn.T @ s).T @ coupling
    try:
        mu, z = np.linalg.eigh(0.5 * (c + c.T))
    except np.linalg.LinAlgError as exc:
        raise SolverError(f'dense eigen-solution (flexibility form) failed: {exc}') from None
    order = np.argsort(mu)[::-1]
    mu, z = mu[order], z[:, order]
    low = int(np.count_nonzero(mu > 1.0 / crossover))
    low = min(low, len(lam))
    mu, z = mu[:low], z[:, :low]
    shapes = (s @ z - null @ (coupling @ z)) / np.sqrt(mu)
    out_lam = np.concatenate([1.0 / mu, lam[low:]])
    out_vec = np.hstack([shapes, vec[:, low:]])
    return out_lam, out_vec


def mass_orthonormalise(basis, mass):
    """Return basis @ L^-T so that the result is M-orthonormal."""
    gram = basis.T @ (mass @ basis)
    chol = np.linalg.cholesky(0.5 * (gram + gram.T))
    return sla.solve_triangular(chol, basis.T, lower=True).T
