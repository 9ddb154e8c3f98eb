"""
The drawing-only ``geometry`` of modules and appendages: its schema.

``geometry`` gives a component a shape for ``discus plot`` and the RViz
markers; it has no part in the dynamics. It is one primitive (a mapping) or a
list of them, in the component's frame (SI):

* ``cylinder`` -- ``radius``, ``length`` (> 0), ``axis`` (``x``, ``y``, ``z``
  or a non-zero 3-vector, default ``x``), ``position`` of its centre;
* ``box`` -- ``size`` (3 edges > 0), ``position`` of its centre, ``rpy``;
* ``panel`` -- a planar ``outline`` of at least 3 non-collinear points;

each with an optional ``color`` ``[r, g, b]`` or ``[r, g, b, a]`` in 0..1.
See docs/model-format.md, "Geometry (drawing only)".
"""

import numpy as np

from ..inputs import AXES, check_keys, FREE_KEYS, number, vector

#: Primitive type -> (allowed keys, required keys).
GEOMETRY_KEYS = {
    'cylinder': ({'type', 'radius', 'length', 'axis', 'position', 'color'},
                 ('radius', 'length')),
    'box': ({'type', 'size', 'position', 'rpy', 'color'}, ('size',)),
    'panel': ({'type', 'outline', 'color'}, ('outline',)),
}


def parse_geometry(value, where):
    """
    Check a drawing-only ``geometry``: one primitive (a mapping) or a list of them.

    Returns a normalised copy (numbers as floats, defaults filled in): a dict for
    a mapping, a tuple of dicts for a list; see docs/model-format.md.
    """
    if value is None:
        return None
    if isinstance(value, list):
        if not value:
            raise where.error('geometry', 'empty list (leave geometry out for a stick figure)')
        return tuple(_primitive(v, where, f'geometry[{i}]') for i, v in enumerate(value))
    return _primitive(value, where, 'geometry')


def _primitive(value, where, fld):
    if not isinstance(value, dict) or value.get('type') not in GEOMETRY_KEYS:
        raise where.error(fld + ('.type' if isinstance(value, dict) else ''),
                          'expected a mapping with type cylinder, box or panel')
    shape = value['type']
    allowed, required = GEOMETRY_KEYS[shape]
    check_keys(value, allowed, required, where, fld + '.', FREE_KEYS)
    out = {'type': shape}
    if shape == 'cylinder':
        out['radius'] = number(value['radius'], where, fld + '.radius', positive=True)
        out['length'] = number(value['length'], where, fld + '.length', positive=True)
        axis = value.get('axis', 'x')
        if isinstance(axis, str) and axis in AXES:
            vec = np.eye(3)[AXES[axis]]
        elif isinstance(axis, (list, tuple)):
            vec = vector(axis, 3, where, fld + '.axis')
            if np.linalg.norm(vec) == 0.0:
                raise where.error(fld + '.axis', 'must not be the zero vector')
        else:
            raise where.error(fld + '.axis', f'expected x, y, z or a 3-vector, got {axis!r}')
        out['axis'] = [float(v) for v in vec / np.linalg.norm(vec)]
    elif shape == 'box':
        out['size'] = vector(value['size'], 3, where, fld + '.size', positive=True).tolist()
        out['rpy'] = vector(value.get('rpy', [0.0] * 3), 3, where, fld + '.rpy').tolist()
    else:
        pts = value['outline']
        if not isinstance(pts, list) or len(pts) < 3:
            raise where.error(fld + '.outline', 'expected a list of at least 3 points [x, y, z]')
        arr = np.array([vector(p, 3, where, f'{fld}.outline[{i}]') for i, p in enumerate(pts)])
        edges = arr - arr[0]
        span = max(np.max(np.linalg.norm(edges, axis=1)), 1e-300)
        if np.linalg.norm(np.cross(edges[:, None], edges[None, :]), axis=2).max() \
                <= 1e-9 * span ** 2:
            raise where.error(fld + '.outline', 'points are collinear (a panel needs an area)')
        out['outline'] = arr.tolist()
    if shape != 'panel':
        out['position'] = vector(value.get('position', [0.0] * 3), 3, where,
                                 fld + '.position').tolist()
    if 'color' in value:
        col = value['color']
        if not isinstance(col, list) or len(col) not in (3, 4):
            raise where.error(fld + '.color', 'expected [r, g, b] or [r, g, b, a] in 0..1')
        col = vector(col, len(col), where, fld + '.color', nonnegative=True)
        if np.any(col > 1.0):
            raise where.error(fld + '.color', f'components must be in 0..1, got {col.tolist()}')
        out['color'] = col.tolist() + [1.0] * (4 - len(col))
    return out
