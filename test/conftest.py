"""
Test isolation, ROS fixtures and the FE cache fixture.

At import (before any test creates a ROS context) every test run gets its own
random ``ROS_DOMAIN_ID`` (``DISCUS_TEST_DOMAIN_ID`` pins it), localhost-only
discovery and a private ``ROS_LOG_DIR``, inherited by the node subprocesses, so
parallel runs on one machine never see each other's nodes.
"""

import atexit
import os
import random
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import pytest

# DISCUS_TEST_DOMAIN_ID pins the domain (several suites run side by side on one machine).
os.environ['ROS_DOMAIN_ID'] = (os.environ.get('DISCUS_TEST_DOMAIN_ID')
                               or str(random.SystemRandom().randint(1, 100)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
os.environ['ROS_LOG_DIR'] = tempfile.mkdtemp(prefix='discus-ros-log-')
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
# The FE component cache of the run (never the user's; subprocesses inherit it).
os.environ['DISCUS_CACHE_DIR'] = tempfile.mkdtemp(prefix='discus-cache-')
# Both are the run's own: removed when it ends (they were left behind in /tmp, one pair a run).
for _run_dir in (os.environ['ROS_LOG_DIR'], os.environ['DISCUS_CACHE_DIR']):
    atexit.register(shutil.rmtree, _run_dir, ignore_errors=True)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE_MODEL = os.path.join(ROOT, 'config', 'example_station.yaml')


#: Least time any wait of the suite gives its condition (s; ``DISCUS_TEST_HANG_S``). A wait's
#: timeout is a hang guard, not a bound on the time something takes: on a machine whose
#: cores are all busy a node subprocess took more than 10 s to start and answer (load 11).
HANG_S = float(os.environ.get('DISCUS_TEST_HANG_S', '120'))


def wait_for(predicate, timeout=10.0, interval=0.005):
    """
    Poll ``predicate`` until it is true; return its last value (false on timeout).

    The node tests wait on conditions this way (the executor spins in its own
    thread), never with a fixed sleep for pacing. ``timeout`` is raised to
    :data:`HANG_S` at least: a wait fails only when the condition never comes.
    """
    deadline = time.monotonic() + max(timeout, HANG_S)
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval)


class Collector:
    """Subscription storing the messages of one topic (thread-safe)."""

    def __init__(self, node, msg_type, topic, qos=10):
        self.messages = []
        self._lock = threading.Lock()
        node.create_subscription(msg_type, topic, self._store, qos)

    def _store(self, msg):
        with self._lock:
            self.messages.append(msg)

    def last(self):
        """Return the last message (None: none yet)."""
        with self._lock:
            return self.messages[-1] if self.messages else None

    def count(self):
        """Return the number of messages received."""
        with self._lock:
            return len(self.messages)

    def received(self):
        """Return a copy of the messages received."""
        with self._lock:
            return list(self.messages)


def diagnostic_values(msg, name_part):
    """Return key -> value of the first status of a DiagnosticArray naming ``name_part``."""
    for status in msg.status:
        if name_part in status.name:
            return {kv.key: kv.value for kv in status.values}
    return None


class RosHarness:
    """A private ROS context with a MultiThreadedExecutor spinning in a thread."""

    def __init__(self):
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self.nodes = []
        self._closing = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        from discus_ros.ros.main import spin
        from rclpy.executors import ExternalShutdownException
        try:
            spin(self.executor)
        except (ExternalShutdownException, KeyboardInterrupt):
            pass
        except Exception:  # noqa: B902
            # rclpy: a task finishing while shutdown() destroys the executor's guard
            # condition raises InvalidHandle in spin_once; only a failure before close counts.
            if not self._closing:
                raise

    def add(self, node):
        """Add ``node`` to the executor and return it."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name):
        """Create, add and return a plain helper node."""
        from rclpy.node import Node
        return self.add(Node(name, context=self.context))

    def call(self, client, request, timeout=10.0, resend_s=5.0):
        """
        Call a service and return the response (fails the test on timeout).

        ``service_is_ready`` can turn true when the request is matched but not yet the
        response (a known DDS race with a service in another process): the answer is then
        lost. The request is sent again every ``resend_s`` seconds until one answer arrives
        (the services called this way are idempotent: get_modes, reset, the lifecycle-free
        Trigger services), so a lost answer costs seconds, not the test.
        """
        assert wait_for(client.service_is_ready, timeout), f'{client.srv_name} not available'
        done = threading.Event()
        futures = []
        deadline = time.monotonic() + max(timeout, HANG_S)
        while True:
            future = client.call_async(request)
            future.add_done_callback(lambda _: done.set())
            futures.append(future)
            left = deadline - time.monotonic()
            if done.wait(max(0.0, min(resend_s, left))) or left <= resend_s:
                break
        assert done.wait(max(0.0, deadline - time.monotonic())), \
            f'{client.srv_name}: no answer within {timeout} s'
        return next(f.result() for f in futures if f.done())

    def close(self):
        """Shut everything down and join the spin thread."""
        import rclpy
        self._closing = True
        self.executor.shutdown(timeout_sec=5.0)
        for node in self.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=10.0)


@pytest.fixture
def ros():
    """Yield a :class:`RosHarness`; tear it down afterwards."""
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()


def discus_command():
    """Return the command starting ``discus`` from this environment."""
    script = os.path.join(os.path.dirname(sys.executable), 'discus')
    if os.path.exists(script):
        return [script]
    return [sys.executable, '-m', 'discus_ros.cli']


def stop_process(proc, timeout=10.0):
    """Stop a process: SIGINT, then SIGKILL after ``timeout``; return its exit status."""
    from discus_ros.commands.launch import stop
    stop([proc], max(timeout, HANG_S))
    return proc.returncode


class Processes:
    """Start ``discus ...`` subprocesses and always reap them."""

    def __init__(self, tmp_path):
        self._tmp = tmp_path
        self.procs = []

    def start(self, *args):
        """Start ``discus ARGS`` with output to a log file; return the Popen."""
        log = open(self._tmp / f'proc{len(self.procs)}.log', 'w+b')
        proc = subprocess.Popen(discus_command() + [str(a) for a in args], stdout=log,
                                stderr=subprocess.STDOUT, env=dict(os.environ))
        proc.log = log
        self.procs.append(proc)
        return proc

    @staticmethod
    def output(proc):
        """Return what ``proc`` printed so far."""
        proc.log.flush()
        proc.log.seek(0)
        return proc.log.read().decode(errors='replace')

    def close(self):
        """Stop and reap every process."""
        for proc in self.procs:
            stop_process(proc)
            proc.log.close()


@pytest.fixture
def processes(tmp_path):
    """Yield a :class:`Processes`; every process is stopped afterwards."""
    procs = Processes(tmp_path)
    try:
        yield procs
    finally:
        procs.close()


@pytest.fixture
def fe_reductions(tmp_path, monkeypatch):
    """Use a private FE cache directory; return the list counting the reductions run."""
    from discus_ros.core.fe import appendage as fe_appendage
    monkeypatch.setenv('DISCUS_CACHE_DIR', str(tmp_path / 'cache'))
    monkeypatch.delenv('DISCUS_FE_CACHE', raising=False)
    calls = []
    real = fe_appendage.load_component

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)
    monkeypatch.setattr(fe_appendage, 'load_component', counted)
    return calls


@pytest.fixture
def saved_figures(monkeypatch):
    """Return the list of the figures ``plotting.save_figure`` saves during the test, in order."""
    from discus_ros import plotting
    figures = []
    save = plotting.save_figure

    def keep(fig, path):
        figures.append(fig)
        return save(fig, path)

    monkeypatch.setattr(plotting, 'save_figure', keep)
    return figures


def simulate_files(folder, model, events, dt, duration=2.0):
    """
    Write ``model`` (a dict) and a scenario of ``events``, run ``discus simulate`` once.

    With ``--csv``, ``--bag`` and ``--json`` (its standard output kept as a file); return the
    paths: ``model``, ``scenario``, ``csv``, ``bag``, ``json``.
    """
    import contextlib
    import io

    import yaml
    from discus_ros.cli import main as cli_main
    paths = {'model': folder / 'model.yaml', 'scenario': folder / 'scenario.yaml',
             'csv': folder / 'run.csv', 'bag': folder / 'run_bag', 'json': folder / 'run.json'}
    paths['model'].write_text(yaml.safe_dump(model))
    paths['scenario'].write_text(yaml.safe_dump({'events': events}))
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli_main(['simulate', str(paths['model']), '--scenario', str(paths['scenario']),
                         '--duration', f'{duration:g}', '--dt', str(dt), '--csv',
                         str(paths['csv']), '--bag', str(paths['bag']), '--json']) == 0
    paths['json'].write_text(out.getvalue())
    return paths
