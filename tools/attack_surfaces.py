"""
Attack the lifecycle, articulation, FE-file and FE-cache surfaces; print tried/held per surface.

``python tools/attack_surfaces.py [--seed N] [--domain ID]`` (about 3 minutes on 2 cores).
Each case is what a careless or hostile peer does; it *holds* when the package answers as
documented (docs/robustness.md, "Lifecycle, articulation, FE files and the FE cache"):

lifecycle
    random transition ids (0-255) and labels from ten concurrent callers against both
    nodes' processes: every request answered, invalid ones ``success=false``, the process
    alive, the state reached the net effect of the successes;
articulation
    random joint states (positions and velocities of magnitude 1e-300 to 1e300, either sign,
    NaN, inf) into ``LiveConfiguration``: a drop or a change of at most 361 stages; random
    articulate events (angles, rates, ends, steps of any magnitude) into ``run_scenario``:
    a run or one line, within 60 s;
fe-files
    a FIFO, ``/dev/zero``, a symlink to it, a directory, a missing file, an empty file,
    random bytes and a file beyond the size limit as each ``fe:`` file, cache on and off:
    one ``ModelError`` line naming the file, within 60 s;
fe-cache
    random damage of an entry (a byte changed, cut, inserted, the entry doubled, a random
    JSON value swapped in): the model loads, equal to an uncached load.
"""

import argparse
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'test'))
BOOM = os.path.join(ROOT, 'docs', 'fe-example')
EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')


class Tally:
    """Tried and held cases per surface, with the first failures."""

    def __init__(self):
        self.tried, self.held, self.failures = {}, {}, {}

    def record(self, surface, ok, what=''):
        self.tried[surface] = self.tried.get(surface, 0) + 1
        self.held[surface] = self.held.get(surface, 0) + bool(ok)
        if not ok:
            self.failures.setdefault(surface, []).append(what)

    def report(self):
        for surface in self.tried:
            print(f'{surface}: tried {self.tried[surface]}, held {self.held[surface]}')
            for what in self.failures.get(surface, [])[:5]:
                print(f'  failed: {what}')


def magnitude(rng):
    """Return a random number: any sign, 1e-300 to 1e300 in size, or NaN, inf, 0."""
    pick = rng.random()
    if pick < 0.05:
        return rng.choice([math.nan, math.inf, -math.inf, 0.0, -0.0])
    return rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-300, 300) if pick < 0.5 else \
        rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-3, 7)


# ------------------------------------------------------------------------------ lifecycle

