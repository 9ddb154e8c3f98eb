"""
``discus replay BAG``: publish a bag's wrenches on ``wrench`` again, with their spacing.

The wrench messages of a rosbag2 bag (``discus simulate --bag`` or ``ros2 bag record`` of a
GNC run; topic ``--topic``, default ``wrench`` or ``/wrench``) are published on the
relative topic ``wrench`` (remap with ``--ros-args -r wrench:=...``) at their recorded log
times from the bag's start, divided by ``--rate``, each with its ``header.frame_id`` and
values and a stamp re-based to now (the node clock at the start plus the message's offset),
so that a running ``response_node`` is driven again. The response node forgets a wrench
older than its ``wrench_timeout_s`` (1 s): a recorded constant wrench is one message, so the
latest non-zero wrench of each frame is published again every ``--hold`` seconds (default
0.1) until the next message at that frame or the bag's end, as a GNC publisher would.

The replay waits up to ``--wait`` seconds for a subscriber before its clock starts, then
runs to the bag's end (the last message of any topic) and exits 0, also on SIGINT/SIGTERM.
Docs: docs/recordings.md.
"""

import argparse

from discus_ros.commands.common import positive_float


def _nonnegative(text):
    """Argparse type: a finite number >= 0."""
    from discus_ros.core.inputs import CommandLine, parse_number
    return parse_number(text, CommandLine(argparse.ArgumentTypeError), nonnegative=True,
                        must='a finite number >= 0')


def add_arguments(parser):
    """Add the arguments of ``discus replay``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory (discus simulate --bag, '
                                                   'ros2 bag record)')
    parser.add_argument('--rate', type=positive_float, default=1.0, metavar='R',
                        help='speed factor, 1e-6 to 1e6 (default 1: the recorded spacing; 2: '
                             'twice as fast)')
    parser.add_argument('--topic', default='wrench', metavar='TOPIC',
                        help='topic of the bag replayed (default: wrench, also /wrench)')
    parser.add_argument('--hold', type=_nonnegative, default=0.1, metavar='S',
                        help='republish the wrench held at each frame every S s, 0.001 to 1e6 '
                             '(default 0.1; 0: the recorded messages only)')
    parser.add_argument('--wait', type=_nonnegative, default=10.0, metavar='S',
                        help='wait up to S s for a subscriber before starting (default 10)')
    parser.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[], dest='ros_args',
                        metavar='ARG', help='ROS arguments of the replay node (remapping, '
                                            'namespace), after BAG and the options')


def publish_plan(node, publisher, plan, stop, end_offset=0, clock_ns=None):
    """
    Publish a replay plan in real time, then wait to its end; return the count published.

    Parameters
    ----------
    node : rclpy.node.Node
        Its clock stamps the messages: ``now`` at the start plus each offset.
    publisher : rclpy.publisher.Publisher
        WrenchStamped publisher.
    plan : sequence of (int, str, array_like)
        :func:`discus_ros.history.replay.replay_plan`: offsets (ns) from the start, frames,
        values.
    stop : threading.Event
        Set to stop early.
    end_offset : int
        The replay's end (ns from its start): the bag's last message, of any topic.
    clock_ns : callable, optional
        Monotonic clock pacing the plan (default ``time.monotonic_ns``).

    """
    import time

    from discus_ros.ros import convert as ros_convert
    clock_ns = clock_ns or time.monotonic_ns
    base = node.get_clock().now().nanoseconds
    start = clock_ns()
    count = 0
    for offset, frame, value in plan:
        if _wait_until(stop, start + offset, clock_ns) or stop.is_set():
            break
        publisher.publish(ros_convert.wrench_message(
            value, frame, ros_convert.nanoseconds_stamp(base + offset)))
        count += 1
    _wait_until(stop, start + end_offset, clock_ns)
    return count


#: Longest single wait (s): a longer one is cut in pieces (a timeout too large overflows).
WAIT_PIECE_S = 3600.0


def _wait_until(stop, deadline_ns, clock_ns):
    """Wait until ``clock_ns()`` reaches ``deadline_ns``; return True if ``stop`` was set."""
    while True:
        delay = (deadline_ns - clock_ns()) * 1e-9
        if delay <= 0.0:
            return stop.is_set()
        if stop.wait(min(delay, WAIT_PIECE_S)):
            return True


#: Seconds the replay waits at its end for its subscribers to acknowledge every message.
ACK_TIMEOUT_S = 5.0
#: Speed factors of a replay: a million times slower to a million times faster.
RATE_RANGE = (1e-6, 1e6)
#: Republication periods of a held wrench (s), besides 0: 1 ms (1 kHz per frame) to 1e6 s.
HOLD_RANGE = (1e-3, 1e6)


def check_timing(rate, hold):
    """Refuse in one line a ``--rate`` or a ``--hold`` out of range (the ranges above)."""
    from discus_ros.core.errors import InputError
    lo, hi = RATE_RANGE
    if not lo <= rate <= hi:
        raise InputError(f'--rate {rate:g}: must be from {lo:g} to {hi:g} (a speed factor)')
    lo, hi = HOLD_RANGE
    if hold != 0 and not lo <= hold <= hi:
        raise InputError(f'--hold {hold:g}: must be 0 (no republication) or from {lo:g} s '
                         f'(a republication every millisecond per frame) to {hi:g} s')


def run(args):
    """Run ``discus replay``."""
    import signal
    import sys
    import threading
    import time

    from discus_ros import recording
    from discus_ros.history.replay import replay_plan

    check_timing(args.rate, args.hold)
    messages, start_ns, end_ns = recording.read_wrenches(args.bag, args.topic)
    plan = replay_plan(messages, start_ns, end_ns, args.rate, int(round(args.hold * 1e9)))
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from geometry_msgs.msg import WrenchStamped

    stop = threading.Event()
    handlers = {s: signal.signal(s, lambda *_: stop.set())
                for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=['discus_replay', '--ros-args', *args.ros_args],
               signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = rclpy.create_node('bag_replay')
        pub = node.create_publisher(
            WrenchStamped, 'wrench', QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + args.wait
        while (pub.get_subscription_count() == 0 and time.monotonic() < deadline
               and not stop.is_set()):
            stop.wait(0.01)
        if pub.get_subscription_count() == 0 and args.wait > 0 and not stop.is_set():
            print(f'discus replay: no subscriber on {pub.topic_name} after {args.wait:g} s, '
                  'replaying anyway', file=sys.stderr)
        t0 = time.monotonic()
        count = publish_plan(node, pub, plan, stop,
                             int(round((end_ns - start_ns) / args.rate)))
        # Reliable delivery finishes after publish() returns: exiting at once lost the last
        # messages on a loaded machine. Wait (bounded) until every subscriber acknowledged.
        if not stop.is_set() and not pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
            print(f'discus replay: not every subscriber acknowledged every message within '
                  f'{ACK_TIMEOUT_S:g} s', file=sys.stderr)
        frames = len({frame for _, frame, _ in messages})
        print(f'{args.bag}: {len(messages)} wrench messages at {frames} frames, {count} '
              f'published on {pub.topic_name} over {time.monotonic() - t0:.3f} s'
              + (' (stopped)' if stop.is_set() else ''))
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    return 0
