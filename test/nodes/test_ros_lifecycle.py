"""
Both nodes as managed (lifecycle) nodes, driven as a lifecycle manager drives them.

Every transition of the standard state machine goes through the nodes' lifecycle
services (``change_state``, ``get_state``, ``get_available_transitions``) from
another node, and ``transition_event`` reports each one; what each state
publishes, keeps and drops is checked against the node's own state.
"""

from conftest import Collector, diagnostic_values, EXAMPLE_MODEL, wait_for
import numpy as np


#: The response node's outputs of the example station, one of them watched.
LOAD_TOPIC = '/interface_loads/Lab'


class Manager:
    """What a lifecycle manager uses: the node's lifecycle services and its events."""

    def __init__(self, ros, node_name):
        from lifecycle_msgs.msg import TransitionEvent
        from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
        self.ros = ros
        self.node = ros.node(f'manager_of_{node_name}')
        self.change = self.node.create_client(ChangeState, f'/{node_name}/change_state')
        self.get = self.node.create_client(GetState, f'/{node_name}/get_state')
        self.available = self.node.create_client(GetAvailableTransitions,
                                                 f'/{node_name}/get_available_transitions')
        self.events = Collector(self.node, TransitionEvent, f'/{node_name}/transition_event')
        assert wait_for(lambda: self.events_matched(), 10.0)

    def events_matched(self):
        return self.node.count_publishers(self.events_topic) > 0

    @property
    def events_topic(self):
        return self.change.srv_name.replace('change_state', 'transition_event')

    def state(self):
        from lifecycle_msgs.srv import GetState
        return self.ros.call(self.get, GetState.Request()).current_state.label

    def transitions(self):
        from lifecycle_msgs.srv import GetAvailableTransitions
        answer = self.ros.call(self.available, GetAvailableTransitions.Request())
        return sorted(t.transition.label for t in answer.available_transitions)

    def do(self, label):
        """Ask for a transition by label (sent once: a transition is not idempotent)."""
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.label = label
        return self.ros.call(self.change, request, timeout=60.0, resend_s=120.0).success

    def event_pairs(self):
        return [(e.start_state.label, e.goal_state.label) for e in self.events.received()]


def published_while(collector, diagnostics, node):
    """
    Return how many messages ``collector`` got while the node published two /diagnostics.

    /diagnostics is published in every state, once a second on the node's steady clock:
    two of them after the first call span at least a second of the node's own time (the
    output rate is 50 Hz here: 50 outputs if it were publishing), whatever the load of
    the machine; the node's output counter must not move either.
    """
    before, outputs = collector.count(), node.counters['outputs']
    seen = diagnostics.count()
    assert wait_for(lambda: diagnostics.count() >= seen + 2, 10.0)
    assert node.counters['outputs'] == outputs
    return collector.count() - before


