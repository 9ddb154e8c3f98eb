"""
``discus random``: the JSON report against the core, limits, pictures, one-line errors.

The numbers of the report are checked against :mod:`discus_ros.core.vibration` called in the
test with the same options (whose own checks against independent references are in
test/core/vibration/test_vibration.py); the worst band against the margins computed here
from the band RMS and the limit file. Bad input is one line on stderr and exit status 2.
"""

import json
import os
import subprocess
import sys

from discus_ros.cli import main as cli_main
from discus_ros.core.model import load_model
from discus_ros.core.plant import plant
from discus_ros.core.scenario import load_scenario
from discus_ros.core.vibration import random_response, read_psd, scenario_response
import numpy as np
import pytest
from repo_paths import EXAMPLE, ROOT


@pytest.fixture(scope='module')
def station():
    return load_model(EXAMPLE)


def discus(*args):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120,
                          env=dict(os.environ))


@pytest.fixture()
def files(tmp_path):
    psd = tmp_path / 'force.csv'
    psd.write_text('frequency_hz,psd\n0.1,1\n2,50\n40,0.5\n')
    torque = tmp_path / 'torque.csv'
    torque.write_text('frequency_hz,psd\n0.2,4\n20,4\n')
    limit = tmp_path / 'limit.csv'
    limit.write_text('# micro-g per band\ncenter_hz,rms_ug\n'
                     + ''.join(f'{c},{16 * max(c, 0.1):g}\n'
                               for c in (0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63,
                                         0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10)))
    return psd, torque, limit


