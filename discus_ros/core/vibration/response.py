r"""
The random response of a plant's outputs to input PSDs, integrated exactly to the data.

With the frequency response :math:`H(f)` of a :class:`~discus_ros.core.plant.Plant` (outputs
*o*, inputs *i*) and the inputs' one-sided cross-spectral matrix :math:`S_{ij}(f)`
(:mod:`~discus_ros.core.vibration.spectra` for the convention), the response PSD and mean
square of output *o* are

.. math:: S_o(f) = \sum_{ij} H_{oi}(f)\, S_{ij}(f)\, \overline{H_{oj}(f)}, \qquad
          \sigma_o^2 = \int_0^\infty S_o(f)\, df .

The cross-spectral matrix is :math:`S_{ij} = \Gamma_{ij} \sqrt{S_i S_j}`: each input has its
PSD :math:`S_i` (a log-log specification) and a constant complex coherence matrix
:math:`\Gamma` (Hermitian, positive semi-definite, unit diagonal; identity: uncorrelated
inputs, :math:`|\Gamma_{ij}| = 1` and phase 0: fully correlated in phase). With
:math:`\Gamma = L L^H`, :math:`S_o = \sum_k |\sum_i H_{oi} \sqrt{S_i} L_{ik}|^2`.

**The integral** (:func:`random_response`) is computed by adaptive refinement around every
resonance, not on a display grid: the frequency axis between the PSD's first and last points
is cut at every PSD point, every one-third-octave band edge and the real part of every
mode's poles; then every interval is halved until its half-width is no larger than its
distance, in the complex frequency plane, to the nearest singularity of the integrand (the
poles :math:`f_m(\pm\sqrt{1-\zeta_m^2} + i\zeta_m)` of every retained mode, and 0 Hz where the
power laws and the rigid-body modes are singular). On that graded mesh (half-power
bandwidths of 0.1 % damping are resolved by about ten intervals on each side) the integrand
is analytic in an ellipse of parameter :math:`\rho \ge 1 + \sqrt 2` around each interval, and
the :data:`ORDER`-point Gauss-Legendre rule on each interval converges like
:math:`\rho^{-2n}` (below 1e-9 relative). The result carries an error estimate: the
difference from the :data:`CHECK_ORDER`-point rule on the same intervals (an upper
estimate: the lower-order rule's error is the larger by orders of magnitude).
Band mean squares are sums over the intervals inside each band (band edges are mesh
points), so the bands add up to the total.
"""

from dataclasses import dataclass, field
import math
from typing import Optional

import numpy as np

from .bands import Bands, bands_covering
from .spectra import Psd
from ..errors import InputError

#: Gauss-Legendre points per interval of the integral.
ORDER = 12
#: Points of the check rule whose difference is the error estimate.
CHECK_ORDER = 6
#: Frequencies evaluated at once (bounds the memory: frequencies x modes x outputs x inputs).
_CHUNK = 4096
#: Most refinement passes (each halves the intervals still too wide).
_MAX_PASSES = 80
#: Display points of the response PSD (log-spaced, plus the modes and half-power points).
DEFAULT_POINTS = 1000
METHOD = ('adaptive refinement around every resonance: intervals no wider than twice their '
          'distance to the nearest pole, 12-point Gauss-Legendre on each')


@dataclass(frozen=True)
class Quadrature:
    """
    How an integral was computed.

    Attributes
    ----------
    method : str
        In words.
    order : int
        Gauss-Legendre points per interval.
    intervals : int
        Intervals of the graded mesh.
    error_estimate : ndarray (outputs,)
        Relative difference from the :data:`CHECK_ORDER`-point rule (an upper estimate).

    """

    method: str
    order: int
    intervals: int
    error_estimate: np.ndarray

    def to_dict(self):
        """Return the JSON form."""
        return {'method': self.method, 'order': self.order, 'intervals': self.intervals,
                'error_estimate': [float(e) for e in self.error_estimate]}


