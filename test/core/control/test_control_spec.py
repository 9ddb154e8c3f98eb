"""
The ``control:`` and ``sensors:`` sections: what loads, and one line per bad field.

Every bad case is a mutation of a valid model with both loop forms and a sensor, written
to ``tmp_path``: ``load_model`` raises one ModelError naming the file, the loop (or sensor)
and the field, and ``discus modes`` exits 2 with that line alone on stderr.
"""

import copy
import os

from discus_ros import cli
from discus_ros.core.control import AttitudeLaw, LinearController, Sensor
from discus_ros.core.errors import ModelError
from discus_ros.core.model import load_model
import numpy as np
import pytest
import yaml

BASE = {
    'name': 'control spec',
    'modules': [
        {'name': 'Core', 'mass': 2000.0, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': [4000.0, 9000.0, 9000.0, 0.0, 0.0, 0.0]},
        {'name': 'Lab', 'parent': 'Core', 'mass': 800.0, 'center_of_mass': [2.0, 0.0, 0.0],
         'inertia': [900.0, 5000.0, 5000.0, 0.0, 0.0, 0.0],
         'interface': {'position': [3.0, 0.0, 0.0], 'stiffness': [2e7, 1e7, 1e7, 5e7, 2e7, 2e7]}},
    ],
    'appendages': [
        {'name': 'Wing', 'parent': 'Core', 'mount': {'position': [0.0, 2.0, 0.0]},
         'mass': 100.0, 'center_of_mass': [5.0, 0.0, 0.0],
         'inertia': [33.0, 3333.0, 3366.0, 0.0, 0.0, 0.0],
         'modes': {'frequencies_hz': [0.5], 'participation': [[0.0, 0.0, 7.83, 0.0, -56.9, 0.0]]},
         'nodes': [{'name': 'tip', 'position': [10.0, 0.0, 0.0],
                    'shapes': [[0.0, 0.0, 0.2, 0.0, -0.03, 0.0]]}]},
    ],
    'load_points': [{'name': 'dock', 'parent': 'Lab', 'position': [8.0, 0.0, 0.0]},
                    {'name': 'visitor_port', 'parent': 'Visitor', 'position': [1.0, 0.0, 0.0]}],
    'vehicles': [{'name': 'Visitor', 'parent': 'Lab', 'mass': 400.0,
                  'center_of_mass': [1.0, 0.0, 0.0], 'inertia': [300.0, 900.0, 900.0, 0, 0, 0],
                  'interface': {'position': [8.0, 0.0, 0.0], 'stiffness': [3e6] * 6}}],
    'control': [
        {'name': 'attitude', 'sensor': 'Lab', 'actuator': 'Core', 'kp': [1e3, 2e3, 3e3],
         'kd': 4e3, 'ki': [0.0, 0.0, 10.0]},
        {'name': 'damper', 'controller': 'damper.npz', 'inputs': ['velocity:Wing/tip.wz'],
         'outputs': ['dock.mz'], 'gain': 0.5},
    ],
    'sensors': [{'name': 'imu_lab', 'frame': 'Lab'}, {'name': 'imu_tip', 'frame': 'Wing/tip'}],
}


def write(tmp_path, data, controller=None):
    """Write the model and its controller file (A, B, C, D of a 1-state lag by default)."""
    arrays = controller if controller is not None else {
        'A': [[-1.0]], 'B': [[1.0]], 'C': [[-50.0]], 'D': [[0.0]]}
    np.savez(tmp_path / 'damper.npz', **arrays)
    path = tmp_path / 'station.yaml'
    path.write_text(yaml.safe_dump(data))
    return os.fspath(path)


def test_valid_sections_load(tmp_path):
    st = load_model(write(tmp_path, BASE))
    att, damper = st.control
    assert isinstance(att, AttitudeLaw) and isinstance(damper, LinearController)
    np.testing.assert_array_equal(att.kp, [1e3, 2e3, 3e3])
    np.testing.assert_array_equal(att.kd, [4e3] * 3)          # one number: all three axes
    np.testing.assert_array_equal(att.ki, [0.0, 0.0, 10.0])
    assert damper.input_names == ('velocity:Wing/tip.wz',)
    assert damper.output_names == ('dock.mz',) and damper.gain == 0.5
    assert damper.A.shape == (1, 1) and damper.D.shape == (1, 1)
    assert st.sensors == (Sensor('imu_lab', 'Lab'), Sensor('imu_tip', 'Wing/tip'))
    # A loop on a vehicle's frame is valid: it closes when the vehicle docks.
    data = copy.deepcopy(BASE)
    data['control'][0]['actuator'] = 'visitor_port'
    data['sensors'][0]['frame'] = 'Visitor'
    assert load_model(write(tmp_path, data)).control[0].actuator == 'visitor_port'
    # Without ki (the attitude law is then PD) and without the sections at all.
    del data['control'][0]['ki']
    assert not load_model(write(tmp_path, data)).control[0].ki.any()
    plain = {k: v for k, v in BASE.items() if k not in ('control', 'sensors')}
    st = load_model(write(tmp_path, plain))
    assert st.control == () and st.sensors == ()


def _set(path, value):
    def mutate(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        if value is _DELETE:
            del node[path[-1]]
        else:
            node[path[-1]] = value
    return mutate


_DELETE = object()

CASES = [
    # (mutation, component, field, message fragment)
    (_set(('control', 0, 'sensor'), 'Nowhere'), "control loop 'attitude'", 'sensor',
     "unknown frame 'Nowhere'"),
    (_set(('control', 0, 'actuator'), 'Wing'), "control loop 'attitude'", 'actuator',
     "unknown wrench frame 'Wing' (an appendage mount, not a wrench frame)"),
    (_set(('control', 0, 'kp'), [1.0, 2.0]), "control loop 'attitude'", 'kp',
     'expected 3 numbers, got 2'),
    (_set(('control', 0, 'kd'), [1.0, -2.0, 3.0]), "control loop 'attitude'", 'kd[1]',
     'must be >= 0'),
    (_set(('control', 0, 'ki'), [1.0, float('nan'), 3.0]), "control loop 'attitude'", 'ki[1]',
     'must be finite'),
    (_set(('control', 0, 'kp'), 'high'), "control loop 'attitude'", 'kp', 'expected a list'),
    (_set(('control', 0, 'gain'), -1.0), "control loop 'attitude'", 'gain', 'must be >= 0'),
    (_set(('control', 0, 'kd'), _DELETE), "control loop 'attitude'", 'kd', 'missing'),
    (_set(('control', 0, 'bandwidth'), 1.0), "control loop 'attitude'", 'bandwidth',
     'unknown key'),
    (_set(('control', 1, 'name'), 'attitude'), "control loop 'attitude'", 'name',
     'duplicate loop name'),
    (_set(('control', 0, 'name'), '3axis'), 'control[0]', 'name', 'not a valid name'),
    (_set(('control', 1, 'inputs'), ['velocity:Wing/tip.vq']), "control loop 'damper'",
     'inputs[0]', "unknown component 'vq'"),
    (_set(('control', 1, 'inputs'), ['speed:Wing/tip.wz']), "control loop 'damper'",
     'inputs[0]', 'is not a signal KIND:NAME.COMPONENT'),
    (_set(('control', 1, 'inputs'), ['pose:dock.rx']), "control loop 'damper'", 'inputs[0]',
     "unknown pose frame 'dock'"),
    (_set(('control', 1, 'inputs'), ['load:Core.fx']), "control loop 'damper'", 'inputs[0]',
     "unknown interface child 'Core'"),
    (_set(('control', 1, 'inputs'), ['pose:Lab.rx', 'pose:Lab.rx']), "control loop 'damper'",
     'inputs[1]', 'given twice'),
    (_set(('control', 1, 'outputs'), ['dock.tz']), "control loop 'damper'", 'outputs[0]',
     "unknown component 'tz'"),
    (_set(('control', 1, 'outputs'), []), "control loop 'damper'", 'outputs',
     'expected a non-empty list'),
    (_set(('control', 1, 'controller'), 'missing.npz'), "control loop 'damper'", 'controller',
     'cannot read file'),
    (_set(('control', 1, 'controller'), 'damper.mat'), "control loop 'damper'", 'controller',
     'expected a .npz file'),
    (_set(('control',), {'name': 'x'}), None, 'control', 'expected a list of loops'),
    (_set(('sensors', 1, 'frame'), 'Wing/root'), "sensor 'imu_tip'", 'frame',
     "unknown frame 'Wing/root'"),
    (_set(('sensors', 1, 'name'), 'imu_lab'), "sensor 'imu_lab'", 'name',
     'duplicate sensor name'),
    (_set(('sensors', 0, 'rate'), 100), "sensor 'imu_lab'", 'rate', 'unknown key'),
]


@pytest.mark.parametrize('mutate, component, field, fragment', CASES,
                         ids=[f'{c[2]}:{c[3][:30]}' for c in CASES])
def test_bad_field_is_one_line(tmp_path, capsys, mutate, component, field, fragment):
    data = copy.deepcopy(BASE)
    mutate(data)
    path = write(tmp_path, data)
    with pytest.raises(ModelError) as info:
        load_model(path)
    exc = info.value
    assert exc.source == path and exc.component == component and exc.field == field
    assert fragment in exc.message
    assert cli.main(['modes', path, '--closed-loop']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and fragment in err and path in err


CONTROLLER_CASES = [
    ({'A': [[-1.0]], 'B': [[1.0]], 'C': [[-50.0]]}, 'no array D'),
    ({'A': [[-1.0, 0.0]], 'B': [[1.0]], 'C': [[-50.0]], 'D': [[0.0]]}, 'A is 1 x 2, not square'),
    ({'A': [[-1.0]], 'B': [[1.0, 2.0]], 'C': [[-50.0]], 'D': [[0.0]]},
     'B is 1 x 2, expected 1 x 1 (1 states, 1 inputs, 1 outputs)'),
    ({'A': [[-1.0]], 'B': [[1.0]], 'C': [[-50.0], [1.0]], 'D': [[0.0]]},
     'C is 2 x 1, expected 1 x 1'),
    ({'A': [[-1.0]], 'B': [[1.0]], 'C': [[-50.0]], 'D': [[0.0, 1.0]]},
     'D is 1 x 2, expected 1 x 1'),
    ({'A': [[-1.0]], 'B': [[np.inf]], 'C': [[-50.0]], 'D': [[0.0]]}, 'array B has a non-finite'),
    ({'A': [[-1.0]], 'B': [[1.0]], 'C': [[-50.0]], 'D': [[0.0]], 'dt': 0.01},
     'a discrete controller'),
    ({'A': [-1.0], 'B': [[1.0]], 'C': [[-50.0]], 'D': [[0.0]]}, 'must be a 2-D array'),
    ({'A': np.array([['a']]), 'B': [[1.0]], 'C': [[-50.0]], 'D': [[0.0]]}, 'must be a 2-D array'),
]


@pytest.mark.parametrize('arrays, fragment', CONTROLLER_CASES,
                         ids=[c[1][:30] for c in CONTROLLER_CASES])
def test_bad_controller_file(tmp_path, arrays, fragment):
    path = write(tmp_path, BASE, controller=arrays)
    with pytest.raises(ModelError) as info:
        load_model(path)
    assert info.value.component == "control loop 'damper'"
    assert info.value.field == 'controller'
    assert fragment in info.value.message and 'damper.npz' in info.value.message


def test_controller_file_not_an_npz_and_static_gain(tmp_path):
    data = copy.deepcopy(BASE)
    path = write(tmp_path, data)
    (tmp_path / 'damper.npz').write_bytes(b'not a zip file')
    with pytest.raises(ModelError, match='damper.npz: cannot read'):
        load_model(path)
    # A static gain: no state (A 0 x 0).
    write(tmp_path, data, controller={'A': np.zeros((0, 0)), 'B': np.zeros((0, 1)),
                                      'C': np.zeros((1, 0)), 'D': [[-20.0]]})
    assert load_model(path).control[1].A.shape == (0, 0)


def test_base_model_variants(tmp_path):
    # A variant names its base (relative to itself); its own keys replace the base's.
    plain = {k: v for k, v in BASE.items() if k not in ('control', 'sensors')}
    (tmp_path / 'plain.yaml').write_text(yaml.safe_dump(plain))
    write(tmp_path, BASE)                                   # the controller file
    variant = {'base': 'plain.yaml', 'name': 'with control', 'control': BASE['control'][:1]}
    (tmp_path / 'variant.yaml').write_text(yaml.safe_dump(variant))
    again = {'base': 'variant.yaml', 'sensors': BASE['sensors']}
    (tmp_path / 'again.yaml').write_text(yaml.safe_dump(again))
    st = load_model(tmp_path / 'again.yaml')
    assert st.name == 'with control' and [lp.name for lp in st.control] == ['attitude']
    assert len(st.sensors) == 2 and [m.name for m in st.modules] == ['Core', 'Lab']
    assert 'base' not in st.raw
    # A cycle, a missing base and a base that is not a name: one line each.
    (tmp_path / 'loop.yaml').write_text(yaml.safe_dump({'base': 'loop.yaml'}))
    with pytest.raises(ModelError, match="field 'base': loop.yaml: a cycle"):
        load_model(tmp_path / 'loop.yaml')
    (tmp_path / 'lost.yaml').write_text(yaml.safe_dump({'base': 'nowhere.yaml'}))
    with pytest.raises(ModelError, match='nowhere.yaml: cannot read file'):
        load_model(tmp_path / 'lost.yaml')
    (tmp_path / 'num.yaml').write_text(yaml.safe_dump({'base': 3}))
    with pytest.raises(ModelError, match="field 'base': expected a model file name"):
        load_model(tmp_path / 'num.yaml')
