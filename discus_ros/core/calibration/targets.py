r"""
Targets files of a calibration: the frequencies (and shapes) a model is fitted to.

The format is documented in docs/skylab.md ("Calibration"); :func:`load_targets`
reads and checks a file (one-line ModelError naming the file, the mode and the
field), :func:`targets_from_dict` a parsed mapping. The pairings a file may ask for
(``description``, ``order``, ``mac``) are :data:`PAIRINGS`, described in
:mod:`discus_ros.core.calibration.fit`.
"""

from dataclasses import dataclass
import os

import numpy as np

from ..inputs import load_yaml, Location, schema
from ..model import DOF_NAMES

FORMAT_VERSION = 1
DEFAULT_MAC_THRESHOLD = 0.5
PAIRINGS = ('description', 'order', 'mac')
_TARGET_KEYS = {'format_version', 'name', 'notes', 'description', 'pairing', 'modes',
                'parameters', 'max_evaluations', 'tolerance', 'measured', 'mac_threshold'}
_MODE_KEYS = {'mode', 'frequency_hz', 'description', 'weight', 'shape', 'notes'}
_MEASURED_KEYS = {'frame', 'dofs', 'notes'}
_PARAM_KEYS = {'name', 'bounds', 'initial', 'notes'}


@dataclass(frozen=True)
class Target:
    """One target mode: frequency, and optionally description and shape."""

    mode: int
    frequency_hz: float
    description: str = ''
    weight: float = 1.0
    shape: tuple = None       # one value per measured DOF (Targets.measured), or None


@dataclass(frozen=True)
class Targets:
    """A parsed targets file."""

    modes: tuple
    parameters: tuple         # of (name, bounds or None, initial or None)
    pairing: str = 'description'
    max_evaluations: int = 2000
    tolerance: float = 1e-10
    source: str = '<dict>'
    measured: tuple = ()      # of (frame name, tuple of DOF indices)
    mac_threshold: float = DEFAULT_MAC_THRESHOLD

    @property
    def measured_count(self):
        """Return the number of measured DOF (the length of every target shape)."""
        return sum(len(dofs) for _, dofs in self.measured)


def load_targets(path):
    """Read and validate a targets file (YAML); raise ModelError naming the file."""
    source = os.fspath(path)
    return targets_from_dict(load_yaml(source, 'targets'), source)


def _positive(value, where, fld):
    """Return a finite number > 0 (the targets' wording: one message for every failure)."""
    return schema.number(value, where, fld, positive=True, expected='a finite number > 0')


def _measured(data, top):
    """Parse the ``measured`` list: ((frame, (dof indices)), ...)."""
    items = data.get('measured')
    if items is None:
        return ()
    if not isinstance(items, list) or not items:
        raise top.error('measured', 'expected a non-empty list of {frame, dofs}')
    out, seen = [], set()
    for i, item in enumerate(items):
        fld = f'measured[{i}]'
        if not isinstance(item, dict):
            raise top.error(fld, 'expected a mapping with frame and dofs')
        schema.check_keys(item, _MEASURED_KEYS, ('frame', 'dofs'), top, fld + '.')
        frame = item['frame']
        if not isinstance(frame, str) or not frame.strip():
            raise top.error(fld + '.frame', 'expected a frame name (module, appendage or '
                                            'APPENDAGE/node)')
        frame = frame.strip()
        if frame in seen:
            raise top.error(fld + '.frame', f"frame '{frame}' given twice")
        seen.add(frame)
        dofs = item['dofs']
        if isinstance(dofs, str):
            dofs = [dofs]
        if not isinstance(dofs, list) or not dofs or len(set(map(str, dofs))) != len(dofs) \
                or any(d not in DOF_NAMES for d in dofs):
            raise top.error(fld + '.dofs', 'expected distinct DOF names of x y z rx ry rz')
        out.append((frame, tuple(DOF_NAMES.index(d) for d in dofs)))
    return tuple(out)


