"""
Simulations and scenarios sized by a count: memory that does not grow per step, counts checked.

``discus simulate`` kept about 0.9 kB per integration step (1e8 steps, below the 1e9 cap,
ended in MemoryError), a 1e7-row wrench history took 5 GB to read and a scenario of 1e6
events several. Here: a run's traced peak memory does not depend on its number of steps
(measured with ``tracemalloc``, with and without a streaming sink); a history is read into
one array after its memory is checked; the events of a scenario, the parse of its file and a
run's bag messages are counted and checked before anything of that size is allocated; each
class of bad count or size is a table of inputs with its one-line refusal.
"""

import re
import tracemalloc

from discus_ros.cli import main as cli_main
from discus_ros.core.errors import DiscusError, InputError, ModelError
from discus_ros.core.inputs import memory
from discus_ros.core.model import load_model
from discus_ros.core.scenario import (check_run_memory, file as scenario_file, load_scenario,
                                      read_history, run_memory_bytes, run_scenario,
                                      scenario_from_dict)
from discus_ros.core.scenario.run import _grid_times
import numpy as np
import pytest
from response_reference import EXAMPLE
import yaml


@pytest.fixture(scope='module')
def station():
    return load_model(EXAMPLE)


def push(until=None):
    """Return a scenario of one constant wrench at the docking port (until ``until``)."""
    body = {'frame': 'docking_port', 'value': [500.0, 0, 0, 0, 0, 20.0]}
    if until is not None:
        body['until'] = until
    return scenario_from_dict({'events': [{'time': 0.0, 'wrench': body}]})


def traced_peak(call):
    """Return (result, peak traced bytes) of ``call()``."""
    tracemalloc.start()
    try:
        result = call()
        return result, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


class _Count:
    """A sink that counts the samples it is given (and keeps nothing)."""

    def __init__(self):
        self.samples = 0

    def __call__(self, model, result):
        self.samples += len(result.times)


@pytest.mark.parametrize('sink', [None, 'count'])
def test_a_run_keeps_nothing_per_step(station, sink):
    # 40 times the steps, the same peak within 256 kB (before: 0.43 kB a step on this model,
    # 8.4 MB more for the longer run).
    dt = 0.01
    run_scenario(station, push(), 1.0, dt)               # the model's caches built
    peaks = {}
    for steps in (500, 20000):
        counter = _Count() if sink else None
        result, peaks[steps] = traced_peak(lambda: run_scenario(
            station, push(until=2.0), steps * dt, dt, sink=counter, poses=bool(sink)))
        assert result.simulator.time == pytest.approx(steps * dt)
        if counter:
            assert counter.samples == steps
    assert peaks[20000] - peaks[500] < 256 * 1024, peaks


def test_peaks_without_a_sink_are_those_of_every_step(station):
    # Without a sink nothing is recorded; the peaks are still over every step: the same
    # numbers as a run whose samples all go to a sink.
    kept = []
    free = run_scenario(station, push(until=0.37), 3.0, 0.01)
    sunk = run_scenario(station, push(until=0.37), 3.0, 0.01,
                        sink=lambda model, rec: kept.append(rec.interface_loads.copy()),
                        poses=False)
    assert free.load_peaks.keys() == sunk.load_peaks.keys()
    for child in free.load_peaks:
        assert np.array_equal(free.load_peaks[child][0], sunk.load_peaks[child][0])
        assert np.array_equal(free.load_peaks[child][1], sunk.load_peaks[child][1])
    # And against the recorded samples themselves (the peak of |load| over the grid).
    loads = np.concatenate(kept)
    k = sunk.interface_names.index('Lab')
    assert np.array_equal(np.abs(loads[:, k]).max(axis=0), free.load_peaks['Lab'][0])


@pytest.mark.parametrize('t0, t1, dt', [(0.0, 1.0, 0.1), (0.05, 0.35, 0.1), (0.3, 0.3, 0.1),
                                        (0.31, 0.39, 0.1), (2.0, 1e6, 1.0), (1.0, 1.0 + 3e-10,
                                                                             1e-10)])
