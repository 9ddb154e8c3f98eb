r"""
The structured form of a station's eigenproblem (:class:`Arrowhead`).

Identical appendage modes deflated exactly, the appendage modal coordinates eliminated
onto the module DOF by a Schur complement (shift-invert solves and Sturm counts at the cost
of a factorisation on the module DOF), the standard form of the mass matrix. Used by the
spectrum slicing of ``discus_ros.core.modes.slicing``.
"""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .dense import mass_orthonormalise


class StructuredFailure(Exception):
    """
    The structured path could not solve or certify (the single-shift path takes over).

    Raised for a failed check (Sturm count, residuals) and for any failed factorisation
    or eigen-solution inside the path (a shift on an eigenvalue or a pole, a singular
    Schur complement, ARPACK).
    """


class Arrowhead:
    r"""
    The absolute-coordinate eigenproblem with identical appendage modes deflated exactly.

    In absolute coordinates an appendage mode couples only to its parent's 6 DOF, through
    the mass matrix. Mass-normalised (:math:`\tilde a = \sqrt{\mu}\,a`), its mass is 1, its
    stiffness :math:`\omega^2` and its coupling row :math:`c = L X / \sqrt{\mu}`. The modes
    of one module sharing one frequency exactly (identical appendages, identical modes)
    form a group whose mass and stiffness are :math:`I` and :math:`\omega^2 I`; an
    orthogonal change of its coordinates :math:`\tilde a = U b` (:math:`B = U S V^T`, the
    SVD of the group's coupling rows) keeps them so and leaves at most six coordinates
    coupled to the module (:math:`S V^T`). The others are exact eigenvectors at
    :math:`\omega^2` with no rigid motion (*deflated*); the rest is the *reduced* problem:
    the rigid DOF plus the coupled coordinates, again an arrowhead.

    Its :math:`K - \sigma M` eliminates every modal coordinate exactly (pivots
    :math:`\omega^2 - \sigma`) onto the Schur complement on the rigid DOF,

    .. math:: S(\sigma) = K_{rr} - \sigma M_{rr}
              - \sigma^2 \sum_b c_b c_b^T / (\omega_b^2 - \sigma),

    tree-sparse (the sum adds 6x6 blocks on the diagonal). So a solve costs two sparse
    products and one small sparse solve, and by Sylvester's law the number of reduced
    eigenvalues below :math:`\sigma` is the number of negative pivots of :math:`S` plus the
    number of coupled coordinates with :math:`\omega_b^2 < \sigma`.
    """

    #: Singular values of a group below this fraction of its largest are taken as zero.
    RANK_RTOL = 1.0e-12

    def __init__(self, system):
        st = system.station
        self.system = system
        self.n_rigid = system.n_rigid
        apps = st.appendages
        if apps:
            dof = np.concatenate([np.arange(system.components[system.n_modules + j].dofs.start,
                                            system.components[system.n_modules + j].dofs.stop)
                                  for j in range(len(apps))])
            parent = np.concatenate([np.full(a.mode_count, system.appendage_parent[j])
                                     for j, a in enumerate(apps)])
            omega = np.concatenate([a.omega_rad_s for a in apps])
            mu = np.concatenate([a.modal_masses for a in apps])
            rows = np.concatenate([(a.participation @ system.mount_transform[j])
                                   / np.sqrt(a.modal_masses)[:, None]
                                   for j, a in enumerate(apps)])
        else:
            dof = parent = np.zeros(0, dtype=int)
            omega = mu = np.zeros(0)
            rows = np.zeros((0, 6))
        # Groups: the modes of one module with exactly the same frequency.
        order = np.lexsort((omega, parent))
        key_change = np.flatnonzero((np.diff(parent[order]) != 0) | (np.diff(omega[order]) != 0))
        starts = np.concatenate([[0], key_change + 1]) if len(order) else np.zeros(0, int)
        stops = np.concatenate([starts[1:], [len(order)]]) if len(order) else starts
        # Reduced coordinates: (full modal DOF rows, weights) per column of Q, coupling rows.
        q_rows, q_cols, q_vals = [], [], []
        d_rows, d_cols, d_vals, d_lam = [], [], [], []
        red_c, red_w2, red_mod = [], [], []
        single = order[starts[stops - starts == 1]]
        nred = len(single)
        q_rows.append(dof[single])
        q_cols.append(np.arange(nred))
        q_vals.append(1.0 / np.sqrt(mu[single]))
        red_c.append(rows[single])
        red_w2.append(omega[single] ** 2)
        red_mod.append(parent[single])
        nd = 0
        for s0, s1 in zip(starts, stops):
            if s1 - s0 == 1:
                continue
            idx = order[s0:s1]
            u, sv, vt = np.linalg.svd(rows[idx], full_matrices=True)
            r = int(np.count_nonzero(sv > self.RANK_RTOL * sv[0])) if sv[0] > 0 else 0
            scale = 1.0 / np.sqrt(mu[idx])[:, None]
            m = len(idx)
            q_rows.append(np.repeat(dof[idx], r))
            q_cols.append(np.tile(nred + np.arange(r), m))
            q_vals.append((u[:, :r] * scale).ravel())
            red_c.append(sv[:r, None] * vt[:r])
            red_w2.append(np.full(r, omega[idx[0]] ** 2))
            red_mod.append(np.full(r, parent[idx[0]]))
            nred += r
            if m > r:
                d_rows.append(np.repeat(dof[idx], m - r))
                d_cols.append(np.tile(nd + np.arange(m - r), m))
                d_vals.append((u[:, r:] * scale).ravel())
                d_lam.append(np.full(m - r, omega[idx[0]] ** 2))
                nd += m - r
        n = system.dof
        cat = (lambda parts, dt=float: np.concatenate(parts).astype(dt) if parts else
               np.zeros(0, dt))
        #: Full absolute coordinates of the reduced modal coordinates (n x n_modal_reduced).
        self.q = sp.csr_matrix((cat(q_vals), (cat(q_rows, int), cat(q_cols, int))),
                               shape=(n, nred))
        self.deflated_lam = cat(d_lam)
        self.deflated = sp.csc_matrix((cat(d_vals), (cat(d_rows, int), cat(d_cols, int))),
                                      shape=(n, nd))
        order_d = np.argsort(self.deflated_lam, kind='stable')
        self.deflated_lam = self.deflated_lam[order_d]
        self.deflated = self.deflated[:, order_d]
        self._build(system, cat(red_w2), cat(red_mod, int),
                    np.vstack(red_c) if red_c else np.zeros((0, 6)))

    def _build(self, system, w2, module, coupling):
        """Set up the modal coordinates (w2, module, coupling rows) and what uses them."""
        nr = self.n_rigid
        nred = len(w2)
        self.w2 = w2
        self.module = module
        self.coupling = coupling
        self.n_modal = nred
        self.dof = nr + nred
        # Coupling C (modal x rigid), 6 entries a row on the module's DOF.
        cols = 6 * self.module[:, None] + np.arange(6)
        self.c = sp.csr_matrix((coupling.ravel(), cols.ravel(),
                                np.arange(0, 6 * nred + 1, 6)), shape=(nred, nr))
        self.outer = (coupling[:, :, None] * coupling[:, None, :]).reshape(nred, 36)
        self.aggregate = sp.csr_matrix((np.ones(nred), (self.module, np.arange(nred))),
                                       shape=(system.n_modules, nred))
        self.poles = np.unique(self.w2)
        k_rr = system.stiffness_absolute[:nr, :nr].tocoo()
        m_rr = system.mass_absolute[:nr, :nr].tocoo()
        self.k = sp.bmat([[k_rr, None], [None, sp.diags(self.w2)]], format='csr')
        self.m = sp.bmat([[m_rr, self.c.T], [self.c, sp.identity(nred)]], format='csr')
        # The pattern of S: K_rr, M_rr and a full 6x6 block per module, sorted CSC.
        nb = system.n_modules
        br = (6 * np.arange(nb)[:, None, None] + np.arange(6)[:, None] + 0 * np.arange(6))
        bc = (6 * np.arange(nb)[:, None, None] + 0 * np.arange(6)[:, None] + np.arange(6))
        keys = np.unique(np.concatenate([k_rr.col * nr + k_rr.row, m_rr.col * nr + m_rr.row,
                                         (bc * nr + br).ravel()]))
        self._indices = (keys % nr).astype(np.int32)
        self._indptr = np.searchsorted(keys // nr, np.arange(nr + 1)).astype(np.int32)
        self._kval = np.zeros(len(keys))
        np.add.at(self._kval, np.searchsorted(keys, k_rr.col * nr + k_rr.row), k_rr.data)
        self._mval = np.zeros(len(keys))
        np.add.at(self._mval, np.searchsorted(keys, m_rr.col * nr + m_rr.row), m_rr.data)
        self._bpos = np.searchsorted(keys, (bc * nr + br).ravel())
        # The zero-frequency modes (reduced coordinates: rigid part only), M-orthonormal.
        null = system.to_absolute(system.zero_mode_basis())[:nr]
        null = np.vstack([null, np.zeros((nred, null.shape[1]))])
        self.null = mass_orthonormalise(null, self.m)
        self.n0 = self.null.shape[1]
        # M = R R^T with R = [[L, C^T], [0, I]], L L^T = M_rr - C^T C (the residual mass of
        # each module, 6x6 blocks): Lanczos runs on the standard form y = R^T x.
        residual = (np.asarray(m_rr.tocsr()[br.ravel(), bc.ravel()]).reshape(nb, 6, 6)
                    - (self.aggregate @ self.outer).reshape(nb, 6, 6))
        try:
            chol = np.linalg.cholesky(0.5 * (residual + residual.transpose(0, 2, 1)))
        except np.linalg.LinAlgError:
            raise StructuredFailure('residual mass') from None
        self._chol = chol
        self._chol_t = np.ascontiguousarray(chol.transpose(0, 2, 1))
        self._ct = self.c.T.tocsr()
        self.null_y = self.to_standard(self.null)

    def schur(self, sigma):
        """Return the Schur complement S(sigma) on the rigid DOF (sparse CSC)."""
        w = sigma * sigma / (self.w2 - sigma)
        blocks = self.aggregate @ (self.outer * w[:, None])
        data = self._kval - sigma * self._mval
        data[self._bpos] -= blocks.ravel()
        nr = self.n_rigid
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(nr, nr))

    def count(self, lam):
        """
        Return the number of reduced eigenvalues below ``lam`` (not at a pole).

        Raises :class:`StructuredFailure` where no count can be had (a shift that is not
        finite, a Schur complement whose inertia LAPACK cannot compute).
        """
        if not np.isfinite(lam):
            raise StructuredFailure(f'Sturm count at a shift of {lam}')
        below = int(np.count_nonzero(self.w2 < lam))
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            s = self.schur(lam)
        try:
            lu = spla.splu(s, permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0.0,
                           options={'SymmetricMode': True})
            if np.array_equal(lu.perm_r, lu.perm_c):
                return below + int(np.count_nonzero(lu.U.diagonal() < 0.0))
        except RuntimeError:
            pass
        # Pivoted off the diagonal (or singular): the inertia of the dense matrix.
        try:
            return below + int(np.count_nonzero(np.linalg.eigvalsh(s.toarray()) < 0.0))
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise StructuredFailure(f'Sturm count: {exc}') from None

    def to_standard(self, x):
        """Return y = R^T x (x: reduced coordinates, (dof,) or (dof, k))."""
        nr, nb = self.n_rigid, self.system.n_modules
        xr = x[:nr].reshape((nb, 6) + x.shape[1:])
        yr = np.einsum('mji,mj...->mi...', self._chol, xr).reshape((nr,) + x.shape[1:])
        return np.concatenate([yr, self.c @ x[:nr] + x[nr:]])

    def from_standard(self, y):
        """Return x = R^-T y (the inverse of :meth:`to_standard`)."""
        nr, nb = self.n_rigid, self.system.n_modules
        yr = y[:nr].reshape((nb, 6) + y.shape[1:])
        rhs = yr if yr.ndim == 3 else yr[..., None]
        xr = np.linalg.solve(self._chol_t, rhs).reshape((nr,) + y.shape[1:])
        return np.concatenate([xr, y[nr:] - self.c @ xr])

    def operator(self, sigma):
        r"""
        Return the standard-form shift-invert operator :math:`P R^T (K - \sigma M)^{-1} R P`.

        *P* projects out the zero-frequency modes; its eigenvalues are
        :math:`1 / (\lambda - \sigma)` over the elastic modes. A shift that cannot be
        factorised (not finite, on a pole, or S singular: on an eigenvalue) raises
        :class:`StructuredFailure`.
        """
        nr, nb = self.n_rigid, self.system.n_modules
        d = self.w2 - sigma
        if not np.isfinite(sigma) or np.any(d == 0.0):
            raise StructuredFailure(f'sparse factorisation at a shift of {sigma} '
                                    '(not finite or on a pole)')
        try:
            lu = spla.splu(self.schur(sigma), permc_spec='MMD_AT_PLUS_A')
        except RuntimeError as exc:
            raise StructuredFailure(f'sparse factorisation failed: {exc}') from None
        c, ct, chol, chol_t = self.c, self._ct, self._chol, self._chol_t
        null, null_t = self.null_y, np.ascontiguousarray(self.null_y.T)
        gain = 1.0 + sigma / d

        def apply(y):
            # P commutes with the operator (the zero modes are its eigenvectors): once.
            y = np.asarray(y, dtype=float)
            shape = y.shape
            y = y.reshape(self.dof, -1)
            k = y.shape[1]
            yr, ya = y[:nr], y[nr:]
            # b = R y, then (K - sigma M) x = b by the Schur complement: with b_a = y_a,
            # x_a = (y_a + sigma C x_r) / d and S x_r = b_r + sigma C^T y_a / d.
            za = ya / d[:, None]
            rhs = (np.einsum('mij,mjk->mik', chol, yr.reshape(nb, 6, k)).reshape(nr, k)
                   + ct @ (ya + sigma * za))
            xr = lu.solve(rhs)
            cx = c @ xr
            # R^T x = [L^T x_r, C x_r + x_a]
            out = np.empty_like(y)
            out[:nr] = np.einsum('mij,mjk->mik', chol_t, xr.reshape(nb, 6, k)).reshape(nr, k)
            out[nr:] = cx * gain[:, None] + za
            out -= null @ (null_t @ out)
            return out.reshape(shape)

        return spla.LinearOperator((self.dof, self.dof), matvec=apply, dtype=float)

    def to_absolute(self, y):
        """Map reduced coordinates (dof, k) to the system's absolute coordinates (n, k)."""
        nr = self.n_rigid
        y = np.ascontiguousarray(y)        # ARPACK's vectors are Fortran-ordered
        out = np.asarray(self.q @ y[nr:])
        out[:nr] += y[:nr]
        return out

    def shapes(self, y, lam):
        """Return (absolute shapes, eigenvalues) of reduced eigenpairs (here: unchanged)."""
        return self.to_absolute(y), lam


