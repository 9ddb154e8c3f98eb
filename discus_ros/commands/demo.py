"""
``discus demo``: both nodes on the packaged Skylab model, a docking impulse, the loads it causes.

Starts ``modal_server`` and ``response_node`` as subprocesses (``discus run``)
on the ROS domain of ``--domain-id``, else of an exported ``ROS_DOMAIN_ID``
(so that RViz or ``ros2 topic`` on that domain sees the demo), else on a
private one (a random ``ROS_DOMAIN_ID`` and localhost discovery),
asks ``get_modes`` for the modes and prints the first ones, applies a demo
wrench (by default a docking impulse at the docking port: a force along the
port frame's x axis held for half a second), prints the peak interface loads
of the node's running peaks (``interface_load_peaks``, from every integration
step, reset before the impulse) and the final ones seen on
``interface_loads/<child>``, then, when the model has a visiting vehicle
(Skylab: the Rescue_CSM), puts the station at rest (``reset``) and docks it on
the ``dock`` topic (geometry_msgs/TwistStamped, closing at ``--capture-speed``,
0.03 m/s, stamped :data:`CAPTURE_LEAD_S` ahead so that the re-synthesis and the
new topic are ready before the capture) and prints its capture load peak from
``interface_load_peaks`` (the same number on an idle and a loaded machine: the
capture from rest on the node's grid, every step counted), the outputs received
on ``interface_loads/<vehicle>`` and the configuration the response node
reports, and stops everything (SIGINT, then SIGKILL). Every wait has a timeout;
the demo never hangs.
"""

import argparse
import json
import os
import shutil
import tempfile
import time

#: Docking impulse of the demo: -1000 lbf (4448 N) along the port's x axis, for 0.5 s.
DEFAULT_FORCE_N = -4448.0
DEFAULT_DURATION_S = 0.5
#: Closing speed of the demo docking (m/s), along -x of the interface (into the port).
DEFAULT_CAPTURE_SPEED = 0.03
#: Seconds the capture loads are watched.
CAPTURE_OBSERVE_S = 2.0
#: The docking is stamped this far ahead of the request (s): prepared and matched by then.
CAPTURE_LEAD_S = 1.0
#: The peaks read are at most this old (s): the node publishes them once a second at least.
PEAKS_LAG_S = 1.1
#: Integration and output rates of the demo's response node (Hz).
DEMO_RATE_HZ = 200.0
DEMO_PUBLISH_RATE_HZ = 100.0
#: Largest ROS domain id: Fast DDS's port formula (7400 + 250 id + ...) must stay below 65536.
MAX_DOMAIN_ID = 232
#: Longest time of any phase of the demo (s): it is a demonstration, not a run.
MAX_SECONDS = 3600.0


def _argument_error(text):
    return argparse.ArgumentTypeError(text)


def seconds(text):
    """Argparse type: a time in (0, :data:`MAX_SECONDS`] s."""
    from discus_ros.commands.common import positive_float
    value = positive_float(text)
    if value > MAX_SECONDS:
        raise _argument_error(f'must be at most {MAX_SECONDS:g} s, got {text}')
    return value


def force(text):
    """Argparse type: a finite force within the node's default bound (N)."""
    from discus_ros.core.response import MAX_FORCE_N
    try:
        value = float(text)
    except ValueError:
        raise _argument_error(f'expected a number, got {text!r}') from None
    if not abs(value) <= MAX_FORCE_N:
        raise _argument_error(f'must be a finite number of at most {MAX_FORCE_N:g} N in '
                              f'magnitude (max_force_n), got {text}')
    return value


def domain_id(text, source='--domain-id'):
    """Return a ROS domain id read from ``text`` (0 to :data:`MAX_DOMAIN_ID`)."""
    from discus_ros.core.errors import InputError
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = -1
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise InputError(f'{source}: a ROS domain id is a whole number from 0 to '
                         f'{MAX_DOMAIN_ID}, got {text!r}')
    return value


def _domain_argument(text):
    from discus_ros.core.errors import InputError
    try:
        return domain_id(text)
    except InputError as exc:
        raise _argument_error(str(exc).split(': ', 1)[1]) from None


def choose_domain(requested=None, environ=None):
    """Return (domain id, private): ``requested``, else ROS_DOMAIN_ID, else a random one."""
    import random
    environ = os.environ if environ is None else environ
    if requested is not None:
        return requested, False
    if environ.get('ROS_DOMAIN_ID', '').strip():
        return domain_id(environ['ROS_DOMAIN_ID'], 'ROS_DOMAIN_ID'), False
    return random.randint(1, 100), True


