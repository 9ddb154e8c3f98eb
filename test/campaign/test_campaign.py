r"""
Campaigns in this process (no Dask): the file, the seeds, one run, the table, the statistics.

Checked against:

* a campaign without dispersion reproduces ``discus simulate --scenario --json`` exactly;
* two bodies on an axial spring *k*: :math:`f = \sqrt{k/\mu}/2\pi`, so a stiffness factor *s*
  gives :math:`f_0\sqrt{s}` and, to first order, :math:`\bar f = f_0`, :math:`\sigma_f =
  f_0\sigma_s/2` (:math:`\partial\ln f/\partial\ln s = 1/2`);
* the order-statistics bound against its binomial definition (a sum of :math:`\binom{n}{j}
  p^j(1-p)^{n-j}` written out), Wilks' classic sample counts, and its coverage by simulation.
"""

import json
import math
import os

from campaign_harness import K, MU, spring_pair, table, write
from discus_ros.campaign.execution import plan_tasks, run_campaign
from discus_ros.campaign.runner import run_one
from discus_ros.campaign.sampling import run_seed, sample_factors
from discus_ros.campaign.spec import campaign_from_dict, load_campaign
from discus_ros.campaign.stats import bound_rank, rank_correlation, samples_needed, summarise
from discus_ros.campaign.table import read_rows
from discus_ros.cli import main as cli_main
from discus_ros.core.errors import InputError, ModelError
import numpy as np
import pytest
from repo_paths import CONFIG, EXAMPLE
from response_reference import example_with_visitor

F0 = math.sqrt(K / MU) / (2 * math.pi)  # Hz, the axial mode


def visitor_model(tmp_path):
    """Write the example station with a visiting vehicle (docks at the Lab's end)."""
    data = example_with_visitor()
    return write(tmp_path / 'visitor.yaml', data)


def docking_campaign(tmp_path, dispersions, samples=2, **extra):
    model = visitor_model(tmp_path)
    write(tmp_path / 'pulse.yaml', {'events': [
        {'time': 0.2, 'wrench': {'frame': 'WingA/tip', 'value': [0, 0, 50.0, 0, 0, 0],
                                 'until': 0.5}}]})
    spec = {'model': os.path.basename(model), 'seed': 7, 'samples': samples,
            'duration': 3.0, 'dt': 0.005, 'damping': 0.01, 'dispersions': dispersions,
            'cases': [{'name': 'pulse', 'scenario': 'pulse.yaml'},
                      {'name': 'dock', 'grid': {'speed': [0.02, 0.05]},
                       'events': [{'time': 0.5, 'dock': 'Visitor',
                                   'velocity': ['-${speed}', 0, 0, 0, 0, 0]}]}],
            'record': {'frequencies': 4, 'interface_loads': True,
                       'pose_deflections': ['WingA/tip', 'Visitor']}}
    spec.update(extra)
    return write(tmp_path / 'camp.yaml', spec)


ZERO = [{'parameter': 'stiffness:Lab', 'distribution': 'normal', 'mean': 1.0, 'sigma': 0.0},
        {'parameter': 'frequency:WingA:1', 'distribution': 'log-normal', 'sigma': 0.0},
        {'parameter': 'stiffness:Arm:rz', 'distribution': 'uniform', 'low': 1.0, 'high': 1.0}]


# --------------------------------------------------------------------------- the file


def test_grid_expands_with_substitution(tmp_path):
    campaign = load_campaign(docking_campaign(tmp_path, ZERO))
    assert [c.name for c in campaign.cases] == ['pulse', 'dock/speed=0.02', 'dock/speed=0.05']
    # '-${speed}' is re-read as a number after the substitution.
    dock = campaign.cases[2].scenario.events[0]
    assert dock.action == 'dock' and list(dock.value) == [-0.05, 0, 0, 0, 0, 0]
    assert campaign.total_runs == 6 and campaign.case_of(5) == 2
    cols = campaign.columns
    assert cols[:6] == ['run', 'case', 'seed', 'stiffness:Lab', 'frequency:WingA:1',
                        'stiffness:Arm:rz']
    assert cols[6:10] == [f'frequency_hz_{k}' for k in range(1, 5)]
    # The load columns span every configuration of every case (the Visitor once docked).
    assert 'peak_Visitor_fx' in cols and 'peak_time_Lab_mz' in cols
    assert cols[-4:] == ['deflection_WingA/tip_m', 'rotation_WingA/tip_rad',
                         'deflection_Visitor_m', 'rotation_Visitor_rad']


