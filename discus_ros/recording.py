"""
Rosbag2 recordings of offline runs: the response node's topics in simulated time.

:class:`BagWriter` is a ``sink(model, result)`` of
:func:`discus_ros.core.scenario.run_scenario` (``discus simulate --bag DIR``): it writes a
rosbag2 directory (``metadata.yaml`` and one MCAP file, serialisation CDR, ROS 2 Jazzy
message definitions embedded) that Foxglove, PlotJuggler and ``ros2 bag`` open. The
messages are the ones ``response_node`` publishes, with the layouts of
:mod:`discus_ros.ros.convert` (docs/ros.md), under the names the node has in the root
namespace:

* ``/interface_loads/<child>``: geometry_msgs/msg/WrenchStamped, ``frame_id`` ``<child>``,
  ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m) of the parent on the child; a topic is registered
  when its child first appears (a vehicle's when it docks);
* ``/module_poses``: geometry_msgs/msg/PoseArray, ``frame_id`` ``model.pose_frame_id``, the
  poses in ``model.pose_names`` order (so the array grows when a vehicle docks);
* ``/modal_state``: std_msgs/msg/Float64MultiArray, one dimension ``state`` of size
  2 n0 + 2 k, ``[q (n0), q_dot (n0), eta (k), eta_dot (k)]`` (``ros_convert.state_message``);
  one message per sample (its size changes with the configuration's modes);
* ``/internal_loads``: std_msgs/msg/Float64MultiArray, a model with internal loads only: the
  layout of ``ros_convert.internal_loads_message`` (``data_offset`` 2, the stamp's ``sec`` and
  ``nanosec``, then every ``'<appendage>.<load>'`` of the label), one message per sample;
* ``/wrench``: geometry_msgs/msg/WrenchStamped, ``frame_id`` the frame the wrench acts at,
  the wrenches applied (:func:`applied_wrenches`): one message per frame each time its value
  changes -- at its start, at each sample of a held history and at every step of a linear
  one, and a zero wrench when it stops (``until``, the end of a history, an undocking, or a
  later wrench at the frame).

Every message is stamped with the simulated time of its sample (``header.stamp``) and logged
at the same time (log time = stamp, ns from 0), in time order. The offered QoS recorded for
each topic is the node's: reliable, volatile, keep last 10.

This module needs rosbags (``pip install rosbags``, the ``bag`` extra), imported on first
use, and no ROS: neither the core nor the nodes import it.
"""

import math
import os
import shutil

from discus_ros.core.errors import InputError
import numpy as np

#: Topic names in the bag (the node's relative names resolved in the root namespace).
WRENCH_TOPIC = '/wrench'
LOADS_TOPIC = '/interface_loads/'
POSES_TOPIC = '/module_poses'
STATE_TOPIC = '/modal_state'
INTERNAL_TOPIC = '/internal_loads'

WRENCH_TYPE = 'geometry_msgs/msg/WrenchStamped'
POSES_TYPE = 'geometry_msgs/msg/PoseArray'
STATE_TYPE = 'std_msgs/msg/Float64MultiArray'

#: Files a rosbag2 directory holds (``--overwrite`` replaces only such a directory).
_BAG_SUFFIXES = ('.mcap', '.db3', '.zstd', '.yaml', '.db3-shm', '.db3-wal')


def _rosbags():
    """Return the rosbags modules used here (one InputError line when it is missing)."""
    try:
        from rosbags import interfaces
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores
    except ImportError:
        raise InputError('recording a bag needs the rosbags package: pip install rosbags '
                         "(or the package's extra: pip install .[bag])") from None
    return interfaces, StoragePlugin, Writer, get_typestore(Stores.ROS2_JAZZY)


def seconds_nanoseconds(seconds):
    """Return simulated time (s) as integer nanoseconds (rounded to the nearest ns)."""
    return int(round(float(seconds) * 1e9))


def prepare_directory(path, overwrite=False):
    """
    Make ``path`` free for a new bag.

    A missing or empty directory is fine (an empty one is removed: the writer creates it).
    An existing non-empty one is refused unless ``overwrite``, and even then only a
    rosbag2 directory (``metadata.yaml`` and storage files, nothing else) is removed.

    Raises
    ------
    InputError
        One line naming the directory.

    """
    path = os.fspath(path)
    if not os.path.lexists(path):
        return
    if not os.path.isdir(path) or os.path.islink(path):
        raise InputError(f'--bag {path}: exists and is not a directory')
    entries = os.listdir(path)
    if not entries:
        os.rmdir(path)
        return
    if not overwrite:
        raise InputError(f'--bag {path}: directory exists and is not empty (--overwrite '
                         'replaces a bag)')
    if 'metadata.yaml' not in entries or not all(
            e.endswith(_BAG_SUFFIXES) and os.path.isfile(os.path.join(path, e))
            for e in entries):
        raise InputError(f'--bag {path}: not a rosbag2 directory (other files in it), not '
                         'replaced')
    shutil.rmtree(path)


