#!/usr/bin/env python3
r"""
Rebuild the Skylab reconstruction: initial model, targets, calibration, comparison table.

Run from the repository root, in the project's virtual environment::

    python tools/build_skylab.py

It writes

* ``docs/skylab_initial.yaml`` -- the model before calibration, built from the
  paper's data (``config/skylab_paper.yaml``, read with
  :mod:`discus_ros.core.calibration.skylab_paper`) and the assumptions typed here and listed
  in docs/skylab.md;
* ``docs/skylab_targets.yaml`` -- Table 2 of the paper as calibration targets,
  with the parameters to fit and their bounds;
* ``config/skylab.yaml`` -- the calibrated model, produced by exactly::

      discus calibrate docs/skylab_initial.yaml --targets docs/skylab_targets.yaml \\
          -o config/skylab.yaml

* the comparison table and the derived numbers in docs/skylab.md (between the
  ``BEGIN GENERATED`` / ``END GENERATED`` markers), by running
  ``tools/skylab_report.py``.

``--no-calibrate`` only writes the initial model and the targets.
"""

import argparse
import math
import os
import subprocess
import sys

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

#: The paper's Skylab data (Tables 1 and 2, cantilever ranges), typed once.
PAPER_FILE = os.path.join(ROOT, 'config', 'skylab_paper.yaml')


def paper():
    """Return the paper's data (discus_ros.core.calibration.skylab_paper, read from the source tree)."""
    from discus_ros.core.calibration import load_paper
    return load_paper(PAPER_FILE)


# ----------------------------------------------------------------------------- assumptions

#: Geometry (m), primary frame: x along the main axis towards the MDA and CSM, z towards
#: the sun (the ATM side), origin at the OWS/AM/MDA centre of mass.
CSM_PORT_X = 12.0            # MDA axial docking port
CSM_COM = 3.0                # CSM centre of mass ahead of its docking interface
ATM_INTERFACE = [8.0, 0.0, 2.5]
ATM_COM = 1.2                # ATM centre of mass sunward of its interface
ATM_SA_ROOT_RADIUS = 0.0     # wing roots on the ATM axis (docs/skylab.md, A5)
ATM_SA_WIDTH = 2.5           # wing chord (in-plane), m
ATM_SA_HEIGHT = 3.0          # wing roots sunward of the ATM interface, m
OWS_RADIUS = 3.3             # OWS cylinder (6.6 m diameter)
OWS_SA_X = -6.0              # OWS array mounts, middle of the OWS
OWS_SA_PANEL_WIDTH = 9.0     # OWS array system drawn 9 m wide (drawing only)

#: Interface stiffness before calibration, [x, y, z, rx, ry, rz] in N/m and N m/rad.
ATM_STIFFNESS = [2.0e7, 2.0e7, 2.0e7, 4.0e6, 6.3e6, 1.04e6]
#: Seeds of the ATM interface's translation-rotation couplings, as fractions of
#: sqrt(K_ii K_jj): the pattern of an elastic centre below the interface point (towards the
#: OWS), K_x,ry = -K_y,rx; their sizes are calibrated (docs/skylab.md, A11).
ATM_COUPLINGS = {('x', 'ry'): -0.3, ('y', 'rx'): 0.3}
CSM_STIFFNESS = [3.0e7, 3.0e7, 3.0e7, 4.3e7, 1.3e7, 1.4e7]
# A CSM-class visiting vehicle (a rescue CSM) for the scenario examples (docs/scenarios.md): it
# is not attached at the start and captures at the MDA's radial port, below the MDA (-z), its
# x axis pointing out of the port. Not part of the paper's configuration.
MDA_RADIAL_PORT = [10.0, 0.0, -1.5]
MDA_RADIAL_RPY = [0.0, math.pi / 2, 0.0]

#: Canister cantilever (gimbal suspension) modes: label, DOF, frequency (Hz). The lowest and
#: highest are the paper's range; the others are calibrated or assumed.
CANISTER_MODES = [('Rotation', 3, 1.192), ('Rotation', 4, 1.36), ('Twisting', 5, 4.07),
                  ('Z-Translation', 2, 4.39), ('X-Translation', 0, 6.0),
                  ('Y-Translation', 1, 7.730)]

#: Frequency that the OWS array modes beyond Table 2's 65 are kept above (Hz).
OWS_SA_EXTRA_HZ = 5.5


