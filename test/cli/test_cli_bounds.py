"""
Replay, plant and bode at the edge of their numbers, and bags that hold special files.

``discus replay --hold 1e-9`` or a bag whose one message is at 1e18 ns built a plan of
billions of messages (3.8 GB); ``--rate 1e-300`` and ``--hold 1e300`` overflowed; a FIFO as a
bag's ``metadata.yaml`` hung the reader; ``plant --discrete 1e300`` wrote NaN into B with exit
status 0; ``bode --points 1e9`` and ``--fmin 1e-300 --fmax 1e300`` ended in tracebacks. Each
class is a table of (arguments, message): exit status 2 and one line, no traceback. The
replay plan is generated as it is consumed: checked against the list the plan was before
(written out here) and for memory that does not grow with the bag's span.
"""

import os
import re
import subprocess
import sys
import threading
import tracemalloc

from discus_ros.cli import main as cli_main
from discus_ros.commands.replay import _wait_until, WAIT_PIECE_S
from discus_ros.core.errors import InputError
from discus_ros.history.replay import replay_plan
from discus_ros.recording import check_bag_files, read_wrenches
import numpy as np
import pytest
from repo_paths import EXAMPLE

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def discus(*args, timeout=120):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=timeout)


def one_line(proc, pattern):
    """Check exit status 2, one stderr line matching ``pattern``, no traceback."""
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, proc.stderr
    assert 'Traceback' not in proc.stderr
    assert re.search(pattern, err[0]), err[0]


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    """Record a short bag with ``discus simulate --bag``; return its directory."""
    path = tmp_path_factory.mktemp('bags') / 'run'
    assert cli_main(['simulate', EXAMPLE, '--wrench', 'Core=10,0,0,0,0,0', '--duration',
                     '0.2', '--bag', str(path), '--json']) == 0
    return path


# ----------------------------------------------------------------------------- replay

REPLAY_CASES = [
    (['--rate', '1e-300'], r'--rate 1e-300: must be from 1e-06 to 1e\+06 \(a speed factor\)'),
    (['--rate', '1e300'], r'--rate 1e\+300: must be from'),
    (['--rate', '1e-7'], r'--rate 1e-07: must be from'),
    (['--hold', '1e-9'], r'--hold 1e-09: must be 0 \(no republication\) or from 0.001 s'),
    (['--hold', '1e300'], r'--hold 1e\+300: must be 0'),
    (['--hold', '2e6'], r'--hold 2e\+06: must be 0'),
]


@pytest.mark.parametrize('args, message', REPLAY_CASES,
                         ids=[f'replay-{k}' for k in range(len(REPLAY_CASES))])
def test_replay_timing_options_in_one_line(bag, args, message):
    one_line(discus('replay', bag, '--wait', '0', *args), message)


@pytest.mark.parametrize('what', ['metadata.yaml', 'storage', 'extra'])
def test_a_special_file_in_a_bag_is_refused_without_blocking(tmp_path, bag, what):
    import shutil
    copy = tmp_path / 'bag'
    shutil.copytree(bag, copy)
    if what == 'metadata.yaml':
        target = copy / 'metadata.yaml'
    elif what == 'storage':
        target = next(p for p in copy.iterdir() if p.suffix == '.mcap')
    else:
        target = copy / 'x.mcap'
    if target.exists():
        target.unlink()
    os.mkfifo(target)
    done = {}

    def read():
        try:
            read_wrenches(str(copy))
        except InputError as exc:
            done['error'] = str(exc)

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    thread.join(30.0)
    assert not thread.is_alive(), 'a FIFO in the bag blocked the reader'
    assert done['error'] == (f'{copy}: cannot read the bag: {target}: not a regular file (a '
                             'FIFO (named pipe))')
    one_line(discus('replay', copy, '--wait', '0'), r'not a regular file \(a FIFO')


def test_bag_checks(tmp_path, bag):
    check_bag_files(bag)
    with pytest.raises(InputError, match=r'no such bag$'):
        check_bag_files(tmp_path / 'none')
    with pytest.raises(InputError, match=r'metadata.yaml: cannot read file: No such file'):
        check_bag_files(tmp_path)
    with pytest.raises(InputError, match=r'/dev/zero: not a regular file \(a character'):
        check_bag_files('/dev/zero')


def plan_as_a_list(messages, start_ns, end_ns, rate, hold_ns):
    """Return the plan as it was built before: every entry in one sorted list."""
    def offset(t):
        return int(round((t - start_ns) / rate))
    plan, by_frame, end = [], {}, offset(end_ns)
    for k, (t, frame, value) in enumerate(messages):
        plan.append((offset(t), 0, k, frame, np.asarray(value, dtype=float)))
        by_frame.setdefault(frame, []).append((offset(t), k))
    if hold_ns > 0:
        for frame, seq in by_frame.items():
            for j, (at, k) in enumerate(seq):
                value = plan[k][4]
                if not value.any():
                    continue
                until = seq[j + 1][0] if j + 1 < len(seq) else end + 1
                repeat = at + hold_ns
                while repeat < until and repeat <= end:
                    plan.append((repeat, 1, k, frame, value))
                    repeat += hold_ns
    plan.sort(key=lambda p: p[:3])
    return [(at, frame, value) for at, _, _, frame, value in plan]


@pytest.mark.parametrize('rate, hold_ns', [(1.0, 0), (1.0, 7_000_000), (2.5, 3_000_000),
                                           (0.5, 1_000_000)])
