"""
``discus call``, ``discus echo``, ``discus pub``, ``discus topics`` against real nodes.

The nodes run as ``discus run`` subprocesses and so do the tools (as a user types them);
every wait polls a condition with a timeout. References: the core's modes of the model file
(``solve_modes``), and for the loads the closed form of response_reference.py: a force
through the station's centre of mass accelerates it rigidly, and every interface carries the
inertial load of its outboard subtree (written from the model file alone).
"""

import json
import subprocess
import sys

from conftest import Collector, discus_command, EXAMPLE_MODEL, wait_for
import numpy as np
import pytest
from response_reference import closed_form_loads, FORCE
import yaml


def discus(*args, timeout=60.0):
    """Run ``discus ARGS`` to its end; return the CompletedProcess (text)."""
    return subprocess.run(discus_command() + [str(a) for a in args], capture_output=True,
                          text=True, timeout=timeout)


def core_modes():
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    return solve_modes(load_model(EXAMPLE_MODEL))


@pytest.fixture
def modal_server(processes):
    proc = processes.start('run', 'modal_server', '--ros-args', '-p',
                           f'model_file:={EXAMPLE_MODEL}')
    return proc


def test_call_get_modes_is_the_cores_modes(modal_server, processes):
    result = core_modes()
    proc = discus('call', 'get_modes', '--json', '--timeout', 30)
    assert proc.returncode == 0, proc.stderr + processes.output(modal_server)
    assert json.loads(proc.stdout) == json.loads(json.dumps(result.to_dict()))
    # The readable form: one row per mode, frequency to 4 decimals, the description.
    proc = discus('call', 'get_modes', '--timeout', 30)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().split('\n')
    assert lines[0] == (f'Example station: {result.system.dof} DOF, 6 rigid-body modes, '
                        f'{result.count} elastic modes (get_modes)')
    rows = lines[3:]
    assert len(rows) == result.count
    for row, d in zip(rows, result.descriptions()):
        number, freq, rest = row.split(None, 2)
        assert int(number) == d.mode and float(freq) == pytest.approx(d.frequency_hz, abs=5e-5)
        assert rest.startswith(d.description)
    # Another Trigger service of the node: its success and message.
    proc = discus('call', 'reload_model', '--timeout', 30)
    assert proc.returncode == 0 and proc.stdout.startswith('success: true'), proc.stdout


def test_echo_once_of_a_latched_topic(modal_server):
    # The server publishes mode_frequencies once (transient local); echo joins later.
    assert discus('call', 'get_modes', '--json', '--timeout', 30).returncode == 0
    proc = discus('echo', 'mode_frequencies', '--once', '--timeout', 30)
    assert proc.returncode == 0, proc.stderr
    text, rest = proc.stdout.split('---\n', 1)
    assert rest == ''
    msg = yaml.safe_load(text)
    assert msg['layout']['dim'][0]['label'] == 'mode'
    # repr-exact floats: the YAML values are the published float64 values.
    np.testing.assert_array_equal(msg['data'], core_modes().frequencies_hz)