#: Drawing geometry (docs/pictures.md, "Skylab drawing geometry"), component frames, m. Used
#: only for pictures; it does not enter the mass, stiffness or modes.
def _cyl(radius, length, axis, position):
    """Return a cylinder geometry entry."""
    return {'type': 'cylinder', 'radius': radius, 'length': length, 'axis': axis,
            'position': position}


def _panel(length, width):
    """Return a rectangular panel along the appendage x axis, centred on it."""
    h = width / 2.0
    return {'type': 'panel', 'outline': [[0.0, -h, 0.0], [length, -h, 0.0], [length, h, 0.0],
                                         [0.0, h, 0.0]]}


GEOMETRY = {
    'OWS': [_cyl(3.3, 14.7, 'x', [-6.0, 0.0, 0.0]),       # OWS
            _cyl(3.3, 1.2, 'x', [1.95, 0.0, 0.0]),        # IU, FAS
            _cyl(1.52, 4.2, 'x', [4.65, 0.0, 0.0]),       # AM
            _cyl(1.52, 5.25, 'x', [9.375, 0.0, 0.0])],    # MDA
    'ATM': [_cyl(1.7, 2.4, 'z', [0.0, 0.0, 1.6])],        # rack
    'CSM': [_cyl(1.3, 3.2, 'x', [1.6, 0.0, 0.0]),         # CM
            _cyl(1.95, 7.5, 'x', [6.95, 0.0, 0.0]),       # SM
            _cyl(1.0, 1.0, 'x', [11.2, 0.0, 0.0])],       # bell
    'Canister': _cyl(1.05, 3.6, 'z', [0.0, 0.0, 0.3]),
}


def rigid(key):
    """Return mass and converted diagonal inertia (kg m^2) of Table 1 row ``key``."""
    row = paper().table1[key]
    return row.mass, list(row.inertia_si)


def beam_mass_distribution(key, width=None):
    """
    Return (length, mass_per_length, [iyy, izz] per length) reproducing Table 1.

    The beam runs along the appendage x axis from the interface; Table 1 gives its
    inertia in station axes (see docs/skylab.md for the frames).
    """
    row = paper().table1[key]
    m = row.mass
    ixx, iyy, izz = row.inertia_si
    if key == 'ATM_SA':
        # Wing in the station X-Y plane at 45 deg: Izz = int(x^2 + y^2), Ixx = Iyy =
        # int(x^2 + y^2) / 2 + int(z^2).
        z2 = (ixx + iyy - izz) / 2.0
        y2 = m * width ** 2 / 12.0
        x2 = izz - y2
    else:
        # OWS array along station +-Y (span), chord along X: Ixx = int(y^2 + z^2),
        # Iyy = int(x^2 + z^2), Izz = int(x^2 + y^2).
        z2 = (ixx + iyy - izz) / 2.0
        x2 = ixx - z2          # span (beam x)
        y2 = iyy - z2          # chord (beam y)
    length = math.sqrt(3.0 * x2 / m)
    return length, m / length, [y2 / length, z2 / length]


def atm_sa_beam():
    """Return the beam of one ATM solar array wing (before calibration)."""
    length, mu, moments = beam_mass_distribution('ATM_SA', ATM_SA_WIDTH)
    # Section stiffnesses set so that the uniform beam's modes fall near the wing's
    # Table 2 groups; the calibration then sets each retained mode's frequency.
    return {
        'length': length, 'mass_per_length': mu, 'mass_moments_per_length': moments,
        'EI_in_plane': _ei_for(0.224, length, mu),
        'EI_out_of_plane': _ei_for(0.82, length, mu),
        'GJ': _gj_for(0.96, length, moments),
        'elements': 20,
        'mode_count': {'in_plane': 2, 'out_of_plane': 2, 'torsion': 2},
        'labels': {'in_plane': 'Bending', 'out_of_plane': 'Bending'},
        'damping_ratio': 0.01,
        'nodes': [{'name': 'mid', 'x': length / 2.0}, {'name': 'tip', 'x': length}],
    }


def ows_sa_beam():
    """Return the beam of one OWS solar array system (before calibration)."""
    length, mu, moments = beam_mass_distribution('OWS_SA')
    return {
        'length': length, 'mass_per_length': mu, 'mass_moments_per_length': moments,
        'EI_in_plane': _ei_for(0.404, length, mu),
        'EI_out_of_plane': _ei_for(0.746, length, mu),
        'GJ': _gj_for(0.532, length, moments),
        'elements': 24,
        'mode_count': {'in_plane': 11, 'out_of_plane': 4, 'torsion': 9},
        'labels': {'in_plane': 'Bending', 'out_of_plane': 'Bending'},
        'damping_ratio': 0.01,
        'nodes': [{'name': 'mid', 'x': length / 2.0}, {'name': 'tip', 'x': length}],
    }


