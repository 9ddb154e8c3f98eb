r"""
The campaign report: tracked modes, the bounds, the pictures' labels, safe names, old tables.

Checked against:

* the one-sided normal tolerance factor against the published tables (Natrella, NBS Handbook
  91, Table A-7; the same values in ISO 16269-6: n = 10, p = 0.99, c = 0.90: 3.532; n = 10,
  p = c = 0.95: 2.911; n = 20, p = 0.99, c = 0.95: 3.295; to their 3 decimals) and its
  coverage by simulation;
* the order-statistics sample size against the closed form :math:`1 - p^N \ge c` searched
  one n at a time;
* the MAC tracking against the known physical assignment: the example station's two
  identical wings, one wing's twisting frequency dispersed (a factor *s*): that wing's mode is
  :math:`2.2\,s` Hz and the other's 2.2 Hz (the twist barely couples to the hub: 1.4e-5
  relative), the sorted frequencies swap at *s* = 1, the tracked columns do not; a MAC
  below the threshold against :math:`\cos^2` of a constructed rotation.
"""

import csv
import json
import math
import os
import re

from discus_ros.campaign.execution import run_campaign
from discus_ros.campaign.report import (_Table, abbreviate, envelope_figure, file_parts,
                                        heat_map_figure, LABEL_CHARS, write_report)
from discus_ros.campaign.spec import load_campaign
from discus_ros.campaign.stats import (bound_rank, MAC_THRESHOLD, nominal_modes, NominalModes,
                                       normal_k_factor, samples_needed, summarise, track)
from discus_ros.campaign.table import read_table, safe_columns, table_columns
from discus_ros.core.inputs import dump
from discus_ros.core.modes import solve_modes
import numpy as np
import pytest
from repo_paths import EXAMPLE
import scipy.sparse as sp

TWIST_HZ = 2.2                      # the example wings' cantilever twisting frequency


def write(path, data):
    path.write_text(dump(data) if not isinstance(data, str) else data)
    return str(path)


def twist_campaign(tmp_path, samples=16, low=0.9, high=1.1, parameter='frequency:WingA:3',
                   frames=('WingA/tip',), frequencies=8):
    write(tmp_path / 'station.yaml', open(EXAMPLE).read())
    spec = {'model': 'station.yaml', 'seed': 11, 'samples': samples, 'duration': 0.5,
            'dt': 0.01, 'dispersions': [{'parameter': parameter, 'distribution': 'uniform',
                                         'low': low, 'high': high}],
            'cases': [{'name': 'quiet', 'events': []}],
            'record': {'frequencies': frequencies, 'interface_loads': True,
                       'pose_deflections': list(frames)}}
    return write(tmp_path / 'camp.yaml', spec)


def rows_of(path):
    with open(path, newline='') as handle:
        return list(csv.DictReader(handle))


# --------------------------------------------------------------------------- bounds

@pytest.mark.parametrize('n, p, c, table', [(10, 0.99, 0.90, 3.532), (10, 0.95, 0.95, 2.911),
                                            (20, 0.99, 0.95, 3.295)])
def test_normal_k_factor_matches_the_published_tables(n, p, c, table):
    assert abs(normal_k_factor(n, p, c) - table) <= 5e-4     # the tables' last digit


def test_normal_bound_covers_the_quantile_at_its_confidence():
    rng = np.random.default_rng(5)
    n, p, c, trials = 10, 0.99, 0.90, 20000
    k = normal_k_factor(n, p, c)
    x = rng.standard_normal((trials, n))
    bound = x.mean(axis=1) + k * x.std(axis=1, ddof=1)
    from scipy.stats import norm
    covered = float(np.mean(bound >= norm.ppf(p)))
    sigma = math.sqrt(c * (1 - c) / trials)                  # 0.0021
    assert abs(covered - c) < 4 * sigma
    s = summarise(x[0], p, c)
    assert s.k_factor == k and s.normal_bound == pytest.approx(x[0].mean() + k *
                                                               x[0].std(ddof=1), rel=1e-14)
    assert normal_k_factor(1, p, c) is None and math.isnan(summarise([3.0], p, c).normal_bound)


@pytest.mark.parametrize('p, c', [(0.9973, 0.90), (0.95, 0.95), (0.99, 0.99), (0.9, 0.5),
                                  (0.5, 0.5), (0.999, 0.9)])
def test_samples_needed_is_the_smallest_n_of_the_closed_form(p, c):
    n = 1
    while 1.0 - p ** n < c:
        n += 1
    assert samples_needed(p, c) == n
    assert bound_rank(n, p, c) == n and (n == 1 or bound_rank(n - 1, p, c) is None)


def test_wilks_and_the_default_counts():
    assert samples_needed(0.95, 0.95) == 59 and samples_needed(0.9973, 0.90) == 852


# --------------------------------------------------------------------------- MAC tracking

