"""
Plumbing shared by the nodes: the ``main()`` pattern, error lines, loaders, the ticker.

Neither node imports the other; both import this module.

Parameters: the table and the checks of its values are in :mod:`discus_ros.node_params`
(the nodes import them from there).

Process. :func:`run_node` applies two process-wide settings on request, for
the integration thread of ``response_node``: the BLAS libraries limited to one
thread (threadpoolctl; the per-tick products are small, so BLAS workers only
add wake-up latency and fight the integration thread for the cores) and a
short GIL switch interval (``sys.setswitchinterval``), so that the integration
thread gets the interpreter back soon while an executor callback runs.
"""

from collections import OrderedDict
import functools
import math
import sys
import threading
import time

from discus_ros.core.errors import DiscusError
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: QoS of the latched topics: late subscribers get the last message.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def default_model_file():
    """Return the packaged default model path as a string."""
    from discus_ros.core.resources import default_model_path
    return str(default_model_path())


def error_line(exc):
    """Return the one-line message of an exception (core errors carry their own)."""
    if isinstance(exc, DiscusError):
        text = str(exc)
    else:
        text = f'{type(exc).__name__}: {exc}'
    return ' '.join(text.split())


def load_station(model_file):
    """
    Load and validate a station model, then check it fits in memory.

    Raises
    ------
    DiscusError
        The file cannot be read or is invalid (ModelError naming file, component and
        field), or the model is too large for the memory available.

    """
    from discus_ros.core.model import load_model
    try:
        from discus_ros.core.memory import check_memory
    except ModuleNotFoundError as exc:
        if exc.name != 'discus_ros.core.memory':
            raise
        from discus_ros.core.model import check_memory
    station = load_model(model_file)
    check_memory(station)
    return station


def at_start(build, *args):
    """
    Return ``build(*args)``, any failure as a :class:`DiscusError` line (start-up: exit 2).

    A node's model is loaded once in its constructor, before it spins: a bad file
    is then one error line and exit status 2 (:func:`run_node`), not a traceback.
    """
    try:
        return build(*args)
    except DiscusError:
        raise
    except Exception as exc:  # noqa: B902 - one line at start, not a traceback
        raise DiscusError(error_line(exc)) from None


def model_file_problem(path):
    """
    Return why ``path`` cannot be a model file, from its metadata only (None: it may be).

    The cheap check of a set-parameters callback (the file itself is read on a
    worker thread, :class:`BackgroundLoader`): the file exists, is a regular
    file and is within the size limit of every read
    (:func:`discus_ros.core.yamlio.check_file`, the metadata part of the one reader).
    """
    from discus_ros.core.yamlio import check_file
    try:
        check_file(path)
    except DiscusError as exc:
        return str(exc)
    return None


def guarded(fallback):
    """
    Return a decorator of node callbacks: an exception is logged, never raised into spin.

    ``fallback(self, exc, *args)`` gives the callback's result instead (a refused
    ``SetParametersResult``, a failed service response, None for a timer).
    """
    def decorate(method):
        @functools.wraps(method)
        def wrapper(self, *args):
            try:
                return method(self, *args)
            except Exception as exc:  # noqa: B902 - nothing may escape into spin
                if self.context.ok():       # (not a shutdown racing the callback)
                    self.get_logger().error(f'{method.__name__} failed: {error_line(exc)}',
                                            throttle_duration_sec=1.0)
                return fallback(self, exc, *args)
        return wrapper
    return decorate


def refused(self, exc, *args):
    """Return the refusal of a set-parameters request whose callback failed."""
    return SetParametersResult(successful=False, reason=f'internal error: {error_line(exc)}')


def failed_response(self, exc, request, response):
    """Return a std_srvs/Trigger response saying the callback failed."""
    response.success, response.message = False, f'internal error: {error_line(exc)}'
    return response


#: Order of the levels of :func:`summarise`.
LEVELS = ('OK', 'WARN', 'ERROR')


def summarise(problems, ok_message):
    """
    Return (level, message) of a /diagnostics status from ``problems`` [(level, text)].

    Levels are names (``'OK'``, ``'WARN'``, ``'ERROR'``); the level returned is the
    worst problem's as a ``DiagnosticStatus`` level, the message the problems'
    texts, worst first, or ``ok_message`` (OK) when there are none.
    """
    from discus_ros import ros_convert
    if not problems:
        return ros_convert.OK, ok_message
    ordered = sorted(problems, key=lambda p: LEVELS.index(p[0]), reverse=True)
    return getattr(ros_convert, ordered[0][0]), '; '.join(text for _, text in ordered)


