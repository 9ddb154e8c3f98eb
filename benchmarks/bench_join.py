"""
Benchmark: how long one rclpy publish blocks while other processes join the ROS domain.

Issue 16, point 5 (docs/performance.md, "1 kHz output"). The 1 kHz runs of bench_ros
showed, now and then, the response node stopped for about 0.34 s just as the wrench
stream's process joined the domain: every DDS call of the node (a publish of the
integration thread, a take) was blocked, and rclpy holds the GIL during them, so the
whole process stood still. This reproduces it without the package: a thread of this
process publishes a Float64MultiArray at 1 kHz (to a subscriber in a process of its own,
as the benchmark's client) and times every ``publish`` call; a process then joins, publishes
WrenchStamped messages to this process's subscription at 1 kHz for 3 s and leaves, N times
in turn. Printed: the longest publish before any join, and per join. Asserts nothing.

The transport and the discovery range follow the environment
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` turns the shared-memory transport off,
``ROS_AUTOMATIC_DISCOVERY_RANGE`` is LOCALHOST unless set), for every process started
from here.

Usage: ``python benchmarks/bench_join.py [--joins 30]``.
"""

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from ros_client import load_text, machine  # noqa: E402, I100

#: The subscriber of the published topic, in a process of its own.
CLIENT = r"""
import rclpy
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import Float64MultiArray
rclpy.init()
node = rclpy.create_node('join_client')
node.create_subscription(Float64MultiArray, 'loads', lambda msg: None, 100)
try:
    rclpy.spin(node)
except (ExternalShutdownException, KeyboardInterrupt):
    pass
"""

#: A process joining the domain: a 1 kHz WrenchStamped stream for 3 s, then it leaves.
JOINER = r"""
import time, rclpy
from geometry_msgs.msg import WrenchStamped
rclpy.init()
node = rclpy.create_node('join_stream')
pub = node.create_publisher(WrenchStamped, 'wrench', 10)
end = time.monotonic() + 3.0
while time.monotonic() < end:
    pub.publish(WrenchStamped())
    time.sleep(0.001)
"""


class Publisher:
    """A thread publishing at 1 kHz, keeping the longest ``publish`` call since a reset."""

    def __init__(self, node, values=60):
        from std_msgs.msg import Float64MultiArray
        self._pub = node.create_publisher(Float64MultiArray, 'loads', 10)
        self._msg = Float64MultiArray(data=[0.0] * values)
        self._stop = threading.Event()
        self.worst = 0.0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        next_s = time.monotonic()
        while not self._stop.is_set():
            next_s += 0.001
            wait = next_s - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            t = time.perf_counter()
            self._pub.publish(self._msg)
            self.worst = max(self.worst, time.perf_counter() - t)

    def take_worst_ms(self):
        """Return the longest publish (ms) since the previous call, and start anew."""
        worst, self.worst = self.worst, 0.0
        return 1e3 * worst

    def close(self):
        self._stop.set()
        self._thread.join()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--joins', type=int, default=30, help='processes joining, in turn')
    args = parser.parse_args()
    os.environ['ROS_DOMAIN_ID'] = str(random.randint(1, 100))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='bench-join-log-'))
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    transports = os.environ.get('FASTDDS_BUILTIN_TRANSPORTS', 'DEFAULT (SHM and UDPv4)')
    print(f'# bench_join: {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, {machine()}; '
          f'Fast DDS transports {transports}; discovery range '
          f'{os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}')
    rclpy.init()
    node = rclpy.create_node('join_probe')
    node.create_subscription(WrenchStamped, 'wrench', lambda msg: None, 100)
    client = subprocess.Popen([sys.executable, '-c', CLIENT])
    publisher = Publisher(node)
    try:
        time.sleep(4.0)                 # the client matched
        publisher.take_worst_ms()
        time.sleep(2.0)
        print(f'no process joining, 2 s: longest publish {publisher.take_worst_ms():.2f} ms '
              f'(load {load_text()})')
        worst = []
        for i in range(args.joins):
            subprocess.run([sys.executable, '-c', JOINER], check=False)
            time.sleep(0.5)
            worst.append(publisher.take_worst_ms())
            print(f'join {i + 1}: longest publish {worst[-1]:.2f} ms', flush=True)
        long = [w for w in worst if w > 100.0]
        listed = f' ({", ".join(f"{w:.0f}" for w in long)} ms)' if long else ''
        print(f'{len(long)} of {len(worst)} joins blocked a publish for more than 100 ms'
              f'{listed}; median of the longest per join {sorted(worst)[len(worst) // 2]:.2f} '
              f'ms (load {load_text()})')
    finally:
        publisher.close()
        client.send_signal(signal.SIGINT)
        try:
            client.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            client.kill()
            client.wait()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
