"""
Benchmark of the campaign engine against plain process pools running the same runs.

The campaign: config/skylab_campaign.yaml's kind (its seven dispersions, a 100 s capture of
the Rescue_CSM at dt 0.005 s, the lowest 10 frequencies, every interface's peaks, two pose
deflections) on a grid of 4 closing speeds x 2 miss velocities, 25 samples each: 8 cases,
200 runs (``--samples`` changes the count). Every way is a fresh process, timed from its
start to its exit (Python's start, the imports, reading the campaign, the pool or cluster,
the runs and the table), the way a user runs it:

* ``loop``: a script calling ``run_batch(campaign, [run])`` for each run;
* ``pool1``, ``pool2``: the same script with ``multiprocessing.Pool(N).starmap(run_batch,
  ...)`` (the default start method, the default chunks);
* ``dask1``, ``dask2``: ``discus campaign --workers N`` (a Dask LocalCluster);
* ``sched2``: ``discus campaign --scheduler ADDRESS`` on a ``dask scheduler`` with two
  ``dask worker ADDRESS --nthreads 1`` processes started (untimed) just before, fresh for
  every repetition (their imports on the first task are timed);
* ``schedt``: the same, started as docs/campaigns.md says for campaigns: the scheduler and
  the workers given config/dask_campaign.yaml (``DASK_CONFIG=...``: the local cluster's
  settings);
* with ``--baseline DIR`` (another source tree, e.g. ``git archive`` of an older commit),
  ``old1``, ``old2``: ``discus campaign --workers N`` of that tree.

The ways run one after the other, repeated (``--repeats``, default 3) in a rotated order so
that the load of a shared machine falls on all of them alike; the table gives the median wall
time, the range, and the ratios of the medians of per-repetition ratios (each ratio taken
within one repetition), and the CPU time of all the way's processes per run (user + system,
the dask workers' from their start: less dependent than the wall time on a shared machine's
load). Every table is checked equal to the loop's, byte for byte.

Run: ``. .venv/bin/activate && python benchmarks/bench_campaign_engine.py [--samples 25]``.
"""

import argparse
import csv
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

LABELS = {
    'loop': 'a loop calling run_batch',
    'pool1': 'multiprocessing.Pool(1) calling run_batch',
    'pool2': 'multiprocessing.Pool(2) calling run_batch',
    'dask1': '`discus campaign --workers 1` (Dask local)',
    'dask2': '`discus campaign --workers 2` (Dask local)',
    'sched2': '`discus campaign --scheduler`: dask scheduler + 2 dask workers',
    'schedt': '`discus campaign --scheduler`: the same, started as docs/campaigns.md says',
    'old1': '`discus campaign --workers 1`, baseline tree',
    'old2': '`discus campaign --workers 2`, baseline tree',
}


def write_campaign(folder, samples):
    """Write the benchmark's campaign (config/skylab_campaign.yaml's kind); return its path."""
    from discus_ros.core.inputs import dump, parse_yaml
    with open(os.path.join(ROOT, 'config', 'skylab_campaign.yaml')) as handle:
        data = parse_yaml(handle.read())
    data['model'] = os.path.join(ROOT, 'config', data['model'])
    data['samples'] = samples
    data['cases'][0]['grid']['speed'] = [0.02, 0.03, 0.04, 0.05]
    path = os.path.join(folder, 'campaign.yaml')
    with open(path, 'w') as handle:
        handle.write(dump(data))
    return path


def child(way, spec, out):
    """Run the campaign ``spec`` in this process as ``way`` (loop, pool1, pool2) into ``out``."""
    import multiprocessing
    from discus_ros.campaign.runner import run_batch
    from discus_ros.campaign.spec import load_campaign
    from discus_ros.campaign.table import format_value
    campaign = load_campaign(spec)
    runs = range(campaign.total_runs)
    if way == 'loop':
        rows = [row for run in runs for row in run_batch(campaign, [run])]
    else:
        with multiprocessing.Pool(int(way[-1])) as pool:
            rows = [row for rows in pool.starmap(run_batch, [(campaign, [r]) for r in runs])
                    for row in rows]
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, 'runs.csv'), 'w', newline='') as handle:
        writer = csv.writer(handle, lineterminator='\n')
        writer.writerow(campaign.columns)
        for row in rows:
            writer.writerow([format_value(v) for v in row])


def data_rows(path):
    """Return the data lines of a table (the header left out)."""
    with open(path, 'rb') as handle:
        return handle.read().split(b'\n', 1)[1]


class Cluster:
    """A ``dask scheduler`` and two ``dask worker`` processes (one thread each)."""

    def __init__(self, folder, env, tuned=False):
        self.procs = []
        if tuned:
            env = dict(env, DASK_CONFIG=os.path.join(ROOT, 'config', 'dask_campaign.yaml'))
        self.logs = []
        sched_file = os.path.join(folder, 'scheduler.json')
        if os.path.exists(sched_file):
            os.remove(sched_file)
        self._start([sys.executable, '-m', 'distributed.cli.dask_scheduler', '--no-dashboard',
                     '--host', '127.0.0.1', '--port', '0', '--scheduler-file', sched_file],
                    folder, env)
        deadline = time.monotonic() + 120
        self.address = None
        while self.address is None:
            assert time.monotonic() < deadline, 'no scheduler address'
            try:
                with open(sched_file) as handle:
                    self.address = json.load(handle)['address']
            except (OSError, ValueError, KeyError):
                time.sleep(0.1)
        for _ in range(2):
            self._start([sys.executable, '-m', 'distributed.cli.dask_worker', self.address,
                         '--nthreads', '1', '--no-dashboard'], folder, env)
        import distributed
        with distributed.Client(self.address, timeout='60s') as client:
            client.wait_for_workers(2, timeout=120)

    def _start(self, command, folder, env):
        log = open(os.path.join(folder, f'dask{len(self.procs)}.log'), 'w')
        self.logs.append(log)
        self.procs.append(subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                           env=env, cwd=folder))

    def close(self):
        """Stop the processes (workers first)."""
        for proc in reversed(self.procs):
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for log in self.logs:
            log.close()


