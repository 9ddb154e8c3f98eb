"""
The campaign engine's set-up of its workers and its tasks.

* :func:`~discus_ros.campaign.execution.split_tail` against the definition: every run once,
  in order, the last ``count`` runs alone in their tasks, the others in their tasks as planned.
* :func:`~discus_ros.campaign.execution.prepare_worker` in a process started as a Dask nanny
  starts a worker (``MALLOC_TRIM_THRESHOLD_=65536``): before it, every 1 MiB array is mapped
  and faulted in page by page (at least 256 page faults of 4 KiB for each: the count is the
  page arithmetic, not a measured figure); after it the heap block is reused (next to no page
  fault); a process without the variable is left alone.
* :func:`~discus_ros.campaign.runner.run_batch`: every BLAS library at one thread during the
  call (as ``threadpool_info`` reports it), as it was after it.
* A local cluster of the engine: its workers start with the thresholds and without Dask's
  profiler; a cluster with Dask's defaults gets the thresholds from its first task; the table
  of 2 workers with the tail split (batch 3) is the one of the loop in this process, byte for
  byte.
"""

import json
import os
import subprocess
import sys
import textwrap

from discus_ros.campaign.execution import (plan_tasks, run_campaign, split_tail,
                                           WORKER_MMAP_THRESHOLD, WORKER_TRIM_THRESHOLD)
from discus_ros.campaign.spec import load_campaign
from discus_ros.core.inputs import dump
import pytest
from repo_paths import ROOT
from response_reference import example_with_visitor


class _Cases:
    def __init__(self, samples):
        self.samples = samples

    def case_of(self, run):
        return run // self.samples


@pytest.mark.parametrize('runs, samples, batch, count', [
    (list(range(20)), 10, 4, 5), (list(range(20)), 10, 4, 0), (list(range(7)), 7, 3, 100),
    ([0, 1, 2, 5, 6, 9, 12, 13, 14, 15], 5, 2, 3), (list(range(50)), 25, 8, 16), ([], 3, 2, 4)])
def test_split_tail_follows_its_definition(runs, samples, batch, count):
    planned = plan_tasks(_Cases(samples), runs, batch)
    alone = min(count, len(runs))
    kept = set(sorted(runs)[:len(runs) - alone])
    # The definition: the plan's tasks with the last runs taken out, then those runs alone.
    expected = [[r for r in task if r in kept] for task in planned]
    expected = [task for task in expected if task] + \
        [[r] for r in sorted(runs)[len(runs) - alone:]]
    assert split_tail(planned, count) == expected
    assert [r for task in expected for r in task] == sorted(runs)


FAULTS = textwrap.dedent("""
    import json, resource, sys
    import numpy as np
    from discus_ros.campaign.execution import prepare_worker

    def faults(n=50):
        np.ones(1 << 17)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for _ in range(n):
            a = np.ones(1 << 17)      # 1 MiB, every page written
            del a
        return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / n

    first = faults()
    raised = prepare_worker()
    again = prepare_worker()
    print(json.dumps({'before': first, 'raised': raised, 'again': again, 'after': faults(),
                      'trim': __import__('os').environ.get('MALLOC_TRIM_THRESHOLD_'),
                      'mmap': __import__('os').environ.get('MALLOC_MMAP_THRESHOLD_')}))
""")


def _python(code, env, timeout=240):
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=timeout)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith('MALLOC_')}
    env.update(extra)
    return env


def test_prepare_worker_ends_the_page_faults_of_a_nanny_started_worker():
    pages = (1 << 20) // os.sysconf('SC_PAGE_SIZE')
    got = _python(FAULTS, _env(MALLOC_TRIM_THRESHOLD_='65536'))
    assert got['before'] >= 0.9 * pages, got         # mapped and faulted in each time
    assert got['raised'] is True and got['again'] is False
    assert got['after'] <= 0.1 * pages, got          # the heap block reused
    assert got['trim'] == str(WORKER_TRIM_THRESHOLD)
    assert got['mmap'] == str(WORKER_MMAP_THRESHOLD)


def test_the_packaged_dask_configuration_is_the_local_clusters():
    """config/dask_campaign.yaml (for a cluster started by hand) says what the engine sets."""
    import dask
    import yaml
    from discus_ros.campaign.execution import LOCAL_CLUSTER_CONFIG
    from discus_ros.core.inputs import config_file
    path = config_file('dask_campaign.yaml')

    def flat(tree, prefix=''):
        for key, value in tree.items():
            if isinstance(value, dict):
                yield from flat(value, f'{prefix}{key}.')
            else:
                yield f'{prefix}{key}', value
    assert dict(flat(yaml.safe_load(path.read_text()))) == LOCAL_CLUSTER_CONFIG
    # Dask reads it as given by DASK_CONFIG (a file), over its defaults.
    config = dask.config.collect(paths=[str(path)], env={})
    for key, value in LOCAL_CLUSTER_CONFIG.items():
        node = config
        for part in key.split('.'):
            node = node[part]
        assert node == value, key


def test_local_workers_are_forked_on_linux_unless_configured_otherwise(monkeypatch):
    from discus_ros.campaign.execution import worker_start_method
    key = 'distributed.worker.multiprocessing-method'
    monkeypatch.setattr(sys, 'platform', 'linux')
    assert worker_start_method({}, {}) == {key: 'fork'}
    assert worker_start_method({key: 'spawn'}, {}) == {key: 'fork'}     # Dask's default
    assert worker_start_method({key: 'forkserver'}, {}) == {}
    named = {'DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD': 'spawn'}
    assert worker_start_method({key: 'spawn'}, named) == {}
    monkeypatch.setattr(sys, 'platform', 'darwin')
    assert worker_start_method({key: 'spawn'}, {}) == {}


