"""
Benchmark: load, assemble and solve station models of growing size (issue 2).

Prints, side by side in one run, the time to read the YAML file, assemble and
solve the lowest 100 elastic modes for the packaged example, a 100-DOF model,
and synthetic stations of about 1,000, 5,000 and 20,000 DOF, with the dense
LAPACK solver on the same matrices as baseline where it fits, then the whole
``discus modes --count 100`` command on the 20,000-DOF file (wall time and peak
memory). Run: ``python benchmarks/bench_modes.py``.
"""

import os
from pathlib import Path
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from discus_ros.core.inputs import config_file
from discus_ros.core.model import load_model
from discus_ros.core.modes import assemble, solve_modes
import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic import synthetic_station  # noqa: E402, I100

DENSE_BASELINE_MAX = 5000


def timed(fn, repeat=1):
    """Return (median seconds, last result) of ``repeat`` calls."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def cpu_name():
    """Return the CPU model name."""
    try:
        for line in open('/proc/cpuinfo'):
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def bench(path, label, count=100, repeat=1):
    """Time load, assemble, solve (and dense baseline) for one model file."""
    t_load, station = timed(lambda: load_model(path), repeat)
    t_asm, system = timed(lambda: assemble(station), repeat)
    t_solve, result = timed(lambda: solve_modes(system, count=count), repeat)
    t_desc, _ = timed(lambda: result.descriptions(), 1)
    dense = '-'
    err = '-'
    if result.method == 'sparse' and system.dof <= DENSE_BASELINE_MAX:
        t_dense, ref = timed(lambda: solve_modes(system, count=count, method='dense'))
        dense = f'{t_dense:8.3f}'
        rel = np.abs(ref.frequencies_hz - result.frequencies_hz) / ref.frequencies_hz
        err = f'{np.max(rel):.1e}'
    total = t_load + t_asm + t_solve + t_desc
    print(f'{label:<26} {system.dof:>6} {result.method:>6} {t_load:8.3f} {t_asm:8.3f} '
          f'{t_solve:8.3f} {t_desc:8.3f} {total:8.3f} {dense:>8} {err:>8}', flush=True)


def main():
    """Run the benchmark and print the table."""
    print(f'# {time.strftime("%Y-%m-%d")}, {cpu_name()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, numpy {np.__version__}')
    tmp = Path(tempfile.mkdtemp(prefix='discus-bench-'))
    files = {}
    for dof in (100, 1000, 5000, 20000):
        data = synthetic_station(dof, modes_per_appendage=24 if dof > 100 else 8)
        files[dof] = tmp / f'synthetic_{dof}.yaml'
        with open(files[dof], 'w') as handle:
            yaml.dump(data, handle, Dumper=getattr(yaml, 'CSafeDumper', yaml.SafeDumper))

    # The whole command first, while this process is small: a child's peak RSS counts the
    # pages it shares with its parent after fork.
    cmd = [sys.executable, '-m', 'discus_ros.cli', 'modes', str(files[20000]), '--count', '100']
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    status = 'ok' if proc.returncode == 0 else f'FAILED: {proc.stderr.strip()}'

    print(f'{"model":<26} {"DOF":>6} {"solver":>6} {"load s":>8} {"asm s":>8} {"solve s":>8} '
          f'{"names s":>8} {"total s":>8} {"dense s":>8} {"max rel":>8}')
    bench(config_file('example_station.yaml'), 'example_station.yaml', repeat=20)
    for dof, path in files.items():
        bench(path, f'synthetic {dof} ({path.stat().st_size / 1e6:.1f} MB)',
              repeat=20 if dof <= 100 else 1)
    print('(dense s: LAPACK eigh on the same M, K as baseline; max rel: largest relative '
          'frequency difference sparse vs dense; names s: energy split and descriptions)')
    print(f'\ndiscus modes --count 100 on the 20,000-DOF file: {wall:.2f} s wall, '
          f'peak RSS {rss:.0f} MiB ({status})')


if __name__ == '__main__':
    main()
