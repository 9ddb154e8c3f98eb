"""
``discus campaign`` on Dask, as a user runs it (subprocesses: a LocalCluster spawns workers).

The reference is the same campaign run in this process without Dask
(:func:`~discus_ros.campaign.execution.run_campaign` with ``serial=True``): the table on 1
and on 2 local workers, after a worker is killed in the middle, after an interruption
(SIGINT) and ``--resume``, and on an existing cluster (``--scheduler``), is that table, byte
for byte. The clusters are small: 2 workers, at most 20 runs of a 24-DOF station.
"""

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time

from conftest import wait_for
from discus_ros.campaign.execution import run_campaign
from discus_ros.campaign.spec import load_campaign
from discus_ros.core.inputs import dump
import distributed  # the campaign extra: installed by the test command, never skipped
import psutil
import pytest
from repo_paths import EXAMPLE, ROOT
from response_reference import example_with_visitor

DISPERSIONS = [
    {'parameter': 'stiffness:Lab', 'distribution': 'normal', 'sigma': 0.1},
    {'parameter': 'stiffness:Visitor:x', 'distribution': 'log-normal', 'sigma': 0.2},
    {'parameter': 'frequency:WingA', 'distribution': 'uniform', 'low': 0.9, 'high': 1.1},
]


def write_campaign(folder, name, samples, duration, dt):
    """Write the example station with a visitor and a campaign of two cases; return its path."""
    data = example_with_visitor()
    (folder / 'visitor.yaml').write_text(dump(data))
    spec = {'model': 'visitor.yaml', 'seed': 99, 'samples': samples, 'duration': duration,
            'dt': dt, 'damping': 0.01, 'dispersions': DISPERSIONS,
            'cases': [{'name': 'dock', 'grid': {'speed': [0.02, 0.04]},
                       'events': [{'time': 0.5, 'dock': 'Visitor',
                                   'velocity': ['-${speed}', 0, 0, 0, 0, 0]}]}],
            'record': {'frequencies': 5, 'interface_loads': True,
                       'pose_deflections': ['WingA/tip']}}
    path = folder / name
    path.write_text(dump(spec))
    return str(path)


@pytest.fixture(scope='module')
def short(tmp_path_factory):
    """Return (campaign file, reference table bytes): 12 short runs."""
    folder = tmp_path_factory.mktemp('short')
    path = write_campaign(folder, 'short.yaml', 6, 3.0, 0.005)
    run_campaign(load_campaign(path), str(folder / 'reference'), serial=True, progress=False)
    return path, (folder / 'reference' / 'runs.csv').read_bytes()


@pytest.fixture(scope='module')
def long(tmp_path_factory):
    """Return (campaign file, reference table bytes): 20 runs of about 0.1 s each."""
    folder = tmp_path_factory.mktemp('long')
    path = write_campaign(folder, 'long.yaml', 10, 30.0, 0.001)
    run_campaign(load_campaign(path), str(folder / 'reference'), serial=True, progress=False)
    return path, (folder / 'reference' / 'runs.csv').read_bytes()


def discus(*args, timeout=240):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=timeout,
                          env=dict(os.environ))


#: ``python -m discus_ros.cli`` with Python's own SIGINT handler (KeyboardInterrupt) whatever
#: the disposition inherited: a shell starting the suite in the background (``&``) leaves
#: SIGINT ignored in every child, and Python keeps an ignored SIGINT ignored.
CLI_WITH_SIGINT = ('import runpy, signal, sys; '
                   'signal.signal(signal.SIGINT, signal.default_int_handler); '
                   'sys.argv[0] = "discus"; '
                   'runpy.run_module("discus_ros.cli", run_name="__main__")')


def start(*args, log, env=None):
    """Start ``python -m discus_ros.cli ARGS`` with its output to ``log``; return the Popen."""
    return subprocess.Popen([sys.executable, '-c', CLI_WITH_SIGINT, *map(str, args)],
                            stdout=log, stderr=subprocess.STDOUT, cwd=ROOT,
                            env={**os.environ, **(env or {})})