def _ei_for(f1, length, mu):
    """Return EI of a uniform cantilever with first bending frequency f1 (Hz)."""
    return (2 * math.pi * f1 / 1.875104 ** 2) ** 2 * mu * length ** 4


def _gj_for(f1, length, moments):
    """Return GJ of a uniform shaft with first torsion frequency f1 (Hz)."""
    ip = sum(moments)
    return (2 * math.pi * f1 * 2 * length / math.pi) ** 2 * ip


def initial_scales(beam, targets_by_kind, extra_hz=None):
    """
    Return the beam's frequency_scale list putting its modes at first-guess values.

    Retained modes of each kind (``in_plane``, ``out_of_plane``, ``torsion``) are given,
    in frequency order, the values ``targets_by_kind[kind]``; modes beyond the list are
    kept at or above ``extra_hz`` (their own value if higher).
    """
    from discus_ros.core.model import expand_beam
    from discus_ros.core.errors import ModelError
    plain = {k: v for k, v in beam.items() if k != 'labels'}
    data = expand_beam({'name': 'x', 'beam': dict(plain, frequency_scale=1.0)},
                       lambda f, m: ModelError(m, 'build_skylab', None, f))
    kind_of = {'In-Plane Bending': 'in_plane', 'Bending': 'out_of_plane',
               'Twisting': 'torsion', 'Axial': 'axial'}
    used = {}
    scale = []
    for f, lab in zip(data['modes']['frequencies_hz'], data['modes']['labels']):
        kind = kind_of[lab]
        k = used.get(kind, 0)
        used[kind] = k + 1
        wanted = targets_by_kind.get(kind, [])
        if k < len(wanted):
            scale.append(wanted[k] / f)
        else:
            floor = (extra_hz or f) * (1.0 + 0.03 * (k - len(wanted)))
            scale.append(max(1.0, floor / f))
    return [float(s) for s in scale]


def atm_stiffness():
    """Return the ATM interface stiffness before calibration (6x6, N/m, N m/rad)."""
    dofs = ('x', 'y', 'z', 'rx', 'ry', 'rz')
    k = np.diag(ATM_STIFFNESS)
    for (a, b), rho in ATM_COUPLINGS.items():
        i, j = dofs.index(a), dofs.index(b)
        k[i, j] = k[j, i] = rho * math.sqrt(k[i, i] * k[j, j])
    return [[float(v) for v in row] for row in k]


