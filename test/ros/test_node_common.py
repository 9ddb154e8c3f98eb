"""
Node plumbing (node_common, node_params): parameter checks, start-up and run-time refusals, main().

A parameter is checked by the same function at start (one error line, exit
status 2) and in the set-parameters callback (``successful=False`` with the
reason). Times and rates that would not fit a 64-bit nanosecond count, or round
to 0 ns, are refused instead of crashing the conversion.
"""

import math
import re
import subprocess
import sys

from conftest import EXAMPLE_MODEL, ROOT, wait_for
import pytest


@pytest.mark.parametrize('check, value, match', [
    (('rate_hz', {}), 0.0, 'must be a finite number > 0'),
    (('rate_hz', {}), math.inf, 'finite number > 0'),
    (('rate_hz', {}), 1e-300, 'not representable'),
    (('rate_hz', {}), 1e300, 'not representable'),                # a period of 0 ns
    (('rate_hz', {'zero': '0: off'}), -1.0, r'>= 0 \(0: off\)'),
    (('rate_hz', {'high': 100.0, 'zero': '0: off'}), 100.5, r'in \[0, 100\]'),
    (('duration_s', {}), 1e300, 'not representable'),
    (('duration_s', {}), 1e-12, 'not representable'),             # 0 ns
    (('duration_s', {}), -1.0, '> 0'),
    (('real', {}), math.nan, 'finite number'),
    (('integer', {'note': '0: all'}), -3, r'integer >= 0 \(0: all\)'),
    (('integer', {}), True, 'integer'),
    (('flag', {}), 1, 'true or false'),
    (('text', {}), '', 'file name'),
    (('choice', ('a', 'b')), 'c', "'a', 'b'"),
], ids=lambda v: repr(v) if not isinstance(v, tuple) else v[0])
def test_checks_refuse_with_a_reason(check, value, match):
    from discus_ros.ros import parameters as node_params
    factory, args = check
    fn = getattr(node_params, factory)
    made = fn(*args) if isinstance(args, tuple) else fn(**args)
    reason = made('x', value)
    assert reason and reason.startswith('x') and '\n' not in reason
    assert re.search(match, reason), reason


@pytest.mark.parametrize('check, value', [
    (('rate_hz', {}), 1e-9), (('rate_hz', {}), 1e9), (('rate_hz', {'zero': 'off'}), 0.0),
    (('duration_s', {}), 1e-9), (('duration_s', {}), 9.2e9), (('real', {}), -5.0),
    (('integer', {}), 0), (('flag', {}), False), (('text', {}), 'f.yaml'),
    (('choice', ('a', 'b')), 'b'),
])
def test_checks_accept_representable_values(check, value):
    from discus_ros.ros import parameters as node_params
    factory, args = check
    fn = getattr(node_params, factory)
    made = fn(*args) if isinstance(args, tuple) else fn(**args)
    assert made('x', value) is None


def response_node(ros, **params):
    from rclpy.parameter import Parameter
    from discus_ros.nodes.response_node import ResponseNode
    params.setdefault('model_file', EXAMPLE_MODEL)
    return ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()]))


@pytest.mark.parametrize('name, value, match', [
    ('rate_hz', 1e-300, 'not representable'), ('rate_hz', 1e300, r'in \(0, 1e\+06\]'),
    ('wrench_timeout_s', 1e300, 'not representable'),
    ('wrench_timeout_s', 1e-12, 'not representable'),
    ('max_stamp_lead_s', 1e300, 'not representable'),
    ('marker_rate_hz', 1e-300, 'not representable'),
    ('publish_rate_hz', 1e-300, 'not representable'),
    ('publish_rate_hz', 2e4, r'in \[0, 10000\]'),
    ('max_force_n', 0.0, r'in \(0, 1e\+12\]'), ('max_torque_nm', 1e300, r'in \(0, 1e\+13\]'),
    ('deformation_scale', 1e300, r'in \[-1e\+09, 1e\+09\]'),
    ('damping_ratio', 1e300, r'<= 10'),
])
def test_response_node_refuses_unrepresentable_values_at_start(ros, name, value, match):
    from discus_ros.core.errors import DiscusError
    with pytest.raises(DiscusError) as info:
        response_node(ros, **{name: value})
    text = str(info.value)
    assert text.startswith(f'parameter {name}: ') and re.search(match, text), text
    assert '\n' not in text