def rows_in(path):
    """Return the number of complete data rows in a table (0 while it does not exist)."""
    try:
        with open(path, 'rb') as handle:
            return max(0, handle.read().count(b'\n') - 1)
    except OSError:
        return 0


def wait_rows(path, count, proc, timeout=120.0):
    deadline = time.monotonic() + timeout
    while rows_in(path) < count:
        assert proc.poll() is None, 'the campaign ended before the interruption'
        assert time.monotonic() < deadline, f'fewer than {count} rows after {timeout} s'
        time.sleep(0.02)


def runs_of(path):
    with open(path, newline='') as handle:
        return [int(row['run']) for row in csv.DictReader(handle)]


def test_same_table_on_1_and_2_workers_as_in_one_loop(short, tmp_path):
    spec, reference = short
    for workers in (1, 2):
        out = tmp_path / f'w{workers}'
        done = discus('campaign', spec, '-o', out, '--workers', workers, '--batch', 1)
        assert done.returncode == 0, done.stderr
        assert '12 runs in ' in done.stdout
        assert f'on {workers} worker{"s" if workers > 1 else ""} (of which ' in done.stdout
        assert '12 of 12 in the table' in done.stdout
        assert (out / 'runs.csv').read_bytes() == reference, workers
        assert json.loads((out / 'campaign.json').read_text())['complete'] is True
        assert '12/12 runs [' in done.stderr       # the progress line


@pytest.mark.parametrize('allowed_failures', [None, 0], ids=['dask re-runs', 'resubmitted'])
def test_a_killed_worker_loses_no_run(long, tmp_path, allowed_failures):
    # Dask re-runs a lost worker's tasks elsewhere; with no failure allowed it gives up on
    # them at once (KilledWorker) and the campaign submits them again itself.
    spec, reference = long
    out = tmp_path / 'out'
    env = {} if allowed_failures is None else {
        'DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES': str(allowed_failures)}
    with open(tmp_path / 'log', 'w+') as log:
        proc = start('campaign', spec, '-o', out, '--workers', 2, '--batch', 1, log=log,
                     env=env)
        try:
            wait_rows(out / 'runs.csv', 3, proc)
            # The worker processes: forked from the campaign's (its command line), or
            # spawned (multiprocessing's spawn_main); not multiprocessing's resource tracker.
            campaign = psutil.Process(proc.pid)
            workers = [p for p in campaign.children(recursive=True)
                       if p.cmdline() == campaign.cmdline()
                       or 'spawn_main' in ' '.join(p.cmdline())]
            assert len(workers) == 2
            if sys.platform.startswith('linux'):        # forked (worker_start_method)
                assert all(p.cmdline() == campaign.cmdline() for p in workers)
            before = rows_in(out / 'runs.csv')
            os.kill(workers[0].pid, signal.SIGKILL)
            assert proc.wait(timeout=180) == 0
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        log.seek(0)
        text = log.read()
    assert before < 20, 'the worker was killed after the end'
    assert not psutil.pid_exists(workers[0].pid) or \
        psutil.Process(workers[0].pid).status() == psutil.STATUS_ZOMBIE
    assert '20 of 20 in the table' in text, text
    if allowed_failures == 0:
        assert 'KilledWorker (a worker was lost); submitting them again' in text, text
        # The task running on the worker and any queued there.
        assert re.search(r'^[1-9]\d* tasks submitted again after a worker was lost$', text,
                         re.MULTILINE), text
    assert runs_of(out / 'runs.csv') == list(range(20))
    assert (out / 'runs.csv').read_bytes() == reference


def test_interrupted_campaign_resumes_to_the_same_table(long, tmp_path):
    spec, reference = long
    out = tmp_path / 'out'
    with open(tmp_path / 'log', 'w+') as log:
        proc = start('campaign', spec, '-o', out, '--workers', 2, '--batch', 2, log=log)
        try:
            wait_rows(out / 'runs.csv', 4, proc)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=60) == 130
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    kept = runs_of(out / 'runs.csv')
    assert 4 <= len(kept) < 20 and len(set(kept)) == len(kept)
    assert json.loads((out / 'campaign.json').read_text())['complete'] is False
    done = discus('campaign', spec, '-o', out, '--workers', 1, '--resume')
    assert done.returncode == 0, done.stderr
    assert f'{20 - len(kept)} runs in ' in done.stdout and '20 of 20' in done.stdout
    assert (out / 'runs.csv').read_bytes() == reference


