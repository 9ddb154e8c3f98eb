"""
GridIntegrator: per-period stepping from wrenches arriving at arbitrary times.

The reference is the direct integration of the full M, C, K equations of
test_response (``Reference``, scipy DOP853) over the input of grid_input_harness
(``events``), written out by hand there as a list of (period, wrenches)
(``by_hand``): each period carries the latest wrench that arrived by its start,
unless its stamp is older than the timeout then. The other tests check the
properties the node relies on: the result does not depend on when ``advance``
is called, a stall is caught up period by period (merged beyond the cap,
exactly), the feed-through at a grid time uses the wrench sampled there.
``OutputSchedule`` and ``WrenchAdmission`` (the node's output times, lateness
counters and stamp checks) are checked in integer nanoseconds against times
written out by hand.
"""

import math
import re

from discus_ros.core.errors import clipped, InputError
from discus_ros.core.model import load_model
from discus_ros.core.realtime import (Drop, GridIntegrator, OutputSchedule, SequenceGaps,
                                      WrenchAdmission)
from discus_ros.core.response import ResponseModel, ResponseSimulator
from grid_input_harness import by_hand, events, MS, ORIGIN, W1, W2, W3
import numpy as np
import pytest
from repo_paths import SKYLAB
from response_reference import EXAMPLE, Reference, rel


@pytest.fixture(scope='module')
def setup():
    station = load_model(EXAMPLE)
    zeta = 0.02
    model = ResponseModel(station, damping_ratio=zeta, component_damping=False)
    return station, model, Reference(station, zeta)


def make(model, **kw):
    sim = ResponseSimulator(model)
    integ = GridIntegrator(sim, MS, timeout_ns=6 * MS, **kw)
    integ.advance(ORIGIN)
    for frame, w, arrival, stamp in events():
        integ.hold(model.wrench(frame, w), ORIGIN + arrival,
                   None if stamp is None else ORIGIN + stamp)
    return sim, integ


def test_matches_direct_integration_of_the_sampled_input(setup):
    station, model, ref = setup
    sim, integ = make(model)
    segments = by_hand(14)
    states = ref.integrate(segments)
    got_poses, ref_poses, got_loads, ref_loads = [], [], [], []
    for k, (q, qd, _, _) in enumerate(states, start=1):
        assert integ.advance(ORIGIN + k * MS + 123) == 1
        assert integ.grid_ns == ORIGIN + k * MS
        # Loads at t_k: state at t_k with the wrench sampled at t_k (feed-through).
        now = segments[k][1] if k < len(segments) else segments[-1][1]
        assert integ.active() == {f: tuple(w) for f, w in now.items()}
        loads = ref.loads(q, qd, ref.force(now), now)
        got_loads.append([sim.interface_loads()[c] for c in model.interface_names])
        ref_loads.append([loads[c] for c in model.interface_names])
        poses = ref.pose_list(q, model.pose_reference)
        got = sim.poses()
        got_poses.append([np.concatenate(got[p])[:3] for p in model.pose_names])
        ref_poses.append([poses[p][0] for p in model.pose_names])
    rest = model.nominal_positions
    assert rel(np.array(got_poses) - rest, np.array(ref_poses) - rest) < 1e-6
    got_loads, ref_loads = np.array(got_loads), np.array(ref_loads)
    for c, child in enumerate(model.interface_names):
        assert rel(got_loads[:, c], ref_loads[:, c]) < 1e-6, child
    assert np.abs(ref_loads).max() > 1.0          # not vacuous
    assert integ.ticks == 14 and integ.merged == 0


def test_result_does_not_depend_on_when_advance_is_called(setup):
    _, model, _ = setup
    end = ORIGIN + 20 * MS
    sim_a, integ_a = make(model)
    assert integ_a.advance(end) == 20               # all at once
    rng = np.random.default_rng(7)
    sim_b, integ_b = make(model)
    now = ORIGIN
    while now < end:                                # at random wake-ups, some in one period
        now = min(end, now + int(rng.uniform(0.0, 3.5) * MS))
        integ_b.advance(now)
    # As a node does it: each wrench held when it arrives, advance at jittered wake-ups.
    sim_c = ResponseSimulator(model)
    integ_c = GridIntegrator(sim_c, MS, timeout_ns=6 * MS)
    integ_c.advance(ORIGIN)
    pending = sorted(events(), key=lambda e: e[2])
    for k in range(1, 21):
        wake = ORIGIN + k * MS + int(rng.uniform(0.0, 0.9) * MS)
        while pending and ORIGIN + pending[0][2] <= wake:
            frame, w, arrival, stamp = pending.pop(0)
            if ORIGIN + arrival > integ_c.grid_ns:  # not yet passed: a timely arrival
                integ_c.hold(model.wrench(frame, w), ORIGIN + arrival,
                             None if stamp is None else ORIGIN + stamp)
            else:
                pytest.fail('test schedule: an arrival fell behind the grid')
        integ_c.advance(wake)
    for sim in (sim_b, sim_c):
        np.testing.assert_allclose(sim.modal_state, sim_a.modal_state, rtol=0, atol=1e-15)
        np.testing.assert_allclose(sim.interface_load_array(), sim_a.interface_load_array(),
                                   rtol=0, atol=1e-9)
    assert np.abs(sim_a.interface_load_array()).max() > 1.0


