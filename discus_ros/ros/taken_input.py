"""
A subscription whose messages another thread takes itself: the wrench input at 1 kHz.

rclpy's executor wakes up for every message, rebuilds its wait set and runs the callback
on its own thread, which shares the interpreter lock with ``response_node``'s
integration thread. At 1 kHz output that way in costs about 1.5 ms per wrench against
0.4 ms for bare rclpy, each wake-up takes the interpreter from the integration thread,
and a 1 kHz command stream leaves it 100 ms behind, its history full (docs/performance.md,
"1 kHz output"). :class:`TakenInput` lets the integration
thread take the subscription's messages itself, at the start of each tick, with the
subscription's own ``take_message`` (what the executor calls): while it does, the
subscription is out of the executor's wait set, so no executor wake-up is spent on it.
The subscription, its topic, QoS, overrides and QoS event callbacks are unchanged;
while the thread takes it, its QoS events are polled (:meth:`TakenInput.poll_events`)
instead of waited for: in a wait set without the subscription they would wake the executor
for every message that waits.

Messages wait in the subscription's history between two takes: at most its depth of them
(``KEEP_LAST``) are kept, so a thread sees every wrench only while ``depth`` exceeds the
wrenches published between two of its takes (the response node takes at each output and
at least every 10 ms: depth 100 holds a 10 kHz stream). Each message is
given to the callback with its ``received_timestamp`` (the time the middleware
received it, system clock) rather than the time it was taken, so the input is the one
the executor would have seen, without the executor's delay.
"""

import weakref

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import InvalidHandle


class TakenInput(MutuallyExclusiveCallbackGroup):
    """
    The callback group of one subscription that a thread may take from instead of the executor.

    Create the subscription with ``callback_group=`` this group, then :meth:`attach` it.
    While :attr:`taken` is true the executor leaves the subscription and its QoS event
    handlers out of its wait set, the taking thread calls :meth:`take` and someone calls
    :meth:`poll_events` now and then; while false the group is a mutually exclusive one
    and the executor runs the subscription's callback and its events as usual.

    Parameters
    ----------
    wake : callable, optional
        Called when :attr:`taken` becomes false, to wake the executor so that it puts the
        subscription back in its wait set at once (a guard condition's ``trigger``).
    raw : bool, optional
        :meth:`take` gives the serialized message (bytes, as the middleware carries it)
        instead of a message object: no Python message is built per take.

    """

    def __init__(self, wake=None, raw=False):
        super().__init__()
        self._subscription = lambda: None   # a weak reference: no cycle through the group
        self._taken = False
        self._wake = wake
        self._raw = raw
        self.taken_count = 0

    def attach(self, subscription):
        """Set the subscription this group hands to the taking thread (held weakly)."""
        self._subscription = weakref.ref(subscription)

    @property
    def taken(self):
        """Whether a thread takes the subscription's messages (not the executor)."""
        return self._taken

    @taken.setter
    def taken(self, value):
        was, self._taken = self._taken, bool(value)
        if was and not self._taken and self._wake is not None:
            self._wake()

    def hand_back(self):
        """
        Give the subscription back to the executor without waking it (:attr:`taken` false).

        For a node about to stop (deactivate, destroy): the executor puts the subscription
        back at its next wake-up; a wake-up now could meet the guard condition destroyed.
        """
        self._taken = False

    def can_execute(self, entity):
        """Refuse the subscription and its events to the executor while a thread takes it."""
        return not self._taken and super().can_execute(entity)

    def beginning_execution(self, entity):
        """Refuse the subscription and its events to the executor while a thread takes it."""
        return not self._taken and super().beginning_execution(entity)

    def poll_events(self):
        """
        Deliver the subscription's QoS events (incompatible QoS, ...) while a thread takes it.

        Out of the wait set its event handlers are not run by the executor (in it,
        Fast DDS wakes the wait set for the data they do not take: the executor would
        spin while a message waits for the thread), so a caller polls them (the node,
        once a second): each event with a new count goes to its callback, as the
        executor would give it. rclpy's ``EventHandler.take_data`` takes an event only
        once the wait set found it ready; polling marks it so (Jazzy's attribute).
        """
        sub = self._subscription()
        if not self._taken or sub is None:
            return
        for handler in getattr(sub, 'event_handlers', ()):
            try:
                handler._ready_to_take_data = True
                data = handler.take_data()
            except Exception:  # noqa: B902 - destroyed, or not an event this rmw supports
                continue
            if data is not None and getattr(data, 'total_count_change', 1) > 0:
                handler.callback(data)

    def take(self, callback, limit, now_ns):
        """
        Take the waiting messages (at most ``limit``) and call ``callback(msg, info, arrival)``.

        ``msg`` is the message, or with ``raw`` its serialized bytes.

        ``arrival`` (ns) is the message's ``received_timestamp`` when the middleware gives
        one no later than ``now_ns``, else ``now_ns``. Return the number taken; 0 when
        the subscription is gone (destroyed under the thread's feet).
        """
        sub = self._subscription()
        count = 0
        try:
            while count < limit:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, self._raw)
                if taken is None:
                    break
                msg, info = taken
                count += 1
                received = info.get('received_timestamp') or 0
                callback(msg, info, received if 0 < received <= now_ns else now_ns)
        except (InvalidHandle, AttributeError):
            pass            # destroyed (cleanup) or not attached: nothing to take
        self.taken_count += count
        return count
