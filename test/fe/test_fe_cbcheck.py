"""
The cbcheck-grade component checks against pyYeti's cbcheck, number for number.

References, none of them discus_ros code:

* pyYeti's published cbcheck report of the outboard superelement
  (pyyeti/tests/cla_test_data/outboard_cbcheck.out, mm-kg-s): the
  geometry-, stiffness- and eigensolution-based 6x6 mass matrices, the
  centres of mass, radii of gyration, inertias at the centre of mass and
  principal moments, the free-free frequencies; compared at the precision
  printed;
* ``pyyeti.cb.cbcheck`` run here on the same OP4 data (its returned
  rigid-body modes and matrices, and its printed report parsed), and
  ``pyyeti.cb.cbcoordchk`` / ``pyyeti.cb.cgmass`` for the coordinates and
  mass properties;
* for a full FE model: the free-free modes of the full matrices (scipy, in the
  test), which the Craig-Bampton form with every clamped mode kept reproduces
  exactly, and pyYeti's cbcheck run on that form.

discus_ros works in SI; pyYeti in the file's mm-kg-s. The conversion is
written here: lengths 1e-3, a 6x6 mass matrix ``C M C`` with ``C = diag(1, 1,
1, 1e-3, 1e-3, 1e-3)``, a stiffness ``S K S`` with ``S`` 1 on translations and
1e-3 on rotations (force mN = 1e-3 N).
"""

import io
import os
import re

from discus_ros.core.fe import component_checks, format_component, load_component
from fe_reference import beam_matrices, generalized_eigh
import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp

pyyeti = pytest.importorskip('pyyeti')
TESTS = os.path.join(os.path.dirname(pyyeti.__file__), 'tests')
EXTSEOUT = os.path.join(TESTS, 'nas2cam_extseout')
PUBLISHED = os.path.join(TESTS, 'cla_test_data', 'outboard_cbcheck.out')
OP4 = os.path.join(EXTSEOUT, 'outboard.op4')
ASM = os.path.join(EXTSEOUT, 'outboard.asm')
REF_MM = [600.0, 150.0, 150.0]          # the centre of the boundary grids (the mount point)
KINDS = ('stiffness', 'geometry', 'eigensolution')
C6 = np.diag([1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3])      # mm-kg-s -> SI on a 6x6 mass matrix


def frequency_slack(freq):
    """
    Return the bound on |ours - pyYeti's printed| free-free frequencies (Hz).

    Half a unit of the 6 printed decimals, plus the convergence of pyYeti's
    shift-invert Lanczos (ARPACK, a random start vector: 1e-9 relative seen from
    one run to the next), bound 1e-8 relative.
    """
    return 5e-7 + 1e-8 * np.abs(freq)


# ----------------------------------------------------------------------------- pyYeti's report

def _numbers(line):
    return [float(v) for v in re.findall(r'-?\d+\.\d+(?:e[-+]\d+)?', line)]


def parse_cbcheck(text):
    """Return the numbers of a cbcheck report (text) as a dict, in its units."""
    lines = text.splitlines()
    out = {'mass': {}, 'inertia_cg': {}, 'principal_moments': {}}

    def after(pattern, count, start=0):
        i = next(k for k in range(start, len(lines)) if pattern in lines[k])
        rows = []
        for line in lines[i + 1:]:
            nums = _numbers(line)
            if nums:
                rows.append(nums)
            if len(rows) == count:
                return rows, i
        raise AssertionError(pattern)

    for kind in KINDS:
        out['mass'][kind] = np.array(after(f'6x6 mass matrix from {kind}-based', 6)[0])
        rows, i = after(f'{kind.capitalize()}-based Inertia Matrix @ CG', 3)
        out['inertia_cg'][kind] = np.array(rows)
        out['principal_moments'][kind] = np.array(
            after('Principal Axis Moments of Inertia', 1, i)[0][0])
    for key, title in (('cg', 'Distance to CG location'),
                       ('radii', 'Radius of gyration about X, Y, Z'),
                       ('principal_radii', 'Radius of gyration about principal axes')):
        rows = after(title, 3)[0]
        out[key] = dict(zip(KINDS, (np.array(r) for r in rows)))
    i = next(k for k, line in enumerate(lines) if line.startswith('FREE-FREE MODES'))
    freq = []
    for line in lines[i + 1:]:
        row = re.fullmatch(r'\s*\d+\s+(\d+\.\d+)\s*', line)
        if row:
            freq.append(float(row.group(1)))
        elif freq:
            break
    out['free_free_hz'] = np.array(freq)
    check = [line for line in lines if line.startswith('Check: ')]
    out['determinacy'] = check[0].split()[1].rstrip('.') if check else None
    out['grounding'] = {}
    for kind in KINDS:
        i = next(k for k, line in enumerate(lines) if f'K*RB using {kind}-based' in line)
        rows = []
        for line in lines[i + 3:]:
            parts = line.split()
            if len(parts) != 8:
                break
            rows.append([float(v) for v in parts[2:]])
        out['grounding'][kind] = np.array(rows)
    return out