def applied_wrenches(scenario, duration, station=None, dt=None):
    """
    Return the wrench messages of a scenario: (time (s), frame, value (6,)), in time order.

    One entry per frame each time the wrench acting there changes, over ``[0, duration]``:
    a constant wrench at its start; a history at each of its samples (a zero before its
    first sample when that is after the event time); a zero wrench when it stops (its
    ``until``, the end of its history, a later wrench event at the frame replacing it, or
    the undocking of the vehicle it acts on). Equal consecutive values at a frame give one
    entry. A linear history acts between its samples as interpolated: with ``dt`` (the
    run's step) it is written as a GNC publisher at that rate would publish it, one
    message per step at the grid times ``k dt`` (and at its samples), each with the value
    at the middle of its interval (what the offline run applies over a step: the impulse
    of each interval exact); without ``dt`` at its samples only, which replayed message
    by message (each held to the next) is the ``held`` approximation.

    Parameters
    ----------
    scenario : discus_ros.core.scenario.Scenario
        The checked timeline (``discus simulate`` adds its ``--wrench`` ones at t = 0).
    duration : float
        Run length (s).
    station : Station, optional
        The model as read: its vehicles and their load points, for the undockings.
    dt : float, optional
        The run's step (s): linear histories are written at every step (see above).

    Returns
    -------
    list of (float, str, ndarray)

    """
    owned = {}
    if station is not None:
        for vehicle in station.vehicles:
            owned[vehicle.name] = {vehicle.name} | {
                p.name for p in station.vehicle_load_points if p.parent == vehicle.name}
    events = sorted(scenario.events, key=lambda e: (e.time, e.index))
    undocks = [(e.time, e.target) for e in events if e.action == 'undock']
    out = []
    by_frame = {}
    for e in events:
        if e.action == 'wrench':
            by_frame.setdefault(e.target, []).append(e)
    for frame, seq in by_frame.items():
        for k, e in enumerate(seq):
            if e.time > duration:
                break
            end = _natural_end(e)
            replaced = seq[k + 1].time if k + 1 < len(seq) else math.inf
            stopped = min((t for t, v in undocks if t >= e.time and frame in owned.get(v, ())),
                          default=math.inf)
            end = min(end, replaced, stopped)
            out += _wrench_entries(e, end, duration, dt)
            if end <= duration and end != replaced:
                out.append((end, frame, np.zeros(6)))
    out.sort(key=lambda entry: entry[0])
    kept, last = [], {}
    for time, frame, value in out:
        if frame in last and np.array_equal(last[frame], value):
            continue
        last[frame] = value
        kept.append((time, frame, value))
    return kept


def _natural_end(event):
    """Return the time a wrench event stops by itself (``until`` or its history's end)."""
    end = math.inf if event.until is None else event.until
    if event.history is not None:
        end = min(end, event.time + float(event.history[0][-1]))
    return end


def _wrench_entries(event, end, duration, dt=None):
    """Return the (time, frame, value) of a wrench event acting from its time to ``end``."""
    if event.history is None:
        return [(event.time, event.target, np.asarray(event.value, dtype=float))]
    times, values = event.history
    out = []
    if times[0] > 0.0:
        out.append((event.time, event.target, np.zeros(6)))
    if dt and getattr(event, 'interpolation', 'linear') == 'linear':
        return out + _stepped_history(event, min(end, duration), dt)
    for s, value in zip(times, values):
        t = event.time + float(s)
        if t >= end or t > duration:
            break
        out.append((t, event.target, np.asarray(value, dtype=float)))
    return out


def _stepped_history(event, end, dt):
    """Return a linear history as messages at the grid times and its samples, mid-values."""
    from discus_ros.core.scenario import history_value
    times = event.history[0]
    first, last = event.time + float(times[0]), min(end, event.time + float(times[-1]))
    grid = np.arange(math.ceil(first / dt - 1e-9), math.floor(last / dt + 1e-9) + 1) * dt
    points = np.unique(np.concatenate([grid, event.time + times, [first, last]]))
    points = points[(points >= first - 1e-12) & (points <= last + 1e-12)]
    return [(float(t0), event.target, history_value(event, 0.5 * (t0 + t1)))
            for t0, t1 in zip(points[:-1], points[1:]) if t1 - t0 > 1e-12]


