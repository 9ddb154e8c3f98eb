"""
``--dock``, ``--angle``, ``--scenario --at`` on ``discus plant``, ``discus bode``, ``discus plot``.

The reference is independent of the configuration code: a second model file in which the
vehicle is written as an ordinary module (after the others, its capture interface as its
interface) and the articulated wing's mount already turned by the angle (``rpy`` written by
hand: the mount's yaw composed with a roll about the wing's own x axis). The plant of the
docked, articulated configuration must be that file's plant; its modes must be ``discus modes
--dock --angle``'s.
"""

import copy
import json
import math

from conftest import EXAMPLE_MODEL
from discus_ros.cli import main as cli_main
import numpy as np
import pytest
import yaml

ANGLE = 0.3
CARGO = {
    'name': 'Cargo', 'group': 'Cargo Vehicle', 'parent': 'Lab', 'mass': 3000.0,
    'center_of_mass': [2.5, 0.0, 0.2],
    'inertia': [4000.0, 30000.0, 31000.0, 0.0, 0.0, 0.0],
    'longitudinal_axis': 'x',
    'interface': {'position': [8.0, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.0],
                  'stiffness': [4.0e7, 3.0e7, 3.0e7, 6.0e7, 2.0e7, 2.0e7]},
}
THRUSTER = {'name': 'cargo_thruster', 'parent': 'Cargo', 'position': [5.0, 0.0, 0.0],
            'rpy': [0.0, 0.0, 0.0]}


@pytest.fixture(scope='module')
def models(tmp_path_factory):
    """Write the model with a vehicle and an articulated wing, and its written-out twin."""
    tmp = tmp_path_factory.mktemp('configuration')
    with open(EXAMPLE_MODEL) as fh:
        base = yaml.safe_load(fh)
    with_vehicle = copy.deepcopy(base)
    with_vehicle['vehicles'] = [copy.deepcopy(CARGO)]
    with_vehicle['load_points'].append(dict(THRUSTER))
    wing = with_vehicle['appendages'][0]
    assert wing['name'] == 'WingA'
    wing['articulation'] = {'axis': [1.0, 0.0, 0.0], 'angle': 0.0}
    written = copy.deepcopy(base)
    written['modules'].append(copy.deepcopy(CARGO))
    written['load_points'].append(dict(THRUSTER))
    # R = Rz(pi/2) Rx(ANGLE): fixed-axis roll ANGLE, pitch 0, yaw pi/2.
    assert written['appendages'][0]['mount']['rpy'] == [0.0, 0.0, math.pi / 2]
    written['appendages'][0]['mount']['rpy'] = [ANGLE, 0.0, math.pi / 2]
    paths = {}
    for name, doc in (('vehicle', with_vehicle), ('written', written)):
        paths[name] = tmp / f'{name}.yaml'
        paths[name].write_text(yaml.safe_dump(doc))
    scenario = tmp / 'timeline.yaml'
    scenario.write_text(yaml.safe_dump({'events': [
        {'time': 1.0, 'dock': 'Cargo'},
        {'time': 2.0, 'articulate': {'appendage': 'WingA', 'rate': 0.1, 'until': 5.0}},
        {'time': 9.0, 'undock': 'Cargo'},
    ]}))
    paths['scenario'] = scenario
    return paths


def _plant(path, tmp_path, *options):
    out = tmp_path / f'plant{len(list(tmp_path.iterdir()))}.npz'
    assert cli_main(['plant', str(path), '--input', 'cargo_thruster', '--input', 'Core:mz',
                     '--output', 'load:Cargo', '--output', 'pose:WingA/tip:z',
                     '--damping', '0.02', *options, '-o', str(out)]) == 0
    return np.load(out)


def _response(data, freqs_hz):
    """Return the frequency response C (sI - A)^-1 B + D of an exported plant (sign-free)."""
    a, b, c, d = data['A'], data['B'], data['C'], data['D']
    eye = np.eye(len(a))
    return np.array([c @ np.linalg.solve(2j * np.pi * f * eye - a, b) + d for f in freqs_hz])


def test_docked_articulated_plant_equals_the_written_out_model(models, tmp_path, capsys):
    docked = _plant(models['vehicle'], tmp_path, '--dock', 'Cargo', '--angle', f'WingA={ANGLE}')
    line = capsys.readouterr().out
    assert 'docked: Cargo; WingA 0.3 rad' in line
    written = _plant(models['written'], tmp_path)
    assert str(docked['model']) == 'Example station (docked: Cargo; WingA 0.3 rad)'
    assert list(docked['input_names']) == list(written['input_names'])
    assert list(docked['output_names']) == list(written['output_names'])
    # Frequencies: the same eigenproblem up to rounding (1e-9 relative, the dense solver's
    # reproducibility on a 30-DOF model is ~1e-13).
    np.testing.assert_allclose(docked['frequencies_hz'], written['frequencies_hz'],
                               rtol=1e-9, atol=1e-9)
    elastic = docked['frequencies_hz'][docked['frequencies_hz'] > 0]
    # Responses (invariant to the sign and basis of degenerate modes) between and at the modes.
    grid = np.concatenate([np.geomspace(0.05, 20.0, 40), elastic])
    h_docked, h_written = _response(docked, grid), _response(written, grid)
    scale = np.max(np.abs(h_written), axis=0)
    assert np.max(np.abs(h_docked - h_written) / scale) < 1e-7
    np.testing.assert_allclose(docked['D'], written['D'], rtol=1e-9,
                               atol=1e-12 * np.max(np.abs(written['D'])))
    # Without the options the plant is the model file's: no Cargo interface.
    code = cli_main(['plant', str(models['vehicle']), '--input', 'Core', '--output',
                     'load:Cargo', '-o', str(tmp_path / 'x.npz')])
    assert code == 2 and 'Cargo' in capsys.readouterr().err


