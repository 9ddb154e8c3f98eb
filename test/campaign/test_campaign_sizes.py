"""
Campaigns sized by their grids, resumed from a table that may lie, and reported safely.

* A grid's cases are counted as a product before any is expanded: a grid of 10^8 points is
  refused with the traced peak memory of a small file (it was expanded first).
* ``--resume`` verifies every row of ``runs.csv``: each class of edited, duplicated,
  garbled or cut row is tried (a table of mutations); the resumed table must equal, byte for
  byte, the table of the same campaign run straight through (the independent reference), the
  bad rows go to ``runs.rejected.csv`` and each is one logged line with its reason (bounded).
* A FIFO as ``runs.csv`` or ``campaign.json`` is refused without blocking.
* ``campaign report``: a cell that is not a number is one line; cases whose names make the
  same or too long a file name (``a b`` and ``a_b``, 5,000 characters) get distinct pictures.
"""

import os
import re
import subprocess
import sys
import threading
import tracemalloc

from discus_ros.campaign.execution import run_campaign
from discus_ros.campaign.report import FILE_PART, file_parts, write_report
from discus_ros.campaign.spec import load_campaign, MAX_CASES
from discus_ros.campaign.table import MAX_PROBLEM_LINES, REJECTED
from discus_ros.core.errors import DiscusError, InputError, ModelError
from discus_ros.core.inputs import dump
import pytest
from repo_paths import EXAMPLE

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def small_campaign(tmp_path, name='camp.yaml', cases=None, samples=4, **extra):
    """Write a campaign of 2 cases x ``samples`` runs on the example station; return it."""
    spec = {'format_version': 1, 'model': EXAMPLE, 'seed': 5, 'samples': samples,
            'duration': 0.3, 'dt': 0.05,
            'dispersions': [{'parameter': 'stiffness:Lab', 'distribution': 'normal',
                             'sigma': 0.1}],
            'cases': cases or [
                {'name': 'push', 'events': [{'time': 0.0, 'wrench': {
                    'frame': 'docking_port', 'value': [100, 0, 0, 0, 0, 0]}}]},
                {'name': 'pull', 'events': [{'time': 0.0, 'wrench': {
                    'frame': 'docking_port', 'value': [-100, 0, 0, 0, 0, 0]}}]}],
            'record': {'frequencies': 2}}
    spec.update(extra)
    path = tmp_path / name
    path.write_text(dump(spec))
    return str(path)


# ----------------------------------------------------------------------------- grids

@pytest.mark.parametrize('sizes, samples, refused', [
    ([10] * 8, 1, True),                  # 10^8 points
    ([MAX_CASES + 1], 1, True),
    ([10, 10], 100_001, True),            # 100 cases x 100,001 samples > 1e7 runs
    ([2, 3], 1, False),
])
def test_a_grid_is_counted_before_it_is_expanded(tmp_path, sizes, samples, refused):
    cases = [{'name': 'g', 'grid': {f'k{i}': list(range(n)) for i, n in enumerate(sizes)},
              'events': [{'time': 0.0, 'wrench': {'frame': 'docking_port',
                                                  'value': ['${k0}', 0, 0, 0, 0, 0]}}]}]
    path = small_campaign(tmp_path, cases=cases, samples=samples)
    if not refused:
        assert len(load_campaign(path).cases) == 6
        return
    tracemalloc.start()
    try:
        with pytest.raises(ModelError) as info:
            load_campaign(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    text = str(info.value)
    assert '\n' not in text and text.startswith(f'{path}: ')
    assert re.search(r'cases \(the grids expanded\) x \d+ samples: more than 1e\+05 cases or '
                     r'1e\+07 runs', text), text
    assert peak < 20 * 2 ** 20, peak          # the file and the model: no case was made


def test_cases_memory_is_checked_before_expansion(tmp_path, monkeypatch):
    from discus_ros.core import modes
    from discus_ros.core.inputs import memory
    cases = [{'name': 'g', 'grid': {'k': list(range(50))},
              'events': [{'time': 0.0, 'wrench': {'frame': 'docking_port',
                                                  'value': ['${k}', 0, 0, 0, 0, 0]}}]}]
    path = small_campaign(tmp_path, cases=cases)
    real = memory.available_memory_bytes
    # Enough for the model (its guard) but not for 50 points of 1 event (50 x 2 x 2500 B).
    monkeypatch.setattr(modes, 'check_memory', lambda station, limit_bytes=None: None)
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 200_000)
    with pytest.raises(ModelError, match=r'cases\[0\]: 50 grid points of 1 events needs about '
                                         r'.* of memory.*; fewer grid points or events'):
        load_campaign(path)
    monkeypatch.setattr(memory, 'available_memory_bytes', real)
    assert len(load_campaign(path).cases) == 50


