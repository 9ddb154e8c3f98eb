r"""
Admission of wrench messages and the count of those lost on the way.

Admission (:class:`WrenchAdmission`). One message is checked in this order:
its frame (one of the model's), its values (six finite numbers within the
model's force and torque bounds, :meth:`ResponseModel.wrench`), its stamp (a
valid time: ``sec >= 0`` and ``nanosec < 1e9``), then its time: a wrench
stamped more than ``max_lead_ns`` ahead of the clock, or older than
``timeout_ns``, is refused; a zero stamp means "now" (the arrival time). A
refusal is a :class:`Drop`, counted by reason; its message quotes at most
:data:`~discus_ros.core.errors.QUOTE_CHARS` characters of what the peer sent
(:func:`~discus_ros.core.errors.clipped`).

Lost messages (:class:`SequenceGaps`). The middleware gives each message the
sequence number its publisher wrote it with but not the publisher; gaps in
the runs of increasing numbers estimate the messages lost on the way (a flood
beyond what the subscriber takes, a full history).
"""

from collections import OrderedDict
from dataclasses import dataclass
import math

from .time_grid import positive_int
from ..errors import clipped, InputError

#: Reasons :class:`WrenchAdmission` counts a wrench dropped for.
DROP_REASONS = ('unknown_frame', 'non_finite', 'out_of_bounds', 'invalid_stamp', 'future_stamp',
                'stale')


@dataclass(frozen=True)
class Drop:
    """
    A wrench refused by :meth:`WrenchAdmission.admit`.

    Attributes
    ----------
    reason : str
        One of :data:`DROP_REASONS`.
    frame : str
        The frame id, :func:`clipped`.
    message : str
        Why, in one line (the frame quoted clipped).
    count : int
        Wrenches dropped for this reason so far, this one included.

    """

    reason: str
    frame: str
    message: str
    count: int