def test_docked_plant_modes_equal_discus_modes_dock(models, tmp_path, capsys):
    docked = _plant(models['vehicle'], tmp_path, '--dock', 'Cargo')
    capsys.readouterr()
    assert cli_main(['modes', str(models['vehicle']), '--dock', 'Cargo', '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    modes = np.array([m['frequency_hz'] for m in doc['modes']])
    elastic = docked['frequencies_hz'][docked['frequencies_hz'] > 0]
    np.testing.assert_allclose(elastic, modes, rtol=1e-12)


def test_scenario_state_is_the_configuration_at_that_time(models, tmp_path, capsys):
    # At 6 s: Cargo docked (1 s), WingA driven at 0.1 rad/s from 2 s to 5 s: 0.3 rad.
    at6 = _plant(models['vehicle'], tmp_path, '--scenario', str(models['scenario']),
                 '--at', '6')
    written = _plant(models['written'], tmp_path)
    np.testing.assert_allclose(at6['frequencies_hz'], written['frequencies_hz'], rtol=1e-9,
                               atol=1e-9)
    # At 3.5 s the wing is half-way (0.15 rad); at 9 s the vehicle has left.

    def frequencies(*options):
        capsys.readouterr()
        assert cli_main(['modes', str(models['vehicle']), *options, '--json']) == 0
        doc = json.loads(capsys.readouterr().out)
        return [m['description'] for m in doc['modes']], [m['frequency_hz'] for m in doc['modes']]

    scenario = ['--scenario', str(models['scenario'])]
    for at_scenario, direct in (
            (['--at', '3.5'], ['--dock', 'Cargo', '--angle', 'WingA=0.15']),
            (['--at', '9', '--angle', 'WingA=0.3'], ['--angle', 'WingA=0.3']),
            (['--at', '0.5'], [])):
        names, values = frequencies(*scenario, *at_scenario)
        direct_names, direct_values = frequencies(*direct)
        assert names == direct_names
        # 0.1 * (3.5 - 2) is 0.15 to one ulp: the modes agree to rounding.
        np.testing.assert_allclose(values, direct_values, rtol=1e-12)


@pytest.mark.parametrize('options, message', [
    (['--scenario', 'x.yaml'], '--scenario FILE and --at T go together'),
    (['--at', '3'], '--scenario FILE and --at T go together'),
    (['--dock', 'Nobody'], "dock 'Nobody': not a vehicle of the model (vehicles: Cargo)"),
    (['--angle', 'WingA'], "--angle 'WingA': expected APPENDAGE=RAD"),
    (['--angle', 'WingB=0.1'], "'WingB' is not articulated"),
], ids=['scenario-alone', 'at-alone', 'vehicle', 'angle-form', 'angle-name'])
def test_configuration_errors_are_one_line(models, options, message, tmp_path, capsys):
    code = cli_main(['bode', str(models['vehicle']), '--input', 'Core', '--output', 'load:Lab',
                     '--csv', str(tmp_path / 'b.csv'), *options])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count('\n') == 1, err


def test_bode_and_plot_of_a_docked_configuration(models, tmp_path, capsys, monkeypatch):
    # Bode: the numbers of the docked, articulated configuration are the written-out model's.
    common = ['--input', 'cargo_thruster:fx', '--output', 'load:Cargo:fx', '--fmin', '0.1',
              '--fmax', '10', '--points', '50', '--damping', '0.02']
    assert cli_main(['bode', str(models['vehicle']), '--dock', 'Cargo', '--angle',
                     f'WingA={ANGLE}', *common, '--csv', str(tmp_path / 'docked.csv')]) == 0
    assert cli_main(['bode', str(models['written']), *common, '--csv',
                     str(tmp_path / 'written.csv')]) == 0
    docked = np.loadtxt(tmp_path / 'docked.csv', delimiter=',', skiprows=1)
    written = np.loadtxt(tmp_path / 'written.csv', delimiter=',', skiprows=1)
    np.testing.assert_allclose(docked[:, 0], written[:, 0], rtol=1e-9)     # the modes' grid
    np.testing.assert_allclose(docked[:, 1], written[:, 1], rtol=1e-6)     # magnitude
    # Plot: the title of mode 1 is the docked configuration's, its frequency the written
    # model's.
    from discus_ros import plotting
    titles = []
    save = plotting.save_figure

    def keep_title(fig, path):
        titles.append(fig._suptitle.get_text())
        return save(fig, path)

    monkeypatch.setattr(plotting, 'save_figure', keep_title)
    capsys.readouterr()
    assert cli_main(['modes', str(models['written']), '--json']) == 0
    first = json.loads(capsys.readouterr().out)['modes'][0]
    assert cli_main(['plot', str(models['vehicle']), '--dock', 'Cargo', '--angle',
                     f'WingA={ANGLE}', '--mode', '1', '-o', str(tmp_path / 'm1.png')]) == 0
    assert titles[-1].startswith('Example station (docked: Cargo; WingA 0.3 rad): mode 1, '
                                 f'{first["frequency_hz"]:.3f} Hz')
