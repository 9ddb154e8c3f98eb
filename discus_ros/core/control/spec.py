r"""
The ``control:`` and ``sensors:`` sections of a model file: the loops and sensors, checked.

A loop is one of two forms (docs/model-format.md, "Control"):

* an **attitude law** :class:`AttitudeLaw` ``{name, sensor, actuator, kp, kd, ki}``: the
  sensor frame's small rotation :math:`\theta` and angular rate :math:`\omega` (inertial,
  rigid-body and elastic, in the sensor's own axes) give the torque

  .. math:: \tau_s = -(K_p\,\theta + K_d\,\omega + K_i \textstyle\int \theta\,dt),

  with diagonal gains in the sensor's axes (N m/rad, N m s/rad, N m/(rad s)), applied as
  that vector at the actuator frame, a pure torque (CMGs, reaction wheels): in the
  actuator's axes :math:`\tau_a = R_a^T R_s \tau_s` (nominal orientations);
* a **linear controller** :class:`LinearController` ``{name, controller: FILE.npz, inputs,
  outputs}``: :math:`\dot x_c = A x_c + B s`, :math:`w = C x_c + D s`, with *s* the plant
  output signals ``inputs`` (``KIND:NAME.COMPONENT``, docs/plant.md) and *w* the wrench
  input signals ``outputs`` (``FRAME.COMPONENT``) it drives; its states are appended to the
  system's.

Both may carry ``gain`` (default 1): a factor on the loop's output (all gains of an attitude
law), the handle of a gain sweep and of a campaign's dispersion.

Frames. A sensor is any frame whose motion is defined: a module (a vehicle when docked), an
appendage mount (named after the appendage), an appendage node ``<appendage>/<node>``, a
load point. An actuator is a wrench frame: a module, a node or a load point. A loop on a
vehicle's frame is closed only while that vehicle is docked.

A ``sensors:`` entry :class:`Sensor` ``{name, frame}`` names a frame whose attitude, rate
and acceleration a GNC stack reads (:mod:`discus_ros.core.control.sensors`).

:func:`parse_control` and :func:`parse_sensors` are called by the model loader
(:mod:`discus_ros.core.model`); every error is one :class:`~discus_ros.core.errors.ModelError`
line naming the file, the loop (or sensor) and the field.
"""

from dataclasses import dataclass
import io
import os

import numpy as np

from ..errors import DiscusError, ModelError
from ..inputs import schema
from ..plant import OUTPUT_KINDS, WRENCH_COMPONENTS

__all__ = ['AttitudeLaw', 'LinearController', 'MAX_CONTROLLER_STATES', 'Sensor',
           'parse_control', 'parse_sensors', 'StationFrameNames']

#: Most states a linear controller may have (its matrices are dense).
MAX_CONTROLLER_STATES = 2000
_ATTITUDE_KEYS = {'name', 'sensor', 'actuator', 'kp', 'kd', 'ki', 'gain'}
_CONTROLLER_KEYS = {'name', 'controller', 'inputs', 'outputs', 'gain'}
_SENSOR_KEYS = {'name', 'frame'}


@dataclass(frozen=True)
class AttitudeLaw:
    """
    An attitude law: torque at ``actuator`` from the attitude and rate at ``sensor``.

    Attributes
    ----------
    name : str
        The loop's name.
    sensor, actuator : str
        Frame names (module docstring).
    kp, kd, ki : ndarray (3,)
        Diagonal gains in the sensor's axes (N m/rad, N m s/rad, N m/(rad s)), >= 0.
    gain : float
        Factor on all three gains (1: as given).

    """

    name: str
    sensor: str
    actuator: str
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    gain: float = 1.0

    @property
    def frames(self):
        """Return the frames the loop uses (sensor, actuator)."""
        return (self.sensor, self.actuator)


