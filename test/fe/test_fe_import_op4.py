"""
discus import of a NASTRAN Craig-Bampton model against pyYeti's shipped data and reports.

The model is the outboard superelement of pyYeti's nas2cam_extseout test
data (EXTSEOUT run: outboard.op4 with MXX/KXX, outboard.asm with the boundary
grids 3, 11, 19, 27 and the rotated CORD2R 10 of grid 11; 22 fixed-base
modes; mm-kg-s). The numbers are checked against its published cbcheck
report (pyyeti/tests/cla_test_data/outboard_cbcheck.out: fixed-base
frequencies and percent effective mass by direction about the centre of the
boundary grids), NASTRAN's own weight check in outboard.out (mass 1.590384 kg,
centre of mass x = 184.6398 mm) and pyYeti's cbcheck run here.
"""

import io
import os

from discus_ros.core.errors import ModelError
from discus_ros.core.fe import component_checks, load_component
import numpy as np
import pytest

pyyeti = pytest.importorskip('pyyeti')
TESTS = os.path.join(os.path.dirname(pyyeti.__file__), 'tests')
EXTSEOUT = os.path.join(TESTS, 'nas2cam_extseout')
REPORT = os.path.join(TESTS, 'cla_test_data', 'outboard_cbcheck.out')
OP4 = os.path.join(EXTSEOUT, 'outboard.op4')
ASM = os.path.join(EXTSEOUT, 'outboard.asm')
# Grid 11 is output in CORD2R 10: x along basic y, y along basic z, z along basic x.
GRIDS = [(3, 600.0, 0.0, 300.0), (11, 600.0, 300.0, 300.0), (19, 600.0, 300.0, 0.0),
         (27, 600.0, 0.0, 0.0)]
CD10_RPY = (np.pi / 2, 0.0, np.pi / 2)


def published_table(path):
    """Return (frequencies, percent effective mass (22, 6), totals) of a cbcheck report."""
    text = open(path).read()
    table = text[text.index('FIXED-BASE MODES'):]
    rows = [line.split() for line in table.splitlines()]
    modes = np.array([[float(v) for v in r[1:]] for r in rows
                      if len(r) == 8 and r[0].isdigit()])
    total = [r for r in rows if r[:3] == ['Total', 'Effective', 'Mass:']][0]
    return modes[:, 0], modes[:, 1:], np.array([float(v) for v in total[3:]])


def outboard(**extra):
    """Return the CantileverModel of the outboard model (boundary grids from the .asm)."""
    spec = {'format': 'op4', 'file': OP4, 'boundary_grids': ASM, 'units': 'mm-kg-s'}
    spec.update(extra)
    return load_component(spec)


def test_outboard_against_the_published_cbcheck_report():
    model = outboard()
    report = component_checks(model)
    freq, percent, total = published_table(REPORT)
    assert len(model.frequencies_hz) == 22 and len(freq) == 22
    assert np.allclose(model.frequencies_hz, freq, atol=5e-4)
    ours = 100 * np.array([m['effective_mass_fraction'] for m in report['modes']])
    assert np.max(np.abs(ours - percent)) <= 0.005 + 1e-9        # printed with 2 decimals
    assert np.max(np.abs(100 * np.array(report['total_fraction']) - total)) <= 0.005 + 1e-9
    assert report['passed'], report['failures']
    assert report['tie_residual_ratio'] < 1e-12 and report['coupling_ratio'] < 1e-12
    # Mass properties: NASTRAN's weight check (mm-kg-s) in outboard.out, converted to SI.
    assert report['mass_kg'] == pytest.approx(1.590384, abs=5e-7)
    assert report['mass_fe_units'] == pytest.approx(1.590384, abs=5e-7)
    assert model.reference_point_fe.tolist() == [600.0, 150.0, 150.0]
    assert model.center_of_mass[0] == pytest.approx((184.6398 - 600.0) * 1e-3, abs=1e-7)


