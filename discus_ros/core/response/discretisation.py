r"""
Exact zero-order-hold discretisation of uncoupled second-order modes.

Every modal coordinate of a station obeys

.. math:: \ddot y + d\,\dot y + \omega^2 y = u ,

and over a step *h* with the input *u* held constant (zero-order hold) it
advances exactly by

.. math::

    \begin{bmatrix} y \\ \dot y \end{bmatrix}_{t+h} = e^{A h}
    \begin{bmatrix} y \\ \dot y \end{bmatrix}_t + \int_0^h e^{A s}\,ds\, b\, u,
    \qquad A = \begin{bmatrix} 0 & 1 \\ -\omega^2 & -d \end{bmatrix},
    \; b = \begin{bmatrix} 0 \\ 1 \end{bmatrix}.

The 2 x 2 exponential and its integral are evaluated for all modes at once
(:func:`zoh_discretise`) by a balanced Taylor series with scaling and squaring,
exact to rounding in every regime (undamped, under-, critically and
over-damped, rigid-body double integrators, damped mechanisms) and for any
step. :func:`step_table` composes exact steps into the coefficients of
*h, 2h, ..., Lh* (batch runs); :class:`StepCache` keeps the coefficients of
the step sizes in use, so a constant step costs a few element-wise vector
operations.
"""

import numpy as np

# Taylor degree and the norm of the scaled step matrix: remainder < 0.5**17 / 17! ~ 2e-20.
_TAYLOR_DEGREE = 16
_SCALED_NORM = 0.5
#: Number of step sizes whose discretisation a :class:`StepCache` keeps.
CACHE_SIZE = 16


def zoh_discretise(omega, damping, dt):
    r"""
    Return the exact zero-order-hold discretisation of uncoupled 2nd-order modes.

    For :math:`\ddot y + d\,\dot y + \omega^2 y = u` with *u* constant over a
    step *dt*, returns ``(a11, a12, a21, a22, g1, g2)`` such that

    .. math::

        y^+ = a_{11} y + a_{12} \dot y + g_1 u, \qquad
        \dot y^+ = a_{21} y + a_{22} \dot y + g_2 u .

    Parameters
    ----------
    omega : array_like
        Natural circular frequencies (rad/s), >= 0 (0: a free integrator).
    damping : array_like
        Damping coefficients *d* (1/s), >= 0 (:math:`2\zeta\omega` for a mode).
    dt : float or array_like
        Step sizes (s), > 0; broadcast against ``omega``.

    Returns
    -------
    tuple of ndarray
        The six coefficient arrays, of the broadcast shape.

    Notes
    -----
    The state is balanced (:math:`x = \omega y`) so that the step matrix is
    :math:`\begin{bmatrix}0&\omega\\-\omega&-d\end{bmatrix}`; with
    :math:`\psi(X) = \sum_j X^j/(j+1)!`, :math:`e^X = I + X\psi(X)` and the
    input integral is :math:`h\,\psi(X)\,b`. The step is divided by
    :math:`2^s` until the norm is below 1/2, the series summed by Horner's
    rule, and the result squared back *s* times
    (:math:`\Gamma_{2h} = \Gamma_h + e^{Ah}\Gamma_h`). A rigid mode (nilpotent
    *A*) needs no squaring and gives :math:`h^2/2` and *h* exactly.

    """
    w = np.asarray(omega, dtype=float)
    d = np.asarray(damping, dtype=float)
    h = np.asarray(dt, dtype=float)
    w, d, h = np.broadcast_arrays(w, d, h)
    c = np.where(w > 0.0, w, 1.0)
    ww = w * w / c
    norm = (np.maximum(c, ww + d)) * h
    with np.errstate(divide='ignore'):
        s = np.ceil(np.log2(np.maximum(norm, 1e-300) / _SCALED_NORM))
    s = np.clip(s, 0, None).astype(int)
    tau = h / np.exp2(s)
    x12 = c * tau
    x21 = -ww * tau
    x22 = -d * tau
    # Horner: psi = I + X psi / j for j = degree+1 .. 2.
    p11 = np.ones_like(tau)
    p12 = np.zeros_like(tau)
    p21 = np.zeros_like(tau)
    p22 = np.ones_like(tau)
    for j in range(_TAYLOR_DEGREE + 1, 1, -1):
        inv = 1.0 / j
        n11 = 1.0 + x12 * p21 * inv
        n12 = x12 * p22 * inv
        n21 = (x21 * p11 + x22 * p21) * inv
        n22 = 1.0 + (x21 * p12 + x22 * p22) * inv
        p11, p12, p21, p22 = n11, n12, n21, n22
    a11 = 1.0 + x12 * p21
    a12 = x12 * p22
    a21 = x21 * p11 + x22 * p21
    a22 = 1.0 + x21 * p12 + x22 * p22
    g1 = tau * p12
    g2 = tau * p22
    smax = int(s.max()) if s.size else 0
    for i in range(smax):
        m = s > i
        n_g1 = g1 + a11 * g1 + a12 * g2
        n_g2 = g2 + a21 * g1 + a22 * g2
        n11 = a11 * a11 + a12 * a21
        n12 = a11 * a12 + a12 * a22
        n21 = a21 * a11 + a22 * a21
        n22 = a21 * a12 + a22 * a22
        if m.all():
            a11, a12, a21, a22, g1, g2 = n11, n12, n21, n22, n_g1, n_g2
        else:
            a11, a12, a21, a22 = (np.where(m, n11, a11), np.where(m, n12, a12),
                                  np.where(m, n21, a21), np.where(m, n22, a22))
            g1, g2 = np.where(m, n_g1, g1), np.where(m, n_g2, g2)
    # Undo the balancing x = c y.
    return a11, a12 / c, a21 * c, a22, g1 / c, g2