def test_response_node_every_transition(ros, tmp_path):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.parameter import Parameter
    from discus_ros.nodes.response_node import ResponseNode
    from discus_ros.ros.convert import wrench_message
    from diagnostic_msgs.msg import DiagnosticArray
    missing = tmp_path / 'missing.yaml'
    node = ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter('autostart', value=False), Parameter('model_file', value=str(missing)),
        Parameter('rate_hz', value=200.0), Parameter('publish_rate_hz', value=50.0)]))
    manager = Manager(ros, 'modal_response')
    loads = Collector(manager.node, WrenchStamped, LOAD_TOPIC)
    diagnostics = Collector(manager.node, DiagnosticArray, '/diagnostics')
    wrench = manager.node.create_publisher(WrenchStamped, '/wrench', 10)

    # Unconfigured: no model, no outputs; a bad model fails configure and keeps it so.
    assert manager.state() == 'unconfigured' and node.model is None
    assert manager.transitions() == ['configure', 'shutdown']
    assert not manager.do('configure')
    assert manager.state() == 'unconfigured' and node.model is None
    assert 'missing.yaml' in node.configure_error and '\n' not in node.configure_error

    def reason_on_diagnostics():
        msg = diagnostics.last()
        values = msg and diagnostic_values(msg, 'response')
        return values and values.get('lifecycle_state') == 'unconfigured' and any(
            'missing.yaml' in s.message for s in msg.status)
    assert wait_for(reason_on_diagnostics, 10.0)
    assert node.count_publishers(LOAD_TOPIC) == 0

    # The model set while unconfigured is the one configure loads.
    assert node.set_parameters([Parameter('model_file', value=EXAMPLE_MODEL)])[0].successful
    assert manager.do('configure')
    assert manager.state() == 'inactive' and node.model is not None
    assert manager.transitions() == ['activate', 'cleanup', 'shutdown']
    assert wait_for(lambda: manager.node.count_publishers(LOAD_TOPIC) == 1, 10.0)
    assert published_while(loads, diagnostics, node) == 0      # inactive: nothing published

    # Active: outputs at the output rate; a wrench moves the station.
    assert manager.do('activate') and manager.state() == 'active'
    assert wait_for(lambda: loads.count() >= 3, 10.0)
    assert wait_for(lambda: wrench.get_subscription_count() > 0, 10.0)

    def moved():
        wrench.publish(wrench_message([4000.0, 0, 0, 0, 0, 0], 'Core',
                                      manager.node.get_clock().now().to_msg()))
        return np.any(node.response.simulator.modal_state)
    assert wait_for(moved, 10.0, interval=0.05)

    # Deactivate: nothing published, nothing integrated, the state kept.
    assert manager.do('deactivate') and manager.state() == 'inactive'
    kept = node.response.simulator.modal_state.copy()
    time_kept = node.response.simulator.time
    assert published_while(loads, diagnostics, node) == 0
    sim = node.response.simulator
    assert np.array_equal(sim.modal_state, kept) and sim.time == time_kept
    wrench.publish(wrench_message([9000.0, 0, 0, 0, 0, 0], 'Core',
                                  manager.node.get_clock().now().to_msg()))

    def ignored_on_diagnostics():
        values = diagnostics.last() and diagnostic_values(diagnostics.last(), 'response')
        return values and values.get('lifecycle_state') == 'inactive' and int(
            values['wrenches_ignored_inactive']) >= 1
    assert wait_for(ignored_on_diagnostics, 10.0)       # counted, not held

    # Activate again: the integration goes on from the kept state (no wrench held).
    count = loads.count()
    assert manager.do('activate')
    assert wait_for(lambda: loads.count() > count + 2, 10.0)
    assert node.response.simulator.time > time_kept and np.any(node.response.simulator.modal_state)

    # Cleanup drops the model and the topics; configure brings them back, no restart.
    assert manager.do('deactivate') and manager.do('cleanup')
    assert manager.state() == 'unconfigured' and node.model is None
    assert wait_for(lambda: manager.node.count_publishers(LOAD_TOPIC) == 0, 10.0)
    assert manager.do('configure') and manager.do('activate')
    count = loads.count()
    assert wait_for(lambda: loads.count() > count + 2, 10.0)
    assert not np.any(node.response.simulator.modal_state)        # a fresh model starts at rest

    # Shutdown from active: finalized, the integration stopped.
    assert manager.do('shutdown') and manager.state() == 'finalized'
    assert not node.wall_clock_thread_running and node.model is None

    # transition_event reported every transition, the failed configure included.
    expected = [('unconfigured', 'configuring'), ('configuring', 'unconfigured'),
                ('unconfigured', 'configuring'), ('configuring', 'inactive'),
                ('inactive', 'activating'), ('activating', 'active'),
                ('active', 'deactivating'), ('deactivating', 'inactive'),
                ('inactive', 'activating'), ('activating', 'active'),
                ('active', 'deactivating'), ('deactivating', 'inactive'),
                ('inactive', 'cleaningup'), ('cleaningup', 'unconfigured'),
                ('unconfigured', 'configuring'), ('configuring', 'inactive'),
                ('inactive', 'activating'), ('activating', 'active'),
                ('active', 'shuttingdown'), ('shuttingdown', 'finalized')]
    assert wait_for(lambda: manager.event_pairs() == expected, 10.0), manager.event_pairs()


