"""
Physical plausibility at the edge: wrench magnitude bounds and the state-health check.

A finite but absurd wrench (1e308 N) used to be accepted and overflowed the state into NaN
poses; it is refused where it enters, with the bound named. A state poisoned anyway (set by
hand here) is reported by ``ResponseSimulator.health``.
"""

import json

from discus_ros.cli import main as cli_main
from discus_ros.core.errors import InputError
from discus_ros.core.model import load_model
from discus_ros.core.response import MAX_FORCE_N, MAX_TORQUE_NM, ResponseModel, ResponseSimulator
import numpy as np
import pytest
from response_reference import EXAMPLE


@pytest.fixture(scope='module')
def model():
    return ResponseModel(load_model(EXAMPLE))


@pytest.mark.parametrize('wrench, match', [
    ([1e308, 0, 0, 0, 0, 0], r'force 1e\+308 N exceeds the bound 1e\+08 N \(max_force_n\)'),
    ([1e308, 1e308, 1e308, 0, 0, 0], r'force 1.73e\+308 N exceeds'),
    ([0, 0, 0, 0, 0, -2e9], r'torque 2e\+09 N m exceeds the bound 1e\+09 N m \(max_torque_nm\)'),
    ([8e7, 8e7, 0, 0, 0, 0], r'force 1.13e\+08 N exceeds'),       # each part below, norm above
], ids=['huge', 'overflowing-norm', 'torque', 'norm'])
def test_absurd_wrench_is_refused_with_the_bound(model, wrench, match):
    with pytest.raises(InputError, match=match):
        model.wrench('Core', wrench)
    sim = ResponseSimulator(model)
    with pytest.raises(InputError, match=match):
        sim.step(0.1, {'Core': wrench})
    assert not sim.modal_state.any() and sim.time == 0.0


def test_bounds_are_inclusive_and_adjustable():
    st = load_model(EXAMPLE)
    model = ResponseModel(st)
    w = model.wrench('Core', [MAX_FORCE_N, 0, 0, 0, 0, MAX_TORQUE_NM])
    assert w.value[0] == MAX_FORCE_N
    tight = ResponseModel(st, max_force_n=10.0, max_torque_nm=5.0)
    with pytest.raises(InputError, match='max_force_n'):
        tight.wrench('Core', [0, 11.0, 0, 0, 0, 0])
    with pytest.raises(InputError, match='max_force_n must be a finite number > 0'):
        ResponseModel(st, max_force_n=float('inf'))


def test_health_reports_a_poisoned_state(model):
    sim = ResponseSimulator(model)
    sim.step(0.5, {'docking_port': [MAX_FORCE_N, 0, 0, 0, 0, MAX_TORQUE_NM]})
    assert sim.health() is None                 # the largest allowed wrench is a healthy state
    state = sim.modal_state
    state[3] = np.nan
    sim.set_modal_state(np.nan_to_num(state, nan=1e200))
    assert sim.health() == 'modal state beyond 1e+100'
    sim.reset()
    assert sim.health() is None


@pytest.mark.filterwarnings('ignore::RuntimeWarning')     # the maps' products of inf
@pytest.mark.parametrize('value, reason', [(np.nan, 'not finite'), (np.inf, 'not finite'),
                                           (-np.inf, 'not finite'), (-2e100, 'beyond 1e+100')])
def test_health_names_the_vector_and_the_reason(model, value, reason):
    # A state the set-up refuses (set_modal_state checks), forced in as an overflow would.
    for name, attr in (('modal state', '_x'), ('modal velocity', '_v')):
        sim = ResponseSimulator(model)
        getattr(sim, attr)[-1] = value
        sim.hold_input(sim.held_input)       # the outputs follow the state
        assert sim.health() == f'{name} {reason}'
    sim = ResponseSimulator(model)
    sim.hold_input(np.where(np.arange(sim.held_input.size) == sim.held_input.size - 1, value, 0.0))
    assert sim.health() == f'outputs {reason}'


def test_simulate_refuses_an_absurd_wrench_in_one_line(capsys):
    rc = cli_main(['simulate', EXAMPLE, '--wrench', 'docking_port=1e308,0,0,0,0,0',
                   '--duration', '1', '--json'])
    captured = capsys.readouterr()
    assert rc == 2 and captured.out == ''
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and 'exceeds the bound' in err[0], err


def test_simulate_json_is_strict_json(capsys):
    rc = cli_main(['simulate', EXAMPLE, '--wrench', f'docking_port={MAX_FORCE_N:g},0,0,0,0,0',
                   '--duration', '1', '--json'])
    assert rc == 0
    json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(c))


def test_simulate_refuses_a_run_of_absurd_length(capsys):
    rc = cli_main(['simulate', EXAMPLE, '--duration', '1e9', '--dt', '1e-6'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and '1e+15 steps, more than 1e+09' in err[0], err


def test_simulate_refuses_a_response_that_overflows(capsys):
    # A legal force held for 1e160 s drifts beyond any representable pose (0.5 a t^2).
    rc = cli_main(['simulate', EXAMPLE, '--wrench', 'Core=1000,0,0,0,0,0', '--duration',
                   '1e160', '--dt', '1e155'])
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert rc == 2 and captured.out == '' and len(err) == 1, err
    assert 'the response overflowed' in err[0]
