"""
Benchmark of the ROS 2 nodes (issue 5, point 6); prints figures, asserts nothing.

Measured, each node running as a ``discus run`` subprocess on a private ROS
domain (localhost discovery), this process being the client:

1. ``get_modes`` round trip (std_srvs/Trigger, ``call_async`` + ``spin_once``);
2. the floor: bare rclpy WrenchStamped publish-to-callback latency from another
   process publishing at 1 kHz (stamp to arrival, same machine clock);
3. latency from a wrench published here to the first ``interface_loads``
   message reflecting it (station at rest, loads exactly zero, then a wrench;
   ``reset`` between samples), at 1 kHz integration with 100 Hz and 1 kHz
   output;
4. sustained rates: integration and output rates held for a few seconds with
   a wrench acting, for the Skylab model and a synthetic 1,000-mode model:
   the node's counters on /diagnostics (``ticks``: periods integrated one by
   one; ``missed_ticks``: periods merged; ``missed_outputs``: output times
   skipped; ``late_outputs``: deadline misses, more than one output period
   after their grid time; ``output_lateness_max_ms``), and here the outputs received
   on one ``interface_loads`` topic and their age at arrival (arrival minus
   stamp, the stamp being the output's grid time: wake-up lateness, the
   integration and publication, and transport), p50 / p99 / max;
5. the same with the station changing during the run (issue 13): Skylab's OWS
   wings driven at orbital rate (2 pi / 5,600 s) through ``joint_states``
   (10 Hz, positions and velocities) and the Rescue_CSM docking (``dock``, at
   0.03 m/s) half-way: the changes applied and the re-synthesis time from
   /diagnostics, with the same counters; once with the re-synthesis in the worker
   process (``resynthesis_process``, the default) and once on a thread of the node;
6. issue 16 point 5 (``--output-only``): 1 kHz integration and output on Skylab per
   output profile (:data:`OUTPUT_PROFILES`: the defaults; ``load_array`` with the other
   topics every 10th output; ``load_array`` alone; with the integration thread at
   SCHED_FIFO; with the wrenches taken by the executor, the way in before; spinning the
   last 200 or 400 us; ``config/response_1khz.yaml``, the 1 kHz parameter file, alone
   and spinning; ``output_catch_up``), the latency to the first load reflecting a wrench
   (on ``interface_loads_array`` when it is published; to the callback here and to the
   middleware's reception here) and a sustained run with a wrench stream at 1 kHz from a
   process of its own (``--stream-hz``), each with a bare sleep loop at 1 kHz alongside;
   the floors before: the sleep loop alone and a busy loop alone (its gaps without the
   CPU); with ``--c-probe`` the latency also to a compiled client (``cprobe.py``,
   ``latency_probe.c``). ``bench_join.py`` measures the stall of a process joining the
   domain.

Every figure is printed with the load average before and after it (the 2 cores are shared).

Usage: ``python benchmarks/bench_ros.py [--quick] [--changes-only [--workers process,thread]]
[--output-only [--profiles 0,1,2] [--c-probe]]``.
"""

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from ros_client import (busy_floor, Client, discus, load_text, machine,  # noqa: E402, I100
                        percentiles, sleep_floor_result, start_sleep_floor, stop)
from ros_measure import (bench_latency, bench_rate, NODE_ENV, NODE_PREFIX,  # noqa: E402
                         ONE_KHZ_FILE, PARAMS_FILE)

FLOOR_PUBLISHER = r"""
import sys, rclpy
from rclpy.executors import ExternalShutdownException
from geometry_msgs.msg import WrenchStamped
rclpy.init()
node = rclpy.create_node('floor_publisher')
pub = node.create_publisher(WrenchStamped, 'floor', 10)
def tick():
    msg = WrenchStamped()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.wrench.force.x = 1.0
    pub.publish(msg)
node.create_timer(0.001, tick)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
"""