class BackgroundLoader:
    """
    Load models on a worker thread; put them in service on the node's executor thread.

    ``request(key, build)`` asks for the model ``key`` (the parameters that define
    it, hashable): ``build()`` runs on a worker thread, so a slow or huge file
    never stalls the node's callbacks, and the model in service stays until the
    new one is ready. Then ``install(key, model, error)`` runs on the executor
    thread (a guard condition; ``error`` is the one-line reason of a failure,
    ``model`` None then), for the latest request only: a load superseded by a
    newer request while it ran is discarded. One worker at a time; requests
    made meanwhile collapse into the latest.

    Parameters
    ----------
    node : rclpy.node.Node
        Node of the guard condition.
    install : callable
        ``install(key, model, error)``, on the executor thread.
    in_service : hashable
        Key of the model in service at start.
    callback_group : rclpy callback group, optional
        Group of the guard condition (default: the node's).

    Attributes
    ----------
    in_service : hashable
        Key of the model in service.
    loads, failures : int
        Models put in service, loads failed (superseded ones not counted).
    last_error : str
        Reason of the last failure ('' after a success).

    """

    def __init__(self, node, install, in_service, callback_group=None):
        self._install = install
        self._node = node
        self._closed = False
        self._logger = node.get_logger()
        self._guard = node.create_guard_condition(self._deliver, callback_group=callback_group)
        self._cond = threading.Condition()
        self._wanted = None         # (key, build, ticket) waiting for the worker
        self._latest = (in_service, 0)      # (key, ticket) of the latest request
        self._settled = 0           # ticket of the latest request delivered or cancelled
        self._done = None           # (key, model, error, ticket) waiting for delivery
        self._worker = None
        self._outcome = (0, None)   # (ticket, error) of the last delivery
        self.in_service = in_service
        self.loads = 0
        self.failures = 0
        self.last_error = ''

    @property
    def loading(self):
        """Return the key being loaded (requested, not yet in service or failed), or None."""
        with self._cond:
            key, ticket = self._latest
            return None if ticket == self._settled else key

    def request(self, key, build, force=False):
        """
        Ask for model ``key`` built by ``build()``; return the request's ticket.

        Asking for the model in service (without ``force``, which re-reads it)
        cancels a pending load instead; the ticket is then None.
        """
        with self._cond:
            if self._closed:
                return None
            ticket = self._latest[1] + 1
            self._latest = (key, ticket)
            if key == self.in_service and not force:
                self._wanted, self._settled = None, ticket
                self._cond.notify_all()
                return None
            self._wanted = (key, build, ticket)
            if self._worker is None:
                self._worker = threading.Thread(target=self._work, name='model-loader',
                                                daemon=True)
                self._worker.start()
            return ticket

    def wait(self, ticket, timeout):
        """
        Wait at most ``timeout`` s for request ``ticket`` to be settled; return its outcome.

        Returns
        -------
        str or None
            None: in service; else why not: the load's one-line error, ``'superseded'``
            (a later request replaced it) or ``'timeout'`` (still loading).

        """
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._settled < ticket:
                left = deadline - time.monotonic()
                if left <= 0:
                    return 'timeout'
                self._cond.wait(left)
            done, error = self._outcome
            return error if done == ticket else 'superseded'

    def status(self):
        """
        Return (problems [(level, text)], values) for /diagnostics.

        WARN while the last load failed, a note while one runs; values
        ``model_loading`` (the file, ``key[0]``, of the load running, else ''),
        ``reloads``, ``failed_loads``, ``last_load_error``.
        """
        self.poll()
        loading = self.loading
        loading = str(loading[0]) if loading else ''
        problems = [('WARN', f'last model load failed: {self.last_error}')] if (
            self.last_error) else []
        if loading:
            problems.append(('OK', f'loading {loading}'))
        return problems, {'model_loading': loading, 'reloads': self.loads,
                          'failed_loads': self.failures, 'last_load_error': self.last_error}

    def _work(self):
        while True:
            with self._cond:
                job, self._wanted = self._wanted, None
                if job is None:
                    self._worker = None
                    return
            key, build, ticket = job
            try:
                done = (key, build(), None, ticket)
            except Exception as exc:  # noqa: B902 - the outcome, on /diagnostics
                done = (key, None, error_line(exc), ticket)
            with self._cond:
                if self._closed:
                    self._worker = None
                    return
                self._done = done
            try:
                self._guard.trigger()
            except Exception:  # noqa: B902 - the node is being destroyed
                return

    def close(self):
        """
        Stop delivering (the node's model is dropped): a load running is discarded.

        The worker thread ends after its build; the guard condition is destroyed.
        """
        with self._cond:
            self._closed = True
            self._wanted = self._done = None
            self._settled = self._latest[1]
            self._cond.notify_all()
        self._node.destroy_guard_condition(self._guard)

    def poll(self):
        """
        Trigger the delivery again if a result waits (a trigger can be lost; call it now and then).

        A multi-threaded executor that finds the guard condition triggered while its
        callback group is busy skips it, and the trigger is consumed; :meth:`status`
        calls this, so a result is delivered at the latest at the next status report.
        """
        with self._cond:
            waiting = self._done is not None and not self._closed
        if waiting:
            self._guard.trigger()
        return waiting

    def _deliver(self):
        # Results that came while a delivery ran (their trigger may be lost) are taken too.
        while self._deliver_one():
            pass

    def _deliver_one(self):
        with self._cond:
            done, self._done = self._done, None
            if done is None:
                return False
            if done[3] != self._latest[1]:
                return True     # superseded: a newer request was made
        key, model, error, ticket = done
        if error is None:
            try:
                self._install(key, model, None)
            except Exception as exc:  # noqa: B902 - a failed installation is a failed load
                error = error_line(exc)
        with self._cond:
            if error is None:
                self.in_service, self.loads, self.last_error = key, self.loads + 1, ''
            else:
                self.failures, self.last_error = self.failures + 1, error
            self._outcome, self._settled = (ticket, error), ticket
            self._cond.notify_all()
        if error is not None:
            try:
                self._install(key, None, error)
            except Exception as exc:  # noqa: B902 - nothing may escape into spin
                self._logger.error(f'model load failure not handled: {error_line(exc)}')
        return True


