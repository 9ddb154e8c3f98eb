"""
``discus plant`` and ``discus bode``: the files they write against the core's plant.

The exported matrices and names are read back (numpy, scipy.io, json) and
compared with :func:`discus_ros.core.plant.plant` built in the test with the
same options; bode's numbers (``--csv``) with the core's frequency response.
Bad input is one line on stderr and exit status 2 (subprocess, as a user runs it).
"""

import csv
import json
import os
import subprocess
import sys

from discus_ros.cli import main as cli_main
from discus_ros.core.model import load_model
from discus_ros.core.plant import plant
import numpy as np
import pytest
from repo_paths import EXAMPLE, ROOT, SKYLAB
import scipy.io

WRENCH = ['fx', 'fy', 'fz', 'mx', 'my', 'mz']


@pytest.fixture(scope='module')
def station():
    return load_model(EXAMPLE)


def discus(*args):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120,
                          env=dict(os.environ))


def test_npz_export_equals_the_core_plant(station, tmp_path, capsys):
    out = tmp_path / 'plant.npz'
    assert cli_main(['plant', EXAMPLE, '--input', 'docking_port', '--input', 'Core:mz',
                     '--output', 'load:Lab', '--output', 'pose:WingA/tip:rx,rz',
                     '--output', 'velocity:Arm:wz', '--damping', '0.01', '--modes', '6',
                     '-o', str(out)]) == 0
    line = capsys.readouterr().out
    assert '24 states (6 zero-frequency and 6 elastic modes), 7 inputs, 9 outputs, continuous' \
        in line
    data = np.load(out)
    p = plant(station, ['docking_port', 'Core:mz'],
              ['load:Lab', 'pose:WingA/tip:rx,rz', 'velocity:Arm:wz'], damping_ratio=0.01,
              max_modes=6)
    for key in 'ABCD':
        assert np.array_equal(data[key], getattr(p, key)), key
    # --input P alone: all six components in the wrench order; load:S1 likewise.
    assert list(data['input_names']) == [f'docking_port.{c}' for c in WRENCH] + ['Core.mz']
    assert list(data['output_names'][:6]) == [f'load:Lab.{c}' for c in WRENCH]
    assert list(data['output_names'][6:]) == ['pose:WingA/tip.rx', 'pose:WingA/tip.rz',
                                              'velocity:Arm.wz']
    assert list(data['state_names']) == list(p.state_names)
    assert float(data['dt']) == 0.0 and bool(data['inertial_poses'])
    assert np.array_equal(data['frequencies_hz'], p.frequencies_hz)
    assert np.array_equal(data['modal_input'], p.modal_input)
    assert str(data['model']) == station.name and str(data['pose_reference']) == 'primary'


def test_mat_and_json_exports(station, tmp_path, capsys):
    args = ['plant', EXAMPLE, '--input', 'WingA/tip:fz', '--output', 'acceleration:Lab',
            '--flex-only', '--pose-reference', 'mean_axes', '--discrete', '0.02']
    p = plant(station, ['WingA/tip:fz'], ['acceleration:Lab'], rigid_body=False,
              pose_reference='mean_axes', dt=0.02)
    assert cli_main(args + ['-o', str(tmp_path / 'plant.mat')]) == 0
    mat = scipy.io.loadmat(tmp_path / 'plant.mat')
    for key in 'ABCD':
        assert np.array_equal(mat[key], getattr(p, key)), key
    assert float(mat['dt'][0, 0]) == 0.02
    assert [str(c[0]) for c in mat['output_names'][:, 0]] == list(p.output_names)
    assert [str(c[0]) for c in mat['state_names'][:, 0]] == list(p.state_names)
    assert p.state_names[0] == 'q1'              # flex-only: no rigid-body states
    assert cli_main(args + ['-o', str(tmp_path / 'plant.json')]) == 0
    doc = json.loads((tmp_path / 'plant.json').read_text())
    assert doc['dt'] == 0.02 and doc['inertial_poses'] is False
    assert np.array_equal(np.array(doc['A']), p.A) and np.array_equal(np.array(doc['D']), p.D)
    assert doc['input_names'] == ['WingA/tip.fz']
    assert doc['output_names'] == ['acceleration:Lab.' + c for c in
                                   ('ax', 'ay', 'az', 'alpha_x', 'alpha_y', 'alpha_z')]
    assert len(doc['mode_descriptions']) == len(doc['frequencies_hz']) == p.mode_count
    capsys.readouterr()


