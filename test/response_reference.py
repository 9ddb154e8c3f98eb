r"""
Independent references of the forced response, shared by the response and real-time tests.

Written independently of :mod:`discus_ros.core.response`: a direct integration of the full
:math:`M\ddot q + C\dot q + Kq = f` (scipy ``solve_ivp``, DOP853, rtol 1e-10) over
piecewise-constant wrenches, with loads and poses recovered from *q* by their definitions
(:class:`Reference`), the nominal poses and subtree mass properties from the model data, and
a wrench schedule; the closed-form inertial loads of a constant force through the centre of
mass (``closed_form_loads``), written from the model file alone.
"""

import math

from discus_ros.core.frames import (matrix_to_quaternion, motion_transform,
                                    rotation_vector_to_matrix)
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import assemble
import numpy as np
from repo_paths import EXAMPLE
from scipy.integrate import solve_ivp
import scipy.linalg as sla
import yaml

__all__ = ['EXAMPLE', 'Reference', 'damped_pin_station', 'example_with_visitor', 'nominal_poses',
           'rel', 'rigid_mass_about', 'subtree', 'wrench_schedule', 'FORCE',
           'closed_form_loads']

FORCE = np.array([300.0, -500.0, 800.0])     # N, primary frame


def damped_pin_station():
    """Return the example with interface dampers and a damped pin (Arm free about its z)."""
    data = load_model(EXAMPLE).raw_copy()
    lab = data['modules'][1]['interface']
    lab['damping'] = [2.0e5, 1.0e5, 1.0e5, 5.0e5, 2.0e5, 2.0e5]
    arm = data['modules'][2]['interface']
    arm['stiffness'] = [5.0e6, 5.0e6, 5.0e6, 2.0e6, 2.0e6, 0.0]
    arm['damping'] = [5.0e3, 5.0e3, 5.0e3, 2.0e3, 2.0e3, 1.0e3]
    return model_from_dict(data)


def nominal_poses(st):
    """Return {body: (R, p)} of every module frame and appendage mount in the primary frame."""
    poses = {st.modules[0].name: (np.eye(3), np.zeros(3))}
    pending = list(st.modules[1:])
    while pending:
        for m in list(pending):
            if m.parent in poses:
                rp, pp = poses[m.parent]
                poses[m.name] = (rp @ m.interface.rotation, pp + rp @ m.interface.position)
                pending.remove(m)
    for a in st.appendages:
        rp, pp = poses[a.parent]
        poses[a.name] = (rp @ a.mount_rotation, pp + rp @ a.mount_position)
    return poses


def subtree(st, child):
    """Return the names of the bodies at or outboard of ``child`` (modules and appendages)."""
    names = {child}
    grew = True
    while grew:
        grew = False
        for m in st.modules[1:]:
            if m.parent in names and m.name not in names:
                names.add(m.name)
                grew = True
    for a in st.appendages:
        if a.parent in names:
            names.add(a.name)
    return names


def rigid_mass_about(st, frame_pose, bodies):
    """Return the 6x6 rigid mass matrix of ``bodies`` about a frame (R, p), in its axes."""
    poses = nominal_poses(st)
    rf, pf = frame_pose
    out = np.zeros((6, 6))
    for comp in st.modules + st.appendages:
        if comp.name not in bodies:
            continue
        rb, pb = poses[comp.name]
        t = motion_transform(rf.T @ rb, rf.T @ (pb - pf))
        out += t.T @ comp.mass_matrix @ t
    return out


