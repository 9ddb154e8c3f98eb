"""
``discus import`` and ``discus check`` as a user runs them (subprocess).

The contract command of issue 12 on the shipped boom (docs/fe-example, a
10-element beam of the repository's FE reference in mm-kg-s), the entry pasted
into a model, the whole-model check, the OP4 path on pyYeti's outboard model,
and the one-line refusals (exit status 2).
"""

import json
import os
import subprocess
import sys

from discus_ros.core.inputs import parse_yaml
from discus_ros.core.model import load_model, model_from_dict
from fe_reference import beam_matrices, Cantilever
import numpy as np
import pytest
import scipy.io

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, 'docs', 'fe-example')
BOOM = ['--mass', os.path.join(EXAMPLE, 'boom_M.mtx'),
        '--stiffness', os.path.join(EXAMPLE, 'boom_K.mtx'),
        '--grids', os.path.join(EXAMPLE, 'boom_grids.csv'), '--boundary', '1']


def discus(*args, cwd=ROOT):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=120)


def test_shipped_boom_is_the_fe_reference_beam():
    # mm-kg-s: E, G in mN/mm^2, density in kg/mm^3 (docs/fe-import.md).
    props = {'e_mod': 7.0e7, 'g_mod': 2.6e7, 'area': 2000.0, 'iy': 4.0e5, 'iz': 9.0e5,
             'j_torsion': 6.0e5, 'rho': 2.7e-6}
    pts = np.outer(np.linspace(0, 4000.0, 11), [1, 0, 0])
    k, m = beam_matrices(pts, [0, 1, 0], props)
    k_file = scipy.io.mmread(os.path.join(EXAMPLE, 'boom_K.mtx')).toarray()
    m_file = scipy.io.mmread(os.path.join(EXAMPLE, 'boom_M.mtx')).toarray()
    assert np.allclose(k_file, k, rtol=0, atol=1e-12 * np.abs(k).max())
    assert np.allclose(m_file, m, rtol=0, atol=1e-12 * np.abs(m).max())


def test_json_report_with_an_output_file_is_a_document_alone(tmp_path):
    import json
    out = tmp_path / 'beam.yaml'
    proc = discus('import', 'matrices', *BOOM, '--units', 'mm-kg-s', '--modes', 8,
                  '--name', 'beam', '--parent', 'hub', '--mount', '0,0,0', '-o', out, '--json')
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)            # nothing but the document on stdout
    assert report['passed'] and f'wrote {out}' in proc.stderr and out.exists()


def test_contract_command_writes_a_pastable_entry(tmp_path):
    out = tmp_path / 'beam.yaml'
    proc = discus('import', 'matrices', *BOOM, '--units', 'mm-kg-s', '--modes', 8,
                  '--name', 'beam', '--parent', 'hub', '--mount', '0,0,0', '-o', out)
    assert proc.returncode == 0, proc.stderr
    assert 'units assumed: mm-kg-s (length mm = 0.001 m' in proc.stdout
    assert 'mass: 21.6 kg' in proc.stdout and 'wrote ' in proc.stdout
    entries = parse_yaml(out.read_text())
    assert isinstance(entries, list) and len(entries) == 1
    entry = entries[0]
    assert entry['modes']['labels'][:2] == ['Bending z', 'Bending y']
    assert set(entry) >= {'name', 'parent', 'mount', 'mass', 'center_of_mass', 'inertia',
                          'modes', 'nodes'}
    station = model_from_dict({'name': 'hub', 'modules': [
        {'name': 'hub', 'mass': 60.0, 'center_of_mass': [0, 0, 0],
         'inertia': [9.0, 11.0, 13.0, 0, 0, 0]}], 'appendages': entries})
    app = station.appendages[0]
    # SI frequencies of the same beam in SI units (unit conversion checked end to end).
    props = {'e_mod': 7.0e10, 'g_mod': 2.6e10, 'area': 2.0e-3, 'iy': 4.0e-7, 'iz': 9.0e-7,
             'j_torsion': 6.0e-7, 'rho': 2700.0}
    pts = np.outer(np.linspace(0, 4.0, 11), [1, 0, 0])
    ref = Cantilever(*beam_matrices(pts, [0, 1, 0], props), pts)
    assert np.allclose(app.frequencies_hz, ref.omega[:8] / (2 * np.pi), rtol=1e-9)
    assert app.mass == pytest.approx(21.6, rel=1e-12)
    # Without -o: YAML on stdout, the report on stderr.
    proc = discus('import', 'matrices', *BOOM, '--units', 'mm-kg-s', '--modes', 2,
                  '--name', 'beam', '--parent', 'hub')
    assert proc.returncode == 0 and 'Component checks' in proc.stderr
    assert parse_yaml(proc.stdout)[0]['name'] == 'beam'