def pyyeti_run(mass=None, stiffness=None, modes=40):
    """Run pyyeti.cb.cbcheck on the outboard data (or other matrices); return (out, text)."""
    from pyyeti import cb
    from pyyeti.nastran import bulk, op4
    mats = op4.read(OP4)
    uset = bulk.asm2uset(ASM)[0]
    b = np.arange(24)
    buf = io.StringIO()
    out = cb.cbcheck(buf, mats['mxx'] if mass is None else mass,
                     mats['kxx'] if stiffness is None else stiffness, b, b[:6], uset=uset,
                     uref=REF_MM, n_freefree_modes=modes)
    return out, buf.getvalue()


def discus_report(**extra):
    """Return discus's component report of the outboard model."""
    spec = {'format': 'op4', 'file': OP4, 'boundary_grids': ASM, 'units': 'mm-kg-s'}
    spec.update(extra)
    return component_checks(load_component(spec))


@pytest.fixture(scope='module')
def outboard():
    """Return (discus report, pyYeti's namespace, pyYeti's parsed report, published)."""
    out, text = pyyeti_run()
    return (discus_report(), out, parse_cbcheck(text),
            parse_cbcheck(open(PUBLISHED).read()))


# ----------------------------------------------------------------------------- outboard

def test_published_report_mass_properties_number_for_number(outboard):
    report, _, _, published = outboard
    cb = report['craig_bampton']
    for kind in KINDS:
        ours = cb['mass_properties'][kind]
        # Printed with 4 decimals (kg, kg mm, kg mm^2), 6 decimals (mm): within one unit of
        # the last printed digit; the eigensolution-based set adds the two eigensolvers'
        # rounding, eps lambda_max / lambda_7 = 2e-16 * 4.7e8 / 122 = 1e-9 each of the
        # largest term (seen: 3e-10), bound 5e-9.
        m6 = np.linalg.inv(C6) @ np.array(ours['rigid_mass_matrix']) @ np.linalg.inv(C6)
        slack = 1e-4 + (5e-9 * np.abs(m6).max() if kind == 'eigensolution' else 0.0)
        assert np.max(np.abs(m6 - published['mass'][kind])) <= slack, kind
        i_cg = 1e6 * np.array(ours['inertia_cg_kg_m2'])
        assert np.max(np.abs(i_cg - published['inertia_cg'][kind])) <= slack, kind
        moments = 1e6 * np.array(ours['principal_moments_kg_m2'])
        assert np.max(np.abs(moments - published['principal_moments'][kind])) <= slack, kind
        for key, ours_key in (('cg', 'center_of_mass_m'), ('radii', 'radii_of_gyration_m'),
                              ('principal_radii', 'principal_radii_of_gyration_m')):
            assert np.max(np.abs(1e3 * np.array(ours[ours_key]) - published[key][kind])) \
                <= 1e-6, (kind, key)


def test_published_free_free_frequencies(outboard):
    report, _, _, published = outboard
    cb = report['craig_bampton']
    ff = np.array(cb['free_free_hz'])
    assert ff.size == published['free_free_hz'].size == 46
    # The six rigid-body modes: rounding-level frequencies in both (below 1e-4 Hz), far below
    # the 1.65 Hz of the first fixed-base mode; the elastic ones printed with 6 decimals.
    assert np.all(ff[:6] < 1e-4) and np.all(published['free_free_hz'][:6] < 1e-4)
    assert cb['free_free_rigid_count'] == 6
    assert np.all(np.abs(ff[6:] - published['free_free_hz'][6:]) <= frequency_slack(ff[6:]))