def test_topics_lists_the_nodes_topics_and_types(modal_server, processes):
    processes.start('run', 'response_node', '--ros-args', '-p', f'model_file:={EXAMPLE_MODEL}')
    expected = {'/mode_frequencies': 'std_msgs/msg/Float64MultiArray',
                '/mode_shapes': 'std_msgs/msg/Float64MultiArray',
                '/interface_loads/Lab': 'geometry_msgs/msg/WrenchStamped',
                '/interface_loads/WingB': 'geometry_msgs/msg/WrenchStamped',
                '/module_poses': 'geometry_msgs/msg/PoseArray',
                '/wrench': 'geometry_msgs/msg/WrenchStamped',
                '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}

    def listed():
        proc = discus('topics', '--timeout', 10)
        assert proc.returncode == 0, proc.stderr
        return dict(line.split(' ', 1) for line in proc.stdout.strip().split('\n'))

    # A node discovered late is listed by the next call: poll.
    found = {}
    assert wait_for(lambda: found.update(listed()) or all(
        n in found for n in expected), 60.0, interval=0.5), found
    for name, kind in expected.items():
        assert found[name] == f'[{kind}]'


def test_pub_wrench_moves_the_interface_loads(ros, processes):
    """A force through the centre of mass at the Core: the loads are the outboard inertia."""
    from geometry_msgs.msg import WrenchStamped

    from discus_ros.ros.convert import stamp_nanoseconds, wrench_from_message
    applied, expected, _ = closed_form_loads(EXAMPLE_MODEL, FORCE)
    node = processes.start('run', 'response_node', '--ros-args', '-p',
                           f'model_file:={EXAMPLE_MODEL}', '-p', 'damping_ratio:=0.5', '-p',
                           'publish_rate_hz:=20.0')
    probe = ros.node('probe')
    loads = {c: Collector(probe, WrenchStamped, f'interface_loads/{c}', 100) for c in expected}
    wrenches = Collector(probe, WrenchStamped, 'wrench', 100)
    assert wait_for(lambda: all(c.count() for c in loads.values()), 30.0), \
        processes.output(node)
    values = ','.join(f'{v:.17g}' for v in applied)
    # One message (acknowledged): the node holds it for wrench_timeout_s and the loads move.
    start = max(stamp_nanoseconds(c.last().header.stamp) for c in loads.values())
    proc = discus('pub', 'wrench', 'Core', values, '--wait-subscribers', 2, '--timeout', 30)
    assert proc.returncode == 0 and proc.stdout.strip() == \
        'published 1 wrench at Core on /wrench', proc.stderr
    lab = loads['Lab']
    assert wait_for(lambda: any(stamp_nanoseconds(m.header.stamp) > start and
                                abs(m.wrench.force.x) > 0.1 * abs(expected['Lab'][0])
                                for m in lab.received()), 10.0)
    # At 20 Hz for 7 s: the transient decays (damping 0.5, slowest mode 0.5 Hz: e^-1.57 t)
    # and the loads settle to the closed form.
    proc = discus('pub', 'wrench', 'Core', values, '--rate', 20, '--for', 7,
                  '--wait-subscribers', 2, '--timeout', 30)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == 'published 140 wrenches at Core on /wrench'
    # The window: from 5.5 s after the first message of the 7 s stream to its last one (the
    # stamps of the wrenches as published, recorded by the probe).
    assert wait_for(lambda: wrenches.count() >= 141, 10.0), wrenches.count()
    stream = [stamp_nanoseconds(m.header.stamp) for m in wrenches.received()[-140:]]
    first, last = stream[0], stream[-1]
    assert 6.5e9 < last - first < 7.5e9
    scale = np.linalg.norm(FORCE)
    for child, want in expected.items():
        near = [wrench_from_message(m)[1] for m in loads[child].received()
                if first + 5.5e9 <= stamp_nanoseconds(m.header.stamp) <= last]
        assert len(near) >= 15, (child, len(near))          # 20 Hz outputs over 1.5 s
        # Measured: 3e-7 |F| (forces) and 2.2e-6 |F| (torques, N m), the rest of the
        # transient (e^-1.57 t from 5.5 s); bounds 30x and 45x above.
        for got in near:
            np.testing.assert_allclose(got[:3], want[:3], atol=1e-5 * scale, err_msg=child)
            np.testing.assert_allclose(got[3:], want[3:], atol=1e-4 * scale, err_msg=child)
    assert abs(expected['Lab'][0]) > 10.0          # not vacuous: the sign and size count


def test_missing_service_topic_subscriber_exit_1_with_one_line():
    for args, message in (
            (['call', 'get_modes', '--timeout', 1, '--ros-args', '-r', '__ns:=/nobody'],
             'no service /nobody/get_modes within 1 s'),
            (['echo', 'nothing_here', '--once', '--timeout', 1],
             'no topic /nothing_here within 1 s'),
            (['pub', 'wrench', 'Core', '1,0,0,0,0,0', '--topic', 'nobody_listens',
              '--timeout', 1], 'no subscriber on /nobody_listens within 1 s')):
        proc = discus(*args)
        assert proc.returncode == 1, (args, proc.stderr)
        assert proc.stderr.count('\n') == 1 and message in proc.stderr, proc.stderr
        assert proc.stdout == ''


@pytest.mark.parametrize('args, message', [
    (['pub', 'wrench', 'Core', '1,2'], 'expected 6 comma-separated numbers'),
    (['pub', 'wrench', 'Core', '1,2,3,4,5,x'], "pub wrench Core: expected a number, got 'x'"),
    (['pub', 'wrench', 'Core', '0,0,0,0,0,nan'], 'not a finite number'),
    (['pub', 'wrench', 'Core', '0,0,0,0,0,0', '--for', '2'], '--for S needs --rate HZ'),
    (['pub', 'wrench', 'Core', '0,0,0,0,0,0', '--rate', '1e6'], 'at most 2000 Hz'),
    (['echo', 'x', '--once', '--count', '2'], '--once or --count N, not both'),
], ids=['count', 'number', 'nan', 'for-alone', 'rate', 'once-count'])
def test_bad_input_is_one_line_and_status_2(args, message, capsys):
    from discus_ros.cli import main
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err, err


def test_the_cli_imports_no_rclpy_for_other_commands():
    code = ('import sys\nfrom discus_ros.cli import build_parser\nbuild_parser()\n'
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', "
            "'geometry_msgs', 'std_srvs', 'std_msgs'))\nassert not bad, bad\n")
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
