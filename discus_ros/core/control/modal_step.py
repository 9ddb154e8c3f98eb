r"""
The closed loop's exact step in its own modal coordinates: element-wise, as the open loop's.

The closed loop :math:`\dot X = A X + B r` couples the modes its loops see and drive, so its
exact zero-order hold :math:`X^+ = \Phi X + \Gamma r` is a dense product per step. In the
coordinates that diagonalise *A* it is not. :class:`ModalStep` splits the spectrum (a real
Schur form, ordered): the eigenvalues near zero (the free translations, which the attitude
loops leave as double integrators: Jordan blocks that no eigenvector basis spans) form a
small block :math:`T_{11}`, decoupled from the rest by a Sylvester equation; the rest is
diagonalised, :math:`T_{22} = V \Lambda V^{-1}`. With

.. math::

    X = W s, \qquad s = [z_1;\ \mathrm{Re}\,z_2,\ \mathrm{Im}\,z_2 \text{ interleaved}],

(one coordinate of :math:`z_2` per real eigenvalue and per conjugate pair, the pair's other
half being its conjugate) the step is :math:`z_1^+ = \Phi_1 z_1 + g_1` (a product of the
block's few states) and :math:`z_2^+ = e^{\Lambda h} z_2 + g_2` element-wise, with
:math:`g_2 = V^{-1}\ldots\,\mathrm{expm1}(\Lambda h)/\Lambda\ B r`: the same exact
discretisation, reordered. The state *X* is one product :math:`W s`, formed only when it is
read; the outputs come from *s* directly (:func:`modal_recovery`: the response model's
recovery composed with *W* and with the loops' wrench, which is linear in *X*).

The form is used only where it is well conditioned: :meth:`ModalStep.of` returns None (the
caller keeps the dense step) when the split or the eigenvectors are ill conditioned, or when
the form does not reproduce *A* (:math:`A W = W J`, *J* the block and the eigenvalues, and
:math:`W W^{+} = I`, each to :data:`AGREEMENT` relative). :meth:`ModalStep.check` compares
its step with the dense exponential's (the tests do, at several steps).
"""

from dataclasses import replace

import numpy as np

from ..response import RecoveryBlock

__all__ = ['AGREEMENT', 'ModalStep', 'modal_recovery']

#: Eigenvalues below this fraction of the largest (in magnitude) go to the dense block.
NEAR_ZERO = 1.0e-6
#: Largest norm of the Sylvester solution and condition number of the eigenvectors used.
CONDITION_LIMIT = 1.0e6
#: Largest relative residual (max norm) of the form: of A W = W J, W Winv = I, and in check.
AGREEMENT = 1.0e-9


