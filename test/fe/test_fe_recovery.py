"""
Displacement recovery (DTM) of a Craig-Bampton part: node shapes, and a run against pyYeti's CLA.

Data: pyYeti's coupled-loads test data of the outboard superelement
(pyyeti/tests/cla_test_data: outboard.op4 with MXX, KXX and MUG1, the
displacement recovery of 26 grids; outboard.asm, the boundary; outboard.blk,
the recovered grids with grid 11 in the rotated CORD2R 10), mm-kg-s.

References, none of them discus_ros code:

* the node shapes written out from the OP4 file and pyYeti's geometry
  (``n2p.rbgeom_uset``: the output frames): with unit modal masses and a
  diagonal K_qq the cantilever modes are the modal DOF themselves, so the node
  shape of mode n is MUG1's modal column n rotated to the component axes; in
  SI (modal coordinate x 1e-3 = sqrt(1 kg) x 1 mm) translations keep their
  numbers and rotations are x 1e3;
* a step-load run of a hub carrying the outboard, solved by pyYeti: the
  coupled system assembled here from the OP4 matrices (the hub's rigid mass
  plus ``T^T M_bb T`` and ``T^T M_bq``, T pyYeti's rigid-body vectors of the
  boundary), its free-free modes, the modal step response by
  ``pyyeti.ode.SolveUnc`` and the displacements recovered by pyYeti's CLA data
  recovery (``cla.DR_Def``, ``cla.DR_Event``, ``DR_Results.time_data_recovery``)
  with the DTM relative to the boundary, ``[0, MUG1_q] Phi``; discus's node
  poses of the same run (relative to the hub, the primary) must be the same.
"""

import os

from cla_harness import cla_file, hub_outboard, pyyeti_step_run as cla_step_run, REF
from discus_ros.core.errors import ModelError
from discus_ros.core.fe import component_checks, load_component
from discus_ros.core.model import load_model
from discus_ros.core.response import ResponseModel, ResponseSimulator
import numpy as np
import pytest

pyyeti = pytest.importorskip('pyyeti')
OP4 = cla_file('outboard.op4')
ASM = cla_file('outboard.asm')
BLK = cla_file('outboard.blk')
SPEC = {'format': 'op4', 'file': OP4, 'boundary_grids': ASM, 'units': 'mm-kg-s',
        'dtm': 'MUG1', 'dtm_grids': BLK}


def pyyeti_data():
    """Return (mxx, kxx, mug1, boundary uset, recovered uset) as pyYeti reads them."""
    from pyyeti.nastran import bulk, op4
    mats = op4.read(OP4)
    ub = bulk.asm2uset(ASM)[0].iloc[:24]                # the 4 boundary grids (no SPOINTs)
    ur = bulk.bulk2uset(BLK)[0]
    return mats['mxx'], mats['kxx'], mats['mug1'], ub, ur


