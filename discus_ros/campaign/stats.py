r"""
Statistics of a campaign: moments, upper bounds, rank correlations and tracked modes.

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

**Normal tolerance bound.** Beside it, for small samples, the one-sided normal tolerance
bound :math:`\bar x + k\,s` (sample mean and standard deviation, ``ddof=1``): if *X* is
normal, it is at least :math:`x_p` with confidence *c* for

.. math:: k = t'_{c}\!\left(n - 1,\; z_p \sqrt{n}\right) / \sqrt{n},

:math:`t'_c(\nu, \delta)` the *c*-quantile of the noncentral *t* distribution of
:math:`\nu` degrees of freedom and noncentrality :math:`\delta` (``scipy.stats.nct``),
:math:`z_p` the standard normal *p*-quantile (Natrella, *Experimental Statistics*, NBS
Handbook 91, Table A-7; ISO 16269-6). It exists from two samples on, but holds only as far as
*X* is normal (a peak load often is not): the order-statistics bound assumes nothing.

**Mode tracking.** The columns ``mode_<k>_hz`` follow the nominal model's modes, not the
sorted frequencies (dispersing one of two identical wings would swap their modes between
the sorted columns). The nominal model (the campaign's model as read) is solved once per
process (:func:`nominal_modes`); in every run, the modified modal assurance criterion of
each nominal mode :math:`v_i` with each of the run's modes :math:`x_j`,

.. math:: \mathrm{MAC}_{ij} = \frac{(v_i^T M_0 x_j)^2}{(v_i^T M_0 v_i)(x_j^T M_0 x_j)},

weighted by the nominal mass matrix :math:`M_0` on the model's generalised coordinates (the
modules' relative DOF and the appendages' cantilever coordinates: the same coordinates in
every run, since a dispersion scales values, not the structure), is the squared cosine of
the kinetic-energy angle between them. The run's modes are assigned to the nominal ones one
to one, maximising the total MAC (``scipy.optimize.linear_sum_assignment`` on
:math:`1 - \mathrm{MAC}`). An assignment whose MAC is below :data:`MAC_THRESHOLD` (0.5) is
not trusted: the run's ``mode_<k>_hz`` is left empty and its ``mode_<k>_mac`` says how low it
was (the report counts and names such runs). Above 0.5 a run's mode can match one nominal mode
only (the MACs of a vector with an :math:`M_0`-orthonormal set sum to at most 1).

Repeated frequencies. Modes whose frequencies lie within :data:`CLUSTER_GAP` (0.1 %) of
their neighbour form a cluster: a solver picks any basis of such a (near-)degenerate space
(the in-phase and out-of-phase motions of two identical wings), while a dispersion splits it
along the components it disperses. In the nominal solution and in each run's, a cluster's
basis is rotated (within the space, keeping it mass-orthonormal) to concentrate each vector's
strain energy on as few components as possible (the Pipek-Mezey criterion
:math:`\sum_i \sum_c E_c(v_i)^2`, :math:`E_c` the strain energy in component *c*, by Jacobi
rotations), ordered by the component holding most of it (one wing's mode, then the other's),
its frequencies the Rayleigh quotients; the assignment then runs over every mode at once,
so a cluster is assigned as a block. Modes split by more than the gap keep their nominal
shapes (the coupled motions): a dispersion that detunes them by more than their split
localises them on the components, and their MAC with the coupled shapes falls towards 0.5,
flagged as above. A nominal mode whose partner has moved beyond the run's recorded modes
is flagged the same way (record a few more frequencies than the modes of interest).

**Sensitivity.** Spearman's rank correlation of each recorded quantity with each sampled
factor: the Pearson correlation of their ranks (ties at their mean rank); it measures a
monotonic dependence, whatever its shape, and is left undefined (NaN) for a constant column.
"""

from dataclasses import dataclass
import math

import numpy as np

#: Lowest MAC of a trusted assignment of a run's mode to a nominal mode (module docstring).
MAC_THRESHOLD = 0.5
#: Largest relative gap between neighbouring frequencies of one cluster (repeated modes).
CLUSTER_GAP = 1e-3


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
    """Return the fewest samples n for which the largest one is such a bound: 1 - p^n >= c."""
    n = max(1, int(math.ceil(math.log(1.0 - confidence) / math.log(probability))))
    # The logarithms round: step to the exact smallest n (a few steps at most).
    while n > 1 and 1.0 - probability ** (n - 1) >= confidence:
        n -= 1
    while 1.0 - probability ** n < confidence:
        n += 1
    return n


def normal_k_factor(n, probability, confidence):
    r"""
    Return the one-sided normal tolerance factor k of n samples, or None below 2 samples.

    :math:`k = t'_c(n - 1, z_p \sqrt{n}) / \sqrt{n}` (module docstring): :math:`\bar x + k s`
    bounds the *p*-quantile of a normal variable with confidence *c*.
    """
    from scipy.stats import nct, norm

    if n < 2:
        return None
    root = math.sqrt(n)
    return float(nct.ppf(confidence, n - 1, norm.ppf(probability) * root) / root)