@dataclass(frozen=True)
class RandomResponse:
    r"""
    RMS, PSD and one-third-octave band spectra of a plant's outputs.

    Attributes
    ----------
    output_names, input_names : tuple of str
        The plant's signal names (``acceleration:S2.ax``).
    mean_square : ndarray (O,)
        :math:`\sigma_o^2` (SI units squared).
    frequencies_hz : ndarray (F,)
        The frequencies at which :attr:`psd` is given.
    psd : ndarray (F, O)
        Response PSD (unit^2/Hz), one-sided.
    bands : Bands
        The one-third-octave bands analysed.
    band_mean_square : ndarray (B, O)
        Mean square in each band.
    method : str
        ``'psd'`` (the exact integral of :math:`|H|^2 S`) or ``'history'`` (the
        periodogram of a simulated time history).
    quadrature : Quadrature or None
        How the integral was computed (``'psd'``).
    details : dict
        Further facts of the method (support, windows).

    """

    output_names: tuple
    input_names: tuple
    mean_square: np.ndarray
    frequencies_hz: np.ndarray
    psd: np.ndarray
    bands: Bands
    band_mean_square: np.ndarray
    method: str
    quadrature: Optional[Quadrature] = None
    details: dict = field(default_factory=dict)

    @property
    def rms(self):
        """Return the RMS of each output."""
        return np.sqrt(np.maximum(self.mean_square, 0.0))

    @property
    def band_rms(self):
        """Return the RMS in each band (B, O)."""
        return np.sqrt(np.maximum(self.band_mean_square, 0.0))

    def index(self, name):
        """Return the column of output ``name``."""
        try:
            return self.output_names.index(name)
        except ValueError:
            raise InputError(f'no output {name!r} (outputs: '
                             + ', '.join(self.output_names) + ')') from None


# ---------------------------------------------------------------------------- inputs

def coherence_matrix(count, pairs=None):
    r"""
    Return the coherence matrix :math:`\Gamma` of ``count`` inputs.

    Parameters
    ----------
    count : int
        Inputs.
    pairs : iterable of (i, j, gamma, phase_deg), optional
        :math:`\Gamma_{ij} = \gamma e^{i\phi}`, :math:`\Gamma_{ji} = \bar\Gamma_{ij}`
        (0 <= gamma <= 1); the other pairs are uncorrelated.

    Raises
    ------
    InputError
        An index out of range or repeated, gamma outside [0, 1], or a matrix that is not
        positive semi-definite (coherences no set of signals can have).

    """
    gamma = np.eye(count, dtype=complex)
    seen = set()
    for i, j, g, phase in pairs or ():
        if not (0 <= i < count and 0 <= j < count) or i == j:
            raise InputError(f'coherence ({i + 1}, {j + 1}): expected two different inputs '
                             f'among 1..{count}')
        if (min(i, j), max(i, j)) in seen:
            raise InputError(f'coherence ({i + 1}, {j + 1}): given twice')
        seen.add((min(i, j), max(i, j)))
        if not (math.isfinite(g) and 0.0 <= g <= 1.0):
            raise InputError(f'coherence ({i + 1}, {j + 1}): gamma must be in [0, 1], got {g!r}')
        if not math.isfinite(phase):
            raise InputError(f'coherence ({i + 1}, {j + 1}): the phase must be finite')
        value = g * np.exp(1j * math.radians(phase))
        gamma[i, j], gamma[j, i] = value, np.conj(value)
    check_coherence(gamma)
    return gamma


def check_coherence(gamma):
    """Return ``gamma`` as a complex array, or raise InputError (not Hermitian PSD, unit diag)."""
    g = np.asarray(gamma, dtype=complex)
    if g.ndim != 2 or g.shape[0] != g.shape[1]:
        raise InputError(f'coherence matrix: expected a square matrix, got shape {g.shape}')
    if not np.all(np.isfinite(g)):
        raise InputError('coherence matrix: not finite')
    if np.max(np.abs(g - g.conj().T), initial=0.0) > 1e-12:
        raise InputError('coherence matrix: not Hermitian')
    if np.max(np.abs(np.diag(g) - 1.0), initial=0.0) > 1e-12:
        raise InputError('coherence matrix: the diagonal must be 1')
    low = float(np.min(np.linalg.eigvalsh(g))) if len(g) else 0.0
    if low < -1e-9:
        raise InputError(f'coherence matrix: not positive semi-definite (eigenvalue {low:.3g}); '
                         'no set of signals has these coherences')
    return g


def _factor(gamma):
    r"""Return L with :math:`\Gamma = L L^H` (None for the identity)."""
    if gamma is None:
        return None
    g = check_coherence(gamma)
    if np.array_equal(g, np.eye(len(g))):
        return None
    w, v = np.linalg.eigh(g)
    return v * np.sqrt(np.maximum(w, 0.0))


def _spectra(plant, spectra):
    spectra = list(spectra)
    if len(spectra) != len(plant.input_names):
        raise InputError(f'{len(spectra)} input PSDs for the {len(plant.input_names)} inputs '
                         + ', '.join(plant.input_names))
    for s in spectra:
        if not isinstance(s, Psd):
            raise InputError(f'an input PSD must be a Psd, got {type(s).__name__}')
    return spectra


# ---------------------------------------------------------------------------- evaluation

