"""
What the ROS tools of the command line share: a private node, the graph, one-line failures.

``discus call``, ``discus echo``, ``discus pub`` and ``discus topics`` (modules
``ros_call``, ``ros_echo``, ``ros_pub``, ``ros_topics``) mirror ``ros2 service call``,
``ros2 topic echo``, ``ros2 topic pub`` and ``ros2 topic list -t`` on machines with the ROS 2
wheels and no ros2cli, as ``discus lifecycle`` mirrors ``ros2 lifecycle``. Each runs a node
of its own (``discus_<verb>_<pid>``) in a private rclpy context on the domain of
``ROS_DOMAIN_ID``; ``--ros-args`` after the other arguments give it remappings and a
namespace (relative names resolve in it, as a node's do). rclpy is imported only when one of
them runs.

Exit status: 0 done; 2 bad input (one ``discus: error:`` line, as every command); 1 when a
service, topic, subscriber or answer is not there within ``--timeout`` (one line saying what
was waited for and how long).
"""

import argparse
import os
import time

#: Seconds the graph is read at least before it is taken as complete (discovery is bimodal:
#: most peers at once, some after 0.2-2.8 s).
DISCOVERY_S = 2.0
#: Seconds the graph must stay the same before it is taken as complete.
STABLE_S = 1.0


class NotThere(Exception):
    """A service, topic, subscriber or answer that did not come within the timeout."""


def add_common_options(parser, timeout_help):
    """Add ``--timeout`` and ``--ros-args`` (the last: everything after it is ROS's)."""
    from discus_ros.commands.common import positive_float
    parser.add_argument('--timeout', type=positive_float, default=10.0, metavar='S',
                        help=timeout_help)
    parser.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[], dest='ros_args',
                        metavar='ARG', help='ROS arguments of the tool node (remapping, '
                                            'namespace), after the other arguments')


class Session:
    """
    A private rclpy context, a node and a single-threaded executor (a context manager).

    Parameters
    ----------
    verb : str
        Names the node (``discus_<verb>_<pid>``).
    ros_args : list of str
        ``--ros-args`` arguments (without the flag).

    """

    def __init__(self, verb, ros_args=()):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self.context = rclpy.Context()
        # Python's own SIGINT handling: Ctrl-C is a KeyboardInterrupt the verbs catch.
        rclpy.init(context=self.context, args=[f'discus_{verb}', '--ros-args', *ros_args],
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node = rclpy.create_node(f'discus_{verb}_{os.getpid()}',
                                          context=self.context)
        except Exception:
            rclpy.try_shutdown(context=self.context)
            raise
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self):
        """Return the session."""
        return self

    def __exit__(self, *exc):
        """Destroy the node and shut the context down."""
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin(self, seconds=0.05):
        """Run the callbacks ready within ``seconds``."""
        self.executor.spin_once(timeout_sec=seconds)

    def wait(self, predicate, timeout, step=0.05):
        """Spin until ``predicate()`` is true; return its last value (false on timeout)."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() >= deadline:
                return value
            self.spin(min(step, max(0.0, deadline - time.monotonic())))

    def topic(self, name):
        """Return ``name`` resolved in the node's namespace (``wrench`` -> ``/wrench``)."""
        return self.node.resolve_topic_name(name)

    def service(self, name):
        """Return the service ``name`` resolved in the node's namespace."""
        return self.node.resolve_service_name(name)

    def topic_types(self, name):
        """Return the types of the resolved topic ``name`` in the graph ([] if absent)."""
        return next((types for topic, types in self.node.get_topic_names_and_types()
                     if topic == name), [])

    def service_types(self, name):
        """Return the types of the resolved service ``name`` in the graph ([] if absent)."""
        return next((types for service, types in self.node.get_service_names_and_types()
                     if service == name), [])

    def stable_graph(self, read, timeout, minimum=DISCOVERY_S):
        """
        Return ``read()`` once the graph has settled.

        The graph is read for at least ``minimum`` s, then until the result has been the
        same, and not empty, for :data:`STABLE_S`, or until ``timeout``.
        """
        start = time.monotonic()
        deadline = start + max(timeout, 0.0)
        found, since = None, start
        while True:
            self.spin(0.1)
            now = time.monotonic()
            value = read()
            if value != found:
                found, since = value, now
            elif found and now - since >= STABLE_S and now - start >= min(minimum, timeout):
                return found
            if now >= deadline:
                return found


def domain():
    """Return the ROS domain in use, for the messages of :class:`NotThere`."""
    return os.environ.get('ROS_DOMAIN_ID', '0')


def report(exc):
    """Print a :class:`NotThere` as one line on stderr; return exit status 1."""
    import sys
    print(f'discus: error: {exc}', file=sys.stderr)
    return 1