class BagWriter:
    """
    A rosbag2 MCAP recording of a run, written sample by sample (see the module docstring).

    Call it as the ``sink(model, result)`` of ``run_scenario`` (``result`` a
    :class:`~discus_ros.core.response.RunResult` with poses), then :meth:`finish` with the
    simulator at the end, then :meth:`close` (a bag not finished is removed: a failed run
    leaves none).

    Parameters
    ----------
    path : str or os.PathLike
        The bag directory; it must not exist (:func:`prepare_directory`).
    wrenches : sequence of (float, str, array_like), optional
        The applied wrenches (:func:`applied_wrenches`), written on ``/wrench`` in time
        order among the samples.

    """

    def __init__(self, path, wrenches=()):
        self._interfaces, storage, writer_class, self._store = _rosbags()
        self.path = os.fspath(path)
        self._writer = writer_class(self.path, version=9, storage_plugin=storage.MCAP)
        self._writer.open()
        self._connections = {}
        self._pending = sorted(((seconds_nanoseconds(t), f, np.asarray(v, dtype=float))
                                for t, f, v in wrenches), key=lambda w: w[0])
        self._next = 0
        self.last_time = None
        self.finished = False
        self.samples = 0
        types = self._store.types
        self._time = types['builtin_interfaces/msg/Time']
        self._header = types['std_msgs/msg/Header']
        self._wrench_stamped = types[WRENCH_TYPE]
        self._wrench = types['geometry_msgs/msg/Wrench']
        self._vector = types['geometry_msgs/msg/Vector3']
        self._pose_array = types[POSES_TYPE]
        self._pose = types['geometry_msgs/msg/Pose']
        self._point = types['geometry_msgs/msg/Point']
        self._quaternion = types['geometry_msgs/msg/Quaternion']
        self._multiarray = types[STATE_TYPE]
        self._layout = types['std_msgs/msg/MultiArrayLayout']
        self._dimension = types['std_msgs/msg/MultiArrayDimension']

    # ------------------------------------------------------------------ low level

    def _connection(self, topic, msgtype):
        conn = self._connections.get(topic)
        if conn is None:
            i = self._interfaces
            qos = i.Qos(i.QosHistory.KEEP_LAST, 10, i.QosReliability.RELIABLE,
                        i.QosDurability.VOLATILE, i.QosTime(0, 0), i.QosTime(0, 0),
                        i.QosLiveliness.AUTOMATIC, i.QosTime(0, 0), False)
            conn = self._writer.add_connection(topic, msgtype, typestore=self._store,
                                               offered_qos_profiles=[qos])
            self._connections[topic] = conn
        return conn

    def _write(self, topic, msg, stamp_ns):
        data = self._store.serialize_cdr(msg, msg.__msgtype__)
        self._writer.write(self._connection(topic, msg.__msgtype__), stamp_ns, data)

    def _stamped_header(self, stamp_ns, frame_id):
        sec, nanosec = divmod(stamp_ns, 1000000000)
        return self._header(stamp=self._time(sec=sec, nanosec=nanosec), frame_id=frame_id)

    def _wrench_message(self, stamp_ns, frame_id, w):
        v = self._vector
        return self._wrench_stamped(
            header=self._stamped_header(stamp_ns, frame_id),
            wrench=self._wrench(force=v(x=w[0], y=w[1], z=w[2]),
                                torque=v(x=w[3], y=w[4], z=w[5])))

    def _flush_wrenches(self, until_ns):
        while self._next < len(self._pending) and self._pending[self._next][0] <= until_ns:
            stamp, frame, value = self._pending[self._next]
            self._write(WRENCH_TOPIC, self._wrench_message(stamp, frame, value.tolist()),
                        stamp)
            self._next += 1

    # ------------------------------------------------------------------ samples

    def write_internal(self, time_s, names, values):
        """Write an ``internal_loads`` message (``ros_convert.internal_loads_message``)."""
        stamp = seconds_nanoseconds(time_s)
        sec, nanosec = divmod(stamp, 1000000000)
        data = np.concatenate([[float(sec), float(nanosec)],
                               np.asarray(values, dtype=np.float64).ravel()])
        layout = self._layout(dim=[self._dimension(label='internal_load:' + ','.join(names),
                                                   size=len(names), stride=len(names))],
                              data_offset=2)
        self._flush_wrenches(stamp)
        self._write(INTERNAL_TOPIC, self._multiarray(layout=layout, data=data), stamp)

    def write_sample(self, time_s, model, loads, positions, quaternions):
        """
        Write the outputs at one sample: interface loads and module poses.

        Parameters
        ----------
        time_s : float
            Simulated time (s): the stamp and the log time.
        model : ResponseModel
            The model in use (``interface_names``, ``pose_names``, ``pose_frame_id``).
        loads : array_like (C, 6)
            Interface loads (N, N m), ``model.interface_names`` order.
        positions, quaternions : array_like (P, 3), (P, 4)
            Poses in ``model.pose_frame_id``, ``model.pose_names`` order (quaternions
            ``[x, y, z, w]``).

        """
        stamp = seconds_nanoseconds(time_s)
        self._flush_wrenches(stamp)
        for child, w in zip(model.interface_names, np.asarray(loads, dtype=float).tolist()):
            self._write(LOADS_TOPIC + child, self._wrench_message(stamp, child, w), stamp)
        point, quat, pose = self._point, self._quaternion, self._pose
        poses = [pose(position=point(x=p[0], y=p[1], z=p[2]),
                      orientation=quat(x=q[0], y=q[1], z=q[2], w=q[3]))
                 for p, q in zip(np.asarray(positions, dtype=float).tolist(),
                                 np.asarray(quaternions, dtype=float).tolist())]
        self._write(POSES_TOPIC, self._pose_array(
            header=self._stamped_header(stamp, model.pose_frame_id), poses=poses), stamp)
        self.last_time = float(time_s)
        self.samples += 1

    def write_state(self, time_s, state):
        """Write a ``modal_state`` message (layout of ``ros_convert.state_message``)."""
        data = np.ascontiguousarray(state, dtype=np.float64).ravel()
        layout = self._layout(dim=[self._dimension(label='state', size=data.size,
                                                   stride=data.size)], data_offset=0)
        stamp = seconds_nanoseconds(time_s)
        self._flush_wrenches(stamp)
        self._write(STATE_TOPIC, self._multiarray(layout=layout, data=data), stamp)

    def __call__(self, model, result):
        """Write the samples of a :class:`~discus_ros.core.response.RunResult` (the sink)."""
        for j, t in enumerate(result.times):
            self.write_sample(t, model, result.interface_loads[j], result.positions[j],
                              result.quaternions[j])
            if result.modal_states is not None:
                self.write_state(t, result.modal_states[j])
            if result.internal_load_names:
                self.write_internal(t, result.internal_load_names, result.internal_loads[j])

    def finish(self, sim):
        """
        End the recording at the simulator's time.

        The final state is written as a sample when the output grid did not end there (as
        ``discus simulate --csv`` adds a last row), the remaining wrench messages up to it,
        and the final ``modal_state``. A simulator whose state overflowed
        (``sim.health()``) finishes nothing: :meth:`close` then removes the bag.
        """
        if sim.health():
            return
        eps = 1e-9 * max(1.0, abs(sim.time))
        if self.last_time is None or self.last_time < sim.time - eps:
            positions, quaternions = sim.pose_arrays()
            self.write_sample(sim.time, sim.model, sim.interface_load_array(), positions,
                              quaternions)
            self.write_state(sim.time, sim.modal_state)
            if sim.model.n_internal_rows:
                self.write_internal(sim.time, sim.model.internal_load_names,
                                    sim.internal_load_array())
        self._flush_wrenches(seconds_nanoseconds(sim.time))
        self.finished = True

    def close(self):
        """Close the bag (metadata.yaml written); remove it when :meth:`finish` did not run."""
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        writer.close()
        if not self.finished:
            shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self):
        """Return the writer."""
        return self

    def __exit__(self, *exc):
        """Close the bag."""
        self.close()