class WrenchAdmission:
    """
    Admission of wrenches (frame, values, stamp), and the counts of accepted and dropped ones.

    Parameters
    ----------
    timeout_ns : int
        A wrench whose stamp is older than this is stale (> 0).
    max_lead_ns : int
        A wrench stamped further than this ahead of the clock is refused (> 0).

    Attributes
    ----------
    accepted : int
        Wrenches counted by :meth:`accept`.
    dropped : dict
        Reason (:data:`DROP_REASONS`) -> wrenches counted by :meth:`drop`.

    """

    def __init__(self, timeout_ns, max_lead_ns):
        self.timeout_ns = positive_int('timeout_ns', timeout_ns)
        self.max_lead_ns = positive_int('max_lead_ns', max_lead_ns)
        self.accepted = 0
        self.dropped = dict.fromkeys(DROP_REASONS, 0)
        self._reported = 0

    def admit(self, model, frame, values, stamp, now_ns):
        """
        Check one wrench message; return ``(wrench, stamp_ns)`` or a :class:`Drop` (counted).

        Parameters
        ----------
        model : ResponseModel
            The model in service (frames and bounds).
        frame : str
            ``header.frame_id``.
        values : sequence of 6 float
            ``[Fx, Fy, Fz, Mx, My, Mz]``.
        stamp : (int, int)
            ``header.stamp`` as ``(sec, nanosec)``.
        now_ns : int
            Clock time of the arrival.

        Returns
        -------
        (AppliedWrench, int) or Drop
            The checked wrench and the stamp it counts from (module docstring),
            else the refusal. Accepted wrenches are counted by :meth:`accept`.

        """
        quoted = clipped(frame)
        if frame not in model.frame_names:
            return self._drop('unknown_frame', quoted, f'unknown frame {quoted!r} (frames: '
                              + ', '.join(model.frame_names) + ')')
        try:
            wrench = model.wrench(frame, values)
        except InputError as exc:       # not 6 finite numbers, or beyond the bounds
            finite = all(math.isfinite(v) for v in values)
            return self._drop('out_of_bounds' if finite else 'non_finite', quoted,
                              ' '.join(str(exc).split()))
        sec, nanosec = (int(v) for v in stamp)
        if sec < 0 or not 0 <= nanosec < 1000000000:
            return self._drop('invalid_stamp', quoted, f'frame {quoted!r}: stamp sec={sec}, '
                              f'nanosec={nanosec} is not a time (sec >= 0, nanosec < 1e9)')
        reason, stamp_ns = self.check_stamp(sec * 1000000000 + nanosec, now_ns)
        if reason:
            lead = (stamp_ns - int(now_ns)) * 1e-9
            return self._drop(reason, quoted, f'frame {quoted!r}: stamp ' + (
                f'{lead:.3f} s ahead of the clock' if reason == 'future_stamp' else
                f'{-lead:.3f} s old, older than the wrench timeout'))
        return wrench, stamp_ns

    def _drop(self, reason, frame, message):
        return Drop(reason, frame, message, self.drop(reason))

    def check_stamp(self, stamp_ns, now_ns):
        """
        Return (reason, stamp): reason None or ``'future_stamp'`` / ``'stale'``.

        ``stamp`` is the stamp the wrench counts from: ``stamp_ns``, or ``now_ns``
        when the stamp is zero (the arrival time). Nothing is counted here.
        """
        stamp, now = int(stamp_ns), int(now_ns)
        if stamp == 0:
            stamp = now
        if stamp - now > self.max_lead_ns:
            return 'future_stamp', stamp
        if now - stamp > self.timeout_ns:
            return 'stale', stamp
        return None, stamp

    def accept(self):
        """Count an accepted wrench."""
        self.accepted += 1

    def drop(self, reason):
        """Count a wrench dropped for ``reason``; return the count for that reason."""
        self.dropped[reason] += 1
        return self.dropped[reason]

    def take_new_drops(self):
        """Return the number of wrenches dropped since the previous call."""
        total = sum(self.dropped.values())
        fresh, self._reported = total - self._reported, total
        return fresh


class SequenceGaps:
    """
    Messages lost on the way, estimated from the publishers' sequence numbers.

    Each message carries the number its publisher wrote it with (1, 2, 3, ...
    per publisher; rmw's ``publication_sequence_number``) but not which
    publisher sent it. The numbers are sorted into at most ``runs`` runs: a
    number continues the run whose last number is the largest below it, and a
    jump in that run counts the numbers skipped as lost; a number that
    continues no run (a new or restarted publisher) starts one, replacing the
    run used least long ago. Exact for one publisher (of any number of
    frames); with several publishers a loss may be counted in another's run,
    so the total is an estimate. Memory: ``runs`` integers.

    Attributes
    ----------
    lost : int
        Messages counted as lost.

    """

    def __init__(self, runs=8):
        self._runs = OrderedDict()          # run id -> last number, least recently used first
        self._max_runs = positive_int('runs', runs)
        self._next_id = 0
        self.lost = 0
        self._reported = 0

    @property
    def runs(self):
        """Return the number of runs followed (at most ``runs``)."""
        return len(self._runs)

    def record(self, number):
        """Record a message's sequence number (None or < 1: unknown, ignored); return its gap."""
        if number is None or number < 1:
            return 0
        number = int(number)
        best = max(((last, run) for run, last in self._runs.items() if last < number),
                   default=None)
        if best is None:
            if len(self._runs) >= self._max_runs:
                self._runs.popitem(last=False)
            self._runs[self._next_id] = number
            self._next_id += 1
            return 0
        last, run = best
        self._runs[run] = number
        self._runs.move_to_end(run)
        gap = number - last - 1
        self.lost += gap
        return gap

    def take_new_losses(self):
        """Return the messages counted as lost since the previous call."""
        fresh, self._reported = self.lost - self._reported, self.lost
        return fresh
