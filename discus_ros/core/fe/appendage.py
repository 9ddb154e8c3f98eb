"""
FE components as appendage entries of a model file, and the ``fe:`` model source.

:func:`load_component` reads an FE source described by a mapping (the
``fe:`` field of a model file, or the options of ``discus import``) and
returns its :class:`~discus_ros.core.fe.reduction.CantileverModel`;
:func:`appendage_entry` writes that as one appendage entry of the model-file
contract (docs/model-format.md): ``name, group, parent, mount, mass,
center_of_mass, inertia`` (about the mount), ``modes`` (``frequencies_hz,
modal_masses, participation, labels``) and ``nodes``; :func:`expand_fe` is
what the model parser calls for an appendage with an ``fe:`` field (its result kept by
:mod:`discus_ros.core.fe.cache`, so that a model file loads fast again).

The ``fe:`` mapping (paths relative to the model file):

``format`` ``matrices``: ``mass``, ``stiffness`` (``.mtx`` / ``.npz``),
``grids`` (CSV ``id,x,y,z``), ``boundary`` (a grid id or a list);
``format`` ``op4``: ``file``, ``boundary_grids`` (CSV or NASTRAN bulk data),
optional ``mass_name``, ``stiffness_name``, ``dtm`` (the name of a displacement
recovery matrix in the same file, e.g. ``MUG1``) with ``dtm_grids`` (its
recovered grids, CSV or bulk data: they become the nodes,
:mod:`discus_ros.core.fe.recovery`), ``atm`` (an acceleration recovery matrix of the same
grids: checked equal to the DTM, whose node shapes give the nodes' accelerations),
``ltm`` (a load recovery matrix, e.g. ``MEF1``) with ``ltm_rows`` (its rows' names and
quantities: CSV ``name,quantity``, or a NASTRAN punch file's TEF1 table with
``ltm_element``, e.g. ``CBAR``: they become the internal loads);
both: ``units`` (required, no default: :data:`~discus_ros.core.fe.units.KNOWN`),
``reference_point`` (mount point in the FE frame, FE units), ``mode_count``,
``max_frequency_hz``, ``nodes`` (grid ids), ``damping_ratio``.
"""

import math
import os
import re

import numpy as np

from . import cache as fe_cache
from .checks import component_checks
from .reduction import AUTO_NODES
from ..errors import clipped, DiscusError, ModelError
from ..inputs import read_bytes, schema

#: Keys of the ``fe:`` mapping.
FE_KEYS = {'format', 'file', 'mass', 'stiffness', 'grids', 'boundary', 'boundary_grids',
           'mass_name', 'stiffness_name', 'units', 'reference_point', 'mode_count',
           'max_frequency_hz', 'nodes', 'damping_ratio', 'dtm', 'dtm_grids', 'atm', 'ltm',
           'ltm_rows', 'ltm_element'}
#: Appendage fields that an ``fe:`` source computes (they may not be given beside it).
COMPUTED_KEYS = ('mass', 'center_of_mass', 'inertia', 'modes', 'nodes', 'internal_loads',
                 'beam')
#: The fields of an ``fe:`` appendage that are computed, as kept by :mod:`.cache`.
CACHED_KEYS = ('mass', 'center_of_mass', 'inertia', 'modes', 'nodes', 'internal_loads')
_REQUIRED = {'matrices': ('mass', 'stiffness', 'grids', 'boundary'),
             'op4': ('file', 'boundary_grids')}
#: The fields of an appendage's ``modes`` that :func:`appendage_entry` writes (and
#: ``damping_ratios`` with a damping ratio).
_MODE_FIELDS = ('frequencies_hz', 'modal_masses', 'participation', 'labels')
#: The name of an automatically chosen recovery node (``g<grid id>``).
_NODE_NAME = re.compile(r'g-?[0-9]+')


def _units(spec, where, pre):
    """Return the UnitSystem of ``spec['units']`` (required: an FE file carries no units)."""
    from .units import MISSING, unit_system
    if spec.get('units') is None:
        raise where.error(pre + 'units', MISSING)
    try:
        return unit_system(spec['units'])
    except DiscusError as exc:
        raise where.error(pre + 'units', str(exc)) from None


