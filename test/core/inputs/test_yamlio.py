"""The one YAML loader: the YAML 1.2 number rule, one-line errors, every file read through it."""

import os
import re

from discus_ros.cli import main
from discus_ros.core.calibration import load_targets
from discus_ros.core.errors import ModelError
from discus_ros.core.inputs import dump, load_yaml, parse_yaml
from discus_ros.core.model import load_model
from discus_ros.core.modes import solve_modes
import pytest
from repo_paths import ROOT
import yaml

EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')


@pytest.mark.parametrize('text, value', [
    ('1e-10', 1e-10), ('2.0e8', 2.0e8), ('-.5E+3', -500.0), ('+3E2', 300.0), ('7e0', 7.0),
    ('1.5', 1.5), ('12', 12), ('0x1f', 31), ('.inf', float('inf')),
])
def test_yaml_1_2_numbers(text, value):
    got = parse_yaml(f'x: {text}\n')['x']
    assert got == value and type(got) is type(value)


def test_pyyaml_alone_reads_them_as_strings():
    # Why the loader exists: YAML 1.1 (PyYAML) needs a point and a signed exponent.
    assert yaml.safe_load('x: 1e-10\n')['x'] == '1e-10'
    assert parse_yaml('x: 1e-10\n')['x'] == 1e-10


@pytest.mark.parametrize('text', ['1e', 'e5', '1e-', '1.2.3e4', "'1e-10'", '1e-10 m'])
def test_not_numbers_stay_strings(text):
    assert isinstance(parse_yaml(f'x: {text}\n')['x'], str)


def test_load_yaml_returns_the_mapping(tmp_path):
    path = tmp_path / 'f.yaml'
    path.write_text('a: 1e-3\nb: [1, 2.5e2]\n')
    assert load_yaml(path) == {'a': 1e-3, 'b': [1, 250.0]}
    assert load_yaml(str(path), 'targets') == {'a': 1e-3, 'b': [1, 250.0]}


@pytest.mark.parametrize('text, what, fragment', [
    ('a: [1, 2\n', 'model', r'malformed YAML at line \d+, column \d+: '),
    ('a: b: c\n', 'targets', 'malformed YAML at line 1'),
    ('a: !!python/object:os.system {}\n', 'model', 'malformed YAML'),
    ('- 1\n- 2\n', 'targets',
     r'expected a mapping at the top level, got list \(not a targets file\)'),
    ('', 'model', 'expected a mapping at the top level, got nothing'),
    ('just text\n', 'scenario', r'got str \(not a scenario file\)'),
], ids=['unclosed', 'bad_mapping', 'unsafe_tag', 'list', 'empty', 'scalar'])
def test_load_yaml_errors_are_one_line_naming_the_file(tmp_path, text, what, fragment):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        load_yaml(path, what)
    message = str(info.value)
    assert message.startswith(f'{path}: ') and '\n' not in message
    assert re.search(fragment, message), message
    assert info.value.source == str(path)


def test_unreadable_files(tmp_path):
    with pytest.raises(ModelError, match=r'nowhere.yaml: cannot read file: No such file'):
        load_yaml(tmp_path / 'nowhere.yaml')
    with pytest.raises(ModelError, match=r'not a regular file \(a directory\)'):
        load_yaml(tmp_path)
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'\xff\xfe\x00name: \x80\x81')
    with pytest.raises(ModelError, match=r'binary.yaml: malformed YAML') as info:
        load_yaml(binary)
    assert '\n' not in str(info.value)


def test_dump_round_trip():
    data = {'name': 'x', 'tolerance': 1e-10, 'k': [2.0e8, 0.0, -1.5], 'n': 3,
            'nested': [{'a': 1.0, 'b': 'text'}], 'flag': True}
    text = dump(data)
    assert parse_yaml(text) == data
    assert list(parse_yaml(text)) == list(data)          # key order kept
    assert max(len(line) for line in text.splitlines()) <= 99


def test_models_and_targets_share_the_rule(tmp_path):
    model = tmp_path / 'model.yaml'
    model.write_text(open(EXAMPLE).read().replace('format_version: 1',
                                                  'format_version: 1\nnotes: uses 1e-10'))
    assert load_model(model).name
    targets = tmp_path / 'targets.yaml'
    targets.write_text('modes:\n  - {mode: 1, frequency_hz: 5e-1}\n'
                       'parameters: [stiffness:Lab]\ntolerance: 1e-10\n')
    parsed = load_targets(targets)
    assert parsed.tolerance == 1e-10 and isinstance(parsed.tolerance, float)
    assert parsed.modes[0].frequency_hz == 0.5


def test_cli_calibrate_targets_with_tolerance_1e_10(tmp_path, capsys):
    # The targets file is written by hand: 1e-10 is YAML 1.1's string, YAML 1.2's float.
    f = solve_modes(load_model(EXAMPLE)).frequencies_hz
    targets = tmp_path / 'targets.yaml'
    targets.write_text('pairing: order\n'
                       'modes:\n'
                       + ''.join(f'  - {{mode: {i + 1}, frequency_hz: {float(v)!r}}}\n'
                                 for i, v in enumerate(f[:3]))
                       + 'parameters:\n  - {name: stiffness:Lab, bounds: [2e-1, 5e0]}\n'
                       + 'tolerance: 1e-10\n')
    out = tmp_path / 'out.yaml'
    status = main(['calibrate', EXAMPLE, '--targets', str(targets), '-o', str(out)])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert captured.err == '' and out.exists()
    assert load_model(out).name