def add_arguments(parser):
    """Add the arguments of ``discus demo``."""
    from discus_ros.commands.common import positive_float, positive_int
    parser.add_argument('model', nargs='?', metavar='MODEL',
                        help='station model file (YAML); default: the packaged Skylab model')
    parser.add_argument('--frame', help='frame the wrench acts at (default: the docking port, '
                                        'else the first load point, else the primary module)')
    parser.add_argument('--force', type=force, default=DEFAULT_FORCE_N, metavar='N',
                        help=f"force along the frame's x axis (N, default {DEFAULT_FORCE_N:g})")
    parser.add_argument('--duration', type=seconds, default=DEFAULT_DURATION_S,
                        metavar='S', help='how long the force acts (s, default 0.5)')
    parser.add_argument('--observe', type=seconds, default=3.0, metavar='S',
                        help='how long the loads are watched after the impulse (s, default 3)')
    parser.add_argument('--modes', type=positive_int, default=10, metavar='N',
                        help='number of modes printed (default 10)')
    parser.add_argument('--capture-speed', type=positive_float, default=DEFAULT_CAPTURE_SPEED,
                        metavar='M_S', help='closing speed of the demo docking of the first '
                        f'vehicle of the model (m/s, default {DEFAULT_CAPTURE_SPEED:g})')
    parser.add_argument('--no-dock', action='store_true',
                        help='no docking after the impulse')
    parser.add_argument('--domain-id', type=_domain_argument, metavar='ID',
                        help='ROS_DOMAIN_ID of the demo (default: the exported ROS_DOMAIN_ID, '
                             'else a random one with localhost discovery)')
    parser.add_argument('--timeout', type=seconds, default=60.0, metavar='S',
                        help=argparse.SUPPRESS)


def choose_frame(station, frame=None):
    """Return the frame of the demo wrench: ``frame``, a docking port or a fallback."""
    from discus_ros.core.errors import InputError
    names = [m.name for m in station.modules] + [p.name for p in station.load_points]
    if frame is not None:
        if frame not in names and '/' not in frame:
            raise InputError(f'unknown frame {frame!r} (frames: {", ".join(names)})')
        return frame
    points = [p.name for p in station.load_points]
    # The CSM's axial docking port first (Skylab's csm_docking_port); the radial port is where
    # the demo's visiting vehicle docks.
    for key in ('docking_port', 'mda', 'dock', 'port'):
        for name in points:
            if key in name.lower():
                return name
    return points[0] if points else station.primary.name


