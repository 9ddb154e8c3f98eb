"""
Running a campaign: in one loop in this process, or on Dask (a local cluster or a scheduler).

The runs still missing from the table (all of them, or those a resumed campaign lacks) are
grouped into tasks: runs of one case, at most ``batch`` of them (a case is one task when it
has that few runs; a large case is split so that it spreads over the workers). The
campaign (the model, the cases' scenarios, everything a run needs) is sent to the workers
once (``client.scatter(campaign, broadcast=True)``), and every task gets that future, not a
copy. Results come back as they finish (``distributed.as_completed``) and are appended to
``runs.csv`` at once (:class:`~discus_ros.campaign.table.RunTable`): an interruption loses only
the tasks running at that moment.

A worker process is set up for numerical runs on its first task (:func:`prepare_worker`): a
Dask nanny starts its workers with glibc's ``MALLOC_TRIM_THRESHOLD_`` at 64 KiB (to give freed
memory back to the system at once), which also fixes glibc's mmap threshold at 128 KiB: every
larger temporary array of a run is mapped, faulted in page by page and unmapped (about 76,000
page faults per Skylab docking run against 3,000 in a plain process, and twice its time). The
worker raises the trim threshold to :data:`WORKER_TRIM_THRESHOLD` and the mmap threshold to
:data:`WORKER_MMAP_THRESHOLD`, glibc's own largest. A local cluster's workers are started so
(:data:`LOCAL_CLUSTER_CONFIG`, which also leaves out Dask's statistical profiler and work
stealing and slows its housekeeping timers: CPU the runs use instead on a small machine). The
last runs go in tasks of one run each (:func:`split_tail`), so that the workers end together.

Dask re-runs the tasks of a worker that dies on another worker (up to
``distributed.scheduler.allowed-failures`` times); a task that still fails that way
(``KilledWorker``, or its data lost with every worker that held it) is submitted again here,
the campaign scattered again first, up to :data:`MAX_RESUBMITS` times. An error of a run (a
:class:`~discus_ros.core.errors.DiscusError`: an invalid dispersed model, a solver failure)
stops the campaign with its one-line message naming the run.

``distributed`` is imported only here and only for a Dask run (an optional extra:
``pip install 'dask[distributed]'`` or the ``campaign`` extra). On Linux a local cluster's
worker processes are forked from this one (:func:`worker_start_method`: they start at once,
with everything imported); elsewhere, or with another start method configured, they are
spawned and import the main module again: start the campaign from a module with an
``if __name__ == '__main__':`` guard (the ``discus`` command is one).
"""

from dataclasses import dataclass
import logging
import math
import os
import platform
import sys
import time

from .runner import run_batch
from .table import RunTable
from ..core.errors import DiscusError, InputError

#: Runs per task by default at most (about a few seconds of work for a Skylab docking).
DEFAULT_BATCH = 8
#: Times a task lost with its worker is submitted again by the campaign.
MAX_RESUBMITS = 3
#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT = '10s'
#: glibc's trim threshold in a worker process (bytes): at most this much freed memory at the
#: top of the heap is kept for the next run instead of being given back to the system.
WORKER_TRIM_THRESHOLD = 1 << 30
#: glibc's mmap threshold in a worker process (bytes; glibc's largest, on 64 bits): smaller
#: blocks come from the heap and are reused run after run.
WORKER_MMAP_THRESHOLD = 1 << 25
#: glibc's ``mallopt`` parameter numbers (malloc.h ``M_TRIM_THRESHOLD``, ``M_MMAP_THRESHOLD``).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: Dask settings of the local cluster (variables already set in the environment win).
LOCAL_CLUSTER_CONFIG = {
    'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_': str(WORKER_TRIM_THRESHOLD),
    'distributed.nanny.pre-spawn-environ.MALLOC_MMAP_THRESHOLD_': str(WORKER_MMAP_THRESHOLD),
    'distributed.worker.profile.enabled': False,
    'distributed.scheduler.work-stealing': False,
    'distributed.admin.tick.interval': '1s',
    'distributed.worker.memory.monitor-interval': '1s',
}


