"""
Configuration changes in the nodes (issue 13): docking, undocking, articulation on topics.

The response node runs on simulated time driven by the test's /clock, so its grid is
deterministic: a docking stamped at a grid time is prepared ahead (off the integration
path) and swapped in at that grid time, and its capture transient on
``interface_loads/Rescue_CSM`` equals the offline scenario's (``run_scenario``) on the
same grid. The node is observed through its topics, /diagnostics and read-only
properties only.
"""

import json
import math

from conftest import Collector, diagnostic_values, wait_for
from node_harness import CAPTURE, DT, SimStation
import numpy as np
import pytest
from repo_paths import SKYLAB


def scenario_loads(events, duration):
    """Return {grid index: (6,)} of Rescue_CSM's loads in run_scenario (default options)."""
    from discus_ros.core.model import load_model
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    from discus_ros.nodes.response_params import model_options
    rows = {}

    def sink(model, result):
        if 'Rescue_CSM' in model.interface_names:
            i = model.interface_names.index('Rescue_CSM')
            for t, loads in zip(result.times, result.interface_loads):
                rows[int(round(t / DT))] = loads[i].copy()
    options = model_options(-1.0, 0, 0.0, True, 'primary')
    run_scenario(load_model(SKYLAB), scenario_from_dict({'events': events}), duration, DT,
                 options, sink=sink)
    return rows


def test_docking_transient_equals_the_offline_scenario(ros):
    st = SimStation(ros)
    origin = 1.0
    st.advance_to(origin)                      # the grid: origin + k DT
    st.advance_to(1.5)
    dock_s = 2.0                               # the capture, 1 s (200 periods) into the grid
    st.dock('Rescue_CSM', CAPTURE, stamp_s=dock_s)
    # Prepared ahead of its time, off the integration path; the topic is advertised then.
    assert wait_for(lambda: st.node.response.change_due_ns == int(dock_s * 1e9), 60.0)
    assert wait_for(lambda: st.capture_sub.get_publisher_count() > 0, 10.0)
    assert 'Rescue_CSM' not in st.node.model.interface_names
    steps = 200
    for k in range(1, steps + 1):
        st.advance_to(1.5 + k * DT)
    last = st.now_ns
    assert wait_for(lambda: last in st.loads(), 10.0)
    got = st.loads()
    assert min(got) == int(dock_s * 1e9)       # the first message is the swap's grid time
    assert st.node.response.live.configuration.docked == ('Rescue_CSM',)
    offline = scenario_loads([{'time': dock_s - origin, 'dock': 'Rescue_CSM',
                               'velocity': CAPTURE}], 1.5 + steps * DT - origin)
    peak = max(np.abs(v).max() for v in offline.values())
    assert peak > 1e4                          # the capture load (14.6 kN), not vacuous
    compared = 0
    for index, want in offline.items():
        stamp = int(round((origin + index * DT) * 1e9))
        np.testing.assert_allclose(got[stamp], want, rtol=0, atol=3e-9 * peak,
                                   err_msg=f'{index * DT:.3f} s')
        compared += 1
    assert compared == int(round((1.5 + steps * DT - dock_s) / DT)) == 100
    counters = st.node.counters
    assert counters['configuration_changes'] == 1 and counters['missed_ticks'] == 0