class _Demo:
    """The demo's own ROS node, spun by hand (spin_once) with deadlines."""

    def __init__(self, children, namespace):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import Float64MultiArray
        from discus_ros.ros.qos import LATCHED_QOS
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('discus_demo', namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.loads = {}
        self.peaks = None           # the last interface_load_peaks, read back
        for child in children:
            self.node.create_subscription(WrenchStamped, f'interface_loads/{child}',
                                          lambda msg, c=child: self._on_load(c, msg), 10)
        self.wrench_pub = self.node.create_publisher(WrenchStamped, 'wrench', 10)
        self.dock_pub = self.node.create_publisher(TwistStamped, 'dock', 10)
        self.capture = []           # (stamp ns, (6,)) on interface_loads/<vehicle>
        self.status = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      10)
        self.node.create_subscription(Float64MultiArray, 'interface_load_peaks',
                                      self._on_peaks, LATCHED_QOS)

    def watch_capture(self, vehicle):
        """Record ``interface_loads/<vehicle>`` (the topic appears when it docks)."""
        from geometry_msgs.msg import WrenchStamped
        from discus_ros.ros.convert import stamp_nanoseconds, wrench_from_message
        self.node.create_subscription(
            WrenchStamped, f'interface_loads/{vehicle}', lambda msg: self.capture.append(
                (stamp_nanoseconds(msg.header.stamp), wrench_from_message(msg)[1])), 100)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith(self.node.get_namespace() + '/modal_response'):
                self.status = {kv.key: kv.value for kv in status.values}

    def _on_load(self, child, msg):
        from discus_ros.ros.convert import wrench_from_message
        self.loads[child] = wrench_from_message(msg)[1]

    def _on_peaks(self, msg):
        from discus_ros.ros.convert import load_peaks_from_message
        self.peaks = load_peaks_from_message(msg)

    def peaks_since(self, start_ns, through_ns, timeout, what):
        """Wait for the peaks since ``start_ns`` up to ``through_ns`` or later; return them."""
        def fresh():
            p = self.peaks
            return p is not None and p[3] == start_ns and p[4] >= through_ns
        self.spin_until(fresh, timeout, what)
        return self.peaks

    def spin_until(self, predicate, timeout, what):
        """Spin until ``predicate()``; raise SolverError naming ``what`` on timeout."""
        from discus_ros.core.errors import SolverError
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise SolverError(f'demo: timed out after {timeout:g} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds):
        """Spin for ``seconds``."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)

    def call_trigger(self, name, timeout):
        """Call a std_srvs/Trigger service; return the response."""
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, name)
        self.spin_until(client.service_is_ready, timeout, f'service {name}')
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, timeout, f'the answer of {name}')
        return future.result()

    def send(self, frame, wrench):
        """Publish a wrench at ``frame`` stamped now."""
        from discus_ros.ros.convert import wrench_message
        self.wrench_pub.publish(wrench_message(
            wrench, frame, self.node.get_clock().now().to_msg()))

    def dock(self, vehicle, velocity, at_ns):
        """Publish a docking request capturing at ``at_ns`` (node clock, ns)."""
        from discus_ros.ros.convert import nanoseconds_stamp, twist_message
        self.dock_pub.publish(twist_message(velocity, vehicle, nanoseconds_stamp(at_ns)))

    def reset(self, service, timeout):
        """Call ``reset`` or ``reset_load_peaks``; return the grid time (ns) the peaks restart."""
        from discus_ros.core.errors import SolverError
        answer = self.call_trigger(service, timeout)
        if not answer.success or ' at ' not in answer.message:
            raise SolverError(f'demo: {service} failed: {answer.message}')
        return clock_ns(answer.message.rsplit(' at ', 1)[1].split()[0])

    def close(self):
        """Destroy the node and shut the private context down."""
        import rclpy
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def print_modes(doc, count):
    """Print the first ``count`` modes of a ``get_modes`` document."""
    print(f'{doc["model"]}: {doc["dof"]} DOF, {doc["rigid_body_modes"]} rigid-body modes, '
          f'{len(doc["modes"])} elastic modes (from get_modes)')
    print(f'{"Mode":>4}  {"Frequency (Hz)":>14}  Description')
    for mode in doc['modes'][:count]:
        print(f'{mode["mode"]:>4}  {mode["frequency_hz"]:>14.4f}  {mode["description"]}')


def clock_ns(text):
    """Return a time printed with its nanoseconds (``'1797.000000005'``) as integer ns."""
    whole, _, frac = str(text).partition('.')
    return int(whole) * 1000000000 + int((frac + '000000000')[:9])


def peak_row(peaks, child):
    """Return (values (8,), times ns (8,)) of ``child`` in peaks read back."""
    children, values, times = peaks[:3]
    i = children.index(child)
    return values[i], times[i]


def dock_vehicle(demo, vehicle, speed, timeout):
    """Dock ``vehicle`` at ``speed`` (m/s, closing) from rest; print its capture load peak."""
    demo.spin_until(lambda: demo.dock_pub.get_subscription_count() > 0, timeout,
                    'the nodes to subscribe to dock')
    print()
    # From rest, so that the capture transient is the offline scenario's (every run alike).
    start = demo.reset('reset', timeout)
    at = demo.node.get_clock().now().nanoseconds + int(CAPTURE_LEAD_S * 1e9)
    print(f'Docking: the station put at rest (reset), then {vehicle} captures closing at '
          f'{speed:g} m/s (dock topic, geometry_msgs/TwistStamped, stamped '
          f'{CAPTURE_LEAD_S:g} s ahead)')
    demo.dock(vehicle, [-speed, 0.0, 0.0, 0.0, 0.0, 0.0], at)
    demo.spin_until(lambda: demo.status.get('configuration_changes') == '1', timeout,
                    'the docking on /diagnostics')
    capture = clock_ns(demo.status['last_change_time_s'])
    peaks = demo.peaks_since(start, capture + int(CAPTURE_OBSERVE_S * 1e9), timeout,
                             f'{CAPTURE_OBSERVE_S:g} s of interface_load_peaks')
    values, times = peak_row(peaks, vehicle)
    after = (times - capture) * 1e-9
    print(f'Capture load peak on interface_load_peaks/{vehicle} (every {1e3 / DEMO_RATE_HZ:g} '
          f'ms integration step): |F| {values[6]:.1f} N {after[6]:.3f} s after capture '
          f'(largest Fx {values[0]:.1f} N at {after[0]:.3f} s), |M| {values[7]:.1f} N m '
          f'{after[7]:.3f} s after capture')
    period = int(round(1e9 / DEMO_PUBLISH_RATE_HZ))
    got = sorted({t for t, _ in demo.capture if capture <= t <= peaks[4]})
    # The outputs are every `period` from the first after the capture (a grid time).
    missing = ((got[-1] - got[0]) // period + 1 - len(got) + (got[0] - capture) // period
               if got else -1)
    span = (peaks[4] - capture) * 1e-9
    print(f'Outputs on interface_loads/{vehicle} from the capture to {span:.2f} s after it: '
          f'{len(got)} received, {missing} missing '
          f'(missed_outputs {demo.status.get("missed_outputs", "?")} on /diagnostics)')
    print(f'Response node: configuration {demo.status.get("configuration")!r}, '
          f're-synthesis {float(demo.status.get("last_resynthesis_s") or 0) * 1e3:.1f} ms '
          'off the integration thread')


def run(args):
    """Run ``discus demo``."""
    from discus_ros.commands import launch
    from discus_ros.commands.common import load_station
    from discus_ros.core.errors import SolverError
    from discus_ros.core.inputs import default_model_path
    model_file = os.path.abspath(args.model) if args.model else str(default_model_path())
    station = load_station(model_file)
    frame = choose_frame(station, args.frame)
    children = [m.name for m in station.modules[1:]] + [a.name for a in station.appendages]
    domain, private = choose_domain(args.domain_id)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    if private:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    # The nodes' ROS logs go to a directory of this run's, removed at the end (the node
    # output shown on a failure is its tail), unless the user chose one with ROS_LOG_DIR.
    own_log_dir = None
    if not os.environ.get('ROS_LOG_DIR'):
        own_log_dir = tempfile.mkdtemp(prefix='discus-demo-log-')
        os.environ['ROS_LOG_DIR'] = own_log_dir
    print(f'discus demo: {station.name} ({model_file}), ROS_DOMAIN_ID={domain}')
    log = tempfile.TemporaryFile()
    # A namespace of its own too, in case another run picked the same domain id.
    namespace = f'/discus_demo_{os.getpid()}'
    procs = launch.start(launch.default_params_file(),
                         ['-p', f'model_file:={model_file}', '-p', f'rate_hz:={DEMO_RATE_HZ}',
                          '-p', f'publish_rate_hz:={DEMO_PUBLISH_RATE_HZ}',
                          '-r', f'__ns:={namespace}'],
                         stdout=log, stderr=log)
    demo = None
    try:
        demo = _Demo(children, namespace)
        if station.vehicles and not args.no_dock:
            demo.watch_capture(station.vehicles[0].name)
        answer = demo.call_trigger('get_modes', args.timeout)
        if not answer.success:
            raise SolverError(f'demo: get_modes failed: {answer.message}')
        print()
        print_modes(json.loads(answer.message), args.modes)
        demo.spin_until(lambda: len(demo.loads) == len(children), args.timeout,
                        'the interface loads')
        demo.spin_until(lambda: demo.wrench_pub.get_subscription_count() > 0, args.timeout,
                        'the response node to subscribe to wrench')
        print()
        print(f'Demo wrench: Fx = {args.force:g} N in frame {frame!r} for {args.duration:g} s')
        start = demo.reset('reset_load_peaks', args.timeout)
        wrench = [args.force, 0.0, 0.0, 0.0, 0.0, 0.0]
        end = time.monotonic() + args.duration
        while time.monotonic() < end:
            demo.send(frame, wrench)
            demo.spin_for(0.02)
        demo.send(frame, [0.0] * 6)
        demo.spin_for(args.observe)
        # Published when they change (10 Hz at most) and once a second: the latest peaks
        # cover the impulse and all but the last second of its observation at least.
        peaks = demo.peaks_since(start, demo.node.get_clock().now().nanoseconds - int(
            PEAKS_LAG_S * 1e9), args.timeout, 'interface_load_peaks')
        print()
        print(f'Interface loads over {args.duration + args.observe:g} s (parent on child, '
              f'child frame; peaks of every integration step, interface_load_peaks)')
        print(f'{"Interface":<24} {"peak |F| (N)":>13} {"peak |M| (N m)":>15} '
              f'{"final Fx, Fy, Fz (N)":>30}')
        for child in children:
            values = peak_row(peaks, child)[0] if child in peaks[0] else [0.0] * 8
            final = demo.loads[child]
            print(f'{child:<24} {values[6]:>13.1f} {values[7]:>15.1f} '
                  f'{final[0]:>10.1f}{final[1]:>10.1f}{final[2]:>10.1f}')
        if station.vehicles and not args.no_dock:
            dock_vehicle(demo, station.vehicles[0].name, args.capture_speed, args.timeout)
    except Exception:
        log.seek(0)
        tail = log.read().decode(errors='replace').strip().splitlines()[-20:]
        if tail:
            print('node output:\n  ' + '\n  '.join(tail))
        raise
    finally:
        if demo is not None:
            demo.close()
        launch.stop(procs)
        log.close()
        if own_log_dir is not None:
            shutil.rmtree(own_log_dir, ignore_errors=True)
    print()
    print('Both nodes stopped.')
    return 0