def test_steps_as_a_ratio(tmp_path):
    path = small_campaign(tmp_path, duration=1e308, dt=1e-308)
    with pytest.raises(ModelError, match=r"field 'dt': inf steps per run, more than 1e\+09"):
        load_campaign(path)


# ----------------------------------------------------------------------------- resume

@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """Run the campaign straight through; return (spec, the table's bytes)."""
    tmp = tmp_path_factory.mktemp('reference')
    spec = small_campaign(tmp)
    run_campaign(load_campaign(spec), str(tmp / 'out'), serial=True, progress=False)
    data = (tmp / 'out' / 'runs.csv').read_bytes()
    return spec, data


def cells(line):
    return line.split(',')


def edit(index, column, value):
    """Return a mutation setting cell ``column`` of data row ``index``."""
    def mutate(lines):
        row = cells(lines[index])
        row[column] = value
        lines[index] = ','.join(row)
        return lines
    return mutate


def append(text):
    return lambda lines: lines + [text]


def duplicate(index, change=None):
    def mutate(lines):
        row = cells(lines[index])
        if change is not None:
            row[change[0]] = change[1]
        return lines + [','.join(row)]
    return mutate


# Data rows 1..5 of the partial table are runs 0..4 (runs 0-3: push, 4: pull).
MUTATIONS = [
    ('run-to-pending', edit(1, 0, '6'), r"line 2: case 'push' is not the case of run 6"),
    ('run-in-case', edit(1, 0, '2'), r"line 2: seed '\d+' is not the seed of run 2 "),
    ('run-99999', edit(2, 0, '99999'), r'line 3: run 99999 is not a run of this campaign '
                                       r'\(0 to 7\); taken out$'),
    ('run-negative', edit(2, 0, '-5'), r"line 3: run '-5' is not a run number"),
    ('run-abc', edit(2, 0, 'abc'), r"line 3: run 'abc' is not a run number"),
    ('run-float', edit(2, 0, '1.0'), r"line 3: run '1.0' is not a run number"),
    ('seed', edit(3, 2, '12345'), r"line 4: seed '12345' is not the seed of run 2 \(\d+\); "
                                  r'taken out, run 2 runs again'),
    ('case', edit(4, 1, 'pull'), r"line 5: case 'pull' is not the case of run 3 \('push'\)"),
    ('factor', edit(1, 3, '1.5'), r"line 2: stiffness:Lab '1.5' is not the factor sampled for "
                                  r'run 0'),
    ('quantity-text', edit(5, 4, 'abc'), r"line 6: frequency_hz_1 'abc' is not a finite number"),
    ('quantity-nan', edit(5, 5, 'nan'), r"frequency_hz_2 'nan' is not a finite number"),
    ('quantity-inf', edit(5, 6, '-inf'), r"'-inf' is not a finite number"),
    ('extra-cell', lambda lines: [lines[0]] + [lines[1] + ',1'] + lines[2:],
     r'line 2: \d+ cells, the header has \d+'),
    ('duplicate-same', duplicate(3), r'line 7: run 2 again, the same row as line 4: kept once'),
    ('duplicate-other', duplicate(3, (5, '1.25')), r'line 7: run 2 again, with other values '
                                                   r'than line 4: both taken out'),
    ('empty-line', append(''), r'line 7: an empty line; taken out$'),
    ('binary', append('\x00\x01\xfe\xff binary'), r'line 7: not text'),
    ('garbage', append('"unclosed,quote'), r'line 7: \d+ cells|line 7: not a row'),
    ('long-case', edit(1, 1, 'x' * 5000), r"line 2: case 'x{37}\.\.\.' is not the case of run 0"),
]


