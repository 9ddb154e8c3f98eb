"""
Random vibration and microgravity: PSD inputs, RMS and one-third-octave spectra, limits.

The structural question beside modes and loads: how much does the station shake where the
experiments are? A disturbance (a force PSD, or a force time history) drives any output of
the flexible plant (:mod:`discus_ros.core.plant`: loads, poses, velocities, accelerations,
with its static correction), and the response is reported as an RMS, a PSD and its
one-third-octave band spectrum, checked against a band limit.

* :class:`Psd`, :func:`read_psd`, :func:`psd_from_points` -- PSD specifications, log-log
  interpolated between their points, zero outside (one-sided, per hertz);
* :func:`random_response` -- the exact integral of :math:`H S H^H` (adaptive refinement
  around every resonance, Gauss-Legendre), with a coherence matrix for correlated inputs;
* :class:`Bands`, :func:`bands_covering` -- one-third-octave bands, base 10 (IEC 61260-1);
* :class:`Limit`, :func:`read_limit`, :func:`band_margins` -- band limits (g, micro-g,
  m/s^2 or SI), margins and the worst band;
* :func:`history_response`, :func:`scenario_response` -- band spectra of time histories and
  of the exact simulated response to a scenario's wrenches.

No ROS import; docs/random-vibration.md has the conventions and a Skylab example.
"""

from .bands import (band_mean_squares, band_number, Bands, bands_covering, match_band,
                    nominal_center, NOMINAL_DECADE)
from .history import (history_response, scenario_frames, scenario_response, simulate_outputs,
                      wrench_steps)
from .limits import band_margins, BandMargins, check_applies
from .response import (coherence_matrix, DEFAULT_POINTS, graded_mesh, poles_hz, Quadrature,
                       random_response, RandomResponse, response_psd)
from .spectra import (Limit, LIMIT_UNITS, Psd, psd_from_points, read_limit, read_psd,
                      STANDARD_GRAVITY)

__all__ = ['band_margins', 'BandMargins', 'check_applies', 'history_response',
           'scenario_frames', 'scenario_response', 'simulate_outputs', 'wrench_steps',
           'band_mean_squares', 'band_number', 'Bands', 'bands_covering', 'coherence_matrix',
           'DEFAULT_POINTS', 'graded_mesh', 'Limit', 'LIMIT_UNITS', 'match_band',
           'NOMINAL_DECADE', 'nominal_center', 'poles_hz', 'Psd', 'psd_from_points',
           'Quadrature', 'random_response', 'RandomResponse', 'read_limit', 'read_psd',
           'response_psd', 'STANDARD_GRAVITY']
