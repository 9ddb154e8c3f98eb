"""The one set of validators (core.schema) and the memory guard outside validation."""

import argparse
import copy
import math

from discus_ros import cli
from discus_ros.core.errors import DiscusError, InputError, ModelError
from discus_ros.core.inputs import CommandLine, Location, memory, schema
from discus_ros.core.model import parse as model
import numpy as np
import pytest
import yaml

WHERE = Location('station.yaml', "module 'Lab'")


def message(call, *args, **kw):
    """Return the one-line message of the ModelError ``call`` raises."""
    with pytest.raises(ModelError) as info:
        call(*args, **kw)
    text = str(info.value)
    assert '\n' not in text
    return text


def test_location_formats_file_component_field():
    err = WHERE.error('mass', 'must be > 0, got -5')
    assert isinstance(err, ModelError) and isinstance(err, DiscusError)
    assert str(err) == "station.yaml: module 'Lab', field 'mass': must be > 0, got -5"
    assert (err.source, err.component, err.field) == ('station.yaml', "module 'Lab'", 'mass')
    assert str(WHERE.sub('damping').error(None, 'x')) == 'station.yaml: damping: x'
    assert str(Location().error('name', 'x')) == "<dict>: field 'name': x"


@pytest.mark.parametrize('value, checks, text', [
    ('heavy', {}, "expected a number, got str 'heavy'"),
    ('1e3', {}, "expected a number, got str '1e3'"),
    (True, {}, 'expected a number, got bool True'),
    (None, {}, 'expected a number, got nothing None'),
    (float('nan'), {}, 'must be finite, got nan'),
    (float('-inf'), {}, 'must be finite, got -inf'),
    (0, {'positive': True}, 'must be > 0, got 0'),
    (-2.5, {'nonnegative': True}, 'must be >= 0, got -2.5'),
    (-1.0, {'positive': True, 'expected': 'a finite number > 0'},
     'expected a finite number > 0, got -1.0'),
    ('x', {'expected': 'a finite number'}, "expected a finite number, got 'x'"),
])
def test_number_messages(value, checks, text):
    assert message(schema.number, value, WHERE, 'mass', **checks) == \
        f"station.yaml: module 'Lab', field 'mass': {text}"


def test_number_returns_floats():
    assert schema.number(3, WHERE, 'm') == 3.0 and isinstance(schema.number(3, WHERE, 'm'), float)
    assert schema.number(0.0, WHERE, 'm', nonnegative=True) == 0.0
    assert schema.is_number(1e300) and not schema.is_number(True)
    assert not schema.is_number(math.inf) and not schema.is_number('1')


@pytest.mark.parametrize('value, kw, text', [
    (0, {'lo': 1, 'hi': 400}, 'expected a whole number from 1 to 400, got 0'),
    (2.0, {'lo': 1}, 'expected a whole number >= 1, got 2.0'),
    (True, {}, 'expected a whole number, got True'),
    (9, {'hi': 8}, 'expected a whole number <= 8, got 9'),
    (0, {'lo': 1, 'what': 'an elastic mode number'},
     'expected an elastic mode number >= 1, got 0'),
])
def test_integer_messages(value, kw, text):
    assert message(schema.integer, value, WHERE, 'n', **kw).endswith(f"field 'n': {text}")


def test_integer_accepts_the_bounds():
    assert schema.integer(1, WHERE, 'n', lo=1, hi=1) == 1


def test_vector():
    np.testing.assert_array_equal(schema.vector([1, 2.5, 0], 3, WHERE, 'v'), [1.0, 2.5, 0.0])
    assert len(schema.vector([1.0] * 7, None, WHERE, 'v')) == 7
    assert message(schema.vector, 5.0, 3, WHERE, 'v').endswith(
        'expected a list of 3 numbers, got float')
    assert message(schema.vector, [1, 2], 3, WHERE, 'v').endswith('expected 3 numbers, got 2')
    assert "field 'v[1]': must be > 0, got 0" in message(schema.vector, [1, 0], 2, WHERE, 'v',
                                                         positive=True)


@pytest.mark.parametrize('value, checks, text', [
    ([1.0, math.nan, 2.0], {}, "field 'v[1]': must be finite, got nan"),
    ([1.0, 2.0, -math.inf], {}, "field 'v[2]': must be finite, got -inf"),
    ([1, True, 2.0], {}, "field 'v[1]': expected a number, got bool True"),
    ([1.0, '2', 3.0], {}, "field 'v[1]': expected a number, got str '2'"),
    ([1.0, 0.5, -0.0], {'positive': True}, "field 'v[2]': must be > 0, got -0"),
    ([2.0, -1, 3.0], {'nonnegative': True}, "field 'v[1]': must be >= 0, got -1"),
    ([1.0] * 9 + [0.0], {'positive': True}, "field 'v[9]': must be > 0, got 0"),
])
def test_vector_names_the_bad_element(value, checks, text):
    # Short and long lists alike: the fast path hands any bad list to the element-wise one.
    assert message(schema.vector, value, None, WHERE, 'v', **checks).endswith(text)


