"""
``discus topics``: the topics of the ROS graph and their types, as ``ros2 topic list -t``.

One line per topic, ``NAME [TYPE]``, sorted by name (the nodes' relative names resolved in
their namespaces, ``/interface_loads/Lab``). The graph is read for at least 2 s, then until
it has been the same for 1 s, or ``--timeout``: a node that joined later is listed by the
next call. ``--no-types`` prints the names only. Docs: docs/ros.md, "Without ros2cli".
"""


def add_arguments(parser):
    """Add the arguments of ``discus topics``."""
    from discus_ros.commands.ros_tools import add_common_options
    parser.add_argument('--no-types', action='store_true', help='the topic names only')
    add_common_options(parser, 'seconds to read the graph at most (default 10)')


def run(args):
    """Run ``discus topics``."""
    from discus_ros.commands.ros_tools import Session
    with Session('topics', args.ros_args) as session:
        topics = session.stable_graph(
            lambda: sorted((name, tuple(types)) for name, types
                           in session.node.get_topic_names_and_types()), args.timeout)
    for name, types in topics or []:
        print(name if args.no_types else f'{name} [{", ".join(types)}]')
    return 0