class _Evaluator:
    """The response PSD of every output at any frequencies: :math:`S_o(f)`."""

    def __init__(self, plant, spectra, gamma):
        if plant.dt is not None:
            raise InputError('random response: the plant must be continuous (no --discrete)')
        self.plant = plant
        self.spectra = spectra
        self.factor = _factor(gamma)
        cq, cv, bm = (plant.modal_output_displacement, plant.modal_output_velocity,
                      plant.modal_input)
        n_out, n_in = plant.D.shape
        n = plant.mode_count
        # (modes, outputs * inputs): H = G P_q + i w G P_v + D, G the modal gains.
        self.pq = (cq[:, :, None] * bm[None]).transpose(1, 0, 2).reshape(n, n_out * n_in)
        self.pv = (cv[:, :, None] * bm[None]).transpose(1, 0, 2).reshape(n, n_out * n_in)
        self.shape = (n_out, n_in)
        self.w2 = plant.omega_rad_s ** 2
        self.d = plant.damping
        self.dflat = plant.D.ravel()

    def response_parts(self, f):
        """Return (Re H, Im H), each (F, outputs * inputs), at ``f`` (Hz), in real arithmetic."""
        w = 2.0 * np.pi * np.asarray(f, dtype=float)
        re = self.w2 - (w * w)[:, None]
        im = w[:, None] * self.d
        den = re * re
        den += im * im
        gr = re / den                                    # g = 1 / (re + i im) = gr + i gi
        gi = im / den
        gi *= -1.0
        wc = w[:, None]
        # H = g P_q + i w g P_v + D
        hr = gr @ self.pq - wc * (gi @ self.pv) + self.dflat
        hi = gi @ self.pq + wc * (gr @ self.pv)
        return hr, hi

    def response(self, f):
        """Return H (F, outputs, inputs) at ``f`` (Hz)."""
        hr, hi = self.response_parts(f)
        return (hr + 1j * hi).reshape((len(hr),) + self.shape)

    def psd(self, f):
        """Return :math:`S_o` (F, outputs) at ``f`` (Hz), in chunks."""
        from threadpoolctl import threadpool_limits
        f = np.asarray(f, dtype=float)
        out = np.empty((len(f), self.shape[0]))
        # The products are small: one BLAS thread is the fastest (and shares the machine).
        with threadpool_limits(limits=1, user_api='blas'):
            for start in range(0, len(f), _CHUNK):
                fc = f[start:start + _CHUNK]
                s = np.column_stack([sp(fc) for sp in self.spectra])            # (F, I)
                if self.factor is None:
                    hr, hi = self.response_parts(fc)
                    mag = (hr * hr + hi * hi).reshape((len(fc),) + self.shape)
                    out[start:start + len(fc)] = np.einsum('foi,fi->fo', mag, s)
                    continue
                a = self.response(fc) * np.sqrt(s)[:, None, :]
                a = a @ self.factor
                out[start:start + len(fc)] = np.sum(a.real ** 2 + a.imag ** 2, axis=2)
        return out


def poles_hz(plant):
    r"""
    Return the complex poles (Hz) of every retained mode, and 0 Hz.

    The roots of :math:`\omega^2 - i d_m \omega - \omega_m^2 = 0` divided by
    :math:`2\pi` (:math:`\pm f_m\sqrt{1-\zeta^2} + i\zeta f_m` when underdamped).
    """
    w2, d = plant.omega_rad_s ** 2, plant.damping
    root = np.sqrt((4.0 * w2 - d ** 2).astype(complex))
    p = np.concatenate([(1j * d + root) / 2.0, (1j * d - root) / 2.0]) / (2.0 * np.pi)
    return np.concatenate([p, [0.0]])


def graded_mesh(breaks, poles):
    """
    Return the mesh: ``breaks`` refined around the poles (module docstring).

    Each interval ends no wider than twice its distance to the nearest pole.

    Raises
    ------
    InputError
        A pole on the real axis inside the range (an undamped mode under the PSD).

    """
    x = np.unique(np.asarray(breaks, dtype=float))
    re, im = poles.real, np.abs(poles.imag)
    lo, hi = x[0], x[-1]
    on_axis = (im <= 1e-14 * np.maximum(np.abs(re), 1e-300)) & (re > lo) & (re < hi)
    if np.any(on_axis):
        f = float(re[on_axis][0])
        raise InputError(f'a mode at {f:.6g} Hz has no damping: its response to a PSD covering '
                         'it is unbounded (give a damping ratio > 0)')
    for _ in range(_MAX_PASSES):
        a, b = x[:-1], x[1:]
        half = 0.5 * (b - a)
        dist = _distance(a, b, re, im)
        bad = half > dist
        if not bad.any():
            return x
        x = np.sort(np.concatenate([x, 0.5 * (a[bad] + b[bad])]))
    raise InputError('random response: the frequency mesh did not converge (a mode with '
                     'damping below 1e-20?)')


