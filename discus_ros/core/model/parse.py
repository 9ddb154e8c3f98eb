"""
Station model files: reading and validating a DISCUS station description.

A station is a tree of rigid modules joined by massless 6x6 elastic interfaces,
plus flexible appendages cantilevered on rigid modules and described by their
cantilever modes. The file format is documented in docs/model-format.md; the
data it becomes is :mod:`discus_ros.core.model.station` (imported here, so
``from discus_ros.core.model import Station`` works), the conventions for
frames, DOF order and signs are in :mod:`discus_ros.core.frames`.

:func:`load_model` reads a YAML file (:func:`discus_ros.core.inputs.yamlio.load_yaml`),
:func:`model_from_dict` takes the same data already parsed. Both either return
a fully validated, immutable :class:`Station` or raise
:class:`~discus_ros.core.errors.ModelError` whose one-line message names the
file, the component and the field (the validators of
:mod:`discus_ros.core.inputs.schema`). Nothing half-loaded is ever returned. Whether
a model is valid does not depend on the host: the memory guard
(:mod:`discus_ros.core.inputs.memory`) is called by the programs that solve it.
"""

import copy
import functools
import os

import numpy as np

from .geometry import parse_geometry
from .station import (Appendage, Articulation, DampingSpec, Interface, InternalLoad,
                      LoadPoint, Node, RigidModule, Station)
from ..errors import ModelError
from ..frames import inertia_about_com, inertia_tensor, rigid_mass_matrix, rpy_to_matrix
from ..inputs import collection_paused, FREE_KEYS, load_yaml, Location, schema

FORMAT_VERSION = 1

_TOP_KEYS = {'format_version', 'name', 'modules', 'appendages', 'load_points', 'damping',
             'vehicles', 'control', 'sensors'}
#: Most files in a chain of ``base:`` models.
_MAX_BASES = 8
_MODULE_KEYS = {'name', 'group', 'parent', 'mass', 'center_of_mass', 'inertia',
                'interface', 'longitudinal_axis', 'geometry'}
_INTERFACE_KEYS = {'position', 'rpy', 'stiffness', 'damping'}
_APPENDAGE_KEYS = {'name', 'group', 'parent', 'mount', 'mass', 'center_of_mass', 'inertia',
                   'modes', 'nodes', 'geometry', 'beam', 'longitudinal_axis', 'articulation',
                   'fe', 'internal_loads'}
_ARTICULATION_KEYS = {'axis', 'angle'}
_MOUNT_KEYS = {'position', 'rpy'}
_MODES_KEYS = {'frequencies_hz', 'modal_masses', 'participation', 'labels', 'damping_ratios'}
_NODE_KEYS = {'name', 'position', 'shapes'}
_INTERNAL_LOAD_KEYS = {'name', 'quantity', 'modes'}
_LOAD_POINT_KEYS = {'name', 'parent', 'position', 'rpy'}
_DAMPING_KEYS = {'ratio', 'modes'}

# Relative tolerance of the triangle inequality of principal moments.
_TRIANGLE_RTOL = 1e-4


# --------------------------------------------------------------------------- parsing helpers

def _check_keys(data, allowed, required, ctx, prefix=''):
    schema.check_keys(data, allowed, required, ctx, prefix, FREE_KEYS)


def _mass_properties(data, ctx, checks=None):
    """
    Parse and check mass, centre of mass and inertia about the frame origin.

    With ``checks`` (:class:`_Checks`) the inertia check waits there, to be run with the
    others in one batch; else it runs here.
    """
    mass = schema.number(data['mass'], ctx, 'mass', positive=True)
    com = schema.vector(data['center_of_mass'], 3, ctx, 'center_of_mass')
    inertia = inertia_tensor(schema.vector(data['inertia'], 6, ctx, 'inertia'))
    i_c = inertia_about_com(mass, com, inertia)
    if checks is None:
        _check_inertia(i_c, inertia, ctx)
    else:
        checks.inertia.append((len(checks.inertia) + len(checks.residual), i_c, inertia, ctx))
    return mass, com, inertia