class ModalStep:
    r"""
    The exact zero-order hold of :math:`\dot X = A X + B r` in decoupled coordinates.

    Attributes
    ----------
    W : ndarray (n, m)
        The state from the coordinates: ``X = W @ s``.
    Winv : ndarray (m, n)
        The coordinates from the state: ``s = Winv @ X``.
    n_block : int
        States of the dense block (eigenvalues near zero).
    gain : float
        The largest row sum of abs(W): the state's largest entry is at most ``gain * max|s|``.

    """

    def __init__(self, W, Winv, T11, lam, B_s, k, kp):
        self.W, self.Winv = W, Winv
        self.gain = float(np.abs(W).sum(axis=1).max(initial=0.0))
        self._T11, self._lam, self._B_s = T11, lam, B_s
        self.n_block, self._kp = k, kp
        self._steps = {}

    @classmethod
    def of(cls, A, B):
        """Return the form of ``(A, B)``, or None where it would be ill conditioned."""
        from scipy.linalg import schur, solve_sylvester
        n = A.shape[0]
        if n == 0 or not np.all(np.isfinite(A)):
            return None
        scale = max(np.abs(np.linalg.eigvals(A)).max(), np.finfo(float).tiny)
        cut = NEAR_ZERO * scale
        T, Q, k = schur(A, output='real', sort=lambda re, im: np.hypot(re, im) < cut)
        T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
        # [I Y; 0 I]^-1 T [I Y; 0 I] = blkdiag(T11, T22) for T11 Y - Y T22 = -T12.
        Y = solve_sylvester(T11, -T22, -T12) if k and k < n else np.zeros((k, n - k))
        if not np.all(np.isfinite(Y)) or np.abs(Y).max(initial=0.0) > CONDITION_LIMIT:
            return None
        lam, V = np.linalg.eig(T22)
        if V.size and np.linalg.cond(V) > CONDITION_LIMIT:
            return None
        Vinv = np.linalg.inv(V) if V.size else V
        keep = lam.imag >= 0.0                      # a real eigenvalue, or a pair's upper half
        real = lam.imag[keep] == 0.0
        lam, Vk, Vinv_k = lam[keep], V[:, keep], Vinv[keep]
        # X = P [z1; y2], P = Q [I Y; 0 I]; y2 = V z2 = sum_real V z + sum_pairs 2 Re(V z).
        P = Q.copy()
        P[:, k:] += Q[:, :k] @ Y
        Pinv = Q.T.copy()
        Pinv[:k] -= Y @ Q[:, k:].T
        kp = k + (k % 2)                            # z2 starts on a complex boundary
        m2 = lam.size
        W = np.zeros((n, kp + 2 * m2))
        W[:, :k] = P[:, :k]
        twice = np.where(real, 1.0, 2.0)
        cols = P[:, k:] @ Vk
        W[:, kp::2] = (cols * twice).real
        W[:, kp + 1::2] = -(cols * twice).imag
        rows = Vinv_k @ Pinv[k:]
        Winv = np.zeros((kp + 2 * m2, n))
        Winv[:k] = Pinv[:k]
        Winv[kp::2], Winv[kp + 1::2] = rows.real, rows.imag
        # The input in the coordinates: z1 from B1 = Pinv[:k] B, z2 from Vinv_k Pinv[k:] B.
        B_s = (Pinv[:k] @ B, Vinv_k @ (Pinv[k:] @ B))
        form = cls(W, Winv, T11, lam, B_s, k, kp)
        return form if form._reproduces(A) else None

    def generator(self):
        """Return *J*, the matrix of the coordinates' equations: ``ds/dt = J s + ...``."""
        k, kp, lam = self.n_block, self._kp, self._lam
        J = np.zeros((self.W.shape[1],) * 2)
        J[:k, :k] = self._T11
        c = np.arange(kp, J.shape[0], 2)
        J[c, c] = J[c + 1, c + 1] = lam.real
        J[c, c + 1], J[c + 1, c] = -lam.imag, lam.imag
        return J

    def _reproduces(self, A):
        """Return whether ``A W = W J`` and ``W Winv = I`` to :data:`AGREEMENT` (relative)."""
        W, J = self.W, self.generator()
        if not (np.all(np.isfinite(W)) and np.all(np.isfinite(self.Winv))):
            return False
        scale = np.abs(A).max() * np.abs(W).max() * W.shape[1]
        left = np.abs(A @ W - W @ J).max(initial=0.0) <= AGREEMENT * scale
        # The state's round trip (the imaginary parts of real eigenvalues' coordinates are
        # spare: W's columns for them are zero).
        ident = np.abs(W @ self.Winv - np.eye(W.shape[0])).max(initial=0.0)
        return bool(left and ident <= AGREEMENT)

    def step(self, dt):
        """Return ``(phi1, lam_dt, G)`` of the step ``dt``: block, diagonal, input map."""
        found = self._steps.get(dt)
        if found is None:
            from scipy.linalg import expm
            k, kp, lam = self.n_block, self._kp, self._lam
            B1, B2 = self._B_s
            w = B1.shape[1]
            big = np.zeros((k + w, k + w))
            big[:k, :k] = self._T11 * dt
            big[:k, k:] = B1 * dt
            e = expm(big)
            phi1 = np.ascontiguousarray(e[:k, :k])
            x = lam * dt
            # expm1(x) / lam, as dt * (1 + x/2 + ...) where x is tiny (not the block here).
            with np.errstate(divide='ignore', invalid='ignore'):
                gain = np.where(np.abs(x) > 1e-8, np.expm1(x) / np.where(lam == 0, 1, lam),
                                dt * (1.0 + 0.5 * x))
            g2 = gain[:, None] * B2
            G = np.zeros((kp + 2 * lam.size, w))
            G[:k] = e[:k, k:]
            G[kp::2], G[kp + 1::2] = g2.real, g2.imag
            found = (phi1, np.exp(x), G)
            if len(self._steps) >= 16:
                self._steps.pop(next(iter(self._steps)))
            self._steps[dt] = found
        return found

    def transition(self, dt):
        """Return the transition matrix of the step ``dt`` formed back in state coordinates."""
        phi1, lam_dt, _ = self.step(dt)
        k, kp = self.n_block, self._kp
        inner = self.Winv.copy()
        inner[:k] = phi1 @ self.Winv[:k]
        z = self.Winv[kp:, :]
        zc = (z[0::2] + 1j * z[1::2]) * lam_dt[:, None]
        inner[kp::2], inner[kp + 1::2] = zc.real, zc.imag
        return self.W @ inner

    def check(self, dt, phi, gamma):
        """Return whether the form's step ``dt`` equals the dense ``(phi, gamma)``."""
        phi_s = self.transition(dt)
        gamma_s = self.W @ self.step(dt)[2]

        def off(a, b):
            return np.abs(a - b).max(initial=0.0) / max(np.abs(b).max(initial=0.0), 1e-300)
        return off(phi_s, phi) <= AGREEMENT and off(gamma_s, gamma) <= AGREEMENT

    def advance(self, s, dt, g):
        """Advance the coordinates ``s`` (float, in place) one step under ``g = G @ r``."""
        phi1, lam_dt, _ = self.step(dt)
        k, kp = self.n_block, self._kp
        if k:
            s[:k] = phi1 @ s[:k]
        z = s[kp:].view(np.complex128)
        z *= lam_dt
        s += g


