r"""
Drawable scene of a station, undeformed or deformed by a generalised-coordinate vector.

No ROS and no matplotlib here: this module turns a station into bodies made of
points, triangles and polylines, all in the **primary module's frame** (the
``frame_id`` of every marker). :mod:`discus_ros.plotting` projects them into
three orthogonal views; :func:`marker_data` gives the same content in a form
ready for ``visualization_msgs/MarkerArray``.

Bodies. A module or appendage with a ``geometry`` (docs/model-format.md,
"Geometry (drawing only)") becomes one body per primitive: a cylinder, a box
or a panel (a planar polygon). Without ``geometry`` it is a stick figure: a
module is drawn as segments from its frame origin to twice its centre of mass
(the far end of a uniform body) and to every point where something hangs from
it (children's interface points, appendage mounts, load points); an appendage
as a line from its mount through its nodes (or, without nodes, to twice its
centre of mass).

Deformation. For generalised coordinates ``q`` (paper coordinates, see
:mod:`discus_ros.core.assembly`) and a factor ``scale``, every point moves by
``scale * u``, with ``u`` linear in ``q`` (the small-motion theory of the
whole package):

* a point ``x`` of module *i* (module frame): :math:`u = R_i (d_i + \theta_i
  \times x)`, where :math:`[d_i, \theta_i]` is ``System.module_motion(q)[i]``
  and :math:`R_i` the module's orientation in the primary frame;
* a point ``x`` of appendage *j* (appendage frame): the mount's rigid motion
  :math:`[d_m, \theta_m] = X_j v_p` plus the elastic field
  :math:`y(x) = \sum_n a_n \psi_n(x)`, i.e. :math:`u = R_j (d_m + \theta_m
  \times x + y(x))`.

The elastic field comes from the node shapes ``[t, r]``: the nodes are chained
into a spine starting at the root (clamped, unless a node sits at the mount
point: then that node's shapes give the root's motion); along each spine segment the
displacement is a cubic Hermite interpolation whose end slopes are
:math:`r \times e` (``e`` the segment direction), and the rotation is linear; a
point off the spine takes the spine's motion at its closest spine point ``c``
plus :math:`r(c) \times (x - c)`. At a node this reproduces the node's shape
exactly, a cubic deflection along a straight spine is reproduced exactly, and
the root does not move. An appendage without nodes is only carried rigidly.
"""

from dataclasses import dataclass, field
import math
from typing import Optional

import numpy as np

from .core.assembly import System
from .core.errors import InputError
from .core.frames import matrix_to_quaternion, rotation_vector_to_matrix, rpy_to_matrix

#: Colours (RGB, 0..1) given to the groups in the order of ``System.groups`` (matplotlib's
#: tab10 palette); the plots and the markers use the same ones.
GROUP_COLORS = (
    (0.122, 0.467, 0.706), (1.000, 0.498, 0.055), (0.173, 0.627, 0.173),
    (0.839, 0.153, 0.157), (0.580, 0.404, 0.741), (0.549, 0.337, 0.294),
    (0.890, 0.467, 0.761), (0.498, 0.498, 0.498), (0.737, 0.741, 0.133),
    (0.090, 0.745, 0.812),
)

#: Sides of a cylinder mesh.
CYLINDER_SIDES = 32
#: Subdivisions along a flexible (appendage) primitive, so that it bends smoothly.
FLEX_SEGMENTS = 12


def group_color(index):
    """Return the RGB colour of group number ``index`` (cycling through :data:`GROUP_COLORS`)."""
    return GROUP_COLORS[index % len(GROUP_COLORS)]


@dataclass(frozen=True)
class Body:
    """
    One drawable part of a component, in the primary module's frame.

    Attributes
    ----------
    component, group : str
        Module or appendage name and its group.
    kind : str
        ``'module'`` (rigid) or ``'appendage'`` (flexible).
    shape : str
        ``'cylinder'``, ``'box'``, ``'panel'`` or ``'stick'``.
    points : ndarray (P, 3)
        Vertices (m).
    triangles : ndarray (T, 3) of int
        Surface triangles (indices into ``points``); empty for a stick.
    lines : tuple of ndarray of int
        Polylines (indices into ``points``): outlines, generators, sticks.
    color : tuple
        RGBA in 0..1.
    primitive : dict or None
        For a rigid cylinder or box: ``center`` (3,), ``rotation`` (3, 3)
        whose third column is a cylinder's axis, ``size`` (3,) (cylinder:
        diameter, diameter, length); the same as the mesh, as one shape.

    """

    component: str
    group: str
    kind: str
    shape: str
    points: np.ndarray
    triangles: np.ndarray
    lines: tuple
    color: tuple
    primitive: Optional[dict] = None


