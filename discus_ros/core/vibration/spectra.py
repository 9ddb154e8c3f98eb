r"""
Power spectral densities as specifications are written: points joined by straight lines in log-log.

Convention (used throughout :mod:`discus_ros.core.vibration`): a **one-sided PSD in hertz**,
:math:`S(f)` for :math:`f \ge 0` in (signal unit)\ :sup:`2`/Hz, so that the mean square is

.. math:: \overline{x^2} = \int_0^\infty S(f)\, df .

A specification is a table of points :math:`(f_k, S_k)`, :math:`f_k > 0` increasing; between two
points the PSD is the power law through them (a straight line on log-log axes, the slope in
dB/octave of load and vibration specifications),

.. math:: S(f) = S_k \left(\frac{f}{f_k}\right)^{\alpha_k}, \qquad
          \alpha_k = \frac{\ln(S_{k+1}/S_k)}{\ln(f_{k+1}/f_k)},
          \qquad f_k \le f \le f_{k+1},

and zero outside the table. A segment with a zero end is zero (no power law reaches 0).

Files (:func:`read_psd`, :func:`read_limit`) are CSV, read through the package's safe reader
(:func:`~discus_ros.core.inputs.yamlio.read_bytes`): a header line, then one row per point; ``#``
comments and blank lines are skipped. A bad file is one :class:`ModelError` line naming the
file, the row (its line number) and the field.
"""

from dataclasses import dataclass
import math
import os

import numpy as np

from ..errors import ModelError
from ..inputs import read_bytes

#: Standard gravity (m/s^2), for limits in g and micro-g.
STANDARD_GRAVITY = 9.80665
#: Most points a PSD or limit file may hold.
MAX_POINTS = 10 ** 6
#: Units of a limit's second column, by header name: (factor to SI, label).
LIMIT_UNITS = {'rms_m_s2': (1.0, 'm/s^2'), 'rms_g': (STANDARD_GRAVITY, 'g'),
               'rms_ug': (1e-6 * STANDARD_GRAVITY, 'micro-g'), 'rms': (1.0, 'SI')}


@dataclass(frozen=True)
class Psd:
    r"""
    A PSD specification: points joined by power laws, zero outside (module docstring).

    Attributes
    ----------
    frequencies_hz : ndarray (P,)
        Increasing, > 0.
    values : ndarray (P,)
        :math:`S_k \ge 0`, (unit)^2/Hz.
    source : str
        Where it was read from (a file name, or a description).

    """

    frequencies_hz: np.ndarray
    values: np.ndarray
    source: str = '<psd>'

    @property
    def support(self):
        """Return ``(first, last)`` frequency (Hz) of the table."""
        return float(self.frequencies_hz[0]), float(self.frequencies_hz[-1])

    @property
    def slopes(self):
        r"""Return the log-log slope :math:`\alpha_k` of each segment (0 where it is zero)."""
        f, s = self.frequencies_hz, self.values
        live = (s[:-1] > 0) & (s[1:] > 0)
        out = np.zeros(len(f) - 1)
        out[live] = np.log(s[1:][live] / s[:-1][live]) / np.log(f[1:][live] / f[:-1][live])
        return out

    def __call__(self, frequencies_hz):
        """Return :math:`S(f)` at ``frequencies_hz`` (zero outside the table)."""
        f = np.asarray(frequencies_hz, dtype=float)
        table_f, table_s = self.frequencies_hz, self.values
        k = np.clip(np.searchsorted(table_f, f, side='right') - 1, 0, len(table_f) - 2)
        alpha = self.slopes[k]
        live = (table_s[k] > 0) & (table_s[k + 1] > 0)
        inside = (f >= table_f[0]) & (f <= table_f[-1])
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            value = table_s[k] * np.exp(alpha * np.log(np.maximum(f, 1e-300) / table_f[k]))
        return np.where(inside & live, value, 0.0)

    def mean_square(self):
        r"""
        Return :math:`\int S\,df` over the table, in closed form segment by segment.

        :math:`\int_{f_k}^{f_{k+1}} S = S_k f_k (r^{\alpha+1} - 1)/(\alpha + 1)`,
        :math:`r = f_{k+1}/f_k` (:math:`S_k f_k \ln r` for :math:`\alpha = -1`).
        """
        f, s, alpha = self.frequencies_hz, self.values, self.slopes
        r = f[1:] / f[:-1]
        live = (s[:-1] > 0) & (s[1:] > 0)
        a1 = alpha + 1.0
        with np.errstate(divide='ignore', invalid='ignore'):
            power = np.where(np.abs(a1) > 1e-12, np.expm1(a1 * np.log(r)) / a1, np.log(r))
        return float(np.sum(np.where(live, s[:-1] * f[:-1] * power, 0.0)))

    def rms(self):
        r"""Return the RMS of the specification, :math:`\sqrt{\int S\,df}`."""
        return math.sqrt(self.mean_square())

    def scaled(self, factor):
        """Return the PSD times ``factor`` (>= 0): a signal scaled by ``sqrt(factor)``."""
        return Psd(self.frequencies_hz, self.values * float(factor), self.source)


def psd_from_points(frequencies_hz, values, source='<psd>'):
    """
    Return a :class:`Psd` from points, checked.

    Raises
    ------
    ModelError
        Fewer than 2 points, a frequency not > 0 or not increasing, a value < 0 or not
        finite (naming ``source`` and the point).

    """
    f = np.asarray(frequencies_hz, dtype=float).ravel()
    s = np.asarray(values, dtype=float).ravel()
    if f.shape != s.shape:
        raise ModelError(f'{len(f)} frequencies and {len(s)} values', source)
    if len(f) < 2:
        raise ModelError('a PSD needs at least 2 points (one segment)', source)
    for k in range(len(f)):
        _check_point(f, s, k, source, f'point {k + 1}')
    return Psd(f.copy(), s.copy(), source)