#: Bytes a message read from a bag takes in memory (a WrenchStamped: measured about 250).
BAG_BYTES_PER_MESSAGE = 400
#: Size limit of a bag's metadata.yaml (the storage files are not read whole: no limit).
BAG_METADATA_LIMIT = 64 * 2 ** 20


def check_bag_files(path):
    """
    Refuse, without opening anything, a bag that is missing or holds a special file.

    A rosbag2 directory must have a regular ``metadata.yaml`` (within
    :data:`BAG_METADATA_LIMIT`) and nothing in it may be a FIFO, a device or a socket (a
    FIFO as ``metadata.yaml`` or as a storage file would block the reader for ever); a bag
    given as a file must be a regular file.

    Raises
    ------
    InputError
        One line naming the bag and the file.

    """
    from discus_ros.core.errors import ModelError
    from discus_ros.core.inputs import check_file
    name = os.fspath(path)
    if not os.path.exists(name):
        raise InputError(f'{name}: no such bag')
    try:
        if not os.path.isdir(name):
            check_file(name, limit=2 ** 62)
            return
        check_file(os.path.join(name, 'metadata.yaml'), limit=BAG_METADATA_LIMIT)
        for entry in sorted(os.listdir(name)):
            full = os.path.join(name, entry)
            if not os.path.isdir(full):
                check_file(full, limit=2 ** 62)
    except ModelError as exc:
        raise InputError(f'{name}: cannot read the bag: {exc}') from None


