"""
Conversions between numpy arrays and ROS 2 messages: the one edge where messages enter.

The nodes (:mod:`discus_ros.nodes.modal_server`, :mod:`discus_ros.nodes.response_node`)
call only these functions; everything behind them is numpy and the core.

Array layouts (std_msgs/Float64MultiArray, row-major, ``data_offset`` 0):

* ``mode_frequencies``: one dimension ``mode`` of size k; ``data[j]`` is the
  frequency of elastic mode j + 1 in Hz, ascending.
* ``mode_shapes``: two dimensions ``mode`` (size k, stride k n) and ``dof``
  (size n, stride n); ``data[j * n + i]`` is coordinate i of the
  mass-normalised shape of elastic mode j + 1, in the paper's generalised
  coordinates (:mod:`discus_ros.core.modes.assembly`: primary module's 6 DOF, then
  6 relative DOF per secondary module, then the cantilever mode amplitudes).
* ``modal_state``: one dimension ``state`` of size 2 n0 + 2 k with
  ``[q (n0), q_dot (n0), eta (k), eta_dot (k)]``: rigid-body modal
  coordinates and rates, then elastic modal coordinates and rates (SI).
* ``interface_loads_array`` (:func:`load_array_message`): every interface
  load of one output in one message. ``data_offset`` 2: ``data[0]`` and
  ``data[1]`` are the output's stamp (``sec`` and ``nanosec``, exact as
  float64; the padding a layout reader skips), then two dimensions: ``child``
  (size C, stride 6 C; label ``child:<name>,<name>,...``, the children in
  ``ResponseModel.interface_names`` order) and ``wrench`` (size 6, stride 6;
  label ``wrench:fx,fy,fz,tx,ty,tz``): ``data[2 + 6 i + j]`` is component j
  of child i's load, the values of ``interface_loads/<child>``.
* ``interface_load_peaks`` (:func:`load_peaks_message`): the running peaks of every
  interface load (:mod:`discus_ros.core.peaks`). ``data_offset`` 4: ``data[0]``,
  ``data[1]`` are the start (``sec``, ``nanosec``: the last reset) and ``data[2]``,
  ``data[3]`` the grid time of the latest state taken, then two dimensions:
  ``child`` (size C, stride 16 C; label ``child:<name>,...``, every child met since
  the start, in the order first met) and ``peak`` (size 16, stride 16; label
  ``peak:`` and the columns of :data:`PEAK_COLUMNS`): ``data[4 + 16 i + j]``. Columns
  0-7 are, for child i, the value of largest magnitude of ``fx`` ... ``tz`` (signed,
  N and N m) and the largest ``force`` and ``torque`` magnitudes; columns 8-15 the
  time each was first reached, in seconds after the start (exact to the nanosecond
  for runs shorter than 10^6 s).

Wrenches are ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m) in the frame named by
``header.frame_id``; quaternions are ``[x, y, z, w]``.

Serialized messages the integration thread takes and publishes without message objects:
:mod:`discus_ros.ros.cdr`. Any message by name, for the command line's ROS tools:
:mod:`discus_ros.ros.introspection`.

Sensor messages (Imu, Odometry): :mod:`discus_ros.ros.sensor_messages`; RViz markers:
:mod:`discus_ros.ros.marker_messages`.
"""

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseArray, WrenchStamped
import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

#: DiagnosticStatus levels by name.
OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR


def array_to_multiarray(values, labels):
    """
    Return a row-major Float64MultiArray of an n-dimensional array.

    Parameters
    ----------
    values : array_like
        The array; its number of dimensions must match ``labels``.
    labels : sequence of str
        One label per dimension, outermost first.

    Returns
    -------
    std_msgs.msg.Float64MultiArray

    """
    arr = np.ascontiguousarray(values, dtype=np.float64)
    if arr.ndim != len(labels):
        raise ValueError(f'expected {len(labels)} dimensions, got shape {arr.shape}')
    msg = Float64MultiArray()
    stride = arr.size
    dims = []
    for label, size in zip(labels, arr.shape):
        dims.append(MultiArrayDimension(label=label, size=int(size), stride=int(stride)))
        stride = stride // size if size else 0
    msg.layout.dim = dims
    msg.layout.data_offset = 0
    msg.data = arr.ravel().tolist()
    return msg