def output_frames(uset):
    """Return each grid's output axes in basic (3x3 columns) from pyYeti's rigid-body modes."""
    from pyyeti.nastran import n2p
    rb = n2p.rbgeom_uset(uset, [0.0, 0.0, 0.0])
    return np.array([rb[6 * i:6 * i + 3, :3].T for i in range(len(uset) // 6)])


def test_node_shapes_are_the_dtm_columns():
    mxx, kxx, mug1, _, ur = pyyeti_data()
    model = load_component(SPEC)
    report = component_checks(model)
    assert report['passed'], report['failures']
    assert report['recovery']['rigid_error'] < 1e-6
    ids = ur.index.get_level_values('id').to_numpy()[::6]
    xyz = ur.to_numpy()[::6, 1:4]
    rot = output_frames(ur)
    assert np.allclose(np.diag(mxx[24:, 24:]), 1.0) and \
        np.count_nonzero(kxx[24:, 24:] - np.diag(np.diag(kxx[24:, 24:]))) == 0
    order = np.argsort(np.diag(kxx[24:, 24:]), kind='stable')
    by_id = {g: i for i, g in enumerate(ids)}
    boundary = {3, 11, 19, 27}
    names = [n for n, *_ in model.nodes]
    assert names == [f'g{g}' for g in ids if g not in boundary]
    for name, gid, position, shapes in model.nodes:
        i = by_id[gid]
        assert np.allclose(position, 1e-3 * (xyz[i] - REF), rtol=0, atol=1e-15)
        cols = mug1[6 * i:6 * i + 6, 24:][:, order]
        assert np.allclose(shapes[:, :3], (rot[i] @ cols[:3]).T, rtol=1e-12, atol=1e-15)
        assert np.allclose(shapes[:, 3:], 1e3 * (rot[i] @ cols[3:]).T, rtol=1e-12, atol=1e-12)


def test_a_dtm_that_does_not_belong_to_the_grids_is_caught(tmp_path):
    # The rows of grids 1 and 2 swapped: the rigid-body check sees the DTM move the wrong
    # grids (a wrong grid order, as from a DTM of another set).
    from pyyeti.nastran import op4
    mats = op4.read(OP4)
    mug1 = mats['mug1'].copy()
    mug1[[*range(6), *range(6, 12)]] = mug1[[*range(6, 12), *range(6)]]
    path = tmp_path / 'swapped.op4'
    op4.write(str(path), {'mxx': mats['mxx'], 'kxx': mats['kxx'], 'mug1': mug1})
    report = component_checks(load_component(dict(SPEC, file=str(path))))
    assert not report['passed']
    assert any(f.startswith('MUG1 does not move its recovered grids rigidly with the boundary')
               for f in report['failures'])
    with pytest.raises(ModelError, match=r'MUG1 is 156 x 46; the 4 recovered grids of .*'
                                         r'outboard.asm need 24 rows'):
        load_component(dict(SPEC, dtm_grids=ASM))
    with pytest.raises(ModelError, match=r'dtm_grids: missing \(a recovery matrix needs both'):
        load_component({k: v for k, v in SPEC.items() if k != 'dtm_grids'})


def station_file(tmp_path, hub_mass=5.0, hub_inertia=0.02):
    """Write a hub carrying the outboard (fe: source with its DTM); return the path."""
    return hub_outboard(tmp_path, f'dtm: MUG1, dtm_grids: {BLK}', hub_mass, hub_inertia)


def pyyeti_step_run(force_fe, hub_mass, hub_inertia, dt, steps):
    """Return (times, recovered relative displacements (156, L)) by pyYeti, FE units."""
    mug1 = pyyeti_data()[2]
    return cla_step_run(mug1[:, 24:], force_fe, hub_mass, hub_inertia, dt, steps, 'mm, rad')


def rotation_vectors(quat):
    """Return the rotation vectors of unit quaternions [x, y, z, w] (exact)."""
    v, w = quat[..., :3], quat[..., 3:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, w)
    return np.where(s > 0, v / np.maximum(s, 1e-300) * angle, 2.0 * v)


def test_recovered_displacements_of_a_run_match_pyyeti_cla(tmp_path):
    hub_mass, hub_inertia = 5.0, 0.02
    station = load_model(station_file(tmp_path, hub_mass, hub_inertia))
    app = station.appendages[0]
    assert len(app.nodes) == 22
    # A step wrench on the hub (its frame: the mount, the FE axes), no damping: both
    # integrations are exact for a held load (discus: zero-order hold of each mode; pyYeti:
    # its exact piecewise-linear solution), so they agree to rounding.
    wrench = np.array([0.3, -0.5, 2.0, 0.05, 0.02, -0.04])          # N, N m
    dt, steps = 2e-3, 400
    model = ResponseModel(station, damping_ratio=0.0)
    sim = ResponseSimulator(model)
    run = sim.run(dt, steps, wrenches={'hub': wrench})
    force_fe = wrench * np.array([1e3, 1e3, 1e3, 1e6, 1e6, 1e6])   # mN, mN mm
    times, hist = pyyeti_step_run(force_fe, hub_mass, hub_inertia, dt, steps)
    assert np.allclose(times[1:], run.times, rtol=0, atol=1e-12)
    mxx, kxx, mug1, _, ur = pyyeti_data()
    ids = list(ur.index.get_level_values('id').to_numpy()[::6])
    rot = output_frames(ur)
    names = list(run.pose_names)
    scale_t = 0.0
    for node in app.nodes:
        i = ids.index(int(node.name[1:]))
        k = names.index(f'outboard/{node.name}')
        rel = hist[6 * i:6 * i + 6, 1:]                    # mm, rad, the grid's output axes
        want_t = 1e-3 * (rot[i] @ rel[:3]).T               # m, component (= hub) axes
        want_r = (rot[i] @ rel[3:]).T
        got_t = run.positions[:, k] - node.position
        got_r = rotation_vectors(run.quaternions[:, k])
        scale_t = max(scale_t, np.abs(want_t).max())
        # Two exact solutions: rounding (seen 2e-11 of the largest displacement; the
        # quaternion is the exact rotation of the small rotation vector, so it gives it back).
        assert np.allclose(got_t, want_t, rtol=0, atol=1e-9 * np.abs(want_t).max()), node.name
        assert np.allclose(got_r, want_r, rtol=0, atol=1e-9 * np.abs(want_r).max() + 1e-15)
    assert scale_t > 1e-5                                  # the load does bend the outboard


def test_the_entry_written_by_import_carries_the_nodes(tmp_path):
    import subprocess
    import sys
    from discus_ros.core.inputs import parse_yaml
    out = tmp_path / 'ob.yaml'
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'import', 'op4', OP4,
                           '--boundary-grids', ASM, '--units', 'mm-kg-s', '--dtm', 'MUG1',
                           '--dtm-grids', BLK, '--nodes', '41,48', '--name', 'outboard',
                           '--parent', 'hub', '-o', out],
                          capture_output=True, text=True, cwd=root, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert 'recovery matrix MUG1: 26 grids, nodes g41, g48' in proc.stdout
    (entry,) = parse_yaml(out.read_text())
    assert [n['name'] for n in entry['nodes']] == ['g41', 'g48']
    model = load_component(dict(SPEC, nodes=[41, 48]))
    for written, node in zip(entry['nodes'], model.nodes):
        assert np.allclose(written['shapes'], node[3], rtol=1e-15, atol=0)


def test_the_cache_key_follows_the_recovered_grids_file(tmp_path):
    import shutil
    from discus_ros.core.fe import cache
    blk = tmp_path / 'outboard.blk'
    shutil.copy(BLK, blk)
    from discus_ros.core.fe import check_spec
    from discus_ros.core.inputs import read_bytes
    spec = dict(SPEC, dtm_grids='outboard.blk')

    def key():
        files = check_spec(spec)['files']
        contents = {k: read_bytes(v if os.path.isabs(v) else str(tmp_path / v))
                    for k, v in files.items()}
        return cache.component_key(spec, contents, None)

    first = key()
    blk.write_text(blk.read_text().replace('600.', '601.', 1))
    assert first is not None and key() != first


def test_an_atm_is_checked_against_the_dtm_of_its_grids(tmp_path):
    # pyYeti's CLA data of the outboard recover accelerations with MUG1 itself (atm =
    # mug1, prepare_4_cla.py): accepted and reported; an ATM of other rows is refused in one
    # line naming both matrices, and an ATM without a DTM names the field.
    from pyyeti.nastran import op4
    from discus_ros.core.fe import format_component
    report = component_checks(load_component(dict(SPEC, atm='MUG1')))
    assert report['passed'] and report['recovery']['atm'] == 'MUG1'
    assert 'acceleration recovery matrix MUG1: equal to MUG1' in format_component(report)
    mats = op4.read(OP4)
    path = tmp_path / 'atm.op4'
    atm = mats['mug1'].copy()
    atm[40, 30] += 1e-3 * np.abs(atm).max()
    op4.write(str(path), {'mxx': mats['mxx'], 'kxx': mats['kxx'], 'mug1': mats['mug1'],
                          'atm1': atm})
    with pytest.raises(ModelError, match=r'atm.op4: ATM1 differs from MUG1 by 0.001 of its '
                                         r"largest term: the nodes' accelerations"):
        load_component(dict(SPEC, file=str(path), atm='ATM1'))
    with pytest.raises(ModelError, match=r'atm: recovers the accelerations of the grids of a '
                                         r'DTM: give dtm and dtm_grids'):
        load_component({k: v for k, v in dict(SPEC, atm='MUG1').items()
                        if k not in ('dtm', 'dtm_grids')})