def test_values_determinacy_and_coordinates_against_pyyeti(outboard):
    from pyyeti import cb as ycb
    report, out, parsed, _ = outboard
    cb = report['craig_bampton']
    v = cb['values']
    b, q = slice(0, 24), slice(24, 46)
    assert v['diag_mqq_minus_1_max'] == np.max(np.abs(np.diag(out.m[q, q]) - 1.0)) == 0.0
    assert v['mqq_offdiagonal_max'] == 0.0 and v['kbq_max'] == 0.0
    assert v['kqq_offdiagonal_max'] == 0.0
    assert v['kqq_diagonal_min'] == pytest.approx(np.min(np.diag(out.k[q, q])), rel=1e-12)
    s = np.tile([1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3], 4)
    kbb_si = s[:, None] * out.k[b, b] * s[None, :]
    assert v['kbb_max'] == pytest.approx(np.max(np.abs(kbb_si)), rel=1e-12)
    # Statical determinacy of grid 3's DOF: pyYeti's verdict, and the condensed stiffness is
    # rounding (its printed difference, 8e-3 on 3e7, is 3e-10 of K_rr).
    assert parsed['determinacy'] == 'PASS'
    det = cb['determinacy']
    assert det['passed'] and det['ratio'] < 1e-8
    coord = ycb.cbcoordchk(out.k, np.arange(24), np.arange(6), verbose=False)
    assert coord.refpoint_chk == 'pass'
    ours = np.array([c['stiffness_m'] for c in cb['coordinates']])
    # Both carry the rounding of the static solve, which pyYeti's own pattern error shows:
    # 9e-8 mm = 9e-11 m; bound ten times that.
    assert np.max(coord.maxerr) < 1e-7
    assert np.allclose(ours, 1e-3 * coord.coords, rtol=0, atol=1e-9)
    assert np.allclose([c['geometry_m'] for c in cb['coordinates']],
                       [[0, 0, 0], [0, 0.3, 0], [0, 0.3, -0.3], [0, 0, -0.3]], atol=1e-15)
    assert cb['coordinate_difference_max_m'] < 1e-9 and cb['coordinate_error_max_m'] < 1e-9


def test_rigid_body_sets_movement_and_mass_against_pyyeti(outboard):
    from pyyeti import cb as ycb
    report, out, _, _ = outboard
    cb = report['craig_bampton']
    b = np.arange(24)
    theirs = {'stiffness': out.rbs.T @ out.m @ out.rbs,
              'geometry': out.rbg.T @ out.m[np.ix_(b, b)] @ out.rbg,
              'eigensolution': out.rbe.T @ out.m @ out.rbe}
    for kind in KINDS:
        rb = out.rbg if kind == 'geometry' else {'stiffness': out.rbs,
                                                 'eigensolution': out.rbe}[kind][b]
        per = rb.reshape(4, 6, 6)
        trans = np.sqrt(np.sum(per[:, :3, :3] ** 2, axis=1))
        rot = np.sqrt(np.sum(per[:, 3:, 3:] ** 2, axis=1))
        # The movement is unit-free: the same numbers, 1 to rounding (eigensolution: 1e-9).
        assert np.allclose(cb['movement'][kind]['translation'], trans, atol=1e-8), kind
        assert np.allclose(cb['movement'][kind]['rotation'], rot, atol=1e-8), kind
        assert np.allclose(trans, 1.0, atol=1e-8) and np.allclose(rot, 1.0, atol=1e-8)
        ours = cb['mass_properties'][kind]
        m6 = C6 @ theirs[kind] @ C6
        scale = np.abs(m6).max()
        assert np.allclose(ours['rigid_mass_matrix'], m6, rtol=0, atol=1e-8 * scale), kind
        mcg, dxyz, gyr, pgyr, i_cg, p_i = ycb.cgmass(0.5 * (theirs[kind] + theirs[kind].T),
                                                     all6=True)
        # Rounding: the static solve's (1e-10 relative, above) for the stiffness-based set,
        # the eigensolvers' (eps lambda_max / lambda_7 = 1e-9) for the eigensolution-based.
        rel = 1e-8
        assert np.allclose(ours['center_of_mass_m'], 1e-3 * dxyz, rtol=0, atol=rel * 0.42)
        assert np.allclose(ours['radii_of_gyration_m'], 1e-3 * gyr, rtol=rel)
        assert np.allclose(ours['principal_radii_of_gyration_m'], 1e-3 * pgyr, rtol=rel)
        assert np.allclose(ours['inertia_cg_kg_m2'], 1e-6 * i_cg, rtol=0,
                           atol=rel * 1e-6 * np.abs(i_cg).max())
        assert np.allclose(ours['principal_moments_kg_m2'], 1e-6 * np.diag(p_i), rtol=rel)
    # The principal axes diagonalise the inertia at the centre of mass, right-handed.
    geo = cb['mass_properties']['geometry']
    axes = np.array(geo['principal_axes'])
    i_cg = np.array(geo['inertia_cg_kg_m2'])
    assert np.allclose(axes.T @ axes, np.eye(3), atol=1e-12)
    assert np.linalg.det(axes) == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(axes.T @ i_cg @ axes, np.diag(geo['principal_moments_kg_m2']),
                       rtol=0, atol=1e-12 * np.abs(i_cg).max())
    # The component's own mass properties (about the mount) are the geometry-based ones.
    assert np.allclose(report['mass_properties']['inertia_cg_kg_m2'], i_cg, rtol=1e-12,
                       atol=1e-18)


