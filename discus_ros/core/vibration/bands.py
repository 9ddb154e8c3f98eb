r"""
One-third-octave bands, base 10 (IEC 61260-1, ANSI S1.11): centres, edges, nominal labels.

Band *n* has the exact centre frequency and edges

.. math:: f_c = 10^{n/10}\ \mathrm{Hz}, \qquad
          f_{1,2} = f_c \cdot 10^{\mp 1/20},

so each band is a tenth of a decade (the edges of band *n* are the centres of the half-bands
:math:`10^{(n \mp 1/2)/10}`) and the bands tile the frequency axis. Band 0 is centred on
1 Hz, band 30 on 1 kHz. The **nominal** centre is the label of the standard's table
(1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 times a power of ten).

A band's mean square is :math:`\int_{f_1}^{f_2} S(f)\,df`; its RMS the square root.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: The nominal labels of one decade of bands (IEC 61260-1 Annex E, ANSI S1.11 Table A1).
NOMINAL_DECADE = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
#: Relative distance within which a written centre names a band (bands are 26 % apart).
CENTRE_MATCH = 0.03


@dataclass(frozen=True)
class Bands:
    """
    A run of consecutive one-third-octave bands.

    Attributes
    ----------
    numbers : ndarray of int (B,)
        Band numbers *n* (:math:`f_c = 10^{n/10}`).

    """

    numbers: np.ndarray

    @property
    def centers_hz(self):
        """Return the exact centre frequencies (Hz)."""
        return 10.0 ** (self.numbers / 10.0)

    @property
    def lower_hz(self):
        """Return the lower edges (Hz)."""
        return 10.0 ** ((self.numbers - 0.5) / 10.0)

    @property
    def upper_hz(self):
        """Return the upper edges (Hz)."""
        return 10.0 ** ((self.numbers + 0.5) / 10.0)

    @property
    def nominal_hz(self):
        """Return the nominal centres, the labels of the standard's table."""
        return np.array([nominal_center(n) for n in self.numbers])

    @property
    def edges_hz(self):
        """Return the B + 1 edges (Hz), increasing."""
        return 10.0 ** ((np.append(self.numbers, self.numbers[-1] + 1) - 0.5) / 10.0)

    def __len__(self):
        return len(self.numbers)


def band_number(frequency_hz):
    """Return the number of the band that holds ``frequency_hz`` (> 0)."""
    f = np.asarray(frequency_hz, dtype=float)
    return np.floor(10.0 * np.log10(f) + 0.5).astype(int)


def bands_covering(fmin_hz, fmax_hz):
    """
    Return the :class:`Bands` that overlap ``[fmin_hz, fmax_hz]`` (0 < fmin < fmax).

    The first band holds ``fmin_hz``, the last ``fmax_hz`` (a band whose lower edge is
    ``fmax_hz`` itself is left out).
    """
    lo, hi = float(fmin_hz), float(fmax_hz)
    if not (0.0 < lo < hi < np.inf):
        raise InputError(f'bands: need 0 < fmin < fmax, got {lo:g} and {hi:g} Hz')
    first = int(band_number(lo))
    last = int(band_number(hi))
    if 10.0 ** ((last - 0.5) / 10.0) >= hi * (1.0 - 1e-12) and last > first:
        last -= 1
    return Bands(np.arange(first, last + 1))


def nominal_center(number):
    """Return the nominal centre (the table's label) of band ``number``."""
    decade, k = divmod(int(number), 10)
    return float(NOMINAL_DECADE[k] * 10.0 ** decade)


def match_band(center_hz):
    """
    Return the band number a written centre names (exact or nominal), or None.

    A centre names band *n* when it lies within :data:`CENTRE_MATCH` of its exact centre.
    """
    n = int(band_number(center_hz))
    exact = 10.0 ** (n / 10.0)
    return n if abs(center_hz / exact - 1.0) <= CENTRE_MATCH else None


def band_mean_squares(frequencies_hz, psd, bands, weights=None):
    """
    Return the mean square in each band of a PSD sampled at bin frequencies.

    ``psd`` (F, ...) at ``frequencies_hz`` (F,), each sample standing for ``weights``
    (F,) hertz (default: the spacing, for a uniform grid): a bin counts in the band
    that holds its frequency. For the exact integral of a PSD use
    :func:`~discus_ros.core.vibration.response.random_response`.
    """
    f = np.asarray(frequencies_hz, dtype=float)
    p = np.asarray(psd, dtype=float)
    if weights is None:
        weights = np.full(len(f), f[1] - f[0] if len(f) > 1 else 1.0)
    which = band_number(np.maximum(f, 1e-300)) - bands.numbers[0]
    out = np.zeros((len(bands),) + p.shape[1:])
    keep = (f > 0) & (which >= 0) & (which < len(bands))
    np.add.at(out, which[keep], p[keep] * np.reshape(weights[keep], (-1,) + (1,) * (p.ndim - 1)))
    return out