@dataclass(frozen=True)
class MarkerSpec:
    """
    One marker, ready for ``visualization_msgs/Marker``.

    Attributes
    ----------
    namespace : str
        ``<prefix>/<component>`` (prefix ``station`` or ``deformed`` by default),
        or ``<prefix>/frames`` for the frame-origin spheres.
    marker_id : int
        Unique within the namespace, stable between calls on the same scene.
    kind : str
        ``'line_list'`` (``points`` in pairs), ``'triangle_list'`` (``points``
        in triples), ``'sphere_list'``, ``'cylinder'`` or ``'cube'``.
    frame_id : str
        The primary module's frame (every point and pose is in it).
    points : ndarray (N, 3)
        Finite points (m); empty for ``cylinder`` and ``cube``.
    color : tuple
        RGBA in 0..1.
    position : ndarray (3,)
        Pose position (zero for the lists, whose points carry the geometry).
    orientation : ndarray (4,)
        Pose quaternion ``[x, y, z, w]``; a cylinder's axis is the pose's z.
    scale : ndarray (3,)
        Marker scale: line width in ``scale[0]`` (line_list), sphere diameter
        (sphere_list), ``1, 1, 1`` (triangle_list), diameter, diameter, length
        (cylinder), box size (cube).
    component : str
        Module or appendage drawn ('' for the frame spheres).

    """

    namespace: str
    marker_id: int
    kind: str
    frame_id: str
    points: np.ndarray
    color: tuple
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    component: str = ''


# --------------------------------------------------------------------------- mesh builders

class _Mesh:
    """Points, triangles and polylines being built (local frame of a component)."""

    def __init__(self):
        self.points = []
        self.triangles = []
        self.lines = []
        self.count = 0

    def add(self, pts):
        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        idx = np.arange(self.count, self.count + len(pts))
        self.points.append(pts)
        self.count += len(pts)
        return idx

    def arrays(self):
        pts = np.vstack(self.points) if self.points else np.zeros((0, 3))
        tri = np.array(self.triangles, dtype=int).reshape(-1, 3)
        return pts, tri, tuple(np.asarray(line, dtype=int) for line in self.lines)


