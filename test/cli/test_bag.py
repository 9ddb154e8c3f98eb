"""
``discus simulate --bag``: the bag read back by an independent reader, against --csv/--json.

The bag is read with the mcap package and mcap-ros2-support's decoder, which parses the
message definitions stored in the file (not rosbags, which wrote it), and compared sample
by sample with the CSV time series (10 significant digits) and the final JSON state of
the same run; rosbags' own reader (:func:`discus_ros.recording.read_bag`) must see the
same messages. The wrench topic is checked against the convention written out by hand.
"""

import csv
import glob
import json
import os
import subprocess
import sys
import types

from discus_ros.cli import main as cli_main
from discus_ros.core.model import load_model
from discus_ros.core.response import (Configuration, configured_station, initial_configuration,
                                      ResponseModel)
from discus_ros.core.scenario import run_scenario, scenario_from_dict
from discus_ros.recording import applied_wrenches, read_bag
import mcap_ros2.decoder  # noqa: F401,I100 - the bag extras are installed by the tests
import numpy as np
import pytest
from repo_paths import EXAMPLE, ROOT, SKYLAB
import rosbags  # noqa: F401,I100 - (never skipped)
import yaml

LAB_FORCE = [120.0, -40.0, 300.0, 0.0, 5.0, 0.0]      # N, N m at docking_port
CORE_TORQUE = [0.0, 0.0, 0.0, 10.0, 0.0, -25.0]       # N m at Core
RTOL = 2e-9                                            # the CSV's 10 significant digits


def mcap_messages(bag):
    """Return [(topic, schema name, log time ns, decoded)] of a bag's MCAP file (mcap)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    files = glob.glob(os.path.join(bag, '*.mcap'))
    assert len(files) == 1, files
    out = []
    with open(files[0], 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False):
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            out.append((channel.topic, schema.name, message.log_time, decoded))
    return out


def stamp_ns(msg):
    """Return a decoded header's stamp in ns."""
    return msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec


def read_csv(path):
    """Return (header, rows as lists of floats or None for empty cells)."""
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(c) if c else None for c in r] for r in rows[1:]]


def wrench_values(msg):
    """Return the 6 components of a decoded WrenchStamped."""
    f, t = msg.wrench.force, msg.wrench.torque
    return [f.x, f.y, f.z, t.x, t.y, t.z]


def check_against_csv(messages, header, rows, pose_names_at):
    """Compare interface loads and poses of the bag with the CSV rows, sample by sample."""
    times = [r[0] for r in rows]
    stamps = [round(t * 1e9) for t in times]
    loads = {}
    poses = []
    for topic, _, log_time, msg in messages:
        if topic.startswith('/interface_loads/'):
            loads.setdefault(topic[len('/interface_loads/'):], []).append(msg)
        elif topic == '/module_poses':
            poses.append(msg)
    children = [c[:-3] for c in header if c.endswith('.fx')]
    assert sorted(loads) == sorted(children)
    for child, msgs in loads.items():
        col = header.index(f'{child}.fx')
        present = [k for k, r in enumerate(rows) if r[col] is not None]
        assert [stamp_ns(m) for m in msgs] == [stamps[k] for k in present], child
        for m, k in zip(msgs, present):
            assert m.header.frame_id == child
            assert wrench_values(m) == pytest.approx(rows[k][col:col + 6], rel=RTOL,
                                                     abs=1e-9)
    assert [stamp_ns(m) for m in poses] == stamps
    for m, row in zip(poses, rows):
        names = pose_names_at(row[0])
        assert len(m.poses) == len(names)
        for name, pose in zip(names, m.poses):
            col = header.index(f'{name}.x')
            p, q = pose.position, pose.orientation
            assert [p.x, p.y, p.z, q.x, q.y, q.z, q.w] == pytest.approx(
                row[col:col + 7], rel=RTOL, abs=1e-12), name
    return loads, poses