def _check_message_memory(name, connections):
    """Refuse a bag whose messages to read (its index's counts) do not fit in memory."""
    from discus_ros.core.inputs import check_bytes
    count = sum(int(getattr(c, 'msgcount', 0) or 0) for c in connections)
    check_bytes(BAG_BYTES_PER_MESSAGE * count, f'{os.fspath(name)}: {count} messages to read',
                InputError, 'a shorter bag, or fewer topics')


def read_bag(path, topics=None):
    """
    Return a bag's messages with rosbags: topic -> list of (log time ns, message).

    Parameters
    ----------
    path : str or os.PathLike
        A rosbag2 directory (or a rosbag1 file).
    topics : collection of str, optional
        Only these topics (default: all).

    Returns
    -------
    dict
        Messages deserialised with the definitions stored in the bag, in log-time order.

    Raises
    ------
    InputError
        One line naming the bag: missing, unreadable or not a bag.

    """
    from pathlib import Path
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise InputError('reading a bag needs the rosbags package: pip install rosbags') \
            from None
    check_bag_files(path)
    out = {}
    try:
        with AnyReader([Path(os.fspath(path))]) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            _check_message_memory(path, conns)
            for conn, stamp, data in reader.messages(connections=conns):
                out.setdefault(conn.topic, []).append(
                    (stamp, reader.deserialize(data, conn.msgtype)))
    except InputError:
        raise
    except Exception as exc:    # rosbags raises its own kinds, OSError and YAML errors
        raise InputError(f'{os.fspath(path)}: cannot read the bag: '
                         + ' '.join(str(exc).split())) from None
    return out


def read_wrenches(path, topic='wrench'):
    """
    Return the WrenchStamped messages of one topic of a bag, for a replay.

    Parameters
    ----------
    path : str or os.PathLike
        A rosbag2 directory (``discus simulate --bag`` or ``ros2 bag record``).
    topic : str
        Topic name; a relative name (``wrench``) also matches it in the root namespace
        (``/wrench``).

    Returns
    -------
    messages : list of (int, str, ndarray)
        ``(log time ns, header.frame_id, [Fx, Fy, Fz, Mx, My, Mz])`` in log-time order.
    start_ns, end_ns : int
        Log times of the bag's first and last messages (every topic).

    Raises
    ------
    InputError
        One line: the bag cannot be read, has no such topic, or it is not WrenchStamped.

    """
    from pathlib import Path
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise InputError('reading a bag needs the rosbags package: pip install rosbags') \
            from None
    name = os.fspath(path)
    check_bag_files(name)
    names = {topic} if topic.startswith('/') else {topic, '/' + topic}
    out = []
    try:
        with AnyReader([Path(name)]) as reader:
            conns = [c for c in reader.connections if c.topic in names]
            if not conns:
                found = sorted({c.topic for c in reader.connections})
                raise InputError(f'{name}: no topic {topic!r} (topics: '
                                 f'{", ".join(found) or "none"})')
            wrong = [c for c in conns if c.msgtype != WRENCH_TYPE]
            if wrong:
                raise InputError(f'{name}: topic {wrong[0].topic} is {wrong[0].msgtype}, '
                                 f'expected {WRENCH_TYPE}')
            _check_message_memory(name, conns)
            for conn, stamp, data in reader.messages(connections=conns):
                msg = reader.deserialize(data, conn.msgtype)
                f, t = msg.wrench.force, msg.wrench.torque
                out.append((int(stamp), msg.header.frame_id,
                            np.array([f.x, f.y, f.z, t.x, t.y, t.z], dtype=float)))
            start_ns, end_ns = int(reader.start_time), int(reader.end_time) - 1
    except InputError:
        raise
    except Exception as exc:    # rosbags raises its own kinds, OSError and YAML errors
        raise InputError(f'{name}: cannot read the bag: ' + ' '.join(str(exc).split())) \
            from None
    return out, start_ns, max(end_ns, start_ns)
