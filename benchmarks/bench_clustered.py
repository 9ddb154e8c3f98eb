"""
Benchmark: clustered spectra and big models, today's path against the path before (issue 16).

Stations (``benchmarks/synthetic.py``, written with the package's YAML writer, no aliases):

* clustered 20k: 40 modules carrying 600 identical 32-mode beams (19,440 DOF; the lowest
  100 modes lie in a cluster of about 600 near-equal frequencies);
* identical modules 20k: the same beams on 40 identical bays in arms around the core;
* unclustered 20k: the synthetic family of issue 2 (random tree, 24-mode appendages, half
  in identical pairs);
* 100k: 200 modules and 3,000 appendages of 32 modes (97,200 DOF), lowest 200 modes,
  unclustered and clustered;
* 1M (``--million``): 1,000 modules and 30,000 appendages of 32 modes (966,000 DOF), lowest
  200 modes, unclustered and clustered (files of 163 and 188 MB; writing them takes minutes).

For each, ``discus modes FILE --count N --json`` runs in a fresh process, alternately with
the package as it is and with the package of a baseline commit (default: the commit before
issue 16, extracted with ``git archive``), best and median of ``--repeat`` runs, with the
peak RSS of each process (its own VmHWM at exit) and the load average before each
run. A second table
times the phases in-process (load, assemble, solve, names, JSON) for both trees.

Run: ``. .venv/bin/activate && python benchmarks/bench_clustered.py [--repeat 3] [--quick]``.
"""

import argparse
import json
import os
from pathlib import Path
import platform
import statistics
import subprocess
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from discus_ros.core.inputs import dump  # noqa: E402
from synthetic import clustered_station, synthetic_station  # noqa: E402

#: The commit before issue 16 (the single-shift Lanczos path, the general YAML loader).
BASELINE = '7b7a52b'

#: In-process phases, run with the tree on PYTHONPATH (old or new): prints one JSON line.
PHASES = r"""
import io, json, os, sys, time
t0 = time.perf_counter()
from discus_ros.core.modes.assembly import assemble
from discus_ros.core.model import load_model
from discus_ros.core.modes import solve_modes
t1 = time.perf_counter()
station = load_model(sys.argv[1])
t2 = time.perf_counter()
system = assemble(station)
t3 = time.perf_counter()
result = solve_modes(system, count=int(sys.argv[2]))
t4 = time.perf_counter()
try:
    from discus_ros.core.modes.json_text import Shares, write_json  # as the CLI writes them
    doc = result.to_dict(shares=Shares)
except ImportError:
    Shares = write_json = None
    doc = result.to_dict()
t5 = time.perf_counter()
out = io.StringIO()
if write_json is None:
    try:
        from discus_ros.commands.modes import write_json
    except ImportError:
        write_json = None
if write_json is not None:
    write_json(doc, out)
else:
    out.write(json.dumps(doc, indent=2, allow_nan=False))
t6 = time.perf_counter()
print(json.dumps({'import': t1 - t0, 'load': t2 - t1, 'assemble': t3 - t2, 'solve': t4 - t3,
                  'names': t5 - t4, 'json': t6 - t5, 'json_mb': len(out.getvalue()) / 1e6,
                  'details': getattr(result, 'details', None) or {},
                  'top_hz': float(result.frequencies_hz[-1]),
                  'rss_mib': [int(line.split()[1]) for line in open('/proc/self/status')
                              if line.startswith('VmHWM:')][0] / 1024}))
"""


def machine():
    """Return a one-line description of this machine and the software."""
    import numpy
    import scipy
    cpu = platform.processor() or 'unknown'
    try:
        for line in open('/proc/cpuinfo'):
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return (f'{time.strftime("%Y-%m-%d %H:%M %Z")}, {cpu}, {os.cpu_count()} cores, Python '
            f'{platform.python_version()}, numpy {numpy.__version__}, scipy {scipy.__version__}')


def load():
    """Return the 1-minute load average."""
    return os.getloadavg()[0]