def test_free_free_and_grounding_against_pyyeti(outboard):
    report, out, parsed, _ = outboard
    cb = report['craig_bampton']
    ff = np.array(cb['free_free_hz'])
    # pyYeti's eigsh (shift 1, its 40 lowest modes) against the dense solution here.
    theirs = parsed['free_free_hz']
    assert theirs.size == 40
    assert np.all(np.abs(ff[6:40] - theirs[6:]) <= frequency_slack(ff[6:40]))
    # Grounding forces of a free component are rounding in both (pyYeti prints 0.000, 3
    # decimals): below 1e-9 of the boundary stiffness times the extent.
    scale = cb['values']['kbb_max'] * cb['boundary_extent_m']
    for kind in KINDS:
        assert cb['grounding'][kind]['max'] < 1e-12 * scale + 1e-7, kind
        assert np.max(np.abs(parsed['grounding'][kind])) <= 0.0105, kind


def test_a_grounded_component_is_caught_as_pyyeti_shows_it():
    from pyyeti.nastran import op4
    mats = op4.read(OP4)
    k = mats['kxx'].copy()
    dof = 6 * 2 + 2                     # grid 19, z: a spring to ground of 2e5 mN/mm
    k[dof, dof] += 2.0e5
    out, text = pyyeti_run(stiffness=k)
    parsed = parse_cbcheck(text)
    op4_path = OP4
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        op4_path = os.path.join(tmp, 'grounded.op4')
        op4.write(op4_path, {'mxx': mats['mxx'], 'kxx': k})
        report = discus_report(file=op4_path)
    cb = report['craig_bampton']
    assert not report['passed']
    # pyYeti: the reference DOF no longer restrain rigid-body motion only; five free-free
    # modes near 0 Hz. discus says the same.
    assert parsed['determinacy'] == 'FAIL' and not cb['determinacy']['passed']
    assert np.sum(parsed['free_free_hz'] < 1e-3) == 5 == cb['free_free_rigid_count']
    ff = np.array(cb['free_free_hz'])
    assert np.all(np.abs(ff[5:40] - parsed['free_free_hz'][5:]) <= frequency_slack(ff[5:40]))
    assert any('5 free-free modes near 0 Hz (6 expected): grounded' in f
               for f in report['failures'])
    assert any('not a statically determinate support' in f for f in report['failures'])
    # The grounding table: the spring's reaction to each unit rigid motion, printed by pyYeti
    # with 3 decimals in mN and mN mm; discus's in N and N m (x 1e3 for mN, 1e6 for mN mm
    # per rad on the rotation columns).
    s_col = np.array([1.0, 1.0, 1.0, 1e3, 1e3, 1e3])
    s_row = np.tile([1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3], 4)
    geo = np.array(cb['grounding']['geometry']['forces']) / s_row[:, None] * s_col[None, :]
    expect = parsed['grounding']['geometry']
    assert np.max(np.abs(geo - expect)) <= 5e-4 + 1e-9 * np.abs(expect).max()
    assert np.abs(expect).max() > 1e4                       # the spring shows
    assert np.allclose(geo, out.k[:24, :24] @ out.rbg, rtol=0, atol=1e-6 * np.abs(geo).max())


