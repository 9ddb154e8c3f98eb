"""
Calibration with mode pairing by MAC: a known permutation of swapped targets is recovered.

The targets are the modes of a known model (the example station with known
scale factors, written out by hand in calibration_harness.py), listed in a
shuffled order, with their shapes at module frames and appendage nodes.
"""

import copy

from calibration_harness import example_data, TRUE, truth_data
from discus_ros.cli import main
from discus_ros.core.calibration import (calibrate, mac_matrix, measured_map, pair_by_mac, Target,
                                         targets_from_dict)
from discus_ros.core.errors import ModelError
from discus_ros.core.inputs import dump
from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import solve_modes
import numpy as np
import pytest
import yaml

FRAMES = ('Core', 'Lab', 'Arm', 'WingA/tip', 'WingB/tip')
MEASURED = [{'frame': f, 'dofs': ['x', 'y', 'z', 'rx', 'ry', 'rz']} for f in FRAMES]
#: Target k (mode k + 1) is the truth's mode PERM[k] + 1: neighbours swapped.
PERM = [1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14, 17, 16]


def _with_nodes(data):
    """Give WingB the node of WingA (same appendage-frame shapes)."""
    data = copy.deepcopy(data)
    data['appendages'][1]['nodes'] = copy.deepcopy(data['appendages'][0]['nodes'])
    return data


def _truth_shapes():
    station = model_from_dict(_with_nodes(truth_data()))
    result = solve_modes(station)
    meas = tuple((f, tuple(range(6))) for f in FRAMES)
    return result, measured_map(station, result.system, meas) @ result.shapes


def _mac_targets(**extra):
    result, shapes = _truth_shapes()
    doc = {'pairing': 'mac', 'measured': copy.deepcopy(MEASURED),
           'modes': [{'mode': k + 1, 'frequency_hz': float(result.frequencies_hz[p]),
                      'shape': [float(v) for v in shapes[:, p]]}
                     for k, p in enumerate(PERM)],
           'parameters': [{'name': n, 'bounds': [0.2, 5.0]} for n in TRUE]}
    doc.update(extra)
    return doc


def test_mac_matrix_definition():
    a = np.array([[1.0, 0.0], [2.0, 1.0], [0.0, 3.0]])
    b = np.column_stack([-2.0 * a[:, 0], [1.0, 1.0, 1.0], np.zeros(3)])
    mac = mac_matrix(a, b)
    # |a0.b|^2 / (|a0|^2 |b|^2), by hand: scale and sign do not matter.
    assert mac[0, 0] == pytest.approx(1.0)
    assert mac[0, 1] == pytest.approx(9.0 / (5.0 * 3.0))
    assert mac[1, 1] == pytest.approx(16.0 / (10.0 * 3.0))
    assert mac[0, 2] == mac[1, 2] == 0.0


def test_pair_by_mac_recovers_the_permutation():
    _, shapes = _truth_shapes()
    rng = np.random.default_rng(7)
    noisy = shapes * (1.0 + 0.02 * rng.standard_normal(shapes.shape))
    targets = [Target(k + 1, 1.0, shape=tuple(noisy[:, p])) for k, p in enumerate(PERM)]
    index, macs = pair_by_mac(targets, shapes)
    assert index == PERM
    assert min(macs) > 0.99
    # A target unlike every mode is left unpaired (its best MAC reported), one without a
    # shape takes the mode left over.
    odd = Target(19, 1.0, shape=tuple(rng.standard_normal(len(shapes))))
    index, macs = pair_by_mac(targets[:-1] + [odd, Target(20, 1.0)], shapes, threshold=0.9)
    assert index == PERM[:-1] + [None, PERM[-1]]
    assert macs[-2] < 0.9 and macs[-1] is None


def test_calibrate_by_mac_recovers_parameters_order_pairing_does_not():
    station = model_from_dict(_with_nodes(example_data()), 'example.yaml')
    fit = calibrate(station, targets_from_dict(_mac_targets(), 'targets.yaml'))
    np.testing.assert_allclose(fit.values, list(TRUE.values()), rtol=1e-5)
    assert [i for _, i, _, _ in fit.after] == [p + 1 for p in PERM]
    assert min(fit.mac_after) > 0.999999
    assert fit.rms_percent(fit.after) < 1e-4
    # The same targets paired by order are fitted to the wrong modes.
    wrong = calibrate(station, targets_from_dict(_mac_targets(pairing='order'), 'targets'))
    assert wrong.rms_percent(wrong.after) > 1.0
    assert not np.allclose(wrong.values, list(TRUE.values()), rtol=1e-2)


def test_unpaired_target_reported_and_not_fitted(tmp_path, capsys):
    doc = _mac_targets(mac_threshold=0.8)
    rng = np.random.default_rng(3)
    doc['modes'][-1].update(frequency_hz=60.0,
                            shape=[float(v) for v in rng.standard_normal(30)])
    model = tmp_path / 'model.yaml'
    model.write_text(dump(_with_nodes(example_data())))
    targets = tmp_path / 'targets.yaml'
    targets.write_text(yaml.safe_dump(doc))
    out = tmp_path / 'out.yaml'
    assert main(['calibrate', str(model), '--targets', str(targets), '-o', str(out)]) == 0
    report = capsys.readouterr().out
    assert 'Targets (mac pairing)' in report and ' MAC ' in report
    assert 'unpaired (MAC below 0.8)' in report
    assert 'Unpaired targets (MAC below 0.8, not fitted): 18' in report
    assert 'RMS difference: before' in report and 'after 0.00 %' in report


@pytest.mark.parametrize('change, match', [
    (lambda d: d['measured'][0].update(frame='Nowhere'), "unknown frame 'Nowhere'"),
    (lambda d: d['measured'][0].update(dofs=['x', 'q']), 'distinct DOF names'),
    (lambda d: d['measured'][1].update(frame='Core'), 'given twice'),
    (lambda d: d['modes'][0].update(shape=[1.0, 2.0]), 'expected 30'),
    (lambda d: d['modes'][0].update(shape=[0.0] * 30), 'all zero'),
    (lambda d: d.pop('measured'), "needs the top-level 'measured'"),
    (lambda d: d.update(mac_threshold=1.5), r'in \[0, 1\]'),
    (lambda d: d.update(mac_threshold=1.0), 'paired targets'),
], ids=lambda v: v if isinstance(v, str) else '')
def test_bad_mac_targets(change, match):
    doc = _mac_targets()
    change(doc)
    station = model_from_dict(_with_nodes(example_data()), 'example.yaml')
    with pytest.raises((ModelError, Exception), match=match) as info:
        calibrate(station, targets_from_dict(doc, 'targets.yaml'))
    assert '\n' not in str(info.value)
