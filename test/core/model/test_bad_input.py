"""
Every bad model input gets one ModelError naming the file, the component and the field.

Each case is a mutation of a small valid model, written to a YAML file in
``tmp_path`` and read with ``load_model``. The same files through the command
line give exit status 2 and exactly one line on stderr, never a traceback.
"""

import copy
import re
import subprocess
import sys

from discus_ros import cli
from discus_ros.core.errors import DiscusError, ModelError
from discus_ros.core.inputs import memory as memory_module
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import check_memory
import pytest
from repo_paths import ROOT
import yaml

BASE = {
    'format_version': 1,
    'name': 'Bad input base',
    'modules': [
        {'name': 'Core', 'mass': 2000.0, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': [4000.0, 9000.0, 9000.0, 0.0, 0.0, 0.0]},
        {'name': 'Lab', 'parent': 'Core', 'mass': 800.0, 'center_of_mass': [2.0, 0.0, 0.0],
         'inertia': [900.0, 5000.0, 5000.0, 0.0, 0.0, 0.0],
         'interface': {'position': [3.0, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.0],
                       'stiffness': [2e7, 1e7, 1e7, 5e7, 2e7, 2e7],
                       'damping': [2e3, 1e3, 1e3, 5e3, 2e3, 2e3]}},
        {'name': 'Arm', 'parent': 'Lab', 'mass': 50.0, 'center_of_mass': [1.0, 0.0, 0.0],
         'inertia': [2.0, 70.0, 70.0, 0.0, 0.0, 0.0],
         'interface': {'position': [4.0, 0.0, 1.0], 'rpy': [0.0, -1.5707963, 0.0],
                       'stiffness': [[5e6, 0, 0, 0, 0, 0], [0, 5e6, 0, 0, 0, 1e6],
                                     [0, 0, 5e6, 0, -1e6, 0], [0, 0, 0, 2e6, 0, 0],
                                     [0, 0, -1e6, 0, 2e6, 0], [0, 1e6, 0, 0, 0, 2e6]]}},
    ],
    'appendages': [
        {'name': 'Wing', 'parent': 'Core',
         'mount': {'position': [0.0, 2.0, 0.0], 'rpy': [0.0, 0.0, 1.5707963]},
         'mass': 100.0, 'center_of_mass': [5.0, 0.0, 0.0],
         'inertia': [33.0, 3333.0, 3366.0, 0.0, 0.0, 0.0],
         'modes': {'frequencies_hz': [0.5, 1.6, 2.2],
                   'modal_masses': [1.0, 1.0, 1.0],
                   'labels': ['Bending', 'In-Plane Bending', 'Twisting'],
                   'damping_ratios': [0.005, 0.005, 0.005],
                   'participation': [[0.0, 0.0, 7.83, 0.0, -56.9, 0.0],
                                     [0.0, 7.83, 0.0, 0.0, 0.0, 56.9],
                                     [0.0, 0.0, 0.0, 5.2, 0.0, 0.0]]},
         'nodes': [{'name': 'tip', 'position': [10.0, 0.0, 0.0],
                    'shapes': [[0.0, 0.0, 0.2, 0.0, -0.03, 0.0],
                               [0.0, 0.2, 0.0, 0.0, 0.0, 0.03],
                               [0.0, 0.0, 0.0, 1.1, 0.0, 0.0]]}]},
    ],
    'load_points': [{'name': 'dock', 'parent': 'Lab', 'position': [8.0, 0.0, 0.0]}],
    'damping': {'ratio': 0.01, 'modes': [{'first': 1, 'last': 2, 'ratio': 0.02}]},
}

LAB = "module 'Lab'"
ARM = "module 'Arm'"
CORE = "module 'Core'"
WING = "appendage 'Wing'"


def mod(name):
    """Return a mutation helper's view of module ``name``."""
    return lambda d: next(m for m in d['modules'] if m['name'] == name)


def wing(d):
    """Return the appendage of the base model."""
    return d['appendages'][0]


def setter(get, key, value):
    """Return a mutation that sets ``get(d)[key] = value``."""
    def apply(d):
        get(d)[key] = value
    return apply


def deleter(get, key):
    """Return a mutation that deletes ``get(d)[key]``."""
    def apply(d):
        del get(d)[key]
    return apply


def lab_itf(d):
    """Return the Lab interface mapping."""
    return mod('Lab')(d)['interface']


def arm_itf(d):
    """Return the Arm interface mapping."""
    return mod('Arm')(d)['interface']


def wing_modes(d):
    """Return the appendage's modes mapping."""
    return wing(d)['modes']


def arm_stiffness_entry(i, j, value):
    """Return a mutation of one entry of the Arm's 6x6 stiffness."""
    def apply(d):
        arm_itf(d)['stiffness'][i][j] = value
    return apply


def two(*muts):
    """Return a mutation applying several in turn."""
    def apply(d):
        for m in muts:
            m(d)
    return apply


def cycle(d):
    """Add two modules hanging from each other (a cycle away from the primary)."""
    for name, parent in (('X', 'Y'), ('Y', 'X')):
        d['modules'].append({'name': name, 'parent': parent, 'mass': 1.0,
                             'center_of_mass': [0.0, 0.0, 0.0], 'inertia': [1, 1, 1, 0, 0, 0],
                             'interface': {'position': [0, 0, 0], 'stiffness': [1] * 6}})


def zero_primaries(d):
    """Give the primary a parent (and an interface)."""
    core = mod('Core')(d)
    core['parent'] = 'Arm'
    core['interface'] = {'position': [0, 0, 0], 'stiffness': [1e6] * 6}


def two_primaries(d):
    """Cut the Lab free."""
    lab = mod('Lab')(d)
    del lab['parent']
    del lab['interface']


def duplicate_module(d):
    """Append a second module called Lab."""
    d['modules'].append(copy.deepcopy(mod('Lab')(d)))


def scale_participation(factor, column=None):
    """Return a mutation multiplying the appendage participation (one column or all)."""
    def apply(d):
        part = wing_modes(d)['participation']
        for row in part:
            for c in range(6):
                if column is None or c == column:
                    row[c] *= factor
    return apply


# (id, mutation, component, field, message fragment (regex)). Component None: the message
# is about the file or the whole model.
CASES = [
    # unknown and missing keys
    ('unknown_top_key', setter(lambda d: d, 'modulez', []), None, 'modulez', 'unknown key'),
    ('unknown_module_key', setter(mod('Lab'), 'masss', 1.0), LAB, 'masss', 'unknown key'),
    ('unknown_interface_key', setter(lab_itf, 'stifness', 1.0), LAB, 'interface.stifness',
     'unknown key'),
    ('unknown_appendage_key', setter(wing, 'modez', {}), WING, 'modez', 'unknown key'),
    ('unknown_modes_key', setter(wing_modes, 'freqs', [1.0]), WING, 'modes.freqs',
     'unknown key'),
    ('unknown_mount_key', setter(lambda d: wing(d)['mount'], 'pos', [0, 0, 0]), WING,
     'mount.pos', 'unknown key'),
    ('missing_name', deleter(lambda d: d, 'name'), None, 'name', 'missing'),
    ('missing_modules', deleter(lambda d: d, 'modules'), None, 'modules', 'missing'),
    ('missing_mass', deleter(mod('Lab'), 'mass'), LAB, 'mass', 'missing'),
    ('missing_inertia', deleter(mod('Core'), 'inertia'), CORE, 'inertia', 'missing'),
    ('missing_interface', deleter(mod('Arm'), 'interface'), ARM, 'interface', 'missing'),
    ('missing_stiffness', deleter(lab_itf, 'stiffness'), LAB, 'interface.stiffness',
     'missing'),
    ('missing_position', deleter(lab_itf, 'position'), LAB, 'interface.position', 'missing'),
    ('missing_mount', deleter(wing, 'mount'), WING, 'mount', 'missing'),
    ('missing_participation', deleter(wing_modes, 'participation'), WING,
     'modes.participation', 'missing'),
    ('missing_frequencies', deleter(wing_modes, 'frequencies_hz'), WING,
     'modes.frequencies_hz', 'missing'),
    ('interface_on_primary', setter(mod('Core'), 'interface',
                                    {'position': [0, 0, 0], 'stiffness': [1] * 6}),
     CORE, 'interface', 'without a parent'),
    # wrong lengths and shapes
    ('com_length', setter(mod('Lab'), 'center_of_mass', [1.0, 2.0]), LAB, 'center_of_mass',
     'expected 3 numbers, got 2'),
    ('inertia_length', setter(mod('Lab'), 'inertia', [1.0] * 5), LAB, 'inertia',
     'expected 6 numbers, got 5'),
    ('rpy_length', setter(lab_itf, 'rpy', [0.0, 0.0]), LAB, 'interface.rpy',
     'expected 3 numbers, got 2'),
    ('mount_position_length', setter(lambda d: wing(d)['mount'], 'position', [0.0] * 4), WING,
     'mount.position', 'expected 3 numbers, got 4'),
    ('stiffness_rows', lambda d: arm_itf(d)['stiffness'].pop(), ARM, 'interface.stiffness',
     'expected 6 rows, got 5'),
    ('stiffness_row_length', lambda d: arm_itf(d)['stiffness'][2].pop(), ARM,
     r'interface.stiffness[2]', 'expected 6 numbers, got 5'),
    ('stiffness_diagonal_length', setter(lab_itf, 'stiffness', [1e6] * 5), LAB,
     'interface.stiffness', 'expected 6'),
    ('stiffness_not_list', setter(lab_itf, 'stiffness', 1e6), LAB, 'interface.stiffness',
     'expected'),
    ('participation_rows', lambda d: wing_modes(d)['participation'].pop(), WING,
     'modes.participation', 'expected 3 rows, got 2'),
    ('participation_row_length', lambda d: wing_modes(d)['participation'][1].pop(), WING,
     'modes.participation[1]', 'expected 6 numbers, got 5'),
    ('modal_masses_length', setter(wing_modes, 'modal_masses', [1.0, 1.0]), WING,
     'modes.modal_masses', 'expected 3 numbers, got 2'),
    ('labels_length', setter(wing_modes, 'labels', ['Bending']), WING, 'modes.labels',
     'expected a list of 3'),
    ('damping_ratios_length', setter(wing_modes, 'damping_ratios', [0.01]), WING,
     'modes.damping_ratios', 'expected 3 numbers, got 1'),
    ('node_shapes_rows', lambda d: wing(d)['nodes'][0]['shapes'].pop(), WING,
     'nodes[0].shapes', 'expected 3 rows, got 2'),
    ('modules_not_list', setter(lambda d: d, 'modules', {'name': 'Core'}), None, 'modules',
     'expected a list'),
    # non-numeric values
    ('mass_text', setter(mod('Lab'), 'mass', 'heavy'), LAB, 'mass', 'expected a number'),
    ('mass_bool', setter(mod('Lab'), 'mass', True), LAB, 'mass', 'expected a number'),
    ('com_text', setter(mod('Arm'), 'center_of_mass', [0.0, 'x', 0.0]), ARM,
     r'center_of_mass[1]', 'expected a number'),
    ('stiffness_entry_text', arm_stiffness_entry(1, 1, 'stiff'), ARM,
     'interface.stiffness[1][1]', 'expected a number'),
    ('stiffness_entry_null', arm_stiffness_entry(0, 0, None), ARM,
     'interface.stiffness[0][0]', 'expected a number'),
    ('frequency_text', setter(wing_modes, 'frequencies_hz', [0.5, 'fast', 2.2]), WING,
     'modes.frequencies_hz[1]', 'expected a number'),
    ('participation_text', lambda d: wing_modes(d)['participation'][0].__setitem__(2, 'a'),
     WING, 'modes.participation[0][2]', 'expected a number'),
    # NaN and infinity
    ('mass_nan', setter(mod('Lab'), 'mass', float('nan')), LAB, 'mass', 'must be finite'),
    ('mass_inf', setter(mod('Lab'), 'mass', float('inf')), LAB, 'mass', 'must be finite'),
    ('com_inf', setter(mod('Arm'), 'center_of_mass', [0.0, 0.0, float('-inf')]), ARM,
     'center_of_mass[2]', 'must be finite'),
    ('stiffness_nan', arm_stiffness_entry(3, 3, float('nan')), ARM,
     'interface.stiffness[3][3]', 'must be finite'),
    ('frequency_inf', setter(wing_modes, 'frequencies_hz', [0.5, 1.6, float('inf')]), WING,
     'modes.frequencies_hz[2]', 'must be finite'),
    ('participation_nan', lambda d: wing_modes(d)['participation'][2].__setitem__(
        3, float('nan')), WING, 'modes.participation[2][3]', 'must be finite'),
    ('rpy_nan', setter(lab_itf, 'rpy', [0.0, float('nan'), 0.0]), LAB, 'interface.rpy[1]',
     'must be finite'),
    # physical checks
    ('mass_zero', setter(mod('Lab'), 'mass', 0.0), LAB, 'mass', 'must be > 0'),
    ('mass_negative', setter(mod('Core'), 'mass', -5.0), CORE, 'mass', 'must be > 0'),
    ('appendage_mass_zero', setter(wing, 'mass', 0), WING, 'mass', 'must be > 0'),
    ('inertia_not_pd', setter(mod('Lab'), 'inertia', [900.0, 5000.0, -5000.0, 0, 0, 0]), LAB,
     'inertia', 'not positive definite'),
    ('inertia_singular', setter(mod('Lab'), 'inertia', [0.0, 3200.0, 3200.0, 0, 0, 0]), LAB,
     'inertia', 'not positive definite'),
    ('inertia_not_pd_about_com', setter(wing, 'inertia', [33.0, 100.0, 100.0, 0, 0, 0]), WING,
     'inertia', 'not positive definite about the centre of mass'),
    ('inertia_products_not_pd', setter(mod('Arm'), 'inertia', [2.0, 70.0, 70.0, 0, 0, 69.0]),
     ARM, 'inertia', 'not positive definite'),
    ('triangle_inequality', setter(mod('Core'), 'inertia', [1000.0, 1000.0, 3000.0, 0, 0, 0]),
     CORE, 'inertia', 'triangle inequality'),
    ('stiffness_not_symmetric', arm_stiffness_entry(1, 5, 2e6), ARM, 'interface.stiffness',
     'not symmetric'),
    ('stiffness_not_psd_diagonal', setter(lab_itf, 'stiffness', [2e7, 1e7, -1e3, 5e7, 2e7,
                                                                 2e7]),
     LAB, 'interface.stiffness', 'not positive semi-definite'),
    ('stiffness_not_psd_coupling', two(arm_stiffness_entry(1, 5, 4e6),
                                       arm_stiffness_entry(5, 1, 4e6)),
     ARM, 'interface.stiffness', 'not positive semi-definite'),
    ('stiffness_negative_definite', setter(lab_itf, 'stiffness', [-1.0] * 6), LAB,
     'interface.stiffness', 'not positive semi-definite'),
    ('damping_not_symmetric', setter(lab_itf, 'damping', [[1, 2, 0, 0, 0, 0]] +
                                     [[0] * i + [1] + [0] * (5 - i) for i in range(1, 6)]),
     LAB, 'interface.damping', 'not symmetric'),
    ('frequency_zero', setter(wing_modes, 'frequencies_hz', [0.0, 1.6, 2.2]), WING,
     'modes.frequencies_hz[0]', 'must be > 0'),
    ('frequency_negative', setter(wing_modes, 'frequencies_hz', [0.5, -1.6, 2.2]), WING,
     'modes.frequencies_hz[1]', 'must be > 0'),
    ('no_modes', two(setter(wing_modes, 'frequencies_hz', []),
                     setter(wing_modes, 'participation', [])),
     WING, 'modes.frequencies_hz', 'no modes'),
    ('modal_mass_zero', setter(wing_modes, 'modal_masses', [1.0, 0.0, 1.0]), WING,
     'modes.modal_masses[1]', 'must be > 0'),
    ('damping_ratio_negative', setter(wing_modes, 'damping_ratios', [0.01, -0.01, 0.01]),
     WING, 'modes.damping_ratios[1]', 'must be >= 0'),
    ('effective_mass_exceeds_mass', scale_participation(1.3, column=2), WING,
     'modes.participation', 'effective mass exceeds'),
    ('effective_inertia_exceeds', scale_participation(15.0, column=3), WING,
     'modes.participation', 'effective mass exceeds'),
    ('effective_mass_all', scale_participation(10.0), WING, 'modes.participation',
     'effective mass exceeds'),
    # topology and names
    ('zero_primaries', zero_primaries, None, 'modules', 'exactly one module.*found 0'),
    ('two_primaries', two_primaries, None, 'modules', 'exactly one module.*found 2'),
    ('no_modules', setter(lambda d: d, 'modules', []), None, 'modules', 'found 0'),
    ('unknown_parent', setter(mod('Arm'), 'parent', 'Nope'), ARM, 'parent',
     "unknown module 'Nope'"),
    ('unknown_appendage_parent', setter(wing, 'parent', 'Nope'), WING, 'parent',
     "unknown module 'Nope'"),
    ('appendage_parent_is_appendage', setter(wing, 'parent', 'Wing'), WING, 'parent',
     'rigid modules'),
    ('unknown_load_point_parent', setter(lambda d: d['load_points'][0], 'parent', 'Nope'),
     "load point 'dock'", 'parent', "unknown module 'Nope'"),
    ('cycle', cycle, "module '[XY]'", 'parent', 'cycle'),
    ('self_parent', setter(mod('Arm'), 'parent', 'Arm'), ARM, 'parent', 'cycle'),
    ('duplicate_module', duplicate_module, LAB, 'name', 'duplicate name'),
    ('duplicate_across_kinds', setter(wing, 'name', 'Lab'), "appendage 'Lab'", 'name',
     'duplicate name'),
    ('duplicate_node', lambda d: wing(d)['nodes'].append(copy.deepcopy(wing(d)['nodes'][0])),
     WING, 'nodes[1].name', 'duplicate node name'),
    ('invalid_name', setter(mod('Lab'), 'name', 'Lab module'), r'modules\[1\]', 'name',
     'not a valid name'),
    ('format_version', setter(lambda d: d, 'format_version', 2), None, 'format_version',
     'unsupported version'),
    ('damping_override_order', setter(lambda d: d['damping'], 'modes',
                                      [{'first': 3, 'last': 2, 'ratio': 0.01}]),
     'damping', 'modes[0].last', 'below first'),
]


def write(tmp_path, data, name='bad.yaml'):
    """Write ``data`` as YAML and return the path (as a string)."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


def mutated(mutation):
    """Return a mutated deep copy of the base model."""
    data = copy.deepcopy(BASE)
    mutation(data)
    return data


def check_message(exc, path, component, field, fragment):
    """Assert that the one-line message names the file, the component and the field."""
    text = str(exc)
    assert '\n' not in text
    assert text.startswith(f'{path}: ')
    assert exc.source == path
    if component is not None:
        assert re.fullmatch(component, exc.component), text
        assert re.search(f'{path}: {component}, ', text), text
    if field is not None:
        assert exc.field == field, text
        assert f"field '{field}': " in text
    assert re.search(fragment, exc.message), text


def test_base_model_is_valid(tmp_path):
    station = load_model(write(tmp_path, BASE))
    assert [m.name for m in station.modules] == ['Core', 'Lab', 'Arm']


@pytest.mark.parametrize('mutation,component,field,fragment',
                         [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_model(tmp_path, mutation, component, field, fragment):
    path = write(tmp_path, mutated(mutation))
    with pytest.raises(ModelError, match=fragment) as info:
        load_model(path)
    check_message(info.value, path, component, field, fragment)


@pytest.mark.parametrize('mutation,component,field,fragment',
                         [c[1:] for c in CASES[::7]], ids=[c[0] for c in CASES[::7]])
def test_bad_model_as_data(mutation, component, field, fragment):
    # model_from_dict names its source just as load_model names the file.
    with pytest.raises(ModelError, match=fragment) as info:
        model_from_dict(mutated(mutation), source='given.yaml')
    check_message(info.value, 'given.yaml', component, field, fragment)


@pytest.mark.parametrize('text,fragment', [
    ('name: [unclosed\nmodules: []\n', 'malformed YAML at line'),
    ('name: x\n  modules: - a\n', 'malformed YAML'),
    ('- just\n- a list\n', 'expected a mapping at the top level'),
    ('', 'expected a mapping at the top level, got nothing'),
    ('name: x\nmodules: !!python/object:os.system {}\n', 'malformed YAML'),
], ids=['unclosed', 'bad_indent', 'list', 'empty', 'unsafe_tag'])
def test_malformed_yaml(tmp_path, text, fragment):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ModelError, match=fragment) as info:
        load_model(str(path))
    assert str(info.value).startswith(f'{path}: ')
    assert '\n' not in str(info.value)


def test_binary_file(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_bytes(b'\xff\xfe\x00name: \x80\x81')
    with pytest.raises(ModelError, match='malformed YAML') as info:
        load_model(str(path))
    assert str(info.value).startswith(f'{path}: ')


def test_missing_file(tmp_path):
    path = str(tmp_path / 'nowhere.yaml')
    with pytest.raises(ModelError, match='cannot read file') as info:
        load_model(path)
    assert str(info.value).startswith(f'{path}: ')


def test_too_large_for_memory(tmp_path, monkeypatch):
    path = write(tmp_path, BASE)
    station = load_model(path)
    with pytest.raises(ModelError, match='too large for memory') as info:
        check_memory(station, limit_bytes=1000)
    assert str(info.value).startswith(f'{path}: ')
    assert info.value.field == 'modules'
    check_memory(station, limit_bytes=10 ** 9)          # fits easily
    # The guard reads the host's memory; validation does not (see test_schema.py).
    monkeypatch.setattr(memory_module, 'available_memory_bytes', lambda: 1000)
    with pytest.raises(ModelError, match=r'too large for memory.*\d+ DOF') as info:
        check_memory(load_model(path))
    assert str(info.value).startswith(f'{path}: ')


def test_failed_load_leaves_the_data_untouched():
    # Nothing half-loaded: a failing model changes nothing, a loaded one keeps its own copy.
    for case in ('effective_mass_all', 'cycle', 'stiffness_not_symmetric', 'two_primaries'):
        data = mutated(next(c[1] for c in CASES if c[0] == case))
        before = copy.deepcopy(data)
        with pytest.raises(ModelError):
            model_from_dict(data)
        assert data == before
    data = copy.deepcopy(BASE)
    station = model_from_dict(data)
    data['modules'][1]['mass'] = 1.0
    data['modules'][1]['interface']['stiffness'][0] = 0.0
    assert station.modules[1].mass == 800.0
    assert station.modules[1].interface.stiffness[0, 0] == 2e7
    assert station.raw['modules'][1]['mass'] == 800.0


def test_errors_are_one_documented_family():
    assert issubclass(ModelError, DiscusError)
    assert issubclass(ModelError, ValueError)


# ----------------------------------------------------------------------------- command line

def run_main(argv, capsys):
    """Run ``discus`` in-process; return (status, stdout, stderr)."""
    status = cli.main(argv)
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize('mutation,component,field,fragment',
                         [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_cli_bad_model_in_process(tmp_path, capsys, mutation, component, field, fragment):
    path = write(tmp_path, mutated(mutation))
    status, out, err = run_main(['modes', path], capsys)
    assert status == 2
    assert out == ''
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert path in lines[0]
    assert re.search(fragment, lines[0])


def test_cli_too_large_in_process(tmp_path, capsys, monkeypatch):
    path = write(tmp_path, BASE)
    monkeypatch.setattr(memory_module, 'available_memory_bytes', lambda: 1000)
    status, out, err = run_main(['modes', path, '--json'], capsys)
    assert status == 2
    assert out == ''
    assert len(err.splitlines()) == 1
    assert 'too large for memory' in err


SUBPROCESS_CASES = ['unknown_module_key', 'stiffness_nan', 'inertia_not_pd', 'cycle',
                    'effective_mass_exceeds_mass', 'two_primaries']


@pytest.mark.parametrize('case', SUBPROCESS_CASES + ['malformed', 'missing_file'])
def test_cli_bad_model_subprocess(tmp_path, case):
    if case == 'malformed':
        path = tmp_path / 'bad.yaml'
        path.write_text('name: [unclosed\n')
        path = str(path)
    elif case == 'missing_file':
        path = str(tmp_path / 'nowhere.yaml')
    else:
        mutation = next(c[1] for c in CASES if c[0] == case)
        path = write(tmp_path, mutated(mutation))
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'modes', path],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ''
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert 'Traceback' not in proc.stderr
    assert path in lines[0]