def test_the_output_grid_is_the_times_k_dt(t0, t1, dt):
    grid = _grid_times(t0, t1, dt)
    first = int(np.floor(t0 / dt + 1e-9)) + 1
    last = int(np.floor(t1 / dt + 1e-9))
    want = [k * dt for k in range(first, last + 1)]
    assert len(grid) == len(want) and bool(grid) == bool(want)
    if want:
        assert (grid[0], grid[-1]) == (want[0], want[-1])
        if len(want) < 100:
            assert list(grid) == want
    with pytest.raises(IndexError):
        grid[len(want)]


# ----------------------------------------------------------------------------- histories

GOOD_HEADER = 'time,fx,fy,fz,mx,my,mz\n'
HISTORY_CASES = [
    (GOOD_HEADER + '0,1,2,3,4,5,6\n\n# a comment\n1,1,2,3,4,5,x\n',
     r'line 5: expected 7 numbers, got .1,1,2,3,4,5,x.'),
    (GOOD_HEADER + '0,1,2,3,4,5\n1,1,2,3,4,5,6\n', r'line 2: expected 7 finite numbers'),
    (GOOD_HEADER + '0,1,2,3,4,5,nan\n1,1,2,3,4,5,6\n', r'line 2: expected 7 finite numbers'),
    (GOOD_HEADER + '0,1,2,3,4,5,6\n# c\n\n0,1,2,3,4,5,6\n', r'line 5: times must increase'),
    (GOOD_HEADER + '-1,1,2,3,4,5,6\n1,1,2,3,4,5,6\n', r'line 2: times are counted from the '
                                                      r'event time and must be >= 0'),
    (GOOD_HEADER + '0,1,2,3,4,5,6\n', r'a history needs at least 2 samples'),
    ('# nothing\n\n', r'empty wrench history'),
    ('t,fx\n0,1\n', r"expected the header time,fx,fy,fz,mx,my,mz, got 't,fx'"),
    ('x' * 5000 + '\n', r"got 'x{77}\.\.\.'"),
    (GOOD_HEADER + '0,1,2,3,4,5,6\x00\n', r'not a text file \(a NUL byte at offset 36'),
    (GOOD_HEADER + '0,' + '9' * 5000 + ',2,3,4,5,6\n', r'line 2: expected 7 finite numbers'),
]


@pytest.mark.parametrize('text, message', HISTORY_CASES,
                         ids=[f'history-{k}' for k in range(len(HISTORY_CASES))])
def test_bad_histories_name_the_file_line(tmp_path, text, message):
    path = tmp_path / 'h.csv'
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        read_history(str(path))
    got = str(info.value)
    assert '\n' not in got and got.startswith(f'{path}: '), got
    assert re.search(message, got), got


def test_a_history_reads_back_exactly(tmp_path):
    rng = np.random.default_rng(5)
    times = np.cumsum(rng.uniform(0.001, 0.1, 300))
    values = rng.normal(0.0, 1e3, (300, 6))
    path = tmp_path / 'h.csv'
    path.write_text('# made here\n' + GOOD_HEADER + ''.join(
        ('\n' if k % 50 == 0 else '') + ','.join(repr(float(v)) for v in [t, *row]) + '\n'
        for k, (t, row) in enumerate(zip(times, values))))
    got_t, got_v = read_history(str(path))
    assert np.array_equal(got_t, times) and np.array_equal(got_v, values)


def test_history_sample_cap_and_memory(tmp_path, monkeypatch):
    path = tmp_path / 'h.csv'
    path.write_text(GOOD_HEADER + ''.join(f'{k},1,0,0,0,0,0\n' for k in range(100)))
    assert len(read_history(str(path))[0]) == 100
    monkeypatch.setattr(scenario_file, 'MAX_HISTORY_SAMPLES', 99)
    with pytest.raises(ModelError, match=r'more than 99 samples$'):
        read_history(str(path))
    monkeypatch.undo()
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 10_000)
    with pytest.raises(ModelError, match=r'h\.csv: a wrench history of 102 lines needs about '
                                         r'.* of memory, 7.81 KiB available; a history with '
                                         r'fewer samples'):
        read_history(str(path))