def test_modal_server_every_transition(ros):
    import json
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.ros.qos import LATCHED_QOS
    from discus_ros.nodes.modal_server import ModalServer
    expected = solve_modes(load_model(EXAMPLE_MODEL)).frequencies_hz
    node = ros.add(ModalServer(context=ros.context, parameter_overrides=[
        Parameter('autostart', value=False), Parameter('model_file', value=EXAMPLE_MODEL),
        Parameter('animate_mode', value=40)]))
    manager = Manager(ros, 'modal_server')
    frequencies = Collector(manager.node, Float64MultiArray, '/mode_frequencies', LATCHED_QOS)
    get_modes = manager.node.create_client(Trigger, '/get_modes')

    # animate_mode 40 of an 18-mode model: configure fails with the reason; fixed, it succeeds.
    assert manager.state() == 'unconfigured' and node.snapshot is None
    assert not manager.do('configure') and manager.state() == 'unconfigured'
    assert 'animate_mode 40' in node.configure_error
    assert node.set_parameters([Parameter('animate_mode', value=2)])[0].successful
    assert manager.do('configure') and manager.state() == 'inactive'

    # Inactive: get_modes answers that no modes are served; nothing latched yet.
    answer = ros.call(get_modes, Trigger.Request())
    assert not answer.success and 'inactive' in answer.message
    assert frequencies.count() == 0

    # Active: the latched frequencies and get_modes, both the solver's.
    assert manager.do('activate')
    assert wait_for(lambda: frequencies.count() == 1, 10.0)
    np.testing.assert_allclose(frequencies.last().data, expected, rtol=1e-12)
    answer = ros.call(get_modes, Trigger.Request())
    assert answer.success
    np.testing.assert_allclose([m['frequency_hz'] for m in json.loads(answer.message)['modes']],
                               expected, rtol=1e-9)
    assert node.animation is not None

    # Deactivate and activate: republished once more; cleanup drops the model.
    assert manager.do('deactivate') and manager.do('activate')
    assert wait_for(lambda: frequencies.count() == 2, 10.0)
    assert manager.do('deactivate') and manager.do('cleanup')
    assert manager.state() == 'unconfigured' and node.snapshot is None
    assert wait_for(lambda: not get_modes.service_is_ready(), 10.0)

    # Shutdown from unconfigured.
    assert manager.do('shutdown') and manager.state() == 'finalized'
    assert manager.transitions() == []


def test_shutdown_from_inactive(ros):
    from rclpy.parameter import Parameter
    from discus_ros.nodes.modal_server import ModalServer
    ros.add(ModalServer(context=ros.context, parameter_overrides=[
        Parameter('autostart', value=False), Parameter('model_file', value=EXAMPLE_MODEL)]))
    manager = Manager(ros, 'modal_server')
    assert manager.do('configure') and manager.state() == 'inactive'
    assert manager.do('shutdown') and manager.state() == 'finalized'
    assert wait_for(lambda: manager.event_pairs()[-2:] == [
        ('inactive', 'shuttingdown'), ('shuttingdown', 'finalized')], 10.0)


