"""
Response models built in a worker process: a re-synthesis that does not hold this process's GIL.

The re-synthesis of a configuration (a :class:`~discus_ros.core.response.ResponseModel` of the
configured station: modes, damping, load and pose maps) is 15 ms of Python and numpy for
Skylab, about 0.6 s for a 1,000-mode station. On a thread of the process that integrates in
real time its Python parts hold the GIL against the integration thread (docs/performance.md,
"The response node while the station changes"). A :class:`ModelWorker` runs it in one
persistent worker process instead: a fresh interpreter (``python -m
discus_ros.core.realtime.resynthesis_worker``, the whole environment inherited but one BLAS
thread; never a fork of a process that has ROS or DDS threads; reniced by :data:`DEFAULT_NICE`)
that imports the core once and serves requests one at a time over a pair of pipes
(:class:`multiprocessing.connection.Connection`). The caller's thread blocks in the pipe reads,
with the GIL released.

Transfer. A result is pickled with protocol 5 and its arrays out of band: the
pickle stream holds the small objects, and the contiguous arrays' bytes follow
together (each aligned on 64 bytes), read straight into one writable buffer in
reads of up to :data:`CHUNK` bytes that release the GIL (no copy under the
GIL), which the unpickled arrays use in place. The receiving thread then
holds the GIL in short pieces between pipe reads (about 2 ms in all for
Skylab's model of 1 MB, the longest piece the unpickling, under 1 ms), never
for a build (docs/performance.md).

Stations. :meth:`ModelWorker.build` sends a station once (the worker keeps the
last :data:`KEPT_STATIONS`), then only the configuration and the model options.

Failures come back as one-line :class:`~discus_ros.core.errors.DiscusError` s
and the worker serves the next request: an exception in the build (a bad
configuration, a model the solver refuses) is its one-line message; a worker
that dies during a request (killed, out of memory, a crash) is
``re-synthesis worker died (...)`` and a new worker is started for the next
request; one that does not answer within ``timeout_s`` is stopped. A worker
found dead between requests is replaced before the request is sent.
With ``local`` the same calls run in the calling thread (no process).
"""

from collections import OrderedDict
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
import weakref

import numpy as np

from ..errors import DiscusError

#: Stations a worker keeps (the most recently used); the caller mirrors the set.
KEPT_STATIONS = 4
#: Niceness added to the worker process (it yields the cores to the integration).
DEFAULT_NICE = 5
#: Seconds a new worker may take to start (import the core) before it counts as dead.
START_TIMEOUT_S = 120.0

_STATIONS = OrderedDict()       # in the worker: token -> Station


def error_line(exc):
    """Return the one-line message of an exception (core errors carry their own)."""
    text = str(exc) if isinstance(exc, DiscusError) else f'{type(exc).__name__}: {exc}'
    return ' '.join(text.split())


def keep_station(token, station):
    """Keep ``station`` under ``token`` (worker side; the oldest beyond the limit dropped)."""
    _STATIONS[token] = station
    _STATIONS.move_to_end(token)
    while len(_STATIONS) > KEPT_STATIONS:
        _STATIONS.popitem(last=False)


def build_model(station, configuration, options):
    """
    Return the ResponseModel of ``configuration`` of ``station``.

    ``station`` is a Station, or (in the worker) the token it was kept under.
    """
    from ..response import configured_station, ResponseModel
    if isinstance(station, int):
        token = station
        station = _STATIONS[token]
        _STATIONS.move_to_end(token)
    return ResponseModel(configured_station(station, configuration), **dict(options))


#: Bytes of one pipe read or write of a result's arrays (and the pipe size asked for).
CHUNK = 1 << 20


def _grow_pipe(fd):
    """Ask for a pipe buffer of :data:`CHUNK` bytes (Linux; fewer, larger reads)."""
    try:
        import fcntl
        fcntl.fcntl(fd, getattr(fcntl, 'F_SETPIPE_SZ', 1031), CHUNK)
    except (ImportError, OSError):
        pass