def multiarray_to_array(msg):
    """
    Return the numpy array held by a Float64MultiArray (inverse of array_to_multiarray).

    Parameters
    ----------
    msg : std_msgs.msg.Float64MultiArray
        A message with a row-major layout and ``data_offset`` 0.

    Returns
    -------
    ndarray
        Shaped by the layout's dimension sizes (1-D when the layout is empty).

    """
    data = np.asarray(msg.data, dtype=np.float64)
    shape = tuple(int(d.size) for d in msg.layout.dim)
    if not shape:
        return data
    return data[msg.layout.data_offset:].reshape(shape)


def frequencies_message(frequencies_hz):
    """Return the ``mode_frequencies`` message (Hz, ascending)."""
    return array_to_multiarray(np.asarray(frequencies_hz, dtype=np.float64), ['mode'])


def shapes_message(shapes):
    """Return the ``mode_shapes`` message of shapes given as (n dof, k modes) columns."""
    return array_to_multiarray(np.asarray(shapes, dtype=np.float64).T, ['mode', 'dof'])


def state_message(state):
    """Return the ``modal_state`` message of a 1-D state vector."""
    return array_to_multiarray(np.asarray(state, dtype=np.float64), ['state'])


def wrench_from_message(msg):
    """
    Return the frame id and the 6-vector of a WrenchStamped.

    Returns
    -------
    frame : str
        ``header.frame_id``.
    wrench : ndarray (6,)
        ``[Fx, Fy, Fz, Mx, My, Mz]``.

    """
    f = msg.wrench.force
    t = msg.wrench.torque
    return msg.header.frame_id, np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def twist_from_message(msg):
    """Return the frame id and the 6-vector ``[vx, vy, vz, wx, wy, wz]`` of a TwistStamped."""
    v = msg.twist.linear
    w = msg.twist.angular
    return msg.header.frame_id, [v.x, v.y, v.z, w.x, w.y, w.z]


def twist_message(velocity, frame_id, stamp):
    """Return a geometry_msgs/TwistStamped of ``[vx, vy, vz, wx, wy, wz]`` in ``frame_id``."""
    from geometry_msgs.msg import TwistStamped
    msg = TwistStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    v = [float(c) for c in velocity]
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = v[:3]
    msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = v[3:]
    return msg


def joint_state_from_message(msg):
    """Return (names, positions, velocities) of a sensor_msgs/JointState (lists)."""
    return list(msg.name), list(msg.position), list(msg.velocity)


def joint_state_message(names, positions, velocities=(), stamp=None):
    """Return a sensor_msgs/JointState (positions in rad, velocities in rad/s, optional)."""
    from sensor_msgs.msg import JointState
    msg = JointState()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.name = [str(n) for n in names]
    msg.position = [float(p) for p in positions]
    msg.velocity = [float(v) for v in velocities]
    return msg


def configuration_text(configuration, initial=None):
    """
    Return the text naming a configuration: ``dock=VEHICLE;...;angle:APPENDAGE=RAD;...``.

    The docked vehicles in docking order, then the angles that differ from ``initial``
    (a Configuration; None: every angle); ``''`` for the initial configuration.
    """
    base = dict(initial.angles) if initial is not None else {}
    parts = [f'dock={v}' for v in configuration.docked]
    parts += [f'angle:{n}={a!r}' for n, a in configuration.angles
              if initial is None or base.get(n) != a]
    return ';'.join(parts)