#: Modal coordinates with omega^2 above this multiple of the top of the wanted range are
#: *far*: :func:`compress` replaces those of each module by a few.
FAR_FACTOR = 9.0
#: Interpolation points of the far coordinates' response over the wanted range.
FAR_NODES = 10
#: Directions of a module's far response below this fraction of the largest are dropped.
FAR_RTOL = 1.0e-12


def compress(arrow, hi, factor=FAR_FACTOR, nodes=FAR_NODES):
    r"""
    Return a :class:`Compressed` arrowhead for eigenvalues up to ``hi``, or None (no gain).

    In an eigenvector at :math:`\lambda` a modal coordinate answers its module's motion
    exactly: :math:`x_b = \lambda\, c_b^T x_r / (\omega_b^2 - \lambda)`. For the *far*
    coordinates of one module (:math:`\omega_b^2 > ` ``factor`` ``hi``) and every
    :math:`\lambda \le` ``hi`` that response lies, to a relative
    :math:`(4(\mathrm{factor} - 1))^{-\mathrm{nodes}}` or better, in the span of
    :math:`C_f` and :math:`(W_f^2 - s_i)^{-1} C_f` at ``nodes`` Chebyshev points
    :math:`s_i` of :math:`[0, \mathrm{hi}]` (six columns each; the error of the rational
    interpolant is :math:`\prod_i |\lambda - s_i| / |\omega^2 - s_i|`). An orthonormal
    basis *U* of that span (its numerical rank), rotated to diagonalise :math:`U^T W_f^2 U`,
    replaces them: a Rayleigh-Ritz projection, so the result is again an arrowhead (mass
    *I*, stiffness the Ritz values, all above ``factor`` ``hi``, coupling rows
    :math:`(UE)^T C_f`), its eigenvalues upper bounds of the exact ones and, the subspace
    holding the eigenvectors to the interpolation error, equal to them to its square.
    """
    far = arrow.w2 > factor * hi
    if not far.any():
        return None
    order = np.argsort(arrow.module, kind='stable')
    bounds = np.searchsorted(arrow.module[order], np.arange(arrow.system.n_modules + 1))
    s = 0.5 * hi * (1.0 - np.cos((2 * np.arange(nodes) + 1) * np.pi / (2 * nodes)))
    kept, blocks = [], []
    cap = 6 * (nodes + 1)
    for j in range(arrow.system.n_modules):
        idx = order[bounds[j]:bounds[j + 1]]
        f = idx[far[idx]]
        if len(f) <= cap:
            kept.append(idx)
            continue
        kept.append(idx[~far[idx]])
        cf = arrow.coupling[f]
        w = arrow.w2[f]
        cand = np.hstack([cf] + [cf / (w - si)[:, None] for si in s])
        cand /= np.maximum(np.linalg.norm(cand, axis=0), np.finfo(float).tiny)
        # (The SVD of R from a QR: the same basis, a fraction of the work of a tall SVD.)
        qf, rf = np.linalg.qr(cand)
        ur, sv, _ = np.linalg.svd(rf)
        u = qf @ ur[:, :int(np.count_nonzero(sv > FAR_RTOL * sv[0]))]
        nu2, e = np.linalg.eigh(u.T @ (w[:, None] * u))
        blocks.append((j, f, u @ e, nu2))
    n_new = sum(len(i) for i in kept) + sum(len(b[3]) for b in blocks)
    if n_new > 0.8 * arrow.n_modal:
        return None
    return Compressed(arrow, np.concatenate(kept), blocks)


