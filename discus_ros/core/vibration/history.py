r"""
Band spectra of time histories, and of the exact simulated response to a scenario's wrenches.

**The response.** A scenario's wrench events (docs/scenarios.md: constant wrenches, pulses,
histories from CSV files; a wrench at a frame replaces the one acting there) drive the
plant's outputs through the integrator's exact zero-order hold
(:func:`~discus_ros.core.response.discretisation.zoh_discretise`, the step of
:class:`~discus_ros.core.response.ResponseSimulator`): over each step ``[k dt, (k+1) dt]``
the input is held at the wrench's exact mean over the step (for a linear history whose
samples lie on the grid, its value at the middle of the step; for a held one, its value at
the start: the simulator's), and the outputs after step *k* are
:math:`z_{k+1} = C x_{k+1} + D w_k` (:mod:`discus_ros.core.plant`). Each mode's recursion is a
second-order filter of its modal force, run by :func:`scipy.signal.lfilter`. Docking,
undocking and articulation are refused: the spectrum is that of one linear configuration.

**The spectrum.** The history (``K`` samples every ``dt``) is cut into windows of ``M``
samples (the whole record by default); in each, the mean is removed (it is the quasi-steady
part, not vibration) and the one-sided periodogram is

.. math:: P_j = \frac{2\,dt}{M} |X_j|^2, \quad X_j = \sum_n x_n e^{-2\pi i jn/M},
          \quad f_j = \frac{j}{M\,dt}, \quad j = 1 .. M/2

(the Nyquist bin counted once), so that :math:`\sum_j P_j\,\Delta f` is the window's variance
exactly (Parseval). A bin counts in the one-third-octave band that holds its frequency. The
band RMS reported is the largest over the windows (the worst interval; with one window, the
record's), the PSD the mean periodogram, the RMS the largest window RMS. The bands run from
the first bin :math:`1/(M\,dt)` to the Nyquist frequency :math:`1/(2\,dt)`.
"""

import math

import numpy as np

from .bands import band_mean_squares, bands_covering
from .response import RandomResponse
from ..errors import InputError

#: Fewest samples of a window.
MIN_WINDOW = 16


