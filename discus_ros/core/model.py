"""
Station model: reading, validating and holding a DISCUS station description.

A station is a tree of rigid modules joined by massless 6x6 elastic interfaces,
plus flexible appendages cantilevered on rigid modules and described by their
cantilever modes. The file format is documented in docs/model-format.md; the
conventions for frames, DOF order and signs are in :mod:`discus_ros.core.frames`.

:func:`load_model` reads a YAML file, :func:`model_from_dict` takes the same
data already parsed. Both either return a fully validated, immutable
:class:`Station` or raise :class:`~discus_ros.core.errors.ModelError` whose
one-line message names the file, the component and the field. Nothing
half-loaded is ever returned.
"""

import copy
from dataclasses import dataclass, field
import math
import os
import re
from typing import Optional

import numpy as np

from .errors import ModelError
from .frames import inertia_about_com, inertia_tensor, rigid_mass_matrix, rpy_to_matrix

FORMAT_VERSION = 1

#: Names become ROS frame ids and topic-name tokens, so they are restricted.
NAME_PATTERN = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')

_FREE_KEYS = {'notes', 'description'}
_TOP_KEYS = {'format_version', 'name', 'modules', 'appendages', 'load_points', 'damping'}
_MODULE_KEYS = {'name', 'group', 'parent', 'mass', 'center_of_mass', 'inertia',
                'interface', 'longitudinal_axis', 'geometry'}
_INTERFACE_KEYS = {'position', 'rpy', 'stiffness', 'damping'}
_APPENDAGE_KEYS = {'name', 'group', 'parent', 'mount', 'mass', 'center_of_mass', 'inertia',
                   'modes', 'nodes', 'geometry', 'beam', 'longitudinal_axis'}
_MOUNT_KEYS = {'position', 'rpy'}
_MODES_KEYS = {'frequencies_hz', 'modal_masses', 'participation', 'labels', 'damping_ratios'}
_NODE_KEYS = {'name', 'position', 'shapes'}
_LOAD_POINT_KEYS = {'name', 'parent', 'position', 'rpy'}
_DAMPING_KEYS = {'ratio', 'modes'}
_AXES = {'x': 0, 'y': 1, 'z': 2}

# Relative tolerances of the physical checks.
_SYM_RTOL = 1e-9
_PSD_RTOL = 1e-9
_TRIANGLE_RTOL = 1e-4


@dataclass(frozen=True)
class Interface:
    """Elastic interface of a secondary module with its parent (child frame, SI)."""

    position: np.ndarray
    rpy: np.ndarray
    rotation: np.ndarray
    stiffness: np.ndarray
    damping: Optional[np.ndarray] = None


@dataclass(frozen=True)
class RigidModule:
    """Rigid module: mass properties about its frame origin, optional interface."""

    name: str
    group: str
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    parent: Optional[str] = None
    interface: Optional[Interface] = None
    longitudinal_axis: Optional[int] = None
    geometry: Optional[dict] = None

    @property
    def mass_matrix(self):
        """6x6 rigid mass matrix about the module frame origin."""
        return rigid_mass_matrix(self.mass, self.center_of_mass, self.inertia)


@dataclass(frozen=True)
class Node:
    """Recovery node of an appendage: position and per-mode shapes [t(3), r(3)]."""

    name: str
    position: np.ndarray
    shapes: np.ndarray


@dataclass(frozen=True)
class Appendage:
    """Flexible module cantilevered at a mount on a rigid module (appendage frame, SI)."""

    name: str
    group: str
    parent: str
    mount_position: np.ndarray
    mount_rpy: np.ndarray
    mount_rotation: np.ndarray
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    frequencies_hz: np.ndarray
    modal_masses: np.ndarray
    participation: np.ndarray
    labels: tuple
    damping_ratios: Optional[np.ndarray] = None
    nodes: tuple = ()
    geometry: Optional[dict] = None
    longitudinal_axis: Optional[int] = None

    @property
    def mode_count(self):
        """Return the number of retained cantilever modes."""
        return len(self.frequencies_hz)

    @property
    def omega_rad_s(self):
        """Cantilever circular frequencies (rad/s)."""
        return 2.0 * np.pi * self.frequencies_hz

    @property
    def mass_matrix(self):
        """6x6 rigid mass matrix of the whole appendage about the mount point."""
        return rigid_mass_matrix(self.mass, self.center_of_mass, self.inertia)