def _distance(a, b, re, im):
    """Return the distance of each interval [a, b] to the nearest of the poles (re, im)."""
    out = np.empty(len(a))
    step = max(1, 2 ** 20 // max(len(re), 1))
    for s in range(0, len(a), step):
        aa, bb = a[s:s + step, None], b[s:s + step, None]
        dx = np.maximum(np.maximum(aa - re, re - bb), 0.0)
        out[s:s + step] = np.min(np.hypot(dx, im), axis=1)
    return out


def _gauss(n):
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def _integrate(evaluator, mesh, order):
    """Return the integral of S_o over each interval of ``mesh`` (K, O)."""
    x, w = _gauss(order)
    a, b = mesh[:-1], mesh[1:]
    c, h = 0.5 * (a + b), 0.5 * (b - a)
    nodes = (c[:, None] + h[:, None] * x[None, :]).ravel()
    values = evaluator.psd(nodes).reshape(len(a), order, -1)
    return np.einsum('kjo,j->ko', values, w) * h[:, None]


def display_grid(plant, lo, hi, points=DEFAULT_POINTS, extra=()):
    """Return log-spaced frequencies in [lo, hi] with every mode and half-power point in range."""
    f = plant.frequencies_hz
    z = plant.damping_ratios
    near = np.concatenate([f, f * (1 - z), f * (1 + z), np.asarray(extra, dtype=float)])
    grid = np.concatenate([np.geomspace(lo, hi, max(2, int(points))),
                           near[(near >= lo) & (near <= hi)]])
    return np.unique(grid)


def random_response(plant, spectra, coherence=None, points=DEFAULT_POINTS):
    r"""
    Return the :class:`RandomResponse` of a plant's outputs to input PSDs.

    Parameters
    ----------
    plant : Plant
        A continuous plant (:func:`~discus_ros.core.plant.plant`): its outputs are analysed.
    spectra : sequence of Psd
        One PSD per plant input, in ``plant.input_names`` order (input unit^2/Hz).
    coherence : ndarray (inputs, inputs), optional
        The coherence matrix :math:`\Gamma` (:func:`coherence_matrix`); default: the
        inputs are uncorrelated.
    points : int
        Log-spaced display frequencies of the response PSD.

    Returns
    -------
    RandomResponse
        ``method='psd'``; the bands cover the PSDs' range.

    """
    spectra = _spectra(plant, spectra)
    lo = min(s.support[0] for s in spectra)
    hi = max(s.support[1] for s in spectra)
    evaluator = _Evaluator(plant, spectra, coherence)
    bands = bands_covering(lo, hi)
    edges = bands.edges_hz
    poles = poles_hz(plant)
    breaks = [lo, hi] + [f for s in spectra for f in s.frequencies_hz]
    breaks += list(edges) + list(np.abs(poles.real))
    breaks = np.asarray(breaks)
    mesh = graded_mesh(breaks[(breaks >= lo) & (breaks <= hi)], poles)
    parts = _integrate(evaluator, mesh, ORDER)
    check = _integrate(evaluator, mesh, CHECK_ORDER).sum(axis=0)
    total = parts.sum(axis=0)
    with np.errstate(divide='ignore', invalid='ignore'):
        estimate = np.where(total > 0, np.abs(total - check) / total, 0.0)
    mid = 0.5 * (mesh[:-1] + mesh[1:])
    which = np.searchsorted(edges, mid) - 1
    band_ms = np.zeros((len(bands), parts.shape[1]))
    np.add.at(band_ms, np.clip(which, 0, len(bands) - 1), parts)
    grid = display_grid(plant, lo, hi, points,
                        [f for s in spectra for f in s.frequencies_hz])
    return RandomResponse(
        output_names=tuple(plant.output_names), input_names=tuple(plant.input_names),
        mean_square=total, frequencies_hz=grid, psd=evaluator.psd(grid), bands=bands,
        band_mean_square=band_ms, method='psd',
        quadrature=Quadrature(METHOD, ORDER, len(mesh) - 1, estimate),
        details={'support_hz': [lo, hi],
                 'inputs': {n: s.source for n, s in zip(plant.input_names, spectra)},
                 'coherence': None if coherence is None else np.asarray(coherence).tolist()})


def response_psd(plant, spectra, frequencies_hz, coherence=None):
    """Return the response PSD (F, outputs) at ``frequencies_hz`` (no integral)."""
    return _Evaluator(plant, _spectra(plant, spectra), coherence).psd(frequencies_hz)
