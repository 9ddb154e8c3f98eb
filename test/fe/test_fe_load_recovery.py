"""
Load recovery (LTM) of a Craig-Bampton part: named internal loads, and a run against pyYeti's CLA.

Data: pyYeti's coupled-loads test data of the outboard superelement
(pyyeti/tests/cla_test_data): outboard.op4 with MXX, KXX and MEF1 (the CBAR element forces
of 51 bars, 408 rows: 8 items per bar), outboard.pch with MEF1's TEF1 table (element id,
item code per row), outboard.asm (the boundary), mm-kg-s (forces mN, moments mN mm).

References, none of them discus_ros code:

* the coefficients written out from the OP4 file: with unit modal masses and a diagonal
  K_qq the cantilever modes are the modal DOF themselves, so the internal load of mode n is
  MEF1's modal column n, in SI (a modal coordinate x 1e-3: forces x 1e-3 / 1e-3, moments
  x 1e-6 / 1e-3);
* a step-load run of a hub carrying the outboard solved by pyYeti (the coupled system
  assembled from the OP4 matrices, ``pyyeti.ode.SolveUnc``) with the element forces
  recovered by pyYeti's CLA data recovery (``cla.DR_Def``, ``DR_Results``) through
  ``[0, MEF1_q] Phi``, the data-recovery matrix of pyYeti's own test of the outboard
  (``test_cla.py``: ``mef1[pv] @ ulvs``); discus's internal loads of the same run must be
  the same.
"""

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
PCH = cla_file('outboard.pch')
SPEC = {'format': 'op4', 'file': OP4, 'boundary_grids': ASM, 'units': 'mm-kg-s',
        'ltm': 'MEF1', 'ltm_rows': PCH, 'ltm_element': 'CBAR'}
ITEMS = ['BM1A', 'BM2A', 'BM1B', 'BM2B', 'TS1', 'TS2', 'AF', 'TRQ']
MOMENTS = {1, 2, 3, 4, 8}


def pyyeti_data():
    """Return (mxx, kxx, mef1, tef1 (element, item) rows, boundary uset) as pyYeti reads them."""
    from pyyeti import nastran
    from pyyeti.nastran import bulk, op4
    mats = op4.read(OP4)
    ub = bulk.asm2uset(ASM)[0].iloc[:24]
    return mats['mxx'], mats['kxx'], mats['mef1'], nastran.rddtipch(PCH, 'tef1'), ub


def si_scale(tef1):
    """Return the SI value of one FE unit of each row (mN -> N, mN mm -> N m)."""
    return np.where(np.isin(tef1[:, 1], list(MOMENTS)), 1e-6, 1e-3)


def test_internal_loads_are_the_ltm_columns():
    mxx, kxx, mef1, tef1, _ = pyyeti_data()
    model = load_component(SPEC)
    report = component_checks(model)
    assert report['passed'], report['failures']
    assert report['load_recovery']['rows'] == 408
    assert report['load_recovery']['rigid_error'] < 1e-6
    names = [n for n, _, _ in model.internal_loads]
    assert names == [f'CBAR{e}_{ITEMS[i - 1]}' for e, i in tef1]
    assert [q for _, q, _ in model.internal_loads] == \
        ['moment' if i in MOMENTS else 'force' for _, i in tef1]
    order = np.argsort(np.diag(kxx[24:, 24:]), kind='stable')
    want = mef1[:, 24:][:, order] * si_scale(tef1)[:, None] / 1e-3
    got = np.array([c for _, _, c in model.internal_loads])
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_a_load_matrix_of_other_dof_or_rows_is_refused(tmp_path):
    from pyyeti.nastran import op4
    mats = op4.read(OP4)
    # The boundary columns of two grids swapped: a rigid motion now loads the bars.
    mef1 = mats['mef1'].copy()
    mef1[:, [*range(6), *range(6, 12)]] = mef1[:, [*range(6, 12), *range(6)]]
    path = tmp_path / 'swapped.op4'
    op4.write(str(path), {'mxx': mats['mxx'], 'kxx': mats['kxx'], 'mef1': mef1})
    report = component_checks(load_component(dict(SPEC, file=str(path))))
    assert not report['passed']
    assert any(f.startswith('MEF1 loads the component under a rigid motion of its boundary')
               for f in report['failures'])
    rows = tmp_path / 'rows.csv'
    rows.write_text('name,quantity\nbar1_axial,force\nbar1_torque,moment\n')
    with pytest.raises(ModelError, match=r'MEF1 is 408 x 46; its 2 load rows and the '
                                         r'Craig-Bampton model need 2 x 46'):
        load_component(dict(SPEC, ltm_rows=str(rows), ltm_element=None))
    rows.write_text('name,quantity\nbar1_axial,pressure\n')
    with pytest.raises(ModelError, match=r"rows.csv: load rows: row 2: quantity 'pressure' is "
                                         r'not one of force, moment, stress'):
        load_component(dict(SPEC, ltm_rows=str(rows), ltm_element=None))
    with pytest.raises(ModelError, match=r'a NASTRAN punch file needs the element type'):
        load_component(dict(SPEC, ltm_element=None))
    with pytest.raises(ModelError, match=r'ltm_rows: missing \(a load recovery matrix needs'):
        load_component({k: v for k, v in SPEC.items() if k != 'ltm_rows'})