@dataclass(frozen=True)
class LinearController:
    """
    A linear time-invariant controller from plant output signals to wrench inputs.

    Attributes
    ----------
    name : str
        The loop's name.
    file : str
        The controller file as given (relative to the model file).
    A, B, C, D : ndarray
        ``(n, n)``, ``(n, inputs)``, ``(outputs, n)``, ``(outputs, inputs)`` (continuous).
    inputs : tuple of (str, str, int)
        Plant output signals ``(kind, name, component)`` it reads.
    outputs : tuple of (str, int)
        Wrench inputs ``(frame, component)`` it drives.
    gain : float
        Factor on its output (1: as given).

    """

    name: str
    file: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple
    outputs: tuple
    gain: float = 1.0

    @property
    def frames(self):
        """Return the frames the loop uses (its signals' frames or children)."""
        return tuple(dict.fromkeys([n for _, n, _ in self.inputs]
                                   + [f for f, _ in self.outputs]))

    @property
    def input_names(self):
        """Return the input signals as ``KIND:NAME.COMPONENT``."""
        return tuple(f'{k}:{n}.{OUTPUT_KINDS[k][c]}' for k, n, c in self.inputs)

    @property
    def output_names(self):
        """Return the output signals as ``FRAME.COMPONENT``."""
        return tuple(f'{f}.{WRENCH_COMPONENTS[c]}' for f, c in self.outputs)


@dataclass(frozen=True)
class Sensor:
    """A named sensor frame (attitude, rate and acceleration read there)."""

    name: str
    frame: str


class StationFrameNames:
    """
    The frame names a model defines, in every configuration (vehicles included).

    Attributes
    ----------
    motion : dict
        Frame -> what it is, for every frame whose motion is defined (sensors).
    wrench : set of str
        The wrench frames (actuators).
    children : set of str
        Interface children (``load:`` signals).
    internal : set of str
        Appendage internal loads ``'<appendage>.<load>'`` (``internal:`` signals).
    vehicle_of : dict
        Frame -> the vehicle it belongs to (frames that exist only while it is docked).

    """

    def __init__(self, modules, appendages, load_points, vehicles):
        self.motion, self.wrench, self.children, self.vehicle_of = {}, set(), set(), {}
        self.internal = set()
        for m in modules:
            self.motion[m.name] = 'module'
            self.wrench.add(m.name)
            if m.parent is not None:
                self.children.add(m.name)
        for v in vehicles:
            self.motion[v.name] = 'vehicle'
            self.wrench.add(v.name)
            self.children.add(v.name)
            self.vehicle_of[v.name] = v.name
        for a in appendages:
            self.motion[a.name] = 'appendage mount'
            self.children.add(a.name)
            self.internal.update(f'{a.name}.{ld.name}' for ld in a.internal_loads)
            for nd in a.nodes:
                name = f'{a.name}/{nd.name}'
                self.motion[name] = 'appendage node'
                self.wrench.add(name)
        vehicle_names = {v.name for v in vehicles}
        for p in load_points:
            self.motion[p.name] = 'load point'
            self.wrench.add(p.name)
            if p.parent in vehicle_names:
                self.vehicle_of[p.name] = p.parent

    def pose_frames(self):
        """Return the frames with a pose output (modules, vehicles, mounts, nodes)."""
        return [n for n, k in self.motion.items() if k != 'load point']


# --------------------------------------------------------------------------- parsing

