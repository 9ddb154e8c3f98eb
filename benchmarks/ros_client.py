"""
The ROS client side of the benchmarks: a node spun by hand, node subprocesses, a sleep loop.

Shared by ``bench_ros.py`` and ``bench_launch.py``; asserts nothing.
"""

import os
import platform
import subprocess
import sys
import time

import numpy as np
import yaml


SLEEP_LOOP = r"""
import signal, sys, time
period = int(1e9 / float(sys.argv[1]))
end = time.monotonic_ns() + int(float(sys.argv[2]) * 1e9)
def finish(signum, frame):
    global end
    end = 0
signal.signal(signal.SIGTERM, finish)
ticks = missed = worst = 0
next_ns = time.monotonic_ns()
while True:
    now = time.monotonic_ns()
    if now > end:
        break
    if next_ns > now:
        time.sleep((next_ns - now) * 1e-9)
        continue
    ticks += 1
    worst = max(worst, now - next_ns)
    next_ns += period
    if now >= next_ns:
        skipped = (now - next_ns) // period + 1
        missed += skipped
        next_ns += skipped * period
print(ticks, missed, worst)
"""


def percentiles(samples_s):
    """Return (p50, p99, n) in milliseconds."""
    arr = 1e3 * np.asarray(samples_s)
    return float(np.percentile(arr, 50)), float(np.percentile(arr, 99)), len(arr)


def discus(*args):
    """Return the command running ``discus ARGS`` in this environment."""
    return [sys.executable, '-m', 'discus_ros.cli'] + [str(a) for a in args]


def stop(proc, timeout=10.0):
    """SIGINT, then SIGKILL (as ``discus launch`` stops its nodes)."""
    from discus_ros.commands.launch import stop as stop_all
    stop_all([proc], timeout)


class Client:
    """This process's node, spun by hand."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        rclpy.init()
        self.node = rclpy.create_node('bench_client')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError(f'timed out waiting for {what}')
            # spin_once returns right after a callback: a long timeout adds no latency, only
            # fewer idle wake-ups competing with the node for the 2 cores.
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            self.executor.spin_once(timeout_sec=min(0.05, left))

    def close(self):
        import rclpy
        self.node.destroy_node()
        rclpy.try_shutdown()


def start_sleep_floor(rate_hz, seconds):
    """Start a bare Python sleep loop on a grid (no ROS): what the machine allows meanwhile."""
    return subprocess.Popen([sys.executable, '-c', SLEEP_LOOP, str(rate_hz), str(seconds)],
                            stdout=subprocess.PIPE, text=True)


def sleep_floor_result(proc, seconds=None):
    """
    Return (wake-ups, periods without one, worst lateness ms) of a started sleep loop.

    ``seconds`` None: stop it now (SIGTERM) instead of waiting for its end.
    """
    if seconds is None:
        proc.terminate()
        seconds = 0.0
    out = proc.communicate(timeout=seconds + 60)[0].split()
    return int(out[0]), int(out[1]), int(out[2]) * 1e-6


def first_child(model):
    with open(model) as f:
        data = yaml.safe_load(f)
    return data['modules'][1]['name'], data['modules'][0]['name']


def load_text():
    """Return the load averages (1, 5, 15 min) as text."""
    return '/'.join(f'{v:.2f}' for v in os.getloadavg())


def machine():
    cpu = platform.processor() or 'unknown CPU'
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    load = ', '.join(f'{v:.2f}' for v in os.getloadavg())
    return f'{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, load {load}'
