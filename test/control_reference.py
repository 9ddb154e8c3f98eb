r"""
An independent full-order closed loop: physical M, K plus attitude control, no discus_ros.

The station is assembled in absolute coordinates by :class:`fe_reference.AbsoluteStation`
(every module's translation and small rotation in inertial axes, then the appendages'
modal amplitudes), written from the textbook. Damping is modal, built from this
reference's own eigen-solution, :math:`C = M\Phi_e\,\mathrm{diag}(2\zeta\omega)\Phi_e^T M`.

Frames, in inertial axes: a module's rotation is its own coordinates, seen in its axes as
:math:`R_i^T\theta_i`; a load point on module *P* turns that by its ``rpy``; a node of an
appendage on *P* adds the node's modal rotations :math:`\psi_r^T a` (appendage axes) to the
mount's :math:`R_a^T\theta_P`. A torque :math:`\tau` in a frame's axes on module *P* is the
generalised force :math:`R\,\tau` on *P*'s inertial rotation.

The attitude law in the sensor's axes, :math:`\tau_s = -(K_p\theta + K_d\omega + K_i\xi)`,
:math:`\dot\xi = \theta` on the axes with :math:`k_i > 0`, applied at the actuator as
:math:`\tau_a = R_a^T R_s\tau_s`; linear controllers on a frame's rotation rate likewise.
The closed loop is the first-order form of :math:`M\ddot q + C\dot q + Kq = B\tau`.
"""

from fe_reference import AbsoluteStation, generalized_eigh, rpy_matrix
import numpy as np
from scipy.integrate import solve_ivp
import scipy.linalg as sla

__all__ = ['CONTROL_STATION', 'ClosedLoopReference']

#: The test station of the control tests: a primary, two modules on turned interfaces, a
#: wing with a tip node, a turned load point.
CONTROL_STATION = {
    'name': 'control test',
    'modules': [
        {'name': 'Core', 'mass': 2000.0, 'center_of_mass': [0.5, 0.1, 0.0],
         'inertia': [4000.0, 9000.0, 9500.0, 50.0, 0.0, 0.0]},
        {'name': 'Lab', 'parent': 'Core', 'mass': 800.0, 'center_of_mass': [2.0, 0.0, 0.0],
         'inertia': [900.0, 5000.0, 5000.0, 0.0, 0.0, 0.0],
         'interface': {'position': [3.0, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.3],
                       'stiffness': [2e6, 1e6, 1e6, 5e6, 2e6, 2e6]}},
        {'name': 'Arm', 'parent': 'Lab', 'mass': 50.0, 'center_of_mass': [1.0, 0.0, 0.0],
         'inertia': [2.0, 70.0, 70.0, 0.0, 0.0, 0.0],
         'interface': {'position': [4.0, 0.0, 1.0], 'rpy': [0.0, -1.5707963, 0.0],
                       'stiffness': [5e5, 5e5, 5e5, 2e5, 2e5, 2e5]}},
    ],
    'appendages': [
        {'name': 'Wing', 'parent': 'Core',
         'mount': {'position': [0.0, 2.0, 0.0], 'rpy': [0.0, 0.0, 0.5 * np.pi]},
         'mass': 100.0, 'center_of_mass': [5.0, 0.0, 0.0],
         'inertia': [33.0, 3333.0, 3366.0, 0.0, 0.0, 0.0],
         'modes': {'frequencies_hz': [0.5, 1.6, 2.2],
                   'labels': ['Bending', 'In-Plane Bending', 'Twisting'],
                   'participation': [[0.0, 0.0, 7.83, 0.0, -56.9, 0.0],
                                     [0.0, 7.83, 0.0, 0.0, 0.0, 56.9],
                                     [0.0, 0.0, 0.0, 5.2, 0.0, 0.0]]},
         'nodes': [{'name': 'tip', 'position': [10.0, 0.0, 0.0],
                    'shapes': [[0.0, 0.0, 0.2, 0.0, -0.03, 0.0],
                               [0.0, 0.2, 0.0, 0.0, 0.0, 0.03],
                               [0.0, 0.0, 0.0, 1.1, 0.0, 0.0]]}]},
    ],
    'load_points': [{'name': 'dock', 'parent': 'Lab', 'position': [8.0, 0.0, 0.0],
                     'rpy': [0.2, 0.0, 0.0]}],
}


