"""
Benchmark of ``discus launch`` both ways (issue 17, point 4); prints figures, asserts nothing.

Both nodes on the Skylab model, started either as two ``discus run``
subprocesses (``discus launch``) or in one process (``discus launch
--single-process``: one context, one executor), alternately, on a private ROS
domain with localhost discovery; this process is the client (a GNC stack's
node). Measured per way:

1. the wrench-to-load latency: from a wrench published here to the first
   ``interface_loads`` message reflecting it (station at rest, loads exactly
   zero, ``reset`` between samples, the wrench sent at a random phase of the
   output period), 1 kHz integration, 100 Hz output;
2. the ``get_modes`` round trip (std_srvs/Trigger);
3. the time from the launch to the first ``interface_loads`` message here.

Usage: ``python benchmarks/bench_launch.py [--samples N] [--rounds R]``.
"""

import argparse
import os
import random
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))

from ros_client import Client, discus, first_child, machine, percentiles, stop  # noqa: E402

SKYLAB = os.path.join(os.path.dirname(HERE), 'config', 'skylab.yaml')
WAYS = (('two processes (discus launch)', ()),
        ('one process (discus launch --single-process)', ('--single-process',)))


def start(way, ns):
    return subprocess.Popen(discus('launch', *way, '--ros-args', '-p', f'model_file:={SKYLAB}',
                                   '-p', 'rate_hz:=1000.0', '-p', 'publish_rate_hz:=100.0',
                                   '-p', 'wrench_timeout_s:=1000.0', '-r', f'__ns:={ns}'),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def measure(client, way, ns, samples_wanted):
    """Return (latencies s, get_modes round trips s, time to the first output s)."""
    from geometry_msgs.msg import WrenchStamped
    from std_srvs.srv import Trigger
    from discus_ros.ros.convert import wrench_message
    child, primary = first_child(SKYLAB)
    state = {'last': None, 't': None, 'arrival': None}

    def on_load(msg):
        f = msg.wrench.force
        state['last'] = abs(f.x) + abs(f.y) + abs(f.z)
        if state['t'] is not None and state['arrival'] is None and state['last'] > 0.0:
            state['arrival'] = time.perf_counter()

    node = client.node
    sub = node.create_subscription(WrenchStamped, f'{ns}/interface_loads/{child}', on_load, 10)
    pub = node.create_publisher(WrenchStamped, f'{ns}/wrench', 10)
    reset = node.create_client(Trigger, f'{ns}/reset')
    get_modes = node.create_client(Trigger, f'{ns}/get_modes')
    started = time.perf_counter()
    proc = start(way, ns)
    try:
        client.spin_until(lambda: state['last'] is not None, 120.0, 'the first output')
        first = time.perf_counter() - started
        client.spin_until(lambda: pub.get_subscription_count() and reset.service_is_ready()
                          and get_modes.service_is_ready(), 60.0, 'the services')
        latencies, trips = [], []
        for i in range(samples_wanted + 5):
            future = reset.call_async(Trigger.Request())
            client.spin_until(future.done, 10.0, 'reset')
            state['last'] = None
            client.spin_until(lambda: state['last'] == 0.0, 10.0, 'loads at rest')
            client.spin_for(random.uniform(0.0, 0.02))
            state['arrival'] = None
            msg = wrench_message([1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], primary,
                                 node.get_clock().now().to_msg())
            state['t'] = time.perf_counter()
            pub.publish(msg)
            client.spin_until(lambda: state['arrival'] is not None, 10.0, 'loads')
            if i >= 5:          # the first few: discovery and caches warming up
                latencies.append(state['arrival'] - state['t'])
            state['t'] = None
            t = time.perf_counter()
            future = get_modes.call_async(Trigger.Request())
            client.spin_until(future.done, 10.0, 'get_modes')
            if i >= 5:
                trips.append(time.perf_counter() - t)
        return latencies, trips, first
    finally:
        stop(proc)
        for destroy, entity in ((node.destroy_subscription, sub), (node.destroy_publisher, pub),
                                (node.destroy_client, reset), (node.destroy_client, get_modes)):
            destroy(entity)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--samples', type=int, default=200, help='latency samples per round')
    parser.add_argument('--rounds', type=int, default=2, help='rounds of both ways')
    args = parser.parse_args()
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(120, 200))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    client = Client()
    results = {name: ([], [], []) for name, _ in WAYS}
    print(f'# {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, {machine()}')
    try:
        for r in range(args.rounds):
            for k, (name, way) in enumerate(WAYS):
                lat, trips, first = measure(client, way, f'/way{r}{k}', args.samples)
                for store, values in zip(results[name], (lat, trips, [first])):
                    store.extend(values)
                print(f'# round {r + 1}, {name}: load {os.getloadavg()[0]:.2f}', flush=True)
    finally:
        client.close()
    print('| way | wrench -> load p50 ms | p99 ms | samples | get_modes p50 ms | p99 ms '
          '| launch -> first output s |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, _ in WAYS:
        lat, trips, firsts = results[name]
        p50, p99, n = percentiles(lat)
        g50, g99, _ = percentiles(trips)
        print(f'| {name} | {p50:.2f} | {p99:.2f} | {n} | {g50:.2f} | {g99:.2f} | '
              f'{min(firsts):.1f} |')


if __name__ == '__main__':
    main()