def configuration_from_text(text, initial):
    """
    Return the Configuration a text of :func:`configuration_text` names, from ``initial``.

    Items are separated by ``;`` (blanks ignored): ``dock=VEHICLE`` (in docking order)
    and ``angle:APPENDAGE=RAD``.

    Raises
    ------
    InputError
        An item that is neither, a number that is not finite, an unknown appendage
        (a vehicle is checked by ``configured_station``).

    """
    from discus_ros.core.errors import InputError
    conf = initial
    for item in (part.strip() for part in str(text).split(';')):
        if not item:
            continue
        key, sep, value = item.partition('=')
        key, value = key.strip(), value.strip()
        if sep and key == 'dock' and value:
            conf = conf.with_vehicle(value)
        elif sep and key.startswith('angle:') and key[6:].strip():
            try:
                angle = float(value)
            except ValueError:
                angle = math.nan
            if not math.isfinite(angle):
                raise InputError(f'configuration item {item!r}: the angle must be a finite '
                                 'number of rad')
            conf = conf.with_angle(key[6:].strip(), angle)
        else:
            raise InputError(f'configuration item {item!r}: expected dock=VEHICLE or '
                             'angle:APPENDAGE=RAD')
    return conf


def wrench_message(wrench, frame_id, stamp):
    """
    Return a WrenchStamped of a 6-vector.

    Parameters
    ----------
    wrench : array_like (6,)
        ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m).
    frame_id : str
        Frame the wrench is expressed in (and acts at).
    stamp : builtin_interfaces.msg.Time
        Header stamp.

    Returns
    -------
    geometry_msgs.msg.WrenchStamped

    """
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    return fill_wrench_message(msg, [float(v) for v in wrench], stamp)


def fill_wrench_message(msg, wrench, stamp):
    """
    Set the stamp and the 6 components of a WrenchStamped in place; return it.

    A node publishing every period keeps one message per topic and refills it:
    about a tenth of the cost of building a new one (rclpy copies a message
    when it is published, so it may be reused at once).

    Parameters
    ----------
    msg : geometry_msgs.msg.WrenchStamped
        The message to refill (its ``header.frame_id`` is kept).
    wrench : sequence of 6 float
        Python floats ``[Fx, Fy, Fz, Mx, My, Mz]`` (``ndarray.tolist()``).
    stamp : builtin_interfaces.msg.Time
        Header stamp.

    """
    msg.header.stamp = stamp
    f = msg.wrench.force
    t = msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = wrench
    return msg


#: Label of the second dimension of ``interface_loads_array`` (:func:`load_array_message`).
WRENCH_LABEL = 'wrench:fx,fy,fz,tx,ty,tz'


def load_array_message(children, stamp):
    """
    Return the ``interface_loads_array`` message of ``children`` (loads zero).

    Parameters
    ----------
    children : sequence of str
        The interface children, in ``ResponseModel.interface_names`` order.
    stamp : builtin_interfaces.msg.Time
        The stamp (``data[0]``, ``data[1]``).

    Returns
    -------
    std_msgs.msg.Float64MultiArray
        The layout of the module docstring; refill with :func:`fill_load_array_message`.

    """
    count = len(children)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label='child:' + ','.join(children), size=count, stride=6 * count),
        MultiArrayDimension(label=WRENCH_LABEL, size=6, stride=6)]
    msg.layout.data_offset = 2
    return fill_load_array_message(msg, np.zeros((count, 6)), stamp)


def fill_load_array_message(msg, loads, stamp):
    """
    Set the stamp and the loads of an ``interface_loads_array`` message in place; return it.

    ``loads`` is an array (C, 6) in the children's order of the layout
    (``ResponseSimulator.interface_load_array()``).
    """
    values = [float(stamp.sec), float(stamp.nanosec)]
    values += np.asarray(loads, dtype=np.float64).ravel().tolist()
    msg.data = values
    return msg