def build_initial():
    """Return the initial (uncalibrated) Skylab model as a dict."""
    m_ows, i_ows = rigid('OWS')
    m_atm, i_atm = rigid('ATM')
    m_csm, i_csm = rigid('CSM')
    m_can, i_can = rigid('Canister')

    ranges = paper().cantilever_ranges_hz
    per = {}
    for row in paper().table2:
        per.setdefault(row.description, []).append(row.frequency_hz)

    # ATM wing: one wing's share of each ATM Solar Array group (every fourth value). The
    # lowest in-plane bending mode is the paper's lowest cantilever frequency.
    atm_b = per['ATM Solar Array Bending']
    atm_t = per['ATM Solar Array Twisting']
    atm_targets = {'in_plane': [ranges['ATM Solar Array'][0], np.mean(atm_b[12:16])],
                   'out_of_plane': [np.mean(atm_b[4:8]), np.mean(atm_b[8:12])],
                   'torsion': [np.mean(atm_t[0:4]), np.mean(atm_t[4:8])]}
    atm_beam = atm_sa_beam()
    atm_beam['frequency_scale'] = initial_scales(atm_beam, atm_targets)

    # OWS array system: one system's share of the OWS Solar Array groups (see docs/skylab.md
    # for the assignment to in-plane and out-of-plane bending); the lowest may not go below
    # the paper's lowest cantilever frequency.
    ows_t = per['OWS Solar Array Twisting']
    ows_b = per['OWS Solar Array Bending']
    ows_targets = {'in_plane': [ranges['OWS Solar Array'][0]] + ows_b[2::2],
                   'out_of_plane': [],
                   'torsion': ows_t[0::2]}
    ows_beam = ows_sa_beam()
    ows_beam['frequency_scale'] = initial_scales(ows_beam, ows_targets, OWS_SA_EXTRA_HZ)

    # Canister: a rigid body on its gimbal suspension, clamped at its centre of mass (the
    # mount); mass-normalised modes along its principal axes, participation M6 phi.
    inertia_can = np.diag(i_can)
    can_part, can_freq, can_lab = [], [], []
    for label, dof, f in CANISTER_MODES:
        row = [0.0] * 6
        diag = [m_can] * 3 + list(np.diag(inertia_can))
        # 0.9999 of the rigid mass takes part: the remainder (the gimbal ring) moves with the
        # ATM, which keeps the residual mass strictly positive.
        row[dof] = math.sqrt(0.9999 * diag[dof])
        can_part.append(row)
        can_freq.append(f)
        can_lab.append(label)
    # Drawing nodes: the shapes of the canister's rigid motion on its suspension at its centre
    # (the mount point, which frees the root) and at its top (docs/pictures.md).
    diag = np.array([m_can] * 3 + list(i_can))
    can_nodes = []
    for node, x in (('center', [0.0, 0.0, 0.0]), ('top', [0.0, 0.0, 1.8])):
        shapes = []
        for row in can_part:
            phi = np.array(row) / diag               # [t, r] of mode n at the mount
            t, r = phi[:3], phi[3:]
            shapes.append([float(v) for v in np.concatenate([t + np.cross(r, x), r])])
        can_nodes.append({'name': node, 'position': x, 'shapes': shapes})

    modules = [
        {'name': 'OWS', 'group': 'OWS/AM/MDA', 'mass': m_ows, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': i_ows + [0.0, 0.0, 0.0], 'longitudinal_axis': 'x',
         'geometry': GEOMETRY['OWS']},
        {'name': 'ATM', 'group': 'ATM', 'parent': 'OWS', 'mass': m_atm,
         'center_of_mass': [0.0, 0.0, ATM_COM], 'inertia': i_atm + [0.0, 0.0, 0.0],
         'longitudinal_axis': 'z', 'geometry': GEOMETRY['ATM'],
         'interface': {'position': ATM_INTERFACE, 'rpy': [0.0, 0.0, 0.0],
                       'stiffness': atm_stiffness()}},
        {'name': 'CSM', 'group': 'CSM', 'parent': 'OWS', 'mass': m_csm,
         'center_of_mass': [CSM_COM, 0.0, 0.0], 'inertia': i_csm + [0.0, 0.0, 0.0],
         'longitudinal_axis': 'x', 'geometry': GEOMETRY['CSM'],
         'interface': {'position': [CSM_PORT_X, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.0],
                       'stiffness': CSM_STIFFNESS}},
    ]
    vehicles = [
        {'name': 'Rescue_CSM', 'group': 'Rescue CSM', 'parent': 'OWS', 'mass': m_csm,
         'center_of_mass': [CSM_COM, 0.0, 0.0], 'inertia': i_csm + [0.0, 0.0, 0.0],
         'longitudinal_axis': 'x', 'geometry': GEOMETRY['CSM'],
         'interface': {'position': MDA_RADIAL_PORT, 'rpy': MDA_RADIAL_RPY,
                       'stiffness': CSM_STIFFNESS}},
    ]
    appendages = []
    for k in range(4):
        yaw = math.pi / 4 + k * math.pi / 2
        r = ATM_SA_ROOT_RADIUS
        appendages.append({
            'name': f'ATM_SA_{k + 1}', 'group': 'ATM Solar Array', 'parent': 'ATM',
            'mount': {'position': [r * math.cos(yaw), r * math.sin(yaw), ATM_SA_HEIGHT],
                      'rpy': [0.0, 0.0, yaw]},
            'geometry': _panel(atm_beam['length'], ATM_SA_WIDTH),
            'beam': dict(atm_beam)})
    for k, side in enumerate((1.0, -1.0)):
        appendages.append({
            'name': f'OWS_SA_{k + 1}', 'group': 'OWS Solar Array', 'parent': 'OWS',
            'mount': {'position': [OWS_SA_X, side * OWS_RADIUS, 0.0],
                      'rpy': [0.0, 0.0, side * math.pi / 2]},
            'geometry': _panel(ows_beam['length'], OWS_SA_PANEL_WIDTH),
            # A drive about the wing's long axis (hypothetical: Skylab's wings were fixed),
            # at 0 rad the paper's configuration; for the scenario examples.
            'articulation': {'axis': [1.0, 0.0, 0.0], 'angle': 0.0},
            'beam': dict(ows_beam)})
    appendages.append({
        'name': 'Canister', 'group': 'Canister', 'parent': 'ATM',
        'mount': {'position': [0.0, 0.0, ATM_COM], 'rpy': [0.0, 0.0, 0.0]},
        'mass': m_can, 'center_of_mass': [0.0, 0.0, 0.0], 'inertia': i_can + [0.0, 0.0, 0.0],
        'geometry': GEOMETRY['Canister'],
        'modes': {'frequencies_hz': can_freq, 'participation': can_part, 'labels': can_lab,
                  'damping_ratios': [0.01] * 6},
        'nodes': can_nodes})
    return {
        'format_version': 1,
        'name': 'Skylab (reconstructed from the DISCUS paper)',
        'notes': 'Built by tools/build_skylab.py; sources and assumptions in docs/skylab.md.',
        'modules': modules,
        'appendages': appendages,
        'load_points': [
            {'name': 'csm_docking_port', 'parent': 'OWS', 'position': [CSM_PORT_X, 0.0, 0.0]},
            {'name': 'atm_interface', 'parent': 'OWS', 'position': ATM_INTERFACE},
            {'name': 'mda_radial_port', 'parent': 'OWS', 'position': MDA_RADIAL_PORT,
             'rpy': MDA_RADIAL_RPY},
        ],
        'vehicles': vehicles,
    }