def history_response(dt, values, output_names, window=None, details=None):
    """
    Return the band spectrum of sampled histories as a :class:`RandomResponse`.

    Parameters
    ----------
    dt : float
        Sample step (s).
    values : ndarray (K, O)
        The histories, one column per output.
    output_names : sequence of str
        Column names.
    window : float, optional
        Window length (s); default: the whole record. The remainder after the last whole
        window is left out.
    details : dict, optional
        Merged into the result's details.

    Returns
    -------
    RandomResponse
        ``method='history'`` (module docstring).

    """
    z = np.asarray(values, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    k = len(z)
    h = float(dt)
    if not (math.isfinite(h) and h > 0):
        raise InputError(f'history: dt must be > 0 s, got {dt!r}')
    m = k if window is None else int(round(float(window) / h))
    if m < MIN_WINDOW:
        raise InputError(f'history: a window of {m} samples (fewer than {MIN_WINDOW}); give a '
                         'longer record or window, or a smaller step')
    if m > k:
        raise InputError(f'history: the window ({m * h:g} s) is longer than the record '
                         f'({k * h:g} s)')
    count = k // m
    df = 1.0 / (m * h)
    freqs = np.arange(m // 2 + 1) * df
    bands = bands_covering(df, freqs[-1] if freqs[-1] > df else 2 * df)
    psd_sum = np.zeros((len(freqs) - 1, z.shape[1]))
    band_ms = np.zeros((len(bands), z.shape[1]))
    ms = np.zeros(z.shape[1])
    for j in range(count):
        seg = z[j * m:(j + 1) * m]
        seg = seg - seg.mean(axis=0)
        x = np.fft.rfft(seg, axis=0)[1:]
        p = (x.real ** 2 + x.imag ** 2) * (2.0 * h / m)
        if m % 2 == 0:
            p[-1] *= 0.5
        psd_sum += p
        band_ms = np.maximum(band_ms,
                             band_mean_squares(freqs[1:], p, bands, np.full(len(p), df)))
        ms = np.maximum(ms, np.mean(seg ** 2, axis=0))
    info = {'dt_s': h, 'window_s': m * h, 'windows': count, 'samples': k,
            'resolution_hz': df, 'nyquist_hz': 0.5 / h}
    info.update(details or {})
    return RandomResponse(
        output_names=tuple(output_names), input_names=(), mean_square=ms,
        frequencies_hz=freqs[1:], psd=psd_sum / count, bands=bands, band_mean_square=band_ms,
        method='history', quadrature=None, details=info)


# ---------------------------------------------------------------------------- scenarios

def scenario_frames(scenario):
    """
    Return the frames a scenario's wrenches act at, in order of first use.

    Raises
    ------
    InputError
        A docking, undocking or articulation (one configuration only).

    """
    frames = []
    for e in scenario.events:
        if e.action != 'wrench':
            raise InputError(f'{scenario.source}: events[{e.index}]: {e.action} changes the '
                             'configuration; a random-vibration spectrum takes wrench events '
                             'only')
        if e.target not in frames:
            frames.append(e.target)
    if not frames:
        raise InputError(f'{scenario.source}: no wrench event')
    return frames


def _cumulative(event, t):
    """Return the integral of the event's own wrench from its start to times ``t`` (T, 6)."""
    s = np.asarray(t, dtype=float) - event.time
    if event.history is None:
        return np.maximum(s, 0.0)[:, None] * np.asarray(event.value, dtype=float)[None, :]
    times, values = event.history
    x = np.clip(s, times[0], times[-1])
    j = np.clip(np.searchsorted(times, x, side='right') - 1, 0, len(times) - 2)
    seg = np.diff(times)
    if event.interpolation == 'held':
        area = values[:-1] * seg[:, None]
        part = values[j] * (x - times[j])[:, None]
    else:
        area = 0.5 * (values[:-1] + values[1:]) * seg[:, None]
        slope = (values[j + 1] - values[j]) / seg[j][:, None]
        dx = (x - times[j])[:, None]
        part = dx * (values[j] + 0.5 * slope * dx)
    before = np.concatenate([np.zeros((1, 6)), np.cumsum(area, axis=0)])
    return before[j] + part


def wrench_steps(scenario, frames, duration, dt):
    """
    Return the mean wrench over each step (K, 6 * frames), K = floor(duration / dt).

    Each frame's wrench is that of its latest event (an event replaces the one acting at its
    frame), until its ``until``, the end of its history or the next event there.
    """
    steps = int(math.floor(duration / dt + 1e-9))
    grid = dt * np.arange(steps + 1)
    out = np.zeros((steps, 6 * len(frames)))
    for col, frame in enumerate(frames):
        events = [e for e in scenario.events if e.action == 'wrench' and e.target == frame]
        for k, e in enumerate(events):
            end = math.inf
            if e.until is not None:
                end = e.until
            elif e.history is not None:
                end = e.time + float(e.history[0][-1])
            if k + 1 < len(events):
                end = min(end, events[k + 1].time)
            t = np.clip(grid, e.time, end)
            total = _cumulative(e, t)
            out[:, 6 * col:6 * col + 6] += np.diff(total, axis=0) / dt
    return out


def simulate_outputs(plant, wrenches, dt):
    """
    Return the plant's outputs after each step of held inputs (K, outputs).

    ``wrenches`` (K, inputs) is held over step *k*; the result's row *k* is
    :math:`C x_{k+1} + D w_k`, the state stepped exactly from rest (module docstring).
    """
    from scipy.signal import lfilter

    from ..response import zoh_discretise
    w = np.asarray(wrenches, dtype=float)
    a11, a12, a21, a22, g1, g2 = zoh_discretise(plant.omega_rad_s, plant.damping, float(dt))
    u = w @ plant.modal_input.T                                  # modal forces (K, N)
    u = np.vstack([u, np.zeros((1, u.shape[1]))])
    n = plant.mode_count
    x = np.empty((len(w), n))
    v = np.empty((len(w), n))
    for m in range(n):
        den = [1.0, -(a11[m] + a22[m]), a11[m] * a22[m] - a12[m] * a21[m]]
        x[:, m] = lfilter([0.0, g1[m], a12[m] * g2[m] - a22[m] * g1[m]], den, u[:, m])[1:]
        v[:, m] = lfilter([0.0, g2[m], a21[m] * g1[m] - a11[m] * g2[m]], den, u[:, m])[1:]
    return (x @ plant.modal_output_displacement.T + v @ plant.modal_output_velocity.T
            + w @ plant.D.T)


def scenario_response(station, scenario, outputs, duration, dt, window=None, **options):
    """
    Return the band spectrum of the simulated response to a scenario's wrenches.

    Parameters
    ----------
    station : Station
        The model.
    scenario : Scenario
        Wrench events only (:func:`scenario_frames`), checked against the station.
    outputs : iterable of str
        Plant outputs (``acceleration:Canister/center:ax``, ``load:ATM``).
    duration, dt : float
        Record length and step (s).
    window : float, optional
        Window of the spectrum (s; default the whole record).
    **options
        Plant options (:func:`~discus_ros.core.plant.plant`: ``damping_ratio``,
        ``max_modes``, ``rigid_body``, ...).

    Returns
    -------
    (RandomResponse, times (K,), values (K, outputs), Plant)

    """
    from ..plant import plant as build_plant
    from ..scenario import check_against
    check_against(scenario, station)
    frames = scenario_frames(scenario)
    if not (math.isfinite(dt) and dt > 0 and math.isfinite(duration) and duration >= dt):
        raise InputError(f'history: need 0 < dt <= duration, got dt {dt!r}, duration '
                         f'{duration!r}')
    p = build_plant(station, frames, outputs, **options)
    w = wrench_steps(scenario, frames, duration, dt)
    z = simulate_outputs(p, w, dt)
    times = dt * np.arange(1, len(z) + 1)
    result = history_response(dt, z, p.output_names, window,
                              {'scenario': scenario.source, 'duration_s': len(z) * dt,
                               'inputs': list(p.input_names)})
    return result, times, z, p