def _basis(axis):
    """Return an orthonormal (b1, b2, axis) with b1, b2 along frame axes where possible."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = int(np.argmin(np.abs(a)))
    e = np.eye(3)[k]
    b1 = e - np.dot(e, a) * a
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(a, b1)
    return b1, b2, a


def _grid_triangles(mesh, idx, rows, cols, closed_cols=False):
    """Add the triangles of a rows x cols grid of point indices ``idx`` (row-major)."""
    grid = np.asarray(idx).reshape(rows, cols)
    ncol = cols if closed_cols else cols - 1
    for r in range(rows - 1):
        for c in range(ncol):
            c2 = (c + 1) % cols
            a, b, d, e = grid[r, c], grid[r, c2], grid[r + 1, c], grid[r + 1, c2]
            mesh.triangles += [(a, b, e), (a, e, d)]


def _cylinder(mesh, geo, flexible):
    r, length = geo['radius'], geo['length']
    b1, b2, a = _basis(geo['axis'])
    center = np.asarray(geo['position'], dtype=float)
    n = CYLINDER_SIDES
    phi = 2.0 * np.pi * np.arange(n) / n
    ring = r * (np.outer(np.cos(phi), b1) + np.outer(np.sin(phi), b2))
    rings = FLEX_SEGMENTS + 1 if flexible else 2
    s = np.linspace(-0.5, 0.5, rings) * length
    pts = center + s[:, None, None] * a + ring[None]
    idx = mesh.add(pts)
    _grid_triangles(mesh, idx, rings, n, closed_cols=True)
    grid = idx.reshape(rings, n)
    for end, sign in ((0, -1.0), (rings - 1, 1.0)):
        c = mesh.add(center + sign * 0.5 * length * a)[0]
        row = grid[end]
        for k in range(n):
            mesh.triangles.append((c, row[(k + 1) % n], row[k]))
        mesh.lines.append(np.append(row, row[0]))
    for k in range(0, n, n // 4):
        mesh.lines.append(grid[:, k])
    rot = np.column_stack([b1, b2, a])
    return {'center': center, 'rotation': rot, 'size': np.array([2 * r, 2 * r, length])}


def _box(mesh, geo, flexible):
    size = np.asarray(geo['size'], dtype=float)
    rot = rpy_to_matrix(geo['rpy'])
    center = np.asarray(geo['position'], dtype=float)
    if flexible:
        div = np.maximum(1, np.ceil(FLEX_SEGMENTS * size / size.max())).astype(int)
    else:
        div = np.ones(3, dtype=int)
    half = 0.5 * size

    def local(u):
        return center + (u * half) @ rot.T

    # Six faces, each a grid over the two other axes.
    for ax in range(3):
        o1, o2 = [k for k in range(3) if k != ax]
        for sign in (-1.0, 1.0):
            g1 = np.linspace(-1.0, 1.0, div[o1] + 1)
            g2 = np.linspace(-1.0, 1.0, div[o2] + 1)
            uu = np.zeros((len(g1), len(g2), 3))
            uu[..., ax] = sign
            uu[..., o1] = g1[:, None]
            uu[..., o2] = g2[None, :]
            idx = mesh.add(local(uu.reshape(-1, 3)))
            _grid_triangles(mesh, idx, len(g1), len(g2))
    # Twelve edges, sampled like the faces.
    for ax in range(3):
        o1, o2 = [k for k in range(3) if k != ax]
        g = np.linspace(-1.0, 1.0, div[ax] + 1)
        for s1 in (-1.0, 1.0):
            for s2 in (-1.0, 1.0):
                uu = np.zeros((len(g), 3))
                uu[:, ax] = g
                uu[:, o1] = s1
                uu[:, o2] = s2
                mesh.lines.append(mesh.add(local(uu)))
    return {'center': center, 'rotation': rot, 'size': size}


def _panel(mesh, geo, flexible):
    outline = np.asarray(geo['outline'], dtype=float)
    loop = np.vstack([outline, outline[:1]])
    if flexible:
        lengths = np.linalg.norm(np.diff(loop, axis=0), axis=1)
        step = lengths.sum() / (8 * FLEX_SEGMENTS)
        boundary = []
        for k in range(len(outline)):
            m = max(1, int(math.ceil(lengths[k] / step)))
            t = np.arange(m) / m
            boundary.append(loop[k] + t[:, None] * (loop[k + 1] - loop[k]))
        boundary = np.vstack(boundary)
        rings = 6
    else:
        boundary = outline
        rings = 1
    centroid = boundary.mean(axis=0)
    c = mesh.add(centroid)[0]
    t = np.arange(1, rings + 1) / rings
    idx = mesh.add(centroid + t[:, None, None] * (boundary - centroid)[None])
    n = len(boundary)
    grid = idx.reshape(rings, n)
    for k in range(n):
        mesh.triangles.append((c, grid[0, k], grid[0, (k + 1) % n]))
    _grid_triangles(mesh, idx, rings, n, closed_cols=True)
    mesh.lines.append(np.append(grid[-1], grid[-1, 0]))


_BUILDERS = {'cylinder': _cylinder, 'box': _box, 'panel': _panel}


def _primitives(geometry):
    if geometry is None:
        return ()
    return (geometry,) if isinstance(geometry, dict) else tuple(geometry)


# --------------------------------------------------------------------------- elastic field

class _Spine:
    """Interpolated elastic field of an appendage from its node shapes (appendage frame)."""

    def __init__(self, appendage):
        nodes = list(appendage.nodes)
        # A node at the mount point gives the root's motion (else the root is clamped).
        extent = max([np.linalg.norm(nd.position) for nd in nodes] + [1e-300])
        roots = [nd for nd in nodes if np.linalg.norm(nd.position) <= 1e-9 * extent]
        nodes = [nd for nd in nodes if all(nd is not r for r in roots)]
        chain, here = [], np.zeros(3)
        while nodes:
            k = int(np.argmin([np.linalg.norm(nd.position - here) for nd in nodes]))
            here = nodes[k].position
            chain.append(nodes.pop(k))
        n_modes = appendage.mode_count
        self.points = np.vstack([np.zeros(3)] + [nd.position for nd in chain])
        self.t = np.zeros((len(self.points), n_modes, 3))
        self.r = np.zeros_like(self.t)
        for k, nd in enumerate(roots[:1] + chain, start=0 if roots else 1):
            self.t[k] = nd.shapes[:, :3]
            self.r[k] = nd.shapes[:, 3:]
        # Slopes du/ds at both ends of each segment: r x e, or (for a node whose shapes give
        # no rotation) a finite difference of the translations.
        seg = np.diff(self.points, axis=0)
        self.length = np.linalg.norm(seg, axis=1)
        self.dir = seg / np.maximum(self.length, 1e-300)[:, None]
        n_seg = len(seg)
        self.slope = np.zeros((n_seg, 2, n_modes, 3))
        has_rot = np.any(self.r != 0.0, axis=(1, 2))
        for s in range(n_seg):
            for end, k in ((0, s), (1, s + 1)):
                if has_rot[k] or k == 0:    # a clamped root has zero slope
                    self.slope[s, end] = np.cross(self.r[k], self.dir[s])
                else:
                    lo, hi = max(k - 1, 0), min(k + 1, len(self.points) - 1)
                    span = np.linalg.norm(self.points[hi] - self.points[lo])
                    if span > 0.0:
                        self.slope[s, end] = (self.t[hi] - self.t[lo]) / span

    def sample(self, per_segment=10):
        """Return points along the spine (root first), ``per_segment`` pieces per segment."""
        out = [self.points[:1]]
        for s in range(len(self.length)):
            u = np.arange(1, per_segment + 1) / per_segment
            out.append(self.points[s] + u[:, None] * (self.points[s + 1] - self.points[s]))
        return np.vstack(out)

    def field(self, x):
        """Return psi (P, n_modes, 3): displacement of points ``x`` per unit modal amplitude."""
        x = np.asarray(x, dtype=float).reshape(-1, 3)
        n_modes = self.t.shape[1]
        out = np.zeros((len(x), n_modes, 3))
        valid = np.nonzero(self.length > 0.0)[0]
        if len(valid) == 0:
            return out
        # Closest point on every (non-degenerate) segment; keep the nearest segment.
        a = self.points[valid]
        e = self.points[valid + 1] - a
        s = np.einsum('psk,sk->ps', x[:, None, :] - a[None], e) / np.einsum('sk,sk->s', e, e)
        s = np.clip(s, 0.0, 1.0)
        closest = a[None] + s[..., None] * e[None]
        best = np.argmin(np.linalg.norm(x[:, None, :] - closest, axis=2), axis=1)
        rows = np.arange(len(x))
        seg = valid[best]
        u = s[rows, best]
        c = closest[rows, best]
        h00 = 2 * u ** 3 - 3 * u ** 2 + 1
        h10 = u ** 3 - 2 * u ** 2 + u
        h01 = -2 * u ** 3 + 3 * u ** 2
        h11 = u ** 3 - u ** 2
        length = self.length[seg][:, None, None]
        disp = (h00[:, None, None] * self.t[seg] + h10[:, None, None] * length
                * self.slope[seg, 0] + h01[:, None, None] * self.t[seg + 1]
                + h11[:, None, None] * length * self.slope[seg, 1])
        rot = (1.0 - u)[:, None, None] * self.r[seg] + u[:, None, None] * self.r[seg + 1]
        out[:] = disp + np.cross(rot, (x - c)[:, None, :])
        return out


# --------------------------------------------------------------------------- the scene

@dataclass
class _Part:
    """A body with what it takes to move it (internal)."""

    body: Body
    local: np.ndarray          # points in the component frame
    owner: int                 # module index (rigid) or -1
    appendage: int             # appendage index or -1
    psi: Optional[np.ndarray]  # (P, n_modes, 3) elastic field at the points (appendages)
    primitive_local: Optional[dict] = None


class Scene:
    """
    The drawable station: bodies in the primary module's frame.

    Parameters
    ----------
    model : Station or System
        The station (assembled here if needed).

    Attributes
    ----------
    system : System
    frame_id : str
        Name of the primary module: the frame of every point.
    bodies : list of Body
        The undeformed station.
    frames : dict
        Frame name -> origin (3,) in the primary frame: every module, every
        appendage mount (``<appendage>``) and node (``<appendage>/<node>``).

    """

    def __init__(self, model):
        system = model if isinstance(model, System) else System(model)
        self.system = system
        st = system.station
        self.frame_id = st.primary.name
        self._group_index = {g: k for k, g in enumerate(system.groups)}
        self._parts = []
        # Poses of the appendage frames in the primary frame.
        self._app_rot, self._app_pos = [], []
        for j, a in enumerate(st.appendages):
            p = system.appendage_parent[j]
            self._app_rot.append(system.rotation[p] @ a.mount_rotation)
            self._app_pos.append(system.position[p] + system.rotation[p] @ a.mount_position)
        for i, m in enumerate(st.modules):
            self._add_component(m, 'module', i)
        for j, a in enumerate(st.appendages):
            self._add_component(a, 'appendage', j)
        self.bodies = [part.body for part in self._parts]
        self.frames = {}
        for i, m in enumerate(st.modules):
            self.frames[m.name] = system.position[i].copy()
        for j, a in enumerate(st.appendages):
            self.frames[a.name] = self._app_pos[j].copy()
            for nd in a.nodes:
                self.frames[f'{a.name}/{nd.name}'] = (self._app_pos[j]
                                                      + self._app_rot[j] @ nd.position)
        allpts = np.vstack([b.points for b in self.bodies] + [np.zeros((1, 3))])
        self.bounds = np.array([allpts.min(axis=0), allpts.max(axis=0)])
        #: Largest extent of the undeformed station (m), at least 1 mm.
        self.size = max(float(np.max(self.bounds[1] - self.bounds[0])), 1e-3)

    # ---------------------------------------------------------------- building

    def _add_component(self, comp, kind, index):
        system = self.system
        st = system.station
        flexible = kind == 'appendage'
        spine = _Spine(comp) if flexible and comp.nodes else None
        color = group_color(self._group_index[comp.group]) + (1.0,)
        prims = _primitives(comp.geometry)
        builds = []
        for geo in prims:
            mesh = _Mesh()
            prim = _BUILDERS[geo['type']](mesh, geo, flexible and spine is not None)
            builds.append((geo['type'], mesh, prim, tuple(geo.get('color', color))))
        if not prims:
            mesh = _Mesh()
            if flexible:
                if spine is not None:
                    pts = spine.sample()
                else:
                    tip = 2.0 * comp.center_of_mass
                    pts = np.vstack([np.zeros(3), tip])
                mesh.lines.append(mesh.add(pts))
            else:
                origin = mesh.add(np.zeros(3))[0]
                targets = [2.0 * comp.center_of_mass]
                targets += [m.interface.position for m in st.modules if m.parent == comp.name]
                targets += [a.mount_position for a in st.appendages if a.parent == comp.name]
                targets += [p.position for p in st.load_points if p.parent == comp.name]
                for t in targets:
                    if np.linalg.norm(t) > 0.0:
                        mesh.lines.append(np.array([origin, mesh.add(t)[0]]))
            builds.append(('stick', mesh, None, color))
        if flexible:
            rot, pos = self._app_rot[index], self._app_pos[index]
        else:
            rot, pos = system.rotation[index], system.position[index]
        for shape, mesh, prim, col in builds:
            local, tri, lines = mesh.arrays()
            points = pos + local @ rot.T
            primitive = None
            if prim is not None and (not flexible or spine is None):
                primitive = {'center': pos + rot @ prim['center'],
                             'rotation': rot @ prim['rotation'], 'size': prim['size']}
            body = Body(comp.name, comp.group, kind, shape, points, tri, lines,
                        tuple(float(c) for c in col), primitive)
            psi = spine.field(local) if spine is not None else None
            self._parts.append(_Part(body, local, -1 if flexible else index,
                                     index if flexible else -1, psi, prim))

    # ---------------------------------------------------------------- motion

    def _motion(self, q):
        """Return per-module motion (N, 6) and per-appendage (mount motion, amplitudes)."""
        system = self.system
        q = np.asarray(q, dtype=float)
        if q.shape != (system.dof,):
            raise ValueError(f'expected {system.dof} generalised coordinates, got shape '
                             f'{q.shape}')
        v = system.module_motion(q)
        mounts = [system.mount_transform[j] @ v[system.appendage_parent[j]]
                  for j in range(len(system.station.appendages))]
        amps = [q[system.components[system.n_modules + j].dofs]
                for j in range(len(system.station.appendages))]
        return v, mounts, amps

    def displacements(self, q):
        """
        Return the displacement (P, 3) of every body's points for coordinates ``q``.

        In the primary frame (m), one array per body of :attr:`bodies`,
        for ``scale`` 1 (the deformed point is ``point + scale * u``).
        """
        v, mounts, amps = self._motion(q)
        out = []
        for part in self._parts:
            if part.owner >= 0:
                i = part.owner
                d, th = v[i, :3], v[i, 3:]
                rot = self.system.rotation[i]
            else:
                j = part.appendage
                d, th = mounts[j][:3], mounts[j][3:]
                rot = self._app_rot[j]
            local = d + np.cross(th, part.local)
            if part.psi is not None:
                local = local + np.einsum('pnk,n->pk', part.psi, amps[part.appendage])
            out.append(local @ rot.T)
        return out

    def frame_displacements(self, q):
        """Return frame name -> displacement (3,) of its origin (m, primary frame)."""
        v, mounts, amps = self._motion(q)
        st = self.system.station
        out = {}
        for i, m in enumerate(st.modules):
            out[m.name] = self.system.rotation[i] @ v[i, :3]
        for j, a in enumerate(st.appendages):
            d, th = mounts[j][:3], mounts[j][3:]
            out[a.name] = self._app_rot[j] @ d
            for nd in a.nodes:
                local = d + np.cross(th, nd.position) + nd.shapes[:, :3].T @ amps[j]
                out[f'{a.name}/{nd.name}'] = self._app_rot[j] @ local
        return out

    def rotations(self, q):
        """Return the small rotation vectors (K, 3) of every module and appendage node (rad)."""
        v, mounts, amps = self._motion(q)
        out = [v[:, 3:]]
        for j, a in enumerate(self.system.station.appendages):
            out.append(mounts[j][None, 3:])
            for nd in a.nodes:
                out.append((mounts[j][3:] + nd.shapes[:, 3:].T @ amps[j])[None])
        return np.vstack(out)

    def auto_scale(self, q, fraction=0.12, max_rotation=0.25):
        """
        Return a magnification that makes the motion ``q`` clearly visible.

        The largest displacement becomes ``fraction`` of :attr:`size`, unless
        a rotation (of a module or an appendage node) would then exceed
        ``max_rotation`` rad, beyond which a linearised drawing distorts.
        """
        peak = max((float(np.max(np.linalg.norm(u, axis=1))) for u in self.displacements(q)
                    if len(u)), default=0.0)
        if peak <= 0.0:
            return 0.0
        scale = fraction * self.size / peak
        turn = float(np.max(np.linalg.norm(self.rotations(q), axis=1)))
        if turn > 0.0:
            scale = min(scale, max_rotation / turn)
        return scale

    def deformed(self, q, scale=1.0):
        """
        Return the bodies deformed by ``scale * q``.

        Rigid primitives keep their shape: their centre moves with the module
        and their orientation turns by the module's rotation (exact rotation
        matrix of the scaled rotation vector), while the mesh points move
        linearly (see the module docstring).
        """
        if not math.isfinite(scale):
            raise ValueError(f'scale must be finite, got {scale}')
        v, mounts, _ = self._motion(q)
        out = []
        for part, u in zip(self._parts, self.displacements(q)):
            body = part.body
            primitive = None
            if body.primitive is not None:
                if part.owner >= 0:
                    d, th = v[part.owner, :3], v[part.owner, 3:]
                    rot = self.system.rotation[part.owner]
                else:
                    d, th = mounts[part.appendage][:3], mounts[part.appendage][3:]
                    rot = self._app_rot[part.appendage]
                c_local = part.primitive_local['center']
                turn = rotation_vector_to_matrix(scale * (rot @ th))
                primitive = {'center': body.primitive['center']
                             + scale * (rot @ (d + np.cross(th, c_local))),
                             'rotation': turn @ body.primitive['rotation'],
                             'size': body.primitive['size']}
            out.append(Body(body.component, body.group, body.kind, body.shape,
                            body.points + scale * u, body.triangles, body.lines, body.color,
                            primitive))
        return out


def mode_vector(result, mode):
    """Return the shape of elastic mode ``mode`` (numbered from 1) of a ModalResult."""
    if isinstance(mode, bool) or not isinstance(mode, (int, np.integer)) or \
            not 1 <= mode <= result.count:
        raise InputError(f'mode {mode!r} out of range: the model has {result.count} elastic '
                         f'modes (numbered 1 to {result.count})')
    return result.shapes[:, mode - 1]


# --------------------------------------------------------------------------- markers

def marker_data(scene, q=None, scale=1.0, prefix=None, alpha=None, line_width=None,
                primitives=True):
    """
    Return the markers of the station, undeformed or deformed by ``scale * q``.

    Parameters
    ----------
    scene : Scene
        The station's scene (build it once per model).
    q : ndarray (n,), optional
        Generalised coordinates (paper coordinates); None for the undeformed station.
    scale : float
        Magnification of ``q``.
    prefix : str, optional
        Namespace prefix: default ``'station'`` (undeformed) or ``'deformed'``.
    alpha : float, optional
        Opacity of the surfaces: default 0.5 undeformed, 1.0 deformed.
    line_width : float, optional
        Width of the lines (m); default 0.4 % of the station size, at least 1 cm.
    primitives : bool
        Draw rigid cylinders and boxes as single ``cylinder`` / ``cube``
        markers (else as triangle lists, like the flexible ones).

    Returns
    -------
    list of MarkerSpec
        Per body: a surface marker (unless it is a stick) and a ``line_list`` of
        its outlines; then one ``sphere_list`` of the frame origins. Namespaces are
        ``<prefix>/<component>`` and ``<prefix>/frames``; ids count from 0 within
        each namespace and are the same on every call for the same scene.

    """
    deformed = q is not None
    prefix = prefix or ('deformed' if deformed else 'station')
    alpha = (1.0 if deformed else 0.5) if alpha is None else float(alpha)
    width = max(0.01, 0.004 * scene.size) if line_width is None else float(line_width)
    bodies = scene.deformed(q, scale) if deformed else scene.bodies
    frames = dict(scene.frames)
    if deformed:
        for name, u in scene.frame_displacements(q).items():
            frames[name] = frames[name] + scale * u
    out = []
    ids = {}

    def add(ns, **kw):
        ids[ns] = ids.get(ns, -1) + 1
        out.append(MarkerSpec(namespace=ns, marker_id=ids[ns], frame_id=scene.frame_id, **kw))

    for body in bodies:
        ns = f'{prefix}/{body.component}'
        rgb = body.color[:3]
        surface = rgb + (alpha * body.color[3],)
        if body.primitive is not None and primitives:
            prim = body.primitive
            add(ns, kind='cylinder' if body.shape == 'cylinder' else 'cube',
                points=np.zeros((0, 3)), color=surface, position=prim['center'].copy(),
                orientation=matrix_to_quaternion(prim['rotation']), scale=prim['size'].copy(),
                component=body.component)
        elif len(body.triangles):
            add(ns, kind='triangle_list', points=body.points[body.triangles].reshape(-1, 3),
                color=surface, component=body.component)
        pairs = [np.column_stack([line[:-1], line[1:]]).ravel() for line in body.lines
                 if len(line) > 1]
        if pairs:
            edge = tuple(0.6 * c for c in rgb) if body.shape != 'stick' else rgb
            add(ns, kind='line_list', points=body.points[np.concatenate(pairs)],
                color=edge + (1.0,), scale=np.array([width, width, width]),
                component=body.component)
    add(f'{prefix}/frames', kind='sphere_list', points=np.array(list(frames.values())),
        color=(0.2, 0.2, 0.2, 1.0), scale=np.full(3, 2.5 * width))
    return out