def build_targets(initial):
    """Return the targets document: Table 2 and the parameters to fit."""
    params = [
        {'name': 'stiffness:ATM:rx', 'bounds': [0.05, 20.0]},
        {'name': 'stiffness:ATM:ry', 'bounds': [0.05, 20.0]},
        {'name': 'stiffness:ATM:rz', 'bounds': [0.05, 20.0]},
        {'name': 'stiffness:CSM:ry', 'bounds': [0.05, 20.0]},
        {'name': 'stiffness:CSM:rz', 'bounds': [0.05, 20.0]},
        # The elastic-centre couplings of the ATM interface (issue 12 point 5, docs/skylab.md).
        {'name': 'stiffness:ATM:x,ry', 'bounds': [0.05, 3.0]},
        {'name': 'stiffness:ATM:y,rx', 'bounds': [0.05, 3.0]},
    ]
    for k in range(2, 7):
        params.append({'name': f'frequency:ATM Solar Array:{k}', 'bounds': [0.5, 2.0]})
    for k in (2, 3, 4):
        params.append({'name': f'frequency:Canister:{k}', 'bounds': [0.5, 2.0]})
    # OWS array system: the modes that Table 2 sees (the first 16); the first one may not go
    # below the paper's lowest cantilever frequency (its initial value).
    from discus_ros.core.model import model_from_dict
    station = model_from_dict(initial)
    freqs = station.component('OWS_SA_1').frequencies_hz
    for k in np.argsort(freqs)[:16]:
        lo = 1.0 if k == int(np.argmin(freqs)) else 0.5
        params.append({'name': f'frequency:OWS Solar Array:{k + 1}', 'bounds': [lo, 2.0]})
    return {
        'format_version': 1,
        'name': 'Skylab, Table 2 of the DISCUS paper',
        'notes': 'Generated by tools/build_skylab.py. Frequencies and descriptions of the 65 '
                 'lowest elastic modes (Table 2); parameters are scale factors on '
                 'docs/skylab_initial.yaml.',
        'pairing': 'description',
        'modes': [{'mode': r.mode, 'frequency_hz': r.frequency_hz, 'description': r.description}
                  for r in paper().table2],
        'parameters': params,
    }


def dump(data, path, header):
    """Write ``data`` as YAML with a comment header."""
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=99)
    with open(path, 'w') as handle:
        handle.write(header + text)


def main(argv=None):
    """Build the files; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--no-calibrate', action='store_true')
    args = parser.parse_args(argv)
    os.chdir(ROOT)
    initial = build_initial()
    dump(initial, 'docs/skylab_initial.yaml',
         '# Skylab before calibration: generated by tools/build_skylab.py (do not edit).\n'
         '# Sources and assumptions: docs/skylab.md.\n')
    dump(build_targets(initial), 'docs/skylab_targets.yaml',
         '# Calibration targets: Table 2 of the DISCUS paper (generated by '
         'tools/build_skylab.py).\n# Format: docs/skylab.md, "Calibration".\n')
    if args.no_calibrate:
        return 0
    cmd = [sys.executable, '-m', 'discus_ros.cli', 'calibrate', 'docs/skylab_initial.yaml',
           '--targets', 'docs/skylab_targets.yaml', '-o', 'config/skylab.yaml']
    rc = subprocess.call(cmd)
    if rc:
        return rc
    return subprocess.call([sys.executable, os.path.join(ROOT, 'tools', 'skylab_report.py')])


if __name__ == '__main__':
    sys.exit(main())