def test_bode_csv_and_pictures(station, tmp_path, capsys):
    png, svg, table = tmp_path / 'b.png', tmp_path / 'b.svg', tmp_path / 'b.csv'
    args = ['bode', EXAMPLE, '--input', 'Core:mx', '--input', 'Core:fz', '--output',
            'pose:WingA/tip:z', '--output', 'load:WingA:mx', '--fmin', '0.1', '--fmax', '20',
            '--points', '200']
    assert cli_main(args + ['-o', str(png), '--csv', str(table)]) == 0
    text = capsys.readouterr().out
    assert 'modes marked:' in text and 'Solar Wing Bending' in text
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert cli_main(args + ['-o', str(svg)]) == 0
    assert b'<svg' in svg.read_bytes()[:1000]
    with open(table) as fh:
        rows = list(csv.reader(fh))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    assert header[0] == 'frequency_hz' and len(header) == 1 + 2 * 2 * 2
    assert header[1:3] == ['pose:WingA/tip.z <- Core.mx magnitude',
                           'pose:WingA/tip.z <- Core.mx phase_deg']
    f = values[:, 0]
    assert f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(20.0) and len(f) > 200
    p = plant(station, ['Core:mx', 'Core:fz'], ['pose:WingA/tip:z', 'load:WingA:mx'])
    resp = p.frequency_response(f)
    got = values[:, 1::2].reshape(len(f), 2, 2)
    assert np.allclose(got, resp.magnitude, rtol=1e-8, atol=0)
    assert np.allclose(values[:, 2::2].reshape(len(f), 2, 2), resp.phase_deg, rtol=0,
                       atol=1e-6)
    # The grid holds every mode in range: the resonant peaks are sampled.
    elastic = p.frequencies_hz[(p.frequencies_hz > 0.1) & (p.frequencies_hz < 20)]
    assert all(np.min(np.abs(f - fm)) < 1e-9 * fm for fm in elastic)


def test_skylab_bode_marks_the_atm_modes(tmp_path):
    proc = discus('bode', SKYLAB, '--input', 'OWS:mx', '--output', 'pose:ATM:rx', '--output',
                  'load:ATM:mx', '--points', '300', '--csv', tmp_path / 'sk.csv')
    assert proc.returncode == 0, proc.stderr
    assert 'ATM Solar Array Bending' in proc.stdout and 'ATM Rotation' in proc.stdout


@pytest.mark.parametrize('args, message', [
    (['plant', EXAMPLE, '--input', 'Nowhere', '--output', 'load:Lab', '-o', 'x.npz'],
     "input 'Nowhere': unknown frame"),
    (['plant', EXAMPLE, '--input', 'Core', '--output', 'load:Core', '-o', 'x.npz'],
     'output load:Core: unknown interface child'),
    (['plant', EXAMPLE, '--output', 'load:Lab', '-o', 'x.npz'], 'at least one --input'),
    (['plant', EXAMPLE, '--input', 'Core', '-o', 'x.npz'], 'at least one --output'),
    (['plant', EXAMPLE, '--input', 'Core', '--output', 'load:Lab', '-o', 'x.txt'],
     "unsupported format '.txt'"),
    (['plant', EXAMPLE, '--input', 'Core', '--output', 'load:Lab', '--discrete', '-1',
      '-o', 'x.npz'], '--discrete'),
    (['plant', EXAMPLE, '--input', 'Core', '--output', 'load:Lab', '--damping', 'x',
      '-o', 'x.npz'], '--damping'),
    (['plant', EXAMPLE, '--input', 'Core', '--output', 'load:Lab', '-o',
      '/nonexistent/dir/x.npz'], 'cannot write'),
    (['bode', EXAMPLE, '--input', 'Core', '--output', 'load:Lab'], '-o FILE.png'),
    (['bode', EXAMPLE, '--input', 'Core', '--output', 'load:Lab', '-o', 'x.pdf'],
     "unsupported picture format '.pdf'"),
    (['bode', EXAMPLE, '--input', 'Core', '--output', 'load:Lab', '-o', 'x.png'],
     'at most 4 outputs'),
    (['bode', EXAMPLE, '--input', 'Core:fx', '--output', 'load:Lab:fx', '--fmin', '5',
      '--fmax', '1', '--csv', 'x.csv'], 'must be above --fmin'),
], ids=['frame', 'child', 'no-input', 'no-output', 'suffix', 'dt', 'damping', 'unwritable',
        'bode-no-file', 'bode-suffix', 'bode-too-many', 'bode-range'])
def test_errors_are_one_line(args, message, tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', *args], capture_output=True,
                          text=True, cwd=tmp_path, timeout=120, env=dict(os.environ))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('discus: error: '), proc.stderr
    assert message in lines[0]
    assert proc.stdout == ''
