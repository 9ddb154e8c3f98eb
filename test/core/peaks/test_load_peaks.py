"""
Running load peaks (discus_ros.core.peaks) and the integration's load samples (core.grid).

References: a brute-force maximum over every sample written here with numpy; the loads at
every grid time of a simulator stepped period by period by hand over the input rule of
grid_input_harness (``by_hand``), taken on both sides of each input change; ``discus
simulate``'s peaks (``ResponseSimulator.run``, ``run_scenario``) for a constant wrench
and for a docking on the same grid. The peaks must not depend on when the caller wakes
up, on the output rate, or on outputs skipped.
"""

from discus_ros.core.model import load_model
from discus_ros.core.peaks import COLUMNS, LoadPeaks
from discus_ros.core.realtime import RealtimeResponse
from discus_ros.core.response import ResponseModel, ResponseSimulator
from grid_input_harness import by_hand, events, MS, ORIGIN
import numpy as np
import pytest
from repo_paths import SKYLAB
from response_reference import EXAMPLE

RNG = np.random.default_rng(23)


def brute_force(samples):
    """Return {child: (values (8,), times (8,))} of [(time, {child: wrench (6,)})]."""
    out = {}
    for t, loads in samples:
        for child, w in loads.items():
            row = np.concatenate([w, [np.linalg.norm(w[:3]), np.linalg.norm(w[3:])]])
            best = out.setdefault(child, [np.zeros(8), np.zeros(8, dtype=np.int64),
                                          np.full(8, -1.0)])
            better = np.abs(row) > best[2]
            best[0][better], best[1][better], best[2][better] = (row[better], t,
                                                                 np.abs(row)[better])
    return {c: (v, t) for c, (v, t, _) in out.items()}


def assert_peaks_equal(peaks, expected, rtol=0.0, atol=0.0):
    assert set(peaks.children) == set(expected)
    for child, (values, times) in expected.items():
        got = peaks.of(child)
        np.testing.assert_allclose([got[c][0] for c in COLUMNS], values, rtol=rtol, atol=atol,
                                   err_msg=child)
        assert [got[c][1] for c in COLUMNS] == list(times), child


def test_running_peaks_equal_a_brute_force_maximum():
    peaks = LoadPeaks()
    samples, t = [], 1000
    names = ['A', 'B', 'C']
    for batch in range(40):
        if batch == 15:
            names = ['A', 'C', 'D']            # a docking and an undocking: D new, B kept
        count = int(RNG.integers(1, 6))
        loads = RNG.normal(scale=100.0, size=(count, len(names), 6))
        if batch == 7:
            loads[1] = loads[0]                # a tie: the first time counts
        times = t + np.arange(count) * 5
        t += 5 * count
        peaks.observe(names, times, loads)
        samples += [(int(tt), dict(zip(names, w))) for tt, w in zip(times, loads)]
    assert peaks.children == ('A', 'B', 'C', 'D')
    assert peaks.start_ns == 1000 and peaks.through_ns == samples[-1][0]
    assert_peaks_equal(peaks, brute_force(samples))
    peaks.reset(5)
    assert peaks.children == () and peaks.start_ns == 5 and peaks.changed


def test_samples_not_physical_are_left_out_and_merge_equals_observing_both():
    a, b, both = LoadPeaks(), LoadPeaks(), LoadPeaks()
    first = RNG.normal(size=(3, 2, 6))
    second = RNG.normal(size=(4, 2, 6))
    bad = second.copy()
    bad[1, 0, 2] = np.nan
    bad[2, 1, 0] = 1e200
    a.observe(['X', 'Y'], [10, 20, 30], first)
    b.observe(['X', 'Y'], [40, 50, 60, 70], bad)
    both.observe(['X', 'Y'], [10, 20, 30], first)
    both.observe(['X', 'Y'], [40, 70], second[[0, 3]])      # the two bad samples left out
    a.merge(b)
    np.testing.assert_array_equal(a.values, both.values)
    np.testing.assert_array_equal(a.times_ns, both.times_ns)
    assert a.through_ns == 70 and not LoadPeaks().merge(LoadPeaks())


