"""
``discus plot history`` and ``discus plot scenario``: the series drawn are the file's numbers.

A run of the example station with a vehicle (``Cargo``) that docks at 0.5 s and undocks at
1.2 s under a constant wrench is written by ``discus simulate`` as CSV, bag and JSON. The
series :func:`discus_ros.history.select` extracts (and the picture's lines hold) are
compared with the CSV read by the ``csv`` module, with the bag read by mcap and
mcap-ros2-support's decoder (not rosbags, which the reader uses), and the marks with the
JSON's events; ``plot scenario``'s series with the ``--csv`` of the same scenario.
"""

import copy
import csv
import glob
import json
import os

from conftest import EXAMPLE_MODEL, simulate_files
from discus_ros.cli import main as cli_main
import numpy as np
import pytest
import yaml

import mcap_ros2.decoder  # noqa: F401,I100 - the bag extras are installed by the tests

DT = 0.01
CARGO = {
    'name': 'Cargo', 'group': 'Cargo Vehicle', 'parent': 'Lab', 'mass': 3000.0,
    'center_of_mass': [2.5, 0.0, 0.2], 'inertia': [4000.0, 30000.0, 31000.0, 0.0, 0.0, 0.0],
    'interface': {'position': [8.0, 0.0, 0.0], 'stiffness': [4.0e7, 3.0e7, 3.0e7, 6.0e7,
                                                             2.0e7, 2.0e7]},
}


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """Write the model and scenario, run discus simulate once; return the paths."""
    with open(EXAMPLE_MODEL) as fh:
        doc = yaml.safe_load(fh)
    doc['vehicles'] = [copy.deepcopy(CARGO)]
    return simulate_files(tmp_path_factory.mktemp('history'), doc, [
        {'time': 0.0, 'wrench': {'frame': 'docking_port', 'value': [300.0, 0, 40.0, 0, 0, 5.0]}},
        {'time': 0.5, 'dock': 'Cargo', 'velocity': [-0.02, 0, 0, 0, 0, 0]},
        {'time': 1.2, 'undock': 'Cargo'},
    ], DT)


def csv_columns(path):
    """Return header -> list of cells (str) of a CSV file (the csv module)."""
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return {name: [row[k] for row in rows[1:]] for k, name in enumerate(rows[0])}


def test_csv_series_are_the_files_numbers(run):
    from discus_ros.history import read_history, select
    columns = csv_columns(run['csv'])
    history = read_history([str(run['csv'])])
    picked = select(history, ['Cargo.fx', 'Lab.mz', 'WingA/tip.z', 'rigid_x'])
    assert [name for name, _, _ in picked] == ['Cargo.fx', 'Lab.tz', 'WingA/tip.z', 'rigid_x']
    for name, times, values in picked:
        cells = columns[name]
        keep = [k for k, c in enumerate(cells) if c != '']
        assert list(times) == [float(columns['time'][k]) for k in keep]
        assert list(values) == [float(cells[k]) for k in keep]
    # The vehicle's loads exist only while docked: 0.5 s to 1.2 s.
    cargo_times = picked[0][1]
    assert 0.5 <= cargo_times[0] <= 0.5 + DT and 1.2 - DT <= cargo_times[-1] <= 1.2
    # A time range keeps the samples inside it.
    ranged = select(history, ['Lab.fx'], 0.25, 0.75)[0][1]
    assert ranged[0] >= 0.25 and ranged[-1] <= 0.75
    assert len(ranged) == sum(0.25 <= float(t) <= 0.75 for t in columns['time'])


def test_marks_inferred_from_the_csv_and_exact_from_the_json(run):
    from discus_ros.history import read_history
    inferred = read_history([str(run['csv'])]).marks
    assert [(m.action, m.target, m.exact) for m in inferred] == [
        ('dock', 'Cargo', False), ('undock', 'Cargo', False)]
    # Each within one sample after the change.
    assert 0.5 <= inferred[0].time_s <= 0.5 + DT + 1e-12
    assert 1.2 <= inferred[1].time_s <= 1.2 + DT + 1e-12
    events = json.loads(run['json'].read_text())['events']
    changes = [(e['time_s'], e['action'], e['target']) for e in events
               if e['action'] in ('dock', 'undock')]
    exact = read_history([str(run['csv']), str(run['json'])]).marks
    assert [(m.time_s, m.action, m.target) for m in exact] == changes == [
        (0.5, 'dock', 'Cargo'), (1.2, 'undock', 'Cargo')]
    assert all(m.exact for m in exact)


