"""
The station mass summary of ``discus check MODEL`` against an independent sum.

The reference is written here from the model file alone (read with
``yaml.safe_load``, not the package's parser): every module and appendage
placed by chaining its interface / mount poses from the primary (URDF rpy,
articulation by Rodrigues' formula), its inertia moved to its own centre of
mass by the parallel-axis theorem, rotated into the primary's axes, and summed
about the station's centre of mass with the parallel-axis theorem again.
Beam-idealised appendages (Skylab's wings) get the closed form of a uniform
line of mass along x: ``m = mu L``, centre of mass ``L/2``, inertia about the
mount ``diag((a + b) L, mu L^3/3 + b L, mu L^3/3 + a L)`` with ``[a, b]`` the
file's ``mass_moments_per_length`` (int y^2 dm, int z^2 dm per length).

The effective-mass table of the station held at its primary is checked on a
hub carrying one appendage, where it is the appendage's own cantilever modes
with participation moved to the hub's origin (``L X``, X the mount transform
of fe_reference).
"""

import json
import os
import subprocess
import sys

from discus_ros.core.fe import format_model, model_checks
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import System
from fe_reference import (block_rotation, body_mass_matrix, cross_matrix, inertia_matrix,
                          point_rigid_map, rpy_matrix)
import numpy as np
import pytest
from repo_paths import ROOT
import yaml

SKYLAB = os.path.join(ROOT, 'config', 'skylab.yaml')
EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')


def rodrigues(axis, angle):
    """Return the rotation by ``angle`` about the unit vector ``axis``."""
    k = cross_matrix(np.asarray(axis, dtype=float))
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def about_cg(mass, com, inertia_o):
    """Return the inertia about the centre of mass (parallel-axis theorem)."""
    c = np.asarray(com, dtype=float)
    return inertia_o - mass * (c @ c * np.eye(3) - np.outer(c, c))


def independent_parts(data, docked=()):
    """Return [(name, mass, centre of mass, inertia about it)] in the primary frame."""
    mods = list(data['modules']) + [v for v in data.get('vehicles') or []
                                    if v['name'] in docked]
    by_name = {m['name']: m for m in mods}
    poses = {}

    def pose(name):
        if name not in poses:
            mod = by_name[name]
            if mod.get('parent') is None:
                poses[name] = (np.eye(3), np.zeros(3))
            else:
                rot_p, org_p = pose(mod['parent'])
                itf = mod['interface']
                poses[name] = (rot_p @ rpy_matrix(itf.get('rpy', [0.0] * 3)),
                               org_p + rot_p @ np.asarray(itf['position'], dtype=float))
        return poses[name]

    parts = []
    for mod in mods:
        rot, org = pose(mod['name'])
        c = np.asarray(mod['center_of_mass'], dtype=float)
        i_c = about_cg(mod['mass'], c, inertia_matrix(mod['inertia']))
        parts.append((mod['name'], mod['mass'], rot @ c + org, rot @ i_c @ rot.T))
    for app in data.get('appendages') or []:
        rot_p, org_p = pose(app['parent'])
        mount = app['mount']
        rot = rot_p @ rpy_matrix(mount.get('rpy', [0.0] * 3))
        art = app.get('articulation')
        if art:
            rot = rot @ rodrigues(art['axis'], art.get('angle', 0.0))
        org = org_p + rot_p @ np.asarray(mount['position'], dtype=float)
        if 'beam' in app:
            beam = app['beam']
            length, mu = beam['length'], beam['mass_per_length']
            a, b = beam.get('mass_moments_per_length', [0.0, 0.0])
            assert not beam.get('tip_mass')
            mass = mu * length
            c = np.array([length / 2, 0.0, 0.0])
            i_o = np.diag([(a + b) * length, mu * length ** 3 / 3 + b * length,
                           mu * length ** 3 / 3 + a * length])
        else:
            mass = app['mass']
            c = np.asarray(app['center_of_mass'], dtype=float)
            i_o = inertia_matrix(app['inertia'])
        i_c = about_cg(mass, c, i_o)
        parts.append((app['name'], mass, rot @ c + org, rot @ i_c @ rot.T))
    return parts