@pytest.fixture(scope='module')
def example():
    station = load_model(EXAMPLE)
    return ResponseModel(station, damping_ratio=0.02, component_damping=False)


def reference_samples(model, periods):
    """Return the loads at every grid time of the by-hand input, both sides of each change."""
    sim = ResponseSimulator(model)
    steps = by_hand(periods + 1)        # the last: the input held at the end
    samples = [(ORIGIN, dict(zip(model.interface_names, sim.interface_load_array())))]
    for k, (h, w) in enumerate(steps):
        if k == 0 or w != steps[k - 1][1]:
            sim.set_wrenches(w)     # the loads once the input changed at this grid time
            samples.append((ORIGIN + k * MS,
                            dict(zip(model.interface_names, sim.interface_load_array()))))
        if k == periods:
            break
        sim.step(h, w)
        samples.append((ORIGIN + (k + 1) * MS,
                        dict(zip(model.interface_names, sim.interface_load_array()))))
    return samples


def run_realtime(model, wake_ups, catch_up):
    """Return a RealtimeResponse given the by-hand input, ticked at ``wake_ups`` (ns)."""
    run = RealtimeResponse(MS, 2 * MS, 6 * MS, 10 ** 9)
    run.install(ResponseSimulator(model))
    run.schedule.catch_up = catch_up
    outputs = []
    pending = sorted(events(), key=lambda e: e[2])
    run.tick(ORIGIN, outputs.append, clock_ns=lambda: ORIGIN)
    for now in wake_ups:
        while pending and ORIGIN + pending[0][2] <= now:
            frame, w, arrival, stamp = pending.pop(0)
            # Taken late, at the wake-up, but held from its arrival (the integration thread).
            run.integrator.hold(model.wrench(frame, w), ORIGIN + arrival,
                                None if stamp is None else ORIGIN + stamp)
        run.tick(now, outputs.append, clock_ns=lambda: now)
    return run, outputs


def test_peaks_over_every_grid_time_whatever_the_wake_ups_and_outputs(example):
    periods = 14        # within by_hand's span; an output time (the end of the integration)
    expected = brute_force(reference_samples(example, periods))
    # On time (a wake-up every period, an output every 2), then late with a catch-up of 1:
    # two wake-ups skip most outputs; the peaks must be the same.
    on_time, out_on_time = run_realtime(example, [ORIGIN + k * MS for k in
                                                  range(1, periods + 1)], 1)
    late, out_late = run_realtime(example, [ORIGIN + 9 * MS, ORIGIN + periods * MS], 1)
    assert len(out_late) < len(out_on_time) and late.schedule.missed > 0
    top = max(np.abs(v).max() for v, _ in expected.values())
    for run in (on_time, late):
        assert run.peaks.start_ns == ORIGIN and run.peaks.through_ns == ORIGIN + periods * MS
        # Each sample is the same floating-point state on both sides (rounding of the maps).
        assert_peaks_equal(run.peaks, expected, rtol=1e-12, atol=1e-12 * top)
    # The same states: a batch of states and one state round their products differently.
    np.testing.assert_allclose(on_time.peaks.values, late.peaks.values, rtol=0,
                               atol=1e-14 * top)
    np.testing.assert_array_equal(on_time.peaks.times_ns, late.peaks.times_ns)


def test_peaks_of_a_constant_wrench_equal_the_batch_runs_peaks(example):
    w = [300.0, -40.0, 80.0, 0.0, 12.0, -5.0]
    run = RealtimeResponse(MS, 10 * MS, 10 ** 12, 10 ** 9)
    run.install(ResponseSimulator(example))
    run.tick(ORIGIN, lambda o: None, clock_ns=lambda: ORIGIN)
    run.integrator.hold(example.wrench('docking_port', w), ORIGIN)
    run.tick(ORIGIN + 250 * MS, lambda o: None, clock_ns=lambda: ORIGIN + 250 * MS)
    offline = ResponseSimulator(example).run(1e-3, 250, {'docking_port': w}, every=50)
    assert run.peaks.through_ns == ORIGIN + 250 * MS        # (an output time: all integrated)
    values, times = run.peaks.values, run.peaks.times_ns
    for i, child in enumerate(offline.interface_names):
        row = run.peaks.children.index(child)
        # The same quantity: the largest |component| over the loads at every step.
        np.testing.assert_allclose(np.abs(values[row, :6]), offline.load_peaks[i], rtol=1e-12)
        np.testing.assert_allclose((times[row, :6] - ORIGIN) * 1e-9, offline.load_peak_times[i],
                                   rtol=0, atol=1e-12)