@dataclass
class Outcome:
    """
    What :func:`run_campaign` did.

    Attributes
    ----------
    ran : int
        Runs computed now.
    done, total : int
        Runs in the table and runs of the campaign.
    complete : bool
        Every run is in the table (it is sorted by run).
    seconds : float
        Wall time of the runs: from the start of the local cluster or the connection to the
        scheduler (``startup``) to the last result.
    workers : int
        Workers used (0: in this process).
    resubmitted : int
        Tasks submitted again after their worker was lost.
    startup : float
        Of ``seconds``, the start of the local cluster (or the connection): until its
        workers are up (they import the package on their first task, counted in the runs).

    """

    ran: int
    done: int
    total: int
    complete: bool
    seconds: float
    workers: int
    resubmitted: int = 0
    startup: float = 0.0


class Progress:
    """
    A progress line on a stream: runs done, rate and time left.

    On a terminal the line is redrawn in place; elsewhere (a log) a line is printed at most
    every ``interval`` seconds and at the end.
    """

    def __init__(self, total, already=0, stream=None, enabled=True, interval=10.0):
        self.total = total
        self.done = already
        self.already = already
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, 'isatty') and self.stream.isatty()
        self.interval = interval
        self.start = time.monotonic()
        self._last = -math.inf

    def line(self):
        """Return the progress text."""
        ran = self.done - self.already
        elapsed = time.monotonic() - self.start
        rate = ran / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        bar = '#' * filled + '.' * (width - filled)
        return (f'{self.done:>{len(str(self.total))}}/{self.total} runs [{bar}] '
                f'{rate:.3g} runs/s, {_duration(left)} left')

    def update(self, count):
        """Count ``count`` more runs done."""
        self.done += count
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            self.stream.write('\r' + self.line())
            self.stream.flush()
        elif now - self._last >= self.interval or self.done >= self.total:
            self.stream.write(self.line() + '\n')
            self.stream.flush()
            self._last = now

    def close(self):
        """End the line (elsewhere than a terminal: print the last state if not yet shown)."""
        if self.tty:
            self.stream.write('\n')
        elif self.enabled and self.done < self.total and self.done > self.already:
            self.stream.write(self.line() + '\n')
        self.stream.flush()


def _duration(seconds):
    if not math.isfinite(seconds):
        return '?'
    seconds = int(round(seconds))
    if seconds < 60:
        return f'{seconds} s'
    if seconds < 3600:
        return f'{seconds // 60} min {seconds % 60:02d} s'
    return f'{seconds // 3600} h {seconds % 3600 // 60:02d} min'


def plan_tasks(campaign, runs, batch):
    """Return the tasks: lists of at most ``batch`` runs of one case, in run order."""
    tasks, current = [], []
    for run in sorted(runs):
        if current and (len(current) >= batch or
                        campaign.case_of(run) != campaign.case_of(current[0])):
            tasks.append(current)
            current = []
        current.append(run)
    if current:
        tasks.append(current)
    return tasks


def split_tail(tasks, count):
    """
    Return ``tasks`` with their last ``count`` runs as tasks of one run each (in run order).

    The workers then end within about one run of each other instead of one task.
    """
    head, tail = list(tasks), []
    while head and count > 0:
        task = head.pop()
        keep = max(0, len(task) - count)
        if keep:
            head.append(task[:keep])
        tail[:0] = [[run] for run in task[keep:]]
        count -= len(task) - keep
    return head + tail


def default_batch(campaign, count, workers):
    """Return the runs per task: the file's ``batch``, else at least 4 tasks per worker."""
    if campaign.batch:
        return campaign.batch
    return max(1, min(DEFAULT_BATCH, math.ceil(count / (4 * max(1, workers)))))


