"""
The replay of recorded wrenches: what ``discus replay`` publishes and when.

:func:`replay_plan` turns the wrench messages of a bag (read by
:func:`~discus_ros.recording.read_wrenches`) into offsets from the replay's start, with the
held wrenches published again so that a receiver's timeout does not drop them. Pure Python
and NumPy: no ROS, no rosbags.
"""

import numpy as np


def replay_plan(messages, start_ns, end_ns, rate=1.0, hold_ns=0):
    """
    Return what a replay publishes: (offset ns from the replay's start, frame, value (6,)).

    Each recorded message comes at ``(log time - start_ns) / rate``; with ``hold_ns`` > 0
    the latest non-zero wrench of each frame is published again every ``hold_ns`` after
    it until the next message at that frame or the bag's end (``end_ns``), so that a
    receiver that forgets a wrench after a timeout (the response node's
    ``wrench_timeout_s``) keeps it acting as long as it did in the recording.

    The plan is generated as it is consumed (a merge of the recorded messages with one
    stream of repetitions per frame): its memory does not grow with the bag's span or the
    number of repetitions, only the frames' index of the recorded messages is kept.

    Parameters
    ----------
    messages : sequence of (int, str, array_like)
        ``(log time ns, frame, value)`` in time order
        (:func:`~discus_ros.recording.read_wrenches`).
    start_ns, end_ns : int
        The bag's first and last log times.
    rate : float
        Speed factor (> 0): 2 replays twice as fast.
    hold_ns : int
        Republication period of a held wrench, in replay time (0: none).

    Returns
    -------
    iterable of (int, str, ndarray)
        In offset order (the recorded message first at equal offsets); each iteration
        generates the plan again.

    """
    return _Plan(messages, start_ns, end_ns, rate, hold_ns)


class _Plan:
    """A replay plan, generated on each iteration (see :func:`replay_plan`)."""

    def __init__(self, *args):
        self.args = args

    def __iter__(self):
        """Generate the plan."""
        return _generate_plan(*self.args)


def _generate_plan(messages, start_ns, end_ns, rate, hold_ns):
    """Yield the plan of :func:`replay_plan`."""
    import heapq

    def offset(t_ns):
        return int(round((t_ns - start_ns) / rate))

    end = offset(end_ns)
    values = [np.asarray(value, dtype=float) for _, _, value in messages]
    by_frame = {}
    for k, (_, frame, _) in enumerate(messages):
        by_frame.setdefault(frame, []).append(k)

    def recorded():
        for k, (t_ns, frame, _) in enumerate(messages):
            yield offset(t_ns), 0, k, frame

    def repeats(frame, seq):
        for j, k in enumerate(seq):
            if not values[k].any():
                continue
            until = offset(messages[seq[j + 1]][0]) if j + 1 < len(seq) else end + 1
            repeat = offset(messages[k][0]) + hold_ns
            while repeat < until and repeat <= end:
                yield repeat, 1, k, frame
                repeat += hold_ns

    streams = [recorded()]
    if hold_ns > 0:
        streams += [repeats(frame, seq) for frame, seq in by_frame.items()]
    for at, _, k, frame in heapq.merge(*streams):
        yield at, frame, values[k]
