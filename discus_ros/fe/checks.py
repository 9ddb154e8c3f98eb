r"""
Model checks of a component and of a station, in the spirit of pyYeti's cbcheck.

Component (:func:`component_checks`, from a
:class:`~discus_ros.fe.reduction.CantileverModel`):

* rigid-body mass matrix about the mount :math:`M_6`, mass, centre of mass,
  inertia (SI; the mass also in the FE unit, to catch a unit slip);
* modal mass matrix diagonal: :math:`\max_{i \ne j} |m_{ij}| /
  \sqrt{m_{ii} m_{jj}}` below :data:`TOLERANCE`;
* boundary-modal stiffness coupling :math:`\Phi^T K R` (or
  :math:`\Phi_q^T K_{qb} T`) and the residual stiffness of the rigid tie
  :math:`R^T K R` (or :math:`T^T K_{bb} T`), relative to the stiffness the
  same motions meet DOF by DOF (:func:`~discus_ros.fe.rigid.residual_ratio`),
  below :data:`TOLERANCE`;
* each cantilever mode's effective mass :math:`L_{nj}^2 / \mu_n` in the six
  directions as a fraction of :math:`M_{6,jj}`, and the cumulative fractions
  (what NASTRAN prints as MEFFMASS);
* residual mass :math:`M_6 - L^T \mathrm{diag}(1/\mu) L` positive
  semi-definite (scaled by :math:`\sqrt{M_{6,ii} M_{6,jj}}`, smallest
  eigenvalue :math:`\ge -10^{-9}`).

Station (:func:`model_checks`): the same mass checks per appendage, and per
interface its symmetry (of the matrix as written in the file), its six
stiffness eigenvalues, definiteness and mechanisms (zero eigenvalues).

Both return a plain dict (``--json``); :func:`format_component` and
:func:`format_model` give the text report.
"""

import numpy as np

from ..core.frames import rigid_mass_matrix

#: Relative tolerance of the 'should be zero' checks.
TOLERANCE = 1e-6
#: Smallest scaled eigenvalue of the residual mass accepted.
RESIDUAL_TOLERANCE = -1e-9
DIRECTIONS = ('T1', 'T2', 'T3', 'R1', 'R2', 'R3')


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
    """Return the checks of a :class:`~discus_ros.fe.reduction.CantileverModel` as a dict."""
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
    if model.modal_stiffness_matrix is not None:
        out['modal_stiffness_offdiagonal_ratio'] = _offdiag_ratio(model.modal_stiffness_matrix)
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
    out['failures'] = failures
    out['passed'] = not failures
    return out


def _fmt_row(values, fmt='{:8.4f}'):
    return ' '.join(fmt.format(v) for v in values)


def format_component(report):
    """Return the text report of :func:`component_checks`."""
    ok = 'ok' if report['passed'] else 'CHECK'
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
    for fail in report['failures']:
        lines.append(f'  CHECK: {fail}')
    return '\n'.join(lines)


# --------------------------------------------------------------------------- station

def _raw_interface(station, name):
    for mod in station.raw.get('modules') or []:
        if isinstance(mod, dict) and mod.get('name') == name:
            return (mod.get('interface') or {}).get('stiffness')
    return None


def model_checks(station):
    """Return the checks of every appendage and interface of a station as a dict."""
    appendages = []
    for app in station.appendages:
        m6 = rigid_mass_matrix(app.mass, app.center_of_mass, app.inertia)
        s = mass_summary(m6, app.participation, app.modal_masses)
        mass, com, inertia = _mass_properties(m6)
        appendages.append({
            'name': app.name, 'modes': int(app.mode_count),
            'frequency_range_hz': [float(app.frequencies_hz.min()),
                                   float(app.frequencies_hz.max())],
            'mass_kg': mass, 'center_of_mass_m': com, 'inertia_kg_m2': inertia,
            'total_fraction': [float(v) for v in s['total']],
            'residual_mass_min_eigenvalue': s['residual_min_eigenvalue'],
            'passed': s['residual_psd']})
    interfaces = []
    for mod in station.modules[1:]:
        k = mod.interface.stiffness
        raw = _raw_interface(station, mod.name)
        raw = np.diag(np.asarray(raw, dtype=float)) if raw is not None and \
            np.ndim(raw) == 1 else np.asarray(raw if raw is not None else k, dtype=float)
        scale = max(float(np.max(np.abs(raw))), 1e-300)
        asym = float(np.max(np.abs(raw - raw.T))) / scale
        eig = np.linalg.eigvalsh(k)
        zero = int(np.sum(eig <= 1e-9 * max(eig[-1], 0.0)))
        interfaces.append({
            'module': mod.name, 'parent': mod.parent, 'asymmetry_ratio': asym,
            'symmetric': bool(asym <= 1e-6), 'eigenvalues': [float(v) for v in eig],
            'positive_definite': zero == 0, 'mechanisms': zero,
            'passed': bool(asym <= 1e-6 and eig[0] >= -1e-9 * max(eig[-1], 0.0))})
    return {'model': station.name, 'source': station.source, 'appendages': appendages,
            'interfaces': interfaces,
            'passed': all(a['passed'] for a in appendages) and
            all(i['passed'] for i in interfaces)}


def format_model(report):
    """Return the text report of :func:`model_checks`."""
    lines = [f'{report["model"]} ({report["source"]}): '
             f'{"ok" if report["passed"] else "CHECK"}', '',
             'Appendages (effective mass of the kept modes in % of the rigid mass about the '
             'mount)',
             f'  {"Name":<16} {"Modes":>5} {"Mass (kg)":>11} ' +
             ''.join(f'{d:>7}' for d in DIRECTIONS) + '  residual']
    for a in report['appendages']:
        lines.append(f'  {a["name"]:<16} {a["modes"]:>5} {a["mass_kg"]:>11.5g} ' +
                     ''.join(f'{100 * v:7.2f}' for v in a['total_fraction']) +
                     f'  {a["residual_mass_min_eigenvalue"]:.3g}' +
                     ('' if a['passed'] else '  CHECK: residual mass not PSD'))
    if not report['appendages']:
        lines.append('  (none)')
    lines += ['', 'Interfaces (stiffness eigenvalues, N/m and N m/rad)',
              f'  {"Module":<16} {"Parent":<16} {"Symmetric":<9}  eigenvalues']
    for i in report['interfaces']:
        note = '' if i['passed'] else '  CHECK'
        if i['mechanisms']:
            note += f'  {i["mechanisms"]} mechanism{"s" if i["mechanisms"] > 1 else ""}'
        lines.append(f'  {i["module"]:<16} {i["parent"]:<16} '
                     f'{"yes" if i["symmetric"] else "NO":<9}  ' +
                     ' '.join(f'{v:.4g}' for v in i['eigenvalues']) + note)
    if not report['interfaces']:
        lines.append('  (none)')
    return '\n'.join(lines)
