"""
``discus lifecycle``: drive managed nodes, as ``ros2 lifecycle`` does, without ros2cli.

``discus lifecycle nodes`` lists the managed nodes in the graph;
``discus lifecycle get NODE`` prints a node's state;
``discus lifecycle list NODE`` its available transitions;
``discus lifecycle set NODE TRANSITION [TRANSITION ...]`` asks for transitions
in turn (``configure``, ``activate``, ``deactivate``, ``cleanup``,
``shutdown``), stopping at the first that fails. ``NODE`` is a node name with
its namespace (``/skylab/modal_response``; a name without a leading ``/`` is
in the root namespace), on the ROS domain of ``ROS_DOMAIN_ID``. Exit status 0
when every transition succeeded, 1 when one failed (the node's log and
/diagnostics say why), 2 when the node is not found within ``--timeout``.
"""

import os
import time

#: Seconds ``discus lifecycle nodes`` reads the graph at least (discovery of every peer).
DISCOVERY_S = 3.0
#: Transitions by label (a node's own labels: 'shutdown' maps to the state's shutdown).
TRANSITIONS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')


def add_arguments(parser):
    """Add the arguments of ``discus lifecycle``."""
    parser.add_argument('verb', choices=('nodes', 'get', 'list', 'set'),
                        help='nodes: the managed nodes; get: the state; list: the available '
                             'transitions; set: ask for transitions')
    parser.add_argument('node', nargs='?', help='node name with its namespace')
    parser.add_argument('transitions', nargs='*', metavar='TRANSITION',
                        help='for set: ' + ', '.join(TRANSITIONS))
    parser.add_argument('--timeout', type=float, default=10.0, metavar='S',
                        help='seconds to wait for the node and for each answer (default 10)')


def full_name(node):
    """Return ``node`` with its namespace (a leading ``/``)."""
    return node if node.startswith('/') else '/' + node


class LifecycleClient:
    """The lifecycle services of one node, called from a private node of this process."""

    def __init__(self, ros_node, executor, target, timeout):
        from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
        self._node = ros_node
        self._executor = executor
        self._timeout = timeout
        self.target = target
        self._get = ros_node.create_client(GetState, f'{target}/get_state')
        self._list = ros_node.create_client(GetAvailableTransitions,
                                            f'{target}/get_available_transitions')
        self._change = ros_node.create_client(ChangeState, f'{target}/change_state')

    def wait(self):
        """Wait for the node's services; False when they are not found within the timeout."""
        deadline = time.monotonic() + self._timeout
        while time.monotonic() < deadline:
            if all(c.service_is_ready() for c in (self._get, self._list, self._change)):
                return True
            self._spin(0.05)
        return False

    def _spin(self, seconds):
        self._executor.spin_once(timeout_sec=seconds)

    def _call(self, client, request, what):
        from discus_ros.core.errors import InputError
        future = client.call_async(request)
        deadline = time.monotonic() + self._timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise InputError(f'{self.target}: no answer to {what} within '
                                 f'{self._timeout:g} s')
            self._spin(0.05)
        return future.result()

    def state(self):
        """Return the node's state label."""
        from lifecycle_msgs.srv import GetState
        return self._call(self._get, GetState.Request(), 'get_state').current_state.label

    def transitions(self):
        """Return [(transition label, goal state label)] available now."""
        from lifecycle_msgs.srv import GetAvailableTransitions
        answer = self._call(self._list, GetAvailableTransitions.Request(),
                            'get_available_transitions')
        return [(t.transition.label, t.goal_state.label) for t in answer.available_transitions]

    def change(self, label):
        """Ask for the transition ``label``; return whether it succeeded."""
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.label = label
        return self._call(self._change, request, label).success


def managed_nodes(ros_node, executor, timeout):
    """
    Return the names of the nodes serving a lifecycle ``get_state``.

    Discovery takes up to seconds (bimodal: most peers at once, some after 0.2-2.8 s):
    the graph is read for at least :data:`DISCOVERY_S`, then until its list has been
    the same, and not empty, for one second, or until ``timeout``.
    """
    start = time.monotonic()
    deadline = start + timeout
    names, since = [], start
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
        found = sorted(name[:-len('/get_state')] for name, types
                       in ros_node.get_service_names_and_types()
                       if name.endswith('/get_state') and 'lifecycle_msgs/srv/GetState' in types)
        now = time.monotonic()
        if found != names:
            names, since = found, now
        elif names and now - since >= 1.0 and now - start >= min(DISCOVERY_S, timeout):
            break
    return names


def run(args):
    """Run ``discus lifecycle``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from discus_ros.core.errors import InputError
    if args.verb != 'nodes' and not args.node:
        raise InputError(f'lifecycle {args.verb}: a node name is required')
    if args.verb == 'set':
        if not args.transitions:
            raise InputError('lifecycle set: at least one transition is required: '
                             + ', '.join(TRANSITIONS))
        bad = [t for t in args.transitions if t not in TRANSITIONS]
        if bad:
            raise InputError(f'lifecycle set: unknown transition {bad[0]!r} (one of '
                             f'{", ".join(TRANSITIONS)})')
    elif args.transitions:
        raise InputError(f'lifecycle {args.verb}: unexpected arguments {args.transitions}')
    context = rclpy.Context()
    rclpy.init(context=context, args=[])
    ros_node = rclpy.create_node(f'discus_lifecycle_{os.getpid()}', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(ros_node)
    try:
        if args.verb == 'nodes':
            for name in managed_nodes(ros_node, executor, args.timeout):
                print(name)
            return 0
        client = LifecycleClient(ros_node, executor, full_name(args.node), args.timeout)
        if not client.wait():
            raise InputError(f'{client.target}: no managed node of this name (its lifecycle '
                             f'services were not found within {args.timeout:g} s)')
        if args.verb == 'get':
            print(client.state())
            return 0
        if args.verb == 'list':
            for label, goal in client.transitions():
                print(f'{label} -> {goal}')
            return 0
        for label in args.transitions:
            ok = client.change(label)
            print(f'{client.target}: {label} {"done" if ok else "FAILED"}, now '
                  f'{client.state()}', flush=True)
            if not ok:
                return 1
        return 0
    finally:
        executor.shutdown()
        ros_node.destroy_node()
        rclpy.try_shutdown(context=context)
