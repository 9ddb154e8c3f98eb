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

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'band_margins': 'limits',
    'band_mean_squares': 'bands',
    'band_number': 'bands',
    'BandMargins': 'limits',
    'Bands': 'bands',
    'bands_covering': 'bands',
    'check_applies': 'limits',
    'coherence_matrix': 'response',
    'DEFAULT_POINTS': 'response',
    'graded_mesh': 'response',
    'history_response': 'history',
    'Limit': 'spectra',
    'LIMIT_UNITS': 'spectra',
    'match_band': 'bands',
    'nominal_center': 'bands',
    'NOMINAL_DECADE': 'bands',
    'poles_hz': 'response',
    'Psd': 'spectra',
    'psd_from_points': 'spectra',
    'Quadrature': 'response',
    'random_response': 'response',
    'RandomResponse': 'response',
    'read_limit': 'spectra',
    'read_psd': 'spectra',
    'response_psd': 'response',
    'scenario_frames': 'history',
    'scenario_response': 'history',
    'simulate_outputs': 'history',
    'STANDARD_GRAVITY': 'spectra',
    'wrench_steps': 'history',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