def _check_inertia(i_c, inertia, ctx):
    """Raise unless ``i_c`` (about the centre of mass) is the inertia of a real body."""
    # The inertia about the centre of mass must be that of a real body: positive definite
    # principal moments obeying the triangle inequality.
    moments = np.linalg.eigvalsh(i_c)
    scale = max(abs(moments[-1]), np.max(np.abs(inertia)), 1e-300)
    if moments[0] <= 1e-12 * scale:
        raise ctx.error('inertia', 'not positive definite about the centre of mass '
                                   f'(principal moment {moments[0]:.6g} kg m^2)')
    a, b, c = moments
    if a + b < c * (1.0 - _TRIANGLE_RTOL):
        raise ctx.error('inertia', f'principal moments {a:.6g}, {b:.6g}, {c:.6g} kg m^2 violate '
                                   'the triangle inequality')


def _check_residual(m6, part, mu, ctx):
    """Raise unless the residual mass ``m6 - L^T diag(1/mu) L`` is positive semi-definite."""
    # The modes' effective mass cannot exceed the rigid mass: the residual mass
    # M6 - L^T diag(1/mu) L must be positive semi-definite.
    residual = m6 - part.T @ (part / mu[:, None])
    d = np.sqrt(np.diag(m6))
    scaled = np.linalg.eigvalsh(residual / np.outer(d, d))
    if scaled[0] < -1e-9:
        r_eig = np.linalg.eigvalsh(0.5 * (residual + residual.T))
        eff = np.diag(part.T @ (part / mu[:, None]))
        worst = int(np.argmax(eff / np.diag(m6)))
        what = ['x mass', 'y mass', 'z mass', 'ixx', 'iyy', 'izz'][worst]
        raise ctx.error('modes.participation',
                        f'modal effective mass exceeds the rigid mass properties (residual mass '
                        f'not positive semi-definite, eigenvalue {r_eig[0]:.6g}; effective {what} '
                        f'{eff[worst]:.6g} vs rigid {np.diag(m6)[worst]:.6g})')


class _Checks:
    """
    The eigenvalue checks of many components, run in two batched eigenvalue calls.

    The checks of :func:`_check_inertia` and :func:`_check_residual` wait in the order the
    components reach them. :meth:`run` computes every eigenvalue at once (LAPACK on each
    matrix, as one by one) and runs the check of each component the batch marks as failing,
    or nearly, with its own eigenvalues, in the order they were reached: the first failure
    raises its error, as the checks run one by one would have. Called also when a later
    check of the components fails (:meth:`first`), so that an earlier failure is the one
    reported.
    """

    #: Margin of the batch's marks (relative): a check near its limit runs on its own.
    MARGIN = 1.0e-6

    def __init__(self):
        self.inertia = []       # (order, i_c, inertia, ctx)
        self.residual = []      # (order, m6, part, mu, ctx)

    def run(self):
        """Raise the error of the first failing check; forget them all."""
        first = self.first()
        if first is not None:
            raise first

    def first(self):
        """Return the error of the first failing check, or None; forget them all."""
        marked = []
        if self.inertia:
            moments = np.linalg.eigvalsh(np.stack([e[1] for e in self.inertia]))
            scale = np.maximum(np.maximum(np.abs(moments[:, -1]), np.array(
                [np.max(np.abs(e[2])) for e in self.inertia])), 1e-300)
            a, b, c = moments.T
            bad = ((moments[:, 0] <= (1e-12 + self.MARGIN) * scale)
                   | (a + b < c * (1.0 - _TRIANGLE_RTOL) + self.MARGIN * scale))
            marked += [(self.inertia[i][0], 'inertia', i) for i in np.flatnonzero(bad)]
        if self.residual:
            m6 = np.stack([e[1] for e in self.residual])
            eff = np.stack([e[2].T @ (e[2] / e[3][:, None]) for e in self.residual])
            d = np.sqrt(np.diagonal(m6, axis1=1, axis2=2))
            scaled = np.linalg.eigvalsh((m6 - eff) / (d[:, :, None] * d[:, None, :]))
            marked += [(self.residual[i][0], 'residual', i)
                       for i in np.flatnonzero(scaled[:, 0] < -1e-9 + self.MARGIN)]
        inertia, residual = self.inertia, self.residual
        self.inertia, self.residual = [], []
        for _order, what, i in sorted(marked):
            try:
                if what == 'inertia':
                    _order, i_c, tensor, ctx = inertia[i]
                    _check_inertia(i_c, tensor, ctx)
                else:
                    _order, m6, part, mu, ctx = residual[i]
                    _check_residual(m6, part, mu, ctx)
            except ModelError as exc:
                return exc
        return None


