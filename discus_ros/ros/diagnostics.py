"""
The /diagnostics status of a node: levels, the summary of its problems, throttled warnings.

:func:`summarise` turns a list of (level, text) problems into the level and message of a
status; :class:`KeyedWarnings` logs a warning at most once a period per key, in bounded
memory (keys come from peers).
"""

from collections import OrderedDict
import math
import threading
import time


#: Order of the levels of :func:`summarise`.
LEVELS = ('OK', 'WARN', 'ERROR')


def summarise(problems, ok_message):
    """
    Return (level, message) of a /diagnostics status from ``problems`` [(level, text)].

    Levels are names (``'OK'``, ``'WARN'``, ``'ERROR'``); the level returned is the
    worst problem's as a ``DiagnosticStatus`` level, the message the problems'
    texts, worst first, or ``ok_message`` (OK) when there are none.
    """
    from discus_ros.ros import convert as ros_convert
    if not problems:
        return ros_convert.OK, ok_message
    ordered = sorted(problems, key=lambda p: LEVELS.index(p[0]), reverse=True)
    return getattr(ros_convert, ordered[0][0]), '; '.join(text for _, text in ordered)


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