def test_bag_series_are_the_bags_numbers(run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from discus_ros.history import read_history, select
    history = read_history([str(run['bag'])])
    files = glob.glob(os.path.join(run['bag'], '*.mcap'))
    loads, poses = [], []
    with open(files[0], 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            if channel.topic == '/modal_state':
                continue
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            if channel.topic == '/interface_loads/Cargo':
                loads.append((t, msg.wrench.torque.z))
            elif channel.topic == '/module_poses':
                poses.append((t, msg.poses[2].position.z))
    (_, t_load, v_load), (_, t_pose, v_pose) = select(history, ['Cargo.mz',
                                                                'module_poses[2].z'])
    np.testing.assert_array_equal(t_load, [t for t, _ in loads])
    np.testing.assert_array_equal(v_load, [v for _, v in loads])
    np.testing.assert_array_equal(t_pose, [t for t, _ in poses])
    np.testing.assert_array_equal(v_pose, [v for _, v in poses])
    # The same run as the CSV, to its 10 significant digits.
    from_csv = select(read_history([str(run['csv'])]), ['Cargo.tz'])[0]
    np.testing.assert_allclose(t_load, from_csv[1], rtol=1e-12)
    np.testing.assert_allclose(v_load, from_csv[2], rtol=2e-9,
                               atol=2e-9 * np.max(np.abs(from_csv[2])))
    assert [(m.action, m.target) for m in history.marks] == [('dock', 'Cargo'),
                                                             ('undock', 'Cargo')]
    # The applied wrench is held between its messages.
    assert 'wrench:docking_port.fx' in history.held


def test_picture_written_and_its_lines_hold_the_series(run, tmp_path, capsys, saved_figures):
    from matplotlib import image

    from discus_ros.history import read_history, select
    figures = saved_figures
    out = tmp_path / 'history.png'
    assert cli_main(['plot', 'history', str(run['csv']), str(run['json']), '--series',
                     'Cargo.fx,Lab.fz,Lab.mz', '--from', '0.2', '-o', str(out)]) == 0
    text = capsys.readouterr().out
    assert text.strip().split('\n')[-1] == f'wrote {out}'
    assert '0.5000 s  dock Cargo' in text and '1.2000 s  undock Cargo' in text
    pixels = image.imread(str(out))
    assert pixels.shape[:2] == (900, 1200) and float(np.std(pixels[..., :3])) > 0.05
    fig = figures[-1]
    history = read_history([str(run['csv'])])
    for name, times, values in select(history, ['Cargo.fx', 'Lab.fz', 'Lab.tz'], 0.2):
        line = fig.discus_lines[name]
        np.testing.assert_array_equal(line.get_xdata(), times)
        np.testing.assert_allclose(np.asarray(line.get_ydata()) * fig.discus_factors[name],
                                   values, rtol=1e-15)
    # Without --series: the largest interface loads (forces and torques).
    assert cli_main(['plot', 'history', str(run['bag']), '-o', str(tmp_path / 'b.png')]) == 0
    drawn = set(figures[-1].discus_lines)
    assert 'Cargo.fx' in drawn and all('.' in n for n in drawn)


def test_plot_scenario_draws_the_runs_series(run, tmp_path, capsys, saved_figures):
    from discus_ros.history import read_history, select
    figures = saved_figures
    out = tmp_path / 'scenario.png'
    assert cli_main(['plot', 'scenario', str(run['scenario']), str(run['model']),
                     '--duration', '2', '--dt', str(DT), '--series', 'Cargo.fx,WingA.tz',
                     '-o', str(out)]) == 0
    assert capsys.readouterr().out.strip().split('\n')[-1] == f'wrote {out}'
    fig = figures[-1]
    from_csv = select(read_history([str(run['csv'])]), ['Cargo.fx', 'WingA.tz'])
    for name, times, values in from_csv:
        line = fig.discus_lines[name]
        np.testing.assert_allclose(line.get_xdata(), times, rtol=1e-12)
        scale = np.max(np.abs(values))
        np.testing.assert_allclose(np.asarray(line.get_ydata()) * fig.discus_factors[name],
                                   values, rtol=2e-9, atol=2e-9 * scale)
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('args, message', [
    (['history', '{csv}', '--series', 'Cargo.fx,Nope.fx'],
     "{csv}: no series 'Nope.fx' (available: loads Lab, Arm, Cargo, WingA, WingB (.fx .fy"),
    (['history', '{json}'], 'holds the final state and the changes, not a time series'),
    (['history', '{csv}', '--from', '2', '--to', '1'], '--from 2 s must be before --to 1 s'),
    (['history', '{csv}', '--mode', '1'], 'plot history: --mode draw modes'),
    (['history', '{model}'], 'not a discus simulate --csv file (its first column is '),
    (['history'], "plot history: give the run's --csv file"),
    (['scenario', '{scenario}', '{model}', '--dt', '0'], '--dt: must be > 0'),
    (['scenario'], 'plot scenario: expected SCENARIO [MODEL]'),
], ids=['unknown-series', 'json-alone', 'range', 'mode-option', 'not-csv', 'no-file', 'dt',
        'no-scenario'])
def test_errors_are_one_line_with_status_2(run, args, message, tmp_path, capsys):
    fill = {k: str(v) for k, v in run.items()}
    argv = ['plot'] + [a.format(**fill) for a in args] + ['-o', str(tmp_path / 'x.png')]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message.format(**fill) in err, err
    assert not (tmp_path / 'x.png').exists()


def test_an_unknown_series_line_lists_at_most_twenty_other_names():
    # 408 internal-load columns of a CSV would make a line of 15 kB: the first 20, then a count.
    from discus_ros.history import available_text
    names = ['rigid_x'] + [f'outboard.CBAR{k}_AF' for k in range(408)]
    text = available_text(names)
    assert text.startswith('rigid_x, outboard.CBAR0_AF, ') and text.endswith(', ... (389 more)')
    assert 'outboard.CBAR18_AF' in text and 'outboard.CBAR19_AF' not in text