def test_text_report_states_the_checks(outboard):
    text = format_component(outboard[0])
    for phrase in ('mass matrix: symmetric', 'positive definite', 'max |diag(MQQ) - 1|',
                   'max |KBB|', 'min diag(KQQ)', 'statical determinacy of the reference DOF',
                   'Boundary-grid coordinates from the stiffness',
                   'Rigid-body translation movement', 'Rigid-body rotation movement',
                   'mass matrix from the stiffness-based modes',
                   'mass matrix from the eigensolution-based modes',
                   'Radii of gyration about the principal axes',
                   'Grounding: K R with the geometry-based modes',
                   'Free-free modes of the Craig-Bampton form', 'principal axes (columns)',
                   'inertia about the centre of mass'):
        assert phrase in text, phrase
    assert '6 free-free eigenvalues near 0' in text and ': pass' in text


# ----------------------------------------------------------------------------- full matrices

PROPS = {'e_mod': 7.0e10, 'g_mod': 2.6e10, 'area': 2.0e-3, 'iy': 4.0e-7, 'iz': 9.0e-7,
         'j_torsion': 6.0e-7, 'rho': 2700.0}


def test_full_model_craig_bampton_form_against_its_free_free_modes(tmp_path):
    # An L-shaped frame (two beams, 8 + 6 elements) held at two grids: the root (grid 1) and
    # the elbow (grid 9): two boundary grids, a statically indeterminate boundary.
    leg1 = np.outer(np.linspace(0.0, 2.0, 9), [1.0, 0.0, 0.0])
    leg2 = np.array([2.0, 0.0, 0.0]) + np.outer(np.linspace(0.0, 1.5, 7)[1:], [0.0, 1.0, 0.0])
    k1, m1 = beam_matrices(leg1, [0.0, 1.0, 0.0], PROPS)
    k2, m2 = beam_matrices(np.vstack([leg1[-1:], leg2]), [1.0, 0.0, 0.0], PROPS)
    n = 6 * (len(leg1) + len(leg2))
    k, m = np.zeros((n, n)), np.zeros((n, n))
    k[:54, :54] += k1
    m[:54, :54] += m1
    k[48:, 48:] += k2
    m[48:, 48:] += m2
    pts = np.vstack([leg1, leg2])
    (tmp_path / 'g.csv').write_text('id,x,y,z\n' + ''.join(
        f'{i + 1},{float(p[0])!r},{float(p[1])!r},{float(p[2])!r}\n' for i, p in enumerate(pts)))
    scipy.io.mmwrite(tmp_path / 'M.mtx', sp.coo_matrix(m))
    scipy.io.mmwrite(tmp_path / 'K.mtx', sp.coo_matrix(k))
    spec = {'format': 'matrices', 'mass': str(tmp_path / 'M.mtx'),
            'stiffness': str(tmp_path / 'K.mtx'), 'grids': str(tmp_path / 'g.csv'),
            'boundary': [1, 9], 'units': 'SI'}
    model = load_component(spec)                       # every clamped mode kept
    report = component_checks(model)
    cb = report['craig_bampton']
    assert report['passed'], report['failures']
    assert cb['boundary_dof'] == 12 and cb['modal_dof'] == n - 12
    # With every clamped mode kept the Craig-Bampton form is an exact change of coordinates:
    # its free-free modes are those of the full matrices (rounding: 1e-9 relative).
    lam, _ = generalized_eigh(k, m)
    full = np.sqrt(np.abs(lam)) / (2 * np.pi)
    ff = np.array(cb['free_free_hz'])
    assert cb['free_free_rigid_count'] == 6 and np.all(full[:6] < 1e-3 * full[6])
    assert np.allclose(ff[6:], full[6:], rtol=1e-8)
    # The elbow grid recovered from the stiffness: 2 m along x from the root.
    assert np.allclose(cb['coordinates'][1]['stiffness_m'], [2.0, 0.0, 0.0], atol=1e-9)
    assert cb['determinacy']['passed'] and cb['determinacy']['ratio'] < 1e-8
    # pyYeti's cbcheck on the same Craig-Bampton form: the same checks, the same numbers.
    from pyyeti import cb as ycb
    from pyyeti.nastran import n2p
    uset = None
    for gid, p in ((1, pts[0]), (9, pts[8])):
        uset = n2p.addgrid(uset, gid, 'b', 0, p, 0)
    buf = io.StringIO()
    out = ycb.cbcheck(buf, model.cb_mass, model.cb_stiffness, np.arange(12), np.arange(6),
                      uset=uset, uref=list(model.reference_point_fe), n_freefree_modes=30)
    parsed = parse_cbcheck(buf.getvalue())
    assert parsed['determinacy'] == 'PASS'
    assert np.all(np.abs(ff[6:30] - parsed['free_free_hz'][6:30]) <=
                  frequency_slack(ff[6:30]))
    for kind in KINDS:
        theirs = {'stiffness': out.rbs.T @ out.m @ out.rbs,
                  'geometry': out.rbg.T @ out.m[:12, :12] @ out.rbg,
                  'eigensolution': out.rbe.T @ out.m @ out.rbe}[kind]
        ours = np.array(cb['mass_properties'][kind]['rigid_mass_matrix'])
        assert np.allclose(ours, theirs, rtol=0, atol=1e-8 * np.abs(theirs).max()), kind
    # The rigid mass of the frame: 14 elements of 2700 kg/m^3 x 20 cm^2 over 3.5 m.
    assert report['mass_kg'] == pytest.approx(2700.0 * 2e-3 * 3.5, rel=1e-12)


