r"""
Model checks of a station (``discus check MODEL``), beside a component's (:mod:`.checks`).

Station (:func:`model_checks`): the same mass checks and warnings per
appendage and module; per interface its symmetry (of the matrix as written in
the file), its six stiffness eigenvalues, definiteness and mechanisms (zero
eigenvalues); the vehicles with their capture interfaces and the mass
properties once docked; the station's mass summary about the primary's origin
and about its centre of mass with each component's share
(:func:`~discus_ros.core.fe.massprops.station_mass_properties`); and the station's
effective-mass table: its modes with the primary module held (the station as
a component on its primary's frame: :math:`K_{rr} \phi = \omega^2 M_{rr}
\phi` over every coordinate but the primary's six, participation
:math:`\phi^T M_{r0}` about the primary's origin, fractions of the rigid mass
:math:`M_{00}`; ``dominant``: the component with most of the mode's kinetic
energy).

:func:`model_checks` returns a plain dict (``--json``; non-finite numbers as null);
:func:`format_model` gives the text report.
"""

import numpy as np

from .checks import (_inertia_lines, _mass_properties, _vec, DIRECTIONS, json_safe,
                     mass_summary, status)
from .massprops import station_mass_properties
from .plausibility import geometry_extent, part_warnings
from ..frames import rigid_mass_matrix

#: Largest station (generalised coordinates) whose effective-mass table is computed (dense).
EFFECTIVE_MASS_MAX_DOF = 2000


def _raw_stiffness(station, name, key='modules'):
    for mod in station.raw.get(key) or []:
        if isinstance(mod, dict) and mod.get('name') == name:
            return (mod.get('interface') or {}).get('stiffness')
    return None


def _interface(module, raw):
    """Return the checks of one interface (symmetry as written, eigenvalues, mechanisms)."""
    k = module.interface.stiffness
    raw = np.diag(np.asarray(raw, dtype=float)) if raw is not None and \
        np.ndim(raw) == 1 else np.asarray(raw if raw is not None else k, dtype=float)
    scale = max(float(np.max(np.abs(raw))), 1e-300)
    asym = float(np.max(np.abs(raw - raw.T))) / scale
    eig = np.linalg.eigvalsh(k)
    zero = int(np.sum(eig <= 1e-9 * max(eig[-1], 0.0)))
    return {'module': module.name, 'parent': module.parent, 'asymmetry_ratio': asym,
            'symmetric': bool(asym <= 1e-6), 'eigenvalues': [float(v) for v in eig],
            'positive_definite': zero == 0, 'mechanisms': zero,
            'passed': bool(asym <= 1e-6 and eig[0] >= -1e-9 * max(eig[-1], 0.0))}


def _module_extents(station):
    """Return the farthest known point (m) of each module and vehicle from its frame origin."""
    far = {}

    def reach(name, point):
        far[name] = max(far.get(name, 0.0), float(np.linalg.norm(point)))

    for comp in station.modules + station.vehicles:
        reach(comp.name, comp.center_of_mass)
        reach(comp.name, [geometry_extent(comp.geometry), 0.0, 0.0])
        if comp.parent is not None:
            reach(comp.parent, comp.interface.position)
    for app in station.appendages:
        reach(app.parent, app.mount_position)
    for point in station.load_points + station.vehicle_load_points:
        reach(point.parent, point.position)
    return far


def _appendage_extent(app):
    points = [app.center_of_mass] + [n.position for n in app.nodes]
    return max([float(np.linalg.norm(p)) for p in points] + [geometry_extent(app.geometry)])


def _warnings(station):
    """Return the plausibility warnings of every module, vehicle and appendage."""
    from ..frames import inertia_about_com
    out = []
    extents = _module_extents(station)
    for kind, comps in (('module', station.modules), ('vehicle', station.vehicles)):
        for comp in comps:
            out += part_warnings(f"{kind} '{comp.name}'", comp.mass, comp.center_of_mass,
                                 inertia_about_com(comp.mass, comp.center_of_mass,
                                                   comp.inertia), extents.get(comp.name, 0.0))
    for app in station.appendages:
        out += part_warnings(f"appendage '{app.name}'", app.mass, app.center_of_mass,
                             inertia_about_com(app.mass, app.center_of_mass, app.inertia),
                             _appendage_extent(app), float(app.frequencies_hz.min()))
    return out


def _mass_brief(props):
    return {k: props[k] for k in ('mass_kg', 'center_of_mass_m', 'inertia_cg_kg_m2',
                                  'principal_moments_kg_m2')}


