"""
ModelWorker: response models built in a worker process, and its failures.

References: the same model built in this process (frequencies, modes, the
Recovery output of random states, the input maps: equal to round-off), and a
LiveConfiguration change prepared without a worker (the carried state equal
to round-off). Failures: a bad configuration, an exception of another kind, a
worker killed during a request and between requests, a timeout: each one line
(a DiscusError), and the next request is served.

A request held in the worker reads a FIFO whose write end the test opens only once the
worker has opened the read end (that open is the handshake: the request is in the
worker) and keeps open without writing: the request never ends by itself.
"""

import errno
import os
import pathlib
import signal
import threading
import time

from conftest import wait_for
from discus_ros.core.errors import DiscusError
from discus_ros.core.model import load_model
from discus_ros.core.realtime import build_model, error_line, LiveConfiguration, ModelWorker
from discus_ros.core.response import ConfigurationCache
import numpy as np
import pytest
from repo_paths import SKYLAB


@pytest.fixture(scope='module')
def skylab():
    return load_model(SKYLAB)


@pytest.fixture(scope='module')
def worker():
    w = ModelWorker(start=True)
    yield w
    w.close()


def raise_multiline():
    raise ValueError('first line\n   second line')


def assert_same_model(a, b):
    np.testing.assert_allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-12)
    assert a.interface_names == b.interface_names and a.frame_names == b.frame_names
    assert a.pose_names == b.pose_names and a.mode_count == b.mode_count
    # Mode signs may differ between two solves only if the solver is not deterministic:
    # compare what does not depend on them, the outputs of the same physical state.
    rng = np.random.default_rng(4)
    q = rng.normal(size=a.system.dof)
    qd = rng.normal(size=a.system.dof)
    m = a.system.mass
    xa, va = a.basis.T @ (m @ q), a.basis.T @ (m @ qd)
    xb, vb = b.basis.T @ (m @ q), b.basis.T @ (m @ qd)
    feed = np.zeros(a.input_maps.shape[1] - a.n_modal)
    ya = a.recovery.apply(xa, va, feed)
    yb = b.recovery.apply(xb, vb, feed)
    np.testing.assert_allclose(ya, yb, rtol=1e-9, atol=1e-9 * np.abs(ya).max())
    np.testing.assert_allclose(a.basis @ a.basis.T, b.basis @ b.basis.T, atol=1e-10)


def test_model_built_in_the_worker_equals_the_one_built_here(skylab, worker):
    cache = ConfigurationCache(skylab)
    conf = cache.initial.with_vehicle('Rescue_CSM').with_angle('OWS_SA_1', 0.3)
    here = build_model(skylab, conf, {'damping_ratio': 0.01})
    there = worker.build(skylab, conf, {'damping_ratio': 0.01})
    assert there is not here and there.basis.flags.writeable
    assert_same_model(here, there)
    assert worker.last_seconds > 0.0


def test_bad_configuration_and_other_exceptions_are_one_line(skylab, worker):
    cache = ConfigurationCache(skylab)
    bad = cache.initial.with_vehicle('Nope')
    with pytest.raises(DiscusError, match=r"^dock 'Nope': not a vehicle of the model"):
        worker.build(skylab, bad, {})
    with pytest.raises(DiscusError, match=r"^ModuleNotFoundError: No module named 'test_w"):
        worker.call(raise_multiline)        # this test module is not importable there
    assert error_line(ValueError('first line\n   second line')) == \
        'ValueError: first line second line'
    with pytest.raises(DiscusError, match=r'^ValueError: invalid literal for int'):
        worker.call(int, 'x')
    with pytest.raises(DiscusError, match='not sent'):
        worker.call(len, threading.Lock())          # does not pickle
    assert worker.call(sum, [1, 2, 3]) == 6         # and the worker still serves


def block_in_worker(worker, fifo):
    """Start a request that blocks in the worker on ``fifo``; return (thread, its outcome)."""
    outcome = []

    def blocked():
        try:
            outcome.append(worker.call(pathlib.Path.read_text, fifo))
        except DiscusError as exc:
            outcome.append(exc)
    thread = threading.Thread(target=blocked)
    thread.start()
    return thread, outcome


def held_in_worker(fifo, timeout=60.0):
    """
    Return the write end of ``fifo`` once the worker has opened its read end.

    A non-blocking open for writing fails (ENXIO) while no reader has the FIFO open:
    it succeeds once the request is in the worker, which then waits for data.
    """
    def opened():
        try:
            return os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno != errno.ENXIO:
                raise
            return None
    fd = wait_for(opened, timeout)
    assert fd, 'the request did not reach the worker'
    return fd


