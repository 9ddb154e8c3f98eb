r"""
Assembly of the system mass and stiffness matrices (the DISCUS formulation).

Generalised coordinates (the paper's Eq. 6, generalised to a tree), in this
order:

1. the primary module's 6 inertial DOF ``[x, y, z, rx, ry, rz]``: small motion
   of its frame origin, in its own axes;
2. for each secondary module, in file order, its 6 DOF relative to its parent
   at the interface: the translation of its frame origin (the interface point)
   relative to the coincident point of the parent, then the small relative
   rotation, both in the child frame;
3. for each appendage, in file order, the amplitudes of its cantilever modes.

Kinematics. The absolute small motion :math:`v_i` of module *i* (its frame
origin, its axes) follows from its parent's by :math:`v_i = T_i v_p + q_i`,
:math:`T_i` being :func:`~discus_ros.core.frames.motion_transform` of the
interface pose. So :math:`v = J q_r` with *J* block lower-triangular (each
module depends on itself and its ancestors).

Poses. Module frames chain over the interfaces, :math:`R_i = R_p R_{itf}`,
:math:`p_i = p_p + R_p x_{itf}` (primary: identity, origin); an appendage's
frame is its mount on module *p*, :math:`R_j = R_p R_m`,
:math:`p_j = p_p + R_p x_m` (:meth:`System.module_pose`,
:meth:`System.appendage_pose`).

Mass. Each rigid module contributes :math:`J_i^T M_{6,i} J_i`. An appendage on
module *p* with mount transform :math:`X` contributes, over
:math:`[v_{mount}; a]` with :math:`v_{mount} = X v_p`,

.. math::

    M_j = \begin{bmatrix} M_{6,j} & L_j^T \\ L_j & \mathrm{diag}(\mu_j) \end{bmatrix},

where row *n* of :math:`L_j` holds the participation factors
:math:`[\int\phi_n\,dm,\ \int x\times\phi_n\,dm]` about the mount point.

Stiffness. The interface springs act on the relative coordinates, so *K* is
block diagonal: ``0`` (6x6) for the primary, :math:`K_i` per interface and
:math:`\mathrm{diag}(\mu_j\omega_j^2)` per appendage. Damping (when the model
gives interface damping matrices or appendage damping ratios) has the same
structure.

Besides the paper's coordinates, :class:`System` keeps the same matrices in
absolute coordinates ``z = [v_0, v_1, ..., a]`` (a congruence transform with
the same eigenvalues): there the mass matrix is block diagonal plus an
appendage-to-parent coupling and the stiffness is tree-sparse, which lets the
sparse eigen-solver factorise with almost no fill.
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..frames import motion_transform

RIGID_DOF_NAMES = ('x', 'y', 'z', 'rx', 'ry', 'rz')
#: Numbers per stacked array of :meth:`System.component_energies` (a block of appendages).
ENERGY_BLOCK = 1 << 21


@dataclass(frozen=True)
class ComponentInfo:
    """Where a component's coordinates and energies live in the system."""

    name: str
    group: str
    kind: str             # 'module' or 'appendage'
    index: int            # index in station.modules or station.appendages
    dofs: slice           # its own generalised coordinates


