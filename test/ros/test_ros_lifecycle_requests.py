"""
Every change_state request answered, as lifecycle managers send them: by transition id.

nav2's lifecycle_manager and Space Station OS's system manager send transition *ids*;
rclpy 7.1.6 checks labels but not ids, and an id not valid from the current state raised
out of the service callback and ended the node's process. The reference here is the
standard state machine of design.ros2.org "Managed nodes" (lifecycle_msgs/Transition),
written out below independently of rclpy: from each primary state exactly its transitions
succeed; every other id (0 to 255) and label is answered ``success=false`` with the state
unchanged, from one caller or from ten at once, and the node goes on working.
"""

import random
import threading

from conftest import Collector, EXAMPLE_MODEL, wait_for
import pytest

#: Primary state -> {transition id: goal state} (lifecycle_msgs/Transition, design.ros2.org).
STANDARD = {'unconfigured': {1: 'inactive', 5: 'finalized'},
            'inactive': {2: 'unconfigured', 3: 'active', 6: 'finalized'},
            'active': {4: 'inactive', 7: 'finalized'},
            'finalized': {}}
#: Transition id -> label (the labels rclpy reads; the three shutdowns are 'shutdown').
LABELS = {1: 'configure', 2: 'cleanup', 3: 'activate', 4: 'deactivate', 5: 'shutdown',
          6: 'shutdown', 7: 'shutdown'}
#: The node names of the two executables.
NODE_NAMES = {'response_node': 'modal_response', 'modal_server': 'modal_server'}
#: A response depth for callers in flight together (docs/robustness.md, "Services").
CALLERS = 10


class Lifecycle:
    """The lifecycle services of one node, called as a lifecycle manager calls them."""

    def __init__(self, ros, node_name, helper='manager', callers=1):
        from lifecycle_msgs.srv import ChangeState, GetState
        from rclpy.qos import QoSProfile
        self.ros = ros
        self.node = ros.node(helper)
        qos = QoSProfile(depth=100)
        self.changes = [self.node.create_client(ChangeState, f'/{node_name}/change_state',
                                                qos_profile=qos) for _ in range(callers)]
        self.get = self.node.create_client(GetState, f'/{node_name}/get_state')
        for client in self.changes + [self.get]:
            assert wait_for(client.service_is_ready, 20.0), client.srv_name

    def state(self):
        from lifecycle_msgs.srv import GetState
        return self.ros.call(self.get, GetState.Request()).current_state.label

    @staticmethod
    def request(transition_id=0, label=''):
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.id = transition_id
        request.transition.label = label
        return request

    def refused(self, transition_id=0, label='', caller=0):
        """Tell whether the node said no to a request (idempotent: sent again until answered)."""
        return not self.ros.call(self.changes[caller], self.request(transition_id, label),
                                 timeout=30.0).success

    def once(self, transition_id=0, label='', caller=0, timeout=60.0):
        """Send a request once; return its success (None: no answer within ``timeout``)."""
        done = threading.Event()
        future = self.changes[caller].call_async(self.request(transition_id, label))
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            return None
        return future.result().success


def managed(ros, make):
    """Start a node of ``make`` unconfigured (waiting for its lifecycle manager)."""
    from rclpy.parameter import Parameter
    return ros.add(make(context=ros.context, parameter_overrides=[
        Parameter('autostart', value=False), Parameter('model_file', value=EXAMPLE_MODEL)]))


@pytest.mark.parametrize('executable', sorted(NODE_NAMES))
def test_every_transition_id_from_every_state(ros, executable):
    """From each state every id but its own is refused, the state kept; its own succeed."""
    from lifecycle_msgs.msg import TransitionEvent
    from discus_ros.nodes import modal_server, response_node
    make = {'response_node': response_node.ResponseNode,
            'modal_server': modal_server.ModalServer}[executable]
    node = managed(ros, make)
    lifecycle = Lifecycle(ros, NODE_NAMES[executable])
    events = Collector(lifecycle.node, TransitionEvent,
                       f'/{NODE_NAMES[executable]}/transition_event', 1000)
    path = [1, 3, 4, 2, 1, 3, 7]            # every primary state, twice inactive and active
    state = 'unconfigured'
    completed = 0
    for step in path + [None]:
        assert lifecycle.state() == state
        own = STANDARD[state]
        for tid in range(256):
            if tid not in own:
                assert lifecycle.refused(tid), (state, tid)
        # Labels: those of other states, unknown ones, a long one; an empty label is id 0.
        for label in sorted(set(LABELS.values()) - {LABELS[t] for t in own}) + [
                'bogus', 'x' * 10000, 'Configure']:
            assert lifecycle.refused(label=label), (state, label[:20])
        assert lifecycle.state() == state and node.lifecycle_state == state
        # Nothing ran: no transition event since the last transition completed.
        assert wait_for(lambda: len(events.received()) == 2 * completed, 10.0)
        if step is None:
            break
        assert lifecycle.once(step) is True, (state, step)
        state = own[step]
        completed += 1
        assert lifecycle.state() == state and node.lifecycle_state == state
    assert state == 'finalized'
    pairs = [(e.start_state.label, e.goal_state.label) for e in events.received()]
    assert [p for p in pairs if p[1] in STANDARD] == [
        ('configuring', 'inactive'), ('activating', 'active'), ('deactivating', 'inactive'),
        ('cleaningup', 'unconfigured'), ('configuring', 'inactive'),
        ('activating', 'active'), ('shuttingdown', 'finalized')]