def station_file(tmp_path, hub_mass=5.0, hub_inertia=0.02):
    """Write a hub carrying the outboard (fe: source with its LTM); return the path."""
    return hub_outboard(tmp_path, f'reference_point: {REF}, ltm: MEF1, ltm_rows: {PCH}, '
                                  'ltm_element: CBAR', hub_mass, hub_inertia)


def pyyeti_step_run(force_fe, hub_mass, hub_inertia, dt, steps):
    """Return (times, recovered element forces (408, L)) by pyYeti, FE units (mN, mN mm)."""
    mef1 = pyyeti_data()[2]
    return cla_step_run(mef1[:, 24:], force_fe, hub_mass, hub_inertia, dt, steps, 'mN, mN-mm')


def test_internal_loads_of_a_run_match_pyyeti_cla(tmp_path):
    hub_mass, hub_inertia = 5.0, 0.02
    station = load_model(station_file(tmp_path, hub_mass, hub_inertia))
    assert len(station.appendages[0].internal_loads) == 408
    wrench = np.array([0.3, -0.5, 2.0, 0.05, 0.02, -0.04])          # N, N m
    dt, steps = 2e-3, 400
    # Every mode kept and no residual correction: the mode-displacement loads of the same
    # 22 modes pyYeti recovers (a static correction would add nothing: none is truncated).
    model = ResponseModel(station, damping_ratio=0.0, residual_correction=False)
    assert model.internal_load_names[:2] == ['outboard.CBAR1_BM1A', 'outboard.CBAR1_BM2A']
    sim = ResponseSimulator(model)
    run = sim.run(dt, steps, wrenches={'hub': wrench})
    force_fe = wrench * np.array([1e3, 1e3, 1e3, 1e6, 1e6, 1e6])   # mN, mN mm
    times, hist = pyyeti_step_run(force_fe, hub_mass, hub_inertia, dt, steps)
    assert np.allclose(times[1:], run.times, rtol=0, atol=1e-12)
    _, _, _, tef1, _ = pyyeti_data()
    want = (hist[:, 1:] * si_scale(tef1)[:, None]).T                 # N, N m
    got = run.internal_loads
    assert got.shape == want.shape == (steps, 408)
    scale = np.abs(want).max(axis=0)
    assert scale.max() > 1e-3                       # the load does load the bars
    # Two exact solutions of the same modes, different rounding: seen 9e-11 of the largest
    # load over all rows (bound 2e-9) and 2.6e-10 of each row's own largest (bound 1e-8, the
    # rows above 1e-6 of the largest).
    assert np.allclose(got, want, rtol=0, atol=2e-9 * scale.max())
    big = scale > 1e-6 * scale.max()
    assert np.all(np.abs(got - want)[:, big] <= 1e-8 * scale[big])
    # The peaks are over every step, with their times; the simulator's own outputs agree.
    assert np.allclose(run.internal_load_peaks, np.abs(want).max(axis=0), rtol=1e-9,
                       atol=1e-12)
    first = np.abs(want).argmax(axis=0)
    assert np.allclose(run.internal_load_peak_times[big], run.times[first[big]])
    assert np.allclose(sim.internal_load_array(), got[-1], rtol=0, atol=1e-12 * scale.max())
    assert list(sim.internal_loads()) == model.internal_load_names


