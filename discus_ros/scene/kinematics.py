r"""
The drawable station and its small motion: bodies and their displacements.

:class:`Scene` turns a station into :class:`Body` objects (points, triangles,
polylines) in the **primary module's frame**, and moves them for a vector of
generalised coordinates.

Bodies. A module or appendage with a ``geometry`` becomes one body per
primitive (:mod:`discus_ros.scene.meshes`). Without ``geometry`` it is a stick
figure: a module is drawn as segments from its frame origin to twice its
centre of mass (the far end of a uniform body) and to every point where
something hangs from it (children's interface points, appendage mounts, load
points); an appendage as a line from its mount through its nodes (or, without
nodes, to twice its centre of mass). A local point *x* of module *i* is drawn
at :math:`p_i + R_i x`, of appendage *j* at :math:`p_j + R_j x`, with the poses
of :meth:`System.module_pose <discus_ros.core.modes.assembly.System.module_pose>` and
:meth:`System.appendage_pose <discus_ros.core.modes.assembly.System.appendage_pose>`.

Deformation. For generalised coordinates ``q`` (paper coordinates, see
:mod:`discus_ros.core.modes.assembly`) and a factor ``scale``, every point moves by
``scale * u``, with ``u`` linear in ``q`` (the small-motion theory of the
whole package):

* a point ``x`` of module *i* (module frame): :math:`u = R_i (d_i + \theta_i
  \times x)`, where :math:`[d_i, \theta_i]` is ``System.module_motion(q)[i]``;
* a point ``x`` of appendage *j* (appendage frame): the mount's rigid motion
  :math:`[d_m, \theta_m] = X_j v_p` (``System.mount_transform``, parent motion
  :math:`v_p`) plus the elastic field :math:`y(x) = \sum_n a_n \psi_n(x)` of the
  modal amplitudes :math:`a_n` (:class:`~discus_ros.scene.spine.Spine`), i.e.
  :math:`u = R_j (d_m + \theta_m \times x + y(x))`. An appendage without nodes
  is only carried rigidly.

A rigid cylinder or box keeps its shape when deformed: its centre moves like
a point and its orientation turns by :math:`\exp([s R \theta]_\times)`, the
exact rotation of the scaled rotation vector.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .colors import group_color
from .meshes import add_primitive, Mesh, primitives
from .spine import Spine
from ..core.errors import InputError
from ..core.frames import rotation_vector_to_matrix
from ..core.modes import System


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
        poses = [system.appendage_pose(j) for j in range(len(st.appendages))]
        self._app_rot = [rot for rot, _ in poses]
        self._app_pos = [pos for _, pos in poses]
        for i, m in enumerate(st.modules):
            self._add_component(m, 'module', i)
        for j, a in enumerate(st.appendages):
            self._add_component(a, 'appendage', j)
        self.bodies = [part.body for part in self._parts]
        self.frames = {}
        for i, m in enumerate(st.modules):
            self.frames[m.name] = system.module_pose(i)[1]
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
        spine = Spine(comp) if flexible and comp.nodes else None
        color = group_color(self._group_index[comp.group]) + (1.0,)
        prims = primitives(comp.geometry)
        builds = []
        for geo in prims:
            mesh = Mesh()
            prim = add_primitive(mesh, geo, flexible and spine is not None)
            builds.append((geo['type'], mesh, prim, tuple(geo.get('color', color))))
        if not prims:
            mesh = Mesh()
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
            rot, pos = system.module_pose(index)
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

    def local_points(self, body):
        """Return the points of ``body`` (of :attr:`bodies`) in its component's frame (copy)."""
        return self._part(body).local.copy()

    def is_flexible(self, body):
        """Return whether ``body`` deforms with its appendage's modes (an elastic field)."""
        return self._part(body).psi is not None

    def _part(self, body):
        for part in self._parts:
            if part.body is body:
                return part
        raise InputError(f'not a body of this scene: {body!r}')

    # ---------------------------------------------------------------- motion

    def _motion(self, q):
        """Return per-module motion (N, 6) and per-appendage (mount motion, amplitudes)."""
        system = self.system
        q = np.asarray(q, dtype=float)
        if q.shape != (system.dof,):
            raise InputError(f'expected {system.dof} generalised coordinates, got shape '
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
            raise InputError(f'scale must be finite, got {scale}')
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