class Reference:
    """Full-model matrices, frame maps and output definitions (no modal truncation)."""

    def __init__(self, st, zeta, component=False):
        self.st = st
        sysm = assemble(st)
        self.sys = sysm
        self.m = sysm.mass.toarray()
        self.k = sysm.stiffness.toarray()
        cc = sysm.component_damping.toarray() if component else np.zeros_like(self.k)
        self.cc = cc
        n = sysm.dof
        g = sysm.kinematic_map.toarray()
        self.g = {m.name: g[6 * i:6 * i + 6] for i, m in enumerate(st.modules)}
        # Modes: zero-frequency basis [primary 6 DOF, mechanisms], M-orthonormalised in order,
        # then the elastic modes of the generalised eigenproblem.
        lam, vec = sla.eigh(self.k, self.m)
        n0 = int(np.sum(lam < 1e-9 * lam.max()))
        null = [np.eye(n)[:, :6]]
        for i, mod in enumerate(st.modules[1:], start=1):
            w, v = np.linalg.eigh(mod.interface.stiffness)
            for col in v[:, w < 1e-9 * w.max()].T:
                e = np.zeros((n, 1))
                e[6 * i:6 * i + 6, 0] = col
                null.append(e)
        basis = np.hstack(null)
        assert basis.shape[1] == n0
        chol = np.linalg.cholesky(basis.T @ self.m @ basis)
        phir = sla.solve_triangular(chol, basis.T, lower=True).T
        phie = vec[:, n0:]
        omega = np.sqrt(lam[n0:])
        d = np.concatenate([np.einsum('ij,ik,kj->j', phir, cc, phir),
                            2 * zeta * omega + np.einsum('ij,ik,kj->j', phie, cc, phie)])
        d[:6] = 0.0
        phi = np.hstack([phir, phie])
        self.c = self.m @ phi @ np.diag(d) @ phi.T @ self.m
        self.minv = np.linalg.inv(self.m)
        self.n = n
        self.poses = nominal_poses(st)

    def frame_map(self, name):
        st = self.st
        for m in st.modules:
            if m.name == name:
                return self.g[name]
        for lp in st.load_points:
            if lp.name == name:
                return motion_transform(lp.rotation, lp.position) @ self.g[lp.parent]
        app, node = name.split('/')
        return self.node_map(app, node)

    def mount_map(self, a):
        return motion_transform(a.mount_rotation, a.mount_position) @ self.g[a.parent]

    def node_map(self, app, node):
        a = self.st.component(app)
        nd = [x for x in a.nodes if x.name == node][0]
        jn = motion_transform(np.eye(3), nd.position) @ self.mount_map(a)
        sl = self.sys.components[self.sys.component_names.index(app)].dofs
        jn[:, sl] += nd.shapes.T
        return jn

    def force(self, wrenches):
        f = np.zeros(self.n)
        for name, w in wrenches.items():
            f += self.frame_map(name).T @ np.asarray(w, dtype=float)
        return f

    def integrate(self, segments):
        """Integrate from rest over [(dt, wrenches), ...]; return states after each segment."""
        n = self.n
        z = np.zeros(2 * n)
        out = []
        for dt, wrenches in segments:
            f = self.force(wrenches)
            mf = self.minv @ f
            a_q = self.minv @ self.k
            a_v = self.minv @ self.c

            def rhs(_, y):
                return np.concatenate([y[n:], mf - a_q @ y[:n] - a_v @ y[n:]])

            sol = solve_ivp(rhs, (0.0, dt), z, method='DOP853', rtol=1e-10, atol=1e-18)
            z = sol.y[:, -1]
            out.append((z[:n].copy(), z[n:].copy(), f, wrenches))
        return out

    def loads(self, q, qd, f, wrenches):
        """Return {child: wrench the parent exerts on it} from the full state."""
        st, sysm = self.st, self.sys
        qdd = self.minv @ (f - self.c @ qd - self.k @ q)
        out = {}
        for i, m in enumerate(st.modules[1:], start=1):
            sl = slice(6 * i, 6 * i + 6)
            w = -m.interface.stiffness @ q[sl]
            if self.cc.any() and m.interface.damping is not None:
                w -= m.interface.damping @ qd[sl]
            out[m.name] = w
        for a in st.appendages:
            sl = sysm.components[sysm.component_names.index(a.name)].dofs
            momentum_rate = a.mass_matrix @ (self.mount_map(a) @ qdd) + a.participation.T @ qdd[sl]
            external = np.zeros(6)
            for nd in a.nodes:
                name = f'{a.name}/{nd.name}'
                if name in wrenches:
                    external += motion_transform(np.eye(3), nd.position).T @ np.asarray(
                        wrenches[name], dtype=float)
            out[a.name] = momentum_rate - external
        return out

    def drift(self, q):
        """Split q into the primary's rigid-body drift and the remaining motion."""
        b = np.eye(self.n)[:, :6]
        d6 = np.linalg.solve(b.T @ self.m @ b, b.T @ self.m @ q)
        return d6, q - b @ d6

    def pose_list(self, q, reference='mean_axes'):
        """
        Return {frame: (position, quaternion)} relative to the mean axes or the primary.

        Mean axes: the motion without the drift. Primary: the motion less the rigid motion
        of the whole station with the primary (q[:6] is the primary's own motion).
        """
        if reference == 'mean_axes':
            _, qe = self.drift(q)
        else:
            qe = q.copy()
            qe[:6] = 0.0
        out = {}
        frames = [(m.name, self.g[m.name], self.poses[m.name]) for m in self.st.modules]
        frames += [(a.name, self.mount_map(a), self.poses[a.name]) for a in self.st.appendages]
        for a in self.st.appendages:
            ra, pa = self.poses[a.name]
            for nd in a.nodes:
                frames.append((f'{a.name}/{nd.name}', self.node_map(a.name, nd.name),
                               (ra, pa + ra @ nd.position)))
        for name, jmap, (r, p) in frames:
            v = jmap @ qe
            out[name] = (p + r @ v[:3],
                         matrix_to_quaternion(r @ rotation_vector_to_matrix(v[3:])))
        return out