def _level(counts):
    """Return the state reached from unconfigured after the successful transitions counted."""
    configured = counts[1] - counts[2]
    active = counts[3] - counts[4]
    assert configured in (0, 1) and active in (0, 1) and active <= configured, counts
    return ('unconfigured', 'inactive', 'active')[configured + active]


@pytest.mark.parametrize('executable', sorted(NODE_NAMES))
def test_ten_managers_sending_random_ids(ros, processes, executable):
    """
    Ten concurrent callers, random ids and labels, against the node's own process.

    Every request is answered; the process stays; the successes are transitions of the
    standard machine whose net effect is the state the node reports; it works after.
    """
    from lifecycle_msgs.srv import GetState
    from std_srvs.srv import Trigger
    from geometry_msgs.msg import WrenchStamped
    name = NODE_NAMES[executable]
    proc = processes.start('run', executable, '--ros-args', '-p', 'autostart:=false',
                           '-p', f'model_file:={EXAMPLE_MODEL}', '-p', 'publish_rate_hz:=20.0')
    lifecycle = Lifecycle(ros, name, callers=CALLERS)
    assert lifecycle.state() == 'unconfigured', processes.output(proc)
    for caller in range(CALLERS):        # each caller's first answer (a refusal) arrived
        assert lifecycle.refused(0, caller=caller), processes.output(proc)
    rng = random.Random(20261224)
    plans = []
    for _ in range(CALLERS):
        plan = []
        for _ in range(25):
            if rng.random() < 0.2:
                plan.append((0, rng.choice(['configure', 'activate', 'deactivate', 'cleanup',
                                            'bogus', ''])))
            else:           # no shutdown here (ids 5 to 7): the node must stay usable
                plan.append((rng.choice([t for t in range(256) if t not in (5, 6, 7)]), ''))
        plans.append(plan)
    answers = [[] for _ in range(CALLERS)]

    def manager(caller):
        for tid, label in plans[caller]:
            answers[caller].append(((tid, label), lifecycle.once(tid, label, caller)))
    threads = [threading.Thread(target=manager, args=(c,)) for c in range(CALLERS)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120.0)
    assert not any(t.is_alive() for t in threads)
    flat = [a for per in answers for a in per]
    assert len(flat) == 25 * CALLERS
    assert all(ok is not None for _, ok in flat), 'unanswered requests'
    assert proc.poll() is None, processes.output(proc)
    counts = dict.fromkeys(range(1, 8), 0)
    by_label = {v: k for k, v in LABELS.items() if k <= 4}
    for (tid, label), ok in flat:
        if (not label and tid not in LABELS) or label == 'bogus':
            assert ok is False, (tid, label)       # never a transition
        if ok:
            counts[by_label[label] if label else tid] += 1
    assert sum(counts.values()) >= 1               # not vacuous: transitions ran too
    state = _level(counts)
    assert lifecycle.state() == state, (counts, processes.output(proc)[-2000:])

    # Still a working node: to active by ids, its output, then shutdown by id.
    for tid in {'unconfigured': [1, 3], 'inactive': [3], 'active': []}[state]:
        assert lifecycle.once(tid) is True
    assert lifecycle.state() == 'active'
    if executable == 'response_node':
        loads = Collector(lifecycle.node, WrenchStamped, '/interface_loads/Lab')
        assert wait_for(lambda: loads.count() >= 2, 20.0), processes.output(proc)
    else:
        get_modes = lifecycle.node.create_client(Trigger, '/get_modes')
        assert ros.call(get_modes, Trigger.Request(), timeout=20.0).success
    assert lifecycle.refused(5) and lifecycle.refused(6)       # shutdowns of other states
    assert lifecycle.once(7) is True and lifecycle.state() == 'finalized'
    for tid in range(256):
        assert lifecycle.refused(tid, caller=tid % CALLERS)
    assert proc.poll() is None and ros.call(lifecycle.get, GetState.Request())