def test_stall_beyond_the_cap_is_merged_exactly(setup):
    _, model, _ = setup
    sim_a = ResponseSimulator(model)
    a = GridIntegrator(sim_a, MS)
    sim_b = ResponseSimulator(model)
    b = GridIntegrator(sim_b, MS, max_catch_up=5)
    for integ in (a, b):
        integ.advance(ORIGIN)
        integ.hold(model.wrench('docking_port', W1), ORIGIN)
        assert integ.advance(ORIGIN + 40 * MS) == 40
    assert (a.ticks, a.merged) == (40, 0)
    assert (b.ticks, b.merged) == (5, 35)
    # Constant input: one exact step of 35 periods equals 35 steps (ZOH composes exactly).
    scale = np.abs(sim_a.modal_state).max()
    np.testing.assert_allclose(sim_b.modal_state, sim_a.modal_state, rtol=0, atol=1e-9 * scale)


def test_merged_catch_up_keeps_arrivals_and_timeouts(setup):
    _, model, _ = setup
    sim_a, a = make(model)                       # the schedule with its timeouts
    sim_b, b = make(model, max_catch_up=3)
    a.advance(ORIGIN + 30 * MS)
    b.advance(ORIGIN + 30 * MS)
    assert (b.ticks, b.merged) == (3, 27)
    scale = np.abs(sim_a.modal_state).max()
    np.testing.assert_allclose(sim_b.modal_state, sim_a.modal_state, rtol=0, atol=1e-9 * scale)
    # A held wrench stops at its timeout inside a long merged stretch (not held across it).
    sim_c = ResponseSimulator(model)
    c = GridIntegrator(sim_c, MS, timeout_ns=5 * MS, max_catch_up=1)
    c.advance(ORIGIN)
    c.hold(model.wrench('Core', W1), ORIGIN)
    c.advance(ORIGIN + 10 ** 9 * MS)             # 11.6 days of catch-up, a few steps
    ref = ResponseSimulator(model)
    ref.step(6e-3, {'Core': W1})                 # acts at 0..5 ms: 6 periods
    ref.step(10 ** 6 - 6e-3, {})
    np.testing.assert_allclose(sim_c.modal_state, ref.modal_state, rtol=1e-9,
                               atol=1e-12 * np.abs(ref.modal_state).max())


def test_feed_through_uses_the_wrench_sampled_at_the_grid_time(setup):
    _, model, _ = setup
    sim, integ = make(model)
    sim.reset()
    integ.clear()
    integ.advance(ORIGIN + 3 * MS)
    assert not np.any(sim.interface_load_array())
    integ.hold(model.wrench('Core', W3), ORIGIN + 4 * MS + 1)  # after t_4: not at t_4
    integ.advance(ORIGIN + 4 * MS + 5)
    assert not np.any(sim.interface_load_array())
    assert integ.active() == {}
    integ.advance(ORIGIN + 5 * MS)                   # sampled at t_5: shows at once (D u)
    assert np.abs(sim.interface_load_array()).max() > 1e-2
    assert integ.active(ORIGIN + 5 * MS) == {'Core': tuple(W3)}


def test_late_arrival_counts_from_the_last_integrated_grid_time(setup):
    _, model, _ = setup
    sim, integ = make(model)
    integ.advance(ORIGIN + 12 * MS)
    integ.hold(model.wrench('Arm', W2), ORIGIN + 3 * MS)      # came while the caller was busy
    assert integ.active() == {'Core': tuple(W3), 'Arm': tuple(W2)}


def test_timeout_stops_the_wrench_and_is_reported(setup):
    _, model, _ = setup
    sim, integ = make(model)
    integ.advance(ORIGIN + 7 * MS)
    assert 'WingA/tip' in integ.active()
    assert integ.pop_expired() == []
    integ.advance(ORIGIN + 8 * MS)
    assert 'WingA/tip' not in integ.active()
    assert integ.pop_expired() == ['WingA/tip']
    assert integ.pop_expired() == []


def test_clock_jump_back_restarts_the_grid_and_forgets_wrenches(setup):
    _, model, _ = setup
    sim, integ = make(model)
    integ.advance(ORIGIN + 12 * MS)
    state = sim.modal_state
    assert integ.advance(ORIGIN) == 0
    assert integ.grid_ns == ORIGIN and integ.active() == {}
    np.testing.assert_array_equal(sim.modal_state, state)