def _pose(data, ctx, prefix):
    pos = schema.vector(data['position'], 3, ctx, prefix + 'position')
    rpy = schema.angles(data.get('rpy', [0.0, 0.0, 0.0]), ctx, prefix + 'rpy')
    return pos, rpy, rpy_to_matrix(rpy)


# --------------------------------------------------------------------------- components

@functools.lru_cache(maxsize=256)
def _default_labels(n):
    """Return the labels of ``n`` modes without labels: ``('Mode 1', ..., 'Mode n')``."""
    return tuple(f'Mode {i + 1}' for i in range(n))


def _parse_module(data, ctx, kind='module', checks=None):
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping, got {schema.kind(data)}')
    name = schema.name(data.get('name'), ctx)
    ctx = ctx.sub(f"{kind} '{name}'")
    _check_keys(data, _MODULE_KEYS, ('name', 'mass', 'center_of_mass', 'inertia'), ctx)
    if kind == 'vehicle' and data.get('parent') is None:
        raise ctx.error('parent', 'missing (a vehicle docks at a port of a module)')
    group = schema.text(data['group'], ctx, 'group') if 'group' in data else name
    mass, com, inertia = _mass_properties(data, ctx, checks)
    parent = interface = None
    if data.get('parent') is not None:
        parent = schema.name(data['parent'], ctx, 'parent')
        if 'interface' not in data:
            raise ctx.error('interface', 'missing (a module with a parent needs one)')
        itf = data['interface']
        _check_keys(itf, _INTERFACE_KEYS, ('position', 'stiffness'), ctx, 'interface.')
        pos, rpy, rot = _pose(itf, ctx, 'interface.')
        stiff = schema.matrix6(itf['stiffness'], ctx, 'interface.stiffness',
                               upper=schema.MAX_STIFFNESS)
        damp = (schema.matrix6(itf['damping'], ctx, 'interface.damping')
                if 'damping' in itf else None)
        interface = Interface(pos, rpy, rot, stiff, damp)
    elif 'interface' in data:
        raise ctx.error('interface', 'given without a parent (the primary module has none)')
    return RigidModule(name=name, group=group, mass=mass, center_of_mass=com, inertia=inertia,
                       parent=parent, interface=interface,
                       longitudinal_axis=schema.axis(data.get('longitudinal_axis'), ctx,
                                                     'longitudinal_axis'),
                       geometry=parse_geometry(data.get('geometry'), ctx))


