"""
Trees of rigid modules with rotated interfaces and full 6x6 stiffness.

The reference is :class:`fe_reference.AbsoluteStation`, an assembly written
from first principles in inertial coordinates (each body 6 DOF in inertial
axes, each spring B^T K B between the two bodies' motions at the interface
point), independent of discus_ros.core.modes.assembly.
"""

from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import assemble, solve_modes
from fe_reference import (AbsoluteStation, block_rotation, point_rigid_map, random_body,
                          random_spd)
import numpy as np
import pytest


def three_module_tree(seed, shape):
    """Return a model of three rigid modules: 'chain' A-B-C or 'branch' A-B, A-C."""
    rng = np.random.default_rng(seed)
    parents = {'chain': ['A', 'B'], 'branch': ['A', 'A']}[shape]
    mods = [dict(name='A', **random_body(rng, 5000.0))]
    for name, parent, mass in zip(('B', 'C'), parents, (1500.0, 700.0)):
        mods.append(dict(name=name, parent=parent, **random_body(rng, mass), interface={
            'position': rng.uniform(-3.0, 3.0, 3).tolist(),
            'rpy': rng.uniform(-2.5, 2.5, 3).tolist(),
            'stiffness': random_spd(rng, 1e6, 5e5)}))
    return {'name': f'tree {shape}', 'modules': mods}


def paper_to_absolute(data, ref):
    """
    Return G with w = G q: inertial motions w from the paper's coordinates q.

    Written from the kinematics: child b on parent a moves by
    theta_b = theta_a + R_b dtheta and d_b = d_a + theta_a x (o_b - o_a) + R_b du,
    (du, dtheta) being b's relative coordinates in b's axes.
    """
    mods = data['modules']
    order = [m['name'] for m in mods if m.get('parent') is None]
    order += [m['name'] for m in mods if m.get('parent') is not None]
    col = {n: i for i, n in enumerate(order)}           # paper order: primary first
    row = {m['name']: i for i, m in enumerate(mods)}     # reference order: file order
    n_modal = sum(len(a['modes']['frequencies_hz']) for a in data.get('appendages') or [])
    n = 6 * len(mods) + n_modal
    g_rows = {}

    def rows(name):
        if name not in g_rows:
            mod = next(m for m in mods if m['name'] == name)
            out = np.zeros((6, n))
            if mod.get('parent') is not None:
                p = mod['parent']
                out += point_rigid_map(ref.origin[name], ref.origin[p]) @ rows(p)
                out[:, 6 * col[name]:6 * col[name] + 6] = block_rotation(ref.rotation[name])
            else:
                out[:, 6 * col[name]:6 * col[name] + 6] = np.eye(6)
            g_rows[name] = out
        return g_rows[name]

    g = np.zeros((n, n))
    for name in order:
        g[6 * row[name]:6 * row[name] + 6] = rows(name)
    g[6 * len(mods):, 6 * len(mods):] = np.eye(n_modal)
    return g


@pytest.mark.parametrize('shape', ['chain', 'branch'])
@pytest.mark.parametrize('seed', [1, 2, 3])
def test_frequencies_match_absolute_assembly(seed, shape):
    data = three_module_tree(seed, shape)
    ref = AbsoluteStation(data)
    res = solve_modes(model_from_dict(data))
    assert res.rigid_body_modes == 6
    np.testing.assert_allclose(res.frequencies_hz, ref.frequencies_hz(), rtol=1e-9)


@pytest.mark.parametrize('shape', ['chain', 'branch'])
def test_matrices_are_the_congruence_of_the_absolute_ones(shape):
    data = three_module_tree(7, shape)
    ref = AbsoluteStation(data)
    system = assemble(model_from_dict(data))
    g = paper_to_absolute(data, ref)
    m, k = system.mass.toarray(), system.stiffness.toarray()
    np.testing.assert_allclose(m, g.T @ ref.mass @ g, rtol=0, atol=1e-9 * np.abs(m).max())
    np.testing.assert_allclose(k, g.T @ ref.stiffness @ g, rtol=0, atol=1e-9 * np.abs(k).max())
    # The paper's K is block diagonal: zero for the primary, the interface matrices given.
    kin = np.zeros_like(k)
    for i, mod in enumerate(data['modules'][1:], start=1):
        kin[6 * i:6 * i + 6, 6 * i:6 * i + 6] = mod['interface']['stiffness']
    np.testing.assert_allclose(k, kin, rtol=0, atol=1e-12 * np.abs(k).max())