@dataclass(frozen=True)
class Summary:
    r"""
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
    normal_bound : float
        The normal tolerance bound :math:`\bar x + k s` (NaN below 2 samples).
    k_factor : float or None
        Its *k*.

    """

    count: int
    mean: float
    std: float
    maximum: float
    bound: float
    rank: object
    normal_bound: float = math.nan
    k_factor: object = None


def summarise(values, probability=0.9973, confidence=0.90):
    """Return the :class:`Summary` of ``values`` (NaNs left out)."""
    x = np.asarray(values, dtype=float)
    x = np.sort(x[np.isfinite(x)])
    n = len(x)
    if n == 0:
        return Summary(0, math.nan, math.nan, math.nan, math.nan, None)
    k = bound_rank(n, probability, confidence)
    std = float(x.std(ddof=1)) if n > 1 else math.nan
    factor = normal_k_factor(n, probability, confidence)
    mean = float(x.mean())
    return Summary(n, mean, std, float(x[-1]), float(x[k - 1]) if k else math.nan, k,
                   mean + factor * std if factor is not None else math.nan, factor)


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


# --------------------------------------------------------------------------- mode tracking

@dataclass(frozen=True)
class NominalModes:
    """
    The nominal modes runs are tracked against (module docstring, "Mode tracking").

    Attributes
    ----------
    frequencies_hz : ndarray (N,)
        Their frequencies (a rotated cluster's: the Rayleigh quotients of its vectors).
    shapes : ndarray (n, N)
        :math:`M_0`-orthonormal shapes on the generalised coordinates.
    weighted : ndarray (n, N)
        :math:`M_0` times the shapes.
    descriptions : tuple of str
        Their names (the energy naming of ``discus modes``).
    clusters : tuple of tuple of int
        The 0-based modes of each cluster of more than one mode.
    mass : sparse matrix (n, n)
        :math:`M_0`.

    """

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    weighted: np.ndarray
    descriptions: tuple
    clusters: tuple
    mass: object = None

    def describe(self):
        """Return the modes as ``campaign.json`` lists them."""
        cluster_of = {i: c for c in self.clusters for i in c}
        return [{'mode': i + 1, 'frequency_hz': float(f), 'description': d,
                 'cluster': [j + 1 for j in cluster_of[i]] if i in cluster_of else None}
                for i, (f, d) in enumerate(zip(self.frequencies_hz, self.descriptions))]


_NOMINAL = {}


def nominal_modes(campaign):
    """Return the :class:`NominalModes` of a campaign (solved once per process)."""
    key = (campaign.fingerprint, campaign.record.frequencies)
    if key not in _NOMINAL:
        from ..core.modes import solve_modes
        result = solve_modes(campaign.station, count=campaign.record.frequencies)
        _NOMINAL.clear()
        _NOMINAL[key] = reference_modes(result.system, result.frequencies_hz, result.shapes)
    return _NOMINAL[key]


def clusters_of(frequencies_hz, gap=CLUSTER_GAP):
    """Return the runs (0-based index tuples) of neighbouring frequencies within ``gap``."""
    out, run = [], [0] if len(frequencies_hz) else []
    for i in range(1, len(frequencies_hz)):
        lo, hi = frequencies_hz[i - 1], frequencies_hz[i]
        if hi - lo <= gap * max(abs(lo), abs(hi)):
            run.append(i)
        else:
            out.append(tuple(run))
            run = [i]
    if run:
        out.append(tuple(run))
    return tuple(c for c in out if len(c) > 1)


def reference_modes(system, frequencies_hz, shapes, gap=CLUSTER_GAP):
    """Return the :class:`NominalModes` of solved modes (clusters localised)."""
    from ..core.modes import describe_modes

    freqs, shapes, clusters = localised(system, frequencies_hz, shapes, gap)
    names = tuple(d.description for d in describe_modes(system, freqs, shapes))
    mass = system.mass.tocsr()
    return NominalModes(freqs, shapes, np.asarray(mass @ shapes), names, clusters, mass)


