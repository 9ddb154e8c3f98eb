"""
Measurements of the response node for the ROS benchmarks: start it, probe its latency, hold a rate.

Used by ``bench_ros.py`` (its reports and command line); asserts nothing. The node runs as a
``discus run`` subprocess (:data:`NODE_PREFIX`, :data:`NODE_ENV` choose how and from which
tree), this process being the client (``ros_client.Client``).
"""

import os
import random
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from ros_client import (discus, first_child, percentiles, sleep_floor_result,  # noqa: E402, I100
                        start_sleep_floor, start_wrench_stream, stop)

#: Command prefix of the response node (``--fifo N``: ``chrt -f N``, real-time scheduling).
NODE_PREFIX = []
#: Environment of the response nodes (``--baseline``: PYTHONPATH to another tree); None: ours.
NODE_ENV = {}


#: A ``params`` entry ``params-file:=PATH``: the node reads that parameter file first.
PARAMS_FILE = 'params-file:='
#: The packaged 1 kHz parameter file (load_array, the rest every 10th, output_catch_up 10).
ONE_KHZ_FILE = os.path.join(os.path.dirname(HERE), 'config', 'response_1khz.yaml')


def start_response(model, rate_hz, publish_rate_hz, ns, max_modes=0, marker_rate_hz=0.0,
                   params=()):
    """Start a response node; ``params``: more ``name:=value`` parameters."""
    extra = [a for p in params for a in (('--params-file', p[len(PARAMS_FILE):])
                                         if p.startswith(PARAMS_FILE) else ('-p', p))]
    command = discus('run', 'response_node', '--ros-args',
                     '-p', f'model_file:={model}', '-p', f'rate_hz:={rate_hz}',
                     '-p', f'publish_rate_hz:={publish_rate_hz}',
                     '-p', f'max_modes:={max_modes}',
                     '-p', f'marker_rate_hz:={float(marker_rate_hz)}',
                     '-p', 'wrench_timeout_s:=1000.0', *extra, '-r', f'__ns:={ns}')
    return subprocess.Popen(NODE_PREFIX + command, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL,
                            env=dict(os.environ, **NODE_ENV) if NODE_ENV else None,
                            cwd=NODE_ENV.get('PYTHONPATH'))     # python -m: the cwd first


def load_probe(ns, child, array):
    """Return (message type, topic, value of ``child``'s force magnitude-ish) of a load topic."""
    if not array:
        from geometry_msgs.msg import WrenchStamped

        def value(msg):
            f = msg.wrench.force
            return abs(f.x) + abs(f.y) + abs(f.z)
        return WrenchStamped, f'{ns}/interface_loads/{child}', value
    from std_msgs.msg import Float64MultiArray

    def value(msg):
        names = msg.layout.dim[0].label.partition(':')[2].split(',')
        i = msg.layout.data_offset + 6 * names.index(child)
        return abs(msg.data[i]) + abs(msg.data[i + 1]) + abs(msg.data[i + 2])
    return Float64MultiArray, f'{ns}/interface_loads_array', value