def baseline_tree(commit, where, paths=('discus_ros',)):
    """Extract ``paths`` (the package) of ``commit`` into ``where``; return the directory."""
    target = Path(where) / f'baseline-{commit}'
    target.mkdir()
    archive = subprocess.run(['git', '-C', str(ROOT), 'archive', commit, *paths],
                             check=True, capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', str(target)], input=archive, check=True)
    return target


#: ``python -m discus_ros.cli ...`` that reports its own peak RSS at exit: VmHWM of
#: /proc/self/status (a child's rusage from wait4 counts the pages of this big process it
#: was forked from, and so does its own ru_maxrss after exec: Linux carries the high-water
#: mark over exec).
COMMAND = (
    'import atexit, runpy, sys\n'
    'def peak():\n'
    '    for line in open("/proc/self/status"):\n'
    '        if line.startswith("VmHWM:"):\n'
    '            return int(line.split()[1])\n'
    'atexit.register(lambda: sys.stderr.write("\\nMAXRSS_KIB %d\\n" % peak()))\n'
    'sys.argv = ["discus"] + sys.argv[1:]\n'
    'runpy.run_module("discus_ros.cli", run_name="__main__")\n')


def run_command(tree, path, count, timeout):
    """Run ``discus modes PATH --count N --json`` with ``tree``; return (s, MiB, ok)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, '-c', COMMAND, 'modes', str(path), '--count', str(count), '--json']
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, env=env, cwd=str(tree), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, None, False
    wall = time.perf_counter() - t0
    rss = [line.split()[1] for line in proc.stderr.splitlines()
           if line.startswith('MAXRSS_KIB')]
    return wall, int(rss[-1]) / 1024 if rss else None, proc.returncode == 0


def run_phases(tree, path, count, timeout):
    """Return the in-process phase times of ``tree`` (dict), or None on failure."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    try:
        proc = subprocess.run([sys.executable, '-c', PHASES, str(path), str(count)], env=env,
                              cwd=str(tree), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None
    if proc.returncode:
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def stations(quick, million=False):
    """Yield (label, data, count) of the benchmark stations."""
    yield 'clustered 20k (600 identical beams)', clustered_station(40, 600, 32), 100
    yield ('identical modules 20k', clustered_station(40, 600, 32, identical_modules=True),
           100)
    yield 'unclustered 20k (issue 2 family)', synthetic_station(20000), 100
    if not quick:
        yield ('unclustered 100k', synthetic_station(97200, modes_per_appendage=32,
                                                     n_modules=200), 200)
        yield 'clustered 100k (3,000 identical beams)', clustered_station(200, 3000, 32), 200
    if million:
        yield ('unclustered 1M', synthetic_station(966000, modes_per_appendage=32,
                                                   n_modules=1000), 200)
        yield ('clustered 1M (30,000 identical beams)', clustered_station(1000, 30000, 32),
               200)


def main():
    """Write the stations, run both trees alternately and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--baseline', default=BASELINE)
    parser.add_argument('--quick', action='store_true', help='20k stations only')
    parser.add_argument('--repeat-big', type=int, default=1,
                        help='runs of each 100k station (the path before takes minutes)')
    parser.add_argument('--only', help='run only the stations whose label contains this')
    parser.add_argument('--timeout', type=float, default=900.0)
    parser.add_argument('--million', action='store_true',
                        help='also the 1M-DOF stations (about 6 GiB each run)')
    args = parser.parse_args()
    print(f'# {machine()}; load average at start {load():.2f}', flush=True)
    tmp = Path(tempfile.mkdtemp(prefix='discus-clustered-'))
    trees = {'before': baseline_tree(args.baseline, tmp), 'now': ROOT}
    files = []
    for label, data, count in stations(args.quick, args.million):
        if args.only and args.only not in label:
            continue
        path = tmp / (label.split(' (')[0].replace(' ', '_') + '.yaml')
        path.write_text(dump(data))
        dof = 6 * len(data['modules']) + sum(len(a['modes']['frequencies_hz'])
                                             for a in data['appendages'])
        files.append((label, path, count, dof))
    print('\nWhole command `discus modes FILE --count N --json` (best / median of '
          f'{args.repeat}, {args.repeat_big} for a 100k station, alternated; peak RSS of the '
          'process):\n')
    print('| model | DOF | N | MB | before s | now s | before MiB | now MiB | load |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for label, path, count, dof in files:
        times = {'before': [], 'now': []}
        rss = {'before': [], 'now': []}
        loads = []
        for _ in range(args.repeat if dof < 50000 else args.repeat_big):
            for name, tree in trees.items():
                loads.append(load())
                wall, mib, ok = run_command(tree, path, count, args.timeout)
                if ok:
                    times[name].append(wall)
                    rss[name].append(mib or 0.0)

        def cell(values):
            if not values:
                return 'failed'
            return f'{min(values):.2f} / {statistics.median(values):.2f}'

        phases = {name: run_phases(tree, path, count, args.timeout)
                  for name, tree in trees.items()}
        print(f'| {label} | {dof:,} | {count} | {path.stat().st_size / 1e6:.1f} | '
              f'{cell(times["before"])} | {cell(times["now"])} | '
              f'{max(rss["before"], default=0):.0f} | {max(rss["now"], default=0):.0f} | '
              f'{min(loads):.1f}-{max(loads):.1f} |', flush=True)
        for name, ph in phases.items():
            if ph is None:
                print(f'|   phases {name}: failed or timed out |')
                continue
            print(f'|   phases {name}: import {ph["import"]:.2f}, load {ph["load"]:.2f}, '
                  f'assemble {ph["assemble"]:.2f}, solve {ph["solve"]:.2f}, names '
                  f'{ph["names"]:.2f}, JSON {ph["json"]:.2f} ({ph["json_mb"]:.1f} MB), '
                  f'highest {ph["top_hz"]:.6f} Hz, {ph["details"]} |', flush=True)
    print(f'\nload average at the end {load():.2f}')


if __name__ == '__main__':
    main()
