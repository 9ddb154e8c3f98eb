"""
``discus launch [--params-file FILE] [--ros-args ...]``: start both nodes, as the launch file does.

For machines without ``ros2 launch``: the modal_server and response_node run
as ``discus run`` subprocesses with the shared parameter file
config/discus.yaml (or ``--params-file``); extra ``--ros-args`` go to both
(``-r __ns:=/skylab``, ``-p use_sim_time:=true``). Ctrl-C (SIGINT) or SIGTERM
stops both; when one node exits, the other is stopped too. Nothing is left
running: each child gets SIGINT, then SIGKILL after a timeout; and on Linux
each child is started with a parent-death signal (``prctl(PR_SET_PDEATHSIG,
SIGTERM)``), so a launcher killed outright (SIGKILL, no chance to stop them)
takes its nodes with it instead of leaving them orphaned.

``--single-process`` runs both nodes in this process instead: one context, one
multi-threaded executor, the same node names, parameters (the same parameter
file and ``--ros-args``, which apply to both) and behaviour, with the process
settings of ``response_node`` (one BLAS thread, a 0.2 ms GIL switch interval).
Messages between the two nodes and a client in this process still go through
the RMW (rclpy has no intra-process transport); what is saved is a process and
its start-up, and the model loads share one interpreter with the integration
thread (docs/ros.md, docs/performance.md: the wrench-to-load latency both ways).
"""

import os
import signal
import subprocess
import sys
import time

#: (executable, node name) of the nodes started, as in launch/discus.launch.py.
NODES = (('modal_server', 'modal_server'), ('response_node', 'modal_response'))
#: Seconds a node gets to exit after SIGINT before it is killed.
STOP_TIMEOUT_S = 10.0


def add_arguments(parser):
    """Add the arguments of ``discus launch``."""
    parser.add_argument('--params-file', metavar='FILE',
                        help='ROS parameter file of both nodes (default: config/discus.yaml)')
    parser.add_argument('--single-process', action='store_true',
                        help='run both nodes in this process (one context, one executor)')


def default_params_file():
    """Return the packaged config/discus.yaml."""
    from discus_ros.core.inputs import config_file
    return str(config_file('discus.yaml'))


def node_arguments(params_file, ros_args=()):
    """Return the ROS arguments of a node: the parameter file, then the user's ``--ros-args``."""
    ros_args = list(ros_args)
    if ros_args and ros_args[0] == '--ros-args':
        ros_args = ros_args[1:]
    return ['--ros-args', '--params-file', params_file] + ros_args


def node_command(executable, params_file, ros_args=()):
    """Return the command line running one node through ``discus run``."""
    return [sys.executable, '-m', 'discus_ros.cli', 'run', executable] + node_arguments(
        params_file, ros_args)


def make_both():
    """Build both nodes in this process (after ``rclpy.init``); none is left on a failure."""
    from discus_ros.nodes.modal_server import ModalServer
    from discus_ros.nodes.response_node import ResponseNode
    nodes = []
    try:
        for make in (ModalServer, ResponseNode):
            nodes.append(make())
    except BaseException:
        for node in nodes:
            node.destroy_node()
        raise
    return nodes


def run_single_process(params_file, ros_args=()):
    """Run both nodes in this process until SIGINT/SIGTERM; return the exit status."""
    from discus_ros.ros.main import run_node
    from rclpy.executors import MultiThreadedExecutor
    # Three threads as modal_server has (get_modes answers while reload_model waits), one
    # more for the response node's callbacks (its integration runs on a thread of its own).
    return run_node('discus launch', make_both, lambda: MultiThreadedExecutor(num_threads=4),
                    ['discus_launch'] + node_arguments(params_file, ros_args),
                    blas_threads=1, switch_interval_s=0.0002)


def stop(procs, timeout=STOP_TIMEOUT_S):
    """SIGINT every running process, SIGKILL those still running after ``timeout``."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for proc in procs:
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


#: prctl option: the signal a process gets when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1


def die_with_parent():
    """
    Return a ``preexec_fn`` that makes the child get SIGTERM when this process dies.

    Linux only (``prctl(PR_SET_PDEATHSIG)``, kept across ``exec``); None elsewhere.
    The function is looked up here, in the parent, so that the child runs no import.
    """
    try:
        import ctypes
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def preexec():
        prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:          # the parent died before the call
            os.kill(os.getpid(), signal.SIGTERM)
    return preexec


def start(params_file, ros_args=(), env=None, **popen_kwargs):
    """Start both nodes (each dies with this process); return their Popen objects."""
    env = dict(os.environ if env is None else env)
    popen_kwargs.setdefault('preexec_fn', die_with_parent())
    procs = []
    try:
        for executable, _ in NODES:
            procs.append(subprocess.Popen(node_command(executable, params_file, ros_args),
                                          env=env, **popen_kwargs))
    except OSError:
        stop(procs)
        raise
    return procs


def run(args):
    """Run ``discus launch`` until a signal or until a node exits."""
    from discus_ros.core.inputs import check_file
    params_file = args.params_file or default_params_file()
    check_file(params_file)     # a regular file within the limit: rcl's parser reads it
    if getattr(args, 'single_process', False):
        return run_single_process(params_file, getattr(args, 'ros_args', None) or ())
    stopping = []

    def on_signal(signum, frame):
        stopping.append(signum)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    procs = start(params_file, getattr(args, 'ros_args', None) or ())
    try:
        while not stopping and all(p.poll() is None for p in procs):
            time.sleep(0.1)
    finally:
        stop(procs)
        for s, handler in old.items():
            signal.signal(s, handler)
    if stopping:
        return 0
    return max(abs(p.returncode or 0) for p in procs)