def _gains(value, ctx, field):
    """Return three gains >= 0: a list of 3 numbers, or one number for the three axes."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value] * 3
    return schema.vector(value, 3, ctx, field, nonnegative=True)


def _frame(value, ctx, field, allowed, what, frames):
    """Check a frame name among ``allowed``; the message lists them."""
    if not isinstance(value, str) or not value:
        raise ctx.error(field, f'expected a frame name, got {schema.kind(value)}')
    if value not in allowed:
        known = frames.motion.get(value)
        article = 'an' if known and known[0] in 'aeiou' else 'a'
        hint = f' ({article} {known}, not a {what})' if known else ''
        listed = ', '.join(sorted(allowed))
        if len(listed) > 300:
            listed = listed[:300] + ', ...'
        raise ctx.error(field, f"unknown {what} '{value}'{hint} ({what}s: {listed})")
    return value


def _input_signal(value, ctx, field, frames):
    """Check ``KIND:NAME.COMPONENT`` (a plant output signal); return (kind, name, index)."""
    if not isinstance(value, str):
        raise ctx.error(field, f'expected a signal KIND:NAME.COMPONENT, got {schema.kind(value)}')
    kind, sep, rest = value.strip().partition(':')
    name, dot, comp = rest.rpartition('.')
    if not sep or not dot or not name or kind not in OUTPUT_KINDS:
        raise ctx.error(field, f'{value!r} is not a signal KIND:NAME.COMPONENT (kinds: '
                               + ', '.join(OUTPUT_KINDS) + '; e.g. pose:ATM.rx)')
    comps = OUTPUT_KINDS[kind]
    if comp not in comps:
        raise ctx.error(field, f'{value!r}: unknown component {comp!r} (components of {kind}: '
                               + ', '.join(comps) + ')')
    if kind == 'load':
        _frame(name, ctx, field, frames.children, 'interface child', frames)
    elif kind == 'internal':
        _frame(name, ctx, field, frames.internal, 'internal load', frames)
    else:
        _frame(name, ctx, field, set(frames.pose_frames()), 'pose frame', frames)
    return kind, name, comps.index(comp)


def _output_signal(value, ctx, field, frames):
    """Check ``FRAME.COMPONENT`` (a wrench input signal); return (frame, index)."""
    if not isinstance(value, str):
        raise ctx.error(field, f'expected a signal FRAME.COMPONENT, got {schema.kind(value)}')
    name, dot, comp = value.strip().rpartition('.')
    if not dot or not name:
        raise ctx.error(field, f'{value!r} is not a wrench input FRAME.COMPONENT '
                               '(e.g. OWS.mx)')
    if comp not in WRENCH_COMPONENTS:
        raise ctx.error(field, f'{value!r}: unknown component {comp!r} (components: '
                               + ', '.join(WRENCH_COMPONENTS) + ')')
    _frame(name, ctx, field, frames.wrench, 'wrench frame', frames)
    return name, WRENCH_COMPONENTS.index(comp)


def _signals(value, ctx, field, check, frames):
    if not isinstance(value, list) or not value:
        raise ctx.error(field, f'expected a non-empty list of signals, got {schema.kind(value)}')
    out = []
    for i, item in enumerate(value):
        sig = check(item, ctx, f'{field}[{i}]', frames)
        if sig in out:
            raise ctx.error(f'{field}[{i}]', f'signal {item!r} given twice')
        out.append(sig)
    return tuple(out)


def _controller_file(value, ctx, base_dir):
    """Return (path as given, arrays A, B, C, D) of a controller file (.npz)."""
    from ..inputs import read_bytes
    text = schema.text(value, ctx, 'controller')
    path = text if os.path.isabs(text) or not base_dir else os.path.join(base_dir, text)
    if os.path.splitext(text)[1].lower() != '.npz':
        raise ctx.error('controller', f'{text}: expected a .npz file with arrays A, B, C, D '
                                      '(numpy.savez; discus plant -o FILE.npz writes one)')
    try:
        data = read_bytes(path)
    except ModelError as exc:
        raise ctx.error('controller', str(exc)) from None
    arrays = {}
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            missing = [k for k in 'ABCD' if k not in npz.files]
            if missing:
                raise ctx.error('controller', f'{text}: no array ' + ', '.join(missing)
                                + f' (arrays: {", ".join(sorted(npz.files)) or "none"})')
            for k in 'ABCD':
                arrays[k] = npz[k]
            dt = npz['dt'] if 'dt' in npz.files else None
    except DiscusError:
        raise
    except Exception as exc:  # noqa: B902 - any reader failure is one line naming the file
        raise ctx.error('controller', f'{text}: cannot read: '
                                      f'{str(exc).splitlines()[0][:200]}') from None
    if dt is not None:
        try:
            step = float(np.asarray(dt).reshape(-1)[0]) if np.asarray(dt).size else 0.0
        except (TypeError, ValueError):
            step = float('nan')
        if step != 0.0:
            raise ctx.error('controller', f'{text}: dt = {dt!r}: a discrete controller; give '
                                          'the continuous one (dt 0 or absent)')
    out = {}
    for k, arr in arrays.items():
        if arr.dtype.kind not in 'iuf' or arr.ndim != 2:
            raise ctx.error('controller', f'{text}: array {k} must be a 2-D array of numbers, '
                                          f'got {arr.ndim}-D {arr.dtype}')
        arr = arr.astype(float)
        if not np.all(np.isfinite(arr)):
            raise ctx.error('controller', f'{text}: array {k} has a non-finite entry')
        out[k] = arr
    return text, out


def _check_sizes(mats, n_in, n_out, ctx, text):
    a, b, c, d = mats['A'], mats['B'], mats['C'], mats['D']
    n = a.shape[0]
    if a.shape != (n, n):
        raise ctx.error('controller', f'{text}: A is {a.shape[0]} x {a.shape[1]}, not square')
    if n > MAX_CONTROLLER_STATES:
        raise ctx.error('controller', f'{text}: {n} states, more than {MAX_CONTROLLER_STATES}')
    for k, arr, want in (('B', b, (n, n_in)), ('C', c, (n_out, n)), ('D', d, (n_out, n_in))):
        if arr.shape != want and not (arr.size == 0 and 0 in want):
            raise ctx.error('controller', f'{text}: {k} is {arr.shape[0]} x {arr.shape[1]}, '
                                          f'expected {want[0]} x {want[1]} ({n} states, '
                                          f'{n_in} inputs, {n_out} outputs)')
    return {k: v.reshape(s) for (k, v), s in zip(
        mats.items(), ((n, n), (n, n_in), (n_out, n), (n_out, n_in)))}


def _parse_loop(data, ctx, frames, base_dir):
    if not isinstance(data, dict):
        raise ctx.error(None, f'expected a mapping, got {schema.kind(data)}')
    name = schema.name(data.get('name'), ctx)
    ctx = ctx.sub(f"control loop '{name}'")
    gain = schema.number(data['gain'], ctx, 'gain', nonnegative=True) if 'gain' in data else 1.0
    if 'controller' in data:
        schema.check_keys(data, _CONTROLLER_KEYS, ('name', 'controller', 'inputs', 'outputs'),
                          ctx, '', schema.FREE_KEYS)
        inputs = _signals(data['inputs'], ctx, 'inputs', _input_signal, frames)
        outputs = _signals(data['outputs'], ctx, 'outputs', _output_signal, frames)
        text, mats = _controller_file(data['controller'], ctx, base_dir)
        mats = _check_sizes(mats, len(inputs), len(outputs), ctx, text)
        for arr in mats.values():
            arr.flags.writeable = False
        return LinearController(name, text, mats['A'], mats['B'], mats['C'], mats['D'],
                                inputs, outputs, gain)
    schema.check_keys(data, _ATTITUDE_KEYS, ('name', 'sensor', 'actuator', 'kp', 'kd'), ctx,
                      '', schema.FREE_KEYS)
    sensor = _frame(data['sensor'], ctx, 'sensor', set(frames.motion), 'frame', frames)
    actuator = _frame(data['actuator'], ctx, 'actuator', frames.wrench, 'wrench frame', frames)
    gains = [_gains(data[k], ctx, k) if k in data else np.zeros(3) for k in ('kp', 'kd', 'ki')]
    for g in gains:
        g.flags.writeable = False
    return AttitudeLaw(name, sensor, actuator, *gains, gain=gain)


def parse_control(items, ctx, frames):
    """
    Return the loops of a ``control:`` list, checked (a tuple of loops).

    Parameters
    ----------
    items : list
        The list as read (None or empty: no loop).
    ctx : Location
        The model file's location (its directory is the base of controller files).
    frames : StationFrameNames
        The frames the model defines.

    Raises
    ------
    ModelError
        One line naming the file, the loop and the field.

    """
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ctx.error('control', f'expected a list of loops, got {schema.kind(items)}')
    source = ctx.source
    base_dir = (os.path.dirname(os.path.abspath(source))
                if source and not source.startswith('<') else None)
    loops, seen = [], set()
    for i, item in enumerate(items):
        loop = _parse_loop(item, ctx.sub(f'control[{i}]'), frames, base_dir)
        if loop.name in seen:
            raise ctx.sub(f"control loop '{loop.name}'").error('name', 'duplicate loop name')
        seen.add(loop.name)
        loops.append(loop)
    return tuple(loops)


def parse_sensors(items, ctx, frames):
    """Return the sensors of a ``sensors:`` list, checked (a tuple of :class:`Sensor`)."""
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ctx.error('sensors', f'expected a list of sensors, got {schema.kind(items)}')
    out, seen = [], set()
    for i, item in enumerate(items):
        where = ctx.sub(f'sensors[{i}]')
        if not isinstance(item, dict):
            raise where.error(None, f'expected a mapping, got {schema.kind(item)}')
        name = schema.name(item.get('name'), where)
        where = ctx.sub(f"sensor '{name}'")
        schema.check_keys(item, _SENSOR_KEYS, ('name', 'frame'), where, '', schema.FREE_KEYS)
        if name in seen:
            raise where.error('name', 'duplicate sensor name')
        seen.add(name)
        out.append(Sensor(name, _frame(item['frame'], where, 'frame', set(frames.motion),
                                       'frame', frames)))
    return tuple(out)