def _check_point(f, s, k, source, where):
    if not (math.isfinite(f[k]) and f[k] > 0.0):
        raise ModelError(f'expected a frequency > 0 Hz, got {f[k]!r}', source, where,
                         'frequency_hz')
    if k and not f[k] > f[k - 1]:
        raise ModelError(f'{f[k]:g} Hz does not increase on {f[k - 1]:g} Hz', source, where,
                         'frequency_hz')
    if not (math.isfinite(s[k]) and s[k] >= 0.0):
        raise ModelError(f'expected a finite number >= 0, got {s[k]!r}', source, where, 'psd')


def _rows(path, first_field, second_fields, what):
    """Return (second header name, [(line number, a, b)]) of a two-column CSV file."""
    source = os.fspath(path)
    text = read_bytes(source).decode('utf-8', errors='replace')
    lines = [(k, ln) for k, ln in enumerate(text.splitlines(), start=1)
             if ln.strip() and not ln.lstrip().startswith('#')]
    if not lines:
        raise ModelError(f'empty {what} file', source)
    k0, head = lines[0]
    header = [c.strip().lower() for c in head.split(',')]
    if len(header) != 2 or header[0] != first_field or header[1] not in second_fields:
        raise ModelError(f'expected the header {first_field},'
                         + '|'.join(second_fields) + f', got {head.strip()!r}',
                         source, f'row {k0}')
    if len(lines) - 1 > MAX_POINTS:
        raise ModelError(f'more than {MAX_POINTS} rows', source)
    rows = []
    for k, line in lines[1:]:
        parts = line.split(',')
        if len(parts) != 2:
            raise ModelError(f'expected 2 comma-separated numbers, got {line.strip()!r}',
                             source, f'row {k}')
        values = []
        for name, part in zip(header, parts):
            try:
                v = float(part)
            except ValueError:
                raise ModelError(f'expected a number, got {part.strip()!r}', source,
                                 f'row {k}', name) from None
            if not math.isfinite(v):
                raise ModelError(f'expected a finite number, got {part.strip()!r}', source,
                                 f'row {k}', name)
            values.append(v)
        rows.append((k, values[0], values[1]))
    return header[1], rows


def read_psd(path):
    """
    Read a PSD specification: CSV with the header ``frequency_hz,psd``.

    ``psd`` is in the input's unit squared per hertz (N^2/Hz for a force,
    (N m)^2/Hz for a torque); the frequencies increase and are > 0, the values
    are >= 0; at least 2 rows.

    Raises
    ------
    ModelError
        One line naming the file, the row and the field.

    """
    source = os.fspath(path)
    _, rows = _rows(source, 'frequency_hz', ('psd',), 'PSD')
    if len(rows) < 2:
        raise ModelError('a PSD needs at least 2 rows (one segment)', source)
    f = np.array([r[1] for r in rows])
    s = np.array([r[2] for r in rows])
    for k in range(len(rows)):
        _check_point(f, s, k, source, f'row {rows[k][0]}')
    return Psd(f, s, source)


@dataclass(frozen=True)
class Limit:
    """
    A band limit: the allowed RMS in one-third-octave bands.

    Attributes
    ----------
    centers_hz : ndarray (L,)
        Band centres as written in the file (nominal or exact).
    rms : ndarray (L,)
        Allowed RMS per band, SI (m/s^2 for an acceleration).
    unit : str
        The file's unit: ``'m/s^2'``, ``'g'``, ``'micro-g'`` or ``'SI'`` (the output's own).
    source : str
        The file.
    rows : tuple of int
        The line number of each band (for messages).

    """

    centers_hz: np.ndarray
    rms: np.ndarray
    unit: str
    source: str
    rows: tuple = ()

    @property
    def acceleration_only(self):
        """Return whether the limit is in acceleration units (g, micro-g, m/s^2)."""
        return self.unit != 'SI'


def read_limit(path):
    """
    Read a band limit: CSV ``center_hz,rms_g`` (or ``rms_ug``, ``rms_m_s2``, ``rms``).

    ``rms_g`` / ``rms_ug`` / ``rms_m_s2``: an acceleration limit in g (9.80665 m/s^2),
    micro-g or m/s^2; ``rms``: in the SI unit of whatever output it is applied to. Centres
    are > 0 and increase, limits are > 0.

    Raises
    ------
    ModelError
        One line naming the file, the row and the field.

    """
    source = os.fspath(path)
    unit_name, rows = _rows(source, 'center_hz', tuple(LIMIT_UNITS), 'limit')
    if not rows:
        raise ModelError('a limit needs at least one band', source)
    factor, unit = LIMIT_UNITS[unit_name]
    last = 0.0
    for k, c, v in rows:
        if not c > last:
            raise ModelError(f'expected a centre > 0 Hz above the previous one, got {c:g}',
                             source, f'row {k}', 'center_hz')
        if not v > 0.0:
            raise ModelError(f'expected a limit > 0, got {v:g}', source, f'row {k}', unit_name)
        last = c
    return Limit(np.array([r[1] for r in rows]), np.array([r[2] for r in rows]) * factor, unit,
                 source, tuple(r[0] for r in rows))