def partial(tmp_path, spec, limit=5):
    """Run ``limit`` runs of the campaign into tmp_path/out; return the table's path."""
    out = tmp_path / 'out'
    run_campaign(load_campaign(spec), str(out), serial=True, progress=False, limit=limit)
    return out / 'runs.csv'


@pytest.mark.parametrize('name, mutate, reason', MUTATIONS, ids=[m[0] for m in MUTATIONS])
def test_resume_verifies_every_row(tmp_path, reference, name, mutate, reason):
    spec, want = reference
    table = partial(tmp_path, spec)
    lines = table.read_bytes().decode('utf-8').split('\n')[:-1]
    mutated = mutate(lines)
    table.write_bytes('\n'.join(mutated).encode('utf-8', 'surrogateescape') + b'\n')
    before = table.read_bytes()
    logged = []
    outcome = run_campaign(load_campaign(spec), str(table.parent), serial=True,
                           progress=False, resume=True, log=logged.append)
    assert outcome.complete and outcome.done == 8
    assert table.read_bytes() == want                       # the straight-through table
    assert logged and all('\n' not in line and line.startswith(f'{table}: line ')
                          for line in logged), logged
    assert any(re.search(reason, line) for line in logged), logged
    rejected = (table.parent / REJECTED).read_bytes().split(b'\n')
    kept = set(before.split(b'\n'))
    assert all(line in kept for line in rejected if line)   # rejected lines are table lines


def test_a_cut_last_line_is_taken_out(tmp_path, reference):
    spec, want = reference
    table = partial(tmp_path, spec)
    text = table.read_bytes()
    table.write_bytes(text + text.split(b'\n')[-2][:25])
    logged = []
    run_campaign(load_campaign(spec), str(table.parent), serial=True, progress=False,
                 resume=True, log=logged.append)
    assert table.read_bytes() == want
    assert logged == [f'{table}: line 7: cut short (no line break: an interruption); taken out']


def test_problem_lines_are_bounded(tmp_path, reference):
    spec, want = reference
    table = partial(tmp_path, spec, limit=2)
    with open(table, 'a') as handle:
        for k in range(50):
            handle.write(f'{1000 + k},push,1\n')
    logged = []
    run_campaign(load_campaign(spec), str(table.parent), serial=True, progress=False,
                 resume=True, log=logged.append)
    assert table.read_bytes() == want
    assert len(logged) == MAX_PROBLEM_LINES + 1
    assert logged[-1] == f'{table}: {50 - MAX_PROBLEM_LINES} more rows taken out (all in ' \
                         f'{REJECTED})'
    assert len((table.parent / REJECTED).read_text().splitlines()) == 50


@pytest.mark.parametrize('header', ['run,case,seed', '\x00\xff', ''])
def test_a_table_of_other_columns_is_refused(tmp_path, reference, header):
    spec, _ = reference
    table = partial(tmp_path, spec)
    data = table.read_bytes().split(b'\n')
    table.write_bytes(header.encode('latin-1') + b'\n' + b'\n'.join(data[1:]))
    with pytest.raises(InputError, match=r'its (columns are not those of this campaign|first '
                                         r'line is not a header)'):
        run_campaign(load_campaign(spec), str(table.parent), serial=True, progress=False,
                     resume=True)


@pytest.mark.parametrize('which', ['runs.csv', 'campaign.json'])
def test_a_fifo_is_refused_without_blocking(tmp_path, reference, which):
    spec, _ = reference
    table = partial(tmp_path, spec)
    target = table.parent / which
    target.unlink()
    os.mkfifo(target)
    done = {}

    def resume():
        try:
            run_campaign(load_campaign(spec), str(table.parent), serial=True, progress=False,
                         resume=True)
        except DiscusError as exc:
            done['error'] = str(exc)

    thread = threading.Thread(target=resume, daemon=True)
    thread.start()
    thread.join(60.0)
    assert not thread.is_alive(), f'resuming with a FIFO as {which} blocked'
    assert 'not a regular file (a FIFO (named pipe))' in done['error'], done
    assert '\n' not in done['error']