def run_campaign(campaign, directory, workers=None, scheduler=None, serial=False,
                 resume=False, limit=None, batch=None, progress=True, stream=None,
                 log=None, client=None):
    """
    Run a campaign's missing runs, streaming them to ``directory``; return an :class:`Outcome`.

    Parameters
    ----------
    campaign : Campaign
        The checked campaign.
    directory : str
        Output directory (``runs.csv``, ``campaign.json``).
    workers : int, optional
        Worker processes of the local cluster (default: the CPUs of this machine).
    scheduler : str, optional
        Address of a running Dask scheduler (instead of a local cluster).
    serial : bool
        Run in this process, one run after the other, without Dask (the same table).
    resume : bool
        Continue the table in ``directory`` (else an existing table is refused).
    limit : int, optional
        Run at most this many of the missing runs (the rest later with ``resume``).
    batch : int, optional
        Runs per task (default :func:`default_batch`).
    progress : bool
        Show the progress line.
    stream : file, optional
        Where the progress line goes (default: stderr).
    log : callable, optional
        Called with one-line notes (a worker lost, a task submitted again).
    client : distributed.Client, optional
        Run on this client's cluster (left open), instead of ``workers`` or ``scheduler``.

    """
    log = log or (lambda text: None)
    client = None if serial else _Cluster(workers, scheduler, client)
    try:
        table = RunTable(directory, campaign, resume, log)
        try:
            todo = [r for r in range(campaign.total_runs) if r not in table.done]
            if limit is not None:
                todo = todo[:limit]
            bar = Progress(campaign.total_runs, len(table.done), stream, progress)
            start = time.monotonic()
            used = resubmitted = 0
            startup = 0.0
            if todo and serial:
                for run in todo:
                    table.write(run_batch(campaign, [run]))
                    bar.update(1)
            elif todo:
                # A local cluster starts here (timed); a scheduler was connected to before.
                connected = client.connect()
                startup = client.startup
                used, resubmitted = _on_dask(connected, campaign, todo, table, bar, batch,
                                             log)
            seconds = time.monotonic() - start + (startup if scheduler else 0.0)
            bar.close()
        finally:
            complete = table.close()
    finally:
        if client is not None:
            client.close()
    return Outcome(len(todo), len(table.done), campaign.total_runs, complete, seconds, used,
                   resubmitted, startup)


def _distributed():
    try:
        import distributed
    except ImportError:
        raise InputError('a Dask campaign needs dask.distributed: pip install '
                         "'dask[distributed]' (the campaign extra), or run it with "
                         '--serial') from None
    return distributed


class _Cluster:
    """A Dask client: of a local cluster started here, or of a running scheduler."""

    def __init__(self, workers, scheduler, client=None):
        self.distributed = _distributed()
        self.workers = workers
        self.scheduler = scheduler
        self.cluster = None
        self.startup = 0.0
        self.own = client is None
        self.client = client
        if scheduler:
            # Connect first: a wrong address is reported before anything is written.
            self.connect()

    def connect(self):
        """Return the client (started on first use)."""
        if self.client is not None:
            return self.client
        distributed = self.distributed
        start = time.monotonic()
        if self.scheduler:
            try:
                self.client = distributed.Client(self.scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, ValueError, TypeError) as exc:
                raise InputError(f'--scheduler {self.scheduler}: cannot connect: '
                                 f'{str(exc).splitlines()[0] if str(exc) else exc!r}') \
                    from None
        else:
            import dask
            workers = self.workers or os.cpu_count() or 1
            # The nannies read the settings when they are made (and keep them for a restart).
            # Its HTTP server on a free port (not 8787: no warning when another cluster
            # holds it), Dask's warnings left out (the campaign says what it does).
            with dask.config.set({**LOCAL_CLUSTER_CONFIG, **worker_start_method(dask.config)}):
                self.cluster = distributed.LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True,
                    dashboard_address=':0', silence_logs=logging.ERROR)
            self.client = distributed.Client(self.cluster)
        self.startup = time.monotonic() - start
        return self.client

    def close(self):
        """Close the client and the local cluster (not a client given)."""
        if self.client is not None and self.own:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _on_dask(client, campaign, todo, table, bar, batch, log):
    """Run the runs ``todo`` on Dask; return (workers, tasks submitted again)."""
    distributed = _distributed()
    threads = sum(client.nthreads().values()) or 1
    size = batch or default_batch(campaign, len(todo), threads)
    tasks = split_tail(plan_tasks(campaign, todo, size), threads * size)
    shared = client.scatter(campaign, broadcast=True)
    pending = {}

    def submit(task):
        future = client.submit(_task, shared, task, pure=False)
        pending[future] = task
        return future

    queue = distributed.as_completed([submit(task) for task in tasks])
    tries = {}
    resubmitted = 0
    for future in queue:
        task = pending.pop(future)
        try:
            rows = future.result()
        except _lost(distributed) as exc:
            tries[task[0]] = tries.get(task[0], 0) + 1
            if tries[task[0]] > MAX_RESUBMITS:
                raise InputError(f'runs {task[0]}-{task[-1]}: lost with their worker '
                                 f'{tries[task[0]]} times ({type(exc).__name__})') from None
            log(f'runs {task[0]}-{task[-1]}: {type(exc).__name__} (a worker was lost); '
                'submitting them again')
            shared = client.scatter(campaign, broadcast=True)
            resubmitted += 1
            queue.add(submit(task))
            continue
        if isinstance(rows, DiscusError):
            raise rows
        bar.update(table.write(rows))
    return threads, resubmitted