def gone(pid):
    """Return whether process ``pid`` no longer exists (reaped)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_killed_worker_is_an_error_line_and_the_next_request_works(skylab, tmp_path):
    fifo = tmp_path / 'held'
    os.mkfifo(fifo)
    w = ModelWorker(start=True)
    fd = None
    try:
        assert w.call(os.getpid) == w.pid
        thread, outcome = block_in_worker(w, fifo)
        pid = w.pid
        fd = held_in_worker(fifo)
        os.kill(pid, signal.SIGKILL)
        thread.join(60.0)
        assert not thread.is_alive()
        assert isinstance(outcome[0], DiscusError)
        assert str(outcome[0]).startswith('re-synthesis worker died (killed by signal 9)')
        assert '\n' not in str(outcome[0])
        conf = ConfigurationCache(skylab).initial.with_vehicle('Rescue_CSM')
        model = w.build(skylab, conf, {})           # a new worker, the station sent again
        assert 'Rescue_CSM' in model.interface_names
        assert w.pid != pid and w.restarts == 1 and w.failures == 1
        # Killed between requests: replaced before the next one is sent.
        pid = w.pid
        os.kill(pid, signal.SIGKILL)
        assert wait_for(lambda: w.pid is None, 30.0)    # the kill is delivered asynchronously
        assert w.call(os.getpid) == w.pid != pid
        assert w.restarts == 2 and w.failures == 1
    finally:
        if fd is not None:
            os.close(fd)
        w.close()
    assert w.pid is None


def test_a_request_beyond_the_timeout_stops_the_worker():
    w = ModelWorker(timeout_s=0.5, start=True)
    try:
        pid = w.pid
        with pytest.raises(DiscusError, match='no answer within 0.5 s'):
            w.call(time.sleep, 30.0)
        assert w.pid is None
        assert wait_for(lambda: gone(pid), 30.0)    # the worker is gone (killed and reaped)
        assert w.call(sum, [2, 3]) == 5
    finally:
        w.close()


def test_local_worker_builds_here_without_a_process(skylab):
    w = ModelWorker(local=True, start=True)
    assert w.pid is None
    assert w.call(os.getpid) == os.getpid()
    conf = ConfigurationCache(skylab).initial
    assert w.build(skylab, conf, {}).mode_count > 0
    assert w.pid is None


def test_live_change_prepared_in_the_worker_carries_the_same_state(skylab, worker):
    from discus_ros.core.response import ResponseSimulator
    states = []
    for builder in (None, worker):
        live = LiveConfiguration(skylab, {}, builder=builder)
        sim = ResponseSimulator(live.model)
        sim.step(0.7, {'csm_docking_port': [500.0, -200.0, 300.0, 0.0, 40.0, 0.0]})
        change = live.dock('Rescue_CSM', [-0.03, 0.0, 0.01, 0.0, 0.0, 0.0], 0)
        live.prepare(change)
        assert change.ready and change.resynthesis_s > 0.0
        model, x, v = live.carry(change, *sim.modal_coordinates())
        sim.reconfigure(model, x, v)
        states.append((sim.coordinates(drift=True), model.basis @ v,
                       sim.interface_load_array()))
    for here, there in zip(*states):
        np.testing.assert_allclose(there, here, rtol=1e-9, atol=1e-9 * np.abs(here).max())


def test_close_during_a_request_ends_it_and_refuses_later_ones(tmp_path):
    fifo = tmp_path / 'held'
    os.mkfifo(fifo)
    w = ModelWorker(start=True)
    assert w.call(sum, [1]) == 1
    thread, outcome = block_in_worker(w, fifo)
    fd = held_in_worker(fifo)
    try:
        pid = w.pid
        w.close()
        thread.join(60.0)       # the request never ends by itself: close ended it
        assert not thread.is_alive()
    finally:
        os.close(fd)
    assert isinstance(outcome[0], DiscusError) and 'died' in str(outcome[0])
    with pytest.raises(DiscusError, match='closed'):
        w.call(sum, [1])
    assert wait_for(lambda: gone(pid), 30.0)


def test_close_of_an_idle_worker_ends_it_at_once():
    """
    An idle worker ends at close: killed, not left to start or to notice its input close.

    One still starting (closed right after its start: it is importing the core) and one
    ready are both killed before their pipes close (a ready one seeing its input close
    would exit by itself, at a time of its choosing), and reaped within ``close``.
    """
    for ready in (False, True):
        w = ModelWorker(start=True)
        if ready:
            assert w.call(sum, [1]) == 1
        proc = w._proc
        w.close()
        assert w.pid is None and gone(proc.pid)         # reaped within close()
        assert proc.returncode == -signal.SIGKILL, ready


def test_the_worker_runs_one_blas_thread(worker):
    from threadpoolctl import threadpool_info
    pools = [p for p in worker.call(threadpool_info) if p.get('user_api') == 'blas']
    assert pools and all(p['num_threads'] == 1 for p in pools), pools
    assert worker.call(os.getpriority, os.PRIO_PROCESS, 0) >= os.getpriority(os.PRIO_PROCESS, 0)