def test_the_static_correction_is_the_static_load_of_the_truncated_modes(tmp_path):
    # A wrench held on the free station: once the elastic modes are at rest on it, the
    # internal loads are those of the static deflection under the wrench with its inertia
    # relief. The reference solves the assembled equations directly: f_e = f - M R R^T f (R
    # an M-orthonormal basis of K's null space, from scipy), K x = f_e with the hub held (f_e
    # is in equilibrium, so any particular solution strains the same). With 4 of the 22
    # elastic modes and the residual correction the loads must be that; without it, not.
    import scipy.linalg as sla
    from discus_ros.core.response import internal_load_map
    station = load_model(station_file(tmp_path))
    w = np.array([0.3, -0.5, 2.0, 0.05, 0.02, -0.04])
    full = ResponseModel(station, damping_ratio=0.0)
    mass, stiff = full.system.mass.toarray(), full.system.stiffness.toarray()
    force = full.frames.wrench_maps[full.frame_names.index('hub')].T @ w
    null = sla.null_space(stiff, rcond=1e-10)
    assert null.shape[1] == 6
    rigid = null @ sla.inv(sla.sqrtm(null.T @ mass @ null)).real
    relieved = force - mass @ rigid @ (rigid.T @ force)
    x = np.zeros(len(force))
    x[6:] = np.linalg.solve(stiff[6:, 6:], relieved[6:])
    exact = internal_load_map(station, full.system) @ x

    def quasi_static(rm):
        """Return the internal loads, every elastic mode at y = phi^T f / omega^2."""
        u = rm.input_vector(rm.wrenches({'hub': w}))
        n0 = rm.rigid_body_modes
        y = np.zeros(rm.n_modal)
        y[n0:] = u[n0:rm.n_modal] / rm.omega_squared[n0:]
        out = rm.recovery.apply(y, np.zeros(rm.n_modal), u[rm.n_modal:])
        return out[rm.internal_start:rm.internal_start + rm.n_internal_rows]

    scale = np.abs(exact).max()
    assert scale > 1e-3
    # The direct solve's relative error is about 1e-16 cond(K) = 1e-11 (cond 8e4); seen 4e-15
    # with every mode and with 4, bound 1e-9; without the correction 0.89.
    assert np.abs(quasi_static(full) - exact).max() <= 1e-9 * scale
    trunc = ResponseModel(station, damping_ratio=0.0, max_modes=4)
    assert np.abs(quasi_static(trunc) - exact).max() <= 1e-9 * scale
    plain = ResponseModel(station, damping_ratio=0.0, max_modes=4, residual_correction=False)
    assert np.abs(quasi_static(plain) - exact).max() > 1e-2 * scale


def test_a_plant_with_internal_load_outputs_has_the_static_gain_of_the_direct_solve(tmp_path):
    # The flex-only plant from a hub wrench to two bar forces: at zero frequency its gain
    # -C A^-1 B + D (4 of 22 modes, the residual correction in D) is the static
    # inertia-relief solution of the assembled equations, solved directly as above.
    import scipy.linalg as sla
    from discus_ros.core.plant import plant
    from discus_ros.core.response import internal_load_map
    station = load_model(station_file(tmp_path))
    names = ['outboard.CBAR66_AF', 'outboard.CBAR72_BM1A']
    p = plant(station, inputs=['hub'], outputs=[f'internal:{n}' for n in names],
              max_modes=4, rigid_body=False)
    assert p.output_names == tuple(f'internal:{n}.value' for n in names)
    assert p.output_units == ('N', 'N m')                  # by each load's quantity
    gain = p.D - p.C @ np.linalg.solve(p.A, p.B)                     # (2, 6)
    full = ResponseModel(station)
    mass, stiff = full.system.mass.toarray(), full.system.stiffness.toarray()
    null = sla.null_space(stiff, rcond=1e-10)
    rigid = null @ sla.inv(sla.sqrtm(null.T @ mass @ null)).real
    rows = [full.internal_load_names.index(n) for n in names]
    emap = internal_load_map(station, full.system).toarray()[rows]
    jmap = full.frames.wrench_maps[full.frame_names.index('hub')]
    want = np.zeros((2, 6))
    for c in range(6):
        force = jmap[c]
        relieved = force - mass @ rigid @ (rigid.T @ force)
        x = np.zeros(len(force))
        x[6:] = np.linalg.solve(stiff[6:, 6:], relieved[6:])
        want[:, c] = emap @ x
    assert np.abs(want).max() > 1e-3
    # Seen 2e-16 of the largest gain (cond(K) 8e4 bounds the solve at about 1e-11).
    assert np.allclose(gain, want, rtol=0, atol=1e-9 * np.abs(want).max())
    with pytest.raises(Exception, match=r'output internal:outboard.nothing: unknown '
                                        r'internal load \(internal loads: outboard.CBAR1_BM1A'):
        plant(station, inputs=['hub'], outputs=['internal:outboard.nothing'])