@dataclass(frozen=True)
class LoadPoint:
    """Named point on a rigid module where wrenches may act (docking port, thruster)."""

    name: str
    parent: str
    position: np.ndarray
    rpy: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class DampingSpec:
    """Model-level modal damping: default ratio and overrides per mode range."""

    ratio: Optional[float] = None
    overrides: tuple = ()   # ((first_mode, last_mode, ratio), ...), elastic numbering


@dataclass(frozen=True)
class Station:
    """
    A validated station model.

    ``modules[0]`` is the primary module; the other modules follow in file
    order, then the appendages in file order. This is the order of the
    generalised coordinates (see :mod:`discus_ros.core.assembly`).
    """

    name: str
    modules: tuple
    appendages: tuple = ()
    load_points: tuple = ()
    damping: DampingSpec = field(default_factory=DampingSpec)
    source: str = '<dict>'
    raw: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def primary(self):
        """Return the free module that carries the station (no parent)."""
        return self.modules[0]

    @property
    def dof(self):
        """Total number of generalised coordinates."""
        return 6 * len(self.modules) + sum(a.mode_count for a in self.appendages)

    def component(self, name):
        """Return the module or appendage called ``name``."""
        for comp in self.modules + self.appendages:
            if comp.name == name:
                return comp
        raise KeyError(name)

    @property
    def total_mass(self):
        """Total mass of the station (kg)."""
        return sum(m.mass for m in self.modules) + sum(a.mass for a in self.appendages)

    def raw_copy(self):
        """Return a deep copy of the data the model was built from (for editing)."""
        return copy.deepcopy(self.raw)


# --------------------------------------------------------------------------- parsing helpers

class _Ctx:
    """Location of the data being parsed, for one-line error messages."""

    def __init__(self, source, component=None):
        self.source = source
        self.component = component

    def sub(self, component):
        return _Ctx(self.source, component)

    def error(self, fld, message):
        return ModelError(message, self.source, self.component, fld)


def _check_keys(data, allowed, required, ctx, prefix=''):
    if not isinstance(data, dict):
        raise ctx.error(prefix.rstrip('.') or None, f'expected a mapping, got {_kind(data)}')
    for key in data:
        if not isinstance(key, str):
            raise ctx.error(prefix.rstrip('.') or None, f'key {key!r} is not a string')
        if key not in allowed and key not in _FREE_KEYS:
            raise ctx.error(prefix + key, f'unknown key (allowed: {", ".join(sorted(allowed))})')
    for key in required:
        if key not in data:
            raise ctx.error(prefix + key, 'missing')


def _kind(value):
    if value is None:
        return 'nothing'
    return type(value).__name__