def test_two_identical_wings_keep_their_columns_when_one_is_dispersed(tmp_path):
    campaign = load_campaign(twist_campaign(tmp_path))
    out = tmp_path / 'out'
    run_campaign(campaign, str(out), serial=True, progress=False)
    rows = rows_of(out / 'runs.csv')
    s = np.array([float(r['frequency:WingA:3']) for r in rows])
    assert (s < 0.99).any() and (s > 1.01).any()             # both sides of the swap
    nominal = json.loads((out / 'campaign.json').read_text())['nominal_modes']
    assert nominal[4]['cluster'] == [5, 6] and nominal[4]['description'] == \
        'Solar Wing Twisting'
    for r, factor in zip(rows, s):
        wing_a, wing_b = float(r['mode_5_hz']), float(r['mode_6_hz'])
        # The known assignment: mode 5 is WingA's twist (the first wing of the model).
        assert abs(wing_a / (TWIST_HZ * factor) - 1) < 1e-3    # coupling: 1.4e-5
        assert abs(wing_b / TWIST_HZ - 1) < 1e-3
        assert float(r['mode_5_mac']) > 0.999 and float(r['mode_6_mac']) > 0.999
        # The sorted columns swap at s = 1.
        low, high = float(r['frequency_hz_5']), float(r['frequency_hz_6'])
        assert (low, high) == (min(wing_a, wing_b), max(wing_a, wing_b)) or \
            abs(low - min(wing_a, wing_b)) < 1e-12 * high
        # The other modes are untouched by this dispersion: tracked = sorted.
        for k in (1, 2, 3, 4, 7, 8):
            assert float(r[f'mode_{k}_hz']) == pytest.approx(float(r[f'frequency_hz_{k}']),
                                                             rel=1e-9)
    # Their physical order: each localised nominal vector's strain energy in one wing.
    result = solve_modes(campaign.station, count=8)
    ref = nominal_modes(campaign)
    _, strain = result.system.component_energies(ref.shapes[:, 4:6])
    names = result.system.component_names
    share = strain / strain.sum(axis=0)
    assert share[names.index('WingA'), 0] > 0.999 and share[names.index('WingB'), 1] > 0.999


def synthetic(angle_deg):
    """Return nominal modes e1, e2 (identity mass) and run modes rotated by ``angle_deg``."""
    mass = sp.identity(3, format='csr')
    shapes = np.eye(3)[:, :2]
    nominal = NominalModes(np.array([1.0, 2.0]), shapes, shapes.copy(), ('a', 'b'), (), mass)
    t = math.radians(angle_deg)
    run = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)], [0.0, 0.0]])
    return nominal, run


def test_a_low_mac_is_flagged_not_assigned():
    nominal, run = synthetic(50.0)
    hz, mac = track(nominal, [1.1, 2.1], run)[:2], track(nominal, [1.1, 2.1], run)[2:]
    expected = math.sin(math.radians(50.0)) ** 2               # the better pairing: swapped
    assert MAC_THRESHOLD == 0.5
    assert hz == [2.1, 1.1] and mac == pytest.approx([expected, expected], rel=1e-12)
    nominal, run = synthetic(45.0 + 44.0)                      # nearly swapped
    values = track(nominal, [1.1, 2.1], run)
    assert values[:2] == [2.1, 1.1] and values[2] == pytest.approx(math.sin(
        math.radians(89.0)) ** 2, rel=1e-12)
    nominal, run = synthetic(45.0)                             # ambiguous: 0.5, kept
    values = track(nominal, [1.1, 2.1], run)
    assert values[2:] == pytest.approx([0.5, 0.5], rel=1e-12)
    # A run mode at 60 degrees from both (its rest out of the nominal space): flagged.
    nominal, _ = synthetic(0.0)
    run = np.array([[0.5], [0.0], [math.sqrt(0.75)]])
    values = track(nominal, [1.5], run)
    assert values[0] is None and values[2] == pytest.approx(0.25, rel=1e-12)
    assert values[1] is None and values[3] == 0.0


def test_flagged_runs_are_named_and_left_out_of_the_statistics(tmp_path):
    # WingA's twist (2.2 Hz) made 3 to 4 times stiffer: 6.6 to 8.8 Hz, beyond the 6 modes
    # recorded (the 6th is the arm's 4.33 Hz rotation), so nominal mode 5 (WingA's twist)
    # has no partner in any run: flagged, never assigned; WingB's (mode 6) still tracked.
    campaign = load_campaign(twist_campaign(tmp_path, samples=5, low=3.0, high=4.0,
                                            frequencies=6))
    out = tmp_path / 'out'
    run_campaign(campaign, str(out), serial=True, progress=False)
    rows = rows_of(out / 'runs.csv')
    assert all(r['mode_5_hz'] == '' and float(r['mode_5_mac']) < 0.01 for r in rows)
    assert all(abs(float(r['mode_6_hz']) / TWIST_HZ - 1) < 1e-3 for r in rows)
    write_report(str(out))
    text = (out / 'report.md').read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith('mode 5 Solar Wing Twisting'))
    assert '5 runs below MAC 0.5 (runs 0, 1, 2, 3, 4;' in line and 'left out' in line
    row = next(ln for ln in text.splitlines() if ln.startswith('| mode 5 Solar Wing Twist'))
    assert row.split('|')[2].strip() == '0'
    row = next(ln for ln in text.splitlines() if ln.startswith('| mode 6 Solar Wing Twist'))
    assert row.split('|')[2].strip() == '5'


