r"""
Synthetic stations of any size, for benchmarks and solver cross-checks.

A station of about ``dof`` DOF: a random tree of rigid modules (depth at most
``max_depth``) carrying appendages of ``modes_per_appendage`` modes each. Half
of the appendages come in identical families (as real stations have identical
solar arrays), so the spectrum has exact multiplicities. Participation factors
are physical by construction: with :math:`C C^T = M_6` (Cholesky of the
appendage's rigid mass matrix about the mount), row *n* is
:math:`\sqrt{f_n}\, e_n^T C^T` with unit vectors :math:`e_n` and
:math:`\\sum f_n \\le 0.9`, so the residual mass is positive definite.
"""

from discus_ros.core.frames import rigid_mass_matrix
import numpy as np


def _rigid(rng, mass, length):
    com = [length / 2, 0.0, 0.0]
    ixx = mass * rng.uniform(1.0, 4.0)
    iyy = izz = mass * length ** 2 / 3 + ixx / 2
    return com, [ixx, iyy, izz, 0.0, 0.0, 0.0]


def physical_participation(rng, m6, count):
    """
    Return ``count`` participation rows with a positive definite residual mass.

    Row *n* is ``sqrt(f_n) e_n^T C^T`` with ``C C^T = m6``, unit vectors ``e_n``
    and fractions ``f_n`` summing to 0.9 (see the module docstring).
    """
    chol = np.linalg.cholesky(m6)
    frac = rng.dirichlet(np.ones(count)) * 0.9
    dirs = rng.standard_normal((count, 6))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    return (np.sqrt(frac)[:, None] * dirs) @ chol.T


def synthetic_station(dof, modes_per_appendage=24, max_depth=5, seed=1):
    """Return model data (a dict in the model format) of about ``dof`` DOF."""
    rng = np.random.default_rng(seed)
    n_modules = max(2, int(round(dof / 200)))
    n_app = max(1, int(round((dof - 6 * n_modules) / modes_per_appendage)))
    modules = [{'name': 'M0', 'mass': 50000.0, 'center_of_mass': [5.0, 0.0, 0.0],
                'inertia': [4.0e5, 2.0e6, 2.0e6, 0.0, 0.0, 0.0], 'longitudinal_axis': 'x'}]
    depth = [0]
    for i in range(1, n_modules):
        candidates = [j for j in range(i) if depth[j] < max_depth]
        p = int(rng.choice(candidates))
        depth.append(depth[p] + 1)
        mass = float(rng.uniform(2000, 10000))
        com, inertia = _rigid(rng, mass, 6.0)
        k_t = float(rng.uniform(5e7, 5e8))
        k_r = float(rng.uniform(1e8, 1e9))
        modules.append({
            'name': f'M{i}', 'parent': f'M{p}', 'mass': mass, 'center_of_mass': com,
            'inertia': inertia,
            'interface': {'position': [float(x) for x in rng.uniform(-5, 5, 3)],
                          'rpy': [float(x) for x in rng.uniform(-np.pi, np.pi, 3)],
                          'stiffness': [k_t, k_t, 2 * k_t, k_r, k_r, 0.5 * k_r]}})
    appendages = []
    family = None
    for j in range(n_app):
        identical = j % 2 == 1 and family is not None
        if not identical:
            mass = float(rng.uniform(50, 800))
            length = float(rng.uniform(5, 20))
            com, inertia = _rigid(rng, mass, length)
            m6 = rigid_mass_matrix(mass, np.array(com), np.array(
                [[inertia[0], 0, 0], [0, inertia[1], 0], [0, 0, inertia[2]]]))
            part = physical_participation(rng, m6, modes_per_appendage)
            freqs = np.sort(rng.uniform(0.1, 8.0, modes_per_appendage))
            family = {'mass': mass, 'center_of_mass': com, 'inertia': inertia,
                      'modes': {'frequencies_hz': freqs.tolist(),
                                'participation': part.tolist()}}
        module = int(rng.integers(0, n_modules))
        app = {'name': f'A{j}', 'group': f'Family {j // 2}', 'parent': f'M{module}',
               'mount': {'position': [float(x) for x in rng.uniform(-4, 4, 3)],
                         'rpy': [float(x) for x in rng.uniform(-np.pi, np.pi, 3)]}}
        app.update(family)
        appendages.append(app)
    return {'name': f'Synthetic station ({dof} DOF)', 'modules': modules,
            'appendages': appendages}