BAD = [
    ({'seed': -1}, "camp.yaml: field 'seed': expected a whole number >= 0, got -1"),
    ({'samples': 0}, "camp.yaml: field 'samples': expected a whole number >= 1, got 0"),
    ({'dt': 'fast'}, "camp.yaml: field 'dt': expected a number, got str 'fast'"),
    ({'model': 'nowhere.yaml'}, "camp.yaml: field 'model': no such file: "),
    ({'speed': 3}, "camp.yaml: field 'speed': unknown key"),
    ({'dispersions': [{'parameter': 'stiffness:Nobody', 'distribution': 'normal',
                       'sigma': 0.1}]},
     "camp.yaml: dispersions[0], field 'parameter': 'stiffness:Nobody': unknown"),
    ({'dispersions': [{'parameter': 'stiffness:Lab', 'distribution': 'normal',
                       'sigma': -0.1}]},
     "camp.yaml: dispersions[0], field 'sigma': must be >= 0, got -0.1"),
    ({'dispersions': [{'parameter': 'stiffness:Lab', 'distribution': 'normal',
                       'sigma': 0.3}]},
     "camp.yaml: dispersions[0], field 'sigma': 0.3: a normal scale factor must stay > 0"),
    ({'dispersions': [{'parameter': 'stiffness:Lab', 'distribution': 'weibull'}]},
     "camp.yaml: dispersions[0], field 'distribution': expected one of normal, uniform, "
     "log-normal, got 'weibull'"),
    ({'dispersions': [{'parameter': 'stiffness:Lab', 'distribution': 'uniform', 'low': 1.2,
                       'high': 1.1}]},
     "camp.yaml: dispersions[0], field 'high': 1.1 is below low 1.2"),
    ({'dispersions': [{'parameter': 'stiffness:Lab', 'distribution': 'uniform', 'low': 1.0}]},
     "camp.yaml: dispersions[0], field 'high': missing"),
    ({'cases': []}, "camp.yaml: field 'cases': expected a non-empty list of cases"),
    ({'cases': [{'name': 'x', 'events': [{'time': 1.0, 'dock': 'Nobody'}]}]},
     "camp.yaml: cases[0]: events[0], field 'dock': unknown vehicle 'Nobody'"),
    ({'cases': [{'name': 'x', 'grid': {'v': [1]}, 'events': [
        {'time': 1.0, 'dock': 'Visitor', 'velocity': ['${w}', 0, 0, 0, 0, 0]}]}]},
     "camp.yaml: cases[0], field 'grid': '${w}' in the events is not a grid key (keys: v)"),
    ({'cases': [{'name': 'x', 'scenario': 'none.yaml'}]},
     "camp.yaml: cases[0], field 'scenario': no such file: "),
    ({'cases': [{'name': 'x', 'events': []}, {'name': 'x', 'events': []}]},
     "camp.yaml: cases[1], field 'name': case 'x' given twice"),
    ({'record': {'frequencies': 500}},
     "camp.yaml: field 'record.frequencies': the model has 18 elastic modes, not 500"),
    ({'record': {'pose_deflections': ['WingC/tip']}},
     "camp.yaml: field 'record.pose_deflections[0]': unknown frame 'WingC/tip'"),
    ({'record': {'interface_loads': 'yes'}},
     "camp.yaml: field 'record.interface_loads': expected true or false, got str 'yes'"),
]


@pytest.mark.parametrize('change, message', BAD, ids=[m.split(': ')[1] + str(i)
                                                      for i, (_, m) in enumerate(BAD)])
def test_bad_campaign_file_is_one_line_naming_file_and_field(tmp_path, change, message):
    path = docking_campaign(tmp_path, ZERO)
    spec = {**load_yaml_dict(path), **change}
    write(tmp_path / 'camp.yaml', spec)
    with pytest.raises(ModelError) as info:
        load_campaign(path)
    text = str(info.value)
    assert '\n' not in text
    assert text.startswith(str(tmp_path / 'camp.yaml') + ':')
    assert message.split('camp.yaml', 1)[1] in text.split(str(tmp_path), 1)[1]


