"""
Benchmark of attitude control in the loop: closed-loop modes, a gain sweep, the loop's step.

On Skylab with its attitude loop (config/skylab_control.yaml, and _atm.yaml with the sensor on
the ATM; 96 DOF, all 90 elastic modes retained, 3 integral states):

* closed-loop modes (``discus modes --closed-loop``'s core): the closed loop from the
  response model (signal maps, LFT) and the dense eigenproblem with the energy naming;
* a 20-point gain sweep (``discus csi``'s core, 0.1 to 10, the first unstable factor refined
  by bisection), and the same without the refinement;
* the response step of the node's period (one step of 1 ms; the node's default mix, 1 kHz
  steps with the health check, loads and poses published at 100 Hz; one step then the
  interface loads and the poses) open loop (``ResponseSimulator``) and with the loop closed
  (``ClosedLoopSimulator``: exact zero-order hold of the closed loop, stepped in its modal
  coordinates and, for comparison, as the dense product of its transition matrix; and a
  digital controller sampled at the step), alternated batches, best of 5.

Run: ``. .venv/bin/activate && python benchmarks/bench_control.py [--quick]``.
"""

import argparse
import os
import platform
import sys
import time

# One BLAS thread: the per-step products are too small to gain from a second thread.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from discus_ros.core.control import (  # noqa: E402
    closed_loop_modes, ClosedLoop, ClosedLoopSimulator, gain_sweep, parse_factors)
from discus_ros.core.model import load_model  # noqa: E402
from discus_ros.core.response import ResponseModel, ResponseSimulator  # noqa: E402
import numpy as np  # noqa: E402

CONFIG = os.path.join(ROOT, 'config')


def machine():
    """Return a one-line description of this machine."""
    name = platform.processor() or ''
    try:
        with open('/proc/cpuinfo') as fh:
            for line in fh:
                if line.startswith('model name'):
                    name = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, 'getloadavg') else float('nan')
    return (f'{name} ({os.cpu_count()} cores), Python {platform.python_version()}, '
            f'numpy {np.__version__}, load {load:.1f}, {time.strftime("%Y-%m-%d %H:%M")}')


def best(fn, number=1, repeat=5):
    """Return the best mean time (s) of ``number`` calls over ``repeat`` runs."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return min(out)


def bench_modes(rm, label, repeat):
    """Print the time of the closed loop and its modes."""
    t_loop = best(lambda: ClosedLoop(rm), repeat=repeat)
    t_modes = best(lambda: closed_loop_modes(rm), repeat=repeat)
    loop = ClosedLoop(rm)
    t_eig = best(lambda: closed_loop_modes(rm, loop=loop), repeat=repeat)
    res = closed_loop_modes(rm)
    print(f'| {label} | {2 * loop.n_modal + loop.n_controller} | {t_loop:.3f} | '
          f'{t_eig:.3f} | **{t_modes:.3f}** | {res.verdict().split(";")[0]} |')


def bench_sweep(rm, label, points, repeat):
    """Print the time of a gain sweep of ``points`` factors, refined and not."""
    factors = parse_factors(f'0.1:10:{points}')
    loop = ClosedLoop(rm)
    t_plain = best(lambda: gain_sweep(rm, 'attitude', factors, refine=False, loop=loop),
                   repeat=repeat)
    t_refined = best(lambda: gain_sweep(rm, 'attitude', factors, loop=loop), repeat=repeat)
    first = gain_sweep(rm, 'attitude', factors, loop=loop).first_unstable
    where = 'stable' if first is None else f"unstable from {first['factor']:.4g}"
    print(f'| {label} | {points} | {t_plain:.2f} | **{t_refined:.2f}** | {where} |')


def bench_step(rm, label, steps=2000):
    """Print the per-period cost open loop and with the loop closed (exact, sampled)."""
    u = rm.input_vector(rm.wrenches({'CSM': [0.0, 0.0, 0.0, 50.0, 0.0, 0.0]}))
    sims = {'open loop': ResponseSimulator(rm), 'closed, exact': ClosedLoopSimulator(rm),
            'closed, exact, dense': ClosedLoopSimulator(rm, modal=False),
            'closed, sampled': ClosedLoopSimulator(rm, sampled=True)}
    for sim in sims.values():
        sim.prepare_model(rm)                   # as the node does (the modal form)

    def period(sim):
        def run():
            sim.step_input(1e-3, u)
            sim.interface_load_array()
            sim.pose_arrays()
        return run

    def step_only(sim):
        return lambda: sim.step_input(1e-3, u)

    def node(sim):
        state = {'k': 0}

        def run():                              # 1 kHz steps, outputs every 10th (100 Hz)
            sim.step_input(1e-3, u)
            state['k'] += 1
            if state['k'] % 10 == 0:
                sim.health()
                sim.interface_load_array()
                sim.pose_arrays()
        return run

    full = {k: [] for k in sims}
    bare = {k: [] for k in sims}
    mixed = {k: [] for k in sims}
    for _ in range(5):                          # alternated batches
        for k, sim in sims.items():
            full[k].append(best(period(sim), steps, repeat=1))
            bare[k].append(best(step_only(sim), steps, repeat=1))
            mixed[k].append(best(node(sim), steps, repeat=1))
    base = {name: min(d['open loop']) for name, d in (('full', full), ('bare', bare),
                                                      ('mixed', mixed))}
    for k in sims:
        f, b, m = min(full[k]), min(bare[k]), min(mixed[k])
        print(f'| {label} | {k} | {b * 1e6:.1f} | {(b / base["bare"] - 1) * 100:+.0f} % | '
              f'{m * 1e6:.1f} | {(m / base["mixed"] - 1) * 100:+.0f} % | '
              f'**{f * 1e6:.1f}** | **{(f / base["full"] - 1) * 100:+.1f} %** |')


def main():
    """Run the benchmarks and print their tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--quick', action='store_true', help='fewer repetitions')
    args = parser.parse_args()
    repeat = 2 if args.quick else 5
    print(machine())
    models = {}
    for name, label in (('skylab_control.yaml', 'OWS sensor'),
                        ('skylab_control_atm.yaml', 'ATM sensor')):
        t0 = time.perf_counter()
        station = load_model(os.path.join(CONFIG, name))
        rm = ResponseModel(station, recovery_dtype=np.float64)
        models[label] = rm
        print(f'{name}: model and response model {time.perf_counter() - t0:.2f} s, '
              f'{rm.mode_count} elastic modes')
    print('')
    print('Closed-loop modes (s): the closed loop (signals, LFT), the eigenproblem and names, '
          'both')
    print('| loop | states | closed loop | eigen + names | **modes** | verdict |')
    print('| --- | ---: | ---: | ---: | ---: | --- |')
    for label, rm in models.items():
        bench_modes(rm, label, repeat)
    print('')
    print('Gain sweep 0.1 to 10 (s): the closed-loop modes at each factor; refined: the '
          'first unstable factor bisected to 1e-4')
    print('| loop | points | not refined | **refined** | result |')
    print('| --- | ---: | ---: | ---: | --- |')
    for label, rm in models.items():
        bench_sweep(rm, label, 20, max(1, repeat // 2))
    print('')
    print("Response step of a 1 ms period (us): the step alone; the node's default mix (1 kHz "
          'steps, the health check, loads and poses at 100 Hz), per step; the step with the '
          'loads and poses every step')
    print('| loop | simulator | step | vs open | node mix | vs open | **step + outputs** | '
          '**vs open** |')
    print('| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |')
    bench_step(models['OWS sensor'], 'OWS sensor', 500 if args.quick else 2000)


if __name__ == '__main__':
    main()
