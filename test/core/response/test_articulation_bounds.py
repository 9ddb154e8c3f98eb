r"""
Articulation angles, rates and sub-steps are bounded where they enter.

Huge, tiny, negative and non-finite values are tried. A joint state of 1e300 rad made
the response node re-synthesise without end (a sub-step count of 1e301), and ``discus
simulate`` with an angle of 1e6 rad, a rate of 1e4 rad/s or an articulation step of
1e-300 rad hung. The reference is a body and an array on one axis, the array driven about
that axis (:func:`two_bodies_harness.body_and_array`): its coupling is the same at every
angle, so a slew of any length turns the body back by exactly :math:`I_w / (I_a + I_w)`
of the array's angle (conservation of angular momentum), whatever the sub-steps.
"""

import math

from discus_ros.core.errors import InputError, ModelError
from discus_ros.core.realtime import LiveConfiguration
from discus_ros.core.response import (angle_difference, MAX_ARTICULATION_RATE,
                                      MAX_ARTICULATION_SUBSTEPS, MAX_JOINT_POSITION,
                                      substep_count, wrap_angle)
from discus_ros.core.scenario import run_scenario, scenario_from_dict
import numpy as np
import pytest
from two_bodies_harness import body_and_array, I_A, I_W

OPTIONS = {'damping_ratio': 0.0, 'component_damping': False}
#: The body's share of an array turn about the common axis (angular momentum kept).
BACK = -I_W / (I_A + I_W)


@pytest.mark.parametrize('angle, wrapped', [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi),
    (1000.0, 1000.0 - 159 * 2 * math.pi), (-1000.0, -1000.0 + 159 * 2 * math.pi),
    (1e-300, 1e-300), (-1e-300, -1e-300), (2 * math.pi + 0.25, 0.25)])
def test_wrap_angle(angle, wrapped):
    assert wrap_angle(angle) == pytest.approx(wrapped, abs=1e-12)
    assert -math.pi < wrap_angle(angle) <= math.pi


def test_angle_difference_is_the_short_way_round():
    assert angle_difference(-3.1, 3.1) == pytest.approx(2 * math.pi - 6.2, abs=1e-12)
    assert angle_difference(3.1, -3.1) == pytest.approx(6.2 - 2 * math.pi, abs=1e-12)
    assert angle_difference(1000.0, 0.0) == pytest.approx(wrap_angle(1000.0), abs=1e-12)


@pytest.mark.parametrize('delta, step, count', [
    (math.pi, 0.0175, 180), (0.0, 0.01, 1), (-0.3, 0.1, 3), (1e-300, 0.0175, 1),
    (3.6, 0.01, 360), (7.0, 1e300, 1)])
def test_substep_count_within_the_budget(delta, step, count):
    assert substep_count(delta, step) == count


@pytest.mark.parametrize('delta, step', [
    (1e300, 0.0175), (1e6, 0.0175), (-1e6, 0.0175), (0.1, 1e-300), (math.inf, 1.0),
    (math.nan, 1.0), (1.0, 1e-3), (1e308, 1e-308)])
def test_substep_count_beyond_the_budget_is_one_line(delta, step):
    with pytest.raises(InputError, match=f'more than the {MAX_ARTICULATION_SUBSTEPS} of one '
                                         'change') as info:
        substep_count(delta, step)
    assert '\n' not in str(info.value)


def live(step=0.05):
    return LiveConfiguration(body_and_array(20.0), OPTIONS, articulation_step=step)


@pytest.mark.parametrize('position, velocity', [
    (1e300, 0.0), (-1e300, 0.0), (MAX_JOINT_POSITION * 1.5, 0.0), (0.1, 1e4),
    (0.1, -1e4), (0.1, 1e300), (0.1, MAX_ARTICULATION_RATE * 1.01)])
def test_joint_out_of_range_is_dropped_and_counted(position, velocity):
    conf = live()
    change, drops = conf.joints(['W'], [position], [velocity], 0)
    assert change is None and conf.pending is None
    assert [d[0] for d in drops] == ['joint_out_of_range']
    assert 'at most' in drops[0][1] and '\n' not in drops[0][1]
    assert conf.dropped['joint_out_of_range'] == 1


def test_non_finite_and_tiny_joints():
    conf = live()
    assert [d[0] for d in conf.joints(['W'], [math.nan], [], 0)[1]] == ['non_finite_joint']
    assert [d[0] for d in conf.joints(['W'], [0.1], [math.inf], 0)[1]] == ['non_finite_joint']
    assert conf.joints(['W'], [1e-300], [], 0) == (None, [])       # within the step
    assert conf.joints(['W'], [-1e-300], [1e-300], 0)[0] is not None   # a drive, however slow


def rigid_turn(model, x):
    """Return the body's rotation about x carried by the rigid-body modes (rad)."""
    n0 = model.rigid_body_modes
    return (model.basis[:, :n0] @ x[:n0])[3]


def carried(conf, change):
    """Carry a state at rest over ``change``; return the body's rigid rotation about x."""
    n = conf.model.n_modal
    model, x, v = conf.carry(conf.prepare(change), np.zeros(n), np.zeros(n))
    return rigid_turn(model, x)