def _vehicle(station, vehicle, configuration):
    from ..response import configured_station
    from dataclasses import replace
    itf = _interface(vehicle, _raw_stiffness(station, vehicle.name, 'vehicles'))
    docked = configured_station(station, replace(configuration, docked=(vehicle.name,)))
    return {'name': vehicle.name, 'parent': vehicle.parent, 'mass_kg': float(vehicle.mass),
            'capture_interface': dict(
                itf, position_m=[float(v) for v in vehicle.interface.position],
                rpy_rad=[float(v) for v in vehicle.interface.rpy]),
            'load_points': [p.name for p in station.vehicle_load_points
                            if p.parent == vehicle.name],
            'docked_mass_properties': _mass_brief(station_mass_properties(docked)),
            'passed': itf['passed']}


def effective_mass_held_at_primary(system):
    r"""
    Return the effective-mass table of the station held at its primary module.

    The modes of :math:`(K_{rr}, M_{rr})` over every coordinate but the
    primary's six, their participation :math:`\phi^T M_{r0}` about the
    primary's origin (primary axes) and the fractions of :math:`M_{00}` (the
    station's rigid mass about that origin); see the module docstring.
    """
    import scipy.linalg as sla
    n = system.dof
    if n <= 6:
        return {'computed': True, 'modes': [], 'total_fraction': [0.0] * 6,
                'residual_mass_min_eigenvalue': 1.0}
    if n > EFFECTIVE_MASS_MAX_DOF:
        return {'computed': False, 'modes': [],
                'note': f'{n} coordinates: above {EFFECTIVE_MASS_MAX_DOF}, not computed'}
    m = system.mass.toarray()
    k = system.stiffness.toarray()
    lam, phi = sla.eigh(k[6:, 6:], m[6:, 6:])
    part = phi.T @ m[6:, :6]
    summary = mass_summary(m[:6, :6], part, np.ones(lam.size))
    kinetic, _ = system.component_energies(np.vstack([np.zeros((6, lam.size)), phi]))
    dominant = np.argmax(kinetic, axis=0)
    freq = np.sqrt(np.maximum(lam, 0.0)) / (2.0 * np.pi)
    return {'computed': True,
            'modes': [{'mode': i + 1, 'frequency_hz': float(freq[i]),
                       'dominant': system.component_names[dominant[i]],
                       'effective_mass_fraction': [float(v) for v in summary['fractions'][i]],
                       'cumulative_fraction': [float(v) for v in summary['cumulative'][i]]}
                      for i in range(lam.size)],
            'total_fraction': [float(v) for v in summary['total']],
            'residual_mass_min_eigenvalue': summary['residual_min_eigenvalue']}


def model_checks(station):
    """
    Return the checks and mass summary of a station as a dict (see the module docstring).

    The station is taken in the configuration its model file starts in
    (nothing docked, the articulation angles given).
    """
    from ..modes import System
    from ..response import configured_station, initial_configuration
    configuration = initial_configuration(station)
    start = configured_station(station, configuration)
    system = System(start)
    appendages = []
    for app in start.appendages:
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
    interfaces = [_interface(mod, _raw_stiffness(station, mod.name))
                  for mod in start.modules[1:]]
    vehicles = [_vehicle(station, v, configuration) for v in station.vehicles]
    report = {'model': station.name, 'source': station.source,
              'mass_properties': station_mass_properties(start, system),
              'appendages': appendages, 'interfaces': interfaces, 'vehicles': vehicles,
              'effective_mass': effective_mass_held_at_primary(system),
              'warnings': _warnings(station),
              'passed': all(a['passed'] for a in appendages) and
              all(i['passed'] for i in interfaces) and all(v['passed'] for v in vehicles)}
    return json_safe(report)


def _percent(values, width=7):
    return ''.join(f'{100 * v:{width}.2f}' for v in values)


