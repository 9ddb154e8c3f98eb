"""
An appendage's ``internal_loads`` in a model file: checked like every other field.

The loads are per unit of the appendage's cantilever modal coordinates; a model with them
reports them by name (``ResponseModel.internal_load_names``), in model order. Every bad
entry gets one ModelError naming the file, the appendage and the field.
"""

import copy

from discus_ros.core.errors import ModelError
from discus_ros.core.model import model_from_dict
from discus_ros.core.response import ResponseModel, ResponseSimulator
import numpy as np
import pytest

BASE = {
    'name': 'internal loads',
    'modules': [{'name': 'Core', 'mass': 2000.0, 'center_of_mass': [0.0, 0.0, 0.0],
                 'inertia': [4000.0, 9000.0, 9000.0, 0.0, 0.0, 0.0]}],
    'appendages': [{
        'name': 'Wing', 'parent': 'Core', 'mount': {'position': [0.0, 2.0, 0.0]},
        'mass': 100.0, 'center_of_mass': [5.0, 0.0, 0.0],
        'inertia': [33.0, 3333.0, 3366.0, 0.0, 0.0, 0.0],
        'modes': {'frequencies_hz': [0.5, 1.6],
                  'participation': [[0.0, 0.0, 7.83, 0.0, -56.9, 0.0],
                                    [0.0, 7.83, 0.0, 0.0, 0.0, 56.9]]},
        'internal_loads': [{'name': 'root_my', 'quantity': 'moment', 'modes': [-560.0, 0.0]},
                           {'name': 'root_fz', 'quantity': 'force', 'modes': [77.0, 0.0]}]}],
}


def test_internal_loads_are_read_and_recovered_by_name():
    station = model_from_dict(copy.deepcopy(BASE))
    loads = station.appendages[0].internal_loads
    assert [(ld.name, ld.quantity) for ld in loads] == [
        ('root_my', 'moment'), ('root_fz', 'force')]
    model = ResponseModel(station, damping_ratio=0.0, residual_correction=False)
    assert model.internal_load_names == ['Wing.root_my', 'Wing.root_fz']
    assert model.internal_load_quantities == ['moment', 'force']
    sim = ResponseSimulator(model)
    sim.step(0.05, {'Core': [0.0, 0.0, 500.0, 0.0, 0.0, 0.0]})
    # The loads are the coefficients times the appendage's first modal coordinate (the only
    # one they name), read back from the assembled coordinates x = Phi y.
    col = model.system.components[1].dofs
    eta = (model.basis @ sim.modal_coordinates()[0])[col]
    got = sim.internal_loads()
    assert got['Wing.root_my'] == pytest.approx(-560.0 * eta[0], rel=1e-12)
    assert got['Wing.root_fz'] == pytest.approx(77.0 * eta[0], rel=1e-12)
    assert abs(eta[0]) > 0


@pytest.mark.parametrize('mutate, field, message', [
    (lambda a: a.update(internal_loads={'name': 'x'}), 'internal_loads',
     'expected a list, got dict'),
    (lambda a: a['internal_loads'][1].update(name='root_my'), 'internal_loads[1].name',
     "duplicate internal load name 'root_my'"),
    (lambda a: a['internal_loads'][0].update(name='root my'), 'internal_loads[0].name',
     'is not a valid name'),
    (lambda a: a['internal_loads'][0].update(quantity='torque'), 'internal_loads[0].quantity',
     "expected one of force, moment, stress, got 'torque'"),
    (lambda a: a['internal_loads'][0].update(modes=[1.0]), 'internal_loads[0].modes',
     'expected 2'),
    (lambda a: a['internal_loads'][0].update(modes=[1.0, float('nan')]),
     'internal_loads[0].modes', 'finite'),
    (lambda a: a['internal_loads'][0].pop('quantity'), 'internal_loads[0].quantity', 'missing'),
])
def test_a_bad_internal_load_names_the_appendage_and_the_field(mutate, field, message):
    data = copy.deepcopy(BASE)
    mutate(data['appendages'][0])
    with pytest.raises(ModelError) as err:
        model_from_dict(data, 'station.yaml')
    text = str(err.value)
    assert "appendage 'Wing'" in text and field in text and message in text, text
    assert '\n' not in text


def test_scenario_peaks_of_internal_loads_are_the_largest_samples(tmp_path):
    # A linear wrench history (the scenario's step-by-step path) and a constant wrench after
    # it (the vectorised run): the peaks the run reports equal the largest magnitude of the
    # loads of every step, recorded through the sink, and their times, with one name set in
    # both paths (the NamedPeaks merge).
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    station = model_from_dict(copy.deepcopy(BASE))
    history = tmp_path / 'push.csv'
    history.write_text('time,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0\n0.4,0,0,800,0,0,0\n'
                       '0.5,0,0,0,0,0,0\n')
    scenario = scenario_from_dict({'events': [
        {'time': 0.0, 'wrench': {'frame': 'Core', 'file': str(history)}},
        {'time': 1.0, 'wrench': {'frame': 'Core', 'value': [0, 0, -300, 0, 0, 0]}}]},
        str(tmp_path / 'scenario.yaml'))
    times, values = [], []

    def sink(model, rec):
        times.extend(rec.times)
        values.extend(rec.internal_loads)

    result = run_scenario(station, scenario, 3.0, 0.01, {'damping_ratio': 0.0}, sink=sink)
    values, times = np.abs(np.array(values)), np.array(times)
    assert len(times) == 300 and values.shape == (300, 2)
    for k, name in enumerate(['Wing.root_my', 'Wing.root_fz']):
        peak, at = result.internal_load_peaks[name]
        assert peak == pytest.approx(values[:, k].max(), rel=1e-12)
        assert at == pytest.approx(times[values[:, k].argmax()], abs=1e-9)