def localised(system, frequencies_hz, shapes, gap=CLUSTER_GAP):
    """
    Return (frequencies, shapes, clusters) with each cluster's basis localised.

    The modes of each cluster (:func:`clusters_of`) are rotated within their space to the
    basis of :func:`_localise`, ordered by the component holding most of each one's strain
    energy; their frequencies are the Rayleigh quotients of the rotated shapes (the shapes
    are mass-normalised, so omega^2 = v^T K v). The others are kept.
    """
    shapes = np.array(shapes, dtype=float, copy=True)
    freqs = np.array(frequencies_hz, dtype=float, copy=True)
    clusters = clusters_of(freqs, gap)
    if not clusters:
        return freqs, shapes, clusters
    stiffness = system.stiffness.tocsr()
    blocks = [c.dofs for c in system.components]
    for cluster in clusters:
        cols = list(cluster)
        v = _localise(shapes[:, cols], stiffness, blocks)
        strain = np.array([[float(v[b, i] @ (stiffness[b, b] @ v[b, i])) for b in blocks]
                           for i in range(len(cols))])
        order = sorted(range(len(cols)), key=lambda i: (int(np.argmax(strain[i])),
                                                        float(strain[i].sum())))
        v = v[:, order]
        shapes[:, cols] = v
        lam = np.einsum('ij,ij->j', v, np.asarray(stiffness @ v))
        freqs[cols] = np.sqrt(np.maximum(lam, 0.0)) / (2.0 * np.pi)
    return freqs, shapes, clusters


def _localise(v, stiffness, blocks, sweeps=100):
    r"""
    Return the basis of span(v) maximising :math:`\sum_i \sum_c E_c(v_i)^2` (Jacobi rotations).

    For the pair (i, j) rotated by :math:`\theta` the criterion is a constant plus
    :math:`P\cos 4\theta + R\sin 4\theta` with :math:`P = \sum_c ((A - D)^2/4 - B^2)`,
    :math:`R = \sum_c B (A - D)` (:math:`A, B, D` the entries ii, ij, jj of component *c*'s
    strain-energy form on the pair): its maximum is at :math:`4\theta = \mathrm{atan2}(R, P)`.
    """
    v = v.copy()
    m = v.shape[1]
    for _ in range(sweeps):
        largest = 0.0
        for i in range(m):
            for j in range(i + 1, m):
                p = r = 0.0
                for b in blocks:
                    kb = stiffness[b, b]
                    xi, xj = v[b, i], v[b, j]
                    a, bb, d = float(xi @ (kb @ xi)), float(xi @ (kb @ xj)), float(
                        xj @ (kb @ xj))
                    p += 0.25 * (a - d) ** 2 - bb ** 2
                    r += bb * (a - d)
                theta = 0.25 * math.atan2(r, p)
                if abs(theta) > 1e-12 and math.hypot(p, r) > 0.0:
                    c, s = math.cos(theta), math.sin(theta)
                    v[:, i], v[:, j] = c * v[:, i] + s * v[:, j], -s * v[:, i] + c * v[:, j]
                largest = max(largest, abs(theta))
        if largest < 1e-10:
            break
    return v


def mac_against(nominal, shapes):
    """
    Return the :math:`M_0`-weighted MAC (N, k) of the nominal modes with a run's shapes.

    Raises
    ------
    InputError
        The run's model has other coordinates than the nominal one.

    """
    from ..core.errors import InputError

    x = np.asarray(shapes, dtype=float).reshape(len(shapes), -1)
    if x.shape[0] != nominal.shapes.shape[0]:
        raise InputError(f'the dispersed model has {x.shape[0]} coordinates, the nominal '
                         f'{nominal.shapes.shape[0]}: its modes cannot be tracked')
    mx = np.asarray(nominal.mass @ x)
    cross = nominal.shapes.T @ mx
    den = np.outer(np.einsum('ij,ij->j', nominal.shapes, nominal.weighted),
                   np.einsum('ij,ij->j', x, mx))
    return np.divide(cross ** 2, den, out=np.zeros_like(cross), where=den > 0.0)


def track(nominal, frequencies_hz, shapes, threshold=MAC_THRESHOLD, system=None):
    """
    Return a run's ``mode_<k>_hz`` then ``mode_<k>_mac`` values (module docstring).

    ``frequencies_hz`` (k,) and ``shapes`` (n, k) are the run's modes; with its ``system``,
    the run's own clusters are localised first (:func:`localised`: their eigenvectors are
    not determined either). A nominal mode whose
    assigned MAC is below ``threshold`` has no frequency (None) and the MAC of its
    assignment; one left without a partner (the run has fewer modes) the best MAC it has
    (None without any mode).
    """
    from scipy.optimize import linear_sum_assignment

    count = len(nominal.frequencies_hz)
    hz, macs = [None] * count, [None] * count
    if system is not None:
        frequencies_hz, shapes, _ = localised(system, frequencies_hz, shapes)
    if len(frequencies_hz):
        mac = mac_against(nominal, shapes)
        rows, cols = linear_sum_assignment(1.0 - mac)
        for i, j in zip(rows, cols):
            macs[i] = float(mac[i, j])
            if mac[i, j] >= threshold:
                hz[i] = float(frequencies_hz[j])
        for i in range(count):
            if macs[i] is None:
                macs[i] = float(mac[i].max())
    return hz + macs


def tracked_modes(campaign, result):
    """Return the tracked-mode values of a run's :class:`~discus_ros.core.modes.ModalResult`."""
    return track(nominal_modes(campaign), result.frequencies_hz, result.shapes,
                 system=result.system)
