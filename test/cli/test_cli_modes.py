"""
``discus modes``: the JSON document of issue 2 point 6 and the text table.

The command runs in a subprocess as a user would start it. Frequencies are
checked against the independent absolute-coordinate assembly of
:mod:`fe_reference`, not against captured output.
"""

import json
import math
import os
import re
import subprocess
import sys

from discus_ros.core.model import load_model
from fe_reference import AbsoluteStation
import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')


def discus(*args):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)


@pytest.fixture(scope='module')
def example_json():
    """Return the parsed ``discus modes --json`` output for the example station."""
    proc = discus('modes', EXAMPLE, '--json')
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ''
    return json.loads(proc.stdout)


@pytest.fixture(scope='module')
def reference():
    """Return the independent reference of the example station and its components."""
    station = load_model(EXAMPLE)
    data = station.raw_copy()
    names = [m['name'] for m in data['modules']] + [a['name'] for a in data['appendages']]
    groups = {c.get('group', c['name']) for c in data['modules'] + data['appendages']}
    return station, AbsoluteStation(data), names, groups


def test_json_schema_exactly(example_json, reference):
    station, ref, names, groups = reference
    doc = example_json
    assert set(doc) == {'model', 'dof', 'rigid_body_modes', 'modes'}
    assert isinstance(doc['model'], str) and doc['model'] == station.name
    assert type(doc['dof']) is int and doc['dof'] == ref.mass.shape[0] == station.dof
    assert type(doc['rigid_body_modes']) is int and doc['rigid_body_modes'] == 6
    assert isinstance(doc['modes'], list)
    assert len(doc['modes']) == doc['dof'] - doc['rigid_body_modes']
    keys = {'mode', 'frequency_hz', 'description', 'dominant', 'kinetic_energy',
            'strain_energy'}
    for number, mode in enumerate(doc['modes'], start=1):
        assert set(mode) == keys
        assert type(mode['mode']) is int and mode['mode'] == number
        assert isinstance(mode['frequency_hz'], float) and mode['frequency_hz'] > 0
        assert isinstance(mode['description'], str) and mode['description']
        assert isinstance(mode['dominant'], str) and mode['dominant'] in groups
        assert mode['description'].startswith(mode['dominant'])
        for key in ('kinetic_energy', 'strain_energy'):
            fractions = mode[key]
            assert isinstance(fractions, dict)
            assert set(fractions) == set(names)
            assert all(isinstance(v, float) and 0.0 <= v <= 1.0 + 1e-12
                       for v in fractions.values())
            assert math.isclose(sum(fractions.values()), 1.0, abs_tol=1e-9)


def test_json_frequencies_match_independent_reference(example_json, reference):
    freqs = [m['frequency_hz'] for m in example_json['modes']]
    assert freqs == sorted(freqs)
    np.testing.assert_allclose(freqs, reference[1].frequencies_hz(), rtol=1e-9)


def test_json_dominant_group_holds_the_energy(example_json, reference):
    # The dominant group holds the largest share of kinetic plus strain energy.
    station = reference[0]
    group_of = {c.name: c.group for c in station.modules + station.appendages}
    for mode in example_json['modes']:
        score = {}
        for key in ('kinetic_energy', 'strain_energy'):
            for comp, frac in mode[key].items():
                score[group_of[comp]] = score.get(group_of[comp], 0.0) + frac
        assert mode['dominant'] == max(score, key=score.get)


def test_json_strain_energy_of_an_isolated_wing_mode(example_json):
    # The wings' twisting modes (2.2 Hz cantilever, torsion participation only) keep nearly
    # all the strain energy in the wings; the free primary never holds strain energy.
    for mode in example_json['modes']:
        assert mode['strain_energy']['Core'] == 0.0
    twist = [m for m in example_json['modes'] if abs(m['frequency_hz'] - 2.2) < 0.01]
    assert len(twist) == 2
    for mode in twist:
        assert mode['strain_energy']['WingA'] + mode['strain_energy']['WingB'] > 0.999
        assert mode['description'] == 'Solar Wing Twisting'


def test_json_count(reference):
    proc = discus('modes', EXAMPLE, '--json', '--count', '5')
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert [m['mode'] for m in doc['modes']] == [1, 2, 3, 4, 5]
    np.testing.assert_allclose([m['frequency_hz'] for m in doc['modes']],
                               reference[1].frequencies_hz()[:5], rtol=1e-9)


ROW = re.compile(r'^\s*(\d+)\s+(\d+\.\d+)\s+(.+?)\s+(\d+\.\d)\s+(\d+\.\d)\s*$')


def table_rows(text):
    """Return the parsed mode rows (number, frequency, description, KE %, PE %)."""
    rows = []
    for line in text.splitlines():
        match = ROW.match(line)
        if match:
            rows.append((int(match[1]), float(match[2]), match[3], float(match[4]),
                         float(match[5])))
    return rows


def test_text_table_has_a_row_per_mode(example_json, reference):
    proc = discus('modes', EXAMPLE)
    assert proc.returncode == 0, proc.stderr
    rows = table_rows(proc.stdout)
    modes = example_json['modes']
    assert [r[0] for r in rows] == list(range(1, len(modes) + 1))
    np.testing.assert_allclose([r[1] for r in rows], reference[1].frequencies_hz(),
                               rtol=1e-4)
    for row, mode in zip(rows, modes):
        assert row[2] == mode['description']
        assert 0.0 <= row[3] <= 100.0 and 0.0 <= row[4] <= 100.0
    assert f"{example_json['dof']} DOF" in proc.stdout
    assert '6 rigid-body modes' in proc.stdout


def test_text_table_count_and_cut_off():
    proc = discus('modes', EXAMPLE, '--count', '3')
    assert proc.returncode == 0, proc.stderr
    assert [r[0] for r in table_rows(proc.stdout)] == [1, 2, 3]
    proc = discus('modes', EXAMPLE, '--max-frequency', '2.0')
    assert proc.returncode == 0, proc.stderr
    rows = table_rows(proc.stdout)
    assert rows and all(r[1] <= 2.0 for r in rows)


@pytest.mark.parametrize('args', [['--count', '0'], ['--count', 'many'],
                                  ['--max-frequency', '-1'], ['--bogus']])
def test_bad_arguments_are_usage_errors(args):
    proc = discus('modes', EXAMPLE, *args)
    assert proc.returncode == 2
    assert proc.stdout == ''
    assert 'Traceback' not in proc.stderr


def test_default_model_runs():
    proc = discus('modes', '--json', '--count', '3')
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert len(doc['modes']) == 3