def _path(base_dir, value):
    return value if os.path.isabs(value) or not base_dir else os.path.join(base_dir, value)


def _grid_ids(value, where, field):
    """Check a list of grid ids (whole numbers of 64 bits, none twice); return it."""
    from .readers import MAX_GRID_ID
    if not isinstance(value, list):
        raise where.error(field, f'expected a list of grid ids, got {schema.kind(value)}')
    if len(value) > fe_cache.MAX_SPEC_ITEMS:
        raise where.error(field, f'{len(value)} grid ids, more than {fe_cache.MAX_SPEC_ITEMS}')
    seen = set()
    for i, g in enumerate(value):
        schema.integer(g, where, f'{field}[{i}]', lo=-MAX_GRID_ID, hi=MAX_GRID_ID,
                       what='a grid id')
        if g in seen:
            # Two nodes of one grid would be two nodes of the same name.
            raise where.error(f'{field}[{i}]', f'grid {g} given twice')
        seen.add(g)
    return value


def _spec_text(value, where, field):
    """Check a text option or a path of the ``fe:`` mapping (at most MAX_SPEC_TEXT chars)."""
    text = schema.text(value, where, field)
    if len(value) > fe_cache.MAX_SPEC_TEXT:
        raise where.error(field, f'{len(value)} characters, more than {fe_cache.MAX_SPEC_TEXT}')
    return text


def check_spec(spec, where=None):
    """
    Check the keys and values of an ``fe:`` mapping; return them, checked, in a dict.

    Every value must be a string, a number or a flat list of grid ids (nothing nested,
    nothing unknown), so that the mapping can be keyed (:mod:`discus_ros.core.fe.cache`) and
    quoted without expanding what YAML aliases share. The dict holds ``format``,
    ``files`` (``fe:`` key -> path as written), ``units`` (UnitSystem), ``reference``,
    ``count``, ``fmax``, ``damping``, ``boundary``, ``nodes`` and ``names`` (OP4
    matrix names).

    Raises
    ------
    ModelError
        Naming the field (``fe.<key>`` at a model file's ``where``).

    """
    where = where or schema.CommandLine(ModelError)
    pre = 'fe.' if isinstance(where, schema.Location) else ''
    schema.check_keys(spec, FE_KEYS, ('format',), where, pre)
    fmt = spec['format']
    if not isinstance(fmt, str) or fmt not in _REQUIRED:
        got = repr(clipped(fmt)) if isinstance(fmt, str) else schema.kind(fmt)
        raise where.error(pre + 'format', f'expected matrices or op4, got {got}')
    for key in _REQUIRED[fmt]:
        if spec.get(key) is None:
            raise where.error(pre + key, f'missing (format {fmt} needs '
                                         f'{", ".join(_REQUIRED[fmt])})')
    out = {'format': fmt, 'files': {}}
    for key in ('file', 'mass', 'stiffness', 'grids', 'boundary_grids', 'dtm_grids',
                'ltm_rows'):
        if spec.get(key) is not None:
            out['files'][key] = _spec_text(spec[key], where, pre + key)
    names = []
    for key in ('mass_name', 'stiffness_name'):
        names.append(None if spec.get(key) is None else
                     _spec_text(spec[key], where, pre + key))
    out['names'] = names
    if spec.get('units') is not None:
        _spec_text(spec['units'], where, pre + 'units')
    out['units'] = _units(spec, where, pre)
    ref = spec.get('reference_point')
    out['reference'] = None if ref is None else schema.vector(ref, 3, where,
                                                              pre + 'reference_point')
    if ref is not None:
        from .readers import MAX_COORDINATE
        worst = float(np.max(np.abs(out['reference'])))
        if worst > MAX_COORDINATE:
            raise where.error(pre + 'reference_point', f'coordinate {worst:g} beyond '
                                                       f'{MAX_COORDINATE:g} (FE length units)')
    count = spec.get('mode_count')
    out['count'] = None if count is None else schema.integer(count, where, pre + 'mode_count',
                                                             lo=1)
    fmax = spec.get('max_frequency_hz')
    out['fmax'] = None if fmax is None else schema.number(fmax, where, pre + 'max_frequency_hz',
                                                          positive=True)
    damping = spec.get('damping_ratio')
    out['damping'] = None if damping is None else schema.number(
        damping, where, pre + 'damping_ratio', nonnegative=True)
    boundary = spec.get('boundary')
    if boundary is not None:
        boundary = _grid_ids(boundary if isinstance(boundary, list) else [boundary], where,
                             pre + 'boundary')
    out['boundary'] = boundary
    nodes = spec.get('nodes')
    out['nodes'] = None if nodes is None else _grid_ids(nodes, where, pre + 'nodes')
    out['dtm'] = None if spec.get('dtm') is None else _spec_text(spec['dtm'], where, pre + 'dtm')
    out['atm'] = None if spec.get('atm') is None else _spec_text(spec['atm'], where, pre + 'atm')
    out['ltm'] = None if spec.get('ltm') is None else _spec_text(spec['ltm'], where, pre + 'ltm')
    out['ltm_element'] = None if spec.get('ltm_element') is None else \
        _spec_text(spec['ltm_element'], where, pre + 'ltm_element')
    if fmt == 'matrices':
        for key in ('dtm', 'dtm_grids', 'atm', 'ltm', 'ltm_rows', 'ltm_element'):
            if spec.get(key) is not None:
                raise where.error(pre + key, 'op4 only (a recovery matrix of a Craig-Bampton '
                                             'file)')
        return out
    if (spec.get('dtm') is None) != (spec.get('dtm_grids') is None):
        missing = 'dtm_grids' if spec.get('dtm_grids') is None else 'dtm'
        raise where.error(pre + missing, 'missing (a recovery matrix needs both dtm, its name '
                                         'in the OP4 file, and dtm_grids, its grids)')
    if (spec.get('ltm') is None) != (spec.get('ltm_rows') is None):
        missing = 'ltm_rows' if spec.get('ltm_rows') is None else 'ltm'
        raise where.error(pre + missing, 'missing (a load recovery matrix needs both ltm, its '
                                         'name in the OP4 file, and ltm_rows, its rows)')
    if spec.get('atm') is not None and spec.get('dtm') is None:
        raise where.error(pre + 'atm', 'recovers the accelerations of the grids of a DTM: give '
                                       'dtm and dtm_grids')
    if spec.get('ltm_element') is not None and spec.get('ltm') is None:
        raise where.error(pre + 'ltm_element', 'names the items of a load recovery matrix: '
                                               'give ltm and ltm_rows')
    if nodes is not None and spec.get('dtm') is None:
        raise where.error(pre + 'nodes', 'op4 nodes are recovered grids: give dtm and '
                                         'dtm_grids')
    return out


