r"""
Independent reference models for the discus_ros tests (no discus_ros import).

Everything here is written from the textbook, not from discus_ros, so that the
tests compare the package with a separate implementation:

* 3D Euler-Bernoulli frame elements (no shear deformation), 12 DOF per
  element, node DOF order ``[u, v, w, rx, ry, rz]``; stiffness and consistent
  mass from Przemieniecki, *Theory of Matrix Structural Analysis*, ch. 5 and
  11. The element's local x axis runs from node 1 to node 2; bending in the
  local x-y plane uses ``Iz``, bending in the x-z plane ``Iy`` (with
  :math:`r_y = -dw/dx`, hence the sign pattern of that plane).
* rigid-body kinematics in inertial axes: a small motion ``[d; theta]`` of a
  body at reference point ``o`` moves a point ``r`` by
  :math:`d + \theta \times (r - o)`.
* an absolute-coordinate assembly of a station model dict: each rigid module
  has 6 DOF (translation of its frame origin and small rotation, both in
  *inertial* axes), every interface spring is :math:`B^T K B` with B the
  child-minus-parent relative motion at the interface point in the child's
  axes, and each appendage adds its modal amplitudes coupled to the inertial
  motion of its mount.
"""

import numpy as np
import scipy.linalg as sla


# ----------------------------------------------------------------------------- small helpers

def cross_matrix(v):
    """Return [v]x, the matrix of the cross product v x (.)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_x(a):
    """Return the rotation matrix about x by angle a (rad)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    """Return the rotation matrix about y by angle a (rad)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    """Return the rotation matrix about z by angle a (rad)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_matrix(rpy):
    """Return the URDF rotation of fixed-axis roll, pitch, yaw: Rz(y) Ry(p) Rx(r)."""
    return rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])


def matrix_rpy(rot):
    """Return roll, pitch, yaw of a rotation matrix (inverse of :func:`rpy_matrix`)."""
    pitch = -np.arcsin(np.clip(rot[2, 0], -1.0, 1.0))
    roll = np.arctan2(rot[2, 1], rot[2, 2])
    yaw = np.arctan2(rot[1, 0], rot[0, 0])
    return [float(roll), float(pitch), float(yaw)]


def inertia_matrix(c):
    """Return the tensor of [ixx, iyy, izz, ixy, ixz, iyz] (URDF tensor components)."""
    ixx, iyy, izz, ixy, ixz, iyz = c
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def inertia_components(t):
    """Return [ixx, iyy, izz, ixy, ixz, iyz] of a 3x3 inertia tensor."""
    return [float(t[0, 0]), float(t[1, 1]), float(t[2, 2]),
            float(t[0, 1]), float(t[0, 2]), float(t[1, 2])]


def body_mass_matrix(mass, com, inertia_o):
    """
    Return the 6x6 mass matrix of a rigid body for motion [d; theta] of a point o.

    ``com`` is the centre of mass relative to o and ``inertia_o`` the inertia
    tensor about o, all in the axes in which [d; theta] are expressed. The
    velocity of a mass point at o + r is d' + theta' x r, so
    T = 1/2 (m d'.d' + 2 m d'.(theta' x c) + theta'.I_o theta').
    """
    c = np.asarray(com, dtype=float)
    m6 = np.zeros((6, 6))
    m6[:3, :3] = mass * np.eye(3)
    # d . (theta x c) = d . (-[c]x theta)
    m6[:3, 3:] = -mass * cross_matrix(c)
    m6[3:, :3] = m6[:3, 3:].T
    m6[3:, 3:] = inertia_o
    return m6


def point_rigid_map(r, o):
    """Return the 6x6 map of a body motion [d; theta] at o to the motion of point r."""
    s = np.eye(6)
    # d + theta x (r - o) = d - [(r - o)]x theta
    s[:3, 3:] = -cross_matrix(np.asarray(r, dtype=float) - np.asarray(o, dtype=float))
    return s


def block_rotation(rot):
    """Return diag(R, R) (6x6)."""
    out = np.zeros((6, 6))
    out[:3, :3] = rot
    out[3:, 3:] = rot
    return out