def _parse_appendage(data, ctx, checks=None):
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping, got {schema.kind(data)}')
    name = schema.name(data.get('name'), ctx)
    ctx = ctx.sub(f"appendage '{name}'")
    if 'fe' in data:
        # A finite-element source (docs/fe-import.md), read relative to the model file.
        from ..fe import expand_fe
        data = expand_fe(data, ctx)
    if 'beam' in data:
        # A beam idealisation: the package computes mass properties and cantilever modes.
        from .beam import expand_beam
        data = expand_beam(data, ctx.error)
    _check_keys(data, _APPENDAGE_KEYS, ('name', 'parent', 'mount', 'mass', 'center_of_mass',
                                        'inertia', 'modes'), ctx)
    group = schema.text(data['group'], ctx, 'group') if 'group' in data else name
    parent = schema.name(data['parent'], ctx, 'parent')
    _check_keys(data['mount'], _MOUNT_KEYS, ('position',), ctx, 'mount.')
    pos, rpy, rot = _pose(data['mount'], ctx, 'mount.')
    mass, com, inertia = _mass_properties(data, ctx, checks)

    modes = data['modes']
    _check_keys(modes, _MODES_KEYS, ('frequencies_hz', 'participation'), ctx, 'modes.')
    freqs = schema.vector(modes['frequencies_hz'], None, ctx, 'modes.frequencies_hz',
                          positive=True)
    n = len(freqs)
    if n == 0:
        raise ctx.error('modes.frequencies_hz', 'no modes given')
    if 'modal_masses' in modes:
        mu = schema.vector(modes['modal_masses'], n, ctx, 'modes.modal_masses', positive=True)
    else:
        mu = np.ones(n)
    part = schema.matrix(modes['participation'], n, 6, ctx, 'modes.participation')
    if 'labels' in modes:
        labels = modes['labels']
        if not isinstance(labels, list) or len(labels) != n:
            raise ctx.error('modes.labels', f'expected a list of {n} strings')
        labels = tuple(schema.text(v, ctx, f'modes.labels[{i}]') for i, v in enumerate(labels))
    else:
        labels = _default_labels(n)
    zeta = None
    if 'damping_ratios' in modes:
        zeta = schema.vector(modes['damping_ratios'], n, ctx, 'modes.damping_ratios',
                             nonnegative=True)

    m6 = rigid_mass_matrix(mass, com, inertia)
    if checks is None:
        _check_residual(m6, part, mu, ctx)
    else:
        checks.residual.append((len(checks.inertia) + len(checks.residual), m6, part, mu, ctx))

    nodes = []
    seen = set()
    for i, nd in enumerate(data.get('nodes') or []):
        fld = f'nodes[{i}]'
        _check_keys(nd, _NODE_KEYS, ('name', 'position', 'shapes'), ctx, fld + '.')
        nname = schema.name(nd['name'], ctx, fld + '.name')
        if nname in seen:
            raise ctx.error(fld + '.name', f"duplicate node name '{nname}'")
        seen.add(nname)
        npos = schema.vector(nd['position'], 3, ctx, fld + '.position')
        shapes = schema.matrix(nd['shapes'], n, 6, ctx, fld + '.shapes')
        nodes.append(Node(nname, npos, shapes))
    if data.get('nodes') is not None and not isinstance(data['nodes'], list):
        raise ctx.error('nodes', 'expected a list')
    internal = _internal_loads(data.get('internal_loads'), n, ctx)

    articulation = None
    if data.get('articulation') is not None:
        art = data['articulation']
        _check_keys(art, _ARTICULATION_KEYS, ('axis',), ctx, 'articulation.')
        axis = schema.vector(art['axis'], 3, ctx, 'articulation.axis')
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > 1e-6:
            raise ctx.error('articulation.axis', f'must be a unit vector, got length {norm:.6g}')
        angle = schema.angles([art.get('angle', 0.0), 0.0, 0.0], ctx, 'articulation.angle')[0]
        articulation = Articulation(axis / norm, float(angle))

    return Appendage(name=name, group=group, parent=parent, mount_position=pos, mount_rpy=rpy,
                     mount_rotation=rot, mass=mass, center_of_mass=com, inertia=inertia,
                     frequencies_hz=freqs, modal_masses=mu, participation=part, labels=labels,
                     damping_ratios=zeta, nodes=tuple(nodes),
                     geometry=parse_geometry(data.get('geometry'), ctx),
                     longitudinal_axis=schema.axis(data.get('longitudinal_axis'), ctx,
                                                   'longitudinal_axis'),
                     articulation=articulation, internal_loads=internal)


def _internal_loads(value, n, ctx):
    """Check an appendage's ``internal_loads`` (a list of {name, quantity, modes (n)})."""
    if value is None:
        return ()
    if not isinstance(value, list):
        raise ctx.error('internal_loads', f'expected a list, got {schema.kind(value)}')
    from ..response.recovery import INTERNAL_LOAD_UNITS     # (a model without any skips it)
    out, seen = [], set()
    for i, item in enumerate(value):
        fld = f'internal_loads[{i}]'
        _check_keys(item, _INTERNAL_LOAD_KEYS, ('name', 'quantity', 'modes'), ctx, fld + '.')
        name = schema.name(item['name'], ctx, fld + '.name')
        if name in seen:
            raise ctx.error(fld + '.name', f"duplicate internal load name '{name}'")
        seen.add(name)
        quantity = item['quantity']
        if quantity not in INTERNAL_LOAD_UNITS:
            raise ctx.error(fld + '.quantity', 'expected one of '
                            + ', '.join(INTERNAL_LOAD_UNITS) + f', got '
                            f'{schema.quoted(quantity)}')
        coefficients = schema.vector(item['modes'], n, ctx, fld + '.modes')
        out.append(InternalLoad(name, quantity, coefficients))
    return tuple(out)