@pytest.mark.parametrize('kind, factor', [('mass', 1.7), ('frequency', 1.3)])
def test_a_scaled_appendage_has_the_loads_of_the_scaled_fe_model(tmp_path, kind, factor):
    # The calibration and campaign parameters mass:outboard (mass and stiffness x s, the
    # frequencies kept) and frequency:outboard (the modal stiffness x s^2, the shapes kept)
    # against the same change made to the FE matrices and imported again: M, K and MEF1 x s
    # (element forces of a stiffness x s), or K_qq and MEF1's modal columns x s^2.
    from pyyeti.nastran import op4
    from discus_ros.core.model import apply_parameters, model_from_dict, resolve_parameters
    station = load_model(station_file(tmp_path))
    pars = resolve_parameters(station, [(f'{kind}:outboard', None, None)])
    scaled = model_from_dict(apply_parameters(station.raw, station, pars, [factor]),
                             station.source)
    mats = op4.read(OP4)
    mxx, kxx, mef1 = mats['mxx'].copy(), mats['kxx'].copy(), mats['mef1'].copy()
    if kind == 'mass':
        mxx, kxx, mef1 = mxx * factor, kxx * factor, mef1 * factor
    else:
        kxx[24:, 24:] *= factor ** 2
        mef1[:, 24:] *= factor ** 2
    path = tmp_path / 'scaled.op4'
    op4.write(str(path), {'mxx': mxx, 'kxx': kxx, 'mef1': mef1})
    other = tmp_path / 'other'
    other.mkdir()
    text = station_file(other).read_text().replace(OP4, str(path))
    (other / 'hub_outboard.yaml').write_text(text)
    reference = load_model(other / 'hub_outboard.yaml').appendages[0]
    got = scaled.appendages[0]
    assert np.allclose(got.frequencies_hz, reference.frequencies_hz, rtol=1e-12)
    want = np.array([ld.coefficients for ld in reference.internal_loads])
    have = np.array([ld.coefficients for ld in got.internal_loads])
    # The modal coordinates of both are normalised alike (the same modal masses); each mode's
    # sign is fixed by its largest participation, the same in both.
    assert np.allclose(have, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_simulate_and_a_campaign_report_the_internal_loads_of_pyyeti(tmp_path, capsys):
    # The same step run through the command line (CSV columns, JSON peaks) and a campaign
    # run (peak columns), against pyYeti's recovered element forces.
    import csv
    import json
    from discus_ros.campaign.runner import run_batch
    from discus_ros.campaign.spec import load_campaign
    from discus_ros.cli import main as cli_main
    path = station_file(tmp_path)
    wrench = np.array([0.3, -0.5, 2.0, 0.05, 0.02, -0.04])
    dt, steps = 2e-3, 100
    times, hist = pyyeti_step_run(wrench * np.array([1e3] * 3 + [1e6] * 3), 5.0, 0.02, dt, steps)
    _, _, _, tef1, _ = pyyeti_data()
    want = (hist[:, 1:] * si_scale(tef1)[:, None]).T                 # (steps, 408): N, N m
    names = [f'outboard.CBAR{e}_{ITEMS[i - 1]}' for e, i in tef1]
    scale = np.abs(want).max()
    csv_path = tmp_path / 'run.csv'
    assert cli_main(['simulate', str(path), '--wrench', 'hub=' + ','.join(map(str, wrench)),
                     '--duration', str(dt * steps), '--dt', str(dt), '--damping', '0',
                     '--no-residual', '--csv', str(csv_path), '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    with open(csv_path) as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == steps
    for k in (0, 406):                                   # CBAR1_BM1A, CBAR117_AF
        column = np.array([float(r[names[k]]) for r in rows])
        # The CSV keeps 10 significant digits.
        assert np.allclose(column, want[:, k], rtol=1e-9, atol=1e-9 * scale), names[k]
    peaks = doc['internal_load_peaks']
    assert list(peaks) == names
    top = np.abs(want).max(axis=0)
    assert np.allclose([peaks[n]['value'] for n in names], top, rtol=1e-8, atol=1e-9 * scale)
    assert np.allclose(list(doc['internal_loads'].values()), want[-1], rtol=0,
                       atol=2e-9 * scale)
    spec = tmp_path / 'campaign.yaml'
    spec.write_text(
        f'format_version: 1\nname: outboard step\nmodel: {path}\nseed: 1\nsamples: 1\n'
        f'duration: {dt * steps}\ndt: {dt}\ndamping: 0.0\ncases:\n  - name: step\n'
        f'    events:\n      - {{time: 0.0, wrench: {{frame: hub, value: {wrench.tolist()}}}}}\n'
        'record:\n  interface_loads: false\n'
        '  internal_loads: [outboard.CBAR66_AF, outboard.CBAR72_BM1A]\n')
    campaign = load_campaign(str(spec))
    assert campaign.columns[-4:] == [
        'peak_outboard.CBAR66_AF', 'peak_outboard.CBAR72_BM1A',
        'peak_time_outboard.CBAR66_AF', 'peak_time_outboard.CBAR72_BM1A']
    row = run_batch(campaign, [0])[0]
    for k, name in enumerate(('outboard.CBAR66_AF', 'outboard.CBAR72_BM1A')):
        i = names.index(name)
        # The campaign keeps the residual correction: none of the 22 modes is truncated, so
        # it adds the rounding of a zero residual only.
        assert row[-4 + k] == pytest.approx(top[i], rel=1e-8), name
        assert row[-2 + k] == pytest.approx(dt * (1 + np.abs(want[:, i]).argmax()), abs=1e-12)
    # The table and its report: the internal loads in their own table, not as interfaces.
    from discus_ros.campaign.execution import run_campaign
    from discus_ros.campaign.report import write_report
    out = tmp_path / 'out'
    assert run_campaign(campaign, str(out), serial=True, progress=False).complete
    write_report(str(out))
    report = (out / 'report.md').read_text()
    assert 'Peak internal loads' in report and '| outboard.CBAR66_AF | 1 |' in report
    assert 'Peak interface loads' not in report
    bad = spec.read_text().replace('outboard.CBAR72_BM1A', 'outboard.CBAR72_XX')
    spec.write_text(bad)
    with pytest.raises(ModelError, match=r"campaign.yaml: field 'record.internal_loads\[1\]': "
                                         r"unknown internal load 'outboard.CBAR72_XX'"):
        load_campaign(str(spec))


def test_import_writes_the_internal_loads_and_the_cache_keeps_them(tmp_path, monkeypatch):
    # discus import op4 --ltm writes them into the appendage entry; a model file with that
    # entry and one with the fe: source (read, then read again from the FE cache) have the
    # same internal loads; changing the rows file changes the key (the loads are renamed).
    import yaml
    from discus_ros.cli import main as cli_main
    monkeypatch.setenv('DISCUS_CACHE_DIR', str(tmp_path / 'cache'))
    monkeypatch.delenv('DISCUS_FE_CACHE', raising=False)
    out = tmp_path / 'outboard.yaml'
    assert cli_main(['import', 'op4', OP4, '--boundary-grids', ASM, '--units', 'mm-kg-s',
                     '--reference-point', ','.join(map(str, REF)), '--ltm', 'MEF1',
                     '--ltm-rows', PCH, '--ltm-element', 'CBAR', '--name', 'outboard',
                     '--parent', 'hub', '-o', str(out)]) == 0
    (entry,) = yaml.safe_load(out.read_text())        # one appendage entry, a YAML list
    explicit = tmp_path / 'explicit.yaml'
    explicit.write_text(yaml.safe_dump({
        'name': 'explicit', 'modules': [{'name': 'hub', 'mass': 5.0,
                                         'center_of_mass': [0, 0, 0],
                                         'inertia': [0.02, 0.02, 0.02, 0, 0, 0]}],
        'appendages': [entry]}))
    a = load_model(explicit).appendages[0].internal_loads
    path = station_file(tmp_path)
    b = load_model(path).appendages[0].internal_loads
    assert list((tmp_path / 'cache').rglob('*.json'))          # stored
    c = load_model(path).appendages[0].internal_loads          # from the cache
    for x, y in ((a, b), (b, c)):
        assert [(ld.name, ld.quantity) for ld in x] == [(ld.name, ld.quantity) for ld in y]
        assert np.allclose([ld.coefficients for ld in x], [ld.coefficients for ld in y],
                           rtol=1e-12, atol=0)
    rows = tmp_path / 'rows.csv'
    _, _, _, tef1, _ = pyyeti_data()
    rows.write_text('name,quantity\n' + ''.join(
        f'bar{e}_{i},{"moment" if i in MOMENTS else "force"}\n' for e, i in tef1))
    text = path.read_text().replace(f'ltm_rows: {PCH}, ltm_element: CBAR', f'ltm_rows: {rows}')
    path.write_text(text)
    d = load_model(path).appendages[0].internal_loads
    assert d[0].name == 'bar1_1' and np.array_equal(d[0].coefficients, c[0].coefficients)


def test_a_bag_of_the_run_has_the_internal_loads_of_the_csv(tmp_path, capsys):
    # discus simulate --bag: one internal_loads message per sample, in the layout of the
    # node's topic, with the values the CSV file of the same run has (checked against pyYeti
    # above).
    import csv
    from discus_ros.cli import main as cli_main
    from discus_ros.recording import read_bag
    path = station_file(tmp_path)
    run = ['simulate', str(path), '--wrench', 'hub=0.3,-0.5,2.0,0.05,0.02,-0.04',
           '--duration', '0.05', '--dt', '0.005', '--no-residual']
    assert cli_main(run + ['--csv', str(tmp_path / 'run.csv'), '--bag',
                           str(tmp_path / 'bag')]) == 0
    capsys.readouterr()
    with open(tmp_path / 'run.csv') as handle:
        rows = list(csv.DictReader(handle))
    messages = read_bag(str(tmp_path / 'bag'), {'/internal_loads'})['/internal_loads']
    assert len(messages) == len(rows) == 10
    for (log_ns, msg), row in zip(messages, rows):
        dim = msg.layout.dim[0]
        names = dim.label[len('internal_load:'):].split(',')
        assert dim.label.startswith('internal_load:') and msg.layout.data_offset == 2
        assert len(names) == dim.size == 408 == len(msg.data) - 2
        assert log_ns == int(msg.data[0]) * 10 ** 9 + int(msg.data[1])
        assert abs(log_ns * 1e-9 - float(row['time'])) < 1e-12
        got = np.asarray(msg.data[2:])
        want = np.array([float(row[n]) for n in names])
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_bode_of_an_internal_load_is_labelled_with_its_unit(tmp_path, capsys):
    # The command line's frequency response of a bar force and a bar moment per hub force:
    # written, with their SI units (N/N, N m/N) in the figure, the text and the CSV.
    from discus_ros.cli import main as cli_main
    path = station_file(tmp_path)
    assert cli_main(['bode', str(path), '--input', 'hub:fz', '--output',
                     'internal:outboard.CBAR66_AF', '--output', 'internal:outboard.CBAR72_BM1A',
                     '--fmin', '0.5', '--fmax', '50', '-o', str(tmp_path / 'b.svg'),
                     '--csv', str(tmp_path / 'b.csv')]) == 0
    svg = (tmp_path / 'b.svg').read_text()
    assert '[N/N]' in svg and '[N m/N]' in svg
    assert 'wrote' in capsys.readouterr().out