def independent_summary(parts):
    """Return (mass, centre of mass, inertia about it, inertia about the origin)."""
    mass = sum(p[1] for p in parts)
    com = sum(p[1] * p[2] for p in parts) / mass
    i_cg = sum(p[3] + p[1] * ((p[2] - com) @ (p[2] - com) * np.eye(3)
                              - np.outer(p[2] - com, p[2] - com)) for p in parts)
    i_o = i_cg + mass * (com @ com * np.eye(3) - np.outer(com, com))
    return mass, com, i_cg, i_o


@pytest.mark.parametrize('path', [SKYLAB, EXAMPLE], ids=['skylab', 'example'])
def test_mass_summary_is_the_parallel_axis_sum_of_the_file(path):
    data = yaml.safe_load(open(path))
    parts = independent_parts(data)
    mass, com, i_cg, i_o = independent_summary(parts)
    station = load_model(path)
    report = model_checks(station)
    mp = report['mass_properties']
    # Sums of a few dozen terms: rounding 1e-12 relative of the largest inertia.
    scale = np.abs(i_o).max()
    assert mp['mass_kg'] == pytest.approx(mass, rel=1e-12)
    assert np.allclose(mp['center_of_mass_m'], com, rtol=0, atol=1e-12 * np.abs(com).max())
    assert np.allclose(mp['inertia_cg_kg_m2'], i_cg, rtol=0, atol=1e-12 * scale)
    assert np.allclose(mp['inertia_origin_kg_m2'], i_o, rtol=0, atol=1e-12 * scale)
    moments = np.linalg.eigvalsh(i_cg)
    assert np.allclose(mp['principal_moments_kg_m2'], moments, rtol=1e-12)
    assert np.allclose(mp['radii_of_gyration_m'], np.sqrt(np.diag(i_cg) / mass), rtol=1e-12)
    # Each component's share: the mass and the diagonal of its inertia about the station's
    # centre of mass, as fractions that sum to 1.
    shares = {c['name']: c for c in mp['components']}
    assert set(shares) == {p[0] for p in parts}
    for name, m_k, c_k, i_k in parts:
        d = c_k - com
        own = i_k + m_k * (d @ d * np.eye(3) - np.outer(d, d))
        assert shares[name]['mass_fraction'] == pytest.approx(m_k / mass, rel=1e-12)
        assert np.allclose(shares[name]['center_of_mass_m'], c_k, rtol=0, atol=1e-12 * 20)
        assert np.allclose(shares[name]['inertia_cg_fraction'], np.diag(own) / np.diag(i_cg),
                           rtol=0, atol=1e-12)
    assert sum(c['mass_fraction'] for c in mp['components']) == pytest.approx(1.0, abs=1e-12)
    # The assembled system's rigid block M_00 (paper coordinates: the primary's motion moves
    # everything rigidly) is GPWG's MO: the same matrix from the assembly, not the sums.
    m00 = System(station).mass.toarray()[:6, :6]
    mo = body_mass_matrix(mass, com, i_o)
    assert np.allclose(m00, mo, rtol=0, atol=1e-10 * np.abs(mo).max())
    assert np.allclose(mp['rigid_mass_matrix'], mo, rtol=0, atol=1e-12 * np.abs(mo).max())


def test_vehicles_are_listed_with_their_capture_interface_and_docked_mass():
    data = yaml.safe_load(open(SKYLAB))
    report = model_checks(load_model(SKYLAB))
    (csm,) = report['vehicles']
    raw = data['vehicles'][0]
    assert csm['name'] == 'Rescue_CSM' and csm['parent'] == raw['parent'] == 'OWS'
    itf = csm['capture_interface']
    assert itf['position_m'] == pytest.approx(raw['interface']['position'], abs=0)
    assert itf['rpy_rad'] == pytest.approx(raw['interface']['rpy'], abs=0)
    assert itf['eigenvalues'] == pytest.approx(sorted(raw['interface']['stiffness']), rel=1e-12)
    assert itf['symmetric'] and itf['positive_definite'] and csm['passed']
    mass, com, i_cg, _ = independent_summary(independent_parts(data, docked=('Rescue_CSM',)))
    docked = csm['docked_mass_properties']
    assert docked['mass_kg'] == pytest.approx(mass, rel=1e-12)
    assert np.allclose(docked['center_of_mass_m'], com, rtol=0, atol=1e-12 * 20)
    assert np.allclose(docked['inertia_cg_kg_m2'], i_cg, rtol=0,
                       atol=1e-12 * np.abs(i_cg).max())
    text = format_model(report)
    assert 'Rescue_CSM: 12340 kg, captured at OWS' in text
    assert 'Vehicles (not docked at the start) and their capture interfaces' in text


