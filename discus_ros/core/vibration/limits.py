r"""
Band limits and margins: the allowed RMS in each one-third-octave band against the response.

A :class:`~discus_ros.core.vibration.spectra.Limit` gives an allowed RMS per band (its
centre written exact or nominal, :func:`~discus_ros.core.vibration.bands.match_band`). The
**margin** of a band is the ratio

.. math:: m_b = \frac{\text{allowed RMS}_b}{\text{response RMS}_b}
          \qquad (m_b \ge 1: \text{the band meets its limit}),

also given in decibels, :math:`20 \log_{10} m_b`. The **worst band** of an output is the band
of smallest margin among the bands that have a limit and are analysed. A limit in g,
micro-g or m/s^2 applies to translational accelerations (``acceleration:F.ax|ay|az``); a
limit in ``rms`` (SI) to any output.
"""

from dataclasses import dataclass
import math

import numpy as np

from .bands import match_band
from ..errors import InputError, ModelError

_TRANSLATIONS = ('.ax', '.ay', '.az')


@dataclass(frozen=True)
class BandMargins:
    """
    The margins of a response's bands against a limit.

    Attributes
    ----------
    limit : Limit
        The limit applied.
    allowed : ndarray (B,)
        The allowed RMS of each band of the response (SI); NaN where the limit has none.
    ratio : ndarray (B, O)
        Allowed over response RMS; NaN where no limit (or not applicable to the output),
        inf where the response is zero.
    worst : tuple
        Per output, the index of its worst band (None: no band has a limit, or the limit
        does not apply to the output).
    outside : tuple of float
        The limit's centres (Hz) outside the analysed bands.

    """

    limit: object
    allowed: np.ndarray
    ratio: np.ndarray
    worst: tuple
    outside: tuple

    @property
    def margin_db(self):
        r"""Return the margins in decibels, :math:`20\log_{10} m` (B, O)."""
        with np.errstate(divide='ignore', invalid='ignore'):
            return 20.0 * np.log10(self.ratio)

    def worst_margin(self, output):
        """Return the worst margin (ratio) of output column ``output`` (None: no limit)."""
        k = self.worst[output]
        return None if k is None else float(self.ratio[k, output])


def check_applies(limit, output_names):
    """
    Return, per output, whether ``limit`` applies to it (module docstring).

    Raises
    ------
    InputError
        It applies to none of them.

    """
    if not limit.acceleration_only:
        return [True] * len(output_names)
    out = [n.startswith('acceleration:') and n.endswith(_TRANSLATIONS) for n in output_names]
    if not any(out):
        raise InputError(f'{limit.source}: a limit in {limit.unit} applies to translational '
                         'accelerations (acceleration:FRAME.ax, ay, az), and no output is one; '
                         'write the limit as center_hz,rms (SI) for other outputs')
    return out


def band_margins(result, limit):
    """
    Return the :class:`BandMargins` of a :class:`RandomResponse` against ``limit``.

    The outputs the limit does not apply to (:func:`check_applies`) have no margins.

    Raises
    ------
    ModelError
        A centre of the limit that is no one-third-octave band centre (naming the row), or
        two rows naming one band.
    InputError
        An acceleration limit and no translational acceleration among the outputs.

    """
    applies = np.array(check_applies(limit, result.output_names))
    by_band = {}
    for k, c in enumerate(limit.centers_hz):
        row = f'row {limit.rows[k]}' if k < len(limit.rows) else f'band {k + 1}'
        n = match_band(float(c))
        if n is None:
            exact = 10.0 ** (round(10.0 * math.log10(c)) / 10.0)
            raise ModelError(f'{c:g} Hz is not a one-third-octave band centre (nearest '
                             f'{exact:.4g} Hz, base-10 bands)', limit.source, row, 'center_hz')
        if n in by_band:
            raise ModelError(f'{c:g} Hz names the same band as another row', limit.source, row,
                             'center_hz')
        by_band[n] = float(limit.rms[k])
    numbers = list(result.bands.numbers)
    allowed = np.array([by_band.get(n, np.nan) for n in numbers])
    rms = result.band_rms
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(rms > 0, allowed[:, None] / rms, np.inf)
    ratio[np.isnan(allowed)] = np.nan
    ratio[:, ~applies] = np.nan
    worst = []
    for o in range(ratio.shape[1]):
        col = ratio[:, o]
        live = ~np.isnan(col)
        worst.append(int(np.flatnonzero(live)[np.argmin(col[live])]) if live.any() else None)
    outside = tuple(float(10.0 ** (n / 10.0)) for n in sorted(by_band) if n not in numbers)
    return BandMargins(limit, allowed, ratio, tuple(worst), outside)