# --------------------------------------------------------------------------- names

def test_safe_columns_and_file_names():
    assert safe_columns(['deflection_W/tip_m', 'rms_acceleration:C/c.az']) == \
        ['deflection_W.tip_m', 'rms_acceleration:C.c.az']
    assert safe_columns(['x_a/b', 'x_a.b']) == ['x_a.b-2', 'x_a.b']
    parts = file_parts(['dock/speed=0.02/miss=-0.005'])
    assert parts == {'dock/speed=0.02/miss=-0.005': 'dock_speed_0.02_miss_-0.005'}


def test_an_old_table_resumes_in_its_own_layout_and_reports(tmp_path):
    campaign = load_campaign(twist_campaign(tmp_path, samples=6))
    assert not any('/' in c for c in table_columns(campaign))
    out = tmp_path / 'old'
    run_campaign(campaign, str(out), serial=True, progress=False, limit=3)
    # Rewrite it as an earlier version wrote it: '/' in the names, no tracked modes.
    path = out / 'runs.csv'
    rows = rows_of(path)
    old = list(campaign.columns)
    assert 'deflection_WingA/tip_m' in old
    with open(path, 'w', newline='') as handle:
        w = csv.writer(handle, lineterminator='\n')
        w.writerow(old)
        for r in rows:
            w.writerow([r[c] for c in safe_columns(old)])
    meta = json.loads((out / 'campaign.json').read_text())
    meta.pop('nominal_modes')
    meta['columns'] = old
    (out / 'campaign.json').write_text(json.dumps(meta))
    run_campaign(campaign, str(out), serial=True, progress=False, resume=True)
    straight = tmp_path / 'new'
    run_campaign(campaign, str(straight), serial=True, progress=False)
    resumed, fresh = rows_of(path), rows_of(straight / 'runs.csv')
    assert len(resumed) == 6 and list(resumed[0]) == safe_columns(old)
    for a, b in zip(resumed, fresh):
        assert all(a[c] == b[c] for c in a)                   # the same numbers
    meta, header, _ = read_table(str(out))
    assert 'mode_1_hz' not in header and meta['complete'] is True
    write_report(str(out))
    assert 'Sorted frequencies: this table has no tracked modes' in \
        (out / 'report.md').read_text()


# --------------------------------------------------------------------------- pictures

def test_envelope_says_how_many_samples_a_bound_needs(tmp_path):
    campaign = load_campaign(twist_campaign(tmp_path, samples=4))
    out = tmp_path / 'out'
    run_campaign(campaign, str(out), serial=True, progress=False)
    meta, header, rows = read_table(str(out))
    table = _Table(meta, header, rows)
    mask = table.rows_of('quiet')
    texts = [t.get_text() for ax in envelope_figure(table, mask, 'quiet', 0.9973, 0.90).axes
             for t in ax.texts]
    assert texts == ['no P99.73/90 order-statistics bound: needs 852 samples (has 4)'] * 2
    # With a bound for every bar, nothing is said.
    fig = envelope_figure(table, mask, 'quiet', 0.5, 0.5)
    assert not [t for ax in fig.axes for t in ax.texts]
    written = write_report(str(out))
    assert not any('=' in os.path.basename(p) for p in written)


def test_heat_map_labels_of_38_rows_do_not_overlap():
    labels = [f'peak_{"Rescue_CSM_Capture_Interface" if k % 2 else "ATM"}_{k}_fx'
              for k in range(30)] + [f'mode {k} Solar Wing In-Plane Bending ({k}.123 Hz)'
                                     for k in range(8)]
    params = ['stiffness:Rescue_CSM', 'mass:Rescue_CSM', 'frequency:OWS_SA_1']
    rho = np.linspace(-1, 1, 38 * 3).reshape(38, 3)
    fig = heat_map_figure(labels, params, rho, 'capture')
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    ticks = ax.get_yticklabels()
    assert len(ticks) == 38
    boxes = sorted((t.get_window_extent(renderer) for t in ticks), key=lambda b: b.y0)
    assert all(t.get_fontsize() >= 8 for t in ticks)
    assert all(lo.y1 <= hi.y0 for lo, hi in zip(boxes, boxes[1:]))   # no overlap
    assert all(len(t.get_text()) <= LABEL_CHARS for t in ticks)
    fig_box = fig.bbox
    assert all(b.x0 >= fig_box.x0 for b in boxes)                      # inside the picture
    assert abbreviate('x' * 30 + 'END', 20).endswith('END') and len(abbreviate('y' * 99)) == \
        LABEL_CHARS
    assert re.fullmatch(r'mode 3 Solar Wing In-Plane Bending \(3\.123 Hz\)', labels[33])
