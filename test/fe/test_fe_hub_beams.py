"""
A rigid hub with three cantilevered beams against a full finite-element model.

The reference is a free-free FE model of the same structure built here with
:mod:`fe_reference` (a 6-DOF rigid hub node carrying its mass matrix, each
beam's root node slaved rigidly to the hub, 3D Euler-Bernoulli elements with
consistent mass). From the same discretisation each beam's clamped-root modes,
participation factors, rigid mass properties and tip shapes are computed and
given to ``model_from_dict``. Modal synthesis is then a Rayleigh-Ritz
reduction of the FE model, so:

* every synthesized frequency is at or above the corresponding FE one;
* frequencies do not increase as cantilever modes are added (nested bases);
* with every cantilever mode kept the reduction is exact (to rounding).
"""

from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import solve_modes
from fe_reference import (beam_matrices, block_rotation, body_mass_matrix, Cantilever,
                          generalized_eigh, inertia_matrix, point_rigid_map, rpy_matrix)
import numpy as np
import pytest

# Aluminium-like beams (SI): distinct Iy, Iz so that the mount rotation matters.
PROPS = {'e_mod': 7.0e10, 'g_mod': 2.6e10, 'area': 2.0e-3, 'iy': 4.0e-7, 'iz': 9.0e-7,
         'j_torsion': 6.0e-7, 'rho': 2700.0}
HUB = {'mass': 60.0, 'center_of_mass': [0.1, -0.05, 0.08],
       'inertia': [9.0, 11.0, 13.0, 0.4, -0.3, 0.2]}