def test_campaign_on_an_existing_cluster(short, tmp_path):
    # Started as docs/campaigns.md says: the packaged Dask configuration given to both.
    from discus_ros.core.inputs import config_file
    spec, reference = short
    scheduler_file = tmp_path / 'scheduler.json'
    procs = []
    logs = [open(tmp_path / f'dask{k}.log', 'w') for k in range(2)]
    env = dict(os.environ, DASK_CONFIG=str(config_file('dask_campaign.yaml')))

    def probe():            # (nested: sent by value, the worker cannot import this module)
        import dask
        return [os.environ.get('MALLOC_TRIM_THRESHOLD_'),
                os.environ.get('MALLOC_MMAP_THRESHOLD_'),
                dask.config.get('distributed.worker.profile.enabled')]
    try:
        procs.append(subprocess.Popen(
            [sys.executable, '-m', 'distributed.cli.dask_scheduler', '--no-dashboard',
             '--host', '127.0.0.1', '--port', '0', '--scheduler-file', str(scheduler_file)],
            stdout=logs[0], stderr=subprocess.STDOUT, cwd=ROOT, env=env))

        def address_written():
            assert procs[0].poll() is None, 'the scheduler ended'
            try:        # (written at once or in pieces: poll until it is whole JSON)
                return json.loads(scheduler_file.read_text()).get('address')
            except (OSError, ValueError):
                return None
        address = wait_for(address_written, 60.0, interval=0.05)
        assert address, 'no scheduler address within 60 s'
        procs.append(subprocess.Popen(
            [sys.executable, '-m', 'distributed.cli.dask_worker', address, '--nworkers', '1',
             '--nthreads', '1', '--no-dashboard'],
            stdout=logs[1], stderr=subprocess.STDOUT, cwd=ROOT, env=env))
        with distributed.Client(address, timeout='30s') as client:
            client.wait_for_workers(1, timeout=60)
            assert list(client.run(probe).values()) == [
                ['1073741824', '33554432', False]]
            assert client.run_on_scheduler(
                lambda dask_scheduler: 'stealing' in dask_scheduler.extensions) is False
        out = tmp_path / 'out'
        done = discus('campaign', spec, '-o', out, '--scheduler', address)
        assert done.returncode == 0, done.stderr
        assert 'on 1 worker (of which ' in done.stdout
        assert (out / 'runs.csv').read_bytes() == reference
    finally:
        for proc in reversed(procs):
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for log in logs:
            log.close()


def test_bad_scheduler_address_is_one_line(short, tmp_path):
    spec, _ = short
    done = discus('campaign', spec, '-o', tmp_path / 'out', '--scheduler', 'bogus://nowhere')
    assert done.returncode == 2
    assert done.stderr.startswith('discus: error: --scheduler bogus://nowhere: cannot '
                                  'connect: ') and done.stderr.count('\n') == 1, done.stderr
    assert not (tmp_path / 'out').exists()      # nothing written before connecting


def test_an_error_of_a_run_on_a_worker_is_one_line(tmp_path):
    # A coupling factor of 3.5-4 makes the Arm's interface stiffness indefinite (at most 3.16).
    (tmp_path / 'camp.yaml').write_text(dump({
        'model': EXAMPLE, 'seed': 1, 'samples': 2, 'duration': 1.0, 'dt': 0.01,
        'dispersions': [{'parameter': 'stiffness:Arm:y,rz', 'distribution': 'uniform',
                         'low': 3.5, 'high': 4.0}],
        'cases': [{'name': 'c', 'events': []}], 'record': {'frequencies': 2}}))
    done = discus('campaign', tmp_path / 'camp.yaml', '-o', tmp_path / 'out', '--workers', 1,
                  '--quiet')
    assert done.returncode == 2
    assert done.stderr.count('\n') == 1, done.stderr        # no worker traceback either
    assert done.stderr.startswith('discus: error: run ')
    assert "the interface stiffness of 'Arm' would be indefinite" in done.stderr