def attack_lifecycle(tally, rng, requests=60):
    import rclpy
    from conftest import RosHarness, wait_for
    from lifecycle_msgs.srv import ChangeState, GetState
    from rclpy.qos import QoSProfile
    for executable, name in (('response_node', 'modal_response'),
                             ('modal_server', 'modal_server')):
        log = tempfile.TemporaryFile()
        proc = subprocess.Popen([sys.executable, '-m', 'discus_ros.cli', 'run', executable,
                                 '--ros-args', '-p', 'autostart:=false', '-p',
                                 f'model_file:={EXAMPLE}'], stdout=log, stderr=log)
        ros = RosHarness()
        try:
            helper = ros.node('attacker')
            clients = [helper.create_client(ChangeState, f'/{name}/change_state',
                                            qos_profile=QoSProfile(depth=100))
                       for _ in range(10)]
            get = helper.create_client(GetState, f'/{name}/get_state')
            assert all(wait_for(c.service_is_ready, 30.0) for c in clients + [get])
            for c in clients:           # warm each caller's answers up (a refused id 0)
                ros.call(c, ChangeState.Request(), timeout=30.0)
            counts = dict.fromkeys(range(1, 5), 0)
            labels = {'configure': 1, 'cleanup': 2, 'activate': 3, 'deactivate': 4}
            lock = threading.Lock()

            def caller(client, seed):
                local = random.Random(seed)
                for _ in range(requests):
                    request = ChangeState.Request()
                    if local.random() < 0.2:
                        request.transition.label = local.choice(
                            list(labels) + ['bogus', 'x' * 5000, 'Activate'])
                    else:
                        request.transition.id = local.choice(
                            [t for t in range(256) if t not in (5, 6, 7)])
                    done = threading.Event()
                    future = client.call_async(request)
                    future.add_done_callback(lambda _: done.set())
                    answered = done.wait(60.0)
                    ok = answered
                    if answered and future.result().success:
                        tid = labels.get(request.transition.label, request.transition.id)
                        ok = tid in counts
                        with lock:
                            if ok:
                                counts[tid] += 1
                    tally.record('lifecycle', ok and proc.poll() is None,
                                 f'{executable} {request.transition.id} '
                                 f'{request.transition.label[:20]!r} answered={answered}')
            threads = [threading.Thread(target=caller, args=(c, rng.random())) for c in clients]
            for t in threads:
                t.start()
            for t in threads:
                t.join(600.0)
            level = (counts[1] - counts[2]) + (counts[3] - counts[4])
            state = ros.call(get, GetState.Request(), timeout=30.0).current_state.label
            tally.record('lifecycle', proc.poll() is None and state == (
                'unconfigured', 'inactive', 'active')[level], f'{executable} final {state}')
        finally:
            ros.close()
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(20.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    del rclpy


# ------------------------------------------------------------------------------ articulation

class Watchdog:
    """Raise TimeoutError in the main thread after ``seconds`` (a hang is a failure)."""

    def __init__(self, seconds):
        self.seconds = seconds

    def __enter__(self):
        def fire(*_):
            raise TimeoutError(f'no answer within {self.seconds} s')
        self.old = signal.signal(signal.SIGALRM, fire)
        signal.alarm(self.seconds)

    def __exit__(self, *exc):
        signal.alarm(0)
        signal.signal(signal.SIGALRM, self.old)
        return False


def attack_articulation(tally, rng, joints=400, scenarios=60):
    from discus_ros.core.errors import DiscusError
    from discus_ros.core.realtime import LiveConfiguration
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    from two_bodies_harness import body_and_array
    station = body_and_array(20.0)
    options = {'damping_ratio': 0.0, 'component_damping': False}
    for step in (0.0175, 0.05, 0.001):
        live = LiveConfiguration(station, options, articulation_step=step)
        for _ in range(joints // 3):
            position = magnitude(rng)
            velocity = magnitude(rng) if rng.random() < 0.5 else 0.0
            try:
                with Watchdog(60):
                    change, drops = live.joints(['W'], [position], [velocity], 0)
                ok = change is None or len(change.stages) <= 361
                if change is not None and rng.random() < 0.1 and len(change.stages) < 50:
                    n = live.model.n_modal
                    live.carry(live.prepare(change), [0.0] * n, [0.0] * n)
            except Exception as exc:  # noqa: B902 - anything raised is a failure here
                ok = False
                drops = [repr(exc)[:100]]
            tally.record('articulation', ok, f'joint {position!r} {velocity!r} {drops}')
    for _ in range(scenarios):
        if rng.random() < 0.5:
            body = {'appendage': 'W', 'angle': magnitude(rng)}
        else:
            body = {'appendage': 'W', 'rate': magnitude(rng),
                    'until': 0.5 + abs(magnitude(rng))}
        step = abs(magnitude(rng)) if rng.random() < 0.3 else 0.0175
        try:
            with Watchdog(60):
                scenario = scenario_from_dict({'events': [{'time': 0.5, 'articulate': body}]})
                run_scenario(station, scenario, 1.0, 0.01, options, articulation_step=step)
            ok = True
        except DiscusError as exc:
            ok = '\n' not in str(exc)
        except Exception as exc:  # noqa: B902 - a traceback or a hang is a failure
            ok = False
            body['error'] = repr(exc)[:100]
        tally.record('articulation', ok, f'scenario {body} step {step!r}')


# ------------------------------------------------------------------------------ FE files

def boom_model(directory, files):
    spec = ', '.join(f'{k}: {v}' for k, v in files.items())
    path = os.path.join(directory, 'station.yaml')
    with open(path, 'w') as f:
        f.write('name: fe station\nmodules:\n'
                '  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], '
                'inertia: [9, 11, 13, 0, 0, 0]}\n'
                'appendages:\n  - name: boom\n    parent: hub\n'
                '    mount: {position: [0.5, 0, 0]}\n'
                f'    fe: {{format: matrices, {spec}, boundary: 1, units: mm-kg-s, '
                'mode_count: 4}\n')
    return path


def bounded_load(path, release=None):
    """Load ``path`` in a thread (60 s at most); return (finished, error)."""
    from discus_ros.core.model import load_model
    done = {}

    def run():
        try:
            done['station'] = load_model(path)
        except Exception as exc:  # noqa: B902 - returned to the caller
            done['error'] = exc
    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(60.0)
    if worker.is_alive() and release:
        try:
            os.close(os.open(release, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            pass
    return not worker.is_alive(), done.get('error'), done.get('station')


def attack_fe_files(tally, rng):
    from discus_ros.core.errors import ModelError
    good = {'mass': os.path.join(BOOM, 'boom_M.mtx'),
            'stiffness': os.path.join(BOOM, 'boom_K.mtx'),
            'grids': os.path.join(BOOM, 'boom_grids.csv')}
    kinds = ('FIFO', '/dev/zero', 'symlink to /dev/zero', 'directory', 'missing', 'empty',
             'random bytes', 'beyond the limit')
    for cache in ('on', 'off'):
        os.environ['DISCUS_FE_CACHE'] = cache
        for key in good:
            for kind in kinds:
                tmp = tempfile.mkdtemp(prefix='discus-attack-')
                bad = os.path.join(tmp, 'bad' + os.path.splitext(good[key])[1])
                if kind == 'FIFO':
                    os.mkfifo(bad)
                elif kind == '/dev/zero':
                    bad = '/dev/zero'
                elif kind == 'symlink to /dev/zero':
                    os.symlink('/dev/zero', bad)
                elif kind == 'directory':
                    os.mkdir(bad)
                elif kind == 'empty':
                    open(bad, 'w').close()
                elif kind == 'random bytes':
                    with open(bad, 'wb') as f:
                        f.write(bytes(rng.randrange(256) for _ in range(4096)))
                elif kind == 'beyond the limit':
                    with open(bad, 'wb') as f:
                        f.truncate(2 * 2 ** 20)         # sparse, 2 MiB > DISCUS_MAX_FILE_MB=1
                files = dict(good, **{key: bad})
                os.environ['DISCUS_MAX_FILE_MB'] = '1'
                finished, error, _ = bounded_load(boom_model(tmp, files), bad)
                del os.environ['DISCUS_MAX_FILE_MB']
                ok = finished and isinstance(error, ModelError) and '\n' not in str(error) \
                    and 'boom' in str(error)
                tally.record('fe-files', ok, f'{key} {kind} cache {cache}: {error!r}'[:200])
                shutil.rmtree(tmp, ignore_errors=True)
    os.environ.pop('DISCUS_FE_CACHE', None)


def attack_fe_cache(tally, rng, damages=150):
    import numpy as np
    tmp = tempfile.mkdtemp(prefix='discus-attack-cache-')
    os.environ['DISCUS_CACHE_DIR'] = os.path.join(tmp, 'cache')
    path = boom_model(tmp, {'mass': os.path.join(BOOM, 'boom_M.mtx'),
                            'stiffness': os.path.join(BOOM, 'boom_K.mtx'),
                            'grids': os.path.join(BOOM, 'boom_grids.csv')})
    os.environ['DISCUS_FE_CACHE'] = 'off'
    reference = bounded_load(path)[2].appendages[0]
    os.environ['DISCUS_FE_CACHE'] = 'on'
    bounded_load(path)
    folder = os.path.join(tmp, 'cache', 'fe')
    (name,) = os.listdir(folder)
    entry = os.path.join(folder, name)
    with open(entry, 'rb') as f:
        intact = f.read()
    values = [None, True, 0, -1, 1e308, 'x', [], {}, [[[]]], 'NaN']
    for i in range(damages):
        data = bytearray(intact)
        how = rng.choice(['byte', 'cut', 'insert', 'double', 'value'])
        if how == 'byte':
            at = rng.randrange(len(data))
            data[at] = rng.randrange(256)
        elif how == 'cut':
            data = data[:rng.randrange(len(data))]
        elif how == 'insert':
            at = rng.randrange(len(data))
            data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 64)))
        elif how == 'double':
            data = data + data
        else:
            doc = json.loads(intact)
            node, keys = doc, []
            while isinstance(node, (dict, list)) and node and rng.random() < 0.8:
                key = rng.choice(list(node)) if isinstance(node, dict) else \
                    rng.randrange(len(node))
                keys.append(key)
                parent, node = node, node[key]
            if keys:
                parent[keys[-1]] = rng.choice(values)
            data = json.dumps(doc).encode()
        with open(entry, 'wb') as f:
            f.write(data)
        finished, error, station = bounded_load(path)
        ok = finished and error is None
        if ok:
            got = station.appendages[0]
            ok = all(np.array_equal(getattr(got, k), getattr(reference, k)) for k in (
                'frequencies_hz', 'modal_masses', 'participation', 'center_of_mass',
                'inertia')) and got.mass == reference.mass and np.array_equal(
                got.mount_position, reference.mount_position)
        tally.record('fe-cache', ok, f'{how} #{i}: {error!r}'[:200])
    shutil.rmtree(tmp, ignore_errors=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seed', type=int, default=24)
    parser.add_argument('--domain', default=os.environ.get('DISCUS_TEST_DOMAIN_ID', '130'))
    parser.add_argument('--skip', nargs='*', default=[],
                        choices=['lifecycle', 'articulation', 'fe-files', 'fe-cache'])
    args = parser.parse_args()
    os.environ['DISCUS_TEST_DOMAIN_ID'] = args.domain
    os.environ.setdefault('DISCUS_CACHE_DIR', tempfile.mkdtemp(prefix='discus-attack-'))
    rng = random.Random(args.seed)
    tally = Tally()
    start = time.monotonic()
    for name, attack in (('articulation', attack_articulation), ('fe-files', attack_fe_files),
                         ('fe-cache', attack_fe_cache), ('lifecycle', attack_lifecycle)):
        if name not in args.skip:
            attack(tally, rng)
    tally.report()
    print(f'({time.monotonic() - start:.0f} s)')
    return 0 if all(tally.tried[s] == tally.held[s] for s in tally.tried) else 1


if __name__ == '__main__':
    sys.exit(main())
