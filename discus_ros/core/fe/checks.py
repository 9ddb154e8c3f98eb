r"""
Model checks of a component, in the spirit of pyYeti's cbcheck.

Component (:func:`component_checks`, from a
:class:`~discus_ros.core.fe.reduction.CantileverModel`):

* rigid-body mass matrix about the mount :math:`M_6`, mass, centre of mass,
  inertia about the mount and about the centre of mass, principal moments and
  axes, radii of gyration (SI; the mass also in the FE unit, to catch a unit
  slip; :mod:`discus_ros.core.fe.massprops`);
* modal mass matrix diagonal: :math:`\max_{i \ne j} |m_{ij}| /
  \sqrt{m_{ii} m_{jj}}` below :data:`TOLERANCE`;
* boundary-modal stiffness coupling :math:`\Phi^T K R` (or
  :math:`\Phi_q^T K_{qb} T`) and the residual stiffness of the rigid tie
  :math:`R^T K R` (or :math:`T^T K_{bb} T`), relative to the stiffness the
  same motions meet DOF by DOF (:func:`~discus_ros.core.fe.rigid.residual_ratio`),
  below :data:`TOLERANCE`;
* each cantilever mode's effective mass :math:`L_{nj}^2 / \mu_n` in the six
  directions as a fraction of :math:`M_{6,jj}`, and the cumulative fractions
  (what NASTRAN prints as MEFFMASS);
* residual mass :math:`M_6 - L^T \mathrm{diag}(1/\mu) L` positive
  semi-definite (scaled by :math:`\sqrt{M_{6,ii} M_{6,jj}}`, smallest
  eigenvalue :math:`\ge -10^{-9}`);
* the checks of pyYeti's cbcheck on the Craig-Bampton form
  (:mod:`discus_ros.core.fe.cbcheck`: matrix contents, statical determinacy of
  the reference DOF, boundary coordinates from the stiffness, rigid-body
  movement, three rigid-body mass matrices, grounding, free-free modes);
* plausibility warnings (:mod:`discus_ros.core.fe.plausibility`): a centre of
  mass, radius of gyration or frequency that does not fit the mass.

The station's checks (``discus check MODEL``) are in
:mod:`~discus_ros.core.fe.station_checks`.

It returns a plain dict (``--json``; non-finite numbers as null); :func:`format_component`
gives the text report.
"""

import numpy as np

from .cbcheck import craig_bampton_checks
from .massprops import cg_properties
from .plausibility import part_warnings

#: Relative tolerance of the 'should be zero' checks.
TOLERANCE = 1e-6
#: Smallest scaled eigenvalue of the residual mass accepted.
RESIDUAL_TOLERANCE = -1e-9
DIRECTIONS = ('T1', 'T2', 'T3', 'R1', 'R2', 'R3')


