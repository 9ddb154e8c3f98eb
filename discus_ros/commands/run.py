"""
``discus run NODE [--ros-args ...]``: run a node as ``ros2 run discus_ros NODE`` would.

On machines with the ROS 2 wheels but without ros2cli this is the way to
start a node; the arguments after the node name are handed to it unchanged
(``--ros-args -p model_file:=... -r __ns:=/skylab``).
"""

import argparse

#: Executable name -> module defining ``main(args)``: the console scripts of setup.py.
NODES = {
    'modal_server': 'discus_ros.nodes.modal_server',
    'response_node': 'discus_ros.nodes.response_node',
}


def add_arguments(parser):
    """Add the arguments of ``discus run``."""
    parser.add_argument('node', choices=sorted(NODES), metavar='NODE',
                        help='executable: ' + ', '.join(sorted(NODES)))
    parser.add_argument('node_args', nargs=argparse.REMAINDER, metavar='...',
                        help='arguments of the node (--ros-args ...)')


def node_argv(args):
    """Return the argument vector the node's ``main`` gets (program name first)."""
    return [args.node] + list(args.node_args or []) + list(getattr(args, 'ros_args', None) or [])


def run(args):
    """Run ``discus run``: the node's main() in this process, until shutdown."""
    import importlib
    import sys
    module = importlib.import_module(NODES[args.node])
    argv = node_argv(args)
    sys.argv = argv
    return int(module.main(args=argv) or 0)