def test_joint_states_drive_step_and_bad_messages(ros):
    from discus_ros.core.response import articulation_coupling
    st = SimStation(ros, articulation_step=0.05)
    st.advance_to(1.0)
    st.advance_to(1.0 + DT)
    # Bad joints: dropped and counted, the state untouched.
    st.joints(['Nope', 'OWS_SA_1'], [0.3, math.nan])
    st.joints(['OWS_SA_1', 'OWS_SA_2'], [0.3])
    assert wait_for(lambda: st.node.counters['dropped_malformed_joints'] == 1, 10.0)
    counters = st.node.counters
    assert counters['dropped_unknown_joint'] == 1 and counters['dropped_non_finite_joint'] == 1
    # A small position change (within the step, no velocity): nothing to re-synthesise.
    st.joints(['OWS_SA_1'], [0.04])
    st.advance_to(1.0 + 2 * DT)
    assert st.node.response.live.pending is None and st.node.counters[
        'configuration_changes'] == 0
    # A velocity drives the appendage: the model at the middle of the first sub-interval,
    # the momentum p = M q' + m theta' kept (zero: the station was at rest).
    rate = 0.002
    st.joints(['OWS_SA_1'], [0.0], [rate])
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    st.advance_to(1.0 + 3 * DT)
    st.settled()
    live = st.node.response.live
    assert live.configuration.angle('OWS_SA_1') == pytest.approx(0.025, abs=1e-15)
    assert live.rates == {'OWS_SA_1': rate}
    model = live.model
    _, v = st.node.response.simulator.modal_coordinates()
    m_j = articulation_coupling(model, 'OWS_SA_1')
    # The rigid-body part (the station's linear and angular momentum, drive included) is
    # conserved by the integration since (the elastic part is not: the arrays ring).
    momentum = model.basis.T @ (model.system.mass @ (model.basis @ v) + m_j * rate)
    n0 = model.rigid_body_modes
    assert np.abs(momentum[:n0]).max() < 1e-9 * np.abs(model.basis.T @ m_j * rate).max()
    assert np.abs(v).max() > 0.0               # the station counter-rotates
    # A position step without velocity (OWS_SA_2 to 0.12 rad): a fast slew in sub-steps.
    st.joints(['OWS_SA_2'], [0.12])
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    st.advance_to(1.0 + 4 * DT)
    st.settled()
    assert live.configuration.angle('OWS_SA_2') == 0.12
    assert live.last_change.stages[-1].configuration == live.configuration
    assert len(live.last_change.stages) == 4      # ceil(0.12 / 0.05) sub-steps, then 0.12
    assert st.node.counters['configuration_changes'] == 2
    # The drive stops: rate 0 at its position, the momentum kept.
    st.joints(['OWS_SA_1'], [0.01], [0.0])
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    st.advance_to(1.0 + 5 * DT)
    st.settled()
    assert live.rates == {} and live.configuration.angle('OWS_SA_1') == 0.01


def test_undock_stops_its_wrenches_and_its_topic(ros):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String
    from discus_ros.ros.convert import seconds_stamp, wrench_message
    st = SimStation(ros)
    diagnostics = Collector(st.probe, DiagnosticArray, '/diagnostics')
    st.advance_to(1.0)
    st.dock('Nobody', CAPTURE)                                  # refused: not a vehicle
    st.dock('Rescue_CSM', [math.nan] + CAPTURE[1:])             # refused: not finite
    assert wait_for(lambda: st.node.counters['dropped_refused_change'] == 2, 10.0)
    st.dock('Rescue_CSM', CAPTURE)                              # stamp 0: at once
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    st.advance_to(1.0 + DT)
    st.settled()
    assert st.node.response.live.configuration.docked == ('Rescue_CSM',)
    assert 'Rescue_CSM' in st.node.model.frame_names
    st.dock('Rescue_CSM', CAPTURE)                              # refused: already docked
    assert wait_for(lambda: st.node.counters['dropped_refused_change'] == 3, 10.0)
    st.wrench_pub.publish(wrench_message([100.0, 0, 0, 0, 0, 0], 'Rescue_CSM',
                                         seconds_stamp(st.now_ns * 1e-9)))
    assert wait_for(lambda: st.node.counters['accepted'] == 1, 10.0)
    st.advance_to(1.0 + 2 * DT)
    st.undock_pub.publish(String(data='Rescue_CSM'))
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)   # cached: at once
    st.advance_to(1.0 + 3 * DT)
    st.settled()
    assert st.node.response.live.configuration.docked == ()
    assert 'Rescue_CSM' not in st.node.model.interface_names
    assert wait_for(lambda: st.capture_sub.get_publisher_count() == 0, 10.0)   # topic gone
    st.advance_to(1.0 + 4 * DT)
    assert np.all(np.isfinite(st.node.response.simulator.modal_state))

    def reported():
        for msg in diagnostics.received():
            values = diagnostic_values(msg, 'modal_response')
            if values and values.get('configuration_changes') == '2':
                return values
        return None
    values = wait_for(reported, 10.0)
    assert values, 'no /diagnostics with the two changes'
    assert values['configuration'] == 'docked: none; OWS_SA_1 0 rad; OWS_SA_2 0 rad'
    assert float(values['last_resynthesis_s']) == 0.0           # the undocked one was cached
    assert values['last_change'].startswith('undock Rescue_CSM')
    assert values['dropped_refused_change'] == '3'
    assert values['active_wrenches'] == ''           # the wrench at Rescue_CSM stopped