def _write_all(fd, data):
    """Write ``data`` (bytes-like) to ``fd`` in chunks."""
    view, done = memoryview(data), 0
    while done < len(view):
        done += os.write(fd, view[done:done + CHUNK])


def _read_into(fd, buffer):
    """Fill ``buffer`` from ``fd`` in chunks (each read releases the GIL); EOFError at the end."""
    view, done = memoryview(buffer), 0
    while done < len(view):
        got = os.readv(fd, [view[done:done + CHUNK]])
        if got == 0:
            raise EOFError('the worker closed the pipe')
        done += got


def _padded(size):
    """Return ``size`` rounded up to a multiple of 64 (each array aligned in the blob)."""
    return -(-size // 64) * 64


def serve(conn_in, conn_out):
    """
    Serve requests ``(function, args)`` until the caller closes a pipe (the worker's loop).

    The caller may close its ends at any moment (a failed configure, a cleanup, a node's
    exit): the worker then returns quietly, whether it was waiting for a request or
    answering one (no BrokenPipeError traceback on the node's stderr).
    """
    try:
        _serve(conn_in, conn_out)
    except (OSError, EOFError):         # BrokenPipeError, ConnectionResetError among them
        return


def _serve(conn_in, conn_out):
    conn_out.send(('ready', os.getpid()))
    while True:
        try:
            request = conn_in.recv_bytes()
        except (EOFError, OSError):
            return
        start = time.perf_counter()
        try:
            fn, args = pickle.loads(request)
            result = fn(*args)
            buffers = []
            data = pickle.dumps(result, protocol=5, buffer_callback=buffers.append)
            raws = [b.raw() for b in buffers]
        except Exception as exc:  # noqa: B902 - every failure is the request's answer
            conn_out.send(('error', error_line(exc)))
            continue
        sizes = [r.nbytes for r in raws]
        blob = bytearray(sum(_padded(n) for n in sizes))
        offset = 0
        for raw, size in zip(raws, sizes):
            blob[offset:offset + size] = raw
            offset += _padded(size)
        conn_out.send(('ok', time.perf_counter() - start, sizes))
        conn_out.send_bytes(data)
        _write_all(conn_out.fileno(), blob)


def _main(argv):
    """
    Run the worker process: the requests of the pipe ``FD_IN``, the answers to ``FD_OUT``.

    ``python -m discus_ros.core.realtime.resynthesis_worker FD_IN FD_OUT NICE``.
    """
    from multiprocessing.connection import Connection
    conn_in = Connection(int(argv[1]), writable=False)
    conn_out = Connection(int(argv[2]), readable=False)
    if int(argv[3]):
        try:
            os.nice(int(argv[3]))
        except OSError:
            pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the node's Ctrl-C is the parent's
    # (this file runs as __main__)
    import discus_ros.core.realtime.resynthesis_worker as worker
    # The core loaded (numpy's and scipy's BLAS) before the BLAS threads are limited.
    from ..modes import solve as modes  # noqa: F401
    from ..response import model as response  # noqa: F401
    try:
        from threadpoolctl import threadpool_limits
        threadpool_limits(limits=1, user_api='blas')    # every BLAS loaded by now
    except ImportError:
        pass
    worker.serve(conn_in, conn_out)
    # The input closed: the node is done with this worker. Nothing is left to write or
    # flush, so skip the interpreter's teardown (the collector and numpy's and scipy's
    # modules: half a second of CPU at nice 5 on a busy machine, which the node's stop
    # waited for).
    os._exit(0)


def _stop(proc, conns):
    """
    Close the pipes and end ``proc`` at once (SIGKILL).

    Called with no request in flight: the worker holds nothing the caller has not
    received. It is killed rather than left to see its input close, because a worker
    still starting (importing the core, at its lower priority, on a busy machine) or
    tearing its interpreter down took seconds of the node's stop.
    """
    killed = proc is not None and proc.poll() is None
    if killed:
        proc.kill()         # before the pipes close: a worker seeing them close would exit
    for conn in conns:
        try:
            conn.close()
        except OSError:
            pass
    if killed:
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            pass        # (reaped by the Popen object later)


class ModelWorker:
    """
    A persistent worker process building response models (see the module docstring).

    Parameters
    ----------
    local : bool
        Run the calls in the calling thread instead (no process); may be changed.
    timeout_s : float, optional
        A request not answered within this many seconds stops the worker (None: no limit;
        a new worker's start, up to :data:`START_TIMEOUT_S`, does not count).
    nice : int
        Niceness added to the worker process.
    start : bool
        Start the process now (else at the first request).

    Attributes
    ----------
    requests, failures, restarts : int
        Requests served (remotely), failed, and workers started after one died.
    last_seconds : float
        Seconds the last request took in the worker (without the transfer).

    """

    def __init__(self, local=False, timeout_s=None, nice=DEFAULT_NICE, start=False):
        self.local = bool(local)
        self.timeout_s = timeout_s
        self.nice = int(nice)
        self._lock = threading.Lock()
        self._proc = None
        self._conns = ()
        self._stations = OrderedDict()      # token -> station, as the worker keeps them
        self._next_token = 0
        self._ready = False
        self._closed = False
        self._starts = 0
        self._finalizer = None
        self.requests = self.failures = self.restarts = 0
        self.last_seconds = 0.0
        if start and not self.local:
            self.start()

    @property
    def pid(self):
        """Return the worker process id (None: not running)."""
        proc = self._proc
        return None if proc is None or proc.poll() is not None else proc.pid

    def start(self):
        """Start the worker process if it is not running."""
        with self._lock:
            self._ensure()

    def _ensure(self):
        if self._closed:
            raise DiscusError('re-synthesis worker closed')
        if self._proc is not None and self._proc.poll() is None:
            return
        if self._proc is not None:
            self._discard()
        from multiprocessing.connection import Connection
        to_child, child_in = os.pipe()[::-1]
        child_out, from_child = os.pipe()[::-1]
        # to_child: our write end; child_in: its read end; child_out: its write end.
        # The whole environment (the ROS wheels' bootstrap variables included), and this
        # process's discus_ros first on the path: the worker runs the same code.
        env = dict(os.environ)
        import discus_ros
        root = os.path.dirname(os.path.dirname(os.path.abspath(discus_ros.__file__)))
        env['PYTHONPATH'] = os.pathsep.join([root] + [p for p in env.get(
            'PYTHONPATH', '').split(os.pathsep) if p])
        # One BLAS thread, as in the node: BLAS threads spinning on the 2 cores took them from
        # the integration (and a build of Skylab from 13 ms to 130 ms).
        env.update(OPENBLAS_NUM_THREADS='1', OMP_NUM_THREADS='1', MKL_NUM_THREADS='1')
        proc = subprocess.Popen(
            [sys.executable, '-m', 'discus_ros.core.realtime.resynthesis_worker', str(child_in),
             str(child_out), str(self.nice)], pass_fds=(child_in, child_out),
            stdin=subprocess.DEVNULL, env=env, close_fds=True)
        os.close(child_in)
        os.close(child_out)
        _grow_pipe(from_child)
        self._proc = proc
        self._conns = (Connection(to_child, readable=False), Connection(from_child,
                                                                        writable=False))
        self._stations.clear()
        self._ready = False
        self._starts += 1
        if self._starts > 1:
            self.restarts += 1
        self._finalizer = weakref.finalize(self, _stop, proc, self._conns)

    def _discard(self):
        """Forget the worker (dead or to be stopped): kill it, close the pipes."""
        proc, self._proc = self._proc, None
        if proc is not None and proc.poll() is None:
            proc.kill()
        if self._finalizer is not None:
            self._finalizer()
            self._finalizer = None
        self._conns = ()
        self._stations.clear()

    def close(self):
        """
        Stop the worker process for good (later requests fail with a one-line error).

        An idle worker is killed at once (it holds nothing the caller has not received);
        one serving a request from another thread is killed too, and that request fails
        at once.
        """
        self._closed = True
        if not self._lock.acquire(timeout=0.1):
            proc = self._proc
            if proc is not None and proc.poll() is None:
                proc.kill()         # the thread in the request sees the pipe close
            return
        try:
            if self._finalizer is not None:
                self._finalizer()
                self._finalizer = None
            self._proc, self._conns = None, ()
            self._stations.clear()
        finally:
            self._lock.release()

    def _died(self, what):
        proc = self._proc
        code = None if proc is None else proc.poll()
        if code is None and proc is not None:
            try:
                code = proc.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                code = None
        self._discard()
        how = ('still running' if code is None else f'killed by signal {-code}' if code < 0
               else f'exit status {code}')
        return DiscusError(f're-synthesis worker died ({how}) {what}; a new worker serves the '
                           'next request')

    def call(self, fn, *args):
        """
        Return ``fn(*args)`` run in the worker (``fn`` and the arguments picklable).

        Raises
        ------
        DiscusError
            One line: the exception ``fn`` raised, the worker's death, or the timeout.

        """
        if self.local:
            return fn(*args)
        with self._lock:
            try:
                return self._call(fn, args)
            except DiscusError:
                self.failures += 1
                raise

    def _call(self, fn, args):
        self._ensure()
        send, recv = self._conns
        if not self._ready:
            # The start (imports) is not the request's time: wait for the worker first.
            try:
                if not recv.poll(START_TIMEOUT_S):
                    self._discard()
                    raise DiscusError(f're-synthesis worker did not start within '
                                      f'{START_TIMEOUT_S:g} s')
                recv.recv()
            except (OSError, EOFError):
                raise self._died('at its start') from None
            self._ready = True
        try:
            send.send((fn, args))
        except (OSError, EOFError):
            raise self._died('before the request') from None
        except Exception as exc:  # noqa: B902 - an argument that does not pickle
            raise DiscusError(f're-synthesis request not sent: {error_line(exc)}') from None
        try:
            if self.timeout_s is not None and not recv.poll(self.timeout_s):
                self._discard()
                raise DiscusError(f're-synthesis worker: no answer within {self.timeout_s:g} s '
                                  '(stopped; a new worker serves the next request)')
            status = recv.recv()
            if status[0] == 'error':
                raise DiscusError(status[1])
            _, seconds, sizes = status
            data = recv.recv_bytes()
            # np.empty: no zero-filling under the GIL (the pages fault in during the reads).
            blob = np.empty(sum(_padded(n) for n in sizes), dtype=np.uint8)
            _read_into(recv.fileno(), blob)
        except (OSError, EOFError):
            raise self._died('during the request') from None
        try:
            view, buffers, offset = memoryview(blob).cast('B'), [], 0
            for size in sizes:
                buffers.append(view[offset:offset + size])
                offset += _padded(size)
            result = pickle.loads(data, buffers=buffers)
        except Exception as exc:  # noqa: B902 - a result that does not unpickle here
            raise DiscusError(f're-synthesis result not read: {error_line(exc)}') from None
        self.requests += 1
        self.last_seconds = seconds
        return result

    def build(self, station, configuration, options):
        """
        Return the ResponseModel of ``configuration`` of ``station`` with ``options``.

        Built in the worker (the station sent once), or here when :attr:`local`.
        """
        if self.local:
            return build_model(station, configuration, options)
        with self._lock:
            try:
                self._ensure()
                token = next((t for t, s in self._stations.items() if s is station), None)
                if token is None:
                    token, self._next_token = self._next_token, self._next_token + 1
                    self._call(keep_station, (token, station))
                    self._stations[token] = station
                self._stations.move_to_end(token)
                while len(self._stations) > KEPT_STATIONS:
                    self._stations.popitem(last=False)
                return self._call(build_model, (token, configuration, dict(options)))
            except DiscusError:
                self.failures += 1
                raise


if __name__ == '__main__':
    sys.exit(_main(sys.argv))
