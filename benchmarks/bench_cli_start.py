"""
Benchmark: the command line's start, whole processes (issue 28, point 4).

Each command is a fresh process timed from its start to its exit; the commands (and, with
``--before TREE``, the same commands of another tree of the package, e.g. a clone of an
older commit) run in turn, round after round, so that the machine's load falls on all of
them alike. Two ways of starting Python:

* ``cached``: Python's bytecode cache as a user has it (the package's modules compiled once,
  by the warm-up run; ``PYTHONPYCACHEPREFIX`` puts the cache in a temporary directory, so
  the trees are not written to);
* ``compiled``: ``PYTHONDONTWRITEBYTECODE=1`` and no cache of the package's modules (a
  clean clone): every start compiles them from source, as in a shell that sets that
  variable.

The floor is ``python -c "import numpy, scipy.sparse, scipy.linalg"``: what any command
that assembles a station imports. Run it from a clone, on a quiet machine::

    python benchmarks/bench_cli_start.py --rounds 12 [--before /tmp/old-tree]

Prints the median (min-max) of every command and the ratio of the trees, round by round.
"""

import argparse
import os
from pathlib import Path
import platform
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
FLOOR = 'import numpy, scipy.sparse, scipy.linalg'


def commands(tree):
    """Return (label, argv) of the timed commands of the package in ``tree``."""
    cli = [sys.executable, '-m', 'discus_ros.cli']
    skylab = str(Path(tree) / 'config' / 'skylab.yaml')
    return [('discus modes --help', cli + ['modes', '--help']),
            ('discus modes skylab.yaml --json', cli + ['modes', skylab, '--json']),
            ('discus modes skylab.yaml (table)', cli + ['modes', skylab])]


def environment(tree, way, prefix):
    """Return the environment of a command of ``tree`` started the ``way`` way."""
    env = {k: v for k, v in os.environ.items()
           if k not in ('PYTHONDONTWRITEBYTECODE', 'PYTHONPYCACHEPREFIX')}
    env['PYTHONPATH'] = str(tree)
    if way == 'cached':
        env['PYTHONPYCACHEPREFIX'] = prefix
    else:
        env['PYTHONDONTWRITEBYTECODE'] = '1'
    return env


def wall(argv, env, cwd):
    """Return the wall time of one process (s)."""
    start = time.perf_counter()
    subprocess.run(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--rounds', type=int, default=12)
    parser.add_argument('--before', help='another tree of the package, timed beside this one')
    parser.add_argument('--ways', default='cached,compiled')
    args = parser.parse_args(argv)
    trees = [('now', ROOT)] + ([('before', Path(args.before).resolve())] if args.before else [])
    ways = args.ways.split(',')
    print(f'{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python '
          f'{platform.python_version()}, load {os.getloadavg()[0]:.2f}, '
          f'{time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}')
    with tempfile.TemporaryDirectory() as prefix, tempfile.TemporaryDirectory() as cwd:
        jobs = [('floor', 'cached', 'python -c "' + FLOOR + '"', [sys.executable, '-c', FLOOR],
                 environment(ROOT, 'cached', prefix))]
        for way in ways:
            for name, tree in trees:
                for label, cmd in commands(tree):
                    jobs.append((name, way, label, cmd, environment(tree, way, prefix)))
        for job in jobs:                       # warm-up: the cache written, files in memory
            wall(job[3], job[4], cwd)
        times = {i: [] for i in range(len(jobs))}
        for _ in range(args.rounds):
            for i, job in enumerate(jobs):
                times[i].append(wall(job[3], job[4], cwd))
        print(f'load {os.getloadavg()[0]:.2f} at the end; {args.rounds} rounds')
        print('| tree | start | command | median s | min-max |')
        print('| --- | --- | --- | ---: | ---: |')
        for i, (name, way, label, _, _) in enumerate(jobs):
            t = sorted(times[i])
            print(f'| {name} | {way} | `{label}` | {statistics.median(t):.3f} | '
                  f'{t[0]:.3f}-{t[-1]:.3f} |')
        if args.before:
            print('now / before, round by round (median, min-max):')
            for i, (name, way, label, _, _) in enumerate(jobs):
                if name != 'now':
                    continue
                j = next(k for k, job in enumerate(jobs)
                         if job[0] == 'before' and job[1] == way and job[2] == label)
                r = sorted(a / b for a, b in zip(times[i], times[j]))
                print(f'  {way} {label}: {statistics.median(r):.2f} ({r[0]:.2f}-{r[-1]:.2f})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