def _parse_load_point(data, ctx):
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping, got {schema.kind(data)}')
    name = schema.name(data.get('name'), ctx)
    ctx = ctx.sub(f"load point '{name}'")
    _check_keys(data, _LOAD_POINT_KEYS, ('name', 'parent', 'position'), ctx)
    parent = schema.name(data['parent'], ctx, 'parent')
    pos, rpy, rot = _pose(data, ctx, '')
    return LoadPoint(name, parent, pos, rpy, rot)


def _parse_damping(data, ctx):
    if data is None:
        return DampingSpec()
    ctx = ctx.sub('damping')
    _check_keys(data, _DAMPING_KEYS, (), ctx)
    ratio = (schema.number(data['ratio'], ctx, 'ratio', nonnegative=True)
             if 'ratio' in data else None)
    overrides = []
    for i, item in enumerate(data.get('modes') or []):
        fld = f'modes[{i}]'
        _check_keys(item, {'first', 'last', 'ratio'}, ('first', 'ratio'), ctx, fld + '.')
        first = item['first']
        last = item.get('last', first)
        for key, val in (('first', first), ('last', last)):
            schema.integer(val, ctx, f'{fld}.{key}', lo=1, what='an elastic mode number')
        if last < first:
            raise ctx.error(f'{fld}.last', f'{last} is below first ({first})')
        ratio_i = schema.number(item['ratio'], ctx, fld + '.ratio', nonnegative=True)
        overrides.append((first, last, ratio_i))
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


def model_from_dict(data, source='<dict>', copy_raw=True):
    """
    Build a validated :class:`Station` from parsed model data.

    ``Station.raw`` is a deep copy of ``data`` (later changes to it do not reach the
    station); ``copy_raw=False`` keeps ``data`` itself, for a caller that hands over data
    nobody else holds (:func:`load_model`).

    Raises
    ------
    ModelError
        If anything in ``data`` is invalid; the message names ``source``, the
        component and the field.

    """
    with collection_paused():
        return _model_from_dict(data, source, copy_raw)