def test_cli_resume_logs_each_row_problem(tmp_path, reference):
    spec, want = reference
    table = partial(tmp_path, spec)
    lines = table.read_text().split('\n')[:-1]
    table.write_text('\n'.join(edit(2, 0, 'abc')(edit(3, 2, '7')(lines))) + '\n')
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'campaign', spec, '-o',
                           str(table.parent), '--resume', '--serial', '--quiet'],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    err = proc.stderr.strip().splitlines()
    assert err == [f"discus campaign: {table}: line 3: run 'abc' is not a run number (a whole "
                   'number >= 0); taken out',
                   f"discus campaign: {table}: line 4: seed '7' is not the seed of run 2 "
                   f'({err[1].split("(")[-1]}'], err
    assert table.read_bytes() == want


def test_cli_resume_of_a_fifo_is_one_line(tmp_path, reference):
    spec, _ = reference
    table = partial(tmp_path, spec)
    table.unlink()
    os.mkfifo(table)
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'campaign', spec, '-o',
                           str(table.parent), '--resume', '--serial', '--quiet'],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1 and 'Traceback' not in proc.stderr, err
    assert err[0] == (f'discus: error: {table}: cannot be resumed: not a regular file (a FIFO '
                      '(named pipe))')


# ----------------------------------------------------------------------------- report

def test_report_refuses_a_cell_that_is_not_a_number(tmp_path, reference):
    spec, _ = reference
    table = partial(tmp_path, spec, limit=8)
    lines = table.read_text().split('\n')
    lines[3] = ','.join(cells(lines[3])[:4] + ['12 kHz'] + cells(lines[3])[5:])
    table.write_text('\n'.join(lines))
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'campaign', 'report',
                           str(table.parent)], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, proc.stderr
    assert err[0] == f"discus: error: {table}: line 4, column frequency_hz_1: '12 kHz' is not " \
                     'a number'


@pytest.mark.parametrize('names', [
    ['a b', 'a_b'], ['a_b', 'a b'], ['x' * 5000, 'x' * 4999], ['.hidden', '..'],
    ['a/b=1', 'a_b=1', 'a:b=1'], ['\u00e9t\u00e9', '\u00e9t\u00e9 ', 'case'],
])
def test_file_parts_are_safe_short_and_distinct(names):
    parts = file_parts(names)
    assert len(set(parts.values())) == len(names)
    for name, part in parts.items():
        assert re.fullmatch(r'[A-Za-z0-9_.-]+', part) and not part.startswith('.')
        assert len(part) <= FILE_PART + 12
        if re.fullmatch(r'[A-Za-z0-9_.-]+', name) and len(name) <= FILE_PART and \
                not name.startswith(('.', '_')) and not name.endswith(('.', '_')):
            assert part == name                     # a safe name is kept as it is
    assert parts == file_parts(names)               # deterministic


def test_report_pictures_of_colliding_and_long_case_names(tmp_path):
    long = 'x' * 5000
    cases = [{'name': n, 'events': [{'time': 0.0, 'wrench': {
        'frame': 'docking_port', 'value': [v, 0, 0, 0, 0, 0]}}]}
        for n, v in (('a b', 100), ('a_b', -100), (long, 50))]
    spec = small_campaign(tmp_path, cases=cases, samples=3,
                          record={'frequencies': 2, 'interface_loads': True})
    out = tmp_path / 'out'
    run_campaign(load_campaign(spec), str(out), serial=True, progress=False)
    written = write_report(str(out))
    envelopes = sorted(os.path.basename(p) for p in written if 'envelope_' in p)
    assert len(envelopes) == 3 and len(set(envelopes)) == 3, envelopes
    assert 'envelope_a_b.png' in envelopes
    assert all(len(e) < 100 for e in envelopes)
    assert long in (out / 'report.md').read_text()
