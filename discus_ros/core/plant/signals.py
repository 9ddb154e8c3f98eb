"""
The signals of a plant: input and output names and their components.

An input is ``FRAME[:COMPONENTS]`` (a wrench at a frame, the components among
:data:`WRENCH_COMPONENTS`, all six by default); an output ``KIND:NAME[:COMPONENTS]``
with the kinds of :data:`OUTPUT_KINDS` (``load`` at an interface, ``pose``,
``velocity``, ``acceleration`` of a frame, ``internal`` an appendage's internal load
``'<appendage>.<load>'``, one component ``value``). :func:`parse_input` and
:func:`parse_output` turn them into indices.
"""

import numpy as np

from ..errors import InputError

#: Wrench components, the order used everywhere (inputs and interface loads).
WRENCH_COMPONENTS = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
#: Small-motion components of a pose output.
POSE_COMPONENTS = ('x', 'y', 'z', 'rx', 'ry', 'rz')
#: Components of a velocity output.
VELOCITY_COMPONENTS = ('vx', 'vy', 'vz', 'wx', 'wy', 'wz')
#: Components of an acceleration output.
ACCELERATION_COMPONENTS = ('ax', 'ay', 'az', 'alpha_x', 'alpha_y', 'alpha_z')
#: The one component of an internal-load output (N, N m or Pa by the load's quantity).
INTERNAL_COMPONENTS = ('value',)
#: Output kinds and their components.
OUTPUT_KINDS = {'load': WRENCH_COMPONENTS, 'pose': POSE_COMPONENTS,
                'velocity': VELOCITY_COMPONENTS, 'acceleration': ACCELERATION_COMPONENTS,
                'internal': INTERNAL_COMPONENTS}


#: SI units of the components of each output kind (an internal load's: by its quantity).
OUTPUT_UNITS = {'load': ('N', 'N', 'N', 'N m', 'N m', 'N m'),
                'pose': ('m', 'm', 'm', 'rad', 'rad', 'rad'),
                'velocity': ('m/s', 'm/s', 'm/s', 'rad/s', 'rad/s', 'rad/s'),
                'acceleration': ('m/s^2', 'm/s^2', 'm/s^2', 'rad/s^2', 'rad/s^2', 'rad/s^2')}
#: SI units of the wrench components of an input.
WRENCH_UNITS = {'fx': 'N', 'fy': 'N', 'fz': 'N', 'mx': 'N m', 'my': 'N m', 'mz': 'N m'}


def signal_unit(name, internal_units=None):
    """
    Return the SI unit of a signal name (``load:ATM.mx`` -> ``N m``, ``OWS.mx`` -> ``N m``).

    ``internal_units`` maps an internal load ``'<appendage>.<load>'`` to its unit
    (``ResponseModel.internal_load_units``; without it, or for a load it lacks:
    ``'N, N m or Pa'``).
    """
    base, _, comp = name.rpartition('.')
    if ':' in base:
        kind, _, rest = base.partition(':')
        if kind == 'internal':
            return (internal_units or {}).get(rest, 'N, N m or Pa')
        return OUTPUT_UNITS[kind][OUTPUT_KINDS[kind].index(comp)]
    return WRENCH_UNITS[comp]


# ---------------------------------------------------------------------------- signal specs

def _components(text, allowed, what):
    """Return the indices of comma-separated component names (all of them when empty)."""
    if text is None or text == '':
        return tuple(range(len(allowed)))
    out = []
    for part in str(text).split(','):
        name = part.strip()
        if name not in allowed:
            raise InputError(f'{what}: unknown component {name!r} (components: '
                             + ', '.join(allowed) + ')')
        index = allowed.index(name)
        if index in out:
            raise InputError(f'{what}: component {name!r} given twice')
        out.append(index)
    return tuple(out)


def _split_components(text, allowed):
    """Split ``NAME[:COMPONENTS]``: a last ``:part`` is components if it names only them."""
    name, sep, tail = text.rpartition(':')
    if sep and name and tail and all(p.strip() in allowed for p in tail.split(',')):
        return name, tail
    return text, None


def parse_input(spec):
    """
    Return ``(frame, component indices)`` of an input spec.

    Parameters
    ----------
    spec : str or tuple
        ``'FRAME'`` (all six wrench components), ``'FRAME:fx,mz'``, or a tuple
        ``(frame, components)`` with component names or indices.

    Returns
    -------
    tuple (str, tuple of int)

    """
    if isinstance(spec, str):
        frame, comps = _split_components(spec.strip(), WRENCH_COMPONENTS)
    else:
        frame, comps = _pair(spec, 'input')
    return frame, _component_indices(comps, WRENCH_COMPONENTS, f'input {frame!r}')


def parse_output(spec):
    """
    Return ``(kind, name, component indices)`` of an output spec.

    Parameters
    ----------
    spec : str or tuple
        ``'KIND:NAME'`` (all six components), ``'KIND:NAME:COMPONENTS'``
        (e.g. ``'pose:ATM:rx'``, ``'load:ATM:mx,my'``), or a tuple
        ``(kind, name, components)``. Kinds: :data:`OUTPUT_KINDS`.

    Returns
    -------
    tuple (str, str, tuple of int)

    """
    if isinstance(spec, str):
        kind, sep, rest = spec.strip().partition(':')
        if not sep or not rest:
            raise InputError(f'output {spec!r}: expected KIND:NAME[:COMPONENTS] (kinds: '
                             + ', '.join(OUTPUT_KINDS) + ')')
        comps = None
        if kind in OUTPUT_KINDS:
            rest, comps = _split_components(rest, OUTPUT_KINDS[kind])
    else:
        try:
            kind, rest, comps = spec
        except (TypeError, ValueError):
            raise InputError(f'output {spec!r}: expected (kind, name, components)') from None
    if kind not in OUTPUT_KINDS:
        raise InputError(f'output {spec!r}: unknown kind {kind!r} (kinds: '
                         + ', '.join(OUTPUT_KINDS) + ')')
    return kind, rest, _component_indices(comps, OUTPUT_KINDS[kind], f'output {kind}:{rest}')


def _pair(spec, what):
    try:
        name, comps = spec
    except (TypeError, ValueError):
        raise InputError(f'{what} {spec!r}: expected (frame, components)') from None
    return name, comps


def _component_indices(comps, allowed, what):
    if comps is None or isinstance(comps, str):
        return _components(comps, allowed, what)
    out = []
    for c in comps:
        if isinstance(c, str):
            out.extend(_components(c, allowed, what))
        elif isinstance(c, (int, np.integer)) and 0 <= int(c) < len(allowed):
            out.append(int(c))
        else:
            raise InputError(f'{what}: component {c!r} is neither a name nor 0..'
                             f'{len(allowed) - 1}')
    if len(set(out)) != len(out):
        raise InputError(f'{what}: a component given twice')
    return tuple(out)