def load_array_from_message(msg):
    """
    Return (children, loads (C, 6), stamp ns) of an ``interface_loads_array`` message.

    Raises
    ------
    ValueError
        A layout that is not the one of :func:`load_array_message`.

    """
    dims = msg.layout.dim
    if (len(dims) != 2 or not dims[0].label.startswith('child:') or dims[1].label != WRENCH_LABEL
            or msg.layout.data_offset != 2):
        raise ValueError('not an interface_loads_array layout')
    label = dims[0].label[len('child:'):]
    children = label.split(',') if label else []
    if len(children) != dims[0].size or len(msg.data) != 2 + 6 * len(children):
        raise ValueError('interface_loads_array: sizes do not match the layout')
    data = np.asarray(msg.data, dtype=np.float64)
    stamp = int(data[0]) * 1000000000 + int(data[1])
    return children, data[2:].reshape(-1, 6), stamp


def internal_loads_message(names, stamp):
    """
    Return the ``internal_loads`` message of the internal loads ``names`` (values zero).

    ``layout.data_offset = 2``: ``data[0]``, ``data[1]`` the stamp's ``sec`` and ``nanosec``;
    one dimension labelled ``internal_load:<name>,<name>,...`` (``'<appendage>.<load>'`` in
    ``ResponseModel.internal_load_names`` order), ``data[2 + i]`` load *i* (N, N m or Pa by
    its quantity).
    """
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='internal_load:' + ','.join(names),
                                          size=len(names), stride=len(names))]
    msg.layout.data_offset = 2
    msg.data = [float(stamp.sec), float(stamp.nanosec)] + [0.0] * len(names)
    return msg


def internal_loads_from_message(msg):
    """
    Return (names, values (I,), stamp ns) of an ``internal_loads`` message.

    Raises
    ------
    ValueError
        A layout that is not the one of :func:`internal_loads_message`.

    """
    dims = msg.layout.dim
    if len(dims) != 1 or not dims[0].label.startswith('internal_load:') or \
            msg.layout.data_offset != 2:
        raise ValueError('not an internal_loads layout')
    label = dims[0].label[len('internal_load:'):]
    names = label.split(',') if label else []
    if len(names) != dims[0].size or len(msg.data) != 2 + len(names):
        raise ValueError('internal_loads: sizes do not match the layout')
    data = np.asarray(msg.data, dtype=np.float64)
    return names, data[2:], int(data[0]) * 1000000000 + int(data[1])


#: Columns of the ``peak`` dimension of ``interface_load_peaks``: 8 values, their 8 times.
PEAK_COLUMNS = ('fx', 'fy', 'fz', 'tx', 'ty', 'tz', 'force', 'torque',
                't_fx', 't_fy', 't_fz', 't_tx', 't_ty', 't_tz', 't_force', 't_torque')
PEAK_LABEL = 'peak:' + ','.join(PEAK_COLUMNS)


def load_peaks_message(children, values, times_ns, start_ns, through_ns):
    """
    Return the ``interface_load_peaks`` message (module docstring).

    Parameters
    ----------
    children : sequence of str
        The children, one row each.
    values : array_like (C, 8)
        Their peaks (``LoadPeaks.values``).
    times_ns : array_like (C, 8)
        When each was first reached (integer ns, ``LoadPeaks.times_ns``).
    start_ns, through_ns : int or None
        The start and the time of the latest state taken (None: 0).

    Returns
    -------
    std_msgs.msg.Float64MultiArray

    """
    count = len(children)
    start = int(start_ns or 0)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label='child:' + ','.join(children), size=count,
                            stride=len(PEAK_COLUMNS) * count),
        MultiArrayDimension(label=PEAK_LABEL, size=len(PEAK_COLUMNS),
                            stride=len(PEAK_COLUMNS))]
    msg.layout.data_offset = 4
    table = np.zeros((count, len(PEAK_COLUMNS)))
    if count:
        table[:, :8] = np.asarray(values, dtype=np.float64)
        table[:, 8:] = (np.asarray(times_ns, dtype=np.int64) - start) * 1e-9
    head = [*divmod(start, 1000000000), *divmod(int(through_ns or 0), 1000000000)]
    msg.data = [float(v) for v in head] + table.ravel().tolist()
    return msg