def format_model(report):
    """Return the text report of :func:`model_checks`."""
    mp = report['mass_properties']
    lines = [f'{report["model"]} ({report["source"]}): {status(report)}', '',
             "Mass properties (as NASTRAN's GPWG: about the primary module's origin and about "
             'the centre of mass, primary axes; nothing docked)',
             f'  mass: {mp["mass_kg"]:.6g} kg',
             "  rigid-body mass matrix about the primary's origin (SI):"]
    lines += ['    ' + _vec(row, '{:13.6g}') for row in mp['rigid_mass_matrix']]
    lines += [f'  centre of mass [m]: {_vec(mp["center_of_mass_m"], "{:.6g}")}',
              "  inertia about the primary's origin [kg m^2]:"]
    lines += ['    ' + _vec(row, '{:13.6g}') for row in mp['inertia_origin_kg_m2']]
    lines += _inertia_lines(mp)
    lines += ['', "  Components (share of the mass and of the inertia about the station's "
                  'centre of mass)',
              f'  {"Name":<16} {"Kind":<9} {"Mass (kg)":>11} {"%":>6}   '
              f'{"centre of mass (primary frame, m)":<38}{"% Ixx":>7}{"% Iyy":>7}{"% Izz":>7}']
    for c in mp['components']:
        lines.append(f'  {c["name"]:<16} {c["kind"]:<9} {c["mass_kg"]:>11.5g} '
                     f'{100 * c["mass_fraction"]:>6.2f}   ' +
                     f'{_vec(c["center_of_mass_m"], "{:12.5g}"):<38}' +
                     _percent(c['inertia_cg_fraction']))
    lines += ['', 'Appendages (effective mass of the kept modes in % of the rigid mass about the '
                  'mount)',
              f'  {"Name":<16} {"Modes":>5} {"Mass (kg)":>11} ' +
              ''.join(f'{d:>7}' for d in DIRECTIONS) + '  residual']
    for a in report['appendages']:
        lines.append(f'  {a["name"]:<16} {a["modes"]:>5} {a["mass_kg"]:>11.5g} ' +
                     _percent(a['total_fraction']) +
                     f'  {a["residual_mass_min_eigenvalue"]:.3g}' +
                     ('' if a['passed'] else '  CHECK: residual mass not PSD'))
    if not report['appendages']:
        lines.append('  (none)')
    lines += ['', 'Interfaces (stiffness eigenvalues, N/m and N m/rad)',
              f'  {"Module":<16} {"Parent":<16} {"Symmetric":<9}  eigenvalues']
    for i in report['interfaces'] + [v['capture_interface'] for v in report['vehicles']]:
        note = '' if i['passed'] else '  CHECK'
        if i['mechanisms']:
            note += f'  {i["mechanisms"]} mechanism{"s" if i["mechanisms"] > 1 else ""}'
        lines.append(f'  {i["module"]:<16} {i["parent"]:<16} '
                     f'{"yes" if i["symmetric"] else "NO":<9}  ' +
                     ' '.join(f'{v:.4g}' for v in i['eigenvalues']) + note)
    if not report['interfaces'] and not report['vehicles']:
        lines.append('  (none)')
    lines += ['', 'Vehicles (not docked at the start) and their capture interfaces']
    for v in report['vehicles']:
        itf = v['capture_interface']
        docked = v['docked_mass_properties']
        lines += [f'  {v["name"]}: {v["mass_kg"]:.6g} kg, captured at {v["parent"]} '
                  f'(interface at {_vec(itf["position_m"], "{:.6g}")} m, rpy '
                  f'{_vec(itf["rpy_rad"], "{:.6g}")} rad in the {v["parent"]} frame; load '
                  f'points: {", ".join(v["load_points"]) or "none"})',
                  f'    docked: station mass {docked["mass_kg"]:.6g} kg, centre of mass '
                  f'{_vec(docked["center_of_mass_m"], "{:.6g}")} m, principal moments '
                  f'{_vec(docked["principal_moments_kg_m2"], "{:.6g}")} kg m^2']
    if not report['vehicles']:
        lines.append('  (none)')
    lines += _format_effective(report['effective_mass'])
    lines += [f'  WARNING: {w}' for w in report['warnings']]
    return '\n'.join(lines)


def _format_effective(eff):
    lines = ['', 'Station held at the primary module: modes and effective mass in % of the rigid '
                 "mass about the primary's origin"]
    if not eff['computed']:
        return lines + [f'  ({eff["note"]})']
    modes = eff['modes']
    shown = modes if len(modes) <= 30 else \
        [m for m in modes if max(m['effective_mass_fraction']) >= 0.01]
    lines.append(f'  {"Mode":>4} {"Freq (Hz)":>11}  {"Dominant":<16}' +
                 ''.join(f'{d:>7}' for d in DIRECTIONS) + '   cumulative ' +
                 ' '.join(f'{d:>5}' for d in DIRECTIONS))
    for m in shown:
        lines.append(f'  {m["mode"]:>4} {m["frequency_hz"]:>11.4f}  {m["dominant"]:<16}' +
                     _percent(m['effective_mass_fraction']) + '              ' +
                     ' '.join(f'{100 * v:5.1f}' for v in m['cumulative_fraction']))
    if len(shown) < len(modes):
        lines.append(f'  ({len(modes) - len(shown)} of the {len(modes)} modes below 1 % in every '
                     'direction not shown; --json has them all)')
    lines.append(f'  {"Total":<34}' + _percent(eff['total_fraction']))
    return lines