def test_vector_fast_path_gives_the_same_numbers():
    for value in ([1, 2.5, 0], (3, -4.0, 2 ** 60 + 1), [0.1] * 12, [], [1e308, -1e-308, 7]):
        fast = schema.vector(value, None, WHERE, 'v', nonnegative=False)
        slow = np.array([float(v) for v in value])
        assert fast.dtype == float and fast.shape == slow.shape
        np.testing.assert_array_equal(fast, slow)
    with pytest.raises(OverflowError):
        schema.vector([1.0, 10 ** 400], 2, WHERE, 'v')


def test_matrix():
    arr = schema.matrix([[1, 2], [3, 4.5]], 2, 2, WHERE, 'k')
    assert arr.dtype == float and arr.shape == (2, 2)
    assert schema.matrix([[1.0] * 6] * 9, None, 6, WHERE, 'p').shape == (9, 6)
    assert message(schema.matrix, [[1, 2]], 2, 2, WHERE, 'k').endswith('expected 2 rows, got 1')
    assert "field 'k[1][0]': expected a number, got str '3'" in \
        message(schema.matrix, [[1, 2], ['3', 4]], 2, 2, WHERE, 'k')
    assert "field 'k[0][1]': must be finite, got inf" in \
        message(schema.matrix, [[1, math.inf], [3, 4]], 2, 2, WHERE, 'k')
    assert "field 'k[0]': expected 2 numbers, got 3" in \
        message(schema.matrix, [[1, 2, 3], [3, 4]], 2, 2, WHERE, 'k')


def test_matrix6_symmetric_psd():
    np.testing.assert_array_equal(schema.matrix6([1, 2, 3, 4, 5, 6], WHERE, 'k'),
                                  np.diag([1.0, 2, 3, 4, 5, 6]))
    k = np.eye(6)
    k[0, 1] = 0.5
    assert 'not symmetric (entry [0][1] = 0.5, [1][0] = 0; relative tolerance 1e-06)' in \
        message(schema.matrix6, k.tolist(), WHERE, 'k')
    assert 'not positive semi-definite (eigenvalue -1)' in \
        message(schema.matrix6, [1, 1, 1, 1, 1, -1], WHERE, 'k')
    # A singular (mechanism) stiffness is allowed; a tiny asymmetry is symmetrised.
    k = np.diag([1e7, 1e7, 0.0, 1e9, 1e9, 1e9])
    k[3, 4] = 1e-3
    out = schema.matrix6(k.tolist(), WHERE, 'k')
    assert out[3, 4] == out[4, 3] == 0.5e-3


def test_words():
    assert schema.name('Lab_2', WHERE) == 'Lab_2'
    for bad in ('2Lab', 'a-b', '', 'a b', None, 3):
        assert 'is not a valid name' in message(schema.name, bad, WHERE)
    import discus_ros.core.inputs as inputs
    assert schema.NAME_PATTERN is inputs.NAME_PATTERN
    assert schema.text('  Core ', WHERE, 'group') == 'Core'
    assert message(schema.text, ' ', WHERE, 'group').endswith(
        'expected a non-empty string, got str')
    assert [schema.axis(a, WHERE, 'a') for a in ('x', 'y', 'z', None)] == [0, 1, 2, None]
    assert "expected one of x, y, z, got 'w'" in message(schema.axis, 'w', WHERE, 'a')
    assert schema.boolean(False, WHERE, 'b') is False
    assert 'expected true or false, got int 1' in message(schema.boolean, 1, WHERE, 'b')


def test_check_keys():
    schema.check_keys({'a': 1, 'notes': 'x'}, {'a', 'b'}, ('a',), WHERE, free={'notes'})
    assert message(schema.check_keys, {'c': 1}, {'a', 'b'}, (), WHERE, 'itf.').endswith(
        "field 'itf.c': unknown key (allowed: a, b)")
    assert message(schema.check_keys, {'notes': 1}, {'a'}, (), WHERE).endswith(
        "field 'notes': unknown key (allowed: a)")
    assert message(schema.check_keys, {}, {'a'}, ('a',), WHERE).endswith("field 'a': missing")
    assert message(schema.check_keys, {1: 2}, {'a'}, (), WHERE, 'itf.').endswith(
        "field 'itf': key 1 is not a string")
    assert message(schema.check_keys, [1], {'a'}, (), WHERE).endswith(
        'expected a mapping, got list')


