"""
Loading a node's model: the packaged default, the checked station, a loader off the executor.

:func:`load_station` reads and validates a model file and checks that it fits in memory;
:func:`model_file_problem` is the cheap metadata check of a parameter callback;
:class:`BackgroundLoader` builds models on a worker thread and puts the latest requested
in service on the executor thread.
"""

import threading
import time

from discus_ros.core.errors import DiscusError

from .failures import error_line


def default_model_file():
    """Return the packaged default model path as a string."""
    from discus_ros.core.inputs import default_model_path
    return str(default_model_path())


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
    from discus_ros.core.modes import check_memory
    station = load_model(model_file)
    check_memory(station)
    return station


def model_file_problem(path):
    """
    Return why ``path`` cannot be a model file, from its metadata only (None: it may be).

    The cheap check of a set-parameters callback (the file itself is read on a
    worker thread, :class:`BackgroundLoader`): the file exists, is a regular
    file and is within the size limit of every read
    (:func:`discus_ros.core.inputs.yamlio.check_file`, the metadata part of the one reader).
    """
    from discus_ros.core.inputs import check_file
    try:
        check_file(path)
    except DiscusError as exc:
        return str(exc)
    return None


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