def load_yaml_dict(path):
    from discus_ros.core.inputs import load_yaml
    return load_yaml(path)


def test_bad_campaign_file_from_the_cli(tmp_path, capsys):
    path = write(tmp_path / 'camp.yaml', {**load_yaml_dict(docking_campaign(tmp_path, ZERO)),
                                          'duration': -1})
    assert cli_main(['campaign', path, '-o', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"discus: error: {path}: field 'duration': must be > 0, got -1"
    assert not (tmp_path / 'out').exists()


# --------------------------------------------------------------------------- seeds


def test_run_seeds_are_the_spawned_children_of_the_campaign_seed():
    children = np.random.SeedSequence(1234).spawn(5)
    for i, child in enumerate(children):
        assert run_seed(1234, i) == int(child.generate_state(1, np.uint64)[0])
    assert len({run_seed(1234, i) for i in range(1000)}) == 1000
    assert run_seed(1235, 0) != run_seed(1234, 0)


def test_factors_follow_their_distributions(tmp_path):
    spec = campaign_from_dict({
        'model': EXAMPLE, 'seed': 3, 'samples': 1, 'duration': 1.0, 'dt': 0.1,
        'cases': [{'name': 'c', 'events': []}],
        'dispersions': [
            {'parameter': 'stiffness:Lab', 'distribution': 'normal', 'mean': 1.1,
             'sigma': 0.05},
            {'parameter': 'stiffness:Arm', 'distribution': 'uniform', 'low': 0.8, 'high': 0.9},
            {'parameter': 'frequency:WingA', 'distribution': 'lognormal', 'median': 2.0,
             'sigma': 0.1}]}, str(tmp_path / 'c.yaml'))
    draws = np.array([sample_factors(spec.dispersions, run_seed(3, i)) for i in range(4000)])
    assert draws[:, 0].mean() == pytest.approx(1.1, abs=4 * 0.05 / math.sqrt(4000))
    assert draws[:, 0].std() == pytest.approx(0.05, rel=0.05)
    assert 0.8 <= draws[:, 1].min() and draws[:, 1].max() < 0.9
    assert np.median(np.log(draws[:, 2])) == pytest.approx(math.log(2.0), abs=0.01)
    assert np.log(draws[:, 2]).std() == pytest.approx(0.1, rel=0.05)
    # One variate per dispersion, in order: dropping the last leaves the others unchanged.
    assert sample_factors(spec.dispersions[:2], run_seed(3, 17)) == \
        sample_factors(spec.dispersions, run_seed(3, 17))[:2]


# --------------------------------------------------------------------------- runs


def test_zero_dispersion_reproduces_discus_simulate_for_each_case(tmp_path, capsys):
    path = docking_campaign(tmp_path, ZERO, record={'frequencies': 4})
    campaign = load_campaign(path)
    out = tmp_path / 'out'
    outcome = run_campaign(campaign, str(out), serial=True, progress=False)
    assert outcome.complete and outcome.ran == 6 and outcome.workers == 0
    rows = table(out / 'runs.csv')
    assert [int(r['run']) for r in rows] == list(range(6))
    assert all(r[p['parameter']] == '1.0' for r in rows for p in ZERO)
    model = str(tmp_path / 'visitor.yaml')
    freqs = [float(v) for v in _modes_json(model, capsys)[:4]]
    for case in campaign.cases:
        scenario = tmp_path / f'{case.name.replace("/", "_")}.yaml'
        write(scenario, {'events': case.events})
        assert cli_main(['simulate', model, '--scenario', str(scenario), '--duration', '3',
                         '--dt', '0.005', '--damping', '0.01', '--json']) == 0
        peaks = json.loads(capsys.readouterr().out)['interface_load_peaks']
        for row in (r for r in rows if r['case'] == case.name):
            assert [float(row[f'frequency_hz_{k}']) for k in range(1, 5)] == freqs
            for child in campaign.interfaces:
                if child not in peaks:          # the Visitor in the pulse case
                    assert row[f'peak_{child}_fx'] == '' and row[f'peak_time_{child}_fx'] == ''
                    continue
                got = [float(row[f'peak_{child}_{c}']) for c in
                       ('fx', 'fy', 'fz', 'mx', 'my', 'mz')]
                assert got == peaks[child]['force'] + peaks[child]['torque'], (case, child)
                times = [float(row[f'peak_time_{child}_{c}']) for c in
                         ('fx', 'fy', 'fz', 'mx', 'my', 'mz')]
                assert times == peaks[child]['time_s']
    assert float(rows[4]['peak_Visitor_fx']) > 0.0


def _modes_json(model, capsys):
    assert cli_main(['modes', model, '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    return [m['frequency_hz'] for m in doc['modes']]


def test_frequency_under_a_stiffness_dispersion_agrees_with_the_first_order_sensitivity(
        tmp_path):
    sigma, n = 0.02, 400
    write(tmp_path / 'camp.yaml', {
        'model': os.path.basename(spring_pair(tmp_path)), 'seed': 11, 'samples': n,
        'duration': 1.0, 'dt': 0.1, 'cases': [{'name': 'free', 'events': []}],
        'dispersions': [{'parameter': 'stiffness:B:x', 'distribution': 'normal',
                         'sigma': sigma}],
        'record': {'frequencies': 1, 'interface_loads': False}})
    campaign = load_campaign(tmp_path / 'camp.yaml')
    run_campaign(campaign, str(tmp_path / 'out'), serial=True, progress=False)
    rows = table(tmp_path / 'out' / 'runs.csv')
    s = np.array([float(r['stiffness:B:x']) for r in rows])
    f = np.array([float(r['frequency_hz_1']) for r in rows])
    # Each run: the closed form f0 sqrt(s) exactly (the dispersion scales K_xx by s).
    np.testing.assert_allclose(f, F0 * np.sqrt(s), rtol=1e-9)
    # First order: mean f0, spread f0 sigma / 2; within the sampling error of n runs.
    assert abs(f.mean() - F0) < 3 * F0 * sigma / 2 / math.sqrt(n)
    assert f.std(ddof=1) == pytest.approx(F0 * sigma / 2, rel=3 / math.sqrt(2 * (n - 1)))
    # Against the sampled factors themselves the first order is exact to O(sigma^2):
    # mean(f) = f0 (1 + mean(s - 1) / 2) - f0 sigma^2 / 8, std(f) = f0 std(s) / 2 (1 + O(sigma)).
    assert f.mean() == pytest.approx(F0 * (1 + (s.mean() - 1) / 2), rel=sigma ** 2)
    assert f.std(ddof=1) == pytest.approx(F0 * s.std(ddof=1) / 2, rel=2 * sigma)
    assert rank_correlation(s, f) == pytest.approx(1.0)


def test_a_run_is_reproduced_from_its_seed_alone(tmp_path):
    disp = [{'parameter': 'stiffness:Lab', 'distribution': 'normal', 'sigma': 0.1},
            {'parameter': 'frequency:WingA', 'distribution': 'uniform', 'low': 0.9,
             'high': 1.1}]
    record = {'frequencies': 3, 'interface_loads': False}
    campaign = load_campaign(docking_campaign(tmp_path, disp, record=record))
    row = run_one(campaign, 4)
    assert row[:3] == [4, 'dock/speed=0.05', run_seed(7, 4)]
    assert row[3:5] == sample_factors(campaign.dispersions, row[2])
    assert row == run_one(campaign, 4)


def test_a_bad_sampled_factor_names_the_run(tmp_path):
    disp = [{'parameter': 'stiffness:Lab', 'distribution': 'uniform', 'low': 0.0001,
             'high': 0.0001}]
    campaign = load_campaign(docking_campaign(tmp_path, disp))
    bad = campaign.dispersions[0].__class__('stiffness:Lab', 'normal',
                                            (('mean', -1.0), ('sigma', 0.0)))
    import dataclasses
    broken = dataclasses.replace(campaign, dispersions=(bad,))
    with pytest.raises(InputError, match=r'^run 3 \(case dock/speed=0.02, seed \d+\): '
                                         r'stiffness:Lab: sampled scale factor -1 is not > 0'):
        run_one(broken, 3)


# --------------------------------------------------------------------------- table


def test_resumed_campaign_equals_one_run_straight_through(tmp_path):
    # The calibrate kinds, a coupling among them (its column name has a comma: quoted).
    disp = [{'parameter': 'stiffness:Lab', 'distribution': 'normal', 'sigma': 0.1},
            {'parameter': 'stiffness:Visitor:x', 'distribution': 'log-normal', 'sigma': 0.2},
            {'parameter': 'stiffness:Arm:y,rz', 'distribution': 'uniform', 'low': 0.5,
             'high': 1.5},
            {'parameter': 'mass:Visitor', 'distribution': 'normal', 'sigma': 0.05}]
    campaign = load_campaign(docking_campaign(tmp_path, disp, samples=3))
    straight = tmp_path / 'straight'
    run_campaign(campaign, str(straight), serial=True, progress=False)
    pieces = tmp_path / 'pieces'
    first = run_campaign(campaign, str(pieces), serial=True, progress=False, limit=4)
    assert (first.ran, first.done, first.complete) == (4, 4, False)
    # A hard interruption in the middle of a row: the cut line is dropped on resume.
    text = (pieces / 'runs.csv').read_text()
    (pieces / 'runs.csv').write_text(text + text.splitlines()[-1][:25])
    with pytest.raises(InputError, match='exists: continue that campaign with --resume'):
        run_campaign(campaign, str(pieces), serial=True, progress=False)
    second = run_campaign(campaign, str(pieces), serial=True, progress=False, resume=True,
                          limit=2)
    assert (second.ran, second.done) == (2, 6)
    third = run_campaign(campaign, str(pieces), serial=True, progress=False, resume=True)
    assert (third.ran, third.done, third.complete) == (3, 9, True)
    assert (pieces / 'runs.csv').read_bytes() == (straight / 'runs.csv').read_bytes()
    rows = table(pieces / 'runs.csv')
    assert 0.5 <= float(rows[0]['stiffness:Arm:y,rz']) < 1.5 and rows[0]['mass:Visitor']
    meta = json.loads((pieces / 'campaign.json').read_text())
    assert meta['complete'] and meta['total_runs'] == 9
    # Nothing left to do: a resume runs nothing and keeps the table.
    assert run_campaign(campaign, str(pieces), serial=True, progress=False,
                        resume=True).ran == 0
    assert (pieces / 'runs.csv').read_bytes() == (straight / 'runs.csv').read_bytes()


def test_resume_refuses_a_table_of_another_campaign(tmp_path):
    campaign = load_campaign(docking_campaign(tmp_path, ZERO, samples=1))
    run_campaign(campaign, str(tmp_path / 'out'), serial=True, progress=False, limit=1)
    other = load_campaign(docking_campaign(tmp_path, ZERO, samples=1, seed=8))
    with pytest.raises(InputError, match='was written by a different campaign'):
        run_campaign(other, str(tmp_path / 'out'), serial=True, progress=False, resume=True)


def test_tasks_are_batches_of_one_case():
    class Fake:
        samples = 5

        def case_of(self, run):
            return run // 5

    assert plan_tasks(Fake(), [0, 1, 2, 3, 4, 5, 6, 9, 12], 2) == \
        [[0, 1], [2, 3], [4], [5, 6], [9], [12]]


# --------------------------------------------------------------------------- statistics


def _binomial_rank(n, p, c):
    """Return the smallest k with sum_{j<k} C(n, j) p^j (1 - p)^(n - j) >= c (or None)."""
    total = 0.0
    for k in range(1, n + 1):
        total += math.comb(n, k - 1) * p ** (k - 1) * (1 - p) ** (n - k + 1)
        if total >= c - 1e-12:
            return k
    return None


@pytest.mark.parametrize('n, p, c', [(59, 0.95, 0.95), (58, 0.95, 0.95), (93, 0.95, 0.95),
                                     (200, 0.9, 0.9), (1000, 0.9973, 0.9),
                                     (852, 0.9973, 0.9), (851, 0.9973, 0.9), (10, 0.5, 0.5),
                                     (1, 0.5, 0.4)])
def test_order_statistics_bound_matches_its_binomial_definition(n, p, c):
    assert bound_rank(n, p, c) == _binomial_rank(n, p, c)


def test_order_statistics_bound_known_counts_and_coverage():
    # Wilks: 59 runs for 95/95 with the largest, 93 with the second largest.
    assert samples_needed(0.95, 0.95) == 59
    assert bound_rank(59, 0.95, 0.95) == 59 and bound_rank(58, 0.95, 0.95) is None
    assert bound_rank(93, 0.95, 0.95) == 92 and bound_rank(92, 0.95, 0.95) == 92
    assert samples_needed(0.9973, 0.9) == 852
    assert bound_rank(852, 0.9973, 0.9) == 852 and bound_rank(851, 0.9973, 0.9) is None
    # Coverage: the k-th of n uniform samples is above the p-quantile in a fraction c or more.
    n, p, c = 100, 0.9, 0.95
    k = bound_rank(n, p, c)
    rng = np.random.default_rng(5)
    trials = 20000
    kth = np.sort(rng.random((trials, n)), axis=1)[:, k - 1]
    from scipy.stats import binom
    exact = binom.cdf(k - 1, n, p)
    assert exact >= c > binom.cdf(k - 2, n, p)
    assert np.mean(kth >= p) == pytest.approx(exact, abs=4 * math.sqrt(c * (1 - c) / trials))
    s = summarise(np.arange(1.0, 101.0)[::-1], p, c)
    assert (s.count, s.maximum, s.bound, s.rank) == (100, 100.0, float(k), k)
    assert s.mean == 50.5 and s.std == pytest.approx(np.std(np.arange(100), ddof=1))
    assert math.isnan(summarise(np.ones(10), 0.9973, 0.9).bound)


def test_rank_correlation():
    x = np.arange(20.0)
    assert rank_correlation(x, np.exp(x)) == pytest.approx(1.0)
    assert rank_correlation(x, -x ** 3) == pytest.approx(-1.0)
    assert math.isnan(rank_correlation(x, np.ones(20)))
    from scipy.stats import spearmanr
    rng = np.random.default_rng(1)
    a, b = rng.random(50), rng.random(50)
    assert rank_correlation(a, b) == pytest.approx(spearmanr(a, b)[0], abs=1e-12)


# --------------------------------------------------------------------------- report


def test_report_statistics_and_pictures(tmp_path, capsys):
    disp = [{'parameter': 'stiffness:Lab', 'distribution': 'normal', 'sigma': 0.1},
            {'parameter': 'frequency:WingA:1', 'distribution': 'uniform', 'low': 0.8,
             'high': 1.2}]
    campaign = load_campaign(docking_campaign(tmp_path, disp, samples=4))
    out = tmp_path / 'out'
    run_campaign(campaign, str(out), serial=True, progress=False)
    assert cli_main(['campaign', 'report', str(out), '--probability', '0.5',
                     '--confidence', '0.5']) == 0
    printed = capsys.readouterr().out.split()
    names = {os.path.basename(p) for p in printed if p != 'wrote'}
    assert names == {'report.md', 'frequencies.png', 'envelope_pulse.png',
                     'sensitivity_pulse.png', 'envelope_dock_speed_0.02.png',
                     'sensitivity_dock_speed_0.02.png', 'envelope_dock_speed_0.05.png',
                     'sensitivity_dock_speed_0.05.png'}
    for name in names - {'report.md'}:
        assert (out / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    text = (out / 'report.md').read_text()
    header, rows = read_rows(str(out / 'runs.csv'))
    col = header.index('peak_Visitor_fx')
    values = [float(r[col]) for r in rows if r[1] == 'dock/speed=0.05']
    s = summarise(values, 0.5, 0.5)
    line = next(ln for ln in text.splitlines()
                if ln.startswith('| Visitor | fx |') and f'| {s.maximum:.5g} |' in ln)
    assert f'| {s.mean:.5g} | {s.std:.5g} | {s.maximum:.5g} | {s.bound:.5g} |' in line
    assert '`frequency:WingA:1`' in text and 'P50/50' in text
    # The first WingA mode follows its frequency factor (a rank correlation of 1); the modes
    # are named after the nominal ones.
    assert '| mode 1 Solar Wing Bending' in text and '+1.000 |' in text


def test_report_of_a_directory_without_a_campaign(tmp_path, capsys):
    assert cli_main(['campaign', 'report', str(tmp_path)]) == 2
    assert 'no campaign here (no campaign.json' in capsys.readouterr().err


def test_shipped_campaign_file_is_valid():
    campaign = load_campaign(os.path.join(CONFIG, 'skylab_campaign.yaml'))
    assert campaign.cases[0].scenario.events[0].target == 'Rescue_CSM'
    assert len(campaign.cases) == 6 and campaign.record.frequencies == 10