def bench_latency(client, model, rate_hz, publish_rate_hz, samples_wanted, params=(),
                  array=False):
    """
    Return ((p50, p99, n) ms, sleep loop alongside, (p50, p99, n) ms) of wrench -> first load.

    The first: the wrench published here to the callback here of the first load reflecting
    it (``time.perf_counter``); the last: to the time the middleware here received that load
    (``received_timestamp``, the system clock), without this client's own dispatch delay
    (its executor's wake-up: a Python subscriber's p99 at 1 kHz is 2.4 ms by itself).
    ``array``: watch ``interface_loads_array`` instead of ``interface_loads/<child>``.
    """
    from std_srvs.srv import Trigger
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.convert import wrench_message
    child, primary = first_child(model)
    ns = f'/lat{int(publish_rate_hz)}{"a" if array else ""}{len(params)}'
    proc = start_response(model, rate_hz, publish_rate_hz, ns, params=params)
    state = {'last': None, 't': None, 'arrival': None}
    kind, topic, value_of = load_probe(ns, child, array)

    def stamp_of(msg):
        if array:
            return int(msg.data[0]) * 1000000000 + int(msg.data[1])
        return msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec
    inbound, outbound = [], []      # send -> the output's grid time, grid time -> arrival
    middleware = []                 # send -> the middleware here received the load (system clock)

    def on_load(msg, info):
        value = value_of(msg)
        state['last'] = value
        if state['t'] is not None and state['arrival'] is None and value > 0.0:
            state['arrival'] = time.perf_counter()
            state['arrival_ns'] = client.node.get_clock().now().nanoseconds
            state['stamp_ns'] = stamp_of(msg)
            state['received_ns'] = info['received_timestamp']

    sub = client.node.create_subscription(kind, topic, on_load, 10)
    pub = client.node.create_publisher(WrenchStamped, f'{ns}/wrench', 10)
    reset = client.node.create_client(Trigger, f'{ns}/reset')
    floor = None
    try:
        client.spin_until(lambda: state['last'] is not None and pub.get_subscription_count()
                          and reset.service_is_ready(), 60.0, 'the response node')
        samples = []
        floor = start_sleep_floor(publish_rate_hz, 3600.0)     # alongside, stopped at the end
        for _ in range(samples_wanted + 5):
            future = reset.call_async(Trigger.Request())
            client.spin_until(future.done, 10.0, 'reset')
            state['last'] = None
            client.spin_until(lambda: state['last'] == 0.0, 10.0, 'loads at rest')
            client.spin_for(random.uniform(0.0, 2.0 / publish_rate_hz))
            state['arrival'] = None
            sent_ns = client.node.get_clock().now().nanoseconds
            msg = wrench_message([1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], primary,
                                 client.node.get_clock().now().to_msg())
            state['t'] = time.perf_counter()
            sent_wall = time.time_ns()
            pub.publish(msg)
            client.spin_until(lambda: state['arrival'] is not None, 10.0, 'loads')
            samples.append(state['arrival'] - state['t'])
            middleware.append((state['received_ns'] - sent_wall) * 1e-9)
            inbound.append((state['stamp_ns'] - sent_ns) * 1e-9)
            outbound.append((state['arrival_ns'] - state['stamp_ns']) * 1e-9)
            state['t'] = None
        result = sleep_floor_result(floor)
        floor = None
        if os.environ.get('BENCH_TIMELINE'):
            print(f'  latency split: send -> grid time of the output p50/p99 '
                  f'{"/".join(f"{v:.2f}" for v in percentiles(inbound[5:])[:2])} ms, grid '
                  f'time -> arrival {"/".join(f"{v:.2f}" for v in percentiles(outbound[5:])[:2])}'
                  ' ms')
        return percentiles(samples[5:]), result, percentiles(middleware[5:])
    finally:
        if floor is not None:
            floor.kill()
        stop(proc)
        client.node.destroy_subscription(sub)
        client.node.destroy_publisher(pub)
        client.node.destroy_client(reset)


ORBITAL_RATE = 2.0 * np.pi / 5600.0      # rad/s


class Changes:
    """Drive the OWS wings (``joints``) through joint_states and dock a vehicle half-way."""

    def __init__(self, client, ns, seconds, joints=('OWS_SA_1', 'OWS_SA_2'),
                 vehicle='Rescue_CSM'):
        from geometry_msgs.msg import TwistStamped
        from sensor_msgs.msg import JointState
        self.client, self.seconds = client, seconds
        self.names, self.vehicle = list(joints), vehicle
        self.joints = client.node.create_publisher(JointState, f'{ns}/joint_states', 10)
        self.dock = client.node.create_publisher(TwistStamped, f'{ns}/dock', 10)

    def ready(self):
        return self.joints.get_subscription_count() and self.dock.get_subscription_count()

    def run(self):
        """Publish for ``seconds``: joint states every 0.1 s, the docking half-way."""
        from discus_ros.ros.convert import joint_state_message, nanoseconds_stamp, twist_message
        t0 = time.monotonic()
        docked = False
        while True:
            t = time.monotonic() - t0
            if t >= self.seconds:
                break
            angle = ORBITAL_RATE * t
            self.joints.publish(joint_state_message(self.names, [angle] * len(self.names),
                                                    [ORBITAL_RATE] * len(self.names)))
            if not docked and t >= 0.5 * self.seconds:
                self.dock.publish(twist_message([-0.03, 0, 0, 0, 0, 0], self.vehicle,
                                                nanoseconds_stamp(0)))
                docked = True
            self.client.spin_for(min(0.1, self.seconds - t))

    def close(self):
        self.client.node.destroy_publisher(self.joints)
        self.client.node.destroy_publisher(self.dock)