def test_check_of_a_model_file_text_and_json():
    model = os.path.join(EXAMPLE, 'station_fe.yaml')
    proc = discus('check', model)
    assert proc.returncode == 0, proc.stderr
    assert 'boom_a' in proc.stdout and 'boom_b' in proc.stdout
    proc = discus('check', os.path.join(ROOT, 'config', 'example_station.yaml'), '--json')
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    by_name = {i['module']: i for i in report['interfaces']}
    assert by_name['Lab']['eigenvalues'] == pytest.approx([1e8, 1e8, 2e8, 2e8, 2e8, 5e8])
    assert by_name['Arm']['symmetric'] and by_name['Arm']['positive_definite']
    wing = report['appendages'][0]
    assert wing['total_fraction'][2] == pytest.approx(0.6131, abs=2e-4)
    # The fe: source of the shipped model gives what the pasted entry holds.
    station = load_model(model)
    a, b = station.appendages
    assert np.allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-12)


def test_check_of_an_fe_component_and_its_exit_status(tmp_path):
    proc = discus('check', 'matrices', *BOOM, '--units', 'mm-kg-s', '--modes', 4, '--json')
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report['passed'] and report['mass_kg'] == pytest.approx(21.6)
    import pyyeti          # the fe extra: installed by the test command, never skipped
    ext = os.path.join(os.path.dirname(pyyeti.__file__), 'tests', 'nas2cam_extseout')
    op4 = os.path.join(ext, 'outboard.op4')
    proc = discus('check', 'op4', op4, '--boundary-grids', os.path.join(ext, 'outboard.asm'),
                  '--units', 'mm-kg-s')
    assert proc.returncode == 0, proc.stderr
    assert 'mass: 1.59038 kg' in proc.stdout
    assert 'statical determinacy of the reference DOF' in proc.stdout
    assert '6 free-free eigenvalues near 0' in proc.stdout
    plain = tmp_path / 'no_cd.csv'
    plain.write_text('id,x,y,z\n3,600,0,300\n11,600,300,300\n19,600,300,0\n27,600,0,0\n')
    proc = discus('check', 'op4', op4, '--boundary-grids', plain, '--units', 'mm-kg-s')
    assert proc.returncode == 1 and 'CHECK: residual stiffness of the rigid tie' in proc.stdout
    out = tmp_path / 'ob.yaml'
    proc = discus('import', 'op4', op4, '--boundary-grids', plain, '--units', 'mm-kg-s',
                  '--name', 'outboard', '--parent', 'hub', '-o', out)
    assert proc.returncode == 2 and not out.exists()
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(f'discus: error: {op4}: component check failed: residual stiffness')


@pytest.mark.parametrize('args, message', [
    (['--boundary', '99'], 'boom_grids.csv: boundary grid 99 not found'),
    (['--units', 'cubit'], "unknown unit system 'cubit'"),
    (['--name', '2beam'], "--name: '2beam' is not a valid name"),
    (['--mount', '0,0,0,0,0,90'], '--mount[2]: 90 is beyond 2 pi'),
], ids=['boundary', 'units', 'name', 'degrees'])
def test_refusals_are_one_line_exit_2(args, message):
    base = dict(zip(BOOM[::2], BOOM[1::2]))
    base.update({'--name': 'beam', '--parent': 'hub', '--units': 'SI'})
    base.update(dict(zip(args[::2], args[1::2])))
    flat = [v for kv in base.items() for v in kv]
    proc = discus('import', 'matrices', *flat)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('discus: error: ') and message in lines[0]
