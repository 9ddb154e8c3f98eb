r"""
Control gains as model parameters (``control:LOOP[:kp|kd|ki|gain]``): calibrations, campaigns.

Checked against the rigid-body closed form: a factor *s* on kp multiplies the attitude
mode's natural frequency :math:`\sqrt{k_p/I}` by :math:`\sqrt{s}` and its damping ratio
:math:`k_d/(2\sqrt{k_p I})` by :math:`1/\sqrt{s}`; on both gains (``control:LOOP``,
``control:LOOP:gain``) it multiplies both by :math:`\sqrt s`. A campaign run's loads equal
those of the scenario run on the model with its gains multiplied by the sampled factors by
hand.
"""

import copy
import os
import re

from discus_ros.campaign.runner import run_one
from discus_ros.campaign.sampling import run_seed, sample_factors
from discus_ros.campaign.spec import load_campaign
from discus_ros.core.control import closed_loop_modes
from discus_ros.core.errors import ModelError
from discus_ros.core.inputs import dump
from discus_ros.core.model import apply_parameters, model_from_dict, resolve_parameters
from discus_ros.core.response import ResponseModel
from discus_ros.core.scenario import run_scenario
import numpy as np
import pytest

INERTIA = np.array([1200.0, 2500.0, 3100.0])
KP = np.array([300.0, 900.0, 4000.0])
KD = np.array([500.0, 700.0, 2000.0])
BODY = {'name': 'rigid body', 'modules': [
    {'name': 'B', 'mass': 500.0, 'center_of_mass': [0.0, 0.0, 0.0],
     'inertia': INERTIA.tolist() + [0.0, 0.0, 0.0]}],
    'control': [{'name': 'pd', 'sensor': 'B', 'actuator': 'B', 'kp': KP.tolist(),
                 'kd': KD.tolist()}]}


def rigid_modes(data):
    res = closed_loop_modes(ResponseModel(model_from_dict(data)))
    return sorted((m.frequency_hz, m.damping_ratio) for m in res.modes)


@pytest.mark.parametrize('name, s, f_scale, z_scale', [
    ('control:pd:kp', 4.0, 2.0, 0.5),
    ('control:pd', 0.25, 0.5, 0.5),
    ('control:pd:gain', 1.44, 1.2, 1.2),
])
def test_gain_parameters_scale_the_closed_form(name, s, f_scale, z_scale):
    st = model_from_dict(BODY)
    params = resolve_parameters(st, [(name, None, None)])
    scaled = model_from_dict(apply_parameters(st.raw, st, params, [s]))
    base, got = rigid_modes(BODY), rigid_modes(scaled.raw)
    for (f0, z0), (f, z) in zip(base, got):
        assert f == pytest.approx(f0 * f_scale, rel=1e-12)
        assert z == pytest.approx(z0 * z_scale, rel=1e-12)


@pytest.mark.parametrize('name, fragment', [
    ('control:yaw', "no control loop 'yaw' (loops: pd)"),
    ('control:pd:kq', "loop 'pd' has no gain 'kq'"),
    ('control:pd:ki', 'no integral gain to scale'),
])
def test_bad_gain_parameters(name, fragment):
    with pytest.raises(ModelError, match=re.escape(fragment)):
        resolve_parameters(model_from_dict(BODY), [(name, None, None)])


def test_campaign_disperses_the_gains(tmp_path):
    # Two bodies on a spring, a PD loop on the first, a torque pulse: the spring's load
    # depends on the gains.
    data = {'name': 'pair', 'modules': [
        {'name': 'A', 'mass': 2000.0, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': [800.0, 900.0, 900.0, 0, 0, 0]},
        {'name': 'C', 'parent': 'A', 'mass': 500.0, 'center_of_mass': [1.5, 0, 0],
         'inertia': [100.0, 1500.0, 1500.0, 0, 0, 0],
         'interface': {'position': [3.0, 0.0, 0.0], 'stiffness': [4e6] * 3 + [4e6] * 3}}],
        'control': [{'name': 'att', 'sensor': 'A', 'actuator': 'A', 'kp': [2e3, 3e3, 3e3],
                     'kd': [4e3, 5e3, 5e3]}]}
    (tmp_path / 'pair.yaml').write_text(dump(data))
    (tmp_path / 'pulse.yaml').write_text(dump({'events': [
        {'time': 0.1, 'wrench': {'frame': 'A', 'value': [0, 0, 0, 0, 80.0, 40.0],
                                 'until': 1.0}}]}))
    spec = {'model': 'pair.yaml', 'seed': 11, 'samples': 2, 'duration': 4.0, 'dt': 0.01,
            'damping': 0.01, 'cases': [{'name': 'pulse', 'scenario': 'pulse.yaml'}],
            'dispersions': [{'parameter': 'control:att:kd', 'distribution': 'uniform',
                             'low': 0.5, 'high': 2.0}],
            'record': {'frequencies': 0, 'interface_loads': True}}
    (tmp_path / 'camp.yaml').write_text(dump(spec))
    camp = load_campaign(os.fspath(tmp_path / 'camp.yaml'))
    for run in range(2):
        row = run_one(camp, run)
        (factor,) = sample_factors(camp.dispersions, run_seed(camp.seed, run))
        by_hand = copy.deepcopy(data)
        by_hand['control'][0]['kd'] = [v * factor for v in data['control'][0]['kd']]
        result = run_scenario(model_from_dict(by_hand), camp.cases[0].scenario, 4.0, 0.01,
                              camp.model_options)
        peaks = result.load_peaks['C'][0]
        at = [camp.columns.index(f'peak_C_{c}') for c in ('fx', 'fy', 'fz', 'mx', 'my', 'mz')]
        np.testing.assert_allclose([row[i] for i in at], peaks, rtol=1e-12)
        assert abs(peaks[4]) > 1.0              # the pulse loads the spring
