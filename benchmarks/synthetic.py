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

import copy

from discus_ros.core.frames import rigid_mass_matrix
import numpy as np


def _rigid(rng, mass, length):
    com = [length / 2, 0.0, 0.0]
    ixx = mass * rng.uniform(1.0, 4.0)
    iyy = izz = mass * length ** 2 / 3 + ixx / 2
    return com, [ixx, iyy, izz, 0.0, 0.0, 0.0]


def _add_random_modules(rng, modules, n_modules, max_depth):
    """Append modules M1..M{n-1} in a random tree of at most ``max_depth`` below M0."""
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


def synthetic_station(dof, modes_per_appendage=24, max_depth=5, seed=1, n_modules=None):
    """
    Return model data (a dict in the model format) of about ``dof`` DOF.

    ``n_modules`` defaults to one per 200 DOF. Every appendage has its own copy of its
    data (a file written from it has no YAML aliases, as a hand-written one).
    """
    rng = np.random.default_rng(seed)
    if n_modules is None:
        n_modules = max(2, int(round(dof / 200)))
    n_app = max(1, int(round((dof - 6 * n_modules) / modes_per_appendage)))
    modules = [{'name': 'M0', 'mass': 50000.0, 'center_of_mass': [5.0, 0.0, 0.0],
                'inertia': [4.0e5, 2.0e6, 2.0e6, 0.0, 0.0, 0.0], 'longitudinal_axis': 'x'}]
    _add_random_modules(rng, modules, n_modules, max_depth)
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
        app.update(copy.deepcopy(family))
        appendages.append(app)
    return {'name': f'Synthetic station ({dof} DOF)', 'modules': modules,
            'appendages': appendages}


def beam_appendage(mode_count=32, length=12.0, seed=2):
    """
    Return the explicit fields of a beam appendage (mass, inertia, ``modes``) with its modes.

    A uniform cantilever (:func:`discus_ros.core.model.beam.expand_beam`) with different bending
    stiffnesses in and out of plane, torsion and axial stiffness, ``mode_count`` modes.
    """
    from discus_ros.core.model import expand_beam
    rng = np.random.default_rng(seed)
    beam = {'length': length, 'mass_per_length': float(rng.uniform(5.0, 15.0)),
            'EI_out_of_plane': float(rng.uniform(2e4, 5e4)),
            'EI_in_plane': float(rng.uniform(2e5, 5e5)), 'GJ': float(rng.uniform(1e4, 3e4)),
            'EA': float(rng.uniform(1e7, 3e7)), 'mass_moments_per_length': [0.2, 0.3],
            'elements': 24, 'mode_count': mode_count}

    def error(field, message):
        return ValueError(f'{field}: {message}')

    out = expand_beam({'beam': beam}, error)
    out.pop('nodes', None)
    return out


def clustered_station(n_modules=40, n_appendages=600, modes_per_appendage=32,
                      identical_modules=False, seed=1):
    """
    Return model data of a station whose spectrum is clustered (identical components).

    Every appendage is the same beam (:func:`beam_appendage`): each of its cantilever
    frequencies is shared by all ``n_appendages`` copies, so the lowest system modes lie in
    a cluster of about ``n_appendages`` near-equal (many exactly equal) frequencies. The
    appendages are spread over the modules in turn, at random mounts.

    With ``identical_modules`` the modules are identical bays (same mass, interface pose and
    stiffness) in arms of at most five bays around the primary, the arms turned about the
    x axis by equal angles (a cyclic symmetry: repeated module frequencies as well), and each
    bay carries its appendages at the same mounts.
    """
    rng = np.random.default_rng(seed)
    modules = [{'name': 'M0', 'mass': 80000.0, 'center_of_mass': [5.0, 0.0, 0.0],
                'inertia': [6.0e5, 3.0e6, 3.0e6, 0.0, 0.0, 0.0], 'longitudinal_axis': 'x'}]
    if identical_modules:
        bay_com, bay_inertia = _rigid(rng, 6000.0, 6.0)
        arms = max(1, -(-(n_modules - 1) // 5))
        for i in range(1, n_modules):
            arm, place = (i - 1) % arms, (i - 1) // arms
            parent = 'M0' if place == 0 else f'M{i - arms}'
            if place == 0:
                angle = 2.0 * np.pi * arm / arms
                if angle > np.pi:
                    angle -= 2.0 * np.pi
                pose = {'position': [10.0, 0.0, 0.0], 'rpy': [float(angle), 0.0, 0.0]}
            else:
                pose = {'position': [6.0, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.0]}
            modules.append({'name': f'M{i}', 'parent': parent, 'group': 'Bays', 'mass': 6000.0,
                            'center_of_mass': list(bay_com), 'inertia': list(bay_inertia),
                            'interface': dict(pose, stiffness=[2e8, 2e8, 4e8, 5e8, 5e8, 2e8])})
    else:
        _add_random_modules(rng, modules, n_modules, 5)
    beam = beam_appendage(modes_per_appendage)
    per_module = -(-n_appendages // n_modules)
    mounts = [{'position': [float(x) for x in rng.uniform(-4, 4, 3)],
               'rpy': [float(x) for x in rng.uniform(-np.pi, np.pi, 3)]}
              for _ in range(per_module)]
    appendages = []
    for j in range(n_appendages):
        module, slot = j % n_modules, j // n_modules
        mount = mounts[slot] if identical_modules else {
            'position': [float(x) for x in rng.uniform(-4, 4, 3)],
            'rpy': [float(x) for x in rng.uniform(-np.pi, np.pi, 3)]}
        app = {'name': f'A{j}', 'group': 'Arrays', 'parent': f'M{module}',
               'mount': copy.deepcopy(mount)}
        app.update(copy.deepcopy(beam))
        appendages.append(app)
    kind = 'identical modules' if identical_modules else 'identical appendages'
    return {'name': f'Clustered station ({kind})', 'modules': modules,
            'appendages': appendages}