def hub_with_appendage():
    """Return a hub carrying one rotated appendage with distinct modes (a model dict)."""
    return {'name': 'hub and wing', 'modules': [
        {'name': 'hub', 'mass': 500.0, 'center_of_mass': [0.1, 0.0, -0.2],
         'inertia': [300.0, 400.0, 500.0, 10.0, 0.0, -5.0]}],
        'appendages': [{
            'name': 'wing', 'parent': 'hub',
            'mount': {'position': [1.0, 0.5, 0.2], 'rpy': [0.3, -0.2, 0.9]},
            'mass': 40.0, 'center_of_mass': [2.5, 0.1, 0.0],
            'inertia': [3.0, 330.0, 332.0, 0.5, 0.0, 0.0],
            'modes': {'frequencies_hz': [0.7, 1.9, 4.1], 'modal_masses': [2.0, 1.0, 0.5],
                      'participation': [[0.0, 0.0, 4.0, 0.2, -12.0, 0.0],
                                        [0.0, 2.5, 0.0, 0.0, 0.0, 6.0],
                                        [0.2, 0.0, 0.0, 0.6, 0.0, 0.0]]}}]}


def test_effective_mass_held_at_the_primary_is_the_appendage_moved_to_the_hub():
    data = hub_with_appendage()
    report = model_checks(model_from_dict(data))
    eff = report['effective_mass']
    app = data['appendages'][0]
    modes = app['modes']
    assert [m['frequency_hz'] for m in eff['modes']] == pytest.approx(modes['frequencies_hz'],
                                                                      rel=1e-12)
    # Hub held: the modes are the appendage's, participation L X about the hub origin (X the
    # mount's motion from the hub's), effective mass (L X)^2 / mu over the station's M_00.
    rot = rpy_matrix(app['mount']['rpy'])
    pos = np.asarray(app['mount']['position'])
    x = block_rotation(rot.T) @ point_rigid_map(pos, np.zeros(3))
    part = np.asarray(modes['participation']) @ x
    mu = np.asarray(modes['modal_masses'])
    hub = data['modules'][0]
    m00 = body_mass_matrix(hub['mass'], hub['center_of_mass'], inertia_matrix(hub['inertia']))
    m00 = m00 + x.T @ body_mass_matrix(app['mass'], app['center_of_mass'],
                                       inertia_matrix(app['inertia'])) @ x
    expected = part ** 2 / mu[:, None] / np.diag(m00)
    ours = np.array([m['effective_mass_fraction'] for m in eff['modes']])
    assert np.allclose(ours, expected, rtol=1e-10, atol=1e-14)
    assert np.allclose(eff['total_fraction'], expected.sum(axis=0), rtol=1e-10, atol=1e-14)
    assert all(m['dominant'] == 'wing' for m in eff['modes'])
    assert eff['residual_mass_min_eigenvalue'] > 0.0


def test_check_json_carries_the_mass_properties_contract():
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'check', EXAMPLE, '--json'],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    mp = report['mass_properties']
    mass, com, i_cg, _ = independent_summary(independent_parts(yaml.safe_load(open(EXAMPLE))))
    assert mp['mass_kg'] == pytest.approx(mass, rel=1e-12)
    assert np.allclose(mp['center_of_mass_m'], com, rtol=0, atol=1e-12)
    assert np.shape(mp['inertia_cg_kg_m2']) == (3, 3)
    assert np.allclose(mp['inertia_cg_kg_m2'], i_cg, rtol=0, atol=1e-12 * np.abs(i_cg).max())
    assert report['vehicles'] == [] and report['warnings'] == []
    eff = report['effective_mass']
    assert eff['computed'] and len(eff['modes']) == 24 - 6
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'check', EXAMPLE],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for phrase in ("Mass properties (as NASTRAN's GPWG", 'inertia about the centre of mass',
                   'principal axes (columns)', 'Components (share of the mass',
                   'Station held at the primary module'):
        assert phrase in proc.stdout, phrase