def test_command_line_values():
    where = CommandLine()
    assert schema.parse_number('2.5e-3', where, '--dt', positive=True) == 2.5e-3
    for text, kw, expected in [
            ('abc', {}, "--dt: expected a number, got 'abc'"),
            ('nan', {}, "--dt: not a finite number: 'nan'"),
            ('0', {'positive': True}, '--dt: must be > 0, got 0'),
            ('-1', {'nonnegative': True}, '--dt: must be >= 0, got -1'),
            ('inf', {'positive': True, 'must': 'a finite number > 0'},
             '--dt: must be a finite number > 0, got inf')]:
        with pytest.raises(InputError) as info:
            schema.parse_number(text, where, '--dt', **kw)
        assert str(info.value) == expected
    assert schema.parse_count('3', where, '--every') == 3
    with pytest.raises(InputError, match=r"^--every: expected a whole number, got '1.5'$"):
        schema.parse_count('1.5', where, '--every')
    with pytest.raises(InputError, match=r'^--every: must be >= 1, got 0$'):
        schema.parse_count('0', where, '--every')
    # Argparse types: the message alone, as argparse.ArgumentTypeError.
    with pytest.raises(argparse.ArgumentTypeError, match=r'^must be >= 1, got 0$'):
        schema.parse_count('0', CommandLine(argparse.ArgumentTypeError))


# ----------------------------------------------------------------------------- memory guard

STATION = {
    'name': 'two modules',
    'modules': [
        {'name': 'Core', 'mass': 1000.0, 'center_of_mass': [0, 0, 0],
         'inertia': [100.0, 100.0, 100.0, 0, 0, 0]},
        {'name': 'Lab', 'parent': 'Core', 'mass': 500.0, 'center_of_mass': [0.1, 0, 0],
         'inertia': [50.0, 60.0, 60.0, 0, 0, 0],
         'interface': {'position': [2.0, 0, 0], 'stiffness': [1e7] * 3 + [1e8] * 3}},
    ],
}


def test_the_memory_guard_has_its_own_module():
    from discus_ros.core.modes import memory as solve_memory
    station = model.model_from_dict(copy.deepcopy(STATION), 'two.yaml')
    assert solve_memory.estimate_memory_bytes(station) > 0
    solve_memory.check_memory(station, limit_bytes=10 ** 9)
    with pytest.raises(ModelError, match=r"^two.yaml: field 'modules': model too large for "
                                         r'memory: about .* GiB needed to assemble and solve '
                                         r'12 DOF, .* GiB available$'):
        solve_memory.check_memory(station, limit_bytes=1000)


def test_validation_does_not_depend_on_the_host(tmp_path, monkeypatch):
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 1000)
    station = model.model_from_dict(copy.deepcopy(STATION), 'two.yaml')
    assert station.dof == 12
    path = tmp_path / 'two.yaml'
    path.write_text(yaml.safe_dump(STATION))
    assert model.load_model(path).dof == 12
    from discus_ros.core.modes import check_memory
    with pytest.raises(ModelError, match='too large for memory'):
        check_memory(station)


@pytest.mark.parametrize('argv', [
    ['modes'], ['simulate', '--duration', '1'], ['plot', '--spectrum', '-o', 'OUT.png'],
    ['calibrate', '--targets', 'TARGETS', '-o', 'OUT.yaml'],
], ids=lambda argv: argv[0])
def test_cli_refuses_a_model_too_large_for_memory(tmp_path, capsys, monkeypatch, argv):
    path = tmp_path / 'two.yaml'
    path.write_text(yaml.safe_dump(STATION))
    targets = tmp_path / 'targets.yaml'
    targets.write_text('modes: [{mode: 1, frequency_hz: 1.0}]\nparameters: [stiffness:Lab]\n')
    argv = [a.replace('TARGETS', str(targets)).replace('OUT', str(tmp_path / 'out'))
            for a in argv]
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 1000)
    status = cli.main(argv[:1] + [str(path)] + argv[1:])
    out, err = capsys.readouterr()
    assert status == 2 and out == ''
    assert err.startswith(f'discus: error: {path}: ') and 'too large for memory' in err
    assert len(err.splitlines()) == 1
    assert not list(tmp_path.glob('out*'))
