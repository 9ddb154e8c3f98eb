"""
Tests of the response_node (node ``modal_response``), in-process and as subprocesses.

The reference for the loads is a closed form written from the model data
alone (response_reference ``closed_form_loads``): a constant force F whose line
of action passes through the station's centre of mass accelerates the station
rigidly, a = F / m_total, once the elastic transient has died out. Every
interface then carries the inertial load of everything outboard of it: the
parent exerts on the child the force m_o a and, about the interface point p,
the moment (c_o - p) x m_o a, where m_o and c_o are the mass and centre of
mass of the child's subtree (secondary modules and appendages beyond the interface).
"""

import math
import time

from conftest import Collector, diagnostic_values, EXAMPLE_MODEL, stop_process, wait_for
from node_harness import record_stamps, Station, wall_clock_node
import numpy as np
import pytest
from response_reference import closed_form_loads, FORCE
import yaml


def test_constant_wrench_through_com_gives_inertial_loads(ros):
    applied, expected, module_poses = closed_form_loads(EXAMPLE_MODEL, FORCE)
    st = Station(ros, damping_ratio=0.5, rate_hz=100.0, publish_rate_hz=20.0,
                 wrench_timeout_s=2.0)
    assert sorted(st.node.model.interface_names) == sorted(expected)
    st.advance_to(1.0)
    # Wall time passes (two /diagnostics messages, 1 Hz on the steady clock), simulated time
    # does not: nothing is integrated.
    from diagnostic_msgs.msg import DiagnosticArray
    diagnostics = Collector(st.probe, DiagnosticArray, '/diagnostics')
    assert wait_for(lambda: diagnostics.count() >= 2, 10.0)
    assert diagnostic_values(diagnostics.last(), 'modal_response')['sim_time_s'] == '0.000000'
    assert st.node.response.simulator.time == 0.0
    t = 1.0
    for i in range(120):                      # 12 s of simulated time, wrench renewed each 1 s
        if i % 10 == 0:
            st.send('Core', applied)
            st.wait_accepted(i // 10 + 1)
        t = 1.0 + 0.1 * (i + 1)
        st.advance_to(t)
    # use_sim_time: the integration followed the simulated clock, not the wall clock.
    assert st.node.response.simulator.time == pytest.approx(t - 1.0, abs=1e-9)
    assert wait_for(lambda: all(c in st.loads and st.load(c)[0] == st.now_ns
                                for c in expected), 10.0)
    scale = np.linalg.norm(FORCE)
    for child, want in expected.items():
        got = st.load(child)[1]
        np.testing.assert_allclose(got[:3], want[:3], atol=1e-6 * scale, err_msg=child)
        np.testing.assert_allclose(got[3:], want[3:], atol=1e-5 * scale, err_msg=child)
    assert abs(expected['Lab'][0]) > 10.0     # the check is not vacuous
    # Lab sits on the primary: relative to the (elastically moving) Core frame, its frame is
    # displaced by q = -K^-1 w (spring force -K q). Poses are small motions in the Core frame:
    # p_Lab = p_nominal + u_Core + theta_Core x p_nominal + q_t (Core axes = Lab axes here).
    msg = st.poses[-1]
    assert msg.header.frame_id == 'Core'
    names = st.node.model.pose_names
    assert len(msg.poses) == len(names)
    core, lab = msg.poses[names.index('Core')], msg.poses[names.index('Lab')]
    with open(EXAMPLE_MODEL) as f:
        k_lab = np.diag(np.array(yaml.safe_load(f)['modules'][1]['interface']['stiffness'],
                                 dtype=float))
    q = -np.linalg.solve(k_lab, expected['Lab'])
    nominal = module_poses['Lab'][0]
    u_core = np.array([core.position.x, core.position.y, core.position.z])
    theta_core = 2.0 * np.array([core.orientation.x, core.orientation.y, core.orientation.z])
    got = np.array([lab.position.x, lab.position.y, lab.position.z])
    np.testing.assert_allclose(got - nominal - u_core - np.cross(theta_core, nominal), q[:3],
                               atol=1e-3 * np.abs(q[:3]).max())
    # The wrench is no longer renewed: after wrench_timeout_s it stops acting.
    for i in range(1, 81):
        st.advance_to(t + 0.1 * i)
    assert wait_for(lambda: st.load('Lab')[0] == st.now_ns, 10.0)
    assert np.abs(st.load('Lab')[1][:3]).max() < 1e-6 * scale


def test_pulses_shorter_than_an_output_period_are_integrated_per_period(ros):
    """
    Two force pulses through the centre of mass between two outputs (1 kHz grid, 10 Hz out).

    Closed form: the rigid-body part of the motion only sees the impulse. Each
    wrench acts from the first grid time at or after its arrival, so a force
    F on from t = 1.0000 s and off at 1.0026 s acts 3 periods (3 ms), 2F on at
    1.0411 s and off at 1.0457 s acts 4 (1.042 to 1.046 s). With mass-normalised
    rigid modes the modal rigid velocities have the norm |J| / sqrt(m) (J the
    impulse, m the total mass) and the station has drifted by
    sum F_i d_i (T - t_i) / m (t_i the mid-time of pulse i) at T = 1.1 s.
    """
    from std_msgs.msg import Float64MultiArray
    applied, _, _ = closed_form_loads(EXAMPLE_MODEL, FORCE)
    with open(EXAMPLE_MODEL) as f:
        data = yaml.safe_load(f)
    mass = sum(float(c['mass']) for c in data['modules'] + data.get('appendages', []))
    # Mean axes: rigid_body() is the drift along the rigid-body modes (the closed form below).
    st = Station(ros, rate_hz=1000.0, publish_rate_hz=10.0, damping_ratio=0.02,
                 pose_reference='mean_axes')
    states = []
    st.probe.create_subscription(Float64MultiArray, 'modal_state', states.append, 10)
    st.advance_to(1.0)
    sent = 0
    for on, off, scale in ((1.0, 1.0026, 1.0), (1.0411, 1.0457, 2.0)):
        for t, wrench in ((on, scale * applied), (off, 0.0 * applied)):
            st.advance_to(t)
            st.send('Core', wrench)
            sent += 1
            st.wait_accepted(sent)
    st.advance_to(1.1)
    assert wait_for(lambda: st.load('Lab')[0] == st.now_ns, 10.0)   # the output at 1.1 s
    impulse = FORCE * (0.003 + 2.0 * 0.004)
    n0 = st.node.model.rigid_body_modes
    # The state of the output at 1.1 s, the first with a velocity (the one at 1.0 s is taken
    # before the first pulse acts; none between): the load topic may have come in first.
    assert wait_for(lambda: states and np.any(states[-1].data[n0:2 * n0]), 10.0)
    rigid_velocity = np.asarray(states[-1].data[n0:2 * n0])
    assert np.linalg.norm(rigid_velocity) == pytest.approx(
        np.linalg.norm(impulse) / math.sqrt(mass), rel=1e-9)
    drift = FORCE / mass * (0.003 * (1.1 - 1.0015) + 2.0 * 0.004 * (1.1 - 1.044))
    sim = st.node.response.simulator
    np.testing.assert_allclose(sim.rigid_body()[0], drift, rtol=1e-9, atol=0)
    assert st.node.counters['ticks'] == 100 and st.node.counters['missed_ticks'] == 0


def test_output_rate_not_dividing_the_integration_rate(ros):
    """300 Hz outputs on a 1 kHz grid: each at the first grid time at or after k / 300 s."""
    st = Station(ros, rate_hz=1000.0, publish_rate_hz=300.0)
    stamps = record_stamps(st.probe, 'interface_loads/Lab')
    for i in range(41):                      # /clock every millisecond from 2.000 s to 2.040 s
        st.advance_to(2.0 + 0.001 * i)
    assert wait_for(lambda: stamps and stamps[-1] == 2040000000, 10.0)
    want = [2000000000 + 1000000 * math.ceil(k * 1000 / 300 - 1e-9) for k in range(13)]
    assert stamps == want, (stamps, want)


def test_wall_clock_outputs_are_the_state_at_their_grid_time(ros):
    """On the wall clock outputs are stamped on the output grid, and periods are never merged."""
    node = wall_clock_node(ros, rate_hz=1000.0, publish_rate_hz=50.0)
    stamps = record_stamps(ros.node('probe'), 'interface_loads/Lab')
    assert wait_for(lambda: len(stamps) > 30, 20.0)
    steps = np.diff(stamps)
    assert np.all(steps > 0) and np.all(steps % 20000000 == 0), steps
    counters = node.counters
    assert counters['missed_ticks'] == 0
    # Every output period was integrated period by period (outputs skipped, if any, counted).
    assert counters['ticks'] >= 20 * (counters['outputs'] + counters['missed_outputs'] - 1)


def test_use_sim_time_can_be_switched_at_run_time(ros):
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from discus_ros.ros.convert import seconds_stamp
    node = wall_clock_node(ros, rate_hz=200.0, publish_rate_hz=50.0)
    probe = ros.node('probe')
    stamps = record_stamps(probe, 'interface_loads/Lab')
    clock_pub = probe.create_publisher(Clock, '/clock', 10)
    wall = time.time_ns()
    assert wait_for(lambda: stamps and stamps[-1] > wall, 10.0)      # system-clock stamps
    assert node.wall_clock_thread_running
    assert node.set_parameters([Parameter('use_sim_time', value=True)])[0].successful
    assert not node.wall_clock_thread_running
    assert wait_for(lambda: clock_pub.get_subscription_count() > 0, 10.0)   # /clock subscribed
    # The timer was made on the old clock: its first tick may come one /clock step late.
    sim_times = []
    for t in (5.0, 5.1, 5.2, 5.3):
        t_ns = int(round(t * 1e9))
        clock_pub.publish(Clock(clock=seconds_stamp(t)))
        assert wait_for(lambda: node.get_clock().now().nanoseconds == t_ns, 10.0), t
        if t > 5.1:
            assert wait_for(lambda: node.last_tick_ns == t_ns, 10.0), t
            sim_times.append(node.response.simulator.time)
    assert wait_for(lambda: stamps[-1] == 5300000000, 10.0)         # /clock stamps
    assert sim_times[1] - sim_times[0] == pytest.approx(0.1, abs=1e-9)   # follows /clock
    assert node.set_parameters([Parameter('use_sim_time', value=False)])[0].successful
    wall = time.time_ns()
    assert wait_for(lambda: stamps[-1] > wall, 10.0)                 # back on the system clock
    assert node.wall_clock_thread_running
    # Each switch started a new grid: no period of one timeline was stepped on the other.
    assert node.counters['missed_ticks'] == 0
    assert np.all(np.abs(node.response.simulator.modal_state) < 1e-3)
    res = node.set_parameters([Parameter('use_sim_time', value=3)])[0]
    assert not res.successful


def test_bad_wrenches_dropped_counted_and_harmless(ros):
    from diagnostic_msgs.msg import DiagnosticArray
    st = Station(ros, rate_hz=50.0)
    diagnostics = []
    st.probe.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    st.advance_to(10.0)
    st.advance_to(10.1)
    bad = [('NoSuchModule', np.ones(6), None), ('Lab', [1.0, math.nan, 0, 0, 0, 0], None),
           ('Lab', [0, 0, math.inf, 0, 0, 0], None), ('Lab', np.ones(6), 1000.0),
           ('', np.ones(6), None), ('Lab', [1e9, 0, 0, 0, 0, 0], None)]
    for frame, wrench, stamp in bad:
        st.send(frame, wrench, stamp)

    def dropped():
        return sum(v for k, v in st.node.counters.items() if k.startswith('dropped'))
    assert wait_for(lambda: dropped() == 6, 10.0)
    counters = st.node.counters
    assert counters['dropped_unknown_frame'] == 2
    assert counters['dropped_non_finite'] == 2
    assert counters['dropped_out_of_bounds'] == 1          # 1e9 N: beyond max_force_n
    assert counters['dropped_future_stamp'] == 1
    assert counters['accepted'] == 0
    st.advance_to(10.2)
    assert not np.any(st.node.response.simulator.modal_state)      # state untouched
    # Counted on /diagnostics too.

    def reported():
        for msg in diagnostics:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                if values.get('dropped_non_finite') == '2':
                    return status
        return None
    status = wait_for(reported, 10.0)
    assert status and 'modal_response' in status.name
    # The node still works: a valid wrench at an appendage node moves the station.
    st.send('WingA/tip', [0.0, 0.0, 50.0, 0.0, 0.0, 0.0])
    st.wait_accepted(1)
    st.advance_to(10.3)
    assert np.any(st.node.response.simulator.modal_state)


def test_reset_and_parameters(ros, tmp_path):
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger
    st = Station(ros, rate_hz=50.0)
    st.advance_to(1.0)
    st.send('docking_port', [-2000.0, 0, 0, 0, 0, 0])
    st.wait_accepted(1)
    st.advance_to(1.5)
    assert np.any(st.node.response.simulator.modal_state)
    answer = ros.call(st.probe.create_client(Trigger, 'reset'), Trigger.Request())
    assert answer.success
    sim = st.node.response.simulator
    assert not np.any(sim.modal_state) and sim.time == 0.0
    st.advance_to(2.0)
    assert not np.any(st.node.response.simulator.modal_state)      # the held wrench was cleared
    # Invalid parameter values are rejected with a reason; the model stays.
    for name, value in [('rate_hz', 0.0), ('publish_rate_hz', 500.0), ('wrench_timeout_s', -1.0),
                        ('max_modes', -3), ('damping_ratio', math.nan)]:
        res = st.node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and name in res.reason, (name, res.reason)
    # A file that is missing or not a regular file is refused at once, from its metadata.
    for path, reason in ((tmp_path / 'missing.yaml', 'cannot read file'),
                         (tmp_path, 'not a regular file')):
        res = st.node.set_parameters([Parameter('model_file', value=str(path))])[0]
        assert not res.successful and reason in res.reason, res.reason
    # A regular file is read in the background: an invalid one leaves the model in service and
    # restores the parameter, with the reason on /diagnostics (the loader's last_error).
    bad = tmp_path / 'bad.yaml'
    bad.write_text('format_version: 1\nname: Bad\nmodules: []\n')
    model = st.node.model
    res = st.node.set_parameters([Parameter('model_file', value=str(bad))])[0]
    assert res.successful, res.reason
    assert wait_for(lambda: st.node.loader.failures == 1, 10.0)
    assert 'bad.yaml' in st.node.loader.last_error
    assert wait_for(lambda: st.node.get_parameter('model_file').value == EXAMPLE_MODEL, 10.0)
    assert st.node.model is model and st.node.loader.loading is None
    res = st.node.set_parameters([Parameter('max_modes', value=4)])[0]
    assert res.successful, res.reason
    assert wait_for(lambda: st.node.model.mode_count == 4, 10.0)
    assert wait_for(lambda: st.node.loader.last_error == '', 10.0)   # set once installed
    st.advance_to(2.5)
    st.advance_to(2.6)


def test_pose_reference_names_the_frame_of_module_poses(ros):
    """'primary': poses in the primary's body frame; 'mean_axes': in the station's mean axes."""
    from rclpy.parameter import Parameter
    from geometry_msgs.msg import PoseArray
    st = Station(ros, rate_hz=50.0, pose_reference='mean_axes')
    poses = Collector(st.probe, PoseArray, 'module_poses')
    st.advance_to(1.0)
    assert wait_for(poses.last, 10.0)
    assert poses.last().header.frame_id == 'Core/mean_axes' == st.node.model.pose_frame_id
    model = st.node.model
    assert st.node.set_parameters([Parameter('pose_reference', value='primary')])[0].successful
    assert wait_for(lambda: st.node.model is not model, 10.0)   # a model parameter: rebuilt
    st.advance_to(2.0)                                     # new grid: its origin is an output
    assert wait_for(lambda: poses.last().header.frame_id == 'Core', 10.0)
    res = st.node.set_parameters([Parameter('pose_reference', value='body')])[0]
    assert not res.successful and 'pose_reference' in res.reason and 'mean_axes' in res.reason
    assert st.node.get_parameter('pose_reference').value == 'primary'


def test_discus_run_subprocess_latency_path(ros, processes):
    """A wrench published here reaches the subprocess node and shows in its loads."""
    from geometry_msgs.msg import WrenchStamped
    from discus_ros.ros.convert import wrench_message
    proc = processes.start('run', 'response_node', '--ros-args', '-p',
                           f'model_file:={EXAMPLE_MODEL}', '-p', 'rate_hz:=200.0',
                           '-p', 'publish_rate_hz:=50.0', '-r', '__ns:=/skylab')
    probe = ros.node('probe')
    got = []
    probe.create_subscription(WrenchStamped, '/skylab/interface_loads/Lab', got.append, 10)
    pub = probe.create_publisher(WrenchStamped, '/skylab/wrench', 10)
    assert wait_for(lambda: got, 20.0), processes.output(proc)
    assert got[-1].header.frame_id == 'Lab'
    assert not any(abs(v) > 0 for v in (got[-1].wrench.force.x, got[-1].wrench.force.y))
    assert wait_for(lambda: pub.get_subscription_count() > 0, 20.0)

    def moved():
        pub.publish(wrench_message([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 'Core',
                                   probe.get_clock().now().to_msg()))
        pub.publish(wrench_message([5000.0, 0.0, 0.0, 0.0, 0.0, 0.0], 'Core',
                                   probe.get_clock().now().to_msg()))
        return abs(got[-1].wrench.force.x) > 1.0
    assert wait_for(moved, 20.0, interval=0.05), processes.output(proc)
    assert stop_process(proc) == 0, processes.output(proc)


def test_bad_model_at_start_exits_with_one_line(processes, tmp_path):
    missing = tmp_path / 'missing.yaml'
    proc = processes.start('run', 'response_node', '--ros-args', '-p', f'model_file:={missing}')
    proc.wait(timeout=30.0)
    out = processes.output(proc)
    assert proc.returncode == 2, out
    assert 'missing.yaml' in out and 'Traceback' not in out


def launched(ros, processes, ns, *options):
    """
    Start `discus launch OPTIONS` in `ns`, check get_modes and loads; return (it, a probe, s).

    ``s`` is the seconds from the start to the first load received: the machine's pace
    today, the baseline of :func:`stopped_in_time`.
    """
    from geometry_msgs.msg import WrenchStamped
    from std_srvs.srv import Trigger
    started = time.monotonic()
    proc = processes.start('launch', *options, '--ros-args', '-p', f'model_file:={EXAMPLE_MODEL}',
                           '-r', f'__ns:={ns}')
    probe = ros.node('probe')
    got = []
    probe.create_subscription(WrenchStamped, f'{ns}/interface_loads/Lab', got.append, 10)
    answer = ros.call(probe.create_client(Trigger, f'{ns}/get_modes'), Trigger.Request(),
                      timeout=60.0)
    assert answer.success and '"model": "Example station"' in answer.message
    assert wait_for(lambda: got, 60.0), processes.output(proc)
    return proc, probe, time.monotonic() - started


def stopped_in_time(processes, proc, start_s):
    """
    Stop ``proc`` (SIGINT) and check it exits with status 0 in less time than it started.

    The bound is relative, measured: a start (the interpreter, the model, the nodes, the
    first output) costs about 1 s of CPU for the example station, a stop under 0.1 s
    (docs/robustness.md, "Under load"), and a loaded machine stretches both alike; a
    stop waiting on something (a thread joined late, a worker) takes longer than the
    start. SIGKILL only after a minute (the hang guard).
    """
    started = time.monotonic()
    code = stop_process(proc, timeout=60.0)
    stop_s = time.monotonic() - started
    assert code == 0, processes.output(proc)
    assert stop_s < start_s, (f'the stop took {stop_s:.2f} s, the start {start_s:.2f} s',
                              processes.output(proc)[-3000:])


def test_discus_launch_starts_both(ros, processes):
    proc, _, start_s = launched(ros, processes, '/launched')
    stopped_in_time(processes, proc, start_s)


def test_discus_launch_single_process(ros, processes, tmp_path):
    """Both nodes in one process: the same names, services and topics; SIGINT stops both."""
    import os
    proc, probe, start_s = launched(ros, processes, '/together', '--single-process')
    names = set(probe.get_node_names_and_namespaces())
    assert {('modal_server', '/together'), ('modal_response', '/together')} <= names
    tasks = f'/proc/{proc.pid}/task'
    children = [open(f'{tasks}/{t}/children').read().split() for t in os.listdir(tasks)]
    assert not any(children), children          # no node subprocess: one process
    stopped_in_time(processes, proc, start_s)
    # A bad model: one line, exit status 2, neither node left.
    missing = tmp_path / 'missing.yaml'
    bad = processes.start('launch', '--single-process', '--ros-args', '-p',
                          f'model_file:={missing}')
    bad.wait(timeout=60.0)
    out = processes.output(bad)
    assert bad.returncode == 2 and 'missing.yaml' in out and 'Traceback' not in out, out


def test_launch_file_and_parameter_file_agree_with_nodes(ros):
    import filecmp
    import importlib.util
    import os
    from conftest import ROOT
    from discus_ros.commands import launch as launch_command
    from discus_ros.nodes.modal_server import ModalServer
    from discus_ros.nodes.response_node import ResponseNode
    spec = importlib.util.spec_from_file_location(
        'discus_launch', os.path.join(ROOT, 'launch', 'discus.launch.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert tuple(module.NODES) == tuple(launch_command.NODES)
    # The installed copy (colcon) or the checkout's file itself.
    assert filecmp.cmp(module.default_params_file(), os.path.join(ROOT, 'config', 'discus.yaml'),
                       shallow=False)
    with open(os.path.join(ROOT, 'setup.py')) as f:
        setup_text = f.read()
    for executable, _ in module.NODES:
        assert f"'{executable} = discus_ros.nodes.{executable}:main'" in setup_text
    with open(os.path.join(ROOT, 'config', 'discus.yaml')) as f:
        params = yaml.safe_load(f)
    nodes = {'modal_server': ModalServer(context=ros.context),
             'modal_response': ResponseNode(context=ros.context,
                                            parameter_overrides=[])}
    try:
        for key, section in params.items():
            node = nodes[key.split('/')[-1]]
            for name, value in section['ros__parameters'].items():
                assert node.has_parameter(name), (key, name)
                assert node.get_parameter(name).value == value, (key, name)
    finally:
        for node in nodes.values():
            node.destroy_node()


def test_1khz_parameter_file_is_accepted_by_the_node(ros):
    """config/response_1khz.yaml: every name a parameter of the node, every value accepted."""
    import os
    from rclpy.parameter import Parameter
    from conftest import ROOT
    from discus_ros.nodes.response_node import ResponseNode
    with open(os.path.join(ROOT, 'config', 'response_1khz.yaml')) as f:
        (key, section), = yaml.safe_load(f).items()
    assert key == '/**/modal_response'
    values = section['ros__parameters']
    node = ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL)] + [
        Parameter(k, value=v) for k, v in values.items()]))
    for name, value in values.items():
        assert node.get_parameter(name).value == value, name
    assert node.count_publishers('interface_loads_array') == 1
    assert node.response.schedule.catch_up == values['output_catch_up']


