"""
discus import of full FE matrices against the repository's own FE reference and the textbook.

A beam is built here as a full FE model (:mod:`fe_reference`: 3D Euler-Bernoulli
elements, consistent mass), written to Matrix Market and .npz files and
imported. Its cantilever data must equal what the reference computes from the
same matrices, and the textbook roots and effective-mass fractions
(../shared/benchmarks.md) must come out of a fine mesh. A hub carrying the
imported beams is then compared with the full FE of the assembled structure.
"""

from discus_ros.core.fe import appendage_entry, component_checks, load_component
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import solve_modes
from fe_harness import PROPS, straight_beam, write_component
from fe_reference import (beam_matrices, body_mass_matrix, Cantilever, generalized_eigh,
                          inertia_matrix, point_rigid_map, rpy_matrix)
import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp

HUB = {'mass': 60.0, 'center_of_mass': [0.1, -0.05, 0.08],
       'inertia': [9.0, 11.0, 13.0, 0.4, -0.3, 0.2]}


def match_sign(rows, ref):
    """Return ``rows`` with each row's sign chosen to match ``ref``."""
    sign = np.sign(np.sum(rows * ref, axis=1))
    return rows * sign[:, None]


@pytest.mark.parametrize('kind', ['mtx', 'sparse_npz', 'numpy_npz'])
def test_imported_beam_equals_the_fe_reference(tmp_path, kind):
    # A rotated beam (not along an axis) so that every participation term is exercised.
    direction = rpy_matrix([0.3, -0.4, 0.9])[:, 0]
    k, m, pts = straight_beam(3.0, 12, direction, rpy_matrix([0.3, -0.4, 0.9])[:, 1],
                              origin=(0.5, -0.2, 0.1))
    ref = Cantilever(k, m, pts)
    spec = write_component(tmp_path, k, m, pts, kind=kind)
    spec['mode_count'] = 10
    model = load_component(spec)
    f_ref = ref.omega[:10] / (2 * np.pi)
    assert np.allclose(model.frequencies_hz, f_ref, rtol=1e-9, atol=0)
    part = match_sign(model.participation, ref.participation_global[:10])
    assert np.max(np.abs(part - ref.participation_global[:10])) < \
        1e-9 * np.max(np.abs(ref.participation_global))
    assert np.allclose(model.rigid_mass, ref.mass_matrix_global, rtol=1e-12, atol=1e-9)
    eff_ref = ref.participation_global[:10] ** 2 / np.diag(ref.mass_matrix_global)
    report = component_checks(model)
    frac = np.array([m['effective_mass_fraction'] for m in report['modes']])
    assert np.max(np.abs(frac - eff_ref)) < 1e-9
    assert report['passed'], report['failures']
    assert report['tie_residual_ratio'] < 1e-12


def test_textbook_cantilever_roots_and_effective_mass(tmp_path):
    # Bending in one plane only (huge EIz, EA, GJ): the lowest modes are the x-z bending ones.
    props = dict(PROPS, iz=1e-2, area=2.0e-3, j_torsion=1e-2)
    length, ne = 2.0, 60
    k, m, pts = straight_beam(length, ne, props=props)
    # Rotary inertia of the section off (Euler-Bernoulli): remove it via a tiny Iy in ip.
    spec = write_component(tmp_path, k, m, pts)
    spec['mode_count'] = 4
    model = load_component(spec)
    rho_a = props['rho'] * props['area']
    ei = props['e_mod'] * props['iy']
    beta_l = np.array([1.875104, 4.694091, 7.854757, 10.995541])
    omega = beta_l ** 2 * np.sqrt(ei / (rho_a * length ** 4))
    assert np.allclose(2 * np.pi * model.frequencies_hz, omega, rtol=2e-5)
    frac = component_checks(model)['modes']
    tz = [mode['effective_mass_fraction'][2] for mode in frac]
    assert np.allclose(tz, [0.6131, 0.1883, 0.0647, 0.0331], atol=6e-5)
    assert list(model.labels) == ['Bending z'] * 4


def test_labels_of_bending_twisting_axial(tmp_path):
    k, m, pts = straight_beam(3.0, 20, props=dict(PROPS, j_torsion=2e-9))
    spec = write_component(tmp_path, k, m, pts)
    spec['mode_count'] = 12
    model = load_component(spec)
    labels = set(model.labels)
    assert {'Bending y', 'Bending z', 'Twisting x'} <= labels
    k, m, pts = straight_beam(3.0, 20, props=dict(PROPS, e_mod=1e8, iy=1.0, iz=1.0,
                                                  j_torsion=1.0))
    model = load_component(dict(write_component(tmp_path, k, m, pts, tag='axial'),
                                mode_count=1))
    assert model.labels == ('Axial x',)