# ---------------------------------------------------------------------------- running

class KeyedWarnings:
    """
    Warnings of a node logged at most once every ``period_s`` per key, in bounded memory.

    rclpy's ``throttle_duration_sec`` throttles per call site; this throttles per
    key, e.g. (reason, frame), so one bad publisher does not hide another. Keys
    come from peers (a frame id), so memory is bounded: a key is forgotten once
    its period has passed (it would be logged again anyway), at most ``max_keys``
    are remembered, and while that many are in their period a warning of a new
    key is not logged but counted, and the count is logged once a period. Keys
    and messages should quote a peer's text clipped
    (:func:`discus_ros.core.realtime.clipped`).

    Attributes
    ----------
    logged, suppressed : int
        Warnings logged, and those not logged because too many keys were in their period.

    """

    def __init__(self, node, period_s=1.0, max_keys=64):
        self._logger = node.get_logger()
        self._period_s = period_s
        self._max_keys = max_keys
        self._last = OrderedDict()          # key -> time logged, oldest first
        self._lock = threading.Lock()
        self._held_back = 0                 # suppressed since the last summary
        self._summary_time = -math.inf
        self.logged = 0
        self.suppressed = 0

    @property
    def keys(self):
        """Return the number of keys remembered (at most ``max_keys``)."""
        return len(self._last)

    def warn(self, key, message):
        """Log ``message`` unless a warning with ``key`` was logged less than a period ago."""
        now = time.monotonic()
        with self._lock:
            last = self._last
            while last and now - next(iter(last.values())) >= self._period_s:
                last.popitem(last=False)
            if key in last:
                return
            if len(last) >= self._max_keys:
                self.suppressed += 1
                self._held_back += 1
                if now - self._summary_time < self._period_s:
                    return
                self._summary_time, count, self._held_back = now, self._held_back, 0
                message = (f'{count} warnings not logged in the last {self._period_s:g} s: '
                           f'more than {self._max_keys} distinct sources (last: {message})')
            else:
                last[key] = now
            self.logged += 1
        self._logger.warning(message)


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
        executor.spin()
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