def test_reading_a_long_history_takes_its_array_not_lists(tmp_path):
    # 200,000 rows: the traced peak per row within HISTORY_BYTES_PER_ROW (before: 506 B).
    path = tmp_path / 'h.csv'
    rows = 200_000
    path.write_text(GOOD_HEADER + ''.join(f'{k * 0.01!r},{k % 7},0,0,0,0,1.5\n'
                                          for k in range(rows)))
    (times, values), peak = traced_peak(lambda: read_history(str(path)))
    assert times.shape == (rows,) and values[3, 0] == 3.0 and values[-1, 5] == 1.5
    assert peak / rows < scenario_file.HISTORY_BYTES_PER_ROW, peak / rows


# ----------------------------------------------------------------------------- events

def test_events_are_capped(monkeypatch):
    events = [{'time': 0.1 * k, 'wrench': {'frame': 'Core', 'value': [k, 0, 0, 0, 0, 0]}}
              for k in range(11)]
    assert len(scenario_from_dict({'events': events}).events) == 11
    monkeypatch.setattr(scenario_file, 'MAX_EVENTS', 10)
    with pytest.raises(ModelError, match=r"field 'events': 11 events, more than 10 \(a dense "
                                         r'time series is a wrench history file'):
        scenario_from_dict({'events': events}, 's.yaml')


def test_a_scenario_file_larger_than_events_need_is_not_parsed(tmp_path, monkeypatch):
    path = tmp_path / 's.yaml'
    path.write_text('events:\n' + ''.join(
        f'- {{time: {k}, wrench: {{frame: Core, value: [1, 0, 0, 0, 0, 0]}}}}\n'
        for k in range(3000)))
    assert len(load_scenario(str(path)).events) == 3000
    monkeypatch.setattr(scenario_file, 'MAX_EVENT_FILE_BYTES', 100_000)
    (_, peak) = traced_peak(lambda: pytest.raises(ModelError, load_scenario, str(path)))
    with pytest.raises(ModelError, match=r'^.*s\.yaml: scenario file of 1\d\d KiB is larger '
                                         r'than 97.7 KiB \(at most 100000 events take far '
                                         r'less; a dense time series is a wrench history '
                                         r'file\)$'):
        load_scenario(str(path))
    assert peak < 100_000                       # refused from its size: nothing read


def test_the_parse_of_a_scenario_file_is_checked_before_it_runs(tmp_path, monkeypatch):
    path = tmp_path / 's.yaml'
    path.write_text(yaml.safe_dump({'events': [
        {'time': 0.1 * k, 'wrench': {'frame': 'Core', 'value': [k, 0, 0, 0, 0, 0]}}
        for k in range(200)]}))
    assert len(load_scenario(str(path)).events) == 200
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 100_000)
    with pytest.raises(ModelError) as info:
        load_scenario(str(path))
    text = str(info.value)
    assert text.startswith(f'{path}: parsing the scenario file (') and 'of memory' in text
    assert text.endswith('fewer events (a dense time series is a wrench history file)')


def history_scenario(tmp_path, interpolation, samples=1000, step=0.1):
    """Return a scenario of one history of ``samples`` samples ``step`` apart."""
    path = tmp_path / 'h.csv'
    path.write_text(GOOD_HEADER + ''.join(f'{k * step!r},1,0,0,0,0,0\n'
                                          for k in range(samples)))
    return scenario_from_dict({'events': [{'time': 1.0, 'wrench': {
        'frame': 'Core', 'file': str(path), 'interpolation': interpolation}}]}, 'run.yaml')


@pytest.mark.parametrize('interpolation', ['linear', 'held'])
def test_run_memory_counts_events_samples_and_bag_messages(tmp_path, interpolation):
    scenario = history_scenario(tmp_path, interpolation)
    # Independent count: 1 event, 1000 samples in [1, 101) s; the bag: 2 + 1000 messages,
    # and a linear history one per step of 0.01 s over its 99.9 s.
    need, messages = run_memory_bytes(scenario, 200.0, 0.01, bag=True)
    steps = int(99.9 / 0.01) + 1 if interpolation == 'linear' else 0
    assert messages == 2 + 1000 + steps
    assert need == (scenario_file.RUN_BYTES_PER_EVENT + 1000 * scenario_file.RUN_BYTES_PER_SAMPLE
                    + messages * scenario_file.BAG_BYTES_PER_WRENCH)
    # Cut by the duration: samples up to 51 s only.
    assert run_memory_bytes(scenario, 51.0)[0] == (scenario_file.RUN_BYTES_PER_EVENT + 501
                                                   * scenario_file.RUN_BYTES_PER_SAMPLE)


