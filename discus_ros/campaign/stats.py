r"""
Statistics of a campaign's table: moments, a distribution-free upper bound, rank correlations.

**Upper bound from order statistics.** Of *n* independent samples of a continuous quantity
*X*, sorted :math:`X_{(1)} \le \dots \le X_{(n)}`, the *k*-th is at least the *p*-quantile
:math:`x_p` exactly when fewer than *k* samples fall below :math:`x_p`; the number below is
binomial, :math:`B \sim \mathrm{Bin}(n, p)`, whatever the distribution of *X*:

.. math:: P\left(X_{(k)} \ge x_p\right) = P(B \le k - 1)
          = \sum_{j=0}^{k-1} \binom{n}{j} p^j (1 - p)^{n-j}.

:func:`bound_rank` returns the smallest *k* with :math:`P(B \le k - 1) \ge c`: then
:math:`X_{(k)}` is an upper bound of the *p*-quantile at confidence *c* (e.g. P99.73/90:
:math:`p = 0.9973`, :math:`c = 0.90`). The largest sample (:math:`k = n`) qualifies when
:math:`1 - p^n \ge c`, that is from :math:`n \ge \ln(1 - c) / \ln p` samples (852 for
P99.73/90, 59 for the classic 95/95 of Wilks); with fewer there is no such bound.

**Sensitivity.** Spearman's rank correlation of each recorded quantity with each sampled
factor: the Pearson correlation of their ranks (ties at their mean rank); it measures a
monotonic dependence, whatever its shape, and is left undefined (NaN) for a constant column.
"""

from dataclasses import dataclass
import math

import numpy as np


def bound_rank(n, probability, confidence):
    """
    Return the smallest rank k (1-based) with P(X_(k) >= x_p) >= c, or None (module docstring).

    Parameters
    ----------
    n : int
        Number of samples.
    probability : float
        *p*, the quantile bounded (0 < p < 1).
    confidence : float
        *c* (0 < c < 1).

    """
    from scipy.stats import binom

    if n < 1:
        return None
    k = np.arange(1, n + 1)
    reached = binom.cdf(k - 1, n, probability) >= confidence
    if not reached.any():
        return None
    return int(k[np.argmax(reached)])


def samples_needed(probability, confidence):
    """Return the fewest samples for which the largest one is such a bound."""
    return int(math.ceil(math.log(1.0 - confidence) / math.log(probability) - 1e-12))


@dataclass(frozen=True)
class Summary:
    """
    Statistics of one recorded quantity.

    Attributes
    ----------
    count : int
        Samples (runs where the quantity exists).
    mean, std, maximum : float
        Sample mean, standard deviation (``ddof=1``; NaN for one sample) and largest value.
    bound : float
        The order-statistics upper bound of the *p*-quantile at confidence *c* (NaN: too few
        samples).
    rank : int or None
        The rank *k* of that sample.

    """

    count: int
    mean: float
    std: float
    maximum: float
    bound: float
    rank: object


def summarise(values, probability=0.9973, confidence=0.90):
    """Return the :class:`Summary` of ``values`` (NaNs left out)."""
    x = np.asarray(values, dtype=float)
    x = np.sort(x[np.isfinite(x)])
    n = len(x)
    if n == 0:
        return Summary(0, math.nan, math.nan, math.nan, math.nan, None)
    k = bound_rank(n, probability, confidence)
    return Summary(n, float(x.mean()), float(x.std(ddof=1)) if n > 1 else math.nan,
                   float(x[-1]), float(x[k - 1]) if k else math.nan, k)


def rank_correlation(x, y):
    """Return Spearman's rank correlation of ``x`` and ``y`` (pairs with a NaN left out)."""
    from scipy.stats import rankdata

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 3:
        return math.nan
    rx, ry = rankdata(x[keep]), rankdata(y[keep])
    rx -= rx.mean()
    ry -= ry.mean()
    norm = math.sqrt(float(rx @ rx) * float(ry @ ry))
    return float(rx @ ry) / norm if norm > 0 else math.nan