def test_prepare_worker_sets_up_a_forked_worker_whose_variables_came_after_its_start():
    # A forked worker: the nanny sets the local cluster's variables after the fork, which
    # glibc never reads; prepare_worker applies them once.
    code = ('import os\n'
            f'os.environ["MALLOC_TRIM_THRESHOLD_"] = "{WORKER_TRIM_THRESHOLD}"\n'
            f'os.environ["MALLOC_MMAP_THRESHOLD_"] = "{WORKER_MMAP_THRESHOLD}"\n' + FAULTS)
    got = _python(code, _env())
    assert got['raised'] is True and got['again'] is False
    assert got['trim'] == str(WORKER_TRIM_THRESHOLD)
    assert got['mmap'] == str(WORKER_MMAP_THRESHOLD)
    # A larger trim threshold of the user's is kept.
    got = _python(FAULTS, _env(MALLOC_TRIM_THRESHOLD_=str(4 * WORKER_TRIM_THRESHOLD)))
    assert got['raised'] is True and got['trim'] == str(4 * WORKER_TRIM_THRESHOLD)


def test_prepare_worker_leaves_a_plain_process_alone():
    got = _python(FAULTS, _env())
    assert got['raised'] is False and got['again'] is False
    assert got['trim'] is None and got['mmap'] is None


CLUSTERS = textwrap.dedent("""
    import json, logging, os, sys
    import dask, distributed
    from discus_ros.campaign.execution import _Cluster, _task, run_campaign
    from discus_ros.campaign.spec import load_campaign

    def probe():
        return [os.environ.get('MALLOC_TRIM_THRESHOLD_'),
                os.environ.get('MALLOC_MMAP_THRESHOLD_'),
                dask.config.get('distributed.worker.profile.enabled')]

    def main(spec, out):
        campaign = load_campaign(spec)
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1,
                                      dashboard_address=None,
                                      silence_logs=logging.ERROR) as cluster, \\
                distributed.Client(cluster) as plain:
            before = list(plain.run(probe).values())
            plain.submit(_task, campaign, [0], pure=False).result()
            after = list(plain.run(probe).values())
        # (A nanny leaves its variables in this process's environment, where they win.)
        for name in ('MALLOC_TRIM_THRESHOLD_', 'MALLOC_MMAP_THRESHOLD_'):
            os.environ.pop(name, None)
        ours = _Cluster(2, None)
        client = ours.connect()
        engine = list(client.run(probe).values())
        profiled = list(client.run(
            lambda dask_worker: 'profile' in dask_worker.periodic_callbacks).values())
        run_campaign(campaign, out, batch=3, progress=False, client=client)
        ours.close()
        print(json.dumps({'engine': engine, 'profiled': profiled, 'before': before,
                          'after': after}))

    if __name__ == '__main__':
        main(sys.argv[1], sys.argv[2])
""")


def test_local_cluster_workers_and_a_plain_cluster_after_its_first_task(tmp_path):
    (tmp_path / 'visitor.yaml').write_text(dump(example_with_visitor()))
    (tmp_path / 'camp.yaml').write_text(dump({
        'model': 'visitor.yaml', 'seed': 7, 'samples': 7, 'duration': 2.0, 'dt': 0.01,
        'dispersions': [{'parameter': 'stiffness:Lab', 'distribution': 'normal',
                         'sigma': 0.1}],
        'cases': [{'name': 'dock', 'grid': {'speed': [0.02, 0.04]},
                   'events': [{'time': 0.5, 'dock': 'Visitor',
                               'velocity': ['-${speed}', 0, 0, 0, 0, 0]}]}],
        'record': {'frequencies': 4, 'interface_loads': True}}))
    spec = str(tmp_path / 'camp.yaml')
    script = tmp_path / 'clusters.py'
    script.write_text(CLUSTERS)
    done = subprocess.run([sys.executable, str(script), spec, str(tmp_path / 'w2')],
                          capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.strip().splitlines()[-1])
    ours = [str(WORKER_TRIM_THRESHOLD), str(WORKER_MMAP_THRESHOLD)]
    assert got['engine'] == [ours + [False]] * 2, got
    assert got['profiled'] == [False, False], got
    assert got['before'] == [['65536', None, True]], got       # Dask's defaults
    assert got['after'] == [ours + [True]], got
    run_campaign(load_campaign(spec), str(tmp_path / 'loop'), serial=True, progress=False)
    assert (tmp_path / 'w2' / 'runs.csv').read_bytes() == \
        (tmp_path / 'loop' / 'runs.csv').read_bytes()


def test_run_batch_runs_on_one_blas_thread_and_restores_them(monkeypatch):
    # The thread-pool controller is made once per process and again when modules were
    # imported since (a library loaded later is limited too): what every run sees, per call.
    from threadpoolctl import threadpool_info, threadpool_limits
    from discus_ros.campaign import runner

    def threads():
        return sorted((lib['filepath'], lib['num_threads']) for lib in threadpool_info())
    seen = []
    monkeypatch.setattr(runner, 'run_one', lambda campaign, run: seen.append(threads()) or run)
    with threadpool_limits(limits=2):       # two threads outside (whatever the environment)
        before = threads()
        assert runner.run_batch(None, [3, 1]) == [3, 1]
        made = runner._POOLS['controller']
        assert runner.run_batch(None, [2]) == [2]
        assert runner._POOLS['controller'] is made          # nothing imported in between
        monkeypatch.setitem(sys.modules, '_a_module_imported_since', sys)
        assert runner.run_batch(None, [0]) == [0]
        assert runner._POOLS['controller'] is not made
        after = threads()
    assert before and {n for _, n in before} == {2} and after == before
    assert seen == [[(path, 1) for path, _ in before]] * 4