def _children_cpu():
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def run_way(way, spec, folder, rep, baseline):
    """Run ``way`` once in a fresh process; return (wall s, CPU s of its processes, table)."""
    out = os.path.join(folder, f'{way}_{rep}')
    env = dict(os.environ)
    cluster = None
    if way in ('loop', 'pool1', 'pool2'):
        command = [sys.executable, os.path.abspath(__file__), '--child', way, spec, out]
        env['PYTHONPATH'] = ROOT
    else:
        tree = baseline if way.startswith('old') else ROOT
        env['PYTHONPATH'] = tree
        command = [sys.executable, '-m', 'discus_ros.cli', 'campaign', spec, '-o', out,
                   '--quiet']
        if way in ('sched2', 'schedt'):
            cluster = Cluster(folder, env, tuned=way == 'schedt')
            command += ['--scheduler', cluster.address]
        else:
            command += ['--workers', way[-1]]
    # The CPU time of every process it ran (the dask workers' own: from their start).
    cpu = _children_cpu()
    try:
        t0 = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=folder)
        wall = time.perf_counter() - t0
    finally:
        if cluster is not None:
            cluster.close()
    assert done.returncode == 0, f'{way}: {done.stderr[-2000:]}'
    return wall, _children_cpu() - cpu, os.path.join(out, 'runs.csv')


def main():
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--samples', type=int, default=25,
                        help='samples per case (8 cases; default 25: 200 runs)')
    parser.add_argument('--repeats', type=int, default=3, help='repetitions (default 3)')
    parser.add_argument('--ways', default='loop,pool1,pool2,dask1,dask2,sched2',
                        help='comma-separated ways (default: all but the baseline)')
    parser.add_argument('--baseline', help='another source tree: adds old1 and old2')
    parser.add_argument('--child', nargs=3, metavar=('WAY', 'SPEC', 'OUT'),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return
    from bench_response import machine
    ways = args.ways.split(',')
    if args.baseline:
        ways += ['old1', 'old2']
    print(machine())
    print(f'{time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, load average before: '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    walls = {way: [] for way in ways}
    cpus = {way: [] for way in ways}
    with tempfile.TemporaryDirectory() as folder:
        spec = write_campaign(folder, args.samples)
        runs = 8 * args.samples
        print(f'{runs} runs (8 cases x {args.samples} samples), {args.repeats} repetitions',
              flush=True)
        reference = None
        for rep in range(args.repeats):
            order = ways[rep % len(ways):] + ways[:rep % len(ways)]
            for way in order:
                wall, cpu, table = run_way(way, spec, folder, rep, args.baseline)
                rows = data_rows(table)
                if reference is None:
                    reference = rows
                assert rows == reference, f'{way}: the table differs'
                count = rows.count(b'\n')
                assert count == runs, f'{way}: {count} rows, not {runs}'
                walls[way].append(wall)
                cpus[way].append(cpu)
                print(f'  repetition {rep + 1}: {way} {wall:.1f} s, CPU {cpu:.1f} s, load '
                      f'{os.getloadavg()[0]:.2f}', flush=True)
    print(f'load average after: {" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    print('')

    def ratio(a, b):
        values = [x / y for x, y in zip(walls[a], walls[b])]
        return statistics.median(values), min(values), max(values)
    base = 'pool1' if 'pool1' in walls else ways[0]
    print(f'| runner | wall s, median | min-max | runs/s | wall / wall of {base} (median, '
          'range) | CPU s per run, median |')
    print('| --- | ---: | ---: | ---: | ---: | ---: |')
    for way in ways:
        med = statistics.median(walls[way])
        r = ratio(way, base)
        print(f'| {LABELS[way]} | {med:.1f} | {min(walls[way]):.1f}-{max(walls[way]):.1f} | '
              f'{runs / med:.2f} | {r[0]:.2f} ({r[1]:.2f}-{r[2]:.2f}) | '
              f'{statistics.median(cpus[way]) / runs:.3f} |')
    print('')
    pairs = [('pool2', 'pool1'), ('dask2', 'dask1'), ('sched2', 'dask1'), ('old2', 'old1'),
             ('dask1', 'pool1'), ('dask2', 'pool2'), ('sched2', 'pool2'), ('schedt', 'pool2'),
             ('dask1', 'old1'), ('dask2', 'old2')]
    print('| ratio (within each repetition) | median | range |')
    print('| --- | ---: | ---: |')
    for fast, slow in pairs:
        if fast in walls and slow in walls:
            r = ratio(slow, fast)
            print(f'| {fast} faster than {slow} (wall {slow} / wall {fast}) | {r[0]:.2f} | '
                  f'{r[1]:.2f}-{r[2]:.2f} |')


if __name__ == '__main__':
    main()
