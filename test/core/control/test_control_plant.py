r"""
The closed-loop plant and the loop's feed-through, against the full-order reference.

``discus plant --closed-loop`` gives the station with its loops closed from disturbance
wrenches to outputs. Its frequency response is compared with that of the independent
full-order closed loop (test/control_reference.py: physical M, K in absolute coordinates,
:math:`H(i\omega) = C (i\omega I - A)^{-1} B`) at frequencies spanning the controlled
rigid-body modes and the elastic ones: relative 1e-8 of the largest gain, where the two
agree to 1e-12 (all modes retained). Its poles are the closed-loop modes of
``discus modes --closed-loop``.
"""

import copy
import os

from control_reference import ClosedLoopReference, CONTROL_STATION
from discus_ros import cli
from discus_ros.core.control import closed_loop_modes, closed_loop_plant
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.plant import input_feedthrough, plant
from discus_ros.core.response import ResponseModel
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
import yaml

ZETA = 0.01
KP, KD, KI = [8.0e3, 1.2e4, 1.0e4], [2.5e4, 3.0e4, 2.0e4], [500.0, 0.0, 800.0]


def data_with(loop):
    data = copy.deepcopy(CONTROL_STATION)
    data['control'] = [loop]
    return data


@pytest.mark.parametrize('sensor', ['Lab', 'Wing/tip'])
def test_closed_loop_frequency_response_matches_reference(sensor):
    loop = {'name': 'att', 'sensor': sensor, 'actuator': 'dock', 'kp': KP, 'kd': KD,
            'ki': KI}
    data = data_with(loop)
    rm = ResponseModel(model_from_dict(data), damping_ratio=ZETA, component_damping=False,
                       residual_correction=False)
    pl = closed_loop_plant(rm, ['Core:mx,my,mz'], ['pose:Lab:rx,ry,rz'])
    assert pl.loops == ('att',)
    assert pl.state_names[-2:] == ('att.int_x', 'att.int_z')
    ref = ClosedLoopReference(data, ZETA)
    a = ref.attitude_loop(sensor, 'dock', KP, KD, KI)
    minv = np.linalg.inv(ref.m)
    b_torque = np.stack([ref.wrench_force('Core', np.eye(6)[3 + i]) for i in range(3)], 1)
    b = np.zeros((a.shape[0], 3))
    b[ref.n:2 * ref.n] = minv @ b_torque
    c = np.zeros((3, a.shape[0]))
    c[:, :ref.n] = ref.rotation_rows('Lab')[0]
    freqs = np.array([0.005, 0.02, 0.05, 0.3, 0.49, 0.7, 1.6, 3.0])
    worst = 0.0
    for f in freqs:
        s = 2j * np.pi * f
        want = c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b)
        got = pl.C @ np.linalg.solve(s * np.eye(pl.A.shape[0]) - pl.A, pl.B) + pl.D
        worst = max(worst, np.abs(got - want).max() / np.abs(want).max())
    assert worst < 1e-8, worst
    # The poles: the closed-loop modes, and the free rigid-body zeros.
    modes = closed_loop_modes(rm)
    poles = pl.poles()
    small = poles[np.abs(poles) < 1e-6]
    assert len(small) == 2 * modes.rigid_body_modes
    lam = np.array([m.eigenvalue for m in modes.modes])
    lam = np.concatenate([lam, np.conj(lam[lam.imag > 0])])
    big = poles[np.abs(poles) >= 1e-6]
    cost = np.abs(big[:, None] - lam[None, :]) / np.abs(lam)
    rows, cols = linear_sum_assignment(cost)
    assert cost[rows, cols].max() < 1e-10


def test_feedthrough_map_is_the_plant_d():
    # F @ input_vector(w) = D w, for every output kind, with the static correction of the
    # truncated modes (8 modes kept: the D of loads and poses is not zero).
    rm = ResponseModel(model_from_dict(data_with({'name': 'a', 'sensor': 'Lab',
                                                  'actuator': 'Core', 'kp': KP, 'kd': KD})),
                       max_modes=8, recovery_dtype=np.float64)
    outputs = ['load:Lab', 'load:Wing', 'pose:Lab', 'pose:Wing/tip', 'velocity:Arm',
               'acceleration:Wing/tip', 'acceleration:Core']
    inputs = ['Core', 'dock', 'Wing/tip']
    f = input_feedthrough(rm, outputs)
    d = plant(rm, inputs, outputs).D
    rng = np.random.default_rng(4)
    w = rng.standard_normal(6 * len(inputs))
    u = rm.input_vector(rm.wrenches({frame: w[6 * i:6 * i + 6]
                                     for i, frame in enumerate(inputs)}))
    np.testing.assert_allclose(f @ u, d @ w, rtol=1e-12, atol=1e-12 * np.abs(d @ w).max())
    assert np.abs(d).max() > 0.0


def test_plant_command_closed_loop(tmp_path, capsys):
    data = data_with({'name': 'att', 'sensor': 'Lab', 'actuator': 'dock', 'kp': KP,
                      'kd': KD, 'ki': KI})
    path = tmp_path / 'station.yaml'
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / 'cl.npz'
    args = ['plant', os.fspath(path), '--input', 'Core:mx', '--output', 'pose:Lab:rx',
            '--closed-loop', '-o', os.fspath(out)]
    assert cli.main(args) == 0
    assert 'loops closed: att' in capsys.readouterr().out
    with np.load(out) as npz:
        a, names = npz['A'], list(npz['state_names'])
        assert list(npz['closed_loop']) == ['att'] and float(npz['dt']) == 0.0
        assert list(npz['input_names']) == ['Core.mx']
    rm = ResponseModel(load_model(path), recovery_dtype=np.float64)
    want = closed_loop_plant(rm, ['Core:mx'], ['pose:Lab:rx'])
    np.testing.assert_array_equal(a, want.A)
    assert names == list(want.state_names)
    # Discrete: the exact zero-order hold of the same closed loop.
    assert cli.main(args[:-2] + ['--discrete', '0.05', '-o', os.fspath(tmp_path / 'd.json')]) \
        == 0
    capsys.readouterr()
    import json
    doc = json.loads((tmp_path / 'd.json').read_text())
    from scipy.linalg import expm
    np.testing.assert_allclose(doc['A'], expm(want.A * 0.05), rtol=1e-10, atol=1e-13)
    assert doc['dt'] == 0.05 and doc['closed_loop'] == ['att']
    # Refused: --flex-only, and a model without loops.
    assert cli.main(args + ['--flex-only']) == 2
    assert '--flex-only' in capsys.readouterr().err
    plain = tmp_path / 'plain.yaml'
    plain.write_text(yaml.safe_dump(CONTROL_STATION))
    assert cli.main(['plant', os.fspath(plain), '--input', 'Core', '--output', 'pose:Lab',
                     '--closed-loop', '-o', os.fspath(out)]) == 2
    assert 'no control loops' in capsys.readouterr().err
