r"""
Surface meshes of the drawing primitives, in a component's own frame.

A ``geometry`` entry (docs/model-format.md, "Geometry (drawing only)") becomes
points, triangles and polylines (:class:`Mesh`). A rigid component's mesh is
as coarse as its shape allows; a flexible one (an appendage with an elastic
field) is subdivided so that it bends smoothly.

* **Cylinder** of radius *r*, length *l*, centre *c*, unit axis *a*: with an
  orthonormal :math:`(b_1, b_2, a)` (:math:`b_1` the frame axis least aligned
  with *a*, made orthogonal to it), the rings

  .. math:: p_{jk} = c + s_j a + r(\cos\phi_k b_1 + \sin\phi_k b_2),\quad
            \phi_k = 2\pi k / n,

  with *n* = :data:`CYLINDER_SIDES` and :math:`s_j` evenly spaced over
  :math:`[-l/2, l/2]` (2 rings, or :data:`FLEX_SEGMENTS` + 1 when flexible);
  two end caps fanned from :math:`c \pm (l/2) a`. As one shape:
  rotation :math:`[b_1\ b_2\ a]`, size :math:`(2r, 2r, l)`.
* **Box** of size *s*, orientation *R* (from ``rpy``), centre *c*: the points
  :math:`c + R (u \circ s / 2)` with *u* on the faces of :math:`[-1, 1]^3`,
  each face a grid of :math:`\lceil F s_k / \max s \rceil` cells along axis *k*
  when flexible (*F* = :data:`FLEX_SEGMENTS`), one cell otherwise.
* **Panel**, a planar polygon: triangles fanned from the centroid *g* of its
  boundary points *b*; when flexible the boundary is resampled at steps of
  (perimeter / 8 *F*) and filled with the rings :math:`g + t (b - g)`,
  :math:`t = 1/6, \ldots, 1`.
"""

import math

import numpy as np

from ..core.frames import rpy_to_matrix

#: Sides of a cylinder mesh.
CYLINDER_SIDES = 32
#: Subdivisions along a flexible (appendage) primitive, so that it bends smoothly.
FLEX_SEGMENTS = 12


class Mesh:
    """Points, triangles and polylines being built (local frame of a component)."""

    def __init__(self):
        self.points = []
        self.triangles = []
        self.lines = []
        self.count = 0

    def add(self, pts):
        """Append points (..., 3); return their indices."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        idx = np.arange(self.count, self.count + len(pts))
        self.points.append(pts)
        self.count += len(pts)
        return idx

    def arrays(self):
        """Return ``(points (P, 3), triangles (T, 3), tuple of polylines)``."""
        pts = np.vstack(self.points) if self.points else np.zeros((0, 3))
        tri = np.array(self.triangles, dtype=int).reshape(-1, 3)
        return pts, tri, tuple(np.asarray(line, dtype=int) for line in self.lines)


def primitives(geometry):
    """Return a component's ``geometry`` as a tuple of entries (empty for None)."""
    if geometry is None:
        return ()
    return (geometry,) if isinstance(geometry, dict) else tuple(geometry)


def add_primitive(mesh, geo, flexible):
    """
    Add primitive ``geo`` to ``mesh``; return it as one shape, if it is one.

    Parameters
    ----------
    mesh : Mesh
        The mesh being built.
    geo : dict
        One normalised geometry entry (``type`` cylinder, box or panel).
    flexible : bool
        Subdivide for bending (see the module docstring).

    Returns
    -------
    dict or None
        For a cylinder or a box: ``center`` (3,), ``rotation`` (3, 3) (a
        cylinder's axis in the third column) and ``size`` (3,); None for a panel.

    """
    return _BUILDERS[geo['type']](mesh, geo, flexible)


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
