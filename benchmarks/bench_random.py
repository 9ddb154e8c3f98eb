"""
Benchmark of ``discus random``: the Skylab case, all modes, 5 outputs, a 1,000-point PSD.

The packaged Skylab model (96 DOF, all 90 elastic modes and the 6 rigid-body modes), a force
PSD of 1,000 log-spaced points from 0.01 to 100 Hz at the OWS (``OWS:fz``), 5 outputs at the
ATM's experiment package and interface (``acceleration:Canister/center:ax,ay,az``,
``load:ATM:fz,my``), damping from the model file. Timed, best of 3:

* the response model and plant from the model as read (the modes included);
* :func:`~discus_ros.core.vibration.random_response`: the graded mesh, the integral (12- and
  6-point rules), the bands and the response PSD at 1,000 display frequencies;
* both, from the model file (what ``discus random`` does after parsing its options);
* the time-history route: 10 minutes of a 2 Hz footfall-like force history at 5 ms steps
  (120,000 steps) through the exact zero-order hold, and its band spectrum.

Run: ``. .venv/bin/activate && python benchmarks/bench_random.py``.
"""

import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

from bench_response import machine  # noqa: E402
from discus_ros.core.model import load_model  # noqa: E402
from discus_ros.core.plant import plant  # noqa: E402
from discus_ros.core.vibration import (  # noqa: E402
    history_response, psd_from_points, random_response, simulate_outputs)
import numpy as np  # noqa: E402

SKYLAB = os.path.join(ROOT, 'config', 'skylab.yaml')
INPUTS = ['OWS:fz']
OUTPUTS = ['acceleration:Canister/center:ax,ay,az', 'load:ATM:fz,my']


def best(fn, repeat=3):
    """Return (best seconds, last result) of ``repeat`` calls."""
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    """Print the figures."""
    print(machine(), f'load average {os.getloadavg()[0]:.1f}')
    f = np.geomspace(0.01, 100.0, 1000)
    psd = psd_from_points(f, 300.0 / (1.0 + ((f - 2.0) / 0.8) ** 2) + 1.0)
    station = load_model(SKYLAB)
    t_plant, p = best(lambda: plant(station, INPUTS, OUTPUTS))
    t_random, r = best(lambda: random_response(p, [psd]))

    def whole():
        st = load_model(SKYLAB)
        return random_response(plant(st, INPUTS, OUTPUTS), [psd])

    t_whole, _ = best(whole)
    print(f'plant ({p.mode_count} modes, {len(p.output_names)} outputs) from the model as read: '
          f'{t_plant:.3f} s')
    print(f'random_response (1,000-point PSD, {r.quadrature.intervals} intervals, '
          f'{r.quadrature.intervals * 18} frequencies, {len(r.bands)} bands, '
          f'{len(r.frequencies_hz)} display points): {t_random:.3f} s; error estimate '
          f'{max(r.quadrature.error_estimate):.1e}')
    print(f'whole, from the model file: {t_whole:.3f} s')
    dt, steps = 0.005, 120_000
    t = dt * np.arange(steps)
    w = np.zeros((steps, 1))
    w[:, 0] = 400.0 * np.maximum(np.sin(2 * np.pi * 2.0 * t), 0.0) ** 2        # 2 Hz footfalls
    t_sim, z = best(lambda: simulate_outputs(p, w, dt))
    t_hist, h = best(lambda: history_response(dt, z, p.output_names))
    print(f'time history: {steps} steps of {dt} s through the exact hold: {t_sim:.3f} s; '
          f'its band spectrum ({len(h.bands)} bands): {t_hist:.3f} s')


if __name__ == '__main__':
    main()