def test_retime_keeps_the_grid_time(setup):
    _, model, _ = setup
    sim, integ = make(model)
    integ.advance(ORIGIN + 3 * MS)
    integ.retime(MS // 4)
    assert integ.grid_ns == ORIGIN + 3 * MS
    assert integ.advance(ORIGIN + 4 * MS) == 4
    assert integ.grid_ns == ORIGIN + 4 * MS
    assert sim.time == pytest.approx(4e-3, abs=1e-15)


@pytest.mark.parametrize('frame, wrench, match', [
    ('nowhere', W1, 'unknown frame'),
    ('Core', [1.0, float('nan'), 0, 0, 0, 0], 'non-finite'),
    ('Core', [1.0, 2.0], 'expected 6 numbers'),
])
def test_bad_wrench_is_refused_and_nothing_recorded(setup, frame, wrench, match):
    _, model, _ = setup
    sim, integ = make(model)
    integ.advance(ORIGIN + 2 * MS)
    before = integ.active(ORIGIN + 50 * MS)
    with pytest.raises(InputError, match=match):
        integ.hold(model.wrench(frame, wrench), ORIGIN + 3 * MS)
    with pytest.raises(InputError, match='checked by the model'):
        integ.hold(frame, ORIGIN + 3 * MS)      # a raw value never reaches the integrator
    assert integ.active(ORIGIN + 50 * MS) == before


@pytest.mark.parametrize('kw', [{'period_ns': 0}, {'period_ns': 1.5}, {'timeout_ns': -1},
                                {'max_catch_up': 0}])
def test_bad_parameters_are_refused(setup, kw):
    _, model, _ = setup
    args = {'period_ns': MS}
    args.update(kw)
    with pytest.raises(InputError):
        GridIntegrator(ResponseSimulator(model), **args)


# ---------------------------------------------------------------------------- outputs

def schedule(model, period_ns, output_ns):
    return OutputSchedule(GridIntegrator(ResponseSimulator(model), period_ns), output_ns)


def test_outputs_on_a_grid_that_the_output_period_does_not_divide(setup):
    """300 Hz outputs on a 1 kHz grid: at the first grid time at or after origin + k / 300 s."""
    _, model, _ = setup
    out = schedule(model, MS, 3333333)                  # round(1e9 / 300) ns
    stamps = []
    for i in range(41):                                 # a wake-up every millisecond
        output = out.advance(ORIGIN + i * MS)
        if output is not None:
            stamps.append(output.time_ns - ORIGIN)
            out.published(output)
            assert output.skipped == 0 and output.first_ns == output.time_ns
    assert stamps == [MS * -(-k * 3333333 // MS) for k in range(13)]
    assert (out.outputs, out.missed, out.late) == (13, 0, 0)
    assert out.integrator.grid_ns == ORIGIN + 40 * MS


def test_a_late_wake_up_publishes_the_latest_output_due_and_counts_the_skipped(setup):
    _, model, _ = setup
    out = schedule(model, MS, 10 * MS)                  # 1 kHz grid, 100 Hz outputs
    assert out.next_output_ns() is None
    first = out.advance(ORIGIN)                          # the grid origin is the first output
    assert first.time_ns == ORIGIN and first.skipped == 0
    out.published(first, ORIGIN + 2 * MS)                # 2 ms late: within its deadline
    assert out.next_output_ns() == ORIGIN + 10 * MS
    assert out.advance(ORIGIN + 9 * MS) is None          # nothing due yet
    # Woken at 34.5 ms: 10, 20 and 30 ms are due; 30 ms is published, 10 and 20 skipped.
    output = out.advance(ORIGIN + 34500000)
    assert (output.time_ns, output.first_ns, output.skipped) == (ORIGIN + 30 * MS,
                                                                 ORIGIN + 10 * MS, 2)
    assert out.integrator.grid_ns == ORIGIN + 30 * MS   # not beyond the output
    out.published(output, ORIGIN + 35 * MS)              # 25 ms after the oldest due
    assert (out.outputs, out.missed, out.late) == (2, 2, 1)
    assert out.take_max_lateness_ns() == 25 * MS
    assert out.take_max_lateness_ns() == 0               # since the previous report
    assert out.next_output_ns() == ORIGIN + 40 * MS
    # Without a clock time (simulated time) only the output is counted.
    out.published(out.advance(ORIGIN + 80 * MS))
    assert (out.outputs, out.missed, out.late) == (3, 2, 1)


def test_catch_up_publishes_the_outputs_due_oldest_first_up_to_its_count(setup):
    _, model, _ = setup
    out = schedule(model, MS, 10 * MS)                  # 1 kHz grid, 100 Hz outputs
    out.catch_up = 5
    out.published(out.advance(ORIGIN), ORIGIN)
    # Woken at 34.5 ms: 10, 20 and 30 ms are due, within the catch-up: all three, in order.
    got = []
    while (output := out.advance(ORIGIN + 34500000)) is not None:
        assert out.integrator.grid_ns == output.time_ns        # the state at its own time
        got.append((output.time_ns - ORIGIN, output.first_ns - ORIGIN, output.skipped))
        out.published(output, ORIGIN + 35 * MS)
    assert got == [(10 * MS, 10 * MS, 0), (20 * MS, 20 * MS, 0), (30 * MS, 30 * MS, 0)]
    # Lateness 25, 15 and 5 ms: the first two past their deadline (one period).
    assert (out.outputs, out.missed, out.late) == (4, 0, 2)
    assert out.take_max_lateness_ns() == 25 * MS
    # Woken at 91 ms with 40 ... 90 ms due (6), a catch-up of 2: 40-70 skipped, 80 then 90.
    out.catch_up = 2
    first = out.advance(ORIGIN + 91 * MS)
    assert (first.time_ns - ORIGIN, first.first_ns - ORIGIN, first.skipped) == (
        80 * MS, 40 * MS, 4)
    out.published(first, ORIGIN + 91 * MS)
    second = out.advance(ORIGIN + 91 * MS)
    assert (second.time_ns - ORIGIN, second.first_ns - ORIGIN, second.skipped) == (
        90 * MS, 90 * MS, 0)
    out.published(second, ORIGIN + 91 * MS)
    assert out.advance(ORIGIN + 91 * MS) is None
    assert (out.outputs, out.missed, out.late) == (6, 4, 3)
    with pytest.raises(InputError, match='catch_up'):
        out.catch_up = 0
    with pytest.raises(InputError, match='catch_up'):
        OutputSchedule(out.integrator, MS, catch_up=-1)


def test_caught_up_outputs_are_those_of_a_caller_on_time(setup):
    """A late caller with catch-up publishes the very states a punctual one publishes."""
    from discus_ros.core.realtime import RealtimeResponse
    _, model, _ = setup

    def run_with(wake_ups, catch_up):
        run = RealtimeResponse(MS, 2 * MS, 1000 * MS, 1000 * MS)
        run.install(ResponseSimulator(model))
        run.schedule.catch_up = catch_up
        published = []

        def publish(output):
            published.append((output.time_ns, run.simulator.interface_load_array().copy()))
        pending = sorted((ORIGIN + a, f, w) for f, w, a, _ in events())
        for now in wake_ups:
            while pending and pending[0][0] <= now:
                arrival, frame, w = pending.pop(0)
                assert run.receive(frame, np.asarray(w), (5, 0), arrival) is None
            run.tick(now, publish, clock_ns=lambda: now)
        return published, run.counters()
    punctual, on_time = run_with([ORIGIN + k * MS for k in range(31)], 1)
    late_wakes = [ORIGIN, ORIGIN + 300000, ORIGIN + 6900000, ORIGIN + 7 * MS,
                  ORIGIN + 17500000, ORIGIN + 30 * MS]
    caught, late = run_with(late_wakes, 20)
    assert [t for t, _ in caught] == [ORIGIN + k * 2 * MS for k in range(16)]
    assert [t for t, _ in punctual] == [t for t, _ in caught]
    scale = max(np.abs(a).max() for _, a in punctual)
    assert scale > 0.0
    for (_, a), (_, b) in zip(punctual, caught):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * scale)
    assert on_time['missed_outputs'] == late['missed_outputs'] == 0
    assert late['late_outputs'] > 0 and on_time['late_outputs'] == 0
    # Without the catch-up the same late caller skips the outputs in between.
    skipping, counters = run_with(late_wakes, 1)
    assert len(skipping) == 4 and counters['missed_outputs'] == 12


def test_schedule_restarts_on_a_clock_jump_back_and_retimes_from_the_grid_time(setup):
    _, model, _ = setup
    out = schedule(model, MS, 10 * MS)
    out.advance(ORIGIN)
    out.advance(ORIGIN + 20 * MS)
    back = out.advance(ORIGIN - 7 * MS)                  # a restarted simulation: new grid
    assert back.time_ns == ORIGIN - 7 * MS and out.integrator.grid_ns == ORIGIN - 7 * MS
    out.retime(4 * MS)
    assert out.next_output_ns() == ORIGIN - 3 * MS
    out.restart()
    assert out.next_output_ns() is None and not out.integrator.started
    assert out.advance(ORIGIN).time_ns == ORIGIN
    # Another model: a new integrator, its own grid from its first advance; counters go on.
    out.published(out.advance(ORIGIN + 4 * MS))
    other = GridIntegrator(ResponseSimulator(model), MS)
    out.follow(other)
    assert out.next_output_ns() is None
    assert out.advance(ORIGIN + 9 * MS).time_ns == ORIGIN + 9 * MS and other.started
    assert out.outputs == 1


def test_schedule_refuses_a_period_that_is_not_a_positive_integer(setup):
    _, model, _ = setup
    for bad in (0, -1, 2.5):
        with pytest.raises(InputError):
            schedule(model, MS, bad)


# ---------------------------------------------------------------------------- admission

def test_wrench_admission_by_stamp():
    adm = WrenchAdmission(timeout_ns=1000 * MS, max_lead_ns=500 * MS)
    now = ORIGIN
    assert adm.check_stamp(0, now) == (None, now)                       # zero: the arrival
    assert adm.check_stamp(now - 1000 * MS, now) == (None, now - 1000 * MS)  # at the limit
    assert adm.check_stamp(now - 1000 * MS - 1, now) == ('stale', now - 1000 * MS - 1)
    assert adm.check_stamp(now + 500 * MS, now) == (None, now + 500 * MS)
    assert adm.check_stamp(now + 500 * MS + 1, now) == ('future_stamp', now + 500 * MS + 1)
    assert adm.drop('stale') == 1 and adm.drop('stale') == 2
    adm.drop('unknown_frame')
    adm.accept()
    assert adm.dropped == {'unknown_frame': 1, 'non_finite': 0, 'out_of_bounds': 0,
                           'invalid_stamp': 0, 'future_stamp': 0, 'stale': 2}
    assert adm.accepted == 1
    assert adm.take_new_drops() == 3 and adm.take_new_drops() == 0
    adm.drop('non_finite')
    assert adm.take_new_drops() == 1
    with pytest.raises(InputError):
        WrenchAdmission(0, MS)


@pytest.mark.parametrize('frame, wrench, stamp, reason, match', [
    ('x' * 10000, W1, (5, 0), 'unknown_frame',
     r"unknown frame 'x{80}\.\.\. \(10000 characters\)'"),
    ('Core', [1.0, np.nan, 0, 0, 0, 0], (5, 0), 'non_finite', 'finite'),
    ('Core', [1e308, 0, 0, 0, 0, 0], (5, 0), 'out_of_bounds', r'exceeds the bound 1e\+08 N'),
    ('Core', W1, (5, 1000000000), 'invalid_stamp', r'nanosec=1000000000 is not a time'),
    ('Core', W1, (-1, 0), 'invalid_stamp', r'sec=-1'),
    ('Core', W1, (7, 0), 'future_stamp', r'2\.000 s ahead'),
    ('Core', W1, (3, 0), 'stale', r'2\.000 s old'),
], ids=['unknown', 'nan', 'huge', 'nanosec', 'negative', 'future', 'stale'])
def test_admission_checks_frame_values_and_stamp_in_order(setup, frame, wrench, stamp, reason,
                                                          match):
    _, model, _ = setup
    adm = WrenchAdmission(timeout_ns=1000 * MS, max_lead_ns=1000 * MS)
    drop = adm.admit(model, frame, np.asarray(wrench, dtype=float), stamp, ORIGIN)
    assert isinstance(drop, Drop) and drop.reason == reason and drop.count == 1
    assert re.search(match, drop.message), drop.message
    assert len(drop.message) < 500 and len(drop.frame) < 120      # a peer's text is clipped
    assert adm.dropped[reason] == 1 and adm.accepted == 0


def test_admission_returns_the_checked_wrench_and_its_stamp(setup):
    _, model, _ = setup
    adm = WrenchAdmission(timeout_ns=1000 * MS, max_lead_ns=1000 * MS)
    wrench, stamp_ns = adm.admit(model, 'Core', np.asarray(W1), (5, 250), ORIGIN)
    assert wrench.frame == 'Core' and stamp_ns == ORIGIN + 250
    assert adm.admit(model, 'Core', np.asarray(W1), (0, 0), ORIGIN)[1] == ORIGIN   # zero: now
    assert sum(adm.dropped.values()) == 0


def test_clipped_keeps_short_text_and_names_the_length():
    assert clipped('Core') == 'Core'
    assert clipped('y' * 81) == 'y' * 80 + '... (81 characters)'


def test_sequence_gaps_one_publisher_is_exact():
    gaps = SequenceGaps()
    for n in (1, 2, 3, 7, 8, 20):             # 4..6 and 9..19 lost
        gaps.record(n)
    assert gaps.lost == 3 + 11
    assert gaps.take_new_losses() == 14 and gaps.take_new_losses() == 0
    assert gaps.record(None) == 0 and gaps.record(0) == 0 and gaps.lost == 14


def test_sequence_gaps_tell_interleaved_publishers_and_restarts_apart():
    gaps = SequenceGaps(runs=4)
    a, b = iter(range(100, 200)), iter(range(1, 100))
    for _ in range(50):                       # two publishers, interleaved, nothing lost
        gaps.record(next(a))
        gaps.record(next(b))
    assert gaps.lost == 0
    gaps.record(1)                            # a third publisher starts (or one restarts)
    gaps.record(2)
    assert gaps.lost == 0
    gaps.record(next(a) + 5)                  # publisher a lost 5
    assert gaps.lost == 5


def test_sequence_gaps_memory_is_bounded():
    gaps = SequenceGaps(runs=8)
    for start in range(10000, 0, -1):          # 10,000 publishers that never continue
        gaps.record(start)
    assert gaps.runs == 8


def test_realtime_response_resets_a_poisoned_state_before_publishing(setup):
    from discus_ros.core.realtime import RealtimeResponse
    _, model, _ = setup
    run = RealtimeResponse(MS, 10 * MS, 1000 * MS, 1000 * MS, max_force_n=50.0,
                           max_torque_nm=5.0)
    run.install(ResponseSimulator(model))
    assert model.max_force_n == 50.0                       # the node's bounds, applied
    published = []

    def publish(output):
        published.append((output.time_ns, run.simulator.health(),
                          np.abs(run.simulator.modal_state).max()))
    drop = run.receive('Core', np.asarray([60.0, 0, 0, 0, 0, 0]), (5, 0), ORIGIN)
    assert drop.reason == 'out_of_bounds'                  # 60 N beyond the 50 N bound
    assert run.receive('Core', np.asarray([40.0, 0, 0, 0, 0, 0]), (5, 0), ORIGIN) is None
    assert run.tick(ORIGIN, publish) == []
    state = run.simulator.modal_state
    state[:] = 1e200                                       # as an overflow would leave it
    run.simulator.set_modal_state(state)
    reasons = run.tick(ORIGIN + 10 * MS, publish, clock_ns=lambda: ORIGIN + 10 * MS)
    assert reasons == ['modal state beyond 1e+100'] and run.resets == 1
    assert published[-1][1] is None and published[-1][2] == 0.0   # reset, then published
    assert run.integrator.active() == {}                   # the held wrench forgotten
    problems, values = run.status()
    assert problems[0] == ('ERROR', 'state reset to rest 1 time(s): modal state beyond 1e+100')
    assert values['state_resets'] == 1 and values['dropped_out_of_bounds'] == 1
    assert run.status()[0] == []                           # reported once
    model.max_force_n, model.max_torque_nm = 1e8, 1e9      # the shared fixture's defaults


def test_input_latency_is_reception_to_the_first_output_reflecting_it(setup):
    from discus_ros.core.realtime import RealtimeResponse
    _, model, _ = setup
    run = RealtimeResponse(MS, 2 * MS, 1000 * MS, 1000 * MS)
    run.install(ResponseSimulator(model))
    out = []
    w = np.asarray([40.0, 0, 0, 0, 0, 0])
    run.tick(ORIGIN, out.append, clock_ns=lambda: ORIGIN + 100000)   # grid origin: output 0
    # Received 0.3 ms after the origin, taken (arrival) 0.5 ms later: reflected at 2 ms.
    assert run.receive('Core', w, (5, 0), ORIGIN + 800000, received_ns=ORIGIN + 300000) is None
    # Arrival exactly at the next output's grid time: reflected there (the feed-through).
    assert run.receive('Core', w, (5, 0), ORIGIN + 2 * MS, received_ns=ORIGIN + 2 * MS) is None
    # Arrival after it: waits for the output at 4 ms; no reception time: the arrival.
    assert run.receive('Core', w, (5, 0), ORIGIN + 2 * MS + 1) is None
    run.tick(ORIGIN + 2 * MS + 50000, out.append, clock_ns=lambda: ORIGIN + 2 * MS + 70000)
    run.tick(ORIGIN + 4 * MS + 10000, out.append, clock_ns=lambda: ORIGIN + 4 * MS + 90000)
    assert [o.time_ns - ORIGIN for o in out] == [0, 2 * MS, 4 * MS]
    got = run.status()[1]
    # (2.07 - 0.3, 2.07 - 2.0, 4.09 - 2.000001) ms
    lat = sorted([2070000 - 300000, 70000, 4090000 - 2000001])
    assert got['wrench_to_output_count'] == 3
    assert got['wrench_to_output_max_ms'] == f'{lat[-1] * 1e-6:.3f}'
    assert got['wrench_to_output_p50_ms'] == f'{np.percentile(lat, 50) * 1e-6:.3f}'
    assert got['wrench_to_output_p99_ms'] == f'{np.percentile(lat, 99) * 1e-6:.3f}'
    assert run.status()[1]['wrench_to_output_count'] == 0          # since the previous report
    assert not [p for p in run.status()[0] if 'falls behind' in p[1]]
    # Held 60 ms before the output reflecting it (a full history): more than two output
    # periods (4 ms) and 50 ms, a WARN; 53 ms, not yet.
    for late_ms, warned in ((60, True), (53, False)):
        t = out[-1].time_ns
        run.receive('Core', w, (5, 0), t + MS, received_ns=t + MS - late_ms * MS)
        run.tick(t + 2 * MS, out.append, clock_ns=lambda: t + 2 * MS)
        problems, values = run.status()
        assert values['wrench_to_output_max_ms'] == f'{late_ms + 1:.3f}'
        assert bool([p for p in problems if p[0] == 'WARN' and 'falls behind its input' in
                     p[1]]) == warned, (late_ms, problems)
    # A reset forgets the wrenches waiting; simulated time (no clock_ns) records nothing.
    run.receive('Core', w, (5, 0), ORIGIN + 5 * MS)
    run.reset()
    run.tick(ORIGIN + 6 * MS, out.append, clock_ns=lambda: ORIGIN + 6 * MS)
    run.receive('Core', w, (5, 0), ORIGIN + 7 * MS)
    run.tick(ORIGIN + 8 * MS, out.append)
    assert run.status()[1]['wrench_to_output_p99_ms'] == ''


# ---------------------------------------------------------------------------- configurations

def _skylab_live(**kwargs):
    from discus_ros.core.model import load_model
    from discus_ros.core.realtime import LiveConfiguration
    return LiveConfiguration(load_model(SKYLAB), {}, **kwargs)


def test_live_configuration_swaps_at_a_grid_time_as_the_scenario():
    """A docking prepared ahead applies at its grid time; the loads equal run_scenario's."""
    from discus_ros.core.realtime import RealtimeResponse
    from discus_ros.core.response import ResponseSimulator
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    live = _skylab_live()
    dt_ns = 5000000
    run = RealtimeResponse(dt_ns, 2 * dt_ns, 10 ** 9, 10 ** 9)
    run.install(ResponseSimulator(live.model), live)
    seen, swapped = {}, []
    run.on_swap = swapped.append

    def publish(output):
        loads = run.simulator.interface_loads()
        if 'Rescue_CSM' in loads:
            seen[output.time_ns] = loads['Rescue_CSM'].copy()
    t0 = 3 * 10 ** 9
    run.tick(t0, publish)
    # Stamped 1 s into the grid, off the output grid (odd period): the first grid time after.
    change = live.dock('Rescue_CSM', [-0.03, 0, 0, 0, 0, 0], t0 + 201 * dt_ns - 1)
    assert live.pending is change and not change.ready
    live.prepare(change)
    assert change.ready and change.resynthesis_s > 0.0
    run.change_ready(change, t0 + 5 * dt_ns)
    for k in range(1, 401):
        run.tick(t0 + k * dt_ns, publish)
        if k < 201:
            assert run.swaps == 0
    assert swapped == [change] and run.last_swap_ns == t0 + 201 * dt_ns
    assert live.configuration.docked == ('Rescue_CSM',) and live.pending is None
    assert min(seen) == t0 + 202 * dt_ns        # the first output (every 2 periods) after it
    rows = {}

    def sink(model, result):
        if 'Rescue_CSM' in model.interface_names:
            i = model.interface_names.index('Rescue_CSM')
            for t, loads in zip(result.times, result.interface_loads):
                rows[int(round(t / 0.005))] = loads[i].copy()
    from discus_ros.core.model import load_model
    run_scenario(load_model(SKYLAB), scenario_from_dict({'events': [
        {'time': 1.005, 'dock': 'Rescue_CSM', 'velocity': [-0.03, 0, 0, 0, 0, 0]}]}), 2.0,
        0.005, {}, sink=sink)
    peak = max(np.abs(v).max() for v in rows.values())
    common = [k for k in rows if t0 + k * dt_ns in seen]
    assert len(common) == 100 and peak > 1e4
    for k in common:
        np.testing.assert_allclose(seen[t0 + k * dt_ns], rows[k], rtol=0, atol=1e-9 * peak)
    assert run.counters()['configuration_changes'] == 1


def test_live_configuration_requests_merge_and_refuse():
    from discus_ros.core.errors import InputError
    live = _skylab_live(articulation_step=0.05)
    with pytest.raises(InputError, match='not a vehicle'):
        live.dock('Nobody', [0.0] * 6, 0)
    with pytest.raises(InputError, match='6 finite'):
        live.dock('Rescue_CSM', [math.nan] + [0.0] * 5, 0)
    with pytest.raises(InputError, match='not docked'):
        live.undock('Rescue_CSM', 0)
    assert live.dropped['refused_change'] == 3
    # Positions within the step: nothing; a drive: the middle of its first sub-interval.
    assert live.joints(['OWS_SA_1'], [0.04], [], 10) == (None, [])
    change, drops = live.joints(['OWS_SA_1', 'Nope', 'OWS_SA_2'], [0.1, 1.0, math.inf],
                                [-0.01, 0.0, 0.0], 10)
    assert [d[0] for d in drops] == ['unknown_joint', 'non_finite_joint']
    assert change.configuration.angle('OWS_SA_1') == pytest.approx(0.075)
    assert change.stages[-1].rates == (('OWS_SA_1', -0.01),)
    # A docking while an articulation is pending includes it; a second docking is refused.
    dock = live.dock('Rescue_CSM', [-0.03, 0, 0, 0, 0, 0], 50)
    assert live.pending is dock and dock.joints == change.joints and dock.time_ns == 50
    assert dock.stages[0].configuration.docked == ('Rescue_CSM',)
    assert dock.stages[0].configuration.angle('OWS_SA_1') == 0.0
    with pytest.raises(InputError, match='pending'):
        live.undock('Rescue_CSM', 60)
    # An articulation command supersedes the pending articulation, keeps the docking.
    step, _ = live.joints(['OWS_SA_2'], [0.12], [], 70)
    assert step.docking == dock.docking and set(step.joints) == {'OWS_SA_1', 'OWS_SA_2'}
    slews = [s.slew for s in step.stages if s.slew is not None]
    assert [a for a, _ in slews] == ['OWS_SA_2'] * 3
    assert sum(d for _, d in slews) == pytest.approx(0.12)
    assert max(abs(d) for _, d in slews) <= 0.05
    assert step.configuration.docked == ('Rescue_CSM',)
    assert 'dock Rescue_CSM' in step.describe() and 'OWS_SA_2 to 0.12 rad' in step.describe()
    with pytest.raises(InputError, match='not prepared'):
        live.carry(step, *np.zeros((2, live.model.n_modal)))


def test_live_configuration_step_and_drive_keep_the_momentum():
    """A slew step moves the station by -M^-1 m dtheta (rigid part); a drive keeps p."""
    from discus_ros.core.response import articulation_coupling
    live = _skylab_live(articulation_step=0.05)
    n = live.model.n_modal
    change, _ = live.joints(['OWS_SA_1'], [0.1], [], 0)
    model, x, v = live.carry(live.prepare(change), np.zeros(n), np.zeros(n))
    assert live.configuration.angle('OWS_SA_1') == 0.1 and live.changes == 1
    # q = -sum M_k^-1 m_k dtheta_k over the sub-steps (every mode retained: q carried exactly).
    want = sum(-m.basis @ (m.basis.T @ articulation_coupling(m, 'OWS_SA_1')) * s.slew[1]
               for s, m in zip(change.stages, change.models) if s.slew is not None)
    assert len(change.stages) == 3 and model.basis.shape == (n, n)
    np.testing.assert_allclose(model.basis @ x, want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert not np.any(v)
    # A drive at 0.01 rad/s from rest: Phi^T (M q' + m theta') = 0.
    change, _ = live.joints(['OWS_SA_1'], [0.1], [0.01], 0)
    model, x2, v2 = live.carry(live.prepare(change), x, v)
    m_j = articulation_coupling(model, 'OWS_SA_1')
    p = model.basis.T @ (model.system.mass @ (model.basis @ v2) + m_j * 0.01)
    assert np.abs(p).max() < 1e-12 * np.abs(model.basis.T @ m_j * 0.01).max()
    assert live.rates == {'OWS_SA_1': 0.01}


def test_transfer_keeps_wrenches_and_stops_those_of_frames_gone():
    from discus_ros.core.realtime import GridIntegrator
    from discus_ros.core.response import ResponseSimulator
    live = _skylab_live()
    change = live.prepare(live.dock('Rescue_CSM', [0.0] * 6, 0))
    docked = change.models[-1]
    sim = ResponseSimulator(docked)
    integ = GridIntegrator(sim, 1000, 10 ** 6)
    integ.advance(0)
    integ.hold(docked.wrench('Rescue_CSM', [1.0, 0, 0, 0, 0, 0]), 0)
    integ.hold(docked.wrench('OWS', [0, 2.0, 0, 0, 0, 0]), 0)
    integ.advance(5000)
    sim2 = ResponseSimulator(live.model)
    new, stopped = integ.transfer(sim2)
    assert stopped == ['Rescue_CSM'] and new.grid_ns == 5000 and new.ticks == 5
    assert new.active() == {'OWS': (0.0, 2.0, 0.0, 0.0, 0.0, 0.0)}
    assert new.active(5000 + 10 ** 6 + 1) == {}         # the timeout counts from its stamp


def test_the_realtime_face_names_its_modules_api():
    import discus_ros.core.realtime as face
    from discus_ros.core.realtime import (live_configuration as live,
                                          realtime_response as realtime,
                                          resynthesis_worker as worker, time_grid as grid,
                                          wrench_admission as admission)
    for name in face.__all__:
        assert getattr(face, name) is not None
    assert face.GridIntegrator is grid.GridIntegrator
    assert face.WrenchAdmission is admission.WrenchAdmission
    assert face.LiveConfiguration is live.LiveConfiguration
    assert face.RealtimeResponse is realtime.RealtimeResponse
    assert face.ModelWorker is worker.ModelWorker
    for module in (admission, grid, live, realtime, worker):
        with open(module.__file__) as f:
            assert len(f.readlines()) < 600, module.__name__


def test_a_tick_in_parts_publishes_what_one_tick_does():
    """tick(limit=k), called again while behind, equals one tick (outputs, states, swap)."""
    from discus_ros.core.realtime import RealtimeResponse
    live_runs = []
    for limit in (None, 3):
        live = _skylab_live()
        run = RealtimeResponse(5 * MS, 10 * MS, 10 ** 9, 10 ** 9)
        run.install(ResponseSimulator(live.model), live)
        run.schedule.catch_up = 1000            # the node's default: every output, late
        out = []

        def publish(output):
            out.append((output.time_ns, output.skipped, run.simulator.interface_load_array()))
        run.tick(ORIGIN, publish, clock_ns=lambda: ORIGIN)
        change = live.dock('Rescue_CSM', [-0.03, 0, 0, 0, 0, 0], ORIGIN + 120 * MS)
        live.prepare(change)
        run.change_ready(change, ORIGIN)
        calls = 0
        for now in (ORIGIN + 97 * MS, ORIGIN + 300 * MS):      # late: bursts of outputs
            run.tick(now, publish, clock_ns=lambda: now, limit=limit)
            calls += 1
            while run.behind:
                run.tick(now, publish, clock_ns=lambda: now, limit=limit)
                calls += 1
        live_runs.append((out, calls, run.last_swap_ns, run.schedule.missed))
    (whole, one_each, swap, missed), (parts, calls, swap_parts, missed_parts) = live_runs
    assert one_each == 2 and calls > 10 and swap == swap_parts == ORIGIN + 120 * MS
    assert missed == missed_parts == 0 and len(whole) == len(parts) == 31     # 0 to 300 ms
    for (t, s, loads), (t2, s2, loads2) in zip(whole, parts):
        assert t == t2 and s == s2
        np.testing.assert_array_equal(loads, loads2)