def test_modal_server_follows_and_names_configurations(ros):
    from geometry_msgs.msg import TwistStamped
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger
    from discus_ros.core.response import configured_station, initial_configuration
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.nodes.modal_server import ModalServer
    from discus_ros.ros.qos import LATCHED_QOS
    from discus_ros.ros.convert import joint_state_message, twist_message
    server = ros.add(ModalServer(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=SKYLAB)]))
    probe = ros.node('probe')
    freqs = Collector(probe, Float64MultiArray, 'mode_frequencies', LATCHED_QOS)
    get_modes = probe.create_client(Trigger, 'get_modes')
    assert wait_for(lambda: freqs.count() == 1, 20.0)
    assert len(freqs.last().data) == 90
    dock_pub = probe.create_publisher(TwistStamped, 'dock', 10)
    joint_pub = probe.create_publisher(JointState, 'joint_states', 10)
    assert wait_for(lambda: dock_pub.get_subscription_count() > 0
                    and joint_pub.get_subscription_count() > 0, 10.0)
    # Followed: a docking republishes the latched topics with the docked station's modes.
    dock_pub.publish(twist_message(CAPTURE, 'Rescue_CSM', probe.get_clock().now().to_msg()))
    assert wait_for(lambda: freqs.count() == 2, 60.0)
    assert len(freqs.last().data) == 96
    assert server.get_parameter('configuration').value == 'dock=Rescue_CSM'
    station = load_model(SKYLAB)
    docked = initial_configuration(station).with_vehicle('Rescue_CSM')
    want = json.dumps(solve_modes(configured_station(station, docked)).to_dict(), indent=2)
    answer = ros.call(get_modes, Trigger.Request())
    assert answer.success and answer.message == want    # `discus modes --dock Rescue_CSM`
    # A joint within articulation_step: nothing; beyond: the angle served changes.
    joint_pub.publish(joint_state_message(['OWS_SA_1', 'Nope'], [0.01, 0.2]))
    joint_pub.publish(joint_state_message(['OWS_SA_1'], [0.3]))
    assert wait_for(lambda: freqs.count() == 3, 60.0)
    assert server.get_parameter('configuration').value == \
        'dock=Rescue_CSM;angle:OWS_SA_1=0.3'
    assert 'OWS_SA_1 0.3 rad' in server.snapshot.configuration.describe()
    assert server.dropped_joints == 1
    # Named on request: the parameter; a bad name is refused with the reason.
    res = server.set_parameters([Parameter('configuration', value='angle:Nope=1')])[0]
    assert not res.successful and 'Nope' in res.reason
    res = server.set_parameters([Parameter('configuration', value='dock')])[0]
    assert not res.successful and 'dock=VEHICLE' in res.reason
    assert server.set_parameters([Parameter('configuration', value='')])[0].successful
    assert wait_for(lambda: freqs.count() == 4, 60.0)
    assert len(freqs.last().data) == 90
    answer = ros.call(get_modes, Trigger.Request())
    assert answer.message == json.dumps(solve_modes(station).to_dict(), indent=2)
    # An unknown vehicle fails at the load: the configuration in service stays.
    assert server.set_parameters([Parameter('configuration', value='dock=Nobody')])[
        0].successful
    assert wait_for(lambda: server.loader.failures == 1, 60.0)
    assert 'Nobody' in server.loader.last_error
    assert wait_for(lambda: server.get_parameter('configuration').value == '', 10.0)