def test_autostart_false_subprocess_waits_for_its_manager(ros, processes):
    """As a lifecycle manager starts a node: unconfigured until told, then configure, activate."""
    from geometry_msgs.msg import WrenchStamped
    from conftest import stop_process
    proc = processes.start('run', 'response_node', '--ros-args', '-p', 'autostart:=false',
                           '-p', f'model_file:={EXAMPLE_MODEL}', '-p', 'publish_rate_hz:=20.0')
    manager = Manager(ros, 'modal_response')
    loads = Collector(manager.node, WrenchStamped, LOAD_TOPIC)
    assert manager.state() == 'unconfigured', processes.output(proc)
    assert manager.do('configure') and manager.do('activate'), processes.output(proc)
    assert wait_for(lambda: loads.count() >= 2, 20.0), processes.output(proc)
    assert stop_process(proc) == 0, processes.output(proc)


def test_failed_load_restores_parameters_even_when_it_fails_at_once(ros, tmp_path, monkeypatch):
    """
    A load that fails before set_parameters has stored its values still restores them.

    The failure is delivered on the executor thread and restores the parameters of the
    model in service; it used to be able to run before rclpy stored the values it
    restores from (the load started inside the set-parameters callback), which then
    overwrote the restore (seen as an intermittent test failure).
    """
    from rclpy.parameter import Parameter
    from discus_ros.nodes import modal_server, response_node
    bad = tmp_path / 'bad.yaml'
    bad.write_text('format_version: 1\nname: Bad\nmodules: []\n')

    def fail(*args, **kwargs):
        raise ValueError('refused at once')
    nodes = [ros.add(make(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL)]))
        for make in (response_node.ResponseNode, modal_server.ModalServer)]
    monkeypatch.setattr(response_node, 'build_model', fail)         # the loads, not the start
    monkeypatch.setattr(modal_server, 'checked_snapshot', fail)
    for node in nodes:
        for attempt in range(1, 11):
            assert node.set_parameters([Parameter('model_file', value=str(bad))])[0].successful
            assert wait_for(lambda: node.loader.failures == attempt, 10.0)
            assert wait_for(lambda: node.get_parameter('model_file').value == EXAMPLE_MODEL,
                            10.0), (type(node).__name__, attempt)
            assert node.loader.in_service[0] == EXAMPLE_MODEL


def test_integration_priority(ros, monkeypatch):
    """integration_priority runs the integration thread under SCHED_FIFO, or says why not."""
    import os
    import threading
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.parameter import Parameter
    from discus_ros.nodes.response_node import ResponseNode

    def policy():
        thread = next(t for t in threading.enumerate() if t.name == 'integration')
        return os.sched_getscheduler(thread.native_id), thread.native_id
    node = ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL)]))
    assert wait_for(lambda: node.wall_clock_thread_running)
    assert policy()[0] == os.SCHED_OTHER
    assert not node.set_parameters([Parameter('integration_priority', value=100)])[0].successful
    try:        # may the test process use real-time priorities at all?
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        allowed = True
    except PermissionError:
        allowed = False
    assert node.set_parameters([Parameter('integration_priority', value=10)])[0].successful
    assert wait_for(lambda: node.wall_clock_thread_running)
    if allowed:
        assert wait_for(lambda: policy()[0] == os.SCHED_FIFO)
        assert os.sched_getparam(policy()[1]).sched_priority == 10
    # Refused (as for a user without the right): the thread runs normally and says why.

    def refuse(*args):
        raise PermissionError(1, 'Operation not permitted')
    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    assert node.set_parameters([Parameter('integration_priority', value=20)])[0].successful
    diagnostics = Collector(ros.node('priority_probe'), DiagnosticArray, '/diagnostics')
    assert wait_for(lambda: diagnostics.last() is not None and any(
        'SCHED_FIFO priority 20 refused' in s.message for s in diagnostics.last().status))
    monkeypatch.undo()
    start = node.last_tick_ns
    assert wait_for(lambda: node.last_tick_ns is not None and node.last_tick_ns != start)
    assert node.set_parameters([Parameter('integration_priority', value=0)])[0].successful
    assert wait_for(lambda: node.wall_clock_thread_running and policy()[0] == os.SCHED_OTHER)