def hub_beams(tmp_path, counts):
    """Return (full FE frequencies, DISCUS frequencies per mode count) of a hub with 2 beams."""
    beams = [('X', [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 4.0),
             ('R', [-0.8, -0.5, 0.7], [0.4, -0.6, 2.3], 3.5)]
    parts = []
    for name, pos, rpy, length in beams:
        rot = rpy_matrix(rpy)
        # FE model in the appendage frame (beam along its x), imported from files.
        k, m, pts_local = straight_beam(length, 8, y_ref=(0.0, 1.0, 0.0))
        pts_hub = np.asarray(pos) + pts_local @ rot.T
        kg, mg = beam_matrices(pts_hub, rot[:, 1], PROPS)
        parts.append((name, pos, rpy, write_component(tmp_path, k, m, pts_local, tag=name),
                      kg, mg, pts_hub))
    n = 6 + sum(p[4].shape[0] - 6 for p in parts)
    kf, mf = np.zeros((n, n)), np.zeros((n, n))
    mf[:6, :6] = body_mass_matrix(HUB['mass'], HUB['center_of_mass'],
                                  inertia_matrix(HUB['inertia']))
    start = 6
    for *_, kg, mg, pts in parts:
        nb = kg.shape[0]
        g = np.zeros((nb, n))
        g[:6, :6] = point_rigid_map(pts[0], [0.0, 0.0, 0.0])
        g[6:, start:start + nb - 6] = np.eye(nb - 6)
        kf += g.T @ kg @ g
        mf += g.T @ mg @ g
        start += nb - 6
    full = np.sqrt(np.maximum(generalized_eigh(kf, mf)[0][6:], 0.0)) / (2 * np.pi)
    out = []
    for count in counts:
        apps = []
        for name, pos, rpy, spec, *_ in parts:
            model = load_component(dict(spec, mode_count=count))
            apps.append(appendage_entry(model, name, 'hub', pos, rpy))
        station = model_from_dict({'name': 'hub', 'modules': [dict(name='hub', **HUB)],
                                   'appendages': apps})
        out.append(solve_modes(station, count=6, method='dense').frequencies_hz)
    return full, out


def test_hub_with_imported_beams_converges_from_above(tmp_path):
    counts = [3, 6, 12, 24, 48]
    full, synth = hub_beams(tmp_path, counts)
    for f in synth:
        assert np.all(f >= full[:6] * (1 - 1e-9))
    for a, b in zip(synth, synth[1:]):
        assert np.all(b <= a * (1 + 1e-9))
    # Every cantilever mode of the 8-element beams (48): the reduction is exact.
    assert np.allclose(synth[-1], full[:6], rtol=1e-8)
    assert np.max(synth[0] / full[:6] - 1) > 1e-4        # truncation is visible


def four_point_panel():
    """Return (K, M, points, corner ids, apex id): four legs from square corners to an apex."""
    a, length, ne = 0.4, 2.0, 6
    corners = [(0.0, a, a), (0.0, -a, a), (0.0, -a, -a), (0.0, a, -a)]
    apex = np.array([length, 0.0, 0.0])
    points = [apex]
    blocks = []
    for c in corners:
        leg = np.asarray(c) + np.outer(np.linspace(0.0, 1.0, ne + 1), apex - np.asarray(c))
        k, m = beam_matrices(leg, (0.0, 0.0, 1.0) if abs(c[1]) else (0.0, 1.0, 0.0), PROPS)
        first = len(points)
        points += list(leg[:-1])
        nodes = list(range(first, first + ne)) + [0]        # the leg's last node is the apex
        blocks.append((k, m, nodes))
    n = 6 * len(points)
    kk, mm = np.zeros((n, n)), np.zeros((n, n))
    for k, m, nodes in blocks:
        dof = np.concatenate([6 * i + np.arange(6) for i in nodes])
        kk[np.ix_(dof, dof)] += k
        mm[np.ix_(dof, dof)] += m
    ids = [1000 + i for i in range(len(points))]
    corner_ids = [ids[1 + j * ne] for j in range(4)]
    return kk, mm, np.array(points), ids, corner_ids


def test_four_point_boundary_tied_to_the_mount(tmp_path):
    kk, mm, pts, ids, corners = four_point_panel()
    spec = write_component(tmp_path, kk, mm, pts, ids=ids, tag='panel')
    spec['boundary'] = corners
    spec['reference_point'] = [0.0, 0.0, 0.0]
    n_free = kk.shape[0] - 24
    model = load_component(dict(spec, mode_count=n_free))
    report = component_checks(model)
    assert report['passed'] and report['tie_residual_ratio'] < 1e-12
    # Full FE: the four corners slaved rigidly to a hub at the mount point (rigid link).
    corner_rows = [ids.index(c) for c in corners]
    free_rows = [i for i in range(len(ids)) if i not in corner_rows]
    n = 6 + 6 * len(free_rows)
    g = np.zeros((kk.shape[0], n))
    for r in corner_rows:
        g[6 * r:6 * r + 6, :6] = point_rigid_map(pts[r], [0.0, 0.0, 0.0])
    for j, r in enumerate(free_rows):
        g[6 * r:6 * r + 6, 6 + 6 * j:12 + 6 * j] = np.eye(6)
    kf = g.T @ kk @ g
    mf = g.T @ mm @ g
    mf[:6, :6] += body_mass_matrix(HUB['mass'], HUB['center_of_mass'],
                                   inertia_matrix(HUB['inertia']))
    full = np.sqrt(np.maximum(generalized_eigh(kf, mf)[0][6:], 0.0)) / (2 * np.pi)
    station = model_from_dict({'name': 'panel', 'modules': [dict(name='hub', **HUB)],
                               'appendages': [appendage_entry(model, 'panel', 'hub')]})
    synth = solve_modes(station, count=10, method='dense').frequencies_hz
    assert np.allclose(synth, full[:10], rtol=1e-8)
    # The clamped modes are those of the FE model with the four corners held.
    held = np.concatenate([6 * r + np.arange(6) for r in corner_rows])
    keep = np.setdiff1d(np.arange(kk.shape[0]), held)
    lam = generalized_eigh(kk[np.ix_(keep, keep)], mm[np.ix_(keep, keep)])[0]
    assert np.allclose(model.frequencies_hz[:10], np.sqrt(lam[:10]) / (2 * np.pi), rtol=1e-9)


@pytest.mark.parametrize('units', ['mm-kg-s', 'tonne-mm-s', 'in-lbf-s'])
def test_units_convert_to_the_same_si_model(tmp_path, units):
    from discus_ros.core.fe import unit_system
    k, m, pts = straight_beam(3.0, 10, direction=(0.6, 0.8, 0.0), y_ref=(0.0, 0.0, 1.0))
    si = load_component(dict(write_component(tmp_path, k, m, pts, tag='si'), mode_count=6))
    u = unit_system(units)
    # Write the same beam in the FE unit system: M_fe = S^-1 M_SI S^-1, lengths / l.
    s = 1.0 / u.dof_scale(np.tile([0, 0, 0, 1, 1, 1], len(pts)))
    spec = write_component(tmp_path, s[:, None] * k * s[None, :], s[:, None] * m * s[None, :],
                           pts / u.length_m, tag='fe')
    fe = load_component(dict(spec, mode_count=6, units=units))
    # The same eigenproblem solved on matrices scaled by the unit system (translations and
    # rotations scaled apart, up to 1e3 in in-lbf-s): the eigenvalues agree to rounding
    # amplified by that scaling (measured 1.5e-10 relative at worst), the participation
    # factors to a rounding of the largest (measured 6e-11 of it): bounds 13x and 16x above.
    assert np.allclose(fe.frequencies_hz, si.frequencies_hz, rtol=2e-9, atol=0)
    assert np.allclose(fe.rigid_mass, si.rigid_mass, rtol=1e-9, atol=1e-9)
    scale = np.abs(si.participation).max()
    assert np.allclose(np.abs(fe.participation), np.abs(si.participation), rtol=0,
                       atol=1e-9 * scale)
    report = component_checks(fe)
    assert abs(report['mass_fe_units'] * u.mass_kg - report['mass_kg']) < 1e-9
    assert report['units'].startswith(units + ' (length ')


def test_model_file_fe_source_is_read_relative_and_reloaded(tmp_path):
    k, m, pts = straight_beam(3.0, 10)
    spec = write_component(tmp_path, k, m, pts)
    rel = {key: (val if key in ('format', 'boundary', 'units') else
                 str(tmp_path.joinpath(val).relative_to(tmp_path)))
           for key, val in spec.items()}
    model_file = tmp_path / 'station.yaml'
    model_file.write_text(
        'name: fe station\nmodules:\n'
        '  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], inertia: [9, 11, 13, 0, 0, 0]}\n'
        'appendages:\n  - name: beam\n    parent: hub\n    mount: {position: [1.0, 0, 0]}\n'
        f'    fe: {{format: matrices, mass: {rel["mass"]}, stiffness: {rel["stiffness"]}, '
        f'grids: {rel["grids"]}, boundary: 100, units: SI, mode_count: 4}}\n')
    first = load_model(model_file).appendages[0]
    ref = Cantilever(k, m, pts)
    assert np.allclose(first.frequencies_hz, ref.omega[:4] / (2 * np.pi), rtol=1e-9)
    assert first.nodes and first.nodes[-1].name == 'g110'
    # A stiffer FE file is picked up on reload: frequencies scale with sqrt(4) = 2.
    scipy.io.mmwrite(tmp_path / rel['stiffness'], sp.coo_matrix(4.0 * k), symmetry='symmetric')
    second = load_model(model_file).appendages[0]
    assert np.allclose(second.frequencies_hz, 2.0 * first.frequencies_hz, rtol=1e-9)