def load_peaks_from_message(msg):
    """
    Return (children, values (C, 8), times ns (C, 8), start ns, through ns) of the peaks.

    ``times`` are absolute (the start plus each column's seconds, rounded to the
    nanosecond).

    Raises
    ------
    ValueError
        A layout that is not the one of :func:`load_peaks_message`.

    """
    dims = msg.layout.dim
    width = len(PEAK_COLUMNS)
    if (len(dims) != 2 or not dims[0].label.startswith('child:') or dims[1].label != PEAK_LABEL
            or msg.layout.data_offset != 4):
        raise ValueError('not an interface_load_peaks layout')
    label = dims[0].label[len('child:'):]
    children = label.split(',') if label else []
    if len(children) != dims[0].size or len(msg.data) != 4 + width * len(children):
        raise ValueError('interface_load_peaks: sizes do not match the layout')
    data = np.asarray(msg.data, dtype=np.float64)
    start = int(data[0]) * 1000000000 + int(data[1])
    through = int(data[2]) * 1000000000 + int(data[3])
    table = data[4:].reshape(-1, width)
    times = start + np.rint(table[:, 8:] * 1e9).astype(np.int64)
    return children, table[:, :8], times, start, through


def pose_message(position, quaternion):
    """Return a Pose of a position (3,) and a quaternion ``[x, y, z, w]``."""
    pose = Pose()
    p = pose.position
    q = pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    q.x, q.y, q.z, q.w = (float(v) for v in quaternion)
    return pose


def pose_array_message(positions, quaternions, frame_id, stamp):
    """
    Return a PoseArray of poses given as arrays.

    Parameters
    ----------
    positions : array_like (P, 3)
        Positions (m).
    quaternions : array_like (P, 4)
        Orientations ``[x, y, z, w]``.
    frame_id : str
        Frame the poses are given in.
    stamp : builtin_interfaces.msg.Time
        Header stamp.

    Returns
    -------
    geometry_msgs.msg.PoseArray

    """
    msg = PoseArray()
    msg.header.frame_id = frame_id
    return fill_pose_array_message(msg, positions, quaternions, stamp)


def fill_pose_array_message(msg, positions, quaternions, stamp):
    """Set the stamp and the poses of a PoseArray in place (resized if needed); return it."""
    positions = np.asarray(positions, dtype=float).tolist()
    quaternions = np.asarray(quaternions, dtype=float).tolist()
    msg.header.stamp = stamp
    if len(msg.poses) != len(positions):
        msg.poses = [Pose() for _ in positions]
    for pose, p, q in zip(msg.poses, positions, quaternions):
        a = pose.position
        b = pose.orientation
        a.x, a.y, a.z = p
        b.x, b.y, b.z, b.w = q
    return msg


def stamp_seconds(stamp):
    """Return a builtin_interfaces/Time as float seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def seconds_stamp(seconds):
    """Return float seconds as a builtin_interfaces/Time."""
    sec = math.floor(seconds)
    nanosec = int(round((seconds - sec) * 1e9))
    if nanosec >= 1000000000:
        sec, nanosec = sec + 1, nanosec - 1000000000
    return Time(sec=int(sec), nanosec=nanosec)


def nanoseconds_stamp(nanoseconds):
    """Return integer nanoseconds as a builtin_interfaces/Time (exact)."""
    sec, nanosec = divmod(int(nanoseconds), 1000000000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_nanoseconds(stamp):
    """Return a builtin_interfaces/Time as integer nanoseconds (exact)."""
    return stamp.sec * 1000000000 + stamp.nanosec


def diagnostic_status(name, level, message, hardware_id, values):
    """
    Return a DiagnosticStatus.

    Parameters
    ----------
    name : str
        Status name (the node's fully qualified name and a topic word).
    level : int
        :data:`OK`, :data:`WARN` or :data:`ERROR`.
    message : str
        One-line summary.
    hardware_id : str
        The station model's name.
    values : dict
        Key -> value, converted with ``str``.

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticStatus

    """
    status = DiagnosticStatus()
    status.name = name
    status.level = bytes([level]) if isinstance(level, int) else level
    status.message = message
    status.hardware_id = hardware_id
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return status