def test_launch_description_with_stub_launch_packages(monkeypatch):
    """Run generate_launch_description against stand-ins of launch and launch_ros."""
    import importlib.util
    import os
    import sys
    import types
    from conftest import ROOT

    class Recorded:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    stubs = {'launch': {'LaunchDescription': Recorded},
             'launch.actions': {'DeclareLaunchArgument': Recorded},
             'launch.substitutions': {'LaunchConfiguration': Recorded},
             'launch_ros': {}, 'launch_ros.actions': {'Node': Recorded},
             'launch_ros.parameter_descriptions': {'ParameterValue': Recorded}}
    for name, attrs in stubs.items():
        module = types.ModuleType(name)
        module.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location(
        'discus_launch', os.path.join(ROOT, 'launch', 'discus.launch.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    (actions,) = module.generate_launch_description().args
    declared = {a.args[0]: a.kwargs['default_value'] for a in actions[:3]}
    assert declared['autostart'] == 'true' and declared['namespace'] == ''
    assert os.path.isfile(declared['params_file'])
    nodes = actions[3:]
    assert [(n.kwargs['executable'], n.kwargs['name']) for n in nodes] == list(module.NODES)
    for node in nodes:
        params_file, overrides = node.kwargs['parameters']
        assert params_file.args == ('params_file',)
        value = overrides['autostart']
        assert value.args[0].args == ('autostart',) and value.kwargs == {'value_type': bool}
        assert node.kwargs['package'] == 'discus_ros'
        assert node.kwargs['namespace'].args == ('namespace',)


def test_discus_run_arguments():
    import subprocess
    from conftest import discus_command
    from discus_ros.cli import build_parser
    from discus_ros.commands.run import node_argv
    args = build_parser().parse_args(['run', 'response_node', '--ros-args', '-p', 'rate_hz:=5.0'])
    assert node_argv(args) == ['response_node', '--ros-args', '-p', 'rate_hz:=5.0']
    done = subprocess.run(discus_command() + ['run', 'no_such_node'], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and 'no_such_node' in done.stderr


def test_discus_demo_runs_and_stops_cleanly(tmp_path):
    import os
    import subprocess
    from conftest import discus_command
    # Without ROS_LOG_DIR the demo logs to a directory of its own in TMPDIR and removes it.
    env = dict(os.environ, TMPDIR=str(tmp_path))
    env.pop('ROS_LOG_DIR')
    done = subprocess.run(discus_command() + ['demo', EXAMPLE_MODEL, '--duration', '0.2',
                                              '--observe', '0.5', '--modes', '3'],
                          capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    assert not list(tmp_path.glob('discus-demo-log-*'))
    out = done.stdout
    assert 'Solar Wing Bending' in out and "frame 'docking_port'" in out
    lab = next(line for line in out.splitlines() if line.startswith('Lab '))
    assert float(lab.split()[1]) > 100.0        # the impulse reached the Lab interface
    assert 'Both nodes stopped.' in out
    assert 'Docking' not in out                 # the example station has no vehicle


def test_discus_demo_docks_the_rescue_csm():
    """The README main job on Skylab: after the impulse, the Rescue_CSM docks at 0.03 m/s."""
    import subprocess
    from conftest import discus_command
    done = subprocess.run(discus_command() + ['demo', '--duration', '0.1', '--observe', '0.3',
                                              '--modes', '2'],
                          capture_output=True, text=True, timeout=170)
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    line = next(ln for ln in out.splitlines() if ln.startswith(
        'Capture load peak on interface_load_peaks/Rescue_CSM (every 5 ms'))
    peak = float(line.split('|F| ')[1].split()[0])
    after = float(line.split(' N ')[1].split()[0])
    # The same docking from rest offline on the node's 5 ms grid: |F| at every step. The
    # node's peak is the same to rounding (test_ros_load_peaks), printed to 0.1 N.
    from discus_ros.core.model import load_model
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    norms = []

    def sink(model, result):
        if 'Rescue_CSM' in model.interface_names:
            i = model.interface_names.index('Rescue_CSM')
            norms.extend(zip(result.times, np.linalg.norm(result.interface_loads[:, i, :3],
                                                          axis=1)))
    from repo_paths import SKYLAB
    run_scenario(load_model(SKYLAB), scenario_from_dict(
        {'events': [{'time': 1.0, 'dock': 'Rescue_CSM', 'velocity': [-0.03, 0, 0, 0, 0, 0]}]}),
        3.0, 0.005, sink=sink, poses=False)
    t_peak, f_peak = max(norms, key=lambda tf: tf[1])
    assert abs(peak - f_peak) <= 0.05 + 1e-6 * f_peak, (line, f_peak)
    assert abs(after - (t_peak - 1.0)) < 0.0006, (line, t_peak)
    outputs = next(ln for ln in out.splitlines() if ln.startswith('Outputs on '))
    assert ' 0 missing (missed_outputs 0 ' in outputs, outputs
    assert "configuration 'docked: Rescue_CSM" in out and 'Both nodes stopped.' in out