@pytest.mark.parametrize('position', [1000.0, -1000.0, 2 * math.pi * 1e6 + 0.5])
def test_large_position_is_wrapped_and_stepped_the_short_way(position):
    conf = live()
    change, drops = conf.joints(['W'], [position], [], 0)
    assert drops == []
    wrapped = wrap_angle(position)
    slews = [s.slew[1] for s in change.stages if s.slew is not None]
    assert len(slews) == math.ceil(abs(wrapped) / 0.05) and max(map(abs, slews)) <= 0.05
    assert sum(slews) == pytest.approx(wrapped, abs=1e-9)
    assert change.configuration.angle('W') == pytest.approx(wrapped, abs=1e-12)
    assert carried(conf, change) == pytest.approx(BACK * wrapped, rel=1e-9)   # turned back
    # Across +-pi: 3.1 then -3.1 rad is a step of 2 pi - 6.2 rad, not of -6.2 rad.
    conf = live()
    carried(conf, conf.joints(['W'], [3.1], [], 0)[0])
    change, _ = conf.joints(['W'], [-3.1], [], 1)
    assert sum(s.slew[1] for s in change.stages if s.slew) == pytest.approx(
        2 * math.pi - 6.2, abs=1e-12)


def test_a_drive_at_a_large_position_is_at_its_wrapped_middle_angle():
    conf = live()
    change, _ = conf.joints(['W'], [1000.0], [-0.01], 0)
    assert change.configuration.angle('W') == pytest.approx(wrap_angle(1000.0 - 0.025))
    assert change.stages[-1].rates == (('W', -0.01),)
    carried(conf, change)
    assert conf.joints(['W'], [1000.0 - 0.04], [-0.01], 1) == (None, [])   # same interval


def test_step_beyond_the_budget_is_refused_and_the_pending_kept():
    conf = live(step=0.001)         # a half turn would take 3,142 sub-steps
    pending, _ = conf.joints(['W'], [0.3], [], 0)                   # 300: within the budget
    assert len(pending.stages) == 301
    change, drops = conf.joints(['W'], [0.5], [], 1)                # 500: refused
    assert change is None and conf.pending is pending
    assert [d[0] for d in drops] == ['refused_change']
    assert f'more than the {MAX_ARTICULATION_SUBSTEPS} of one change' in drops[0][1]
    assert conf.dropped['refused_change'] == 1


def run(events, duration=2.0, step=0.05, dt=0.01):
    station = body_and_array(20.0)
    scenario = scenario_from_dict({'events': events})
    return run_scenario(station, scenario, duration, dt, OPTIONS, articulation_step=step)


@pytest.mark.parametrize('body, step, field', [
    ({'angle': 1e300}, 0.05, 'articulate.angle'),
    ({'angle': 1e6}, 0.0175, 'articulate.angle'),
    ({'angle': -1e6}, 0.0175, 'articulate.angle'),
    ({'angle': 0.1}, 1e-300, 'articulate.angle'),
    ({'rate': 10.0, 'until': 1e6}, 0.01, 'articulate.rate'),
    ({'rate': 1e-3, 'until': 1.5}, 1e-300, 'articulate.rate'),
], ids=['angle 1e300', 'angle 1e6', 'angle -1e6', 'step 1e-300', 'long fast drive',
        'drive, step 1e-300'])
def test_scenario_articulation_beyond_the_budget_is_one_line(body, step, field):
    with pytest.raises(ModelError) as info:
        run([{'time': 0.5, 'articulate': dict(body, appendage='W')}], step=step)
    text = str(info.value)
    assert f"events[0], field '{field}': articulate 'W': " in text and '\n' not in text
    assert f'more than the {MAX_ARTICULATION_SUBSTEPS} of one change' in text


@pytest.mark.parametrize('rate', [1e4, -1e4, 1e300, MAX_ARTICULATION_RATE * 1.01])
def test_scenario_rate_beyond_the_bound_is_refused_by_the_file(rate):
    with pytest.raises(ModelError, match=r"events\[0\], field 'articulate.rate': .* is beyond "
                                         f'{MAX_ARTICULATION_RATE:g} rad/s'):
        scenario_from_dict({'events': [{'time': 0.0, 'articulate': {
            'appendage': 'W', 'rate': rate, 'until': 1.0}}]})


@pytest.mark.parametrize('step', [0.0, -0.05, math.inf, math.nan])
def test_scenario_articulation_step_must_be_finite_and_positive(step):
    with pytest.raises(InputError, match='articulation step must be a finite number > 0'):
        run([], step=step)


def body_angle(result):
    return rigid_turn(result.simulator.model, result.simulator.modal_coordinates()[0])


def test_a_step_of_more_than_a_turn_is_taken_as_written():
    """A scenario's angle is a command: 7 rad from 0 turns the array more than a turn."""
    result = run([{'time': 0.5, 'articulate': {'appendage': 'W', 'angle': 7.0}}])
    assert result.configuration.angle('W') == 7.0
    assert body_angle(result) == pytest.approx(BACK * 7.0, rel=1e-6)


def test_a_drive_beyond_the_run_counts_only_its_sub_intervals_within_the_run():
    """A drive to 1e12 s in a 2 s run: 10 sub-intervals of the step, not 2e11."""
    rate = 0.25
    result = run([{'time': 0.0, 'articulate': {'appendage': 'W', 'rate': rate,
                                               'until': 1e12}}])
    assert body_angle(result) == pytest.approx(BACK * rate * 2.0, rel=1e-3)