class System:
    """
    Assembled station: mass, stiffness and damping matrices and kinematic maps.

    Parameters
    ----------
    station : Station
        A validated model.

    Attributes
    ----------
    mass, stiffness : scipy.sparse.csr_matrix
        M and K in the paper's generalised coordinates (see module docstring).
    component_damping : scipy.sparse.csr_matrix
        Damping from interface damping matrices and appendage damping ratios
        (zero where the model gives none).
    components : list of ComponentInfo
        Modules (primary first) then appendages, in coordinate order.
    modal_stiffness : list of ndarray
        Per appendage, its modal stiffnesses ``modal_masses * omega_rad_s ** 2`` (the
        diagonal of its K block; the strain-energy weights of its modes).

    """

    def __init__(self, station):
        self.station = station
        mods = station.modules
        self.n_modules = len(mods)
        self.n_rigid = 6 * self.n_modules
        self.dof = station.dof
        self._index = {m.name: i for i, m in enumerate(mods)}
        self.parent_index = np.array([-1] + [self._index[m.parent] for m in mods[1:]])
        # Topological order (parents before children); the primary is first.
        order, children = [], {i: [] for i in range(self.n_modules)}
        for i in range(1, self.n_modules):
            children[self.parent_index[i]].append(i)
        stack = [0]
        while stack:
            i = stack.pop()
            order.append(i)
            stack.extend(reversed(children[i]))
        self.topological_order = np.array(order)
        self.depth = np.zeros(self.n_modules, dtype=int)
        for i in order[1:]:
            self.depth[i] = self.depth[self.parent_index[i]] + 1

        # Interface transforms T_i and poses of every module frame in the primary frame.
        self.interface_transform = np.zeros((self.n_modules, 6, 6))
        self.rotation = np.zeros((self.n_modules, 3, 3))
        self.position = np.zeros((self.n_modules, 3))
        self.rotation[0] = np.eye(3)
        for i in order[1:]:
            itf = mods[i].interface
            p = self.parent_index[i]
            self.interface_transform[i] = motion_transform(itf.rotation, itf.position)
            self.rotation[i] = self.rotation[p] @ itf.rotation
            self.position[i] = self.position[p] + self.rotation[p] @ itf.position

        self.components = []
        for i, m in enumerate(mods):
            self.components.append(ComponentInfo(m.name, m.group, 'module', i,
                                                 slice(6 * i, 6 * i + 6)))
        start = self.n_rigid
        self.appendage_parent = np.zeros(len(station.appendages), dtype=int)
        self.mount_transform = np.zeros((len(station.appendages), 6, 6))
        for j, a in enumerate(station.appendages):
            self.components.append(ComponentInfo(a.name, a.group, 'appendage', j,
                                                 slice(start, start + a.mode_count)))
            self.appendage_parent[j] = self._index[a.parent]
            self.mount_transform[j] = motion_transform(a.mount_rotation, a.mount_position)
            start += a.mode_count
        self.component_names = [c.name for c in self.components]
        self.groups = list(dict.fromkeys(c.group for c in self.components))

        self._dof_labels = None

        self._build_absolute()
        self._mass = None
        self._stiffness = None
        self._damping = None

    @property
    def dof_labels(self):
        """Return ``(component, DOF)`` of each generalised coordinate, e.g. ``('A', 'mode 2')``."""
        if self._dof_labels is None:
            labels = [(m.name, d) for m in self.station.modules for d in RIGID_DOF_NAMES]
            for a in self.station.appendages:
                labels += [(a.name, f'mode {n + 1}') for n in range(a.mode_count)]
            self._dof_labels = labels
        return self._dof_labels

    # ------------------------------------------------------------------ absolute coordinates

    def _build_absolute(self):
        """Build M, K, C in absolute coordinates z = [v_0 ... v_N, a] (tree-sparse)."""
        st = self.station
        n = self.dof
        rows, cols, vals = [], [], []
        krows, kcols, kvals = [], [], []
        crows, ccols, cvals = [], [], []

        def add(r, c, v, block):
            # The entries of the block r x c row by row (meshgrid's 'ij' order, raveled).
            block[0].append(np.repeat(r, len(c)))
            block[1].append(np.tile(c, len(r)))
            block[2].append(np.asarray(v).ravel())

        mb, kb, cb = (rows, cols, vals), (krows, kcols, kvals), (crows, ccols, cvals)
        # The 6x6 mass matrices and the modal stiffnesses, kept for component_energies.
        self._mass_matrices = [c.mass_matrix for c in st.modules + st.appendages]
        self.modal_stiffness = [a.modal_masses * a.omega_rad_s ** 2 for a in st.appendages]
        for i, m in enumerate(st.modules):
            idx = np.arange(6 * i, 6 * i + 6)
            add(idx, idx, self._mass_matrices[i], mb)
            if i == 0:
                continue
            # q_i = v_i - T_i v_p: K contribution B^T K_i B with B = [I, -T_i].
            p = self.parent_index[i]
            pidx = np.arange(6 * p, 6 * p + 6)
            b = np.hstack([np.eye(6), -self.interface_transform[i]])
            both = np.concatenate([idx, pidx])
            add(both, both, b.T @ m.interface.stiffness @ b, kb)
            if m.interface.damping is not None:
                add(both, both, b.T @ m.interface.damping @ b, cb)
        for j, a in enumerate(st.appendages):
            p = self.appendage_parent[j]
            pidx = np.arange(6 * p, 6 * p + 6)
            x = self.mount_transform[j]
            add(pidx, pidx, x.T @ self._mass_matrices[self.n_modules + j] @ x, mb)
            sl = self.components[self.n_modules + j].dofs
            aidx = np.arange(sl.start, sl.stop)
            coupling = a.participation @ x          # modes x 6 on the parent's DOF
            add(aidx, pidx, coupling, mb)
            add(pidx, aidx, coupling.T, mb)
            rows.append(aidx)
            cols.append(aidx)
            vals.append(a.modal_masses)
            krows.append(aidx)
            kcols.append(aidx)
            kvals.append(self.modal_stiffness[j])
            if a.damping_ratios is not None:
                crows.append(aidx)
                ccols.append(aidx)
                cvals.append(2.0 * a.damping_ratios * a.modal_masses * a.omega_rad_s)

        def build(block):
            if not block[0]:
                return sp.csr_matrix((n, n))
            mat = sp.coo_matrix((np.concatenate(block[2]),
                                 (np.concatenate(block[0]), np.concatenate(block[1]))),
                                shape=(n, n)).tocsr()
            mat.sum_duplicates()
            return mat

        self.mass_absolute = build(mb)
        self.stiffness_absolute = build(kb)
        self.damping_absolute = build(cb)

    @property
    def kinematic_map(self):
        """
        Sparse G with z = G q (absolute from paper coordinates).

        Rigid part: v = J q_r with J block lower-triangular; modal part: identity.
        """
        if getattr(self, '_g', None) is None:
            blocks = {}
            for i in self.topological_order:
                own = {i: np.eye(6)}
                p = self.parent_index[i]
                if p >= 0:
                    t = self.interface_transform[i]
                    for a, blk in blocks[p].items():
                        own[a] = t @ blk
                blocks[i] = own
            rows, cols, vals = [], [], []
            for i, own in blocks.items():
                for a, blk in own.items():
                    rr, cc = np.meshgrid(np.arange(6 * i, 6 * i + 6),
                                         np.arange(6 * a, 6 * a + 6), indexing='ij')
                    rows.append(rr.ravel())
                    cols.append(cc.ravel())
                    vals.append(blk.ravel())
            modal = np.arange(self.n_rigid, self.dof)
            rows.append(modal)
            cols.append(modal)
            vals.append(np.ones(len(modal)))
            self._g = sp.coo_matrix((np.concatenate(vals),
                                     (np.concatenate(rows), np.concatenate(cols))),
                                    shape=(self.dof, self.dof)).tocsr()
        return self._g

    # ------------------------------------------------------------------ paper coordinates

    @property
    def mass(self):
        """System mass matrix M in the paper's coordinates (sparse, symmetric)."""
        if self._mass is None:
            g = self.kinematic_map
            self._mass = _symmetrise((g.T @ self.mass_absolute @ g).tocsr())
        return self._mass

    @property
    def stiffness(self):
        """System stiffness matrix K in the paper's coordinates (block diagonal)."""
        if self._stiffness is None:
            self._stiffness = self._block_diagonal(
                lambda m: m.interface.stiffness,
                lambda a: a.modal_masses * a.omega_rad_s ** 2)
        return self._stiffness

    @property
    def component_damping(self):
        """Component damping matrix in the paper's coordinates (block diagonal)."""
        if self._damping is None:
            self._damping = self._block_diagonal(
                lambda m: m.interface.damping,
                lambda a: (None if a.damping_ratios is None else
                           2.0 * a.damping_ratios * a.modal_masses * a.omega_rad_s))
        return self._damping

    def _block_diagonal(self, interface_block, modal_diagonal):
        """Assemble a block-diagonal matrix: 6x6 per interface, a diagonal per appendage."""
        blocks = [sp.csr_matrix((6, 6))]
        for m in self.station.modules[1:]:
            blk = interface_block(m)
            blocks.append(sp.csr_matrix(blk) if blk is not None else sp.csr_matrix((6, 6)))
        for a in self.station.appendages:
            diag = modal_diagonal(a)
            blocks.append(sp.diags(diag if diag is not None else np.zeros(a.mode_count)))
        out = sp.block_diag(blocks, format='csr')
        out.eliminate_zeros()
        return out

    def to_absolute(self, x):
        """Map paper coordinates (n,) or (n, k) to absolute coordinates."""
        x = np.asarray(x, dtype=float)
        z = x.copy()
        v = z[:self.n_rigid].reshape((self.n_modules, 6) + x.shape[1:])
        for i in self.topological_order[1:]:
            v[i] += np.tensordot(self.interface_transform[i], v[self.parent_index[i]], 1)
        return z

    def from_absolute(self, z, in_place=False):
        """
        Map absolute coordinates back to paper coordinates (inverse of to_absolute).

        ``in_place``: overwrite ``z`` (a float array) instead of returning a copy.
        """
        z = np.asarray(z, dtype=float)
        if in_place:
            x = z
            z = z[:self.n_rigid].copy()
        else:
            x = z.copy()
        v = z[:self.n_rigid].reshape((self.n_modules, 6) + z.shape[1:])
        q = x[:self.n_rigid].reshape(v.shape)
        for i in range(1, self.n_modules):
            q[i] = v[i] - np.tensordot(self.interface_transform[i], v[self.parent_index[i]], 1)
        return x

    def module_motion(self, x):
        """Absolute small motion of every module frame: array (n_modules, 6[, k])."""
        # Only the rigid DOF (to_absolute leaves the modal coordinates as they are).
        z = self.to_absolute(np.asarray(x, dtype=float)[:self.n_rigid])
        return z.reshape((self.n_modules, 6) + np.shape(x)[1:])

    # ------------------------------------------------------------------ poses

    def module_pose(self, i):
        r"""
        Return the pose of module ``i``'s frame in the primary frame.

        Chained over the interfaces from the primary (identity):
        :math:`R_i = R_p R_{itf}`, :math:`p_i = p_p + R_p x_{itf}`, with
        :math:`(R_{itf}, x_{itf})` the interface pose in the parent's frame.

        Parameters
        ----------
        i : int
            Index in ``station.modules``.

        Returns
        -------
        rotation : ndarray (3, 3)
            Module axes in primary axes (columns).
        position : ndarray (3,)
            Frame origin (m).

        """
        return self.rotation[i].copy(), self.position[i].copy()

    def appendage_pose(self, j):
        r"""
        Return the pose of appendage ``j``'s frame (its mount) in the primary frame.

        :math:`R_j = R_p R_m`, :math:`p_j = p_p + R_p x_m`, where *p* is the
        parent module, :math:`(R_p, p_p)` its pose (:meth:`module_pose`) and
        :math:`(R_m, x_m)` the mount pose in the parent's frame
        (``mount_rotation``, ``mount_position``).

        Parameters
        ----------
        j : int
            Index in ``station.appendages``.

        Returns
        -------
        rotation : ndarray (3, 3)
            Appendage axes in primary axes (columns).
        position : ndarray (3,)
            Mount point (m).

        """
        a = self.station.appendages[j]
        p = self.appendage_parent[j]
        return (self.rotation[p] @ a.mount_rotation,
                self.position[p] + self.rotation[p] @ a.mount_position)

    # ------------------------------------------------------------------ energies per component

    def component_energies(self, x):
        """
        Return kinetic and strain energy measures of each component.

        For coordinate vectors ``x`` (n,) or (n, k), returns ``(kinetic, strain)``,
        each of shape (n_components[, k]), with ``kinetic[c] = x^T M_c x`` and
        ``strain[c] = x^T K_c x`` (no factor 1/2: for a mode shape these are
        proportional to the kinetic and potential energy of the vibration).
        The sums over components equal ``x^T M x`` and ``x^T K x``.
        """
        x = np.asarray(x, dtype=float)
        single = x.ndim == 1
        if single:
            x = x[:, None]
        st = self.station
        v = self.module_motion(x)                          # (N, 6, k)
        kin = np.zeros((len(self.components), x.shape[1]))
        strain = np.zeros_like(kin)
        for i, m in enumerate(st.modules):
            kin[i] = np.einsum('ik,ij,jk->k', v[i], self._mass_matrices[i], v[i])
            if i:
                q = x[6 * i:6 * i + 6]
                strain[i] = np.einsum('ik,ij,jk->k', q, m.interface.stiffness, q)
        self._appendage_energies(x, v, kin, strain)
        if single:
            return kin[:, 0], strain[:, 0]
        return kin, strain

    def _appendage_energies(self, x, v, kin, strain):
        r"""
        Fill the appendages' rows of :meth:`component_energies`.

        The appendages of one mode count at a time, stacked, in blocks of about
        :data:`ENERGY_BLOCK` numbers per array (a station of 30,000 appendages: a few hundred
        stacked products, not 120,000 small ones): ``v_m = X_j v_parent``, then
        :math:`v_m^T M_j v_m + 2 q^T L_j v_m + \sum \mu_n q_n^2` and
        :math:`\sum \mu_n \omega_n^2 q_n^2`.
        """
        st = self.station
        by_count = {}
        for j, a in enumerate(st.appendages):
            by_count.setdefault(a.mode_count, []).append(j)
        k = x.shape[1]
        for n, members in by_count.items():
            members = np.array(members)
            step = max(1, ENERGY_BLOCK // max(1, (n + 6) * k))
            for s in range(0, len(members), step):
                js = members[s:s + step]
                comps = self.n_modules + js
                vm = self.mount_transform[js] @ v[self.appendage_parent[js]]       # (B, 6, k)
                mass = np.array([self._mass_matrices[c] for c in comps])
                rigid = np.einsum('bik,bik->bk', vm, mass @ vm)
                starts = np.array([self.components[c].dofs.start for c in comps])
                amp = x[starts[:, None] + np.arange(n)]                            # (B, n, k)
                amp2 = amp * amp
                part = np.array([st.appendages[j].participation for j in js])      # (B, n, 6)
                mu = np.array([st.appendages[j].modal_masses for j in js])         # (B, n)
                stiff = np.array([self.modal_stiffness[j] for j in js])
                kin[comps] = (rigid + 2.0 * np.einsum('bnk,bnk->bk', amp, part @ vm)
                              + np.einsum('bn,bnk->bk', mu, amp2))
                strain[comps] = np.einsum('bn,bnk->bk', stiff, amp2)

    def component_mass(self, name):
        """Return component ``name``'s contribution M_c to M (sparse, paper coordinates)."""
        c = self.component_names.index(name)
        info = self.components[c]
        st = self.station
        n = self.dof
        if info.kind == 'module':
            idx = np.arange(6 * info.index, 6 * info.index + 6)
            sel = sp.csr_matrix((np.ones(6), (np.arange(6), idx)), shape=(6, n))
            jmap = sel @ self.kinematic_map
            return (jmap.T @ sp.csr_matrix(st.modules[info.index].mass_matrix) @ jmap).tocsr()
        a = st.appendages[info.index]
        p = self.appendage_parent[info.index]
        idx = np.arange(6 * p, 6 * p + 6)
        sel = sp.csr_matrix((np.ones(6), (np.arange(6), idx)), shape=(6, n))
        vm = sp.csr_matrix(self.mount_transform[info.index]) @ sel @ self.kinematic_map
        amodes = np.arange(info.dofs.start, info.dofs.stop)
        ea = sp.csr_matrix((np.ones(len(amodes)), (np.arange(len(amodes)), amodes)),
                           shape=(len(amodes), n))
        g = sp.vstack([vm, ea]).tocsr()
        local = np.block([[a.mass_matrix, a.participation.T],
                          [a.participation, np.diag(a.modal_masses)]])
        return (g.T @ sp.csr_matrix(local) @ g).tocsr()

    def component_stiffness(self, name):
        """Return component ``name``'s contribution K_c to K (sparse, paper coordinates)."""
        info = self.components[self.component_names.index(name)]
        n = self.dof
        if info.kind == 'module' and info.index == 0:
            return sp.csr_matrix((n, n))
        if info.kind == 'module':
            block = self.station.modules[info.index].interface.stiffness
        else:
            a = self.station.appendages[info.index]
            block = np.diag(a.modal_masses * a.omega_rad_s ** 2)
        out = sp.lil_matrix((n, n))
        out[info.dofs, info.dofs] = block
        return out.tocsr()

    # ------------------------------------------------------------------ rigid-body null space

    def zero_mode_basis(self):
        """
        Return a basis (n, n0) of the null space of K in paper coordinates.

        K is block diagonal, so its null space is the primary's 6 DOF plus the
        null space of each singular interface (a mechanism, e.g. a pin); the
        appendage modal stiffnesses are positive.
        """
        first = np.zeros((self.dof, 6))
        first[:6] = np.eye(6)
        cols = [first]
        for i, m in enumerate(self.station.modules[1:], start=1):
            null = interface_null_space(m.interface.stiffness)
            if null.shape[1]:
                block = np.zeros((self.dof, null.shape[1]))
                block[6 * i:6 * i + 6] = null
                cols.append(block)
        return np.hstack(cols)


def interface_null_space(stiffness, rtol=1e-10):
    """Return an orthonormal basis (6, r) of the null space of a 6x6 PSD stiffness."""
    w, v = np.linalg.eigh(stiffness)
    scale = max(w[-1], 0.0)
    if scale == 0.0:
        return v
    return v[:, w <= rtol * scale]


def _symmetrise(mat):
    out = (0.5 * (mat + mat.T)).tocsr()
    out.eliminate_zeros()
    return out


def assemble(station):
    """Assemble ``station`` into a :class:`System`."""
    return System(station)
