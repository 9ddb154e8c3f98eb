"""
What a node can see of its surroundings that would silently spoil its work, for /diagnostics.

:class:`GraphWatch` takes a node, as :mod:`discus_ros.ros.marker_publishers` helpers do, and is
asked once a second (from the node's diagnostics timer) for the problems it sees,
each a (level, text) pair for :func:`discus_ros.ros.diagnostics.summarise`, and for
its counters:

* another node with this node's fully qualified name (two response nodes in one
  namespace apply the same parameter calls and interleave their outputs): WARN,
  and a log line when it appears and when it is gone (``same_name_nodes``);
* publishers of a watched subscription whose QoS is incompatible with it (a
  best-effort wrench publisher and the reliable subscription: rclpy logs one line
  on the publisher's side and nothing is delivered): counted from rclpy's
  incompatible-QoS event (``incompatible_qos_events``, with a log line), and
  WARN while the graph still shows such a publisher (``incompatible_publishers``);
* use_sim_time without /clock: WARN ``waiting for /clock`` while the clock is
  still 0 or no node publishes /clock.

The graph queries cost about a millisecond; memory is bounded (counters only).
"""

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import qos_check_compatible, QoSCompatibility


class GraphWatch:
    """
    The graph problems of one node (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
        The node watched (its name, its clock, its graph queries).

    """

    def __init__(self, node):
        self._node = node
        self._subscriptions = {}        # resolved topic -> subscription QoS
        self._events = 0
        self._events_reported = 0
        self._policy = ''
        self._duplicates = 0

    def subscription_events(self, topic, qos):
        """Return the ``event_callbacks`` of a subscription to ``topic`` with ``qos`` to watch."""
        self._subscriptions[self._node.resolve_topic_name(topic)] = qos
        return SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible)

    def _on_incompatible(self, info):
        self._events = info.total_count
        self._policy = getattr(info.last_policy_kind, 'name', str(info.last_policy_kind))
        self._policy = self._policy.replace('RMW_QOS_POLICY_', '')
        self._node.get_logger().warning(
            f'a publisher with incompatible QoS ({self._policy}) was seen on '
            f'{", ".join(self._subscriptions)}: its messages are not received '
            f'({self._events} so far)')

    def _incompatible_publishers(self):
        count = 0
        for topic, qos in self._subscriptions.items():
            for info in self._node.get_publishers_info_by_topic(topic):
                verdict, reason = qos_check_compatible(info.qos_profile, qos)
                if verdict == QoSCompatibility.ERROR:
                    count += 1
                    self._policy = reason.replace('ERROR:', '').strip(' ;') or self._policy
        return count

    def _same_name_nodes(self):
        node = self._node
        name, namespace = node.get_name(), node.get_namespace()
        count = sum(1 for n, ns in node.get_node_names_and_namespaces()
                    if n == name and ns == namespace) - 1
        if count > 0 and not self._duplicates:
            node.get_logger().warning(
                f'another node named {node.get_fully_qualified_name()} is running ({count + 1} '
                'in the graph): both apply the same parameter calls and publish on the same '
                'topics; stop one or give it another namespace')
        elif self._duplicates and not count:
            node.get_logger().info('no other node has this name any more')
        self._duplicates = max(count, 0)
        return self._duplicates

    def check(self, sim_time=False):
        """Return (problems [(level, text)], values {name: int}) as the graph is now."""
        problems = []
        duplicates = self._same_name_nodes()
        if duplicates:
            problems.append(('WARN', f'{duplicates} other node(s) named '
                                     f'{self._node.get_fully_qualified_name()}'))
        values = {'same_name_nodes': duplicates}
        if self._subscriptions:
            live = self._incompatible_publishers()
            fresh = self._events - self._events_reported
            self._events_reported = self._events
            if live or fresh:
                problems.append(('WARN', f'{max(live, fresh)} publisher(s) with incompatible '
                                         f'QoS ignored ({self._policy or "see the log"})'))
            values.update(incompatible_publishers=live, incompatible_qos_events=self._events)
        if sim_time:
            publishers = self._node.count_publishers('/clock')
            if not publishers or self._node.get_clock().now().nanoseconds == 0:
                problems.append(('WARN', 'waiting for /clock'
                                 + ('' if publishers else ' (no publisher)')))
        return problems, values