def test_the_generated_plan_is_the_sorted_list(rate, hold_ns):
    rng = np.random.default_rng(4)
    times = np.sort(rng.integers(0, 10 ** 9, 60))
    frames = rng.choice(['A', 'B', 'C'], 60)
    values = [np.zeros(6) if k % 5 == 0 else rng.normal(size=6) for k in range(60)]
    messages = [(int(t), str(f), v) for t, f, v in zip(times, frames, values)]
    start, end = int(times[0]), int(times[-1]) + 50_000_000
    got = list(replay_plan(messages, start, end, rate, hold_ns))
    want = plan_as_a_list(messages, start, end, rate, hold_ns)
    assert [(a, f) for a, f, _ in got] == [(a, f) for a, f, _ in want]
    assert all(np.array_equal(x, y) for (_, _, x), (_, _, y) in zip(got, want))


def test_a_plan_over_a_span_of_1e18_ns_takes_no_memory():
    # One message at 1e18 ns and a hold of 1 ms: 1e12 repetitions, none of them stored.
    messages = [(0, 'A', np.ones(6)), (10 ** 18, 'A', np.zeros(6))]
    tracemalloc.start()
    try:
        plan = iter(replay_plan(messages, 0, 10 ** 18, 1.0, 1_000_000))
        first = [next(plan) for _ in range(100_000)]
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert [a for a, _, _ in first[:3]] == [0, 1_000_000, 2_000_000]
    assert first[-1][0] == 99_999 * 1_000_000
    assert peak < 30 * 2 ** 20                  # the 100,000 entries kept here, 96 B each


class _Clock:
    """A clock that a waiting stop event moves forward by the time waited."""

    def __init__(self):
        self.now = 0
        self.waits = []

    def __call__(self):
        return self.now


class _Stop:
    def __init__(self, clock, stop_after=None):
        self.clock = clock
        self.stop_after = stop_after

    def wait(self, seconds):
        self.clock.waits.append(seconds)
        self.clock.now += int(seconds * 1e9)
        return self.stop_after is not None and len(self.clock.waits) >= self.stop_after

    def is_set(self):
        return False


def test_long_waits_are_cut_in_pieces():
    clock = _Clock()
    assert _wait_until(_Stop(clock), 10 ** 18, clock) is False       # 31.7 years
    assert max(clock.waits) <= WAIT_PIECE_S and clock.now >= 10 ** 18
    assert len(clock.waits) == pytest.approx(1e9 / WAIT_PIECE_S, abs=2)
    clock = _Clock()
    assert _wait_until(_Stop(clock, stop_after=3), 10 ** 30, clock) is True
    assert len(clock.waits) == 3


# ----------------------------------------------------------------------------- plant, bode

PLANT_CASES = [
    (['--discrete', '1e300'], r'--discrete 1e300: a sample time of at most 1e\+06 s'),
    (['--discrete', '1e150'], r'at most 1e\+06 s'),
    (['--discrete', 'inf'], r'--discrete: not a finite number'),
    (['--discrete', '-1'], r'--discrete: must be > 0'),
]


@pytest.mark.parametrize('args, message', PLANT_CASES,
                         ids=[f'plant-{k}' for k in range(len(PLANT_CASES))])
def test_plant_sample_time_in_one_line(tmp_path, args, message):
    out = tmp_path / 'p.npz'
    one_line(discus('plant', EXAMPLE, '--input', 'Core', '--output', 'load:Lab', *args, '-o',
                    out), message)
    assert not out.exists()


def test_a_discrete_plant_that_overflows_is_refused_in_the_core():
    from discus_ros.core.model import load_model
    from discus_ros.core.plant import plant
    p = plant(load_model(EXAMPLE), ['Core'], ['load:Lab'])
    assert np.isfinite(p.discretise(1e6).B).all()
    with pytest.raises(InputError, match=r'^sample time 1e\+300 s: the zero-order-hold plant '
                                         r'overflows \(not finite\)'):
        p.discretise(1e300)


BODE_CASES = [
    (['--fmin', '1e-300', '--fmax', '1e300'], r'--fmin 1e-300: must be from 1e-09 to 1e\+09 Hz'),
    (['--fmax', '1e300'], r'--fmax 1e\+300: must be from'),
    (['--fmin', '1e-10'], r'--fmin 1e-10: must be from'),
    (['--points', '1000000000'], r'--points 1000000000: at most 1e\+07'),
    (['--fmin', '10', '--fmax', '1'], r'--fmax 1 Hz must be above --fmin 10 Hz'),
]


@pytest.mark.parametrize('args, message', BODE_CASES,
                         ids=[f'bode-{k}' for k in range(len(BODE_CASES))])
def test_bode_range_and_points_in_one_line(tmp_path, args, message):
    one_line(discus('bode', EXAMPLE, '--input', 'Core', '--output', 'load:Lab:fx', *args,
                    '--csv', tmp_path / 'b.csv'), message)


def test_bode_points_memory_is_checked(tmp_path, capsys, monkeypatch):
    from discus_ros.core.inputs import memory
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 2 ** 20)
    rc = cli_main(['bode', EXAMPLE, '--input', 'Core', '--output', 'load:Lab:fx', '--points',
                   '100000', '--csv', str(tmp_path / 'b.csv')])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert re.search(r'a frequency response of 100000 points x 6 pairs needs about .* of '
                     r'memory, 819 KiB available; lower --points, or fewer --input/--output',
                     err[0]), err[0]


def test_bode_at_the_edges_of_its_range(tmp_path):
    proc = discus('bode', EXAMPLE, '--input', 'Core', '--output', 'load:Lab:fx', '--fmin',
                  '1e-9', '--fmax', '1e9', '--points', '200', '--csv', tmp_path / 'b.csv',
                  '-o', tmp_path / 'b.png')
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(tmp_path / 'b.csv', delimiter=',', skiprows=1)
    assert np.isfinite(data).all() and data[0, 0] == pytest.approx(1e-9)
