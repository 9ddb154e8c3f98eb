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


#: A busy loop (never sleeps): the gaps in which the process had no CPU at all. No program,
#: in any language, runs on time through such a gap; it bounds what a 1 kHz loop can keep.
BUSY_LOOP = r"""
import sys, time
end = time.monotonic_ns() + int(float(sys.argv[1]) * 1e9)
limit = int(float(sys.argv[2]) * 1e6)
prev = time.monotonic_ns()
gaps = worst = 0
while prev < end:
    now = time.monotonic_ns()
    gap = now - prev
    if gap > limit:
        gaps += 1
    if gap > worst:
        worst = gap
    prev = now
print(gaps, worst)
"""

#: Wrenches at a fixed rate from a process of their own (a controller's command stream).
WRENCH_STREAM = r"""
import sys, time, rclpy
from rclpy.executors import ExternalShutdownException
from geometry_msgs.msg import WrenchStamped
topic, frame, rate = sys.argv[1], sys.argv[2], float(sys.argv[3])
rclpy.init()
node = rclpy.create_node('wrench_stream')
pub = node.create_publisher(WrenchStamped, topic, 10)
msg = WrenchStamped()
msg.header.frame_id = frame
msg.wrench.force.x = 1000.0
period = int(1e9 / rate)
try:
    while pub.get_subscription_count() == 0:
        time.sleep(0.01)
    next_ns = time.monotonic_ns()
    while rclpy.ok():
        now = time.monotonic_ns()
        if now < next_ns:
            time.sleep((next_ns - now) * 1e-9)
            continue
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        next_ns += period
        if now > next_ns + 10 * period:
            next_ns = now
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
"""


def busy_floor(seconds, gap_ms=1.0):
    """Return (gaps longer than ``gap_ms``, worst gap ms) of a busy loop alone."""
    out = subprocess.run([sys.executable, '-c', BUSY_LOOP, str(seconds), str(gap_ms)],
                         capture_output=True, text=True, timeout=seconds + 60).stdout.split()
    return int(out[0]), int(out[1]) * 1e-6


def start_wrench_stream(topic, frame, rate_hz):
    """Start a process publishing a constant wrench at ``frame`` on ``topic`` at ``rate_hz``."""
    return subprocess.Popen([sys.executable, '-c', WRENCH_STREAM, topic, frame, str(rate_hz)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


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