def test_response_node_refuses_at_run_time_with_the_same_reason(ros):
    from rclpy.parameter import Parameter
    node = response_node(ros, rate_hz=50.0)
    for name, value in [('rate_hz', 1e-300), ('wrench_timeout_s', 1e300),
                        ('max_stamp_lead_s', 1e-12), ('marker_rate_hz', 1e-300),
                        ('publish_rate_hz', 60.0)]:
        res = node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and name in res.reason, (name, res.reason)
        assert node.get_parameter(name).value != value
    # A valid change still goes through; a batch with one bad value changes nothing.
    assert node.set_parameters([Parameter('wrench_timeout_s', value=2.0)])[0].successful
    res = node.set_parameters_atomically([Parameter('wrench_timeout_s', value=3.0),
                                          Parameter('rate_hz', value=-1.0)])
    assert not res.successful and 'rate_hz' in res.reason
    assert node.get_parameter('wrench_timeout_s').value == 2.0


def test_modal_server_refuses_unrepresentable_animation_times(ros):
    from rclpy.parameter import Parameter
    from discus_ros.core.errors import DiscusError
    from discus_ros.nodes.modal_server import ModalServer
    with pytest.raises(DiscusError, match='parameter animation_rate_hz: .*not representable'):
        ModalServer(context=ros.context, parameter_overrides=[
            Parameter('model_file', value=EXAMPLE_MODEL),
            Parameter('animation_rate_hz', value=1e-300)])
    server = ros.add(ModalServer(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL)]))
    for name, value in [('animation_rate_hz', 1e-300), ('animation_period_s', 1e300)]:
        res = server.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and 'not representable' in res.reason, res.reason


def test_bad_parameter_at_start_is_one_line_and_exit_2(processes):
    proc = processes.start('run', 'response_node', '--ros-args', '-p',
                           f'model_file:={EXAMPLE_MODEL}', '-p', 'rate_hz:=1e-300')
    proc.wait(timeout=60.0)
    out = processes.output(proc)
    assert proc.returncode == 2, out
    lines = [line for line in out.splitlines() if 'error' in line]
    assert lines == [lines[0]] and lines[0].startswith('response_node: error: parameter rate_hz')
    assert 'Traceback' not in out


