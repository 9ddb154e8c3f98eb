"""
``discus pub wrench FRAME fx,fy,fz,tx,ty,tz``: publish a wrench, as ``ros2 topic pub``.

A geometry_msgs/WrenchStamped (``ros_convert.wrench_message``: ``header.frame_id`` FRAME,
the force (N) and torque (N m) in FRAME's axes, stamped with the node clock at each
publication) on ``--topic`` (default the relative ``wrench``: the response node's input;
reliable, volatile, keep last 100, as its subscription). It waits up to ``--timeout`` for a
subscriber first (``--wait-subscribers N``: N of them; a message published before a
subscriber is matched is lost for it): none is one line and exit status 1. Without
``--rate`` one message is published and delivered (acknowledged); with ``--rate HZ`` it is
published every 1/HZ s, for ``--for S`` seconds or until Ctrl-C. The
response node holds each wrench for its ``wrench_timeout_s`` (1 s by default): to hold a
wrench, publish it at a rate. Docs: docs/ros.md, "Without ros2cli".
"""

#: Highest --rate (Hz): beyond about 2 kHz reliable delivery drops messages here.
MAX_RATE_HZ = 2000.0
#: Seconds the last messages may take to be acknowledged by every subscriber.
ACK_TIMEOUT_S = 5.0


def add_arguments(parser):
    """Add the arguments of ``discus pub``."""
    from discus_ros.commands.common import positive_float, positive_int
    from discus_ros.commands.ros_tools import add_common_options
    parser.add_argument('kind', choices=('wrench',), help='what to publish: wrench')
    parser.add_argument('frame', metavar='FRAME',
                        help='header.frame_id: the frame the wrench acts at (a module, '
                             '<appendage>/<node>, a load point)')
    parser.add_argument('values', metavar='fx,fy,fz,tx,ty,tz',
                        help="force (N) and torque (N m) in the frame's axes")
    parser.add_argument('--rate', type=positive_float, metavar='HZ',
                        help=f'publish every 1/HZ s (at most {MAX_RATE_HZ:g} Hz; default: '
                             'once)')
    parser.add_argument('--for', type=positive_float, dest='duration', metavar='S',
                        help='with --rate: for S seconds (default: until Ctrl-C)')
    parser.add_argument('--topic', default='wrench', metavar='TOPIC',
                        help='topic (default: wrench, resolved in the node namespace)')
    parser.add_argument('--wait-subscribers', type=positive_int, default=1, metavar='N',
                        help='wait for N matched subscribers before publishing (default 1, '
                             "as ros2 topic pub's --wait-matching-subscriptions)")
    add_common_options(parser, 'seconds to wait for a subscriber (default 10)')


def parse_values(frame, text):
    """Return the 6 numbers of ``fx,fy,fz,tx,ty,tz`` (InputError naming the frame)."""
    from discus_ros.core.errors import InputError
    from discus_ros.core.inputs import CommandLine, parse_number
    if not frame.strip():
        raise InputError('pub wrench: FRAME must not be empty')
    parts = str(text).split(',')
    if len(parts) != 6:
        raise InputError(f'pub wrench {frame}: expected 6 comma-separated numbers '
                         f'fx,fy,fz,tx,ty,tz, got {len(parts)}')
    return [parse_number(p, CommandLine(), f'pub wrench {frame}') for p in parts]


def run(args):
    """Run ``discus pub wrench``."""
    import time

    from discus_ros.commands.ros_tools import NotThere, report, Session
    from discus_ros.core.errors import InputError
    values = parse_values(args.frame, args.values)
    if args.duration is not None and args.rate is None:
        raise InputError('pub: --for S needs --rate HZ')
    if args.rate is not None and args.rate > MAX_RATE_HZ:
        raise InputError(f'pub: --rate {args.rate:g} Hz: at most {MAX_RATE_HZ:g} Hz')
    count = 0
    try:
        with Session('pub', args.ros_args) as session:
            from geometry_msgs.msg import WrenchStamped
            from rclpy.duration import Duration
            from rclpy.qos import QoSProfile, ReliabilityPolicy

            from discus_ros.ros import convert as ros_convert
            name = session.topic(args.topic)
            pub = session.node.create_publisher(
                WrenchStamped, name, QoSProfile(depth=100,
                                                reliability=ReliabilityPolicy.RELIABLE))
            wanted = args.wait_subscribers
            if not session.wait(lambda: pub.get_subscription_count() >= wanted, args.timeout):
                found = pub.get_subscription_count()
                raise NotThere((f'no subscriber on {name}' if not found else
                                f'{found} of {wanted} subscribers on {name}')
                               + f' within {args.timeout:g} s (is the response node running, '
                               'in this namespace?)')
            clock = session.node.get_clock()

            def publish():
                pub.publish(ros_convert.wrench_message(values, args.frame,
                                                       clock.now().to_msg()))

            try:
                if args.rate is None:
                    publish()
                    count = 1
                else:
                    period = 1.0 / args.rate
                    start = time.monotonic()
                    end = None if args.duration is None else start + args.duration
                    while end is None or start + count * period < end:
                        delay = start + count * period - time.monotonic()
                        if delay > 0:
                            session.spin(delay)
                            continue
                        publish()
                        count += 1
            except KeyboardInterrupt:
                pass
            if not pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
                raise NotThere(f'{name}: the subscribers did not acknowledge the last '
                               f'message within {ACK_TIMEOUT_S:g} s')
    except NotThere as exc:
        return report(exc)
    print(f'published {count} wrench{"es" if count != 1 else ""} at {args.frame} on {name}')
    return 0