def load_component(spec, base_dir=None, where=None, contents=None):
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
    contents : dict, optional
        ``fe:`` key -> the bytes of the file it names, read by
        :func:`~discus_ros.core.inputs.yamlio.read_bytes` (the files not given are read here,
        the same way).

    """
    from .readers import read_grid_table, read_matrix, read_op4
    from .reduction import reduce_craig_bampton, reduce_matrices
    checked = check_spec(spec, where)
    files = {k: _path(base_dir, v) for k, v in checked['files'].items()}
    data = contents or {}
    units, ref, count, fmax = (checked[k] for k in ('units', 'reference', 'count', 'fmax'))
    if checked['format'] == 'matrices':
        # The grids first: the matrices' declared sizes are checked against them.
        grids = read_grid_table(files['grids'], data.get('grids'))
        mass = read_matrix(files['mass'], 'M', data.get('mass'), grids)
        stiffness = read_matrix(files['stiffness'], 'K', data.get('stiffness'), grids)
        return reduce_matrices(mass, stiffness, grids, checked['boundary'], units, ref, count,
                               fmax, checked['nodes'],
                               {'mass': files['mass'], 'stiffness': files['stiffness']})
    m, k, used = read_op4(files['file'], *checked['names'], data=data.get('file'))
    grids = read_grid_table(files['boundary_grids'], data.get('boundary_grids'))
    recovery = None
    if checked['dtm'] is not None:
        from .readers import read_op4_matrix
        name = checked['dtm']
        recovery = {'dtm': read_op4_matrix(files['file'], name, data.get('file')),
                    'name': name.upper(),
                    'grids': read_grid_table(files['dtm_grids'], data.get('dtm_grids')),
                    'nodes': checked['nodes']}
        if checked['atm'] is not None:
            recovery['atm'] = checked_atm(
                read_op4_matrix(files['file'], checked['atm'], data.get('file')),
                checked['atm'].upper(), recovery['dtm'], recovery['name'], files['file'])
    loads = None
    if checked['ltm'] is not None:
        from .readers import read_op4_matrix
        from .recovery import read_load_rows
        name = checked['ltm']
        loads = {'ltm': read_op4_matrix(files['file'], name, data.get('file')),
                 'name': name.upper(),
                 'rows': read_load_rows(files['ltm_rows'], data.get('ltm_rows'),
                                        checked['ltm_element'])}
    model = reduce_craig_bampton(m, k, grids, units, ref, count, fmax, files['file'], used,
                                 recovery, loads)
    if recovery is not None and recovery.get('atm'):
        model.recovery_check['atm'] = recovery['atm']
    return model


#: Largest difference of an ATM from its DTM, over the DTM's largest term.
ATM_TOLERANCE = 1e-9


def checked_atm(atm, name, dtm, dtm_name, source):
    """
    Check an acceleration recovery matrix against the DTM of the same grids; return its name.

    In the displacement form the accelerations of the recovered grids are the DTM applied to
    the accelerations of the Craig-Bampton coordinates (pyYeti's CLA data of the outboard use
    ``MUG1`` as both): the nodes' accelerations then follow from the DTM's node shapes, and
    an ATM that differs (other rows, another form) is refused rather than ignored.
    """
    atm = np.asarray(atm, dtype=float)
    if atm.shape != np.shape(dtm):
        raise ModelError(f'{name} is {atm.shape[0]} x {atm.shape[1]}; an acceleration recovery '
                         f'of the grids of {dtm_name} is {dtm.shape[0]} x {dtm.shape[1]}', source)
    scale = max(float(np.max(np.abs(dtm))), 1e-300)
    diff = float(np.max(np.abs(atm - dtm))) / scale if atm.size else 0.0
    if not diff <= ATM_TOLERANCE:
        raise ModelError(f'{name} differs from {dtm_name} by {diff:.3g} of its largest term: the '
                         f"nodes' accelerations are recovered from {dtm_name}'s shapes, and an "
                         'ATM of another form is not read', source)
    return name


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
    if model.internal_loads:
        entry['internal_loads'] = [{'name': n, 'quantity': q, 'modes': _floats(c)}
                                   for n, q, c in model.internal_loads]
    if notes:
        entry['notes'] = notes
    return entry


def expand_fe(data, where):
    """
    Return the appendage dict of an ``fe:`` source, with its modes computed.

    The mapping is checked (:func:`check_spec`), each file it names read once by
    :func:`~discus_ros.core.inputs.yamlio.read_bytes` (a FIFO or a device refused before it
    is opened), those bytes keyed and, on a cache miss, parsed; a cached entry is used
    only when :func:`cached_fields_problem` finds nothing, and then only its fields
    (the model file's ``mount`` and other keys stay).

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
    checked = check_spec(spec, where)           # before anything is keyed or read
    contents = {}
    for key, value in checked['files'].items():  # each file read once: keyed and parsed
        try:
            contents[key] = read_bytes(_path(base, value))
        except ModelError as exc:
            raise where.error('fe', str(exc)) from None
    damping = checked['damping']
    key = fe_cache.component_key(spec, contents, damping)
    fields = fe_cache.lookup(key, lambda f: cached_fields_problem(f, checked) is None)
    if fields is None:
        try:
            model = load_component(spec, base, where, contents)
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
    out.update((k, fields[k]) for k in CACHED_KEYS if k in fields)
    out.setdefault('mount', data.get('mount') or {})
    return out


def _finite(values, n, positive=False):
    """Tell whether ``values`` is a list of ``n`` finite numbers (> 0 if ``positive``)."""
    return (isinstance(values, list) and len(values) == n and all(
        type(v) in (int, float) and math.isfinite(v) and (v > 0.0 or not positive)
        for v in values))


def _rows(values, n):
    """Tell whether ``values`` is ``n`` rows of 6 finite numbers."""
    return isinstance(values, list) and len(values) == n and all(_finite(r, 6) for r in values)


def cached_fields_problem(fields, checked):
    """
    Return why cached appendage fields do not fit an ``fe:`` mapping (None: they do).

    Exactly the fields :func:`appendage_entry` writes for that mapping (``checked``:
    :func:`check_spec`'s dict), with their shapes: a mass > 0, 3 and 6 finite numbers,
    ``n >= 1`` modes (at most ``mode_count``) with finite frequencies > 0 in increasing
    order (at most ``max_frequency_hz``), modal masses > 0, ``n`` rows of 6
    participations, ``n`` labels, the damping ratios of the mapping; nodes (names
    ``g<grid id>``, those of ``nodes`` when given) with 3 finite numbers and ``n`` rows of
    6 shapes.
    """
    if not isinstance(fields, dict) or \
            not set(CACHED_KEYS) - {'nodes', 'internal_loads'} <= set(fields) or \
            not set(fields) <= set(CACHED_KEYS):
        return 'not the fields of an appendage'
    mass = fields['mass']
    if not (type(mass) in (int, float) and math.isfinite(mass) and mass > 0.0):
        return 'mass'
    if not _finite(fields['center_of_mass'], 3) or not _finite(fields['inertia'], 6):
        return 'center_of_mass or inertia'
    modes = fields['modes']
    damping = checked['damping']
    if not isinstance(modes, dict) or set(modes) != set(_MODE_FIELDS) | (
            set() if damping is None else {'damping_ratios'}):
        return 'modes: not the fields of modes'
    freqs = modes['frequencies_hz']
    n = len(freqs) if isinstance(freqs, list) else 0
    if n == 0 or (checked['count'] is not None and n > checked['count']) or \
            not _finite(freqs, n, positive=True) or any(b < a for a, b in zip(freqs, freqs[1:])):
        return 'modes.frequencies_hz'
    if checked['fmax'] is not None and freqs[-1] > checked['fmax'] * (1.0 + 1e-12):
        return 'modes.frequencies_hz beyond max_frequency_hz'
    labels = modes['labels']
    if not _finite(modes['modal_masses'], n, positive=True) or \
            not _rows(modes['participation'], n) or not isinstance(labels, list) or \
            len(labels) != n or not all(isinstance(t, str) and 0 < len(t) <= 200
                                        for t in labels):
        return 'modes: modal_masses, participation or labels'
    if damping is not None and modes['damping_ratios'] != [damping] * n:
        return 'modes.damping_ratios'
    problem = _internal_loads_problem(fields.get('internal_loads'), checked, n)
    if problem:
        return problem
    wanted = checked['nodes']
    nodes = fields.get('nodes')
    if nodes is None:
        return None if not wanted else 'nodes missing'
    if checked['format'] != 'matrices' or not isinstance(nodes, list) or not nodes or \
            len(nodes) > (AUTO_NODES if wanted is None else len(wanted)):
        return 'nodes'
    names = [f'g{g}' for g in wanted] if wanted is not None else None
    for i, node in enumerate(nodes):
        if not isinstance(node, dict) or set(node) != {'name', 'position', 'shapes'} or \
                not isinstance(node['name'], str) or not _finite(node['position'], 3) or \
                not _rows(node['shapes'], n):
            return f'nodes[{i}]'
        if (names[i] != node['name']) if names else not _NODE_NAME.fullmatch(node['name']):
            return f'nodes[{i}].name'
    if names and len(nodes) != len(names):
        return 'nodes'
    return None


def _internal_loads_problem(loads, checked, n):
    """Return why cached internal loads do not fit the mapping (None: they do)."""
    if loads is None:
        return None if checked['ltm'] is None else 'internal_loads missing'
    if checked['ltm'] is None or not isinstance(loads, list) or not loads:
        return 'internal_loads'
    from .recovery import QUANTITY_SCALE
    from ..inputs.schema import NAME_PATTERN
    names = set()
    for i, item in enumerate(loads):
        if not isinstance(item, dict) or set(item) != {'name', 'quantity', 'modes'} or \
                not isinstance(item['name'], str) or not NAME_PATTERN.match(item['name']) or \
                item['name'] in names or item['quantity'] not in QUANTITY_SCALE or \
                not _finite(item['modes'], n):
            return f'internal_loads[{i}]'
        names.add(item['name'])
    return None