def test_no_node_imports_the_other():
    code = ('import sys, importlib; importlib.import_module(sys.argv[1]); '
            'print(sorted(m for m in sys.modules if m.startswith("discus_ros.")))')
    for node, other in (('response_node', 'modal_server'), ('modal_server', 'response_node')):
        done = subprocess.run([sys.executable, '-c', code, f'discus_ros.nodes.{node}'],
                              cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        assert f'discus_ros.nodes.{other}' not in done.stdout
        assert 'discus_ros.ros.loader' in done.stdout


def test_run_node_limits_blas_threads_and_sets_the_switch_interval():
    """The main pattern with its process settings, on a probe executor that stops at once."""
    code = """
import sys
import numpy, scipy.linalg
from rclpy.node import Node
from threadpoolctl import threadpool_info
from discus_ros.ros.main import run_node


class Probe:
    def add_node(self, node):
        pass

    def spin(self):
        threads = sorted({i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas'})
        print(threads, round(sys.getswitchinterval() * 1e6))
        raise KeyboardInterrupt


sys.exit(run_node('probe', lambda: Node('probe'), Probe, ['probe'], blas_threads=1,
                  switch_interval_s=0.0002))
"""
    done = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ['[1]', '200'], done.stdout      # 1 thread, 200 us


class _Logger:
    def __init__(self):
        self.lines = []

    def warning(self, message):
        self.lines.append(message)

    error = warning


class _Node:
    def __init__(self):
        self.logger = _Logger()

    def get_logger(self):
        return self.logger


def test_keyed_warnings_memory_is_bounded_under_unique_keys():
    import tracemalloc
    from discus_ros.ros.diagnostics import KeyedWarnings
    node = _Node()
    warnings = KeyedWarnings(node, period_s=60.0, max_keys=64)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for i in range(100000):                   # a peer sending a new frame id each time
        warnings.warn(('unknown_frame', f'frame{i}' + 'x' * 80), f'dropped {i}')
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    assert warnings.keys == 64 and warnings.suppressed == 100000 - 64
    assert len(node.logger.lines) == 65        # 64 keys, then one summary a period
    assert 'more than 64 distinct sources' in node.logger.lines[-1]
    assert grown < 200000, grown               # unbounded: about 20 MB
    warnings.warn(('unknown_frame', 'frame0' + 'x' * 80), 'again')
    assert len(node.logger.lines) == 65        # still throttled within its period


def test_keyed_warnings_forget_keys_once_their_period_passed(monkeypatch):
    import types
    from discus_ros.ros import diagnostics
    clock = [100.0]         # the module's monotonic clock, moved by hand
    monkeypatch.setattr(diagnostics, 'time', types.SimpleNamespace(monotonic=lambda: clock[0]))
    node = _Node()
    warnings = diagnostics.KeyedWarnings(node, period_s=0.05, max_keys=4)
    for i in range(4):
        warnings.warn(i, f'w{i}')
    clock[0] += 0.049                       # within the period: all four remembered
    warnings.warn(9, 'w9')
    assert warnings.keys == 4 and warnings.suppressed == 1
    assert 'more than 4 distinct sources' in node.logger.lines[-1]
    clock[0] += 0.002                       # their period has passed: forgotten
    warnings.warn(9, 'w9')
    assert warnings.keys == 1 and node.logger.lines[-1] == 'w9'


def test_background_loader_installs_the_latest_request_only(ros):
    import threading
    from discus_ros.ros.loader import BackgroundLoader
    node = ros.node('loader_probe')
    installed, gate = [], threading.Event()
    loader = BackgroundLoader(node, lambda key, model, error: installed.append((key, model,
                                                                                error)), 'a')

    def slow(value):
        def build():
            gate.wait(10.0)
            return value
        return build
    first = loader.request('b', slow('B'))
    second = loader.request('c', slow('C'))          # supersedes b while b loads
    assert loader.loading == 'c'
    gate.set()
    assert loader.wait(second, 10.0) is None and loader.wait(first, 1.0) == 'superseded'
    assert installed == [('c', 'C', None)] and loader.in_service == 'c'

    def fail():
        raise ValueError('broken file')
    third = loader.request('d', fail)
    assert loader.wait(third, 10.0) == 'ValueError: broken file'
    assert installed[-1] == ('d', None, 'ValueError: broken file')
    assert loader.in_service == 'c' and loader.failures == 1 and loader.loading is None
    problems, values = loader.status()
    assert problems == [('WARN', 'last model load failed: ValueError: broken file')]
    assert values['failed_loads'] == 1 and values['reloads'] == 1
    assert loader.request('c', fail) is None          # the model in service: nothing to do
    assert loader.wait(loader.request('c', slow('C2'), force=True), 10.0) is None
    assert installed[-1] == ('c', 'C2', None) and loader.last_error == ''


def test_summarise_orders_by_level():
    from discus_ros.ros.diagnostics import summarise
    from discus_ros.ros.convert import ERROR, OK
    assert summarise([], 'running') == (OK, 'running')
    assert summarise([('WARN', 'w'), ('ERROR', 'e'), ('OK', 'o')], 'running') == (
        ERROR, 'e; w; o')


def test_fair_lock_hands_over_in_arrival_order_and_is_reentrant():
    """A thread releasing and taking it again queues behind those waiting (RLock would not)."""
    import threading
    from discus_ros.ros.ticker import FairLock
    lock, order = FairLock(), []
    with lock:
        with lock:                          # reentrant
            pass

        def take(k):
            lock.acquire()
            order.append(k)
            lock.release()
        threads = [threading.Thread(target=take, args=(k,)) for k in range(3)]
        for k, thread in enumerate(threads):
            thread.start()
            assert wait_for(lambda: len(lock._waiters) == k + 1, 10.0)   # queued in turn
    # Released: the waiters in order, and this thread, asking again at once, after them.
    with lock:
        order.append('again')
    for thread in threads:
        thread.join(10.0)
    assert order == [0, 1, 2, 'again']
    with pytest.raises(RuntimeError, match='does not hold'):
        lock.release()