def test_a_run_that_does_not_fit_names_what_reduces_it(tmp_path, monkeypatch):
    scenario = history_scenario(tmp_path, 'linear')
    check_run_memory(scenario, 200.0, 1e-5, bag=True)             # fits here: 4 GB or so
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 2 ** 30)
    with pytest.raises(InputError, match=r'^run\.yaml: a run of 1 events and 1000 history '
                                         r'samples with 99910\d\d wrench messages for the bag '
                                         r'needs about .* of memory, 819 MiB available; fewer '
                                         r'events or history samples; for --bag a larger --dt '
                                         r'or interpolation: held'):
        check_run_memory(scenario, 200.0, 1e-5, bag=True)
    check_run_memory(scenario, 200.0, 1e-5, bag=False)             # no bag: a few MB


# ----------------------------------------------------------------------------- command line

def write_yaml(tmp_path, name, data):
    """Write a YAML file; return its path."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


SIMULATE_CASES = [
    # (arguments after the model, message)
    (['--duration', '1e308', '--dt', '1e-308'], r'--duration 1e308 / --dt 1e-308: inf steps, '
                                                r'more than 1e\+09'),
    (['--duration', '1e9', '--dt', '1e-6'], r'1e\+15 steps, more than 1e\+09'),
    (['--duration', '1e300', '--dt', '1e-300'], r'inf steps'),
    (['--duration', '1e-300', '--dt', '1e300', '--json'], None),        # 0 steps: fine
    (['--duration', 'nan'], r'--duration: not a finite number'),
    (['--duration', '1', '--dt', '-1'], r'--dt: must be > 0'),
    (['--duration', '1', '--articulation-step', 'inf'], r'--articulation-step: not a finite'),
]


@pytest.mark.parametrize('args, message', SIMULATE_CASES,
                         ids=[f'simulate-{k}' for k in range(len(SIMULATE_CASES))])
def test_simulate_counts_in_one_line(capsys, args, message):
    rc = cli_main(['simulate', EXAMPLE, '--wrench', 'Core=1,0,0,0,0,0', *args])
    captured = capsys.readouterr()
    if message is None:
        assert rc == 0, captured.err
        return
    err = captured.err.strip().splitlines()
    assert rc == 2 and captured.out == '' and len(err) == 1, err
    assert re.search(message, err[0]), err[0]


def test_simulate_refuses_a_bag_of_a_long_linear_history(tmp_path, capsys, monkeypatch):
    scenario = tmp_path / 'run.yaml'
    history_scenario(tmp_path, 'linear')
    scenario.write_text(yaml.safe_dump({'events': [{'time': 1.0, 'wrench': {
        'frame': 'Core', 'file': 'h.csv'}}]}))
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 2 ** 30)
    rc = cli_main(['simulate', EXAMPLE, '--scenario', str(scenario), '--duration', '200',
                   '--dt', '1e-5', '--bag', str(tmp_path / 'bag')])
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert rc == 2 and captured.out == '' and len(err) == 1, err
    assert 'for --bag a larger --dt or interpolation: held' in err[0]
    assert not (tmp_path / 'bag').exists()


def test_simulate_says_the_files_were_streamed(tmp_path, capsys):
    csv = tmp_path / 'out.csv'
    rc = cli_main(['simulate', EXAMPLE, '--wrench', 'Core=1,0,0,0,0,0', '--duration', '1',
                   '--csv', str(csv), '--every', '10'])
    out = capsys.readouterr().out
    assert rc == 0
    rows = csv.read_text().splitlines()
    assert len(rows) == 11                              # the header and t = 0.1, ..., 1.0
    assert out.splitlines()[-1] == f'wrote {csv} (10 rows, every 10 steps, streamed)'


def test_scenario_file_errors_are_discus_errors(tmp_path):
    assert issubclass(ModelError, DiscusError) and issubclass(InputError, DiscusError)