def test_peaks_across_a_docking_equal_the_scenarios_on_the_same_grid():
    """A docking at a grid time: every child's peaks equal run_scenario's with the same dt."""
    from discus_ros.core.realtime import LiveConfiguration
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    station = load_model(SKYLAB)
    live = LiveConfiguration(station, {})
    dt_ns, t0 = 5000000, 3 * 10 ** 9
    run = RealtimeResponse(dt_ns, 4 * dt_ns, 10 ** 9, 10 ** 9)
    run.install(ResponseSimulator(live.model), live)
    run.schedule.catch_up = 1
    run.tick(t0, lambda o: None, clock_ns=lambda: t0)
    change = live.dock('Rescue_CSM', [-0.03, 0, 0, 0, 0, 0], t0 + 100 * dt_ns)
    live.prepare(change)
    run.change_ready(change, t0)
    # Late wake-ups with a catch-up of 1: most outputs skipped, the capture among them.
    for k in (37, 103, 180, 260, 300):
        run.tick(t0 + k * dt_ns, lambda o: None, clock_ns=lambda: t0 + k * dt_ns)
    assert run.last_swap_ns == t0 + 100 * dt_ns and run.schedule.missed > 50
    result = run_scenario(station, scenario_from_dict({'events': [
        {'time': 0.5, 'dock': 'Rescue_CSM', 'velocity': [-0.03, 0, 0, 0, 0, 0]}]}), 1.5, 0.005)
    peak = max(p.max() for p, _ in result.load_peaks.values())
    assert peak > 1e4
    assert set(run.peaks.children) == set(result.load_peaks)
    for child, (magnitudes, times_s) in result.load_peaks.items():
        got = run.peaks.of(child)
        # Equal states at equal grid times (both exact zero-order-hold steps of 5 ms):
        # rounding only, against the largest peak.
        np.testing.assert_allclose([abs(got[c][0]) for c in COLUMNS[:6]], magnitudes,
                                   rtol=0, atol=1e-9 * peak, err_msg=child)
        big = magnitudes > 1e-6 * peak      # (a time is meaningful where the peak is not 0)
        np.testing.assert_allclose(
            np.array([got[c][1] - t0 for c in COLUMNS[:6]])[big] * 1e-9, times_s[big],
            rtol=0, atol=1e-9, err_msg=child)


def test_a_wrench_taken_late_counts_its_loads_from_the_grid_time_it_acts_at():
    """Held after its arrival had been integrated past: the loads once it acts are a sample."""
    # Three modes kept: the truncated ones' static part shows at once (the feed-through).
    model = ResponseModel(load_model(EXAMPLE), damping_ratio=0.02, max_modes=3,
                          component_damping=False)
    w = [0.0, 400.0, 0.0, 30.0, 0.0, 0.0]
    run = RealtimeResponse(MS, 5 * MS, 10 ** 12, 10 ** 9)
    run.install(ResponseSimulator(model))
    for k in (0, 5):
        run.tick(ORIGIN + k * MS, lambda o: None, clock_ns=lambda: ORIGIN)
    run.integrator.hold(model.wrench('WingA/tip', w), ORIGIN + 3 * MS)   # acts from 5 ms
    run.tick(ORIGIN + 10 * MS, lambda o: None, clock_ns=lambda: ORIGIN)
    ref = ResponseSimulator(model)
    names = model.interface_names
    samples = [(ORIGIN + k * MS, dict(zip(names, ref.interface_load_array())))
               for k in range(6)]
    ref.set_wrenches({'WingA/tip': w})
    samples.append((ORIGIN + 5 * MS, dict(zip(names, ref.interface_load_array()))))
    for k in range(6, 11):
        ref.step(1e-3, {'WingA/tip': w})
        samples.append((ORIGIN + k * MS, dict(zip(names, ref.interface_load_array()))))
    expected = brute_force(samples)
    top = max(np.abs(v).max() for v, _ in expected.values())
    assert_peaks_equal(run.peaks, expected, rtol=1e-12, atol=1e-12 * top)
    # The feed-through at 5 ms is the largest of some component (else this proves nothing).
    assert any((t == ORIGIN + 5 * MS).any() for _, t in expected.values())