def _number(value, ctx, fld, positive=False, nonnegative=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(fld, f'expected a number, got {_kind(value)} {value!r}'[:200])
    value = float(value)
    if not math.isfinite(value):
        raise ctx.error(fld, f'must be finite, got {value}')
    if positive and value <= 0.0:
        raise ctx.error(fld, f'must be > 0, got {value:g}')
    if nonnegative and value < 0.0:
        raise ctx.error(fld, f'must be >= 0, got {value:g}')
    return value


def _vector(value, n, ctx, fld, **kw):
    if not isinstance(value, (list, tuple)):
        raise ctx.error(fld, f'expected a list of {n} numbers, got {_kind(value)}')
    if n is not None and len(value) != n:
        raise ctx.error(fld, f'expected {n} numbers, got {len(value)}')
    return np.array([_number(v, ctx, f'{fld}[{i}]', **kw) for i, v in enumerate(value)])


def _matrix(value, rows, cols, ctx, fld):
    """Parse a rows x cols matrix given as a list of rows (fast path for big lists)."""
    if not isinstance(value, (list, tuple)):
        raise ctx.error(fld, f'expected {rows} rows of {cols} numbers, got {_kind(value)}')
    if rows is not None and len(value) != rows:
        raise ctx.error(fld, f'expected {rows} rows, got {len(value)}')
    try:
        arr = np.array(value, dtype=float)
        ok = arr.ndim == 2 and arr.shape[1] == cols and all(
            isinstance(v, (int, float)) and not isinstance(v, bool)
            for row in value for v in row)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        for i, row in enumerate(value):
            _vector(row, cols, ctx, f'{fld}[{i}]')
        raise ctx.error(fld, f'expected rows of {cols} numbers')  # pragma: no cover
    if not np.all(np.isfinite(arr)):
        i, j = np.argwhere(~np.isfinite(arr))[0]
        raise ctx.error(f'{fld}[{i}][{j}]', f'must be finite, got {arr[i, j]}')
    return arr


def _matrix6(value, ctx, fld):
    """6x6 matrix, or a list of 6 for a diagonal one; symmetric and PSD."""
    if isinstance(value, (list, tuple)) and len(value) == 6 and all(
            not isinstance(v, (list, tuple)) for v in value):
        mat = np.diag(_vector(value, 6, ctx, fld))
    else:
        mat = _matrix(value, 6, 6, ctx, fld)
    scale = max(np.max(np.abs(mat)), 1e-300)
    if np.max(np.abs(mat - mat.T)) > _SYM_RTOL * scale:
        i, j = np.unravel_index(np.argmax(np.abs(mat - mat.T)), mat.shape)
        raise ctx.error(fld, f'not symmetric (entry [{i}][{j}] = {mat[i, j]:g}, '
                             f'[{j}][{i}] = {mat[j, i]:g})')
    mat = 0.5 * (mat + mat.T)
    eig = np.linalg.eigvalsh(mat)
    if eig[0] < -_PSD_RTOL * max(eig[-1], 0.0) or (eig[-1] <= 0.0 and eig[0] < 0.0):
        raise ctx.error(fld, f'not positive semi-definite (eigenvalue {eig[0]:.6g})')
    return mat


def _name(value, ctx, fld='name'):
    if not isinstance(value, str) or not NAME_PATTERN.match(value):
        raise ctx.error(fld, f'{value!r} is not a valid name (letters, digits, underscore; '
                             'starting with a letter)')
    return value


def _text(value, ctx, fld):
    if not isinstance(value, str) or not value.strip():
        raise ctx.error(fld, f'expected a non-empty string, got {_kind(value)}')
    return value.strip()


def _axis(value, ctx, fld):
    if value is None:
        return None
    if value not in _AXES:
        raise ctx.error(fld, f'expected one of x, y, z, got {value!r}')
    return _AXES[value]


_GEOMETRY_KEYS = {
    'cylinder': ({'type', 'radius', 'length', 'axis', 'position', 'color'},
                 ('radius', 'length')),
    'box': ({'type', 'size', 'position', 'rpy', 'color'}, ('size',)),
    'panel': ({'type', 'outline', 'color'}, ('outline',)),
}


def _geometry(value, ctx):
    """
    Check a drawing-only ``geometry``: one primitive (a mapping) or a list of them.

    Returns a normalised copy (numbers as floats, defaults filled in): a dict for
    a mapping, a tuple of dicts for a list; see docs/model-format.md.
    """
    if value is None:
        return None
    if isinstance(value, list):
        if not value:
            raise ctx.error('geometry', 'empty list (leave geometry out for a stick figure)')
        return tuple(_primitive(v, ctx, f'geometry[{i}]') for i, v in enumerate(value))
    return _primitive(value, ctx, 'geometry')


def _primitive(value, ctx, fld):
    if not isinstance(value, dict) or value.get('type') not in _GEOMETRY_KEYS:
        raise ctx.error(fld + ('.type' if isinstance(value, dict) else ''),
                        'expected a mapping with type cylinder, box or panel')
    kind = value['type']
    allowed, required = _GEOMETRY_KEYS[kind]
    _check_keys(value, allowed, required, ctx, fld + '.')
    out = {'type': kind}
    if kind == 'cylinder':
        out['radius'] = _number(value['radius'], ctx, fld + '.radius', positive=True)
        out['length'] = _number(value['length'], ctx, fld + '.length', positive=True)
        axis = value.get('axis', 'x')
        if isinstance(axis, str) and axis in _AXES:
            vec = np.eye(3)[_AXES[axis]]
        elif isinstance(axis, (list, tuple)):
            vec = _vector(axis, 3, ctx, fld + '.axis')
            if np.linalg.norm(vec) == 0.0:
                raise ctx.error(fld + '.axis', 'must not be the zero vector')
        else:
            raise ctx.error(fld + '.axis', f'expected x, y, z or a 3-vector, got {axis!r}')
        out['axis'] = [float(v) for v in vec / np.linalg.norm(vec)]
    elif kind == 'box':
        out['size'] = _vector(value['size'], 3, ctx, fld + '.size', positive=True).tolist()
        out['rpy'] = _vector(value.get('rpy', [0.0] * 3), 3, ctx, fld + '.rpy').tolist()
    else:
        pts = value['outline']
        if not isinstance(pts, list) or len(pts) < 3:
            raise ctx.error(fld + '.outline', 'expected a list of at least 3 points [x, y, z]')
        arr = np.array([_vector(p, 3, ctx, f'{fld}.outline[{i}]') for i, p in enumerate(pts)])
        edges = arr - arr[0]
        span = max(np.max(np.linalg.norm(edges, axis=1)), 1e-300)
        if np.linalg.norm(np.cross(edges[:, None], edges[None, :]), axis=2).max() \
                <= 1e-9 * span ** 2:
            raise ctx.error(fld + '.outline', 'points are collinear (a panel needs an area)')
        out['outline'] = arr.tolist()
    if kind != 'panel':
        out['position'] = _vector(value.get('position', [0.0] * 3), 3, ctx,
                                  fld + '.position').tolist()
    if 'color' in value:
        col = value['color']
        if not isinstance(col, list) or len(col) not in (3, 4):
            raise ctx.error(fld + '.color', 'expected [r, g, b] or [r, g, b, a] in 0..1')
        col = _vector(col, len(col), ctx, fld + '.color', nonnegative=True)
        if np.any(col > 1.0):
            raise ctx.error(fld + '.color', f'components must be in 0..1, got {col.tolist()}')
        out['color'] = col.tolist() + [1.0] * (4 - len(col))
    return out


def _mass_properties(data, ctx):
    """Parse and check mass, centre of mass and inertia about the frame origin."""
    mass = _number(data['mass'], ctx, 'mass', positive=True)
    com = _vector(data['center_of_mass'], 3, ctx, 'center_of_mass')
    inertia = inertia_tensor(_vector(data['inertia'], 6, ctx, 'inertia'))
    # The inertia about the centre of mass must be that of a real body: positive definite
    # principal moments obeying the triangle inequality.
    i_c = inertia_about_com(mass, com, inertia)
    moments = np.linalg.eigvalsh(i_c)
    scale = max(abs(moments[-1]), np.max(np.abs(inertia)), 1e-300)
    if moments[0] <= 1e-12 * scale:
        raise ctx.error('inertia', 'not positive definite about the centre of mass '
                                   f'(principal moment {moments[0]:.6g} kg m^2)')
    a, b, c = moments
    if a + b < c * (1.0 - _TRIANGLE_RTOL):
        raise ctx.error('inertia', f'principal moments {a:.6g}, {b:.6g}, {c:.6g} kg m^2 violate '
                                   'the triangle inequality')
    return mass, com, inertia


def _pose(data, ctx, prefix):
    pos = _vector(data['position'], 3, ctx, prefix + 'position')
    rpy = _vector(data.get('rpy', [0.0, 0.0, 0.0]), 3, ctx, prefix + 'rpy')
    return pos, rpy, rpy_to_matrix(rpy)


# --------------------------------------------------------------------------- components

def _parse_module(data, ctx):
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping, got {_kind(data)}')
    name = _name(data.get('name'), ctx)
    ctx = ctx.sub(f"module '{name}'")
    _check_keys(data, _MODULE_KEYS, ('name', 'mass', 'center_of_mass', 'inertia'), ctx)
    group = _text(data['group'], ctx, 'group') if 'group' in data else name
    mass, com, inertia = _mass_properties(data, ctx)
    parent = interface = None
    if data.get('parent') is not None:
        parent = _name(data['parent'], ctx, 'parent')
        if 'interface' not in data:
            raise ctx.error('interface', 'missing (a module with a parent needs one)')
        itf = data['interface']
        _check_keys(itf, _INTERFACE_KEYS, ('position', 'stiffness'), ctx, 'interface.')
        pos, rpy, rot = _pose(itf, ctx, 'interface.')
        stiff = _matrix6(itf['stiffness'], ctx, 'interface.stiffness')
        damp = _matrix6(itf['damping'], ctx, 'interface.damping') if 'damping' in itf else None
        interface = Interface(pos, rpy, rot, stiff, damp)
    elif 'interface' in data:
        raise ctx.error('interface', 'given without a parent (the primary module has none)')
    return RigidModule(name=name, group=group, mass=mass, center_of_mass=com, inertia=inertia,
                       parent=parent, interface=interface,
                       longitudinal_axis=_axis(data.get('longitudinal_axis'), ctx,
                                               'longitudinal_axis'),
                       geometry=_geometry(data.get('geometry'), ctx))


def _parse_appendage(data, ctx):
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping, got {_kind(data)}')
    name = _name(data.get('name'), ctx)
    ctx = ctx.sub(f"appendage '{name}'")
    if 'beam' in data:
        # A beam idealisation: the package computes mass properties and cantilever modes.
        from .beam import expand_beam
        data = expand_beam(data, ctx.error)
    _check_keys(data, _APPENDAGE_KEYS, ('name', 'parent', 'mount', 'mass', 'center_of_mass',
                                        'inertia', 'modes'), ctx)
    group = _text(data['group'], ctx, 'group') if 'group' in data else name
    parent = _name(data['parent'], ctx, 'parent')
    _check_keys(data['mount'], _MOUNT_KEYS, ('position',), ctx, 'mount.')
    pos, rpy, rot = _pose(data['mount'], ctx, 'mount.')
    mass, com, inertia = _mass_properties(data, ctx)

    modes = data['modes']
    _check_keys(modes, _MODES_KEYS, ('frequencies_hz', 'participation'), ctx, 'modes.')
    freqs = _vector(modes['frequencies_hz'], None, ctx, 'modes.frequencies_hz', positive=True)
    n = len(freqs)
    if n == 0:
        raise ctx.error('modes.frequencies_hz', 'no modes given')
    if 'modal_masses' in modes:
        mu = _vector(modes['modal_masses'], n, ctx, 'modes.modal_masses', positive=True)
    else:
        mu = np.ones(n)
    part = _matrix(modes['participation'], n, 6, ctx, 'modes.participation')
    if 'labels' in modes:
        labels = modes['labels']
        if not isinstance(labels, list) or len(labels) != n:
            raise ctx.error('modes.labels', f'expected a list of {n} strings')
        labels = tuple(_text(v, ctx, f'modes.labels[{i}]') for i, v in enumerate(labels))
    else:
        labels = tuple(f'Mode {i + 1}' for i in range(n))
    zeta = None
    if 'damping_ratios' in modes:
        zeta = _vector(modes['damping_ratios'], n, ctx, 'modes.damping_ratios', nonnegative=True)

    # The modes' effective mass cannot exceed the rigid mass: the residual mass
    # M6 - L^T diag(1/mu) L must be positive semi-definite.
    m6 = rigid_mass_matrix(mass, com, inertia)
    residual = m6 - part.T @ (part / mu[:, None])
    r_eig = np.linalg.eigvalsh(0.5 * (residual + residual.T))
    d = np.sqrt(np.diag(m6))
    scaled = np.linalg.eigvalsh(residual / np.outer(d, d))
    if scaled[0] < -1e-9:
        eff = np.diag(part.T @ (part / mu[:, None]))
        worst = int(np.argmax(eff / np.diag(m6)))
        what = ['x mass', 'y mass', 'z mass', 'ixx', 'iyy', 'izz'][worst]
        raise ctx.error('modes.participation',
                        f'modal effective mass exceeds the rigid mass properties (residual mass '
                        f'not positive semi-definite, eigenvalue {r_eig[0]:.6g}; effective {what} '
                        f'{eff[worst]:.6g} vs rigid {np.diag(m6)[worst]:.6g})')

    nodes = []
    seen = set()
    for i, nd in enumerate(data.get('nodes') or []):
        fld = f'nodes[{i}]'
        _check_keys(nd, _NODE_KEYS, ('name', 'position', 'shapes'), ctx, fld + '.')
        nname = _name(nd['name'], ctx, fld + '.name')
        if nname in seen:
            raise ctx.error(fld + '.name', f"duplicate node name '{nname}'")
        seen.add(nname)
        npos = _vector(nd['position'], 3, ctx, fld + '.position')
        shapes = _matrix(nd['shapes'], n, 6, ctx, fld + '.shapes')
        nodes.append(Node(nname, npos, shapes))
    if data.get('nodes') is not None and not isinstance(data['nodes'], list):
        raise ctx.error('nodes', 'expected a list')

    return Appendage(name=name, group=group, parent=parent, mount_position=pos, mount_rpy=rpy,
                     mount_rotation=rot, mass=mass, center_of_mass=com, inertia=inertia,
                     frequencies_hz=freqs, modal_masses=mu, participation=part, labels=labels,
                     damping_ratios=zeta, nodes=tuple(nodes),
                     geometry=_geometry(data.get('geometry'), ctx),
                     longitudinal_axis=_axis(data.get('longitudinal_axis'), ctx,
                                             'longitudinal_axis'))


def _parse_load_point(data, ctx):
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping, got {_kind(data)}')
    name = _name(data.get('name'), ctx)
    ctx = ctx.sub(f"load point '{name}'")
    _check_keys(data, _LOAD_POINT_KEYS, ('name', 'parent', 'position'), ctx)
    parent = _name(data['parent'], ctx, 'parent')
    pos, rpy, rot = _pose(data, ctx, '')
    return LoadPoint(name, parent, pos, rpy, rot)


def _parse_damping(data, ctx):
    if data is None:
        return DampingSpec()
    ctx = ctx.sub('damping')
    _check_keys(data, _DAMPING_KEYS, (), ctx)
    ratio = _number(data['ratio'], ctx, 'ratio', nonnegative=True) if 'ratio' in data else None
    overrides = []
    for i, item in enumerate(data.get('modes') or []):
        fld = f'modes[{i}]'
        _check_keys(item, {'first', 'last', 'ratio'}, ('first', 'ratio'), ctx, fld + '.')
        first = item['first']
        last = item.get('last', first)
        for key, val in (('first', first), ('last', last)):
            if isinstance(val, bool) or not isinstance(val, int) or val < 1:
                raise ctx.error(f'{fld}.{key}', f'expected an elastic mode number >= 1, '
                                                f'got {val!r}')
        if last < first:
            raise ctx.error(f'{fld}.last', f'{last} is below first ({first})')
        overrides.append((first, last, _number(item['ratio'], ctx, fld + '.ratio',
                                               nonnegative=True)))
    return DampingSpec(ratio, tuple(overrides))


def _depths(parents, ctx_for, primary):
    """Check the parent links form one tree rooted at the primary; return depths."""
    depth = {primary: 0}
    for name in parents:
        chain = []
        node = name
        while node not in depth:
            if node in chain:
                cycle = ' -> '.join(chain[chain.index(node):] + [node])
                raise ctx_for(name).error('parent', f'cycle in the module tree: {cycle}')
            chain.append(node)
            node = parents[node]
        base = depth[node]
        for k, n in enumerate(reversed(chain)):
            depth[n] = base + k + 1
    return depth


def model_from_dict(data, source='<dict>'):
    """
    Build a validated :class:`Station` from parsed model data.

    Raises
    ------
    ModelError
        If anything in ``data`` is invalid; the message names ``source``, the
        component and the field.

    """
    ctx = _Ctx(source, None)
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping at the top level, got {_kind(data)}')
    _check_keys(data, _TOP_KEYS, ('name', 'modules'), ctx)
    if 'format_version' in data and data['format_version'] != FORMAT_VERSION:
        raise ctx.error('format_version', f'unsupported version {data["format_version"]!r} '
                                          f'(this discus_ros reads {FORMAT_VERSION})')
    name = _text(data['name'], ctx, 'name')

    def items(key):
        value = data.get(key) or []
        if not isinstance(value, list):
            raise ctx.error(key, f'expected a list, got {_kind(value)}')
        return value

    modules = [_parse_module(m, ctx.sub(f'modules[{i}]')) for i, m in enumerate(items('modules'))]
    appendages = [_parse_appendage(a, ctx.sub(f'appendages[{i}]'))
                  for i, a in enumerate(items('appendages'))]
    load_points = [_parse_load_point(p, ctx.sub(f'load_points[{i}]'))
                   for i, p in enumerate(items('load_points'))]
    damping = _parse_damping(data.get('damping'), ctx)

    names = {}
    for kind, comps in (('module', modules), ('appendage', appendages),
                        ('load point', load_points)):
        for comp in comps:
            if comp.name in names:
                raise ctx.sub(f"{kind} '{comp.name}'").error(
                    'name', f'duplicate name (also a {names[comp.name]})')
            names[comp.name] = kind

    primaries = [m for m in modules if m.parent is None]
    if len(primaries) != 1:
        found = ', '.join(m.name for m in primaries) or 'none'
        raise ctx.error('modules', f'exactly one module must have no parent (the primary); '
                                   f'found {len(primaries)}: {found}')
    primary = primaries[0]
    by_name = {m.name: m for m in modules}
    for comp, kind in [(m, 'module') for m in modules if m.parent] + \
                      [(a, 'appendage') for a in appendages] + \
                      [(p, 'load point') for p in load_points]:
        if comp.parent not in by_name:
            hint = ' (parents must be rigid modules)' if comp.parent in names else ''
            raise ctx.sub(f"{kind} '{comp.name}'").error(
                'parent', f"unknown module '{comp.parent}'{hint}")
    _depths({m.name: m.parent for m in modules if m.parent},
            lambda n: ctx.sub(f"module '{n}'"), primary.name)

    ordered = [primary] + [m for m in modules if m is not primary]
    station = Station(name=name, modules=tuple(ordered), appendages=tuple(appendages),
                      load_points=tuple(load_points), damping=damping, source=source,
                      raw=copy.deepcopy(data))
    check_memory(station)
    return station


def load_model(path):
    """
    Read and validate a station model file (YAML).

    Raises
    ------
    ModelError
        If the file cannot be read or parsed, or the model is invalid.

    """
    import yaml
    source = os.fspath(path)
    try:
        with open(source, 'rb') as handle:
            text = handle.read()
    except OSError as exc:
        raise ModelError(f'cannot read file: {exc.strerror or exc}', source) from None
    try:
        data = yaml.load(text, Loader=_yaml_loader())
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ModelError(f'malformed YAML{where}: {problem}', source) from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise ModelError(f'malformed YAML: {exc}', source) from None
    return model_from_dict(data, source)


_LOADER = None


def _yaml_loader():
    """
    Return a safe YAML loader (libyaml's C parser where available).

    PyYAML follows YAML 1.1, where ``2.0e8`` (no sign in the exponent) is a
    string; model files are full of such numbers, so they are read as floats,
    as YAML 1.2 does.
    """
    global _LOADER
    if _LOADER is None:
        import yaml
        base = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
        loader = type('DiscusLoader', (base,), {})
        loader.add_implicit_resolver(
            'tag:yaml.org,2002:float',
            re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'),
            list('-+0123456789.'))
        _LOADER = loader
    return _LOADER


# --------------------------------------------------------------------------- memory guard

def available_memory_bytes():
    """Return the memory available to this process (bytes), from /proc/meminfo if present."""
    try:
        with open('/proc/meminfo') as handle:
            for line in handle:
                if line.startswith('MemAvailable:'):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 8 * 1024 ** 3


def estimate_memory_bytes(station, modes=100):
    """
    Estimate the peak memory of assembling and solving ``station`` (bytes).

    Counts the sparse matrices in paper coordinates (an appendage mode couples
    with the rigid DOF of every ancestor of its module), the tree-sparse
    matrices of the solver, a Lanczos basis and the returned mode shapes, or
    the dense matrices where the dense solver would be used.
    """
    depth = {}
    parents = {m.name: m.parent for m in station.modules}
    for m in station.modules:
        d, node = 0, m.name
        while parents[node] is not None:
            node = parents[node]
            d += 1
        depth[m.name] = d
    n = station.dof
    n_modal = n - 6 * len(station.modules)
    nnz = sum(36 * (depth[m.name] + 1) ** 2 for m in station.modules)
    nnz += sum(a.mode_count * (2 * 6 * (depth[a.parent] + 1) + 1) for a in station.appendages)
    nnz += 36 * 3 * len(station.modules) + 13 * n_modal
    from .modes import DENSE_LIMIT
    k = min(n, modes + 6)
    dense = 4 * n * n if n <= DENSE_LIMIT else 0
    basis = n * (2 * k + 30)
    return 8 * (3 * nnz + dense + basis + n * k) + 16 * nnz


def check_memory(station, limit_bytes=None):
    """Raise ModelError if ``station`` cannot be assembled and solved in memory."""
    limit = available_memory_bytes() * 0.8 if limit_bytes is None else limit_bytes
    need = estimate_memory_bytes(station)
    if need > limit:
        raise ModelError(f'model too large for memory: about {need / 2 ** 30:.2f} GiB needed to '
                         f'assemble and solve {station.dof} DOF, {limit / 2 ** 30:.2f} GiB '
                         'available', station.source, None, 'modules')
