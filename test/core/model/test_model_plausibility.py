"""
Slips a careless integrator makes in a model file: refused (or accepted) with the reason.

Each case starts from the example station and changes one field; the line names the
file, the component and the field.
"""

import copy

from discus_ros.cli import main as cli_main
from discus_ros.core.errors import ModelError
from discus_ros.core.inputs import dump
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import solve_modes
import numpy as np
import pytest
from response_reference import EXAMPLE


@pytest.fixture(scope='module')
def base():
    return load_model(EXAMPLE).raw_copy()


def edited(base, edit):
    data = copy.deepcopy(base)
    edit(data)
    return data


def test_rpy_in_degrees_is_refused(base):
    def edit(d):
        d['appendages'][0]['mount']['rpy'] = [0.0, 0.0, 90.0]
    with pytest.raises(ModelError) as info:
        model_from_dict(edited(base, edit))
    assert str(info.value) == ("<dict>: appendage 'WingA', field 'mount.rpy[2]': 90 is beyond "
                               '2 pi: angles are in radians (90 deg = 1.5708 rad)')


def test_stiffness_typo_is_refused_not_counted_as_mechanisms(base):
    # 3e80 in one DOF used to give "11 rigid-body modes" and elastic modes at 2e20 Hz.
    def edit(d):
        d['modules'][1]['interface']['stiffness'] = [2e8, 1e8, 1e8, 3e80, 2e8, 2e8]
    with pytest.raises(ModelError, match=r"module 'Lab', field 'interface.stiffness': "
                                         r'eigenvalue 3e\+80 is beyond 1e\+24'):
        model_from_dict(edited(base, edit))


def test_rigid_looking_stiffness_is_accepted(base):
    def edit(d):
        d['modules'][1]['interface']['stiffness'] = [1e20] * 6
    result = solve_modes(model_from_dict(edited(base, edit)))
    assert result.rigid_body_modes == 6


def test_seven_digit_export_is_symmetric_enough(base):
    # A 6x6 written with 7 significant digits: the two coupling terms differ by ~1e-7.
    def edit(d):
        k = d['modules'][2]['interface']['stiffness']
        k[1][5], k[5][1] = 1.000000e6, 1.0000001e6
    station = model_from_dict(edited(base, edit))
    k = station.modules[2].interface.stiffness
    assert k[1, 5] == k[5, 1] == pytest.approx(1.00000005e6)


def test_asymmetry_message_tells_the_entries_apart(base):
    def edit(d):
        k = d['modules'][2]['interface']['stiffness']
        k[1][5], k[5][1] = 1.0e6, 1.00002e6
    with pytest.raises(ModelError) as info:
        model_from_dict(edited(base, edit))
    assert 'entry [1][5] = 1000000, [5][1] = 1000020; relative tolerance 1e-06' in \
        str(info.value)


def test_duplicate_name_message_reads_well(base):
    def edit(d):
        d['appendages'][1]['name'] = 'WingA'
    with pytest.raises(ModelError, match=r'duplicate name \(also an appendage\)'):
        model_from_dict(edited(base, edit))


def test_zero_stiffness_interface_counts_mechanisms_apart(base, capsys, tmp_path):
    data = edited(base, lambda d: d['modules'][2]['interface'].update(stiffness=[0.0] * 6))
    result = solve_modes(model_from_dict(data))
    assert (result.rigid_body_modes, result.mechanism_modes) == (12, 6)
    assert np.all(np.isfinite(result.frequencies_hz))
    path = tmp_path / 'free_arm.yaml'
    path.write_text(dump(data))
    assert cli_main(['modes', str(path)]) == 0
    assert '6 rigid-body modes and 6 mechanism modes' in capsys.readouterr().out