def json_safe(value):
    """Return ``value`` with every non-finite float replaced by None (strict JSON)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _offdiag_ratio(mat):
    mat = np.asarray(mat, dtype=float)
    if mat.shape[0] < 2:
        return 0.0
    d = np.sqrt(np.maximum(np.abs(np.diag(mat)), 1e-300))
    scaled = np.abs(mat) / np.outer(d, d)
    np.fill_diagonal(scaled, 0.0)
    return float(scaled.max())


def mass_summary(m6, participation, modal_masses):
    """
    Return the effective-mass and residual-mass checks of a cantilever description.

    Returns
    -------
    dict
        ``fractions`` (modes x 6), ``cumulative`` (modes x 6), ``total`` (6),
        ``residual_min_eigenvalue`` (scaled) and ``residual_psd``.

    """
    part = np.asarray(participation, dtype=float)
    mu = np.asarray(modal_masses, dtype=float)
    eff = part ** 2 / mu[:, None]
    frac = eff / np.maximum(np.diag(m6), 1e-300)
    residual = m6 - part.T @ (part / mu[:, None])
    d = np.sqrt(np.maximum(np.diag(m6), 1e-300))
    low = float(np.linalg.eigvalsh(0.5 * (residual + residual.T) / np.outer(d, d))[0])
    return {'fractions': frac, 'cumulative': np.cumsum(frac, axis=0),
            'total': frac.sum(axis=0), 'residual_min_eigenvalue': low,
            'residual_psd': bool(low >= RESIDUAL_TOLERANCE)}


def _mass_properties(m6):
    mass = float(m6[0, 0])
    cx = m6[3:, :3] / mass
    com = [float(cx[2, 1]), float(cx[0, 2]), float(cx[1, 0])]
    i = m6[3:, 3:]
    return mass, com, [float(i[0, 0]), float(i[1, 1]), float(i[2, 2]), float(i[0, 1]),
                       float(i[0, 2]), float(i[1, 2])]


def component_checks(model):
    """Return the checks of a :class:`~discus_ros.core.fe.reduction.CantileverModel` as a dict."""
    m6 = model.rigid_mass
    mass, com, inertia = _mass_properties(m6)
    summary = mass_summary(m6, model.participation, model.modal_masses)
    modal_ratio = _offdiag_ratio(model.modal_mass_matrix)
    out = {
        'kind': model.kind,
        'sources': dict(model.sources),
        'units': model.units.describe(),
        'dof': int(model.dof),
        'boundary_grids': list(model.boundary),
        'reference_point_fe': [float(v) for v in model.reference_point_fe],
        'method': model.method,
        'mass_kg': mass,
        'mass_fe_units': mass / model.units.mass_kg,
        'center_of_mass_m': com,
        'inertia_kg_m2': inertia,
        'rigid_mass_matrix': m6.tolist(),
        'modal_mass_offdiagonal_ratio': modal_ratio,
        'coupling_ratio': float(model.coupling_ratio),
        'tie_residual_ratio': float(model.tie_ratio),
        'tie_residual_max': float(np.max(np.abs(model.tie_residual))),
        'residual_mass_min_eigenvalue': summary['residual_min_eigenvalue'],
        'modes': [{'mode': i + 1, 'frequency_hz': float(f), 'label': lab,
                   'modal_mass': float(mu),
                   'effective_mass_fraction': [float(v) for v in summary['fractions'][i]],
                   'cumulative_fraction': [float(v) for v in summary['cumulative'][i]]}
                  for i, (f, lab, mu) in enumerate(zip(model.frequencies_hz, model.labels,
                                                       model.modal_masses))],
        'total_fraction': [float(v) for v in summary['total']],
    }
    out['mass_properties'] = cg_properties(m6)
    if model.modal_stiffness_matrix is not None:
        out['modal_stiffness_offdiagonal_ratio'] = _offdiag_ratio(model.modal_stiffness_matrix)
    if model.cb_mass is not None:
        out['craig_bampton'] = craig_bampton_checks(
            model.cb_mass, model.cb_stiffness, model.cb_grids, model.boundary_positions,
            model.boundary_rotations, model.reference_point_fe * model.units.length_m,
            float(model.frequencies_hz[0]))
        out['craig_bampton']['kept_modes_only'] = model.kind == 'matrices'
        out['craig_bampton']['tied_to_mount'] = model.cb_grids == ('mount',)
    out['extent_m'] = float(model.extent)
    out['warnings'] = part_warnings('component', mass, com,
                                    np.array(out['mass_properties']['inertia_cg_kg_m2']),
                                    model.extent, float(model.frequencies_hz[0]))
    failures = []
    if modal_ratio > TOLERANCE:
        failures.append(f'modal mass matrix not diagonal (off-diagonal ratio {modal_ratio:.3g})')
    if out.get('modal_stiffness_offdiagonal_ratio', 0.0) > TOLERANCE:
        failures.append('modal stiffness matrix not diagonal (off-diagonal ratio '
                        f'{out["modal_stiffness_offdiagonal_ratio"]:.3g})')
    if model.coupling_ratio > TOLERANCE:
        failures.append(f'boundary-modal stiffness coupling {model.coupling_ratio:.3g} is not '
                        'zero (a rigid motion of the boundary strains the component)')
    if model.tie_ratio > TOLERANCE:
        failures.append(f'residual stiffness of the rigid tie {model.tie_ratio:.3g} is not zero '
                        '(wrong grid coordinates or output frames, or a grounded component)')
    if not summary['residual_psd']:
        failures.append('residual mass not positive semi-definite (eigenvalue '
                        f'{summary["residual_min_eigenvalue"]:.3g}): effective mass exceeds '
                        'the rigid mass')
    if model.recovery_check is not None:
        rec = model.recovery_check
        out['recovery'] = dict(rec, nodes=[n for n, *_ in model.nodes])
        if not rec['passed']:
            failures.append(f'{rec["name"]} does not move its recovered grids rigidly with the '
                            f'boundary (rigid-body error {rec["rigid_error"]:.3g} of the largest '
                            'term): wrong grids, grid order, output frames or units')
    if model.load_check is not None:
        rec = model.load_check
        out['load_recovery'] = dict(rec)
        if not rec['passed']:
            failures.append(f'{rec["name"]} loads the component under a rigid motion of its '
                            f'boundary (rigid-body error {rec["rigid_error"]:.3g} of the largest '
                            'term): a load matrix of other DOF, another order or other units')
    failures += out.get('craig_bampton', {}).get('failures', [])
    out['failures'] = failures
    out['passed'] = not failures
    return json_safe(out)


def _fmt_row(values, fmt='{:8.4f}'):
    return ' '.join(fmt.format(v) for v in values)


def status(report):
    """Return the one-word verdict of a report: ``ok``, ``ok, N warnings`` or ``CHECK``."""
    if not report['passed']:
        return 'CHECK'
    n = len(report.get('warnings', []))
    return f'ok, {n} warning{"s" if n > 1 else ""}' if n else 'ok'


def format_component(report):
    """Return the text report of :func:`component_checks`."""
    ok = status(report)
    lines = [f'Component checks ({report["kind"]}, {report["dof"]} DOF, {report["method"]}): '
             f'{ok}',
             f'  units assumed: {report["units"]}',
             f'  boundary grids: {", ".join(str(g) for g in report["boundary_grids"])}; mount '
             f'point (FE frame, FE units): {_fmt_row(report["reference_point_fe"], "{:g}")}',
             f'  mass: {report["mass_kg"]:.6g} kg (= {report["mass_fe_units"]:.6g} in the FE '
             'mass unit)',
             '  centre of mass about the mount [m]: '
             f'{_fmt_row(report["center_of_mass_m"], "{:.6g}")}',
             '  inertia about the mount [kg m^2] (ixx iyy izz ixy ixz iyz): '
             f'{_fmt_row(report["inertia_kg_m2"], "{:.6g}")}',
             '  rigid-body mass matrix about the mount (SI):']
    for row in report['rigid_mass_matrix']:
        lines.append('    ' + _fmt_row(row, '{:13.6g}'))
    lines += _inertia_lines(report['mass_properties'])
    if report.get('recovery'):
        rec = report['recovery']
        lines.append(f'  recovery matrix {rec["name"]}: {len(rec["grids"])} grids, nodes '
                     f'{", ".join(rec["nodes"]) or "none"}; rigid-body error '
                     f'{rec["rigid_error"]:.3g} (should be 0)')
        if rec.get('atm'):
            lines.append(f'  acceleration recovery matrix {rec["atm"]}: equal to {rec["name"]} '
                         "(the nodes' accelerations from its shapes)")
    if report.get('load_recovery'):
        rec = report['load_recovery']
        lines.append(f'  load recovery matrix {rec["name"]}: {rec["rows"]} internal loads; '
                     f'rigid-body error {rec["rigid_error"]:.3g} (should be 0)')
    lines += [
        f'  modal mass off-diagonal ratio      {report["modal_mass_offdiagonal_ratio"]:10.3g}  '
        '(should be 0)',
        f'  boundary-modal stiffness coupling  {report["coupling_ratio"]:10.3g}  (should be 0)',
        f'  rigid tie residual stiffness       {report["tie_residual_ratio"]:10.3g}  (should be 0;'
        f' largest term {report["tie_residual_max"]:.3g} SI)',
        f'  residual mass smallest eigenvalue  {report["residual_mass_min_eigenvalue"]:10.3g}  '
        '(scaled; should be >= 0)',
        '',
        '  Cantilever modes, effective mass in % of the rigid mass about the mount',
        f'  {"Mode":>4} {"Freq (Hz)":>11}  {"Label":<12}' +
        ''.join(f'{d:>7}' for d in DIRECTIONS) + '   cumulative ' +
        ' '.join(f'{d:>5}' for d in DIRECTIONS)]
    for m in report['modes']:
        lines.append(f'  {m["mode"]:>4} {m["frequency_hz"]:>11.4f}  {m["label"]:<12}' +
                     ''.join(f'{100 * v:7.2f}' for v in m['effective_mass_fraction']) +
                     '              ' +
                     ' '.join(f'{100 * v:5.1f}' for v in m['cumulative_fraction']))
    lines.append(f'  {"Total":<30}' + ''.join(f'{100 * v:7.2f}' for v in report['total_fraction']))
    if report.get('craig_bampton'):
        lines += [''] + format_craig_bampton(report['craig_bampton'])
    lines += _issues(report)
    return '\n'.join(lines)


def _issues(report):
    return ([f'  CHECK: {fail}' for fail in report['failures']] +
            [f'  WARNING: {warn}' for warn in report.get('warnings', [])])


def _num(value, fmt='{:.6g}'):
    return 'n/a' if value is None else fmt.format(value)


def _vec(values, fmt='{:12.6g}'):
    return ' '.join('n/a'.rjust(len(fmt.format(0.0))) if v is None else fmt.format(v)
                    for v in values)


def _inertia_lines(props, indent='  '):
    lines = [f'{indent}inertia about the centre of mass [kg m^2]:']
    lines += [f'{indent}  ' + _vec(row, '{:13.6g}') for row in props['inertia_cg_kg_m2']]
    lines += [f'{indent}principal moments [kg m^2]: ' +
              _vec(props['principal_moments_kg_m2'], '{:.6g}'),
              f'{indent}principal axes (columns):']
    lines += [f'{indent}  ' + _vec(row, '{:9.5f}') for row in props['principal_axes']]
    lines += [f'{indent}radii of gyration [m] about x, y, z through the centre of mass: ' +
              _vec(props['radii_of_gyration_m'], '{:.6g}'),
              f'{indent}radii of gyration [m] about the principal axes: ' +
              _vec(props['principal_radii_of_gyration_m'], '{:.6g}')]
    return lines


def format_craig_bampton(cb):
    """Return the text lines of :func:`~discus_ros.core.fe.cbcheck.craig_bampton_checks`."""
    ref = cb['reference_grid']
    ref = f'grid {ref}' if isinstance(ref, int) else ref
    v = cb['values']
    det = cb['determinacy']
    kept = ' of the kept modes' if cb.get('kept_modes_only') else ''
    if cb.get('tied_to_mount'):
        kept += ', boundary tied to the mount (too many boundary DOF for constraint modes)'
    lines = [f'Craig-Bampton checks (those of pyYeti\'s cbcheck; SI; {cb["boundary_dof"]} '
             f'boundary DOF, {cb["modal_dof"]} modal DOF{kept}; reference DOF: {ref})',
             '  mass matrix: symmetric (to 1e-06, checked when read); ' +
             ('positive definite' if cb['mass_positive_definite'] else 'NOT positive definite') +
             f' (smallest eigenvalue of D^-1/2 M D^-1/2: {cb["mass_min_scaled_eigenvalue"]:.4g})',
             '  stiffness matrix: symmetric (to 1e-06, checked when read); ' +
             ('free-free modes not computed (too large)' if cb['free_free_hz'] is None else
              f'{cb["free_free_rigid_count"]} free-free eigenvalues near 0 (6 expected: the '
              'rigid-body modes)'),
             f'  max |diag(MQQ) - 1|        {v["diag_mqq_minus_1_max"]:12.6g}  (should be 0)',
             f'  max |off-diagonal of MQQ|  {v["mqq_offdiagonal_max"]:12.6g}  (should be 0)',
             f'  max |KBB|                  {v["kbb_max"]:12.6g}  (0 only if the boundary is one '
             'statically determinate support)',
             f'  max |KBQ|                  {v["kbq_max"]:12.6g}  (should be 0)',
             f'  max |off-diagonal of KQQ|  {v["kqq_offdiagonal_max"]:12.6g}  (should be 0)',
             f'  min diag(KQQ)              {_num(v["kqq_diagonal_min"], "{:12.6g}")}  (> 0: '
             'omega^2 of the lowest fixed-base mode, rad^2/s^2)',
             f'  statical determinacy of the reference DOF ({det["note"]}): ' +
             ('n/a' if det['ratio'] is None else f'{det["ratio"]:.3g} of K_rr') +
             f' (should be 0): {"pass" if det["passed"] else "FAIL"}', '',
             f'  Boundary-grid coordinates from the stiffness [m] (relative to {ref}, '
             'its output axes)',
             f'  {"Grid":>8} {"x":>12} {"y":>12} {"z":>12} {"pattern err":>12} '
             f'{"file - stiff":>12} {"frame diff":>12}']
    for c in cb['coordinates']:
        lines.append(f'  {c["grid"]:>8} ' + _vec(c['stiffness_m']) +
                     f' {_num(c["pattern_error_m"], "{:12.3g}")} '
                     f'{_num(c["difference_m"], "{:12.3g}")} '
                     f'{_num(c["frame_difference"], "{:12.3g}")}')
    kinds = [k for k in ('stiffness', 'geometry', 'eigensolution') if k in cb['movement']]
    for part in ('translation', 'rotation'):
        lines += ['', f'  Rigid-body {part} movement (root-sum-square per grid; should be 1)',
                  f'  {"Grid":>8}' + ''.join(f'{k + "-based":>24}' for k in kinds)]
        for g, c in enumerate(cb['coordinates']):
            lines.append(f'  {c["grid"]:>8}' + ''.join(
                '     ' + ' '.join(f'{x:6.3f}' for x in cb['movement'][k][part][g])
                for k in kinds))
    mp = cb['mass_properties']
    for k in kinds:
        lines += ['', f'  Rigid-body mass matrix from the {k}-based modes (about '
                      f'{mp[k]["about"]})']
        lines += ['    ' + _vec(row, '{:13.6g}') for row in mp[k]['rigid_mass_matrix']]
    for title, key in (('Centre of mass from the reference point [m]', 'center_of_mass_m'),
                       ('Radii of gyration about x, y, z through the centre of mass [m]',
                        'radii_of_gyration_m'),
                       ('Radii of gyration about the principal axes [m]',
                        'principal_radii_of_gyration_m')):
        lines += ['', f'  {title}']
        lines += [f'    {k:<14}' + _vec(mp[k][key], '{:14.6f}') for k in kinds]
    for k in kinds:
        lines += ['', f'  {k.capitalize()}-based inertia about the centre of mass [kg m^2]']
        lines += ['    ' + _vec(row, '{:14.6g}') for row in mp[k]['inertia_cg_kg_m2']]
        moments = _vec(mp[k]['principal_moments_kg_m2'], '{:.6g}')
        lines.append(f'    principal moments: {moments}')
    labels = [f'{c["grid"]:>8}{d:>3}' for c in cb['coordinates'] for d in range(1, 7)]
    labels += [f'{"modal":>8}{i + 1:>3}' for i in range(cb['modal_dof'])]
    for k in kinds:
        gr = cb['grounding'][k]
        lines += ['', f'  Grounding: K R with the {k}-based modes (N, N m per unit rigid '
                      f'motion; should be 0; largest {gr["max"]:.3g})',
                  f'  {"DOF":>11}' + ''.join(f'{d:>12}' for d in ('x', 'y', 'z', 'rx', 'ry',
                                                                  'rz'))]
        lines += [f'  {lab:>11}' + _vec(row, '{:11.3g}') for lab, row in
                  zip(labels, gr['forces'])]
        lines += ['  sum R^T K R:'] + ['    ' + _vec(row, '{:11.3g}') for row in gr['sum']]
    if cb['free_free_hz'] is not None:
        ff = cb['free_free_hz']
        lines += ['', f'  Free-free modes of the Craig-Bampton form{kept} [Hz] '
                      f'({cb["free_free_rigid_count"]} near 0 Hz; 6 prove it is free, neither '
                      'grounded nor a mechanism)']
        for start in range(0, len(ff), 5):
            lines.append('  ' + ''.join(f'{i + 1:>5} {f:11.6f}' for i, f in
                                        enumerate(ff[start:start + 5], start)))
    return lines