def step_table(omega, damping, h, length):
    r"""
    Return the discretisation coefficients for the steps h, 2 h, ..., length h.

    Arrays (length, N) like :func:`zoh_discretise`'s, built by composing exact
    steps (:math:`\Phi_{a+b} = \Phi_b\Phi_a`, :math:`\Gamma_{a+b} = \Phi_b\Gamma_a +
    \Gamma_b`), doubling the filled part each time: row *j* advances a state
    by :math:`(j + 1) h` under an input held over the whole interval, so a run
    of constant input is recovered at *length* sample times with no loop over
    the samples.

    Parameters
    ----------
    omega, damping : ndarray (N,)
        As for :func:`zoh_discretise`.
    h : float
        Step (s), > 0.
    length : int
        Number of rows, >= 1.

    Returns
    -------
    tuple of six ndarray (length, N)

    """
    first = zoh_discretise(omega, damping, h)
    table = [np.empty((length, len(omega))) for _ in range(6)]
    for t, c in zip(table, first):
        t[0] = c
    a11, a12, a21, a22, g1, g2 = table
    filled = 1
    while filled < length:
        k = min(filled, length - filled)
        a = filled - 1                       # row of the step filled * h
        b = slice(0, k)                      # rows of the steps h .. k h
        r = slice(filled, filled + k)
        p11, p12, p21, p22, q1, q2 = a11[a], a12[a], a21[a], a22[a], g1[a], g2[a]
        g1[r] = a11[b] * q1 + a12[b] * q2 + g1[b]
        g2[r] = a21[b] * q1 + a22[b] * q2 + g2[b]
        n11 = a11[b] * p11 + a12[b] * p21
        n12 = a11[b] * p12 + a12[b] * p22
        n21 = a21[b] * p11 + a22[b] * p21
        a22[r] = a21[b] * p12 + a22[b] * p22
        a11[r], a12[r], a21[r] = n11, n12, n21
        filled += k
    return a11, a12, a21, a22, g1, g2


class StepCache:
    """
    The discretisations of the step sizes in use, for modes (omega, damping).

    Parameters
    ----------
    omega, damping : ndarray (N,)
        As for :func:`zoh_discretise`.
    size : int
        Step sizes kept (the oldest is dropped first).

    """

    def __init__(self, omega, damping, size=CACHE_SIZE):
        self.omega = omega
        self.damping = damping
        self.size = int(size)
        self._steps = {}

    def __call__(self, h):
        """
        Return the step map of step ``h`` as (c_y, c_v, c_u), each (2, N).

        The new state is ``c_y * y + c_v * y' + c_u * u`` row-wise:
        ``c_y = [a11; a21]``, ``c_v = [a12; a22]``, ``c_u = [g1; g2]``.
        """
        disc = self._steps.get(h)
        if disc is None:
            if len(self._steps) >= self.size:
                self._steps.pop(next(iter(self._steps)))
            a11, a12, a21, a22, g1, g2 = zoh_discretise(self.omega, self.damping, h)
            disc = (np.stack([a11, a21]), np.stack([a12, a22]), np.stack([g1, g2]))
            self._steps[h] = disc
        return disc
