r"""
The closed loop's step in its modal coordinates against the dense exponential of the loop.

:class:`~discus_ros.core.control.modal_step.ModalStep` reorders the exact zero-order hold
of :math:`\dot X = A X + B r`; the reference is scipy's ``expm`` of the augmented matrix
(:meth:`ClosedLoop.discretise`), a separate computation. Skylab's attitude loop (195 states,
the free translations left as double integrators: a defective eigenvalue 0 that no
eigenvector basis spans) and the small station of test/control_reference.py with an
integral pole near zero; a defective closed loop falls back to the dense step. Bounds: the
form's residual bound :data:`AGREEMENT` (1e-9) on transition matrices whose measured
differences are 3e-15 (1 ms) to 2e-11 (1 s: the exponential's own conditioning); stepped
states and loads 1e-9 of their largest value over 5,000 steps (and over 500 after a state is
set), measured 5e-13 to 4e-11 (2026-12-22, numpy 2.4.6).
"""

import copy
import os

from conftest import ROOT
from control_reference import CONTROL_STATION
from discus_ros.core.control import ClosedLoop, ClosedLoopSimulator
from discus_ros.core.control.modal_step import AGREEMENT, ModalStep
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.response import ResponseModel
import numpy as np
import pytest


@pytest.fixture(scope='module')
def skylab():
    station = load_model(os.path.join(ROOT, 'config', 'skylab_control.yaml'))
    return ResponseModel(station, recovery_dtype=np.float64)


def small(ki=(500.0, 0.0, 800.0)):
    data = copy.deepcopy(CONTROL_STATION)
    data['control'] = [{'name': 'att', 'sensor': 'Lab', 'actuator': 'dock',
                        'kp': [8.0e3, 1.2e4, 1.0e4], 'kd': [2.5e4, 3.0e4, 2.0e4],
                        'ki': list(ki)}]
    return ResponseModel(model_from_dict(data), damping_ratio=0.01, component_damping=False)


def relative(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize('dt', [1e-4, 1e-3, 0.05, 1.0])
def test_skylab_step_equals_the_dense_exponential(skylab, dt):
    loop = ClosedLoop(skylab)
    form = loop.modal_step()
    assert form is not None
    assert form.n_block == 6        # the three free translations, each a double integrator
    phi, gamma = loop.discretise(dt)
    assert relative(form.transition(dt), phi) < AGREEMENT
    assert relative(form.W @ form.step(dt)[2], gamma) < AGREEMENT
    assert form.check(dt, phi, gamma)
    assert not form.check(dt, phi * (1 + 1e-6), gamma)     # the check can fail


@pytest.mark.parametrize('ki', [(500.0, 0.0, 800.0), (1e-9, 1e-9, 1e-9)])
def test_small_station_step_equals_the_dense_exponential(ki):
    # ki 1e-9: the integral poles near zero join the dense block, still exact.
    loop = ClosedLoop(small(ki))
    form = loop.modal_step()
    assert form is not None
    for dt in (1e-3, 0.3):
        assert form.check(dt, *loop.discretise(dt))


def test_a_defective_loop_has_no_form_and_steps_densely():
    # A Jordan block away from zero: no eigenvector basis; the form refuses.
    A = np.array([[-1.0, 1.0], [0.0, -1.0]])
    assert ModalStep.of(A, np.eye(2)) is None
    assert ModalStep.of(np.full((2, 2), np.nan), np.eye(2)) is None


def stepped(rm, dense, reads):
    """Step 5,000 times under a pulse; return loads and poses every 1,000 steps, the state."""
    sim = ClosedLoopSimulator(rm, modal=not dense)
    pulse = rm.input_vector(rm.wrenches({'CSM': [0.0, 0.0, 0.0, 50.0, 0.0, 0.0]}))
    rest = rm.input_vector(rm.wrenches({}))
    loads, poses = [], []
    for i in range(5000):
        sim.step_input(1e-3, pulse if i < 300 else rest)
        if reads and i % 7 == 0:
            assert sim.modal_state.size   # forms the state vector in between
        if i % 1000 == 999:
            assert sim.health() is None
            loads.append(sim.interface_load_array().copy())
            # The displacement from the pose at rest (the nominal part would hide it).
            poses.append(sim.pose_arrays()[0] - rm.nominal_positions)
    return np.array(loads), np.array(poses), sim.modal_state, sim.controller_state


def test_modal_steps_equal_dense_steps_whether_read_or_not(skylab):
    want = stepped(skylab, dense=True, reads=False)
    for reads in (False, True):
        got = stepped(skylab, dense=False, reads=reads)
        for g, w in zip(got, want):
            assert relative(g, w) < 1e-9


def test_state_set_between_modal_steps_is_the_one_stepped(skylab):
    # set_modal_state, set_controller_state and reset between steps: the modal
    # coordinates follow the state set, as the dense step does.
    def run(dense):
        sim = ClosedLoopSimulator(skylab, modal=not dense)
        u = skylab.input_vector(skylab.wrenches({'OWS': [0.0, 20.0, 0.0, 0.0, 0.0, 5.0]}))
        for _ in range(50):
            sim.step_input(1e-3, u)
        state = sim.modal_state
        state[7] += 1e-4
        sim.set_modal_state(state)
        sim.set_controller_state(sim.controller_state + 1e-6)
        for _ in range(50):
            sim.step_input(1e-3, u)
        middle = sim.interface_load_array().copy()
        sim.reset()
        for _ in range(500):        # long enough for the integrals to leave round-off
            sim.step_input(2e-3, u)
        return middle, sim.interface_load_array().copy(), sim.controller_state
    for g, w in zip(run(False), run(True)):
        assert relative(g, w) < 1e-9


def test_prepare_model_forms_the_step_ahead(skylab, monkeypatch):
    # The form of the next configuration is made by prepare_model (the node's loader
    # thread), not at the first step there (the integration thread).
    calls = []
    real = ModalStep.of
    monkeypatch.setattr(ModalStep, 'of', lambda *a: calls.append(1) or real(*a))
    sim = ClosedLoopSimulator(skylab)
    other = ResponseModel(skylab.station, recovery_dtype=np.float64, damping_ratio=0.02)
    sim.prepare_model(other)
    assert len(calls) == 1
    sim.reconfigure(other, *sim.modal_coordinates())
    sim.step(1e-3, {'CSM': [0.0, 0.0, 0.0, 50.0, 0.0, 0.0]})
    assert len(calls) == 1 and sim.model is other
    assert sim.loop.modal_step() is not None


def test_health_after_modal_steps_is_the_dense_verdict(skylab):
    # Past STATE_LIMIT (1e100) the modal coordinates report it, as the state would.
    for size, verdict in ((1.0, None), (1e101, 'beyond')):
        for modal in (True, False):
            sim = ClosedLoopSimulator(skylab, modal=modal)
            state = np.zeros(sim.modal_state.size)
            state[8] = size
            sim.set_modal_state(state)
            sim.step(1e-3)
            found = sim.health()
            assert found is None if verdict is None else verdict in found, (modal, found)