def modal_recovery(recovery, W, n, Ux, G_out):
    r"""
    Return the recovery of the outputs from the modal coordinates *s* (:math:`X = W s`).

    ``recovery`` maps the modal state and the total feed to the outputs; with the loops
    closed the feed holds the loops' wrench :math:`w = U_x X + U_r r`, whose part
    :math:`G_{out} U_x W s` is linear in *s*. The result's blocks all read *s* (its
    ``apply(s, s, feed)``), ``feed`` being the external input's feed plus
    :math:`G_{out} U_r r`; its outputs equal ``recovery.apply(x, v, total feed)``.
    """
    Wx, Wv = W[:n], W[n:2 * n]
    dtype = recovery.dtype
    blocks = []
    for b in recovery.blocks:
        if b.source == 'velocity':
            mat = b.matrix.astype(float) @ Wv
        elif b.source == 'acceleration':
            acc = -(recovery.omega_squared[:, None] * Wx + recovery.damping[:, None] * Wv)
            mat = b.matrix.astype(float) @ acc
        else:                                   # displacement, or coordinates (post kept)
            mat = b.matrix.astype(float) @ Wx
        blocks.append(replace(b, matrix=np.ascontiguousarray(mat, dtype=dtype),
                              source='coordinates' if b.source == 'coordinates'
                              else 'displacement'))
    if Ux.size:
        blocks.append(RecoveryBlock(slice(0, recovery.rows),
                                    np.ascontiguousarray(Ux @ W, dtype=dtype), 'coordinates',
                                    np.ascontiguousarray(G_out, dtype=dtype)))
    return replace(recovery, blocks=tuple(blocks))