def rel(got, ref):
    """Return max |got - ref| / max |ref| over arrays."""
    got, ref = np.asarray(got), np.asarray(ref)
    return float(np.max(np.abs(got - ref)) / max(np.max(np.abs(ref)), 1e-300))


def wrench_schedule(count, seed=3):
    """Return [(dt, wrenches)] with irregular steps and wrenches changing every step."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        dt = float(rng.uniform(0.002, 0.06))
        s = np.sin(0.3 * i)
        out.append((dt, {
            'docking_port': [200.0 * s, 50.0, -30.0 * s, 5.0, 0.0, 20.0 * s],
            'WingA/tip': [0.0, 3.0 * s, 2.0, 0.5 * s, 0.0, 0.0],
            'Core': [0.0, 0.0, 10.0, 0.0, 40.0 * s, 0.0],
            'Arm': [5.0 * s, 0.0, 0.0, 0.0, 1.0, 0.0],
        }))
    return out


def example_with_visitor():
    """Return the example station's data with a visiting vehicle that docks at the Lab's end."""
    data = load_model(EXAMPLE).raw_copy()
    data['vehicles'] = [{'name': 'Visitor', 'parent': 'Lab', 'mass': 4000.0,
                         'center_of_mass': [2.0, 0.0, 0.0],
                         'inertia': [3000.0, 30000.0, 30000.0, 0, 0, 0],
                         'interface': {'position': [8.0, 0.0, 0.0],
                                       'stiffness': [3e6, 2e6, 2e6, 5e6, 4e6, 4e6]}}]
    return data


def rot(rpy):
    """Return R = Rz(yaw) Ry(pitch) Rx(roll) (URDF fixed axes), written out independently."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def closed_form_loads(path, force):
    """
    Return the wrench at the primary origin equivalent to ``force`` through the CoM and loads.

    Returns
    -------
    applied : ndarray (6,)
        ``[F, c x F]`` at the primary frame origin, primary axes.
    loads : dict
        Child name -> (6,) wrench of the parent on the child at its interface, child axes.
    poses : dict
        Module name -> (position (3,), rotation (3, 3)) in the primary frame.

    """
    with open(path) as f:
        data = yaml.safe_load(f)
    num = np.asarray
    pose = {}                                # name -> (origin, rotation) in the primary frame
    mods = {m['name']: m for m in data['modules']}
    parent = {m['name']: m.get('parent') for m in data['modules']}

    def module_pose(name):
        if name not in pose:
            if parent[name] is None:
                pose[name] = (np.zeros(3), np.eye(3))
            else:
                itf = mods[name]['interface']
                po, pr = module_pose(parent[name])
                pose[name] = (po + pr @ num(itf['position'], dtype=float),
                              pr @ rot(num(itf.get('rpy', [0, 0, 0]), dtype=float)))
        return pose[name]

    bodies = {}                              # name -> (mass, com, origin, rotation, parent)
    for name, m in mods.items():
        origin, rotation = module_pose(name)
        com = origin + rotation @ num(m['center_of_mass'], dtype=float)
        bodies[name] = (float(m['mass']), com, origin, rotation, parent[name])
    for a in data.get('appendages', []):
        po, pr = module_pose(a['parent'])
        origin = po + pr @ num(a['mount']['position'], dtype=float)
        rotation = pr @ rot(num(a['mount'].get('rpy', [0, 0, 0]), dtype=float))
        bodies[a['name']] = (float(a['mass']),
                             origin + rotation @ num(a['center_of_mass'], dtype=float),
                             origin, rotation, a['parent'])

    def outboard(name):
        names = [name]
        for other, body in bodies.items():
            if body[4] == name:
                names += outboard(other)
        return names

    total = sum(b[0] for b in bodies.values())
    com = sum(b[0] * b[1] for b in bodies.values()) / total
    accel = force / total
    loads = {}
    for name, (_, _, origin, rotation, par) in bodies.items():
        if par is None:
            continue
        sub = outboard(name)
        m_o = sum(bodies[n][0] for n in sub)
        c_o = sum(bodies[n][0] * bodies[n][1] for n in sub) / m_o
        f = m_o * accel
        moment = np.cross(c_o - origin, f)
        loads[name] = np.concatenate([rotation.T @ f, rotation.T @ moment])
    applied = np.concatenate([force, np.cross(com, force)])
    return applied, loads, pose
