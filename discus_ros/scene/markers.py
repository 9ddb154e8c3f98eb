"""
Marker data of a scene, ready for ``visualization_msgs/MarkerArray`` (no ROS here).

:func:`marker_data` lists, for every body of a :class:`~discus_ros.scene.Scene`
(undeformed, or deformed by ``scale * q``), a surface marker and a
``line_list`` of its outlines, then one ``sphere_list`` of the frame origins.
Every point and pose is in the primary module's frame (``frame_id``).
A rigid cylinder or box may be one ``cylinder`` / ``cube`` marker whose pose is
the primitive's centre and the quaternion of its rotation
(:func:`~discus_ros.core.frames.matrix_to_quaternion`; a cylinder's axis is the
pose's z), and whose scale is its size. A triangle list holds the points of its
triangles in triples, a line list the two ends of every polyline segment.
Namespaces are ``<prefix>/<component>`` and ``<prefix>/frames``; ids count
from 0 within each, in the same order on every call, so that a deformed state
replaces the previous one. :mod:`discus_ros.ros.convert` turns the specs into
messages.
"""

from dataclasses import dataclass, field

import numpy as np

from ..core.frames import matrix_to_quaternion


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