def _model_from_dict(data, source, copy_raw):
    """Build the station of :func:`model_from_dict` (the collector paused)."""
    ctx = Location(source)
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping at the top level, got {schema.kind(data)}')
    _check_keys(data, _TOP_KEYS, ('name', 'modules'), ctx)
    if 'format_version' in data and data['format_version'] != FORMAT_VERSION:
        raise ctx.error('format_version', f'unsupported version {data["format_version"]!r} '
                                          f'(this discus_ros reads {FORMAT_VERSION})')
    name = schema.text(data['name'], ctx, 'name')

    def items(key):
        value = data.get(key) or []
        if not isinstance(value, list):
            raise ctx.error(key, f'expected a list, got {schema.kind(value)}')
        return value

    # The eigenvalue checks of the components wait in ``checks`` and run in one batch: before
    # any later error is raised (so the first error of the file is still the one raised).
    checks = _Checks()
    try:
        modules = [_parse_module(m, ctx.sub(f'modules[{i}]'), checks=checks)
                   for i, m in enumerate(items('modules'))]
        appendages = [_parse_appendage(a, ctx.sub(f'appendages[{i}]'), checks)
                      for i, a in enumerate(items('appendages'))]
        load_points = [_parse_load_point(p, ctx.sub(f'load_points[{i}]'))
                       for i, p in enumerate(items('load_points'))]
        damping = _parse_damping(data.get('damping'), ctx)
        vehicles = [_parse_module(v, ctx.sub(f'vehicles[{i}]'), 'vehicle', checks)
                    for i, v in enumerate(items('vehicles'))]
    except Exception:
        first = checks.first()
        if first is not None:
            raise first from None
        raise
    checks.run()

    names = {}
    for kind, comps in (('module', modules), ('appendage', appendages),
                        ('load point', load_points), ('vehicle', vehicles)):
        for comp in comps:
            if comp.name in names:
                raise ctx.sub(f"{kind} '{comp.name}'").error(
                    'name', f'duplicate name (also an {names[comp.name]})'
                    if names[comp.name][0] in 'aeiou' else
                    f'duplicate name (also a {names[comp.name]})')
            names[comp.name] = kind

    primaries = [m for m in modules if m.parent is None]
    if len(primaries) != 1:
        found = ', '.join(m.name for m in primaries) or 'none'
        raise ctx.error('modules', f'exactly one module must have no parent (the primary); '
                                   f'found {len(primaries)}: {found}')
    primary = primaries[0]
    by_name = {m.name: m for m in modules}
    vehicle_names = {v.name for v in vehicles}
    for comp, kind in [(m, 'module') for m in modules if m.parent] + \
                      [(a, 'appendage') for a in appendages] + \
                      [(p, 'load point') for p in load_points] + \
                      [(v, 'vehicle') for v in vehicles]:
        if kind == 'load point' and comp.parent in vehicle_names:
            continue        # a thruster or port of a vehicle: a wrench frame once docked
        if comp.parent not in by_name:
            hint = ' (parents must be rigid modules)' if comp.parent in names else ''
            raise ctx.sub(f"{kind} '{comp.name}'").error(
                'parent', f"unknown module '{comp.parent}'{hint}")
    _depths({m.name: m.parent for m in modules if m.parent},
            lambda n: ctx.sub(f"module '{n}'"), primary.name)

    # The control loops and sensors name frames of any configuration (docs/model-format.md);
    # a model without them does not import the control package.
    control = sensors = ()
    if data.get('control') is not None or data.get('sensors') is not None:
        from ..control import parse_control, parse_sensors, StationFrameNames
        frames = StationFrameNames(modules, appendages, load_points, vehicles)
        control = parse_control(data.get('control'), ctx, frames)
        sensors = parse_sensors(data.get('sensors'), ctx, frames)

    ordered = [primary] + [m for m in modules if m is not primary]
    return Station(name=name, modules=tuple(ordered), appendages=tuple(appendages),
                   load_points=tuple(p for p in load_points if p.parent in by_name),
                   damping=damping, source=source, raw=copy.deepcopy(data) if copy_raw else data,
                   vehicles=tuple(vehicles),
                   vehicle_load_points=tuple(p for p in load_points
                                             if p.parent in vehicle_names),
                   control=control, sensors=sensors)


def load_model(path):
    """
    Read and validate a station model file (YAML, read by :func:`~.yamlio.load_yaml`).

    A file with ``base: OTHER.yaml`` (relative to it) is that model with this file's other
    top-level keys in place of the base's (a variant: the packaged Skylab model with a
    ``control:`` section). The memory guard is not part of validation: programs that go
    on to solve the station call :func:`~discus_ros.core.modes.memory.check_memory`.

    Raises
    ------
    ModelError
        If the file cannot be read or parsed, or the model is invalid.

    """
    source = os.fspath(path)
    return model_from_dict(_with_bases(load_yaml(source, 'model'), source), source,
                           copy_raw=False)


def _with_bases(data, source):
    """Return a model's data with its ``base:`` chain applied (each file's keys win)."""
    chain = [os.path.abspath(source)]
    while isinstance(data, dict) and 'base' in data:
        base = data['base']
        where = Location(chain[-1] if len(chain) > 1 else source)
        if not isinstance(base, str) or not base.strip():
            raise where.error('base', f'expected a model file name, got {schema.kind(base)}')
        path = base if os.path.isabs(base) else os.path.join(os.path.dirname(chain[-1]), base)
        path = os.path.abspath(path)
        if path in chain or len(chain) > _MAX_BASES:
            raise where.error('base', f'{base}: a cycle or a chain of more than {_MAX_BASES} '
                                      'base models')
        chain.append(path)
        inner = load_yaml(path, 'model')
        data = {**inner, **{k: v for k, v in data.items() if k != 'base'}}
    return data
