"""
The ``main()`` of a node executable: init, build, spin, one error line, shutdown.

Process. :func:`run_node` applies two process-wide settings on request, for the integration
thread of ``response_node``: the BLAS libraries limited to one thread (threadpoolctl; the
per-tick products are small, so BLAS workers only add wake-up latency and fight the
integration thread for the cores) and a short GIL switch interval
(``sys.setswitchinterval``), so that the integration thread gets the interpreter back soon
while an executor callback runs.

Spinning. :func:`spin` runs an executor until shutdown past rclpy's race between destroying
an entity and building the wait set (rclpy issue 1284, in Jazzy's rclpy 7.1): a publisher or
subscription (each has event handlers) destroyed by a callback on another thread of a
multi-threaded executor, while the executor adds the handlers to its wait set, raises
InvalidHandle in the executor's thread, which ended the spin and so the process. The
response node destroys the topics of interfaces gone after a docking; ``discus launch
--single-process`` runs it on a multi-threaded executor.
"""

import sys

from discus_ros.core.errors import DiscusError

from .failures import error_line


def spin(executor):
    """
    Run ``executor`` until shutdown; return the number of wait sets built again.

    An InvalidHandle raised while the executor waits (an entity destroyed meanwhile, module
    docstring) builds the wait set again without it; after shutdown it ends the spin.
    """
    from rclpy.exceptions import InvalidHandle
    retried = 0
    while True:
        try:
            executor.spin()
            return retried
        except InvalidHandle:
            if not executor.context.ok():
                return retried
            retried += 1


def run_node(name, make_node, make_executor, args=None, blas_threads=None,
             switch_interval_s=None):
    """
    Run a node until shutdown: the Jazzy ``main()`` pattern shared by both executables.

    A start-up :class:`DiscusError` (bad model file or parameter) is one line on
    stderr and exit status 2; SIGINT/SIGTERM end it with status 0.

    Parameters
    ----------
    name : str
        Executable name, in the error line.
    make_node, make_executor : callable
        Build the node, or a list of nodes sharing the process (after ``rclpy.init``),
        and their executor.
    args : list of str, optional
        Command line for ``rclpy.init``.
    blas_threads : int, optional
        Limit the BLAS libraries to this many threads once the node is built (its
        model loaded them), through threadpoolctl; None: unchanged.
    switch_interval_s : float, optional
        ``sys.setswitchinterval`` for the process; None: unchanged.

    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args)
    nodes = []
    try:
        made = make_node()
        nodes = list(made) if isinstance(made, (list, tuple)) else [made]
        if blas_threads is not None:
            from threadpoolctl import threadpool_limits
            threadpool_limits(limits=blas_threads, user_api='blas')
        if switch_interval_s is not None:
            sys.setswitchinterval(switch_interval_s)
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except DiscusError as exc:
        print(f'{name}: error: {error_line(exc)}', file=sys.stderr)
        return 2
    except RuntimeError:
        # A signal shut the context down while the executor was taking a message.
        if rclpy.ok():
            raise
    finally:
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