def test_outboard_against_pyyeti_cbcheck_here():
    from pyyeti import cb
    from pyyeti.nastran import bulk, op4
    mats = op4.read(OP4)
    uset = bulk.asm2uset(ASM)[0]
    b = np.arange(24)
    ref = [600.0, 150.0, 150.0]
    out = cb.cbcheck(io.StringIO(), mats['mxx'], mats['kxx'], b, b[:6], uset=uset, uref=ref)
    model = outboard()
    report = component_checks(model)
    ours = np.array([m['effective_mass_fraction'] for m in report['modes']])
    assert np.allclose(100 * ours, out.effmass_percent.to_numpy(), rtol=1e-9, atol=1e-9)
    assert np.allclose(model.frequencies_hz, out.cb_frq, rtol=1e-12)


def test_output_frames_are_honoured_and_their_neglect_is_caught(tmp_path):
    rpy = tmp_path / 'with_cd.csv'
    rpy.write_text('id,x,y,z,roll,pitch,yaw\n' + ''.join(
        f'{g},{x},{y},{z},' + (','.join(repr(a) for a in CD10_RPY) if g == 11 else '0,0,0') +
        '\n' for g, x, y, z in GRIDS))
    good = outboard()
    from_csv = outboard(boundary_grids=str(rpy))
    assert np.allclose(from_csv.rigid_mass, good.rigid_mass, rtol=1e-12, atol=1e-15)
    assert np.allclose(from_csv.participation, good.participation, rtol=1e-12, atol=1e-15)
    plain = tmp_path / 'no_cd.csv'
    plain.write_text('id,x,y,z\n' + ''.join(f'{g},{x},{y},{z}\n' for g, x, y, z in GRIDS))
    wrong = outboard(boundary_grids=str(plain))
    # The boundary grid's output frame (CD) neglected: the rigid-body vectors point the
    # wrong way and the mass recovered from them is far off (2.31 times here), not rounding.
    assert abs(wrong.mass / good.mass - 1.0) > 0.5
    report = component_checks(wrong)
    assert not report['passed']
    assert any('residual stiffness of the rigid tie' in f for f in report['failures'])
    assert report['tie_residual_ratio'] > 0.1
    # The stiffness itself shows grid 11's frame: x, y, z along grid 3's y, z, x (CORD2R 10).
    assert any(f.startswith('the output frame of boundary grid 11 in the grid file is not the '
                            'one the stiffness shows') for f in report['failures'])
    assert report['craig_bampton']['coordinates'][1]['frame_difference'] == \
        pytest.approx(1.0, abs=1e-9)


def test_units_change_rotation_rows_not_translation_rows():
    si_named = outboard()
    # The same file read as if it were SI: translation rows and modal masses unchanged,
    # rotation rows 1000 times larger (mm lever arms), inertia 1e6 times larger.
    raw = outboard(units='SI')
    assert np.allclose(raw.participation[:, :3], si_named.participation[:, :3], rtol=1e-12)
    assert np.allclose(raw.participation[:, 3:], 1e3 * si_named.participation[:, 3:],
                       rtol=1e-9, atol=1e-12)
    assert np.allclose(raw.modal_masses, 1.0) and np.allclose(si_named.modal_masses, 1.0)
    assert np.allclose(raw.inertia, 1e6 * si_named.inertia, rtol=1e-9)
    assert np.allclose(raw.frequencies_hz, si_named.frequencies_hz, rtol=1e-12)


def test_truncation_and_errors_of_the_op4_path(tmp_path):
    assert len(outboard(mode_count=5).frequencies_hz) == 5
    assert outboard(max_frequency_hz=50.0).frequencies_hz.max() <= 50.0
    few = tmp_path / 'three.csv'
    few.write_text('id,x,y,z\n' + ''.join(f'{g},{x},{y},{z}\n' for g, x, y, z in GRIDS[:3]))
    # 3 boundary grids: the 4th grid's DOF are read as modal DOF, which the checks catch.
    failures = component_checks(outboard(boundary_grids=str(few)))['failures']
    assert any(f.startswith('modal mass matrix not diagonal') for f in failures)
    assert any(f.startswith('boundary-modal stiffness coupling') for f in failures)
    with pytest.raises(ModelError, match=r'no matrix KAA \(matrices: KXX, MXX'):
        outboard(mass_name='MXX', stiffness_name='KAA')