# (name, mount position in the hub frame, mount rpy, length): along x, along y with a rolled
# cross-section, and along a general rotated mount.
BEAMS = [('X', [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 4.0),
         ('Y', [0.0, 1.2, 0.2], [0.3, 0.0, np.pi / 2], 3.0),
         ('R', [-0.8, -0.5, 0.7], [0.4, -0.6, 2.3], 3.5)]
ELEMENTS = 8


def build():
    """Return (full FE K, M, the cantilevers with their mount rotations)."""
    beams = []
    for name, pos, rpy, length in BEAMS:
        rot = rpy_matrix(rpy)
        pts = np.asarray(pos) + np.outer(np.linspace(0.0, length, ELEMENTS + 1), rot[:, 0])
        k, m = beam_matrices(pts, rot[:, 1], PROPS)
        beams.append((name, pos, rpy, rot, pts, k, m, Cantilever(k, m, pts)))
    n_free = sum(b[5].shape[0] - 6 for b in beams)
    n = 6 + n_free
    kf = np.zeros((n, n))
    mf = np.zeros((n, n))
    mf[:6, :6] = body_mass_matrix(HUB['mass'], HUB['center_of_mass'],
                                  inertia_matrix(HUB['inertia']))
    start = 6
    for name, pos, rpy, rot, pts, k, m, _ in beams:
        nb = k.shape[0]
        # Beam DOF = G [hub; own free DOF]: the root node moves rigidly with the hub.
        g = np.zeros((nb, n))
        g[:6, :6] = point_rigid_map(pts[0], [0.0, 0.0, 0.0])
        g[6:, start:start + nb - 6] = np.eye(nb - 6)
        kf += g.T @ k @ g
        mf += g.T @ m @ g
        start += nb - 6
    return kf, mf, beams


def synthesized_model(beams, count):
    """Return the model dict of the hub with ``count`` cantilever modes per beam."""
    apps = []
    for name, pos, rpy, rot, pts, k, m, cant in beams:
        app = cant.appendage_data(rot, count)
        app.update(name=name, parent='Hub', mount={'position': list(pos), 'rpy': list(rpy)})
        apps.append(app)
    return {'name': 'hub and beams',
            'modules': [dict(name='Hub', **HUB)],
            'appendages': apps}


@pytest.fixture(scope='module')
def fe_model():
    """Return the full FE model and its free-free elastic frequencies (Hz) and modes."""
    kf, mf, beams = build()
    lam, vec = generalized_eigh(kf, mf)
    assert np.all(np.abs(lam[:6]) < 1e-6 * lam[6])       # six rigid-body modes
    return beams, np.sqrt(lam[6:]) / (2 * np.pi), vec[:, 6:]


COUNTS = [1, 2, 3, 5, 8, 13, 21, 6 * ELEMENTS]


@pytest.fixture(scope='module')
def synthesized(fe_model):
    """Return {modes per beam: ModalResult}."""
    beams = fe_model[0]
    return {c: solve_modes(model_from_dict(synthesized_model(beams, c)), method='dense')
            for c in COUNTS}


def test_rayleigh_ritz_upper_bound(fe_model, synthesized):
    fe = fe_model[1]
    for count, res in synthesized.items():
        f = res.frequencies_hz
        assert res.rigid_body_modes == 6
        assert len(f) == 3 * count
        assert np.all(f >= fe[:len(f)] * (1 - 1e-8)), count


def test_monotone_in_retained_modes(synthesized):
    prev = None
    for count in COUNTS:
        f = synthesized[count].frequencies_hz
        if prev is not None:
            assert np.all(f[:len(prev)] <= prev * (1 + 1e-8)), count
        prev = f


def test_converges_and_is_exact_with_all_modes(fe_model, synthesized):
    fe = fe_model[1]
    err = [np.max(synthesized[c].frequencies_hz[:3] / fe[:3] - 1) for c in COUNTS]
    # One mode per beam leaves a visible error (the hub is light); more modes shrink it.
    assert err[0] > 1e-4
    assert err[-3] < 1e-3 * err[0]
    np.testing.assert_allclose(synthesized[COUNTS[-1]].frequencies_hz, fe, rtol=1e-8)


def test_tip_motion_of_system_modes_matches_fe(fe_model, synthesized):
    # With every mode kept the system modes are the FE modes: rebuild the tip motion of
    # each beam from the hub motion (the primary's 6 DOF) and the modal amplitudes times
    # the tip node shapes given in the model file, and compare with the FE mode.
    beams, fe, vec = fe_model
    res = synthesized[COUNTS[-1]]
    system = res.system
    sep = np.diff(fe)
    for mode in range(8):
        if min(sep[mode - 1] if mode else np.inf, sep[mode]) < 1e-6 * fe[mode]:
            continue                                    # repeated frequency: shape not unique
        u = res.shapes[:, mode]
        v = vec[:, mode]
        hub = u[:6]
        tips_syn, tips_fe = [], []
        start = 6
        for j, (name, pos, rpy, rot, pts, k, m, cant) in enumerate(beams):
            app = system.station.appendages[j]
            amp = u[system.components[1 + j].dofs]
            tip = point_rigid_map(pts[-1], [0, 0, 0]) @ hub
            tip += block_rotation(rot) @ (app.nodes[0].shapes.T @ amp)
            tips_syn.append(tip)
            nb = k.shape[0] - 6
            tips_fe.append(v[start + nb - 6:start + nb])
            start += nb
        a, b = np.concatenate(tips_syn), np.concatenate(tips_fe)
        sign = np.sign(a @ b)
        np.testing.assert_allclose(a, sign * b, atol=1e-7 * np.abs(b).max())


def cantilever_families(cant, rot):
    """Split a straight beam's cantilever modes by the local DOF that carries them."""
    n = cant.phi.shape[0] // 6
    local = np.kron(np.eye(n), block_rotation(rot).T) @ cant.phi
    energy = (local.reshape(n, 6, -1) ** 2).sum(axis=0)      # (6 local DOF, modes)
    # families: axial u, bending v (with rz), bending w (with ry), torsion rx
    keys = {'axial': [0], 'bend_y': [1, 5], 'bend_z': [2, 4], 'torsion': [3]}
    score = {f: energy[idx].sum(axis=0) for f, idx in keys.items()}
    total = energy.sum(axis=0)
    fam = {}
    for f, s in score.items():
        fam[f] = np.flatnonzero(s > 0.999 * total)
    assert sum(len(v) for v in fam.values()) == cant.phi.shape[1]
    return fam


def test_beam_cantilever_roots_and_effective_mass():
    # Euler-Bernoulli cantilever: omega_n = (beta_n L)^2 sqrt(EI / (rho A L^4)); effective
    # mass fractions of the bending modes 0.6131, 0.1883, 0.0647, 0.0331 (benchmarks.md);
    # torsion omega_n = (2n - 1) pi / 2 sqrt(G J / (rho Ip L^2)). Consistent mass gives
    # upper bounds.
    name, pos, rpy, length = BEAMS[2]
    rot = rpy_matrix(rpy)
    pts = np.asarray(pos) + np.outer(np.linspace(0.0, length, 21), rot[:, 0])
    k, m = beam_matrices(pts, rot[:, 1], PROPS)
    cant = Cantilever(k, m, pts)
    fam = cantilever_families(cant, rot)
    beta = np.array([1.875104, 4.694091, 7.854757, 10.995541])
    rho_a = PROPS['rho'] * PROPS['area']
    mass = rho_a * length
    part = cant.participation_global @ block_rotation(rot)       # appendage axes
    for family, inertia, axis in (('bend_z', PROPS['iy'], 2), ('bend_y', PROPS['iz'], 1)):
        idx = fam[family][:4]
        exact = beta ** 2 * np.sqrt(PROPS['e_mod'] * inertia / (rho_a * length ** 4))
        w = cant.omega[idx]
        np.testing.assert_allclose(w, exact, rtol=2e-4)
        assert np.all(w >= exact * (1 - 1e-6))
        np.testing.assert_allclose(part[idx, axis] ** 2 / mass, [0.6131, 0.1883, 0.0647, 0.0331],
                                   atol=2e-4)
    ip = PROPS['iy'] + PROPS['iz']
    n = np.arange(1, 3)
    exact = (2 * n - 1) * np.pi / 2 * np.sqrt(PROPS['g_mod'] * PROPS['j_torsion'] /
                                              (PROPS['rho'] * ip * length ** 2))
    w = cant.omega[fam['torsion'][:2]]
    np.testing.assert_allclose(w, exact, rtol=3e-3)
    assert np.all(w >= exact)
    # Rigid mass properties of the whole beam about the mount, appendage axes.
    app = cant.appendage_data(rot, 4)
    np.testing.assert_allclose(app['mass'], mass, rtol=1e-12)
    np.testing.assert_allclose(app['center_of_mass'], [length / 2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(app['inertia'][:3], [PROPS['rho'] * ip * length,
                                                    mass * length ** 2 / 3,
                                                    mass * length ** 2 / 3], rtol=1e-10)


def pinned_beam(elements=20):
    """
    Return (model dict, direct FE in-plane omegas) of the DETC2007-35511 pinned beam.

    A beam of rho A = 2.82 kg/m, EI = 5.974^2 rho A N m^2, L = 3.372 m, tip mass
    5.18 times the beam mass, pinned about z at its root (benchmarks.md). In the
    model the pin is a light rigid module on an interface with no stiffness
    about z, on a very heavy primary; the beam is its appendage, described by
    its in-plane cantilever modes (with the tip mass) from the FE model.
    """
    rho_a, length = 2.82, 3.372
    ei = 5.974 ** 2 * rho_a
    tip = 5.18 * rho_a * length
    # Out-of-plane, axial and torsion properties only keep the mode families apart.
    props = {'e_mod': ei, 'g_mod': 0.37 * ei, 'area': 1.0, 'iy': 3.7, 'iz': 1.0,
             'j_torsion': 1.0, 'rho': rho_a, 'ip': 1e-2}
    pts = np.outer(np.linspace(0.0, length, elements + 1), [1.0, 0.0, 0.0])
    k, m = beam_matrices(pts, [0.0, 1.0, 0.0], props, tip_mass=tip)
    cant = Cantilever(k, m, pts)
    keep = cantilever_families(cant, np.eye(3))['bend_y'][:8]
    app = cant.appendage_data(np.eye(3), cant.phi.shape[1])
    for key in ('frequencies_hz', 'participation'):
        app['modes'][key] = [app['modes'][key][i] for i in keep]
    app['nodes'][0]['shapes'] = [app['nodes'][0]['shapes'][i] for i in keep]
    app.update(name='Beam', parent='Pin', mount={'position': [0.0, 0.0, 0.0]})
    big = 1e8
    data = {'name': 'pinned beam', 'modules': [
        {'name': 'Base', 'mass': big, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': [big, big, big, 0.0, 0.0, 0.0]},
        {'name': 'Pin', 'parent': 'Base', 'mass': 1e-3, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': [1e-6, 1e-6, 1e-6, 0.0, 0.0, 0.0],
         'interface': {'position': [2.0, 0.0, 0.0], 'stiffness': [1e9] * 5 + [0.0]}}],
        'appendages': [app]}
    # Direct FE: root translations and rx, ry held, rz free; keep the in-plane modes.
    free = np.r_[5, np.arange(6, k.shape[0])]
    lam, vec = generalized_eigh(k[np.ix_(free, free)], m[np.ix_(free, free)])
    nodes = vec[1:].reshape(elements, 6, -1)
    inplane = (nodes[:, [1, 5]] ** 2).sum(axis=(0, 1)) + vec[0] ** 2
    total = (nodes ** 2).sum(axis=(0, 1)) + vec[0] ** 2
    sel = np.flatnonzero(inplane > 0.999 * total)
    return data, np.sqrt(np.abs(lam[sel]))


@pytest.mark.parametrize('method', ['dense', 'sparse'])
def test_pinned_beam_with_tip_mass(method):
    data, direct = pinned_beam()
    res = solve_modes(model_from_dict(data), count=4, method=method)
    assert res.rigid_body_modes == 7             # 6 free-body modes + the pin rotation
    assert direct[0] < 1e-3                      # the direct FE pinned beam swings freely
    omega = res.omega_rad_s
    # Published (MacLean, Huynh and Quiocho 2007): 5.28, 20.9, 46.7, 83.4 rad/s.
    np.testing.assert_allclose(omega, [5.28, 20.9, 46.7, 83.4], rtol=0.02)
    # Against the directly pinned FE beam: a Ritz upper bound, close with 8 modes kept.
    assert np.all(omega >= direct[1:5] * (1 - 1e-7))
    np.testing.assert_allclose(omega, direct[1:5], rtol=5e-4)


# ----------------------------------------------------------------------------- beam key

def beam_fe(length, rho_a, ei_out, ei_in, ea, tip_mass, tip_inertia, elements):
    """Return the FE cantilever of a uniform beam along x with rigid torsion (twist held)."""
    props = {'e_mod': 1.0, 'g_mod': 1.0, 'area': ea, 'iy': ei_out, 'iz': ei_in,
             'j_torsion': 1.0, 'rho': rho_a / ea, 'ip': 1e-12 * ea}
    pts = np.outer(np.linspace(0.0, length, elements + 1), [1.0, 0.0, 0.0])
    k, m = beam_matrices(pts, [0.0, 1.0, 0.0], props, tip_mass=tip_mass)
    m[-3:, -3:] += np.diag(tip_inertia)
    return Cantilever(k, m, pts, held=np.arange(9, k.shape[0], 6))


def test_beam_key_matches_the_fe_cantilever():
    # The package's `beam:` idealisation (discus_ros.core.model.beam) against this FE code: same
    # elements, so the same numbers to rounding. Torsion is left rigid (no GJ) there.
    length, rho_a, ei_out, ei_in, ea = 6.0, 3.0, 4.0e4, 9.0e4, 3.0e7
    tip_mass, tip_inertia = 7.0, [0.02, 0.03, 0.04]
    beam = {'length': length, 'mass_per_length': rho_a, 'EI_out_of_plane': ei_out,
            'EI_in_plane': ei_in, 'EA': ea, 'tip_mass': tip_mass, 'tip_inertia': tip_inertia,
            'elements': 12, 'mode_count': 10}
    data = {'name': 'beam key', 'modules': [dict(name='Hub', **HUB)],
            'appendages': [{'name': 'B', 'parent': 'Hub', 'mount': {'position': [1, 0, 0]},
                            'beam': beam}]}
    app = model_from_dict(data).appendages[0]
    cant = beam_fe(length, rho_a, ei_out, ei_in, ea, tip_mass, tip_inertia, 12)
    idx = np.arange(10)
    np.testing.assert_allclose(2 * np.pi * app.frequencies_hz, cant.omega[idx], rtol=1e-9)
    part = cant.participation_global[idx]
    sign = np.sign(np.sum(part * app.participation, axis=1))
    np.testing.assert_allclose(app.participation, sign[:, None] * part, rtol=0,
                               atol=1e-9 * np.abs(part).max())
    m6 = cant.mass_matrix_global
    assert app.mass == pytest.approx(rho_a * length + tip_mass, rel=1e-12)
    np.testing.assert_allclose(app.mass_matrix[:, :3], m6[:, :3], atol=1e-9)
    np.testing.assert_allclose(app.inertia[1:, 1:], m6[4:, 4:], rtol=1e-9)
    assert app.inertia[0, 0] == pytest.approx(tip_inertia[0], rel=1e-6)


def test_pinned_beam_benchmark_with_the_beam_key():
    data, direct = pinned_beam()
    rho_a, length = 2.82, 3.372
    data['appendages'][0] = {
        'name': 'Beam', 'parent': 'Pin', 'mount': {'position': [0.0, 0.0, 0.0]},
        'beam': {'length': length, 'mass_per_length': rho_a,
                 'EI_in_plane': 5.974 ** 2 * rho_a, 'tip_mass': 5.18 * rho_a * length,
                 'tip_inertia': [1e-6, 1e-6, 1e-6], 'elements': 20, 'mode_count': 8}}
    res = solve_modes(model_from_dict(data), count=4)
    assert res.rigid_body_modes == 7
    np.testing.assert_allclose(res.omega_rad_s, [5.28, 20.9, 46.7, 83.4], rtol=0.02)
    np.testing.assert_allclose(res.omega_rad_s, direct[1:5], rtol=5e-4)
