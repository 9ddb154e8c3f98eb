"""
FE components as appendage entries of a model file, and the ``fe:`` model source.

:func:`load_component` reads an FE source described by a mapping (the
``fe:`` field of a model file, or the options of ``discus import``) and
returns its :class:`~discus_ros.fe.reduction.CantileverModel`;
:func:`appendage_entry` writes that as one appendage entry of the model-file
contract (docs/model-format.md): ``name, group, parent, mount, mass,
center_of_mass, inertia`` (about the mount), ``modes`` (``frequencies_hz,
modal_masses, participation, labels``) and ``nodes``; :func:`expand_fe` is
what the model parser calls for an appendage with an ``fe:`` field (its result kept by
:mod:`discus_ros.fe.cache`, so that a model file loads fast again).

The ``fe:`` mapping (paths relative to the model file):

``format`` ``matrices``: ``mass``, ``stiffness`` (``.mtx`` / ``.npz``),
``grids`` (CSV ``id,x,y,z``), ``boundary`` (a grid id or a list);
``format`` ``op4``: ``file``, ``boundary_grids`` (CSV or NASTRAN bulk data),
optional ``mass_name``, ``stiffness_name``; both: ``units`` (default
``SI``), ``reference_point`` (mount point in the FE frame, FE units),
``mode_count``, ``max_frequency_hz``, ``nodes`` (grid ids), ``damping_ratio``.
"""

import os

import numpy as np

from . import cache as fe_cache
from .checks import component_checks
from ..core import schema
from ..core.errors import DiscusError, ModelError

#: Keys of the ``fe:`` mapping.
FE_KEYS = {'format', 'file', 'mass', 'stiffness', 'grids', 'boundary', 'boundary_grids',
           'mass_name', 'stiffness_name', 'units', 'reference_point', 'mode_count',
           'max_frequency_hz', 'nodes', 'damping_ratio'}
#: Appendage fields that an ``fe:`` source computes (they may not be given beside it).
COMPUTED_KEYS = ('mass', 'center_of_mass', 'inertia', 'modes', 'nodes', 'beam')
#: The fields of an ``fe:`` appendage that are computed, as kept by :mod:`discus_ros.fe.cache`.
CACHED_KEYS = ('mass', 'center_of_mass', 'inertia', 'modes', 'nodes')
_REQUIRED = {'matrices': ('mass', 'stiffness', 'grids', 'boundary'),
             'op4': ('file', 'boundary_grids')}


def _path(base_dir, value):
    return value if os.path.isabs(value) or not base_dir else os.path.join(base_dir, value)


def load_component(spec, base_dir=None, where=None):
    """
    Read and reduce the FE source ``spec``; return its CantileverModel.

    Parameters
    ----------
    spec : dict
        The ``fe:`` mapping (see the module docstring), already parsed.
    base_dir : str, optional
        Directory that relative paths are relative to.
    where : Location, optional
        Location of ``spec`` for value errors (field names ``fe.<key>``);
        default: a command-line style location.

    """
    from .readers import MAX_COORDINATE, MAX_GRID_ID, read_grid_table, read_matrix, read_op4
    from .reduction import reduce_craig_bampton, reduce_matrices
    from .units import unit_system
    where = where or schema.CommandLine(ModelError)
    pre = 'fe.' if isinstance(where, schema.Location) else ''
    schema.check_keys(spec, FE_KEYS, ('format',), where, pre)
    fmt = spec['format']
    if fmt not in _REQUIRED:
        raise where.error(pre + 'format', f'expected matrices or op4, got {fmt!r}')
    for key in _REQUIRED[fmt]:
        if spec.get(key) is None:
            raise where.error(pre + key, f'missing (format {fmt} needs '
                                         f'{", ".join(_REQUIRED[fmt])})')
    try:
        units = unit_system(spec.get('units', 'SI'))
    except DiscusError as exc:
        raise where.error(pre + 'units', str(exc)) from None
    ref = spec.get('reference_point')
    ref = None if ref is None else schema.vector(ref, 3, where, pre + 'reference_point')
    if ref is not None and np.max(np.abs(ref)) > MAX_COORDINATE:
        raise where.error(pre + 'reference_point', f'coordinate {np.max(np.abs(ref)):g} beyond '
                                                   f'{MAX_COORDINATE:g} (FE length units)')
    count = spec.get('mode_count')
    if count is not None:
        schema.integer(count, where, pre + 'mode_count', lo=1)
    fmax = spec.get('max_frequency_hz')
    if fmax is not None:
        fmax = schema.number(fmax, where, pre + 'max_frequency_hz', positive=True)
    files = {}
    for key in ('file', 'mass', 'stiffness', 'grids', 'boundary_grids'):
        if spec.get(key) is not None:
            files[key] = _path(base_dir, schema.text(spec[key], where, pre + key))
    if fmt == 'matrices':
        boundary = spec['boundary']
        boundary = boundary if isinstance(boundary, list) else [boundary]
        for i, b in enumerate(boundary):
            schema.integer(b, where, f'{pre}boundary[{i}]', lo=-MAX_GRID_ID, hi=MAX_GRID_ID,
                           what='a grid id')
        nodes = spec.get('nodes')
        if nodes is not None:
            if not isinstance(nodes, list):
                raise where.error(pre + 'nodes', 'expected a list of grid ids')
            seen = set()
            for i, g in enumerate(nodes):
                schema.integer(g, where, f'{pre}nodes[{i}]', lo=-MAX_GRID_ID, hi=MAX_GRID_ID,
                               what='a grid id')
                if g in seen:
                    # Two nodes of one grid would be two nodes of the same name.
                    raise where.error(f'{pre}nodes[{i}]', f'grid {g} given twice')
                seen.add(g)
        # The grids first: the matrices' declared sizes are checked against them.
        grids = read_grid_table(files['grids'])
        mass = read_matrix(files['mass'], 'M', grids)
        stiffness = read_matrix(files['stiffness'], 'K', grids)
        return reduce_matrices(mass, stiffness, grids, boundary, units, ref, count, fmax,
                               nodes, {'mass': files['mass'], 'stiffness': files['stiffness']})
    names = [spec.get('mass_name'), spec.get('stiffness_name')]
    m, k, used = read_op4(files['file'], *names)
    grids = read_grid_table(files['boundary_grids'])
    return reduce_craig_bampton(m, k, grids, units, ref, count, fmax, files['file'], used)