def worker_start_method(config, environ=os.environ):
    """
    Return the Dask setting of how a local cluster's nannies start their worker processes.

    On Linux, ``fork`` when Dask's setting is its default ``spawn``: a worker is then a copy
    of this process, with Python, NumPy, SciPy, ``distributed`` and the package already
    imported, and starts in milliseconds instead of importing them all again (1-2 s of a
    2-core machine per campaign, the difference between a local cluster and a process pool
    of as many processes; docs/performance.md, issue 28). Kept as it is: a method other
    than ``spawn`` (``distributed.worker.multiprocessing-method`` in a Dask configuration
    file), any method the environment names (``DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD``,
    ``spawn`` included: a file's ``spawn`` cannot be told from Dask's default), and other
    systems (macOS: fork is not safe there).
    """
    key = 'distributed.worker.multiprocessing-method'
    if (sys.platform.startswith('linux') and config.get(key, 'spawn') == 'spawn'
            and 'DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD' not in environ):
        return {key: 'fork'}
    return {}


#: Whether :func:`prepare_worker` set this process's allocator thresholds.
_PREPARED = []


def prepare_worker():
    """
    Set up this worker process for the runs (done once; a no-op elsewhere than a worker).

    A process whose environment names glibc's trim threshold was started by a Dask nanny:
    spawned with Dask's ``MALLOC_TRIM_THRESHOLD_=65536``, or forked with the local cluster's
    settings (:data:`LOCAL_CLUSTER_CONFIG`), which the nanny sets after the fork, when glibc
    has long read its environment. Its trim and mmap thresholds are set with ``mallopt`` to
    :data:`WORKER_TRIM_THRESHOLD` (or the variable's value if larger) and
    :data:`WORKER_MMAP_THRESHOLD`, the variables updated to say so. Return True if they were
    set by this call.
    """
    value = os.environ.get('MALLOC_TRIM_THRESHOLD_')
    if _PREPARED or value is None or platform.libc_ver()[0] != 'glibc':
        return False
    try:
        trim = max(int(value), WORKER_TRIM_THRESHOLD)
    except ValueError:
        trim = WORKER_TRIM_THRESHOLD
    import ctypes
    mallopt = ctypes.CDLL(None).mallopt
    if not (mallopt(_M_MMAP_THRESHOLD, WORKER_MMAP_THRESHOLD)
            and mallopt(_M_TRIM_THRESHOLD, trim)):
        return False
    os.environ['MALLOC_MMAP_THRESHOLD_'] = str(WORKER_MMAP_THRESHOLD)
    os.environ['MALLOC_TRIM_THRESHOLD_'] = str(trim)
    _PREPARED.append(True)
    return True


def _task(campaign, runs):
    """Run a task on a worker; return its rows, or the DiscusError of a run (not raised there)."""
    prepare_worker()
    # A run's error is the campaign's one-line message, not a failure of the worker's task
    # (which Dask would log with its traceback on every worker).
    try:
        return run_batch(campaign, runs)
    except DiscusError as exc:
        return exc


def _lost(distributed):
    """Return the exceptions of a task lost with its worker (or its data)."""
    from concurrent.futures import CancelledError
    kinds = [CancelledError, distributed.KilledWorker]
    for name in ('FutureCancelledError', 'CommClosedError'):
        kind = getattr(distributed, name, None) or getattr(distributed.client, name, None)
        if isinstance(kind, type):
            kinds.append(kind)
    try:
        from distributed.comm.core import CommClosedError
        kinds.append(CommClosedError)
    except ImportError:
        pass
    return tuple(kinds)