def bench_rate(client, model, rate_hz, publish_rate_hz, seconds, tag, max_modes=0,
               marker_rate_hz=0.0, changes=False, params=(), array=False, stream_hz=0.0):
    """
    Return a dict of the node's counter increments and the outputs' ages over ``seconds``.

    The ages are those of ``interface_loads/<child>``, or with ``array`` of
    ``interface_loads_array``; ``params``: more node parameters (``name:=value``);
    ``stream_hz``: wrenches at the primary from a process of their own at that rate
    (0: one wrench, held), and the node's own wrench-to-output latency from
    /diagnostics (``'node_latency'``: per report p50, p99, max ms, count).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.convert import stamp_nanoseconds, wrench_message
    child, primary = first_child(model)
    ns = f'/rate{tag}'
    proc = start_response(model, rate_hz, publish_rate_hz, ns, max_modes, marker_rate_hz,
                          params)
    kind, topic, _ = load_probe(ns, child, array)
    diag, outputs, ages, received = [], [0], [], []    # ages: at the callback, at reception
    keys = ('ticks', 'missed_ticks', 'outputs', 'missed_outputs', 'late_outputs')

    def on_diag(msg):
        for status in msg.status:
            if status.name.startswith(f'{ns}/modal_response'):
                values = {kv.key: kv.value for kv in status.values}
                diag.append({k: int(values[k]) for k in keys})
                diag[-1]['lateness_max_ms'] = float(values['output_lateness_max_ms'])
                diag[-1]['values'] = values
                if values.get('wrench_to_output_p99_ms'):
                    diag[-1]['node_latency'] = tuple(float(values[f'wrench_to_output_{k}'])
                                                     for k in ('p50_ms', 'p99_ms', 'max_ms',
                                                               'count'))

    def on_load(msg, info):
        outputs[0] += 1
        now = client.node.get_clock().now().nanoseconds
        stamp = (int(msg.data[0]) * 1000000000 + int(msg.data[1]) if array else
                 stamp_nanoseconds(msg.header.stamp))
        ages.append((now - stamp) * 1e-9)
        received.append((info['received_timestamp'] - stamp) * 1e-9)

    subs = [client.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10),
            client.node.create_subscription(kind, topic, on_load, 100)]
    pub = client.node.create_publisher(WrenchStamped, f'{ns}/wrench', 10)
    drive = stream = None
    if changes:
        drive = Changes(client, ns, seconds, *(changes if isinstance(changes, tuple) else ()))
    try:
        client.spin_until(lambda: pub.get_subscription_count() and outputs[0] > 0
                          and (drive is None or drive.ready()), 300.0, 'the response node')
        pub.publish(wrench_message([1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], primary,
                                   client.node.get_clock().now().to_msg()))
        if stream_hz:
            stream = start_wrench_stream(f'{ns}/wrench', primary, stream_hz)
        client.spin_for(1.0)
        diag.clear()
        client.spin_until(lambda: diag, 10.0, 'diagnostics')
        start_out, start_diag, t0 = outputs[0], diag[-1], time.monotonic()
        ages.clear()
        received.clear()
        diag.clear()
        diag.append(start_diag)
        floor = start_sleep_floor(publish_rate_hz, seconds)     # alongside, at the output rate
        if drive is None:
            client.spin_for(seconds)
        else:
            drive.run()
        n = len(diag)
        client.spin_until(lambda: len(diag) > n, 10.0, 'diagnostics')
        elapsed = time.monotonic() - t0
        out = {k: diag[-1][k] - start_diag[k] for k in keys}
        if os.environ.get('BENCH_TIMELINE'):
            for d in diag:
                v = d['values']
                print(f'  timeline: lateness max {d["lateness_max_ms"]:.1f} ms, missed '
                      f'{d["missed_outputs"]}, changes {v.get("configuration_changes")}, '
                      f'pending {v.get("configuration_pending", "")[:30]!r}, '
                      f'resynthesis {v.get("last_resynthesis_s")}')
        out.update(received=outputs[0] - start_out, expected=publish_rate_hz * elapsed,
                   elapsed=elapsed, lateness_max_ms=max(d['lateness_max_ms'] for d in diag[1:]),
                   age=percentiles(ages) + (1e3 * max(ages),),
                   received_age=percentiles(received) + (1e3 * max(received),),
                   floor=sleep_floor_result(floor, seconds), values=diag[-1]['values'],
                   node_latency=[d['node_latency'] for d in diag[1:] if 'node_latency' in d])
        return out
    finally:
        if drive is not None:
            drive.close()
        if stream is not None:
            stop(stream)
        stop(proc)
        for sub in subs:
            client.node.destroy_subscription(sub)
        client.node.destroy_publisher(pub)
