"""
Benchmark of a campaign: 1,000 dispersed Skylab dockings, in one loop and on 1 and 2 workers.

The campaign (written to a temporary directory): config/skylab.yaml, stiffness and mass
dispersions (the CSM and ATM interfaces, the Rescue_CSM's capture interface and mass, the
CSM's mass), one case: the Rescue_CSM captures at the MDA radial port at 0.03 m/s 10 s into a
100 s run (dt 0.01 s, the peaks over 10,000 steps), recording the lowest 10 frequencies and
every interface's peak loads with their times. Side by side in one run:

* the same runs in one loop without Dask (``run_batch`` in this process: the computation
  alone) and the whole ``--serial`` campaign (with the table streamed to the disk);
* the campaign on a LocalCluster of 1 and of 2 worker processes (the wall time of
  ``run_campaign`` plus the cluster's start, and that start alone);

in interleaved rounds (each way runs the next quarter of the runs in turn: ``resume`` and
``limit``, the clusters kept up), so that the load of a shared machine falls on every way
alike;

then the overhead per run of Dask against the loop, and what an N-worker cluster would take
from those figures. The tables are checked equal (the same campaign, whatever ran it).

Run: ``. .venv/bin/activate && python benchmarks/bench_campaign.py [--runs 1000]``.
"""

import argparse
import logging
import os
import sys
import tempfile
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

from bench_response import machine  # noqa: E402
from discus_ros.campaign.execution import run_campaign  # noqa: E402
from discus_ros.campaign.runner import run_batch  # noqa: E402
from discus_ros.campaign.spec import load_campaign  # noqa: E402
from discus_ros.core.inputs import dump  # noqa: E402

DISPERSIONS = [
    {'parameter': 'stiffness:CSM', 'distribution': 'log-normal', 'sigma': 0.15},
    {'parameter': 'stiffness:ATM', 'distribution': 'log-normal', 'sigma': 0.15},
    {'parameter': 'stiffness:Rescue_CSM', 'distribution': 'log-normal', 'sigma': 0.2},
    {'parameter': 'mass:Rescue_CSM', 'distribution': 'normal', 'sigma': 0.05},
    {'parameter': 'mass:CSM', 'distribution': 'normal', 'sigma': 0.03},
]


def write_campaign(folder, runs, dt):
    """Write the benchmark's campaign file into ``folder``; return its path."""
    spec = {'name': 'Skylab docking benchmark', 'model': os.path.join(ROOT, 'config',
                                                                      'skylab.yaml'),
            'seed': 2026, 'samples': runs, 'duration': 100.0, 'dt': dt, 'damping': 0.005,
            'dispersions': DISPERSIONS,
            'cases': [{'name': 'dock', 'events': [
                {'time': 10.0, 'dock': 'Rescue_CSM', 'velocity': [-0.03, 0, 0, 0, 0, 0]}]}],
            'record': {'frequencies': 10, 'interface_loads': True}}
    path = os.path.join(folder, 'bench_campaign.yaml')
    with open(path, 'w') as handle:
        handle.write(dump(spec))
    return path


def main():
    """Run the benchmark and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--runs', type=int, default=1000, help='runs (default: 1000)')
    parser.add_argument('--rounds', type=int, default=4,
                        help='interleaved rounds (default: 4, of runs / 4 runs each)')
    parser.add_argument('--dt', type=float, default=0.01, help='step (s, default: 0.01)')
    args = parser.parse_args()
    n, rounds = args.runs, args.rounds
    print(machine())
    print(f'{time.strftime("%H:%M UTC", time.gmtime())}, load average before: '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    ways = ('loop', 'serial', 'w1', 'w2')
    wall = dict.fromkeys(ways, 0.0)
    start = dict.fromkeys(ways, 0.0)
    from distributed import Client, LocalCluster
    clients = {}
    for way, workers in (('w1', 1), ('w2', 2)):
        # One cluster per way for every round (as one campaign): started and timed here.
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        clients[way] = Client(cluster)
        start[way] = wall[way] = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as folder:
        campaign = load_campaign(write_campaign(folder, n, args.dt))
        print(f'{n} runs: Skylab, {len(campaign.dispersions)} dispersions '
              f'({", ".join(d.parameter for d in campaign.dispersions)}), a 100 s docking '
              f'at dt {args.dt:g} s, in {rounds} interleaved rounds')
        edges = [round(n * r / rounds) for r in range(rounds + 1)]
        for r in range(rounds):
            size = edges[r + 1] - edges[r]
            t0 = time.perf_counter()
            run_batch(campaign, range(edges[r], edges[r + 1]))
            wall['loop'] += time.perf_counter() - t0
            for way, options in (('serial', {'serial': True}), ('w1', {'client': clients['w1']}),
                                 ('w2', {'client': clients['w2']})):
                t0 = time.perf_counter()
                run_campaign(campaign, os.path.join(folder, way), resume=True, limit=size,
                             progress=False, **options)
                wall[way] += time.perf_counter() - t0
            print(f'  round {r + 1}: {" ".join(f"{w} {wall[w]:.1f} s" for w in ways)} '
                  f'(cumulated), load {os.getloadavg()[0]:.2f}', flush=True)
        tables = [open(os.path.join(folder, d, 'runs.csv'), 'rb').read()
                  for d in ('serial', 'w1', 'w2')]
        assert tables[0] == tables[1] == tables[2], 'the tables differ'
        assert tables[0].count(b'\n') == n + 1
    for client in clients.values():
        cluster = client.cluster
        client.close()
        cluster.close()
    print(f'load average after: {" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    per_run = wall['loop'] / n
    print('')
    print('| how | wall s | of which cluster start s | runs/s (without the start) | '
          's per run |')
    print('| --- | ---: | ---: | ---: | ---: |')
    labels = {'loop': 'one loop, no Dask (computation only)',
              'serial': 'discus campaign --serial (table streamed)',
              'w1': 'LocalCluster, 1 worker', 'w2': 'LocalCluster, 2 workers'}
    for way in ways:
        runs_s = wall[way] - start[way]
        print(f'| {labels[way]} | {wall[way]:.1f} | '
              f'{start[way]:.1f} | {n / runs_s:.2f} | {runs_s / n:.4f} |'
              if way.startswith('w') else
              f'| {labels[way]} | {wall[way]:.1f} | - | {n / runs_s:.2f} | {runs_s / n:.4f} |')
    t1 = (wall['w1'] - start['w1']) / n
    t2 = (wall['w2'] - start['w2']) / n
    overhead = t1 - per_run
    print('')
    print(f'Dask overhead per run (1 worker against the loop, the cluster start left out): '
          f'{1e3 * overhead:.1f} ms ({100 * overhead / per_run:.1f} % of a run); 2 workers: '
          f'speed-up {t1 / t2:.2f} over 1 worker. Cluster start: {start["w1"]:.1f} s '
          f'(1 worker), {start["w2"]:.1f} s (2 workers).')
    print('')
    print('Projection: T(N) = start + n (t_run + overhead) / N, from the 1-worker figures')
    print('| workers N | 1,000 runs s | 100,000 runs s |')
    print('| ---: | ---: | ---: |')
    cost = per_run + overhead
    boot = start['w2']
    for workers in (1, 2, 8, 32, 128, 512):
        print(f'| {workers} | {boot + 1000 * cost / workers:.1f} | '
              f'{boot + 100000 * cost / workers:.0f} |')


if __name__ == '__main__':
    main()
