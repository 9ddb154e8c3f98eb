"""
The integration clock of ``response_node``: a thread sleeping to each output, or a ROS timer.

:class:`Ticker` calls the node's tick; :class:`FairLock` is the lock the integration
thread shares with the executor's callbacks, handed over in arrival order so that a
burst of late outputs (published a few at a time, the lock released in between) never
keeps a service or a parameter change waiting for the whole burst.
"""

from collections import deque
import os
import threading
import time


class FairLock:
    """
    A reentrant lock handed to its waiters in the order they came (``with lock:``).

    ``threading.RLock`` is not fair: a thread releasing it and taking it again at once
    (the integration thread between two outputs of a burst) gets it back before a
    waiting thread even wakes, and a burst of a second of late outputs kept the
    executor's callbacks (``reset``, a parameter change) out for all of it. Here a
    release while others wait hands the lock to the one waiting longest, and a thread
    asking again queues behind it. Taking it uncontended costs about a microsecond.
    """

    def __init__(self):
        self._mutex = threading.Lock()
        self._owner = None
        self._depth = 0
        self._waiters = deque()     # (thread ident, a lock held until the hand-over)

    def acquire(self):
        """Take the lock (reentrant), after the threads already waiting for it."""
        me = threading.get_ident()
        with self._mutex:
            if self._owner == me:
                self._depth += 1
                return True
            if self._owner is None and not self._waiters:
                self._owner, self._depth = me, 1
                return True
            gate = threading.Lock()
            gate.acquire()
            self._waiters.append((me, gate))
        gate.acquire()              # released by the thread handing the lock over
        return True

    def release(self):
        """Release once; the last release hands the lock to the longest waiting thread."""
        with self._mutex:
            if self._owner != threading.get_ident():
                raise RuntimeError('cannot release a FairLock this thread does not hold')
            self._depth -= 1
            if self._depth:
                return
            if self._waiters:
                self._owner, gate = self._waiters.popleft()
                self._depth = 1
                gate.release()
            else:
                self._owner = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


class Ticker:
    """
    Calls ``tick(now_ns)`` on a node's clock: a ROS timer on sim time, else a thread.

    With ``use_sim_time`` an rclpy timer of the node clock at ``rate_hz`` ticks as
    /clock advances. On the wall clock a dedicated thread sleeps to the node-clock
    time ``next_wake_ns()`` (ns; None: not known yet, poll), calls ``tick(now_ns)``,
    then ``after_tick(deadline_ns)`` with the steady-clock time
    (``time.monotonic_ns`` scale) of the following wake-up, for work that fits in the
    slack; there is no wake-up per integration period, and a plain thread keeps the
    times far better than an rclpy timer (executor overhead and jitter per wake-up).
    Its sleeps are bounded (:attr:`max_sleep_ns`, 10 ms) so that stopping and re-timing
    are seen; ``idle(now_ns)``, when given, is called at each wake-up that ends such a
    bounded sleep before the next tick is due (the response node takes the wrenches
    waiting then, so that no more than 10 ms of them wait in the subscription's history).

    ``priority`` (1-99; 0: the normal scheduler) runs the thread under Linux's
    real-time ``SCHED_FIFO`` policy at that priority, which keeps its wake-ups on
    time when the cores are busy (docs/performance.md); it needs the right to
    (root, ``CAP_SYS_NICE`` or an ``rtprio`` limit): without it the thread runs
    normally and :attr:`priority_error` says why.

    Attributes
    ----------
    priority_error : str
        Why the real-time priority asked for could not be set ('' when it was, or none asked).

    """

    #: Longest sleep of the thread (ns).
    max_sleep_ns = 10000000
    #: The last stretch before a tick (ns) waited for by spinning instead of sleeping (0: none).
    spin_ns = 0

    def __init__(self, node, tick, next_wake_ns, after_tick=None, idle=None):
        self._node = node
        self._tick = tick
        self._next = next_wake_ns
        self._after = after_tick
        self._idle = idle
        self._timer = None
        self._thread = None
        self._stop = threading.Event()
        self.priority = 0
        self.priority_error = ''

    @property
    def thread_running(self):
        """Return whether the wall-clock thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def start(self, rate_hz, sim_time):
        """(Re)start: a timer at ``rate_hz`` on sim time, else the thread (kept if running)."""
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
        if sim_time:
            self.stop()
            self._timer = self._node.create_timer(
                1.0 / rate_hz, lambda: self._tick(self._node.get_clock().now().nanoseconds))
        elif self._thread is None:
            self._stop = threading.Event()
            self._thread = threading.Thread(target=self._run, args=(self._stop,),
                                            name='integration', daemon=True)
            self._thread.start()

    def stop(self, timeout=5.0):
        """Stop the timer or the thread (if any; waiting for it at most ``timeout`` s)."""
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=timeout)
            self._thread = None

    def _set_priority(self):
        """Apply :attr:`priority` to the calling thread (the integration thread)."""
        self.priority_error = ''
        try:
            if self.priority > 0:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            else:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except (OSError, AttributeError) as exc:
            if self.priority > 0:
                self.priority_error = (f'SCHED_FIFO priority {self.priority} refused '
                                       f'({getattr(exc, "strerror", None) or exc}): the '
                                       'integration thread runs at normal priority')
                self._node.get_logger().warning(self.priority_error)

    def _run(self, stop):
        self._set_priority()
        clock = self._node.get_clock()
        # Without /clock the node clock is the system clock (rcl reads CLOCK_REALTIME), which
        # time.time_ns() reads without building an rclpy Time: a few microseconds less per
        # output, and one query of the next wake-up per output instead of two.
        now_ns = time.time_ns
        while not stop.is_set():
            if clock.ros_time_is_active:
                time.sleep(0.001)     # use_sim_time is being set: this thread is about to stop
                continue
            wake = self._next()
            now = now_ns()
            if wake is not None and now < wake:
                spin = self.spin_ns
                if wake - now > spin:
                    time.sleep(min(wake - now - spin, self.max_sleep_ns) * 1e-9)
                    now = now_ns()
                if spin and wake - spin <= now < wake:
                    while now < wake:       # the last stretch on the CPU: no wake-up latency
                        now = now_ns()
                if stop.is_set() or clock.ros_time_is_active:
                    continue    # a stop or a clock switch meanwhile
                if now < wake:
                    if self._idle is not None:
                        self._idle(now)
                    continue    # a bounded sleep
            if not self._node.context.ok():
                break
            self._tick(now)
            if self._after is not None:
                wake = self._next()
                if wake is not None:
                    self._after(time.monotonic_ns() + wake - now_ns())