class Compressed(Arrowhead):
    """
    An :class:`Arrowhead` whose far modal coordinates are replaced (see :func:`compress`).

    Its eigenpairs map back to the exact arrowhead by the exact response of the far
    coordinates (:meth:`shapes`), with the eigenvalue as the Rayleigh quotient there.
    """

    def __init__(self, exact, kept, blocks):
        self.exact = exact
        self.system = exact.system
        self.n_rigid = exact.n_rigid
        self.deflated_lam = exact.deflated_lam
        self.deflated = exact.deflated
        self.kept = kept
        self.far = (np.concatenate([b[1] for b in blocks]) if blocks
                    else np.zeros(0, dtype=int))
        nr = self.n_rigid
        self._m_rr = exact.system.mass_absolute[:nr, :nr].tocsr()
        self._k_rr = exact.system.stiffness_absolute[:nr, :nr].tocsr()
        # The exact coordinates in the order (kept, far): contiguous blocks, no scatter; the
        # far ones module by module (coupling rows, omega^2, the module's DOF).
        self._c_kept, self._w2_kept = exact.c[kept], exact.w2[kept]
        self._far_blocks = [(exact.coupling[b[1]], exact.w2[b[1]], 6 * b[0]) for b in blocks]
        self._q = exact.q[:, np.concatenate([kept, self.far])].tocsr()
        w2 = np.concatenate([exact.w2[kept]] + [b[3] for b in blocks])
        module = np.concatenate([exact.module[kept]]
                                + [np.full(len(b[3]), b[0]) for b in blocks])
        coupling = np.vstack([exact.coupling[kept]]
                             + [b[2].T @ exact.coupling[b[1]] for b in blocks])
        self._build(self.system, w2, module, coupling)

    def to_absolute(self, y):
        """Not defined: the far coordinates need the eigenvalue (use :meth:`shapes`)."""
        raise NotImplementedError('Compressed.shapes maps eigenpairs back')

    def shapes(self, y, lam):
        """
        Return (absolute shapes, eigenvalues) of reduced eigenpairs ``y`` (dof, k), ``lam``.

        The far coordinates are their exact response to the rigid part at ``lam``; each
        shape is mass-normalised in the exact problem and its eigenvalue is its Rayleigh
        quotient there.
        """
        nr, nk = self.n_rigid, len(self.kept)
        y = np.ascontiguousarray(y)
        lam = np.asarray(lam, dtype=float)
        xr, xk = y[:nr], y[nr:nr + nk]
        modal = np.empty((nk + len(self.far), y.shape[1]))
        modal[:nk] = xk
        # x^T M x = x_r^T M_rr x_r + 2 x_a^T C x_r + x_a^T x_a, x^T K x likewise; the far
        # part module by module (blocks that stay in cache).
        ck = np.asarray(self._c_kept @ xr)
        mass = (np.einsum('ij,ij->j', xr, self._m_rr @ xr)
                + np.einsum('ij,ij->j', xk, 2.0 * ck + xk))
        stiff = (np.einsum('ij,ij->j', xr, self._k_rr @ xr)
                 + np.einsum('ij,ij->j', xk, self._w2_kept[:, None] * xk))
        row = nk
        for coupling, w2, dof in self._far_blocks:
            cf = coupling @ xr[dof:dof + 6]
            xf = modal[row:row + len(w2)]
            np.divide(lam, w2[:, None] - lam, out=xf)
            xf *= cf
            mass += np.einsum('ij,ij->j', xf, 2.0 * cf + xf)
            stiff += np.einsum('ij,ij->j', xf, w2[:, None] * xf)
            row += len(w2)
        scale = 1.0 / np.sqrt(mass)
        out = np.asarray(self._q @ modal)
        out[:nr] += xr
        out *= scale
        return out, stiff / mass