def _floats(values):
    return [float(v) for v in np.ravel(values)]


def appendage_entry(model, name, parent, position=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0),
                    group=None, damping_ratio=None, notes=None):
    """
    Return one appendage entry of the model-file contract (a dict ready for YAML).

    The appendage frame is the FE component frame moved to the mount point;
    ``position`` and ``rpy`` place it in the parent module's frame.
    """
    mass = model.mass
    inertia = model.inertia
    entry = {'name': name}
    if group:
        entry['group'] = group
    entry['parent'] = parent
    entry['mount'] = {'position': _floats(position), 'rpy': _floats(rpy)}
    entry['mass'] = mass
    entry['center_of_mass'] = _floats(model.center_of_mass)
    entry['inertia'] = [float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]),
                        float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])]
    modes = {'frequencies_hz': _floats(model.frequencies_hz),
             'modal_masses': _floats(model.modal_masses),
             'participation': [_floats(row) for row in model.participation],
             'labels': list(model.labels)}
    if damping_ratio is not None:
        modes['damping_ratios'] = [float(damping_ratio)] * len(model.frequencies_hz)
    entry['modes'] = modes
    if model.nodes:
        entry['nodes'] = [{'name': n, 'position': _floats(pos),
                           'shapes': [_floats(row) for row in shapes]}
                          for n, _, pos, shapes in model.nodes]
    if notes:
        entry['notes'] = notes
    return entry


def expand_fe(data, where):
    """
    Return the appendage dict of an ``fe:`` source, with its modes computed.

    Parameters
    ----------
    data : dict
        Appendage data with an ``fe`` mapping (not modified).
    where : Location
        The appendage's location; relative paths are relative to the
        directory of ``where.source`` (the model file).

    Raises
    ------
    ModelError
        Naming the model file, the appendage and the ``fe`` field: a bad
        value, an FE file that cannot be read (with that file's own message),
        or a failed component check.

    """
    spec = data['fe']
    for key in COMPUTED_KEYS:
        if key in data:
            raise where.error(key, "computed from 'fe'; give one or the other")
    base = os.path.dirname(os.path.abspath(where.source)) if where.source and \
        not where.source.startswith('<') else None
    if not isinstance(spec, dict):
        raise where.error('fe', f'expected a mapping, got {schema.kind(spec)}')
    damping = spec.get('damping_ratio')
    if damping is not None:
        damping = schema.number(damping, where, 'fe.damping_ratio', nonnegative=True)
    key = fe_cache.component_key(spec, base, damping)
    fields = fe_cache.lookup(key)
    if fields is None:
        try:
            model = load_component(spec, base, where)
        except ModelError as exc:
            if exc.source == where.source and exc.component == where.component:
                raise
            raise where.error('fe', str(exc)) from None
        report = component_checks(model)
        if not report['passed']:
            raise where.error('fe', 'component check failed: ' + '; '.join(report['failures']))
        entry = appendage_entry(model, data.get('name'), data.get('parent'),
                                damping_ratio=damping)
        fields = {k: entry[k] for k in CACHED_KEYS if k in entry}
        fe_cache.store(key, fields)
    out = {k: v for k, v in data.items() if k != 'fe'}
    out.update(fields)
    out.setdefault('mount', data.get('mount') or {})
    return out