class ClosedLoopReference:
    """Full-order matrices of a model dict and the attitude loops on them."""

    def __init__(self, data, zeta):
        self.data = data
        st = self.st = AbsoluteStation(data)
        self.m, self.k = st.mass, st.stiffness
        n = self.n = self.m.shape[0]
        lam, vec = generalized_eigh(self.k, self.m)
        omega = np.sqrt(np.maximum(lam[6:], 0.0))
        phie = vec[:, 6:]
        self.c = self.m @ phie @ np.diag(2.0 * zeta * omega) @ phie.T @ self.m
        self.index = {name: i for i, name in enumerate(st.names)}
        self.app_start = {}
        start = 6 * len(st.names)
        for a in data.get('appendages') or []:
            self.app_start[a['name']] = start
            start += len(a['modes']['frequencies_hz'])
        assert start == n

    # ------------------------------------------------------------------ frames

    def frame(self, name):
        """Return (module index, R inertial of the frame, extra rotation rows (3, n))."""
        st, data = self.st, self.data
        extra = np.zeros((3, self.n))
        if name in self.index:
            return self.index[name], st.rotation[name], extra
        for lp in data.get('load_points') or []:
            if lp['name'] == name:
                rot = st.rotation[lp['parent']] @ rpy_matrix(lp.get('rpy', [0, 0, 0]))
                return self.index[lp['parent']], rot, extra
        app_name, node_name = name.split('/')
        app = [a for a in data['appendages'] if a['name'] == app_name][0]
        node = [nd for nd in app['nodes'] if nd['name'] == node_name][0]
        rot = st.rotation[app['parent']] @ rpy_matrix(app['mount'].get('rpy', [0, 0, 0]))
        shapes = np.asarray(node['shapes'], dtype=float)          # modes x [t, r]
        s = self.app_start[app_name]
        extra[:, s:s + shapes.shape[0]] = shapes[:, 3:].T
        return self.index[app['parent']], rot, extra

    def rotation_rows(self, name):
        """Return (S (3, n), R): the frame's small rotation in its own axes, S q."""
        i, rot, extra = self.frame(name)
        s = extra.copy()
        s[:, 6 * i + 3:6 * i + 6] += rot.T
        return s, rot

    def translation_rows(self, name):
        """Return T (3, n): the displacement of the frame's origin, in its own axes, T q."""
        st, data = self.st, self.data
        i, rot, _ = self.frame(name)
        parent = st.names[i]
        if name in self.index:
            origin, local = st.origin[name], np.zeros((3, self.n))
        else:
            local = np.zeros((3, self.n))
            lps = [lp for lp in data.get('load_points') or [] if lp['name'] == name]
            if lps:
                origin = st.origin[parent] + st.rotation[parent] @ np.asarray(
                    lps[0]['position'], dtype=float)
            else:
                app_name, node_name = name.split('/')
                app = [a for a in data['appendages'] if a['name'] == app_name][0]
                node = [nd for nd in app['nodes'] if nd['name'] == node_name][0]
                mount = st.origin[parent] + st.rotation[parent] @ np.asarray(
                    app['mount']['position'], dtype=float)
                origin = mount + rot @ np.asarray(node['position'], dtype=float)
                shapes = np.asarray(node['shapes'], dtype=float)
                s0 = self.app_start[app_name]
                local[:, s0:s0 + shapes.shape[0]] = shapes[:, :3].T
        # d + theta x (o - o_P), inertial, then in the frame's axes; plus the node's own.
        rows = np.zeros((3, self.n))
        rows[:, 6 * i:6 * i + 3] = np.eye(3)
        arm = origin - st.origin[parent]
        cross = np.array([[0.0, -arm[2], arm[1]], [arm[2], 0.0, -arm[0]],
                          [-arm[1], arm[0], 0.0]])
        rows[:, 6 * i + 3:6 * i + 6] = -cross
        return rot.T @ rows + local

    def torque_columns(self, name):
        """Return (B (n, 3), R): the generalised force of a torque in the frame's axes."""
        i, rot, extra = self.frame(name)
        assert not extra.any(), 'torques at modules and load points only'
        b = np.zeros((self.n, 3))
        b[6 * i + 3:6 * i + 6] = rot
        return b, rot

    def wrench_force(self, name, wrench):
        """Return the generalised force (n,) of a wrench [F; M] at a frame, in its axes."""
        i, rot, extra = self.frame(name)
        assert not extra.any(), 'wrenches at modules and load points only'
        w = np.asarray(wrench, dtype=float)
        force, moment = rot @ w[:3], rot @ w[3:]
        offset = np.zeros(3)
        for lp in self.data.get('load_points') or []:
            if lp['name'] == name:
                offset = self.st.rotation[lp['parent']] @ np.asarray(lp['position'], float)
        f = np.zeros(self.n)
        f[6 * i:6 * i + 3] = force
        f[6 * i + 3:6 * i + 6] = moment + np.cross(offset, force)
        return f

    def interface_load(self, child, q):
        """Return the wrench the parent's spring exerts on module ``child`` (child axes)."""
        mod = [m for m in self.data['modules'] if m['name'] == child][0]
        c, p = self.index[child], self.index[mod['parent']]
        rc = self.st.rotation[child]
        arm = self.st.origin[child] - self.st.origin[mod['parent']]
        d = q[6 * c:6 * c + 3] - q[6 * p:6 * p + 3] - np.cross(q[6 * p + 3:6 * p + 6], arm)
        rel = np.concatenate([rc.T @ d, rc.T @ (q[6 * c + 3:6 * c + 6] - q[6 * p + 3:6 * p + 6])])
        k = np.asarray(mod['interface']['stiffness'], dtype=float)
        k = np.diag(k) if k.ndim == 1 else k
        return -k @ rel

    # ------------------------------------------------------------------ closed loop

    def attitude_law(self, sensor, actuator, kp, kd, ki=(0.0, 0.0, 0.0)):
        """Return (S, Bt, Kp, Kd, Ki, E): the law's maps (torque columns in sensor axes)."""
        s, r_s = self.rotation_rows(sensor)
        b, r_a = self.torque_columns(actuator)
        bt = b @ (r_a.T @ r_s)
        kp, kd, ki = (np.diag(np.asarray(v, dtype=float)) for v in (kp, kd, ki))
        axes = [i for i in range(3) if ki[i, i] > 0.0]
        return s, bt, kp, kd, ki, np.eye(3)[:, axes]

    def attitude_loop(self, sensor, actuator, kp, kd, ki=(0.0, 0.0, 0.0)):
        """Return A of the closed loop with one attitude law, state [q; q'; xi]."""
        n = self.n
        s, bt, kp, kd, ki, e = self.attitude_law(sensor, actuator, kp, kd, ki)
        minv = np.linalg.inv(self.m)
        nc = e.shape[1]
        a = np.zeros((2 * n + nc, 2 * n + nc))
        a[:n, n:2 * n] = np.eye(n)
        a[n:2 * n, :n] = -minv @ (self.k + bt @ kp @ s)
        a[n:2 * n, n:2 * n] = -minv @ (self.c + bt @ kd @ s)
        a[n:2 * n, 2 * n:] = -minv @ bt @ ki @ e
        a[2 * n:, :n] = e.T @ s
        return a

    def rate_filter_loop(self, sensor, sensor_axis, actuator, actuator_axis, gain, pole):
        """Return A of a lagged rate loop: x' = pole (omega_s - x), tau_a = gain x (one axis)."""
        n = self.n
        s, r_s = self.rotation_rows(sensor)
        b, r_a = self.torque_columns(actuator)
        minv = np.linalg.inv(self.m)
        a = np.zeros((2 * n + 1, 2 * n + 1))
        a[:n, n:2 * n] = np.eye(n)
        a[n:2 * n, :n] = -minv @ self.k
        a[n:2 * n, n:2 * n] = -minv @ self.c
        a[n:2 * n, 2 * n] = gain * (minv @ b[:, actuator_axis])
        a[2 * n, n:2 * n] = pole * s[sensor_axis]
        a[2 * n, 2 * n] = -pole
        return a

    @staticmethod
    def eigenvalues(a, zero_tol=1e-7):
        """Return the eigenvalues of ``a`` without the zero ones (the free rigid modes)."""
        lam = sla.eigvals(a)
        return lam[np.abs(lam) > zero_tol], lam[np.abs(lam) <= zero_tol]

    def input_matrix(self, a):
        """Return B of the first-order form [q; q'; x_c]: a generalised force f enters q''."""
        b = np.zeros((a.shape[0], self.n))
        b[self.n:2 * self.n] = np.linalg.inv(self.m)
        return b

    @staticmethod
    def integrate(a, b, f, duration, x0):
        """Integrate x' = a x + b f over ``duration`` from ``x0`` (DOP853, rtol 1e-11)."""
        bf = b @ f
        sol = solve_ivp(lambda _, x: a @ x + bf, (0.0, duration), x0, method='DOP853',
                        rtol=1e-11, atol=1e-14 * max(1.0, float(np.abs(x0).max())))
        return sol.y[:, -1]