def generalized_eigh(k, m):
    """Return eigenvalues and M-normalised vectors of K u = lambda M u (dense)."""
    lam, vec = sla.eigh(0.5 * (k + k.T), 0.5 * (m + m.T))
    return lam, vec


# ----------------------------------------------------------------------------- frame elements

def frame_element_local(length, e_mod, g_mod, area, iy, iz, j_torsion, rho, ip=None):
    """
    Return the local stiffness and consistent mass (12x12) of a 3D Euler-Bernoulli beam.

    Parameters are SI: length (m), Young's and shear moduli (Pa), area (m^2),
    second moments Iy, Iz (m^4), torsion constant J (m^4), density (kg/m^3),
    polar moment Ip (m^4, default Iy + Iz) for the torsional inertia.
    """
    L = length
    ip = iy + iz if ip is None else ip
    k = np.zeros((12, 12))
    m = np.zeros((12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    bar_m = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    # axial u1, u2 and torsion rx1, rx2
    for idx, kval, mval in (((0, 6), e_mod * area / L, rho * area * L),
                            ((3, 9), g_mod * j_torsion / L, rho * ip * L)):
        ix = np.ix_(idx, idx)
        k[ix] += kval * bar
        m[ix] += mval * bar_m
    # bending in the x-y plane: v1, rz1, v2, rz2 (rz = dv/dx)
    kb = np.array([[12.0, 6 * L, -12.0, 6 * L],
                   [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                   [-12.0, -6 * L, 12.0, -6 * L],
                   [6 * L, 2 * L * L, -6 * L, 4 * L * L]]) / L ** 3
    mb = np.array([[156.0, 22 * L, 54.0, -13 * L],
                   [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                   [54.0, 13 * L, 156.0, -22 * L],
                   [-13 * L, -3 * L * L, -22 * L, 4 * L * L]]) * (rho * area * L / 420.0)
    ix = np.ix_((1, 5, 7, 11), (1, 5, 7, 11))
    k[ix] += e_mod * iz * kb
    m[ix] += mb
    # bending in the x-z plane: w1, ry1, w2, ry2 (ry = -dw/dx flips the coupling signs)
    flip = np.diag([1.0, -1.0, 1.0, -1.0])
    ix = np.ix_((2, 4, 8, 10), (2, 4, 8, 10))
    k[ix] += e_mod * iy * (flip @ kb @ flip)
    m[ix] += flip @ mb @ flip
    return k, m


def beam_matrices(points, y_ref, props, tip_mass=0.0):
    """
    Assemble a straight or curved chain of frame elements in global axes.

    Parameters
    ----------
    points : array (n+1, 3)
        Node positions (global), root first.
    y_ref : array (3,)
        Direction of every element's local y axis (made normal to the element).
    props : dict
        ``e_mod, g_mod, area, iy, iz, j_torsion, rho`` (and optional ``ip``).
    tip_mass : float
        Point mass (kg) lumped on the translations of the last node.

    Returns
    -------
    k, m : ndarray (6(n+1), 6(n+1))
        Stiffness and mass in global axes, node-major DOF order.

    """
    points = np.asarray(points, dtype=float)
    nn = len(points)
    k = np.zeros((6 * nn, 6 * nn))
    m = np.zeros((6 * nn, 6 * nn))
    for e in range(nn - 1):
        d = points[e + 1] - points[e]
        length = np.linalg.norm(d)
        ex = d / length
        ey = np.asarray(y_ref, dtype=float) - np.dot(y_ref, ex) * ex
        ey /= np.linalg.norm(ey)
        ez = np.cross(ex, ey)
        lam = np.vstack([ex, ey, ez])           # rows: local axes in global coordinates
        t = np.kron(np.eye(4), lam)             # local = t @ global
        kl, ml = frame_element_local(length, **props)
        idx = np.arange(6 * e, 6 * e + 12)
        k[np.ix_(idx, idx)] += t.T @ kl @ t
        m[np.ix_(idx, idx)] += t.T @ ml @ t
    for i in range(3):
        m[6 * (nn - 1) + i, 6 * (nn - 1) + i] += tip_mass
    return 0.5 * (k + k.T), 0.5 * (m + m.T)


def rigid_modes(points, about):
    """Return S (6n x 6): node motions of the rigid motion [d; theta] about ``about``."""
    return np.vstack([point_rigid_map(p, about) for p in points])


class Cantilever:
    """
    Clamped-root modes of a beam model and the data an FE code reports for them.

    Parameters
    ----------
    k, m : ndarray
        Beam stiffness and mass in global axes (root node first, node-major).
    points : array (n+1, 3)
        Node positions (global); the root node is points[0], the mount point.
    held : array of int, optional
        Further DOF (global indices) held at zero, e.g. to make a deformation rigid.

    Attributes
    ----------
    omega : ndarray
        Cantilever circular frequencies (rad/s), ascending.
    phi : ndarray (6n, modes)
        Mass-normalised modes of the free (non-root) DOF, global axes.
    participation_global : ndarray (modes, 6)
        Rows [integral phi dm, integral (x - mount) x phi dm], global axes,
        from the FE mass matrix: L = phi^T M_fb S with S the rigid modes.
    mass_matrix_global : ndarray (6, 6)
        Rigid mass matrix S^T M S of the whole beam about the mount.

    """

    def __init__(self, k, m, points, held=()):
        self.points = np.asarray(points, dtype=float)
        self.k = k
        self.m = m
        free = np.setdiff1d(np.arange(6, k.shape[0]), held)
        lam, phi_free = generalized_eigh(k[np.ix_(free, free)], m[np.ix_(free, free)])
        self.omega = np.sqrt(lam)
        phi = np.zeros((k.shape[0] - 6, len(free)))
        phi[free - 6] = phi_free
        self.phi = phi
        s = rigid_modes(self.points, self.points[0])
        self.participation_global = phi_free.T @ m[free, :] @ s
        self.mass_matrix_global = s.T @ m @ s

    def appendage_data(self, rot, count):
        """
        Return mass properties and modes (first ``count``) in the appendage frame.

        ``rot`` is the rotation of the appendage frame in global axes. Returns
        a dict with ``mass``, ``center_of_mass``, ``inertia`` (components about
        the mount), ``frequencies_hz``, ``participation`` and the tip node shapes.
        """
        b = block_rotation(rot)
        m6 = b.T @ self.mass_matrix_global @ b
        mass = m6[0, 0]
        # m6[3:, :3] = m [c]x
        cx = m6[3:, :3] / mass
        com = np.array([cx[2, 1], cx[0, 2], cx[1, 0]])
        part = self.participation_global[:count] @ b
        tip = self.phi[-6:, :count].T @ b      # rows: mode, [t(3), r(3)] in appendage axes
        tip_pos = rot.T @ (self.points[-1] - self.points[0])
        return {
            'mass': float(mass),
            'center_of_mass': [float(v) for v in com],
            'inertia': inertia_components(m6[3:, 3:]),
            'modes': {
                'frequencies_hz': [float(w / (2 * np.pi)) for w in self.omega[:count]],
                'participation': part.tolist(),
            },
            'nodes': [{'name': 'tip', 'position': [float(v) for v in tip_pos],
                       'shapes': tip.tolist()}],
        }


# ----------------------------------------------------------------------------- station model

class AbsoluteStation:
    """
    Independent absolute-coordinate assembly of a station model dict.

    Coordinates: for each module (in the order of ``data['modules']``) the
    translation of its frame origin and its small rotation, both in inertial
    axes (the primary's initial axes), then each appendage's modal amplitudes.

    Attributes
    ----------
    mass, stiffness : ndarray
        Dense M and K.
    names : list of str
        Module names in coordinate order.
    rotation, origin : dict
        Inertial orientation and origin of every module frame.

    """

    def __init__(self, data):
        mods = data['modules']
        apps = data.get('appendages') or []
        by_name = {m['name']: m for m in mods}
        self.names = [m['name'] for m in mods]
        index = {n: i for i, n in enumerate(self.names)}
        self.rotation, self.origin = {}, {}

        def pose(name):
            if name not in self.rotation:
                mod = by_name[name]
                if mod.get('parent') is None:
                    self.rotation[name], self.origin[name] = np.eye(3), np.zeros(3)
                else:
                    rp, op = pose(mod['parent'])
                    itf = mod['interface']
                    self.rotation[name] = rp @ rpy_matrix(itf.get('rpy', [0, 0, 0]))
                    self.origin[name] = op + rp @ np.asarray(itf['position'], dtype=float)
            return self.rotation[name], self.origin[name]

        n_modes = [len(a['modes']['frequencies_hz']) for a in apps]
        n = 6 * len(mods) + sum(n_modes)
        mm = np.zeros((n, n))
        kk = np.zeros((n, n))
        for i, mod in enumerate(mods):
            rot, org = pose(mod['name'])
            sl = slice(6 * i, 6 * i + 6)
            i_o = rot @ inertia_matrix(mod['inertia']) @ rot.T
            mm[sl, sl] += body_mass_matrix(mod['mass'], rot @ np.asarray(mod['center_of_mass']),
                                           i_o)
            if mod.get('parent') is None:
                continue
            p = index[mod['parent']]
            _, org_p = pose(mod['parent'])
            stiff = _stiffness_matrix(mod['interface']['stiffness'])
            # Relative motion at the interface point (child origin), in child axes:
            # [R^T (d_c - d_p - theta_p x (o_c - o_p)); R^T (theta_c - theta_p)].
            b = np.zeros((6, n))
            b[:, sl] = block_rotation(rot.T)
            b[:, 6 * p:6 * p + 6] = -block_rotation(rot.T) @ point_rigid_map(org, org_p)
            kk += b.T @ stiff @ b
        start = 6 * len(mods)
        for a, na in zip(apps, n_modes):
            p = index[a['parent']]
            rot_p, org_p = pose(a['parent'])
            mount = a['mount']
            rot_a = rot_p @ rpy_matrix(mount.get('rpy', [0, 0, 0]))
            org_a = org_p + rot_p @ np.asarray(mount['position'], dtype=float)
            # Mount motion in appendage axes from the parent's inertial motion.
            x = block_rotation(rot_a.T) @ point_rigid_map(org_a, org_p)
            modes = a['modes']
            mu = np.asarray(modes.get('modal_masses', np.ones(na)), dtype=float)
            omega = 2 * np.pi * np.asarray(modes['frequencies_hz'], dtype=float)
            part = np.asarray(modes['participation'], dtype=float)
            m6 = body_mass_matrix(a['mass'], a['center_of_mass'], inertia_matrix(a['inertia']))
            g = np.zeros((6 + na, n))
            g[:6, 6 * p:6 * p + 6] = x
            g[6:, start:start + na] = np.eye(na)
            local = np.block([[m6, part.T], [part, np.diag(mu)]])
            mm += g.T @ local @ g
            kk[start:start + na, start:start + na] += np.diag(mu * omega ** 2)
            start += na
        self.mass = mm
        self.stiffness = kk

    def frequencies_hz(self, zero_modes=6):
        """Return the elastic frequencies (Hz), the lowest ``zero_modes`` dropped."""
        lam, _ = generalized_eigh(self.stiffness, self.mass)
        return np.sqrt(np.maximum(lam[zero_modes:], 0.0)) / (2 * np.pi)


def _stiffness_matrix(value):
    arr = np.asarray(value, dtype=float)
    return np.diag(arr) if arr.ndim == 1 else arr


# ----------------------------------------------------------------------------- test data

def random_spd(rng, scale_t, scale_r):
    """Return a full (coupled) symmetric positive definite 6x6 stiffness."""
    a = rng.standard_normal((6, 6))
    k = a @ a.T + 0.5 * np.eye(6)
    d = np.sqrt(np.array([scale_t] * 3 + [scale_r] * 3))
    return (d[:, None] * k * d[None, :]).tolist()


def random_body(rng, mass):
    """Return mass, centre of mass and inertia components (about the frame origin)."""
    com = rng.uniform(-1.0, 1.0, 3)
    # Inertia about the centre of mass: a box with random half sides, rotated.
    sides = rng.uniform(0.5, 2.0, 3)
    principal = mass / 3.0 * np.array([sides[1] ** 2 + sides[2] ** 2,
                                       sides[0] ** 2 + sides[2] ** 2,
                                       sides[0] ** 2 + sides[1] ** 2])
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    i_c = q @ np.diag(principal) @ q.T
    i_o = i_c + mass * (com @ com * np.eye(3) - np.outer(com, com))
    comps = [i_o[0, 0], i_o[1, 1], i_o[2, 2], i_o[0, 1], i_o[0, 2], i_o[1, 2]]
    return {'mass': float(mass), 'center_of_mass': com.tolist(),
            'inertia': [float(v) for v in comps]}


def random_appendage(rng, name, parent, n_modes, fmin=0.1, fmax=5.0):
    """
    Return a random appendage dict whose modal effective mass stays below its rigid mass.

    With M6 = C^T C (Cholesky) the participation is L = diag(sqrt(mu)) G C with
    ||G||_2^2 = 1/2, so that L^T diag(1/mu) L = C^T G^T G C <= M6 / 2.
    """
    mass = float(rng.uniform(20.0, 200.0))
    length = float(rng.uniform(2.0, 10.0))
    # A slender panel along x: com at mid-length, inertia about the mount.
    i_c = mass * np.array([0.05, length ** 2 / 12.0, length ** 2 / 12.0 + 0.05])
    i_o = i_c + mass * (length / 2) ** 2 * np.array([0.0, 1.0, 1.0])
    m6 = body_mass_matrix(mass, [length / 2, 0.0, 0.0], np.diag(i_o))
    mu = rng.uniform(0.5, 2.0, n_modes)
    g = rng.standard_normal((n_modes, 6))
    g *= np.sqrt(0.5) / np.linalg.norm(g, 2)
    part = np.sqrt(mu)[:, None] * (g @ np.linalg.cholesky(m6).T)
    return {
        'name': name, 'parent': parent,
        'mount': {'position': rng.uniform(-2.0, 2.0, 3).tolist(),
                  'rpy': rng.uniform(-3.0, 3.0, 3).tolist()},
        'mass': mass, 'center_of_mass': [length / 2, 0.0, 0.0],
        'inertia': [float(v) for v in i_o] + [0.0, 0.0, 0.0],
        'modes': {'frequencies_hz': np.sort(rng.uniform(fmin, fmax, n_modes)).tolist(),
                  'modal_masses': mu.tolist(),
                  'participation': part.tolist()},
    }


def random_station(seed, n_modules, n_appendages, n_modes=3, copies=1):
    """
    Return a random free station model dict (a random tree of rigid modules).

    Each random appendage is repeated ``copies`` times at the same mount (names
    suffixed), which gives exactly repeated system frequencies.
    """
    rng = np.random.default_rng(seed)
    mods = [dict(name='M0', **random_body(rng, float(rng.uniform(2e3, 2e4))))]
    for i in range(1, n_modules):
        parent = f'M{rng.integers(0, i)}'
        mods.append(dict(name=f'M{i}', parent=parent,
                         **random_body(rng, float(rng.uniform(200.0, 5000.0))),
                         interface={'position': rng.uniform(-4.0, 4.0, 3).tolist(),
                                    'rpy': rng.uniform(-3.0, 3.0, 3).tolist(),
                                    'stiffness': random_spd(rng, 1e6, 1e6)}))
    apps = []
    for j in range(n_appendages):
        app = random_appendage(rng, f'W{j}', f'M{rng.integers(0, n_modules)}', n_modes)
        for c in range(copies):
            apps.append(dict(app, name=f'W{j}' if copies == 1 else f'W{j}_{c}'))
    return {'name': f'random {seed}', 'modules': mods, 'appendages': apps}