def test_json_report_equals_the_core(station, files, capsys):
    psd, torque, limit = files
    assert cli_main(['random', EXAMPLE, '--input', 'Core:fx,fz', '--psd', str(psd),
                     '--input', 'WingA/tip:mx', '--psd', str(torque),
                     '--output', 'acceleration:Lab:ax,az', '--output', 'load:Lab:my',
                     '--damping', '0.01', '--limit', str(limit), '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    p = plant(station, ['Core:fx,fz', 'WingA/tip:mx'],
              ['acceleration:Lab:ax,az', 'load:Lab:my'], damping_ratio=0.01)
    want = random_response(p, [read_psd(psd)] * 2 + [read_psd(torque)])
    assert list(doc['outputs']) == ['acceleration:Lab.ax', 'acceleration:Lab.az',
                                    'load:Lab.my']
    assert doc['method'] == 'psd' and 'adaptive refinement' in doc['integral']['method']
    for o, name in enumerate(want.output_names):
        out = doc['outputs'][name]
        assert out['rms'] == pytest.approx(want.rms[o], rel=1e-12)
        bands = [b['rms'] for b in out['bands']]
        assert bands == pytest.approx(list(want.band_rms[:, o]), rel=1e-12)
        assert out['psd']['value'] == pytest.approx(list(want.psd[:, o]), rel=1e-12)
        assert len(out['psd']['frequency_hz']) == len(out['psd']['value'])
    # The limit (micro-g) applies to the translational accelerations only.
    ug = 1e-6 * 9.80665
    for name in ('acceleration:Lab.ax', 'acceleration:Lab.az'):
        bands = doc['outputs'][name]['bands']
        ratios = [(16 * max(b['nominal_hz'], 0.1) * ug / b['rms'], b['nominal_hz'])
                  for b in bands if b['nominal_hz'] <= 10]
        worst = min(ratios)
        got = doc['outputs'][name]['worst_band']
        assert got['margin'] == pytest.approx(worst[0], rel=1e-12)
        assert got['nominal_hz'] == worst[1]
        assert got['margin_db'] == pytest.approx(20 * np.log10(worst[0]), rel=1e-12)
        assert all('margin' not in b for b in bands if b['nominal_hz'] > 10)
    assert doc['outputs']['load:Lab.my']['worst_band'] is None
    assert 'margin' not in doc['outputs']['load:Lab.my']['bands'][0]


def test_coherent_inputs_and_text_table(station, files, capsys):
    psd, _, _ = files
    assert cli_main(['random', EXAMPLE, '--input', 'Core:fx,fy', '--psd', str(psd),
                     '--coherence', 'Core.fx,Core.fy,1', '--output', 'acceleration:Lab:ax,ay',
                     '--units', 'ug']) == 0
    text = capsys.readouterr().out
    p = plant(station, ['Core'], ['acceleration:Lab:ax,ay'])
    both = plant(station, ['Core:fx,fy'], ['acceleration:Lab:ax,ay'])
    s = read_psd(psd)
    r = random_response(both, [s, s], np.ones((2, 2)))
    # Fully coherent, in phase: the force along the diagonal, amplitude sqrt(2) in each axis.
    f = r.frequencies_hz
    h = p.frequency_response(f).response[:, :, :2].sum(axis=2)
    assert np.allclose(r.psd, np.abs(h) ** 2 * s(f)[:, None], rtol=1e-10)
    ax = r.rms[0] / (1e-6 * 9.80665)
    assert f'acceleration:Lab.ax: RMS {ax:.4g} micro-g' in text
    assert 'band (Hz)' in text and '[1] acceleration:Lab.ax (micro-g)' in text


def test_scenario_route_equals_the_core(station, tmp_path, capsys):
    hist = tmp_path / 'steps.csv'
    t = np.arange(0, 20.0, 0.01)
    force = 100 * np.maximum(np.sin(2 * np.pi * 1.5 * t), 0) ** 2
    hist.write_text('time,fx,fy,fz,mx,my,mz\n' + ''.join(
        f'{a:.2f},0,0,{b:.6f},0,0,0\n' for a, b in zip(t, force)))
    scen = tmp_path / 'exercise.yaml'
    scen.write_text(f'events:\n  - {{time: 1.0, wrench: {{frame: Lab, file: {hist.name}}}}}\n')
    assert cli_main(['random', EXAMPLE, '--scenario', str(scen), '--duration', '40',
                     '--dt', '0.01', '--window', '10', '--output', 'acceleration:Arm:az',
                     '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    want, _, _, _ = scenario_response(station, load_scenario(scen, station),
                                      ['acceleration:Arm:az'], 40.0, 0.01, 10.0)
    out = doc['outputs']['acceleration:Arm.az']
    assert doc['method'] == 'history' and doc['integral'] is None
    assert doc['details']['windows'] == 4 and doc['details']['window_s'] == pytest.approx(10)
    assert out['rms'] == pytest.approx(want.rms[0], rel=1e-12)
    bands = [b['rms'] for b in out['bands']]
    assert bands == pytest.approx(list(want.band_rms[:, 0]), rel=1e-12)


def test_pictures(files, tmp_path):
    pytest.importorskip('matplotlib')
    psd, _, limit = files
    band, spec = tmp_path / 'bands.png', tmp_path / 'psd.svg'
    r = discus('random', EXAMPLE, '--input', 'Core:fz', '--psd', psd, '--output',
               'acceleration:Lab:az', '--output', 'load:Lab:my', '--limit', limit,
               '--band-figure', band, '--psd-figure', spec)
    assert r.returncode == 0, r.stderr
    assert band.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert b'<svg' in spec.read_bytes()[:400]
    assert f'wrote {band}' in r.stdout


@pytest.mark.parametrize('args, message', [
    (['--input', 'Core:fz', '--output', 'load:Lab'], '1 --input and 0 --psd'),
    (['--input', 'Core:fz', '--psd', '{bad}', '--output', 'load:Lab'],
     "{bad}: row 3, field 'psd': expected a number, got 'lots'"),
    (['--input', 'Nowhere', '--psd', '{good}', '--output', 'load:Lab'],
     "input 'Nowhere': unknown frame"),
    (['--input', 'Core:fz', '--psd', '{good}', '--output', 'load:Lab', '--coherence',
      'Core.fz,Core.fq,0.5'], "'Core.fq' is no input"),
    (['--input', 'Core:fz', '--psd', '{good}', '--output', 'load:Lab', '--limit', '{good}'],
     '{good}: row 1: expected the header center_hz,'),
    (['--input', 'Core:fz', '--psd', '{good}', '--output', 'load:Lab', '--limit', '{ug}'],
     'applies to translational accelerations'),
    (['--input', 'Core:fz', '--psd', '{good}', '--output', 'load:Lab', '--window', '10'],
     '--window goes with --scenario'),
    (['--scenario', '{good}', '--output', 'load:Lab'], '--scenario needs --duration'),
], ids=['pairs', 'bad-csv', 'frame', 'coherence', 'limit-header', 'limit-kind', 'window',
        'duration'])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    good = tmp_path / 'good.csv'
    good.write_text('frequency_hz,psd\n0.1,1\n10,1\n')
    bad = tmp_path / 'bad.csv'
    bad.write_text('frequency_hz,psd\n0.1,1\n10,lots\n')
    ug = tmp_path / 'ug.csv'
    ug.write_text('center_hz,rms_ug\n1,16\n')
    subst = {'{good}': str(good), '{bad}': str(bad), '{ug}': str(ug)}
    r = discus('random', EXAMPLE, *[subst.get(a, a) for a in args])
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('discus: error: ')
    for key, value in subst.items():
        message = message.replace(key, value)
    assert message in lines[0]
