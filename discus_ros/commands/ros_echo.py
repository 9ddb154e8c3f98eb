"""
``discus echo TOPIC``: print a topic's messages as YAML, as ``ros2 topic echo``.

The type comes from the graph (any topic whose interface package is installed: the nodes'
std_msgs, geometry_msgs, diagnostic_msgs, visualization_msgs, ... messages); each message is
printed as YAML (``introspection.message_text``: fields in order, arrays as lists) followed by
``---``. The subscription's QoS matches the publishers': transient local when every
publisher is (so a latched topic such as ``mode_frequencies`` delivers its last message to
this late joiner), best effort when one is, else reliable and volatile; depth 10. ``--once``
prints one message and exits, ``--count N`` N messages; otherwise it runs until Ctrl-C.
Exit status 1 when the topic is not in the graph, or no message comes, within ``--timeout``.
Docs: docs/ros.md, "Without ros2cli".
"""


def add_arguments(parser):
    """Add the arguments of ``discus echo``."""
    from discus_ros.commands.common import positive_int
    from discus_ros.commands.ros_tools import add_common_options
    parser.add_argument('topic', metavar='TOPIC', help='topic name (relative names resolve '
                                                       "in the tool node's namespace)")
    parser.add_argument('--once', action='store_true', help='print one message and exit')
    parser.add_argument('--count', type=positive_int, metavar='N',
                        help='print N messages and exit')
    add_common_options(parser, 'seconds to wait for the topic and for its first message '
                               '(default 10)')


def matching_qos(infos, depth=10):
    """
    Return the subscription QoS that hears every publisher of ``infos`` (endpoint infos).

    Transient local when every publisher is, best effort when any publisher is (as ``ros2
    topic echo`` chooses), else reliable; volatile; keep last ``depth``.
    """
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    qos = [i.qos_profile for i in infos]
    durable = bool(qos) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in qos)
    best_effort = any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in qos)
    return QoSProfile(depth=depth,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if durable
                                  else DurabilityPolicy.VOLATILE),
                      reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                   else ReliabilityPolicy.RELIABLE))


def run(args):
    """Run ``discus echo``."""
    import sys
    import time

    from discus_ros.ros import introspection
    from discus_ros.commands.ros_tools import domain, NotThere, report, Session
    from discus_ros.core.errors import InputError
    if args.once and args.count:
        raise InputError('echo: --once or --count N, not both')
    wanted = 1 if args.once else args.count
    try:
        with Session('echo', args.ros_args) as session:
            name = session.topic(args.topic)
            types = session.wait(lambda: session.topic_types(name), args.timeout)
            if not types:
                raise NotThere(f'no topic {name} within {args.timeout:g} s (ROS_DOMAIN_ID '
                               f'{domain()}: is the node running, in this namespace?)')
            if len(types) > 1:
                raise InputError(f'{name}: published with several types ({", ".join(types)})')
            msg_type = introspection.message_class(types[0])
            # The publishers' QoS (discovered with the topic, or soon after).
            session.wait(lambda: session.node.get_publishers_info_by_topic(name), 1.0)
            qos = matching_qos(session.node.get_publishers_info_by_topic(name))
            received = []
            session.node.create_subscription(msg_type, name, received.append, qos)
            printed = 0
            deadline = time.monotonic() + args.timeout
            while wanted is None or printed < wanted:
                if not received:
                    if printed == 0 and time.monotonic() > deadline:
                        raise NotThere(f'{name}: no message within {args.timeout:g} s')
                    session.spin(0.05)
                    continue
                msg = received.pop(0)
                sys.stdout.write(introspection.message_text(msg) + '---\n')
                sys.stdout.flush()
                printed += 1
    except NotThere as exc:
        return report(exc)
    except KeyboardInterrupt:
        return 0
    return 0