def test_a_boundary_too_large_for_constraint_modes_is_checked_tied_to_the_mount(
        tmp_path, monkeypatch):
    from discus_ros.core.fe import reduction
    pts = np.outer(np.linspace(0.0, 3.0, 13), [1.0, 0.0, 0.0])
    k, m = beam_matrices(pts, [0.0, 1.0, 0.0], PROPS)
    (tmp_path / 'g.csv').write_text('id,x,y,z\n' + ''.join(
        f'{i + 1},{float(p[0])!r},0,0\n' for i, p in enumerate(pts)))
    scipy.io.mmwrite(tmp_path / 'M.mtx', sp.coo_matrix(m))
    scipy.io.mmwrite(tmp_path / 'K.mtx', sp.coo_matrix(k))
    spec = {'format': 'matrices', 'mass': str(tmp_path / 'M.mtx'),
            'stiffness': str(tmp_path / 'K.mtx'), 'grids': str(tmp_path / 'g.csv'),
            'boundary': 1, 'units': 'SI'}
    grid = component_checks(load_component(spec))['craig_bampton']
    monkeypatch.setattr(reduction, 'CB_FORM_MAX_ENTRIES', 0)
    report = component_checks(load_component(spec))
    tied = report['craig_bampton']
    assert report['passed'] and tied['tied_to_mount'] and not grid['tied_to_mount']
    assert tied['reference_grid'] == 'mount' and grid['reference_grid'] == 1
    # One boundary grid at the mount: its constraint modes are the rigid-body modes, so the
    # tied form is the same form; with every mode kept both give the beam's free-free modes.
    lam, _ = generalized_eigh(k, m)
    full = np.sqrt(np.abs(lam[6:])) / (2 * np.pi)
    for cb in (grid, tied):
        assert cb['free_free_rigid_count'] == 6
        assert np.allclose(cb['free_free_hz'][6:], full, rtol=1e-8)
    for kind in KINDS:
        a = np.array(grid['mass_properties'][kind]['rigid_mass_matrix'])
        b = np.array(tied['mass_properties'][kind]['rigid_mass_matrix'])
        assert np.allclose(a, b, rtol=0, atol=1e-9 * np.abs(a).max()), kind
    assert 'boundary tied to the mount' in format_component(report)