def bench_get_modes(client, model, calls):
    from std_srvs.srv import Trigger
    proc = subprocess.Popen(discus('run', 'modal_server', '--ros-args', '-p',
                                   f'model_file:={model}', '-r', '__ns:=/gm'),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        cli = client.node.create_client(Trigger, '/gm/get_modes')
        client.spin_until(cli.service_is_ready, 60.0, 'get_modes')
        samples, size = [], 0
        for i in range(calls + 10):
            t0 = time.perf_counter()
            future = cli.call_async(Trigger.Request())
            client.spin_until(future.done, 10.0, 'get_modes answer')
            if i >= 10:
                samples.append(time.perf_counter() - t0)
            size = len(future.result().message)
        client.node.destroy_client(cli)
        return percentiles(samples), size
    finally:
        stop(proc)


def bench_floor(client, seconds):
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.convert import stamp_nanoseconds
    samples = []

    def on_msg(msg):
        now = client.node.get_clock().now().nanoseconds
        sent = stamp_nanoseconds(msg.header.stamp)
        samples.append((now - sent) * 1e-9)

    sub = client.node.create_subscription(WrenchStamped, 'floor', on_msg, 10)
    proc = subprocess.Popen([sys.executable, '-c', FLOOR_PUBLISHER],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        client.spin_until(lambda: len(samples) > 100, 60.0, 'floor messages')
        samples.clear()
        client.spin_for(seconds)
        received = len(samples)
        return percentiles(samples), received / seconds
    finally:
        stop(proc)
        client.node.destroy_subscription(sub)


def bench_sleep_floor(client, rate_hz, seconds):
    """Return (wake-ups, missed, worst lateness ms) of the sleep loop alone, client spinning."""
    proc = start_sleep_floor(rate_hz, seconds)
    client.spin_for(seconds)      # the client spins meanwhile, as in the rate runs
    return sleep_floor_result(proc, seconds)


def report_changes(client, model, seconds, workers=('process', 'thread'),
                   label='Skylab, OWS wings at orbital rate via joint_states, Rescue_CSM '
                   'docking half-way', changes=True, max_modes=0):
    """Run and print point 5: the node while the station changes (re-synthesis per worker)."""
    rate, pub_rate = 1000, 100
    for k, worker in enumerate(workers):
        before = load_text()
        r = bench_rate(client, model, float(rate), float(pub_rate), 2 * seconds, f'c{k}',
                       max_modes=max_modes, changes=changes, params=(
                           f'resynthesis_process:={"true" if worker == "process" else "false"}',))
        v = r['values']
        print(f'changing ({label}; re-synthesis on a {worker}: '
              f'{v.get("resynthesis_worker", "?")}, load {before} -> {load_text()}): '
              f'{rate} Hz integration, {pub_rate} Hz output, '
              f'{r["elapsed"]:.1f} s: {v["configuration_changes"]} configuration changes '
              f'(last re-synthesis {float(v["last_resynthesis_s"]) * 1e3:.1f} ms, off the '
              f'integration thread), now {v["configuration"]!r}; {r["ticks"]} periods '
              f'integrated one by one (grid: {rate * r["elapsed"]:.0f}), '
              f'{r["missed_ticks"]} merged; outputs {r["outputs"]} published, '
              f'{r["missed_outputs"]} skipped, {r["late_outputs"]} past their deadline, '
              f'max lateness (node) {r["lateness_max_ms"]:.2f} ms; received '
              f'{r["received"]} of {r["expected"]:.0f}; alongside, a bare sleep loop: '
              f'{r["floor"][1]} of {r["floor"][0]} periods missed, worst lateness '
              f'{r["floor"][2]:.2f} ms')


#: Output profiles of the 1 kHz output run (issue 16, point 5): (label, parameters, array).
#: The 1 kHz profile: one aggregated load message, the other topics every 10th output.
LEAN = ('load_array:=true', 'loads_every:=10', 'poses_every:=10', 'state_every:=10')
OUTPUT_PROFILES = (
    ('defaults (rate_hz 1000 only: output_profile auto, the lean path chosen by the node)', (),
     True),
    ('load_array, WrenchStamped/poses/state every 10th output', LEAN, True),
    ('load_array, the rest at every output', ('load_array:=true', 'output_profile:=full'),
     True),
    ('load_array, the rest every 10th, integration_priority 50 (SCHED_FIFO thread)',
     LEAN + ('integration_priority:=50',), True),
    ('load_array, the rest every 10th, wrench_input executor (the way in before)',
     LEAN + ('wrench_input:=executor',), True),
    ('every topic at every output, wrench_input executor (the way in before)',
     ('wrench_input:=executor', 'output_profile:=full'), False),
    ('load_array, the rest every 10th, integration_spin_us 200',
     LEAN + ('integration_spin_us:=200',), True),
    ('load_array, the rest every 10th, integration_spin_us 400',
     LEAN + ('integration_spin_us:=400',), True),
    ('config/response_1khz.yaml (load_array, the rest every 10th, output_catch_up 10)',
     (PARAMS_FILE + ONE_KHZ_FILE,), True),
    ('load_array, the rest at every output, output_catch_up 10',
     ('load_array:=true', 'output_catch_up:=10', 'output_profile:=full'), True),
    ('config/response_1khz.yaml, integration_spin_us 200',
     (PARAMS_FILE + ONE_KHZ_FILE, 'integration_spin_us:=200'), True),
    ('output_profile full (10 WrenchStamped, poses, state every output: the defaults before '
     'output_profile)', ('output_profile:=full',), False),
)


def report_output(client, skylab, seconds, samples, profiles=OUTPUT_PROFILES, stream_hz=1000.0,
                  trees=(('now', None),), c_probe=None):
    """
    Run and print issue 16 point 5: 1 kHz output on Skylab, per output profile.

    ``trees``: (label, package directory or None for this one) of the response nodes, run
    one after the other for each profile (a baseline side by side); ``c_probe``: the
    compiled latency probe (``cprobe.build``), also run for the profiles with ``load_array``.
    """
    ticks, missed, worst = bench_sleep_floor(client, 1000.0, seconds)
    print(f'floor: bare Python sleep loop at 1 kHz alone: {ticks} wake-ups, {missed} periods '
          f'without one, worst lateness {worst:.2f} ms (load {load_text()})')
    gaps, worst = busy_floor(seconds)
    print(f'floor: a busy loop alone (never sleeps), {seconds:g} s: {gaps} gaps longer than 1 ms '
          f'without the CPU, worst {worst:.2f} ms (load {load_text()})')
    runs = [(f'{name}: {label}' if len(trees) > 1 else label, params, array, tree)
            for label, params, array in profiles for name, tree in trees]
    for k, (label, params, array, tree) in enumerate(runs):
        NODE_ENV.clear()
        if tree is not None:
            NODE_ENV['PYTHONPATH'] = str(tree)
        topic = 'interface_loads_array' if array else 'interface_loads/<child>'
        before = load_text()
        (p50, p99, n), fl, (m50, m99, _) = bench_latency(client, skylab, 1000.0, 1000.0,
                                                         samples, params, array)
        print(f'[{label}] wrench -> first {topic} reflecting it (1 kHz integration, 1 kHz '
              f'output): to the callback here p50 {p50:.3f} ms, p99 {p99:.3f} ms; to its '
              f'reception by the middleware here p50 {m50:.3f} ms, p99 {m99:.3f} ms (n={n}); '
              f'alongside, a bare sleep loop at 1 kHz: {fl[1]} of {fl[0]} periods missed, '
              f'worst lateness {fl[2]:.2f} ms (load {before} -> {load_text()})')
        if c_probe and array:
            from cprobe import c_latency
            before = load_text()
            (p50, p99, n), (m50, m99, _), fl, lost = c_latency(client, skylab, c_probe,
                                                               samples, params)
            print(f'[{label}] the same to a compiled client (C, rcl wait set): to its take '
                  f'p50 {p50:.3f} ms, p99 {p99:.3f} ms; to the reception by its middleware p50 '
                  f'{m50:.3f} ms, p99 {m99:.3f} ms (n={n}; {len(lost)} samples given up after '
                  f'2 s: {" ".join(lost) or "none"}); alongside, a bare sleep loop at 1 '
                  f'kHz: {fl[1]} of {fl[0]} periods missed, worst lateness {fl[2]:.2f} ms '
                  f'(load {before} -> {load_text()})')
        before = load_text()
        r = bench_rate(client, skylab, 1000.0, 1000.0, seconds, f'o{k}', params=params,
                       array=array, stream_hz=stream_hz)
        p50, p99, n, worst = r['age']
        m50, m99, _, mworst = r['received_age']
        lat = np.array(r['node_latency']) if r['node_latency'] else np.zeros((1, 4))
        print(f'[{label}] sustained 1 kHz / 1 kHz, wrenches streamed at {stream_hz:g} Hz, '
              f'{r["elapsed"]:.1f} s: {r["ticks"]} periods '
              f'integrated one by one (grid: {1000 * r["elapsed"]:.0f}), {r["missed_ticks"]} '
              f'merged; outputs {r["outputs"]} published, {r["missed_outputs"]} skipped, '
              f'{r["late_outputs"]} past their deadline, max lateness (node) '
              f'{r["lateness_max_ms"]:.2f} ms; node: reception to the output published, per '
              f'1 s report, p50 {np.median(lat[:, 0]):.3f} ms, p99 {lat[:, 1].min():.3f}-'
              f'{lat[:, 1].max():.3f} ms, max {lat[:, 2].max():.3f} ms '
              f'({int(lat[:, 3].sum())} wrenches); {topic}: received {r["received"]}, age at '
              f'the callback p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {worst:.3f} ms, at the '
              f'reception p50 {m50:.3f} ms, p99 {m99:.3f} ms, max {mworst:.3f} ms; alongside, a '
              f'bare sleep loop at 1 kHz: {r["floor"][1]} of {r["floor"][0]} periods missed, '
              f'worst lateness {r["floor"][2]:.2f} ms (load {before} -> {load_text()})')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='fewer samples, shorter runs')
    parser.add_argument('--changes-only', action='store_true',
                        help='only the run with configuration changes (point 5)')
    parser.add_argument('--output-only', action='store_true',
                        help='only the 1 kHz output runs of issue 16, point 5, per output '
                        'profile')
    parser.add_argument('--workers', default='process,thread',
                        help='with --changes-only: where re-syntheses run, in order '
                        '(process, thread)')
    parser.add_argument('--changes-model', choices=('skylab', 'synthetic'), default='skylab',
                        help='with --changes-only: Skylab, or the synthetic 1,000-mode station '
                        'with a vehicle (Visitor at M1) and a driven appendage (A0)')
    parser.add_argument('--fifo', type=int, default=0,
                        help='run the response nodes under chrt -f N (SCHED_FIFO priority N; '
                        'the sleep loop alongside and the client stay at normal priority)')
    parser.add_argument('--stream-hz', type=float, default=1000.0,
                        help='with --output-only: rate of the wrench stream of the sustained '
                        'runs (0: one wrench, held)')
    parser.add_argument('--baseline', default=None,
                        help='with --output-only: also run each profile with the response node '
                        'of this commit (extracted with git archive), side by side')
    parser.add_argument('--c-probe', action='store_true',
                        help='with --output-only: also measure the latency with a compiled '
                        'client (latency_probe.c, built here with the C compiler against the '
                        "wheels' rcl)")
    parser.add_argument('--profiles', default=None,
                        help='with --output-only: the profiles run, e.g. 0,1 (default: all)')
    args = parser.parse_args()
    if args.fifo:
        NODE_PREFIX[:] = ['chrt', '-f', str(args.fifo)]
    os.environ['ROS_DOMAIN_ID'] = str(random.randint(1, 100))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='bench-ros-log-'))
    from discus_ros.core.inputs import default_model_path
    from synthetic import synthetic_station
    skylab = str(default_model_path())
    tmp = tempfile.mkdtemp(prefix='bench-ros-')
    big = os.path.join(tmp, 'synthetic_1000.yaml')
    with open(big, 'w') as f:
        yaml.safe_dump(synthetic_station(1100, seed=3), f)
    n_lat = 60 if args.quick else 300
    seconds = 3.0 if args.quick else 6.0
    print(f'# bench_ros: {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, {machine()}'
          + (f'; response nodes under chrt -f {args.fifo}' if args.fifo else ''))
    print(f'models: {skylab}; synthetic 1,000-mode station ({big})')
    client = Client()
    try:
        if args.changes_only and args.changes_model == 'synthetic':
            from bench_configuration import synthetic_with_vehicle_data
            docking = os.path.join(tmp, 'synthetic_docking.yaml')
            with open(docking, 'w') as f:
                yaml.safe_dump(synthetic_with_vehicle_data(), f)
            report_changes(client, docking, seconds, args.workers.split(','),
                           'synthetic 1,000 modes, A0 driven at orbital rate, Visitor docking '
                           'half-way', (('A0',), 'Visitor'), max_modes=1000)
            return 0
        if args.changes_only:
            report_changes(client, skylab, seconds, args.workers.split(','))
            return 0
        if args.output_only:
            chosen = OUTPUT_PROFILES if args.profiles is None else [
                OUTPUT_PROFILES[int(i)] for i in args.profiles.split(',')]
            trees = [('now', None)]
            if args.baseline:
                from bench_clustered import baseline_tree
                trees.insert(0, (args.baseline, baseline_tree(args.baseline, tmp,
                                                              ('discus_ros', 'config'))))
            probe = None
            if args.c_probe:
                from cprobe import build
                probe, why = build(tmp)
                print(f'compiled probe: {probe or why}')
            report_output(client, skylab, seconds, n_lat, chosen, args.stream_hz, trees, probe)
            return 0
        (p50, p99, n), size = bench_get_modes(client, skylab, 100 if args.quick else 500)
        print(f'get_modes round trip (Skylab, {size} B JSON): p50 {p50:.3f} ms, '
              f'p99 {p99:.3f} ms (n={n})')
        (p50, p99, n), rate = bench_floor(client, seconds)
        print(f'floor: bare rclpy WrenchStamped publish-to-callback at 1 kHz: p50 {p50:.3f} ms, '
              f'p99 {p99:.3f} ms (n={n}, {rate:.0f} msg/s received)')
        for pub_rate in (100.0, 1000.0):
            (p50, p99, n), _, _ = bench_latency(client, skylab, 1000.0, pub_rate, n_lat)
            print(f'wrench -> first interface_loads reflecting it (Skylab, 1 kHz integration, '
                  f'{pub_rate:g} Hz output, output period {1e3 / pub_rate:g} ms): '
                  f'p50 {p50:.3f} ms, p99 {p99:.3f} ms (n={n})')
        cases = [('Skylab', skylab, 0, 0, [(1000, 100), (1000, 500), (1000, 1000), (4000, 100),
                                           (10000, 100), (20000, 100)]),
                 ('Skylab, deformation markers at 10 Hz', skylab, 0, 10, [(1000, 100)]),
                 ('1,000 modes', big, 1000, 0, [(1000, 100), (1000, 250), (4000, 100)])]
        for rate in (100.0, 1000.0):
            ticks, missed, worst = bench_sleep_floor(client, rate, seconds)
            print(f'floor: bare Python sleep loop at {rate:g} Hz (no ROS, on a grid): {ticks} '
                  f'wake-ups, {missed} periods without one, worst lateness {worst:.2f} ms')
        report_changes(client, skylab, seconds)
        for j, (label, model, modes, markers, rates) in enumerate(cases):
            for i, (rate, pub_rate) in enumerate(rates):
                r = bench_rate(client, model, float(rate), float(pub_rate), seconds, f'{j}{i}',
                               max_modes=modes, marker_rate_hz=markers)
                p50, p99, n, worst = r['age']
                print(f'sustained ({label}): {rate} Hz integration, {pub_rate} Hz output, '
                      f'{r["elapsed"]:.1f} s: {r["ticks"]} periods integrated one by one '
                      f'(grid: {rate * r["elapsed"]:.0f}), {r["missed_ticks"]} merged; '
                      f'outputs {r["outputs"]} published, {r["missed_outputs"]} skipped, '
                      f'{r["late_outputs"]} past their deadline, max lateness (node) '
                      f'{r["lateness_max_ms"]:.2f} ms; received {r["received"]} of '
                      f'{r["expected"]:.0f}; age at arrival p50 {p50:.3f} ms, p99 {p99:.3f} ms, '
                      f'max {worst:.3f} ms; alongside, a bare sleep loop at the output rate: '
                      f'{r["floor"][1]} of {r["floor"][0]} periods missed, worst lateness '
                      f'{r["floor"][2]:.2f} ms')
    finally:
        client.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