@pytest.mark.parametrize('shape', ['chain', 'branch'])
def test_shapes_are_mass_normalised_and_symmetric_matrices(shape):
    system = assemble(model_from_dict(three_module_tree(11, shape)))
    m, k = system.mass.toarray(), system.stiffness.toarray()
    assert np.array_equal(m, m.T)
    assert np.array_equal(k, k.T)
    res = solve_modes(system)
    phi = res.shapes
    w2 = (2 * np.pi * res.frequencies_hz) ** 2
    np.testing.assert_allclose(phi.T @ m @ phi, np.eye(phi.shape[1]), atol=1e-9)
    np.testing.assert_allclose(phi.T @ k @ phi, np.diag(w2), atol=1e-9 * w2.max())
    # Rigid-body and elastic shapes are M-orthogonal to each other.
    r = res.rigid_body_shapes
    assert np.max(np.abs(r.T @ m @ phi)) < 1e-9


def test_deep_tree_with_appendages_on_secondary_modules():
    # Four levels of modules and appendages on secondary modules with rotated mounts.
    rng = np.random.default_rng(5)
    data = three_module_tree(5, 'chain')
    data['modules'].append(dict(name='D', parent='C', **random_body(rng, 300.0), interface={
        'position': [0.5, -1.0, 2.0], 'rpy': [1.1, -0.4, 2.7],
        'stiffness': random_spd(rng, 3e5, 1e5)}))
    apps = []
    for name, parent, rpy in (('P', 'A', [0.0, 0.0, 0.0]), ('Q', 'C', [0.4, 1.0, -2.0]),
                              ('S', 'D', [-1.3, 0.2, 0.6])):
        nm = 3
        freqs = np.sort(rng.uniform(0.2, 3.0, nm))
        # Small participation so that the residual mass stays positive definite.
        part = 0.2 * rng.standard_normal((nm, 6))
        apps.append({'name': name, 'parent': parent,
                     'mount': {'position': rng.uniform(-1, 1, 3).tolist(), 'rpy': rpy},
                     'mass': 20.0, 'center_of_mass': [3.0, 0.0, 0.0],
                     'inertia': [2.0, 200.0, 200.0, 0.0, 0.0, 0.0],
                     'modes': {'frequencies_hz': freqs.tolist(),
                               'modal_masses': rng.uniform(0.5, 2.0, nm).tolist(),
                               'participation': part.tolist()}})
    data['appendages'] = apps
    ref = AbsoluteStation(data)
    res = solve_modes(model_from_dict(data))
    np.testing.assert_allclose(res.frequencies_hz, ref.frequencies_hz(), rtol=1e-9)
    system = res.system
    g = paper_to_absolute(data, ref)
    m = system.mass.toarray()
    np.testing.assert_allclose(m, g.T @ ref.mass @ g, rtol=0, atol=1e-9 * np.abs(m).max())


def test_component_energies_add_up():
    # Sum over components of x^T M_c x and x^T K_c x equals x^T M x and x^T K x.
    data = three_module_tree(3, 'branch')
    system = assemble(model_from_dict(data))
    x = np.random.default_rng(0).standard_normal((system.dof, 4))
    kin, strain = system.component_energies(x)
    m, k = system.mass.toarray(), system.stiffness.toarray()
    np.testing.assert_allclose(kin.sum(axis=0), np.einsum('ik,ij,jk->k', x, m, x), rtol=1e-10)
    np.testing.assert_allclose(strain.sum(axis=0), np.einsum('ik,ij,jk->k', x, k, x),
                               rtol=1e-10)