def test_constant_wrenches_bag_equals_the_csv_and_json(tmp_path, capsys):
    bag, series = str(tmp_path / 'run'), tmp_path / 'series.csv'
    args = ['simulate', EXAMPLE, '--wrench', 'docking_port=' + ','.join(map(str, LAB_FORCE)),
            '--wrench', 'Core=' + ','.join(map(str, CORE_TORQUE)), '--duration', '0.555',
            '--dt', '0.01', '--damping', '0.02', '--csv', str(series), '--bag', bag, '--json']
    assert cli_main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert sorted(os.listdir(bag)) == ['metadata.yaml', 'run.mcap']
    header, rows = read_csv(series)
    assert [r[0] for r in rows][-2:] == pytest.approx([0.55, 0.555])   # the final sample too

    messages = mcap_messages(bag)
    log_times = [m[2] for m in messages]
    assert log_times == sorted(log_times)                      # written in time order
    for topic, schema, log_time, msg in messages:
        assert log_time == stamp_ns(msg) if hasattr(msg, 'header') else True
    types_ = {topic: schema for topic, schema, _, _ in messages}
    model = ResponseModel(load_model(EXAMPLE), damping_ratio=0.02)
    assert types_ == {
        '/wrench': 'geometry_msgs/msg/WrenchStamped',
        **{f'/interface_loads/{c}': 'geometry_msgs/msg/WrenchStamped'
           for c in model.interface_names},
        '/module_poses': 'geometry_msgs/msg/PoseArray',
        '/modal_state': 'std_msgs/msg/Float64MultiArray'}

    loads, poses = check_against_csv(messages, header, rows, lambda t: model.pose_names)
    assert {m.header.frame_id for m in poses} == {doc['pose_frame']}
    assert stamp_ns(poses[-1]) == round(doc['time'] * 1e9)
    for child, final in doc['interface_loads'].items():
        assert wrench_values(loads[child][-1]) == pytest.approx(
            final['force'] + final['torque'], rel=1e-12, abs=1e-12)
    for name, pose in zip(model.pose_names, poses[-1].poses):
        final = doc['poses'][name]
        p, q = pose.position, pose.orientation
        assert [p.x, p.y, p.z, q.x, q.y, q.z, q.w] == pytest.approx(
            final['position'] + final['orientation'], rel=1e-12, abs=1e-15)

    # The wrenches applied: one message per frame at t = 0 (constant to the end).
    wrenches = [(t, m.header.frame_id, wrench_values(m))
                for topic, _, t, m in messages if topic == '/wrench']
    assert sorted(wrenches) == [(0, 'Core', CORE_TORQUE), (0, 'docking_port', LAB_FORCE)]

    # modal_state: one per sample (as the poses), the last the final state of the core's run.
    states = [(t, m) for topic, _, t, m in messages if topic == '/modal_state']
    pose_times = [t for topic, _, t, m in messages if topic == '/module_poses']
    assert [t for t, _ in states] == pose_times
    assert states[-1][0] == round(doc['time'] * 1e9)
    states = states[-1:]
    station = load_model(EXAMPLE)
    scenario = scenario_from_dict({'events': [
        {'time': 0.0, 'wrench': {'frame': 'docking_port', 'value': LAB_FORCE}},
        {'time': 0.0, 'wrench': {'frame': 'Core', 'value': CORE_TORQUE}}]})
    sim = run_scenario(station, scenario, 0.555, 0.01, {'damping_ratio': 0.02}).simulator
    layout = states[0][1].layout
    assert [(d.label, d.size, d.stride) for d in layout.dim] == [
        ('state', sim.modal_state.size, sim.modal_state.size)]
    assert layout.data_offset == 0
    assert list(states[0][1].data) == pytest.approx(sim.modal_state.tolist(), rel=1e-12,
                                                    abs=1e-300)

    # rosbags' reader (which replay uses) sees the same messages.
    again = read_bag(bag)
    assert {t: len(v) for t, v in again.items()} == {
        t: sum(1 for m in messages if m[0] == t) for t in types_}
    meta = yaml.safe_load(open(os.path.join(bag, 'metadata.yaml')))['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap' and meta['message_count'] == len(messages)


def write(tmp_path, name, data):
    """Write a YAML (dict) or text file into ``tmp_path``; return its path."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data) if isinstance(data, dict) else data)
    return str(path)


def test_docking_registers_the_vehicle_topic_and_undocking_stops_its_wrench(tmp_path):
    scenario = write(tmp_path, 'visit.yaml', {'events': [
        {'time': 0.5, 'dock': 'Rescue_CSM', 'velocity': [-0.03, 0, 0, 0, 0, 0]},
        {'time': 0.6, 'wrench': {'frame': 'Rescue_CSM', 'value': [200, 0, 0, 0, 0, 0]}},
        {'time': 1.0, 'undock': 'Rescue_CSM'}]})
    bag, series = str(tmp_path / 'visit'), str(tmp_path / 'visit.csv')
    assert cli_main(['simulate', SKYLAB, '--scenario', scenario, '--duration', '1.2',
                     '--dt', '0.05', '--csv', series, '--bag', bag]) == 0
    header, rows = read_csv(series)
    messages = mcap_messages(bag)
    station = load_model(SKYLAB)
    alone = ResponseModel(station).pose_names
    conf = initial_configuration(station)
    docked = ResponseModel(configured_station(
        station, Configuration(('Rescue_CSM',), conf.angles))).pose_names
    assert len(docked) > len(alone)

    def pose_names_at(t):
        return docked if 0.5 < t <= 1.0 + 1e-9 else alone      # docked over (0.5, 1.0]

    loads, poses = check_against_csv(messages, header, rows, pose_names_at)
    csm = [round(stamp_ns(m) * 1e-9, 6) for m in loads['Rescue_CSM']]
    assert csm[0] == 0.55 and csm[-1] == 1.0                    # registered when it docks
    wrenches = [(round(t * 1e-9, 6), m.header.frame_id, wrench_values(m))
                for topic, _, t, m in messages if topic == '/wrench']
    assert wrenches == [(0.6, 'Rescue_CSM', [200.0, 0, 0, 0, 0, 0]),
                        (1.0, 'Rescue_CSM', [0.0] * 6)]        # stopped by the undocking


def test_wrench_topic_convention():
    history = (np.array([0.1, 0.2, 0.4]), np.array([[1.0] * 6, [1.0] * 6, [3.0] * 6]))
    events = [
        types.SimpleNamespace(index=0, time=0.0, action='wrench', target='A',
                              value=np.ones(6), history=None, until=0.5),
        types.SimpleNamespace(index=1, time=0.3, action='wrench', target='B', value=None,
                              history=history, until=None),
        types.SimpleNamespace(index=2, time=0.5, action='wrench', target='A',
                              value=2 * np.ones(6), history=None, until=None),
        types.SimpleNamespace(index=3, time=1.0, action='wrench', target='A',
                              value=np.zeros(6), history=None, until=None),
        types.SimpleNamespace(index=4, time=0.2, action='dock', target='V', value=np.zeros(6),
                              history=None, until=None),
        types.SimpleNamespace(index=5, time=0.4, action='wrench', target='V_port',
                              value=5 * np.ones(6), history=None, until=2.0),
        types.SimpleNamespace(index=6, time=0.8, action='undock', target='V', value=None,
                              history=None, until=None),
        types.SimpleNamespace(index=7, time=3.0, action='wrench', target='C',
                              value=np.ones(6), history=None, until=None),
    ]
    station = types.SimpleNamespace(
        vehicles=[types.SimpleNamespace(name='V')],
        vehicle_load_points=[types.SimpleNamespace(name='V_port', parent='V')])
    got = [(t, f, v.tolist()) for t, f, v in applied_wrenches(
        types.SimpleNamespace(events=events), 2.0, station)]
    z, one = [0.0] * 6, [1.0] * 6
    assert got == [
        (0.0, 'A', one),                  # a pulse: its start ...
        (0.3, 'B', z),                    # a history starting after its event: zero first
        (0.4, 'B', one),                  # its samples (the equal second one left out)
        (0.4, 'V_port', [5.0] * 6),
        (0.5, 'A', [2.0] * 6),            # ... replaced at its end: no zero in between
        (0.7, 'B', z),                    # the history's end: its last sample never acts
        (0.8, 'V_port', z),               # stopped by the undocking of V
        (1.0, 'A', z),                    # a zero wrench event
    ]                                     # C starts after the duration: none


def discus(*args):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120,
                          env=dict(os.environ))


def test_existing_directory_refused_unless_overwrite_of_a_bag(tmp_path):
    run = ['simulate', EXAMPLE, '--wrench', 'Core=1,0,0,0,0,0', '--duration', '0.05', '--bag']
    other = tmp_path / 'notes'
    other.mkdir()
    (other / 'notes.txt').write_text('keep me')
    for extra in ([], ['--overwrite']):
        proc = discus(*run, other, *extra)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert lines[0].startswith(f'discus: error: --bag {other}: ')
    assert (other / 'notes.txt').read_text() == 'keep me'

    empty = tmp_path / 'empty'
    empty.mkdir()
    assert cli_main([*run, str(empty)]) == 0 and (empty / 'metadata.yaml').exists()
    proc = discus(*run, empty)
    assert proc.returncode == 2 and 'not empty (--overwrite replaces a bag)' in proc.stderr
    first = (empty / 'metadata.yaml').stat().st_mtime_ns
    assert cli_main([*run, str(empty), '--overwrite', '--duration', '0.1']) == 0
    assert sorted(os.listdir(empty)) == ['empty.mcap', 'metadata.yaml']
    assert (empty / 'metadata.yaml').stat().st_mtime_ns >= first
    assert len(read_bag(empty)['/module_poses']) == 10


def test_failed_run_leaves_no_bag(tmp_path, capsys):
    scenario = write(tmp_path, 'early.yaml', {'events': [
        {'time': 0.1, 'wrench': {'frame': 'Rescue_CSM', 'value': [1, 0, 0, 0, 0, 0]}},
        {'time': 0.5, 'dock': 'Rescue_CSM'}]})
    bag = tmp_path / 'bag'
    assert cli_main(['simulate', SKYLAB, '--scenario', scenario, '--duration', '1',
                     '--bag', str(bag)]) == 2
    assert 'no such frame in this configuration' in capsys.readouterr().err
    assert not bag.exists()


def test_missing_rosbags_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, 'rosbags', None)
    assert cli_main(['simulate', EXAMPLE, '--duration', '0.1', '--bag',
                     str(tmp_path / 'b')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['discus: error: recording a bag needs the rosbags package: pip install '
                   "rosbags (or the package's extra: pip install .[bag])"]
    assert not (tmp_path / 'b').exists()


def test_recording_imports_neither_ros_nor_rosbags_until_used():
    code = ('import sys, discus_ros.recording, discus_ros.commands.replay, '
            'discus_ros.commands.simulate; '
            'print(sorted(m for m in ("rclpy", "rosbags", "mcap") if m in sys.modules))')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60, env=dict(os.environ))
    assert proc.returncode == 0 and proc.stdout.strip() == '[]', proc.stderr


def test_linear_history_is_written_at_every_step_with_exact_impulses():
    """A ramp recorded as a publisher at the run's rate: mid-step values, the impulse exact."""
    ramp = (np.array([0.0, 1.0]), np.array([[0.0] * 6, [10.0, 0, 0, 0, 0, -4.0]]))
    events = [types.SimpleNamespace(index=0, time=0.25, action='wrench', target='A', value=None,
                                    history=ramp, until=None, interpolation='linear')]
    got = applied_wrenches(types.SimpleNamespace(events=events), 2.0, dt=0.1)
    times = [t for t, _, _ in got]
    # Grid times inside [0.25, 1.25] and the history's ends; a zero when it stops.
    np.testing.assert_allclose(times, [0.25] + [0.3 + 0.1 * k for k in range(10)] + [1.25])
    for (t0, _, value), (t1, _, _) in zip(got[:-1], got[1:]):
        mid = 0.5 * (t0 + t1) - 0.25                 # the ramp's time at the interval middle
        np.testing.assert_allclose(value, [10.0 * mid, 0, 0, 0, 0, -4.0 * mid], atol=1e-12)
    assert got[-1][2].tolist() == [0.0] * 6
    # Held piecewise, the messages carry the ramp's impulse exactly (10 N x 1 s / 2).
    impulse = sum((t1 - t0) * v for (t0, _, v), (t1, _, _) in zip(got[:-1], got[1:]))
    np.testing.assert_allclose(impulse, [5.0, 0, 0, 0, 0, -2.0], rtol=1e-12)
    # Without the step: the samples only, and replayed message by message (the held
    # approximation) this ramp of two samples would be no force at all.
    coarse = applied_wrenches(types.SimpleNamespace(events=events), 2.0)
    assert [(t, v.tolist()) for t, _, v in coarse] == [(0.25, [0.0] * 6)]
