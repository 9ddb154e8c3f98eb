"""discus calibrate: recovery of known parameters and one-line errors for bad targets."""

import copy
import os

from calibration_harness import example_data, TRUE, truth_data
from discus_ros.cli import main
from discus_ros.core.calibration import calibrate, load_targets, targets_from_dict
from discus_ros.core.errors import CalibrationError, ModelError
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import solve_modes
import numpy as np
import pytest
from repo_paths import EXAMPLE
import yaml


def _targets(pairing='order', **extra):
    result = solve_modes(model_from_dict(truth_data()))
    doc = {'format_version': 1, 'pairing': pairing,
           'modes': [{'mode': d.mode, 'frequency_hz': d.frequency_hz,
                      'description': d.description} for d in result.descriptions()],
           'parameters': [{'name': n, 'bounds': [0.2, 5.0]} for n in TRUE]}
    doc.update(extra)
    return doc


@pytest.mark.parametrize('pairing', ['order', 'description'])
def test_recovers_known_parameters(pairing):
    station = model_from_dict(example_data(), 'example.yaml')
    result = calibrate(station, targets_from_dict(_targets(pairing), 'targets.yaml'))
    np.testing.assert_allclose(result.values, list(TRUE.values()), rtol=1e-5)
    assert result.rms_percent(result.after) < 1e-4 < result.rms_percent(result.before)
    # The calibrated model data is the truth.
    fitted = solve_modes(result.station).frequencies_hz
    np.testing.assert_allclose(fitted, solve_modes(model_from_dict(truth_data())).frequencies_hz,
                               rtol=1e-7)


def test_beam_parameter_and_group_frequency(tmp_path):
    data = example_data()
    data['appendages'][1] = {
        'name': 'Boom', 'group': 'Boom', 'parent': 'Core',
        'mount': {'position': [0.0, -3.0, 0.0], 'rpy': [0.0, 0.0, -1.5707963267948966]},
        'beam': {'length': 10.0, 'mass_per_length': 10.0, 'EI_out_of_plane': 2.0e5,
                 'GJ': 3.0e4, 'mass_moments_per_length': [0.3, 0.01], 'mode_count': 3}}
    truth = copy.deepcopy(data)
    truth['appendages'][1]['beam']['EI_out_of_plane'] *= 1.5
    result = solve_modes(model_from_dict(truth))
    targets = {'modes': [{'mode': d.mode, 'frequency_hz': d.frequency_hz}
                         for d in result.descriptions()],
               'parameters': ['beam:Boom:EI_out_of_plane'], 'pairing': 'order'}
    fit = calibrate(model_from_dict(data), targets_from_dict(targets))
    assert fit.values[0] == pytest.approx(1.5, rel=1e-5)


def test_cli_writes_model_and_leaves_input(tmp_path, capsys):
    model = tmp_path / 'model.yaml'
    model.write_text(open(EXAMPLE).read())
    before = model.read_bytes()
    targets = tmp_path / 'targets.yaml'
    targets.write_text(yaml.safe_dump(_targets()))
    out = tmp_path / 'out.yaml'
    assert main(['calibrate', str(model), '--targets', str(targets), '-o', str(out)]) == 0
    report = capsys.readouterr().out
    assert 'stiffness:Arm:ry' in report and 'RMS difference' in report
    assert model.read_bytes() == before
    fitted = solve_modes(load_model(out)).frequencies_hz
    np.testing.assert_allclose(fitted, solve_modes(model_from_dict(truth_data())).frequencies_hz,
                               rtol=1e-6)
    # --params picks a subset (bounds from the file).
    out2 = tmp_path / 'out2.yaml'
    assert main(['calibrate', str(model), '--targets', str(targets), '--params',
                 'stiffness:Lab', '-o', str(out2)]) == 0
    assert out2.exists()


@pytest.mark.parametrize('change, match', [
    (lambda d: d['parameters'].append({'name': 'stiffness:Nowhere'}), 'unknown secondary'),
    (lambda d: d['parameters'].append({'name': 'stiffness:Core'}), 'unknown secondary'),
    (lambda d: d['parameters'].append({'name': 'frequency:Wing'}), 'no appendage'),
    (lambda d: d['parameters'].append({'name': 'frequency:WingA:9'}), 'has no mode 9'),
    (lambda d: d['parameters'].append({'name': 'stiffness:Lab:qq'}), 'unknown DOF'),
    (lambda d: d['parameters'].append({'name': 'mass:Lab:x'}), 'unknown parameter'),
    (lambda d: d['parameters'].append({'name': 'mass:Nowhere'}), 'no module, vehicle'),
    (lambda d: d['parameters'].append({'name': 'stiffness:Lab:x,ry'}), 'cannot create'),
    (lambda d: d['parameters'].append({'name': 'stiffness:Lab:x,x'}), 'with itself'),
    (lambda d: d['parameters'].append({'name': 'beam:WingA:GJ'}), 'has no beam.GJ'),
    (lambda d: d.update(modes=d['modes'][:2]), 'cannot determine 3 parameters'),
    (lambda d: d['modes'].append({'mode': 40, 'frequency_hz': 9.0}), 'target mode 40'),
    (lambda d: d['modes'].append({'mode': 1, 'frequency_hz': 9.0}), 'given twice'),
    (lambda d: d['modes'][0].update(frequency_hz=-1.0), 'finite number > 0'),
    (lambda d: d['modes'][0].update(hz=1.0), 'unknown key'),
    (lambda d: d.update(pairing='shape'), "expected 'description', 'order' or 'mac'"),
    (lambda d: d.update(pairing='mac'), "'mac' needs target mode shapes"),
    (lambda d: d.update(parameters=[]), 'no parameters'),
    (lambda d: d['parameters'][0].update(bounds=[2.0, 1.0]), 'not below upper'),
    (lambda d: d['parameters'][0].update(initial=50.0), 'outside the bounds'),
    (lambda d: d.update(max_evaluations=1), 'did not converge'),
], ids=lambda v: v if isinstance(v, str) else '')
def test_bad_targets_one_line_error_and_no_output(tmp_path, capsys, change, match):
    doc = _targets()
    change(doc)
    targets = tmp_path / 'targets.yaml'
    targets.write_text(yaml.safe_dump(doc))
    out = tmp_path / 'out.yaml'
    assert main(['calibrate', EXAMPLE, '--targets', str(targets), '-o', str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('discus: error: ') and match in err and '\n' not in err
    assert 'Traceback' not in err
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith('.discus-')]


def test_unreadable_and_malformed_targets(tmp_path):
    with pytest.raises(ModelError, match='cannot read file'):
        load_targets(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('modes: [1, 2\n')
    with pytest.raises(ModelError, match=r'bad.yaml: malformed YAML at line'):
        load_targets(bad)
    bad.write_text('- 1\n')
    with pytest.raises(ModelError, match='expected a mapping'):
        load_targets(bad)


def test_output_may_not_overwrite_input(tmp_path, capsys):
    model = tmp_path / 'model.yaml'
    model.write_text(open(EXAMPLE).read())
    targets = tmp_path / 'targets.yaml'
    targets.write_text(yaml.safe_dump(_targets()))
    assert main(['calibrate', str(model), '--targets', str(targets), '-o', str(model)]) == 2
    assert 'must not overwrite' in capsys.readouterr().err
    assert isinstance(CalibrationError('x'), Exception)