def integrator_peaks(integ):
    """Return a LoadPeaks of everything ``integ`` sampled (taken once, after its advances)."""
    peaks = LoadPeaks()
    folded, samples, final = integ.take_loads()
    names = integ.simulator.model.interface_names
    if folded is not None:
        peaks.merge(folded)
    for times, loads in samples:
        peaks.observe(names, times, loads)
    if final is not None:
        peaks.observe_one(names, *final)
    return peaks


def test_an_input_changing_every_period_and_a_merged_stall_are_sampled(example):
    """More runs of periods than are kept at once (folded on the way), and merged periods."""
    from discus_ros.core.realtime import GridIntegrator
    names = example.interface_names
    # A wrench that changes at every one of 300 periods, taken in one advance.
    sim = ResponseSimulator(example)
    integ = GridIntegrator(sim, MS)
    integ.sample_loads()
    integ.advance(ORIGIN)
    wrench = [[100.0 * np.sin(0.1 * k), 20.0, 0.0, 0.0, 5.0 * np.cos(0.3 * k), 0.0]
              for k in range(300)]
    for k, w in enumerate(wrench):
        integ.hold(example.wrench('docking_port', w), ORIGIN + k * MS)
    integ.advance(ORIGIN + 300 * MS)
    ref = ResponseSimulator(example)
    samples = [(ORIGIN, dict(zip(names, ref.interface_load_array())))]
    for k, w in enumerate(wrench):
        ref.set_wrenches({'docking_port': w})
        samples.append((ORIGIN + k * MS, dict(zip(names, ref.interface_load_array()))))
        ref.step(1e-3, {'docking_port': w})
        samples.append((ORIGIN + (k + 1) * MS, dict(zip(names, ref.interface_load_array()))))
    expected = brute_force(samples)
    top = max(np.abs(v).max() for v, _ in expected.values())
    assert_peaks_equal(integrator_peaks(integ), expected, rtol=1e-10, atol=1e-10 * top)
    # A stall beyond the cap: 80 periods merged into one exact step, 20 one by one; the
    # merged stretch is sampled at its end only.
    sim = ResponseSimulator(example)
    integ = GridIntegrator(sim, MS, max_catch_up=20)
    integ.sample_loads()
    integ.advance(ORIGIN)
    w = [300.0, -40.0, 80.0, 0.0, 12.0, -5.0]
    integ.hold(example.wrench('docking_port', w), ORIGIN)
    integ.advance(ORIGIN + 100 * MS)
    assert integ.merged == 80
    ref = ResponseSimulator(example)
    samples = [(ORIGIN, dict(zip(names, ref.interface_load_array())))]
    ref.set_wrenches({'docking_port': w})
    samples.append((ORIGIN, dict(zip(names, ref.interface_load_array()))))
    ref.step(80e-3, {'docking_port': w})
    samples.append((ORIGIN + 80 * MS, dict(zip(names, ref.interface_load_array()))))
    for k in range(81, 101):
        ref.step(1e-3, {'docking_port': w})
        samples.append((ORIGIN + k * MS, dict(zip(names, ref.interface_load_array()))))
    expected = brute_force(samples)
    top = max(np.abs(v).max() for v, _ in expected.values())
    assert_peaks_equal(integrator_peaks(integ), expected, rtol=1e-10, atol=1e-10 * top)