def targets_from_dict(data, source='<dict>'):
    """Validate parsed targets data and return :class:`Targets`."""
    top = Location(source)
    if not isinstance(data, dict):
        raise top.error(None, 'expected a mapping at the top level')
    schema.check_keys(data, _TARGET_KEYS, (), top)
    if data.get('format_version', FORMAT_VERSION) != FORMAT_VERSION:
        raise top.error('format_version', f'unsupported version {data["format_version"]!r}')
    pairing = data.get('pairing', 'description')
    if pairing not in PAIRINGS:
        raise top.error('pairing', f"expected 'description', 'order' or 'mac', got {pairing!r}")
    measured = _measured(data, top)
    n_measured = sum(len(d) for _, d in measured)
    threshold = data.get('mac_threshold', DEFAULT_MAC_THRESHOLD)
    threshold = schema.number(threshold, top, 'mac_threshold', nonnegative=True,
                              expected='a number in [0, 1]')
    if threshold > 1.0:
        raise top.error('mac_threshold', f'expected a number in [0, 1], got {threshold:g}')
    modes = data.get('modes')
    if not isinstance(modes, list) or not modes:
        raise top.error('modes', 'expected a non-empty list of target modes')
    targets, seen = [], set()
    for i, item in enumerate(modes):
        where = top.sub(f'modes[{i}]')
        if not isinstance(item, dict):
            raise where.error(None, 'expected a mapping with mode and frequency_hz')
        schema.check_keys(item, _MODE_KEYS, ('mode', 'frequency_hz'), where)
        mode = schema.integer(item['mode'], where, 'mode', lo=1, what='an elastic mode number')
        if mode in seen:
            raise where.error('mode', f'mode {mode} given twice')
        seen.add(mode)
        desc = item.get('description', '')
        if not isinstance(desc, str):
            raise where.error('description', 'expected a string')
        shape = item.get('shape')
        if shape is not None:
            if not measured:
                raise where.error('shape', "a shape needs the top-level 'measured' list of "
                                           'the measured frames and DOF')
            shape = schema.vector(shape, n_measured, where, 'shape')
            if not np.any(shape):
                raise where.error('shape', 'all zero (a mode shape cannot be paired by MAC)')
            shape = tuple(float(v) for v in shape)
        targets.append(Target(mode, _positive(item['frequency_hz'], where, 'frequency_hz'),
                              desc.strip(), _positive(item.get('weight', 1.0), where, 'weight'),
                              shape))
    targets.sort(key=lambda t: t.mode)
    if pairing == 'mac' and not any(t.shape is not None for t in targets):
        raise top.error('pairing', "'mac' needs target mode shapes ('measured' and a "
                                   "'shape' per target)")
    params = []
    for i, item in enumerate(data.get('parameters') or []):
        where = top.sub(f'parameters[{i}]')
        if isinstance(item, str):
            item = {'name': item}
        if not isinstance(item, dict) or 'name' not in item:
            raise where.error('name', 'expected a parameter name or a mapping with name')
        schema.check_keys(item, _PARAM_KEYS, (), where)
        bounds = item.get('bounds')
        if bounds is not None:
            if not isinstance(bounds, list) or len(bounds) != 2:
                raise where.error('bounds', 'expected [lower, upper] scale factors')
            bounds = tuple(_positive(b, where, f'bounds[{j}]') for j, b in enumerate(bounds))
            if bounds[0] >= bounds[1]:
                raise where.error('bounds', f'lower {bounds[0]:g} is not below upper '
                                            f'{bounds[1]:g}')
        initial = item.get('initial')
        if initial is not None:
            initial = _positive(initial, where, 'initial')
        if not isinstance(item['name'], str):
            raise where.error('name', 'expected a string')
        params.append((item['name'].strip(), bounds, initial))
    max_eval = schema.integer(data.get('max_evaluations', 2000), top, 'max_evaluations', lo=1)
    tol = _positive(data.get('tolerance', 1e-10), top, 'tolerance')
    return Targets(tuple(targets), tuple(params), pairing, max_eval, tol, source, measured,
                   float(threshold))


__all__ = ['DEFAULT_MAC_THRESHOLD', 'FORMAT_VERSION', 'load_targets', 'PAIRINGS', 'Target',
           'Targets', 'targets_from_dict']
