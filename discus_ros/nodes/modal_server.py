"""
The ``modal_server`` node: free-free modes of a station model on request.

Node name ``modal_server``. All names are relative (namespaces and remaps
apply), except the standard ``/diagnostics``.

Node parameters
    ``model_file`` (string, default: the packaged Skylab model),
    ``max_modes`` (int, 0 = all), ``max_frequency_hz`` (double, 0 = no limit),
    ``configuration`` (string, ``''`` = the file's: ``dock=VEHICLE;angle:APPENDAGE=RAD``,
    the configuration whose modes are served).
    Changing any of them at run time loads the new model on a worker thread
    (the file's metadata checked in the callback); the old model serves until
    the new one is in service; a failed load keeps it, restores the
    parameters and shows the one-line error on /diagnostics.
    Animation (RViz): ``animate_mode`` (int, 0 = off, elastic modes numbered
    from 1), ``animation_rate_hz`` (double, 10), ``animation_period_s``
    (double, 2: one oscillation cycle shown over this time, whatever the
    mode's frequency), ``animation_scale`` (double, 0 = automatic).
Services (std_srvs/srv/Trigger)
    ``get_modes``: ``message`` is the JSON document of ``discus modes --json``.
    ``reload_model``: re-read ``model_file`` (worker thread); on error the old
    model stays in service and the answer is ``success=false`` with the
    one-line error. ``get_modes`` keeps a request history of 100
    (:data:`GET_MODES_QOS`).
Topics (reliable, transient local, depth 1: late joiners get the last value)
    ``mode_frequencies``, ``mode_shapes`` (std_msgs/Float64MultiArray, layouts
    in :mod:`discus_ros.ros.convert`), republished on every (re)load;
    ``station_markers`` (visualization_msgs/MarkerArray): the undeformed
    station, namespaces ``station/<component>`` and ``station/frames``;
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz).
Topic ``mode_markers`` (MarkerArray, reliable, volatile, depth 1)
    While ``animate_mode`` is N > 0: the shape of mode N, ``phi_N sin(2 pi t /
    animation_period_s)`` magnified by ``animation_scale``, at
    ``animation_rate_hz``, namespaces ``mode/<component>`` and ``mode/frames``,
    stamp zero; the cycle is drawn as round(rate x period) phases, each
    built and serialised once; a DELETEALL marker when the animation stops.
    Every marker is in the frame of the primary module (its name).
Following the station (``follow_configuration``, default true)
    ``dock`` (geometry_msgs/TwistStamped, frame_id the vehicle), ``undock``
    (std_msgs/String, the vehicle) and ``joint_states`` (sensor_msgs/JointState:
    a position more than ``articulation_step`` from the angle served, the shortest
    way round; followed wrapped to (-pi, pi]) set ``configuration``, so the modes
    served and latched are the current configuration's (docs/ros.md, "Configuration changes").

A loaded model is one immutable snapshot (result, JSON, messages) swapped in
by a single reference assignment, so a service call never sees half of it.
"""

from collections import OrderedDict
import functools
import io
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from discus_ros.core.errors import DiscusError
from discus_ros.core.response import angle_difference, MAX_JOINT_POSITION, wrap_angle
from discus_ros.ros import convert as ros_convert, marker_messages
from discus_ros.ros.diagnostics import KeyedWarnings, summarise
from discus_ros.ros.failures import at_start, error_line, failed_response, guarded, refused
from discus_ros.ros.graph_watch import GraphWatch
from discus_ros.ros.loader import (BackgroundLoader, default_model_file, load_station,
                                   model_file_problem)
from discus_ros.ros.main import run_node
from discus_ros.ros.managed_node import AUTOSTART, lifecycle_status, ManagedNode
from discus_ros.ros.marker_publishers import ANIMATION_QOS, ModeAnimation
from discus_ros.ros.parameters import (duration_s, flag, integer, Param, ParameterTable, rate_hz,
                                       real, text)
from discus_ros.ros.qos import LATCHED_QOS
from geometry_msgs.msg import TwistStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

__all__ = ['ANIMATION_QOS', 'LATCHED_QOS', 'main', 'ModalServer', 'ModalSnapshot', 'PARAMETERS']

#: Every parameter of the node: (name, default, description, check).
PARAMETERS = ParameterTable([
    Param('model_file', default_model_file(),
          'Station model file (YAML); default: the packaged Skylab model', text()),
    AUTOSTART,
    Param('max_modes', 0, 'Number of elastic modes computed (0: all)', integer(note='0: all')),
    Param('max_frequency_hz', 0.0, 'Only modes up to this frequency in Hz (0: no limit)',
          real(0.0, note='0: no limit')),
    Param('animate_mode', 0, 'Elastic mode (numbered from 1) animated on mode_markers (0: off)',
          integer(note='0: off; elastic modes from 1')),
    Param('animation_rate_hz', 10.0, 'Rate of the mode_markers animation (Hz)',
          rate_hz(high=100.0)),
    Param('animation_period_s', 2.0, 'One oscillation cycle of the animated mode is shown over '
          'this time (s), whatever its frequency', duration_s()),
    Param('animation_scale', 0.0, 'Magnification of the mass-normalised mode shape (0: '
          'automatic, largest displacement 12 % of the station size)',
          real(0.0, 1e9, note='0: automatic')),
    Param('configuration', '', "Configuration served: '' (the model file's) or "
          "'dock=VEHICLE;angle:APPENDAGE=RAD;...' (items separated by ';')",
          lambda name, value: None if isinstance(value, str) else f'{name} must be a string'),
    Param('follow_configuration', True, 'Follow the dock, undock and joint_states topics '
          '(they set configuration)', flag()),
    Param('articulation_step', 0.0175, 'A joint position further than this (rad) from the '
          'angle served changes the configuration', real(0.0, 3.2, low_open=True)),
])
#: The parameters that define the model (a change loads it).
MODEL_PARAMETERS = ('model_file', 'max_modes', 'max_frequency_hz', 'configuration')
#: Snapshots kept (configurations served recently), and model files kept parsed.
SNAPSHOT_CACHE = 8
ANIMATION_PARAMETERS = ('animate_mode', 'animation_rate_hz', 'animation_period_s',
                        'animation_scale')
#: QoS of get_modes: a request history of 100, so a fleet of callers in flight at once is
#: answered (the default 10 silently dropped the 11th; docs/robustness.md).
GET_MODES_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
#: Seconds reload_model waits for its load before it answers "still loading".
RELOAD_TIMEOUT_S = 60.0


def model_key(values):
    """Return the values of the model parameters (what defines a model) as a tuple."""
    return tuple(values[n] for n in MODEL_PARAMETERS)


class SnapshotCache:
    """
    Snapshots by key and parsed model files, most recent kept (the loader's thread only).

    A configuration change re-solves the modes of the parsed station (the file is read
    again when its size or modification time changed).
    """

    def __init__(self, size=SNAPSHOT_CACHE):
        self.size = size
        self._snapshots = OrderedDict()
        self._stations = OrderedDict()

    def station(self, model_file):
        """Return the station of ``model_file`` (parsed again if the file changed)."""
        import os
        info = os.stat(model_file)
        key = (model_file, info.st_mtime_ns, info.st_size)
        if key not in self._stations:
            self._stations[key] = load_station(model_file)
            while len(self._stations) > 2:
                self._stations.popitem(last=False)
        return self._stations[key]

    def snapshot(self, key, force=False):
        """Return the :class:`ModalSnapshot` of ``key`` (built now if not kept, or forced)."""
        if force:
            self._stations.clear()
            self._snapshots.pop(key, None)
        snap = self._snapshots.get(key)
        if snap is None:
            snap = ModalSnapshot(*key, station=self.station(key[0]))
            self._snapshots[key] = snap
            while len(self._snapshots) > self.size:
                self._snapshots.popitem(last=False)
        self._snapshots.move_to_end(key)
        return snap


def checked_snapshot(key, animate_mode, cache=None, force=False):
    """Return the :class:`ModalSnapshot` of ``key``; a DiscusError if it lacks the mode."""
    snapshot = ModalSnapshot(*key) if cache is None else cache.snapshot(key, force)
    reason = mode_out_of_range(animate_mode, snapshot)
    if reason:
        raise DiscusError(reason)
    return snapshot


def mode_out_of_range(mode, snapshot):
    """Return why ``animate_mode`` = ``mode`` does not fit ``snapshot``, or None."""
    count = snapshot.result.count
    if mode > count:
        return (f'animate_mode {mode}: out of range, {snapshot.model_file} has {count} elastic '
                f'modes (numbered 1 to {count}; 0: off)')
    return None


class ModalSnapshot:
    """
    One loaded model: modal result, JSON document and the latched messages.

    Parameters
    ----------
    model_file : str
        Station model file (YAML).
    max_modes : int
        Number of elastic modes (0: all).
    max_frequency_hz : float
        Frequency cut-off (Hz, 0: none).
    configuration : str
        The configuration (:func:`~discus_ros.ros.convert.configuration_from_text`; ``''``:
        the file's).
    station : Station, optional
        The file's station, already parsed.

    Attributes
    ----------
    initial, configuration : Configuration
        The file's configuration, and the one served.

    """

    def __init__(self, model_file, max_modes, max_frequency_hz, configuration='',
                 station=None):
        from discus_ros.core.response import configured_station, initial_configuration
        from discus_ros.core.modes import solve_modes
        from discus_ros.core.modes.json_text import Shares, write_json
        from discus_ros.scene import marker_data, Scene
        self.model_file = model_file
        station = load_station(model_file) if station is None else station
        self.initial = initial_configuration(station)
        self.configuration = ros_convert.configuration_from_text(configuration, self.initial)
        if self.configuration != self.initial:
            station = configured_station(station, self.configuration)
        self.result = solve_modes(station, count=max_modes or None,
                                  max_frequency_hz=max_frequency_hz or None)
        # Byte for byte what `discus modes --json` prints (with --dock/--angle), written as
        # it writes it (a million-DOF station's energy split in seconds, not half a minute).
        text = io.StringIO()
        write_json(self.result.to_dict(shares=Shares), text)
        self.json = text.getvalue()
        self.frequencies_msg = ros_convert.frequencies_message(self.result.frequencies_hz)
        self.shapes_msg = ros_convert.shapes_message(self.result.shapes)
        # Markers: zero stamp (RViz takes the latest transform), so the latched message stays
        # valid; the DELETEALL first clears a previous model's components.
        self.scene = Scene(self.result.system)
        self.station_markers_msg = marker_messages.marker_array_message(
            marker_data(self.scene), Time(), delete_all=True)


class ModalServer(ManagedNode):
    """Node serving the free-free modes of a station model (a managed node)."""

    def __init__(self, **kwargs):
        super().__init__('modal_server', PARAMETERS, **kwargs)
        self._snapshot = self._animation = self._loader = None
        self._cache = SnapshotCache()
        self._watch = GraphWatch(self)
        self._warnings = KeyedWarnings(self, period_s=1.0)
        self.dropped_joints = 0
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # get_modes may answer while a reload runs (it reads one snapshot reference).
        self._query_group = ReentrantCallbackGroup()
        self.create_timer(1.0, self.on_diagnostics, callback_group=self._query_group,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.start()

    def _configure(self):
        """Load the model; create the topics, the services and the loader (configure)."""
        snapshot = at_start(ModalSnapshot, *model_key(self._params))
        reason = mode_out_of_range(self._params['animate_mode'], snapshot)
        if reason:
            raise DiscusError(f'parameter {reason}')
        self._snapshot = snapshot
        self._freq_pub, self._shape_pub, self._station_pub = (
            self.create_managed_publisher(msg_type, topic, LATCHED_QOS, overrides=True)
            for msg_type, topic in ((Float64MultiArray, 'mode_frequencies'),
                                    (Float64MultiArray, 'mode_shapes'),
                                    (MarkerArray, 'station_markers')))
        self._animation = self.own(ModeAnimation(
            self, lambda: (self._snapshot.scene, self._snapshot.result.shapes)),
            ModeAnimation.close)
        # Loads run on a worker thread; they are put in service in the default group, with
        # the parameter services (a failed load restores the parameters).
        self._loader = self.own(BackgroundLoader(self, self._on_loaded, model_key(self._params)),
                                BackgroundLoader.close)
        # Following the station: dock, undock, joint_states set `configuration`.
        follow_group = MutuallyExclusiveCallbackGroup()
        for msg_type, topic, callback in ((TwistStamped, 'dock', self.on_dock),
                                          (String, 'undock', self.on_undock),
                                          (JointState, 'joint_states', self.on_joint_states)):
            self.own(self.create_subscription(msg_type, topic, callback, 10,
                                              callback_group=follow_group),
                     self.destroy_subscription)
        self.own(self.create_service(Trigger, 'get_modes', self.on_get_modes,
                                     qos_profile=GET_MODES_QOS,
                                     callback_group=self._query_group), self.destroy_service)
        self.own(self.create_service(Trigger, 'reload_model', self.on_reload,
                                     callback_group=MutuallyExclusiveCallbackGroup()),
                 self.destroy_service)
        self.get_logger().info(
            f'{snapshot.result.system.station.name}: {snapshot.result.count} '
            f'elastic modes from {snapshot.model_file}')

    def _activate(self):
        """Publish the model (latched) and start the animation."""
        self._publish_model()
        self._animation.configure(*(self._params[n] for n in ANIMATION_PARAMETERS))

    def _deactivate(self):
        """Stop the animation (the latched messages stay with their subscribers)."""
        if self._animation is not None:
            self._animation.configure(0, *(self._params[n] for n in ANIMATION_PARAMETERS[1:]))

    def _release(self):
        """Drop the model and the parsed files (cleanup)."""
        self._snapshot = self._animation = self._loader = None
        self._cache = SnapshotCache()

    @property
    def snapshot(self):
        """Return the model in service (:class:`ModalSnapshot`)."""
        return self._snapshot

    @property
    def animation(self):
        """Return the ``ModeAnimation`` (ros.marker_publishers) drawing ``mode_markers``."""
        return self._animation

    @property
    def loader(self):
        """Return the :class:`~discus_ros.ros.loader.BackgroundLoader` of the model."""
        return self._loader

    def _on_loaded(self, key, snapshot, error):
        """Put a loaded snapshot in service (executor thread); else restore the parameters."""
        if error:
            self.get_logger().error(f'model not loaded, the one in service stays: {error}')
            restore = [Parameter(n, value=v)
                       for n, v in zip(MODEL_PARAMETERS, self._loader.in_service)]
            if mode_out_of_range(self._params['animate_mode'], self._snapshot):
                restore.append(Parameter('animate_mode', value=0))
            self.set_parameters(restore)
            return
        self._snapshot = snapshot
        self._publish_model()
        self.get_logger().info(f'loaded {snapshot.model_file}: {snapshot.result.count} modes')

    def _publish_model(self):
        snap = self._snapshot
        self._freq_pub.publish(snap.frequencies_msg)
        self._shape_pub.publish(snap.shapes_msg)
        self._station_pub.publish(snap.station_markers_msg)

    def _request(self, params, force=False):
        """Ask the loader for the model of ``params`` (checked against ``animate_mode``)."""
        key, mode = model_key(params), params['animate_mode']
        return self._loader.request(key, functools.partial(checked_snapshot, key, mode,
                                                           self._cache, force), force)

    def _load(self, params):
        """Load the model of ``params`` in the background (once they are stored)."""
        if self._loader is not None and self._request(params):
            self.get_logger().info(f'loading {params["model_file"]} (the model in service '
                                   'stays until then)')

    # ------------------------------------------------------------------ following the station

    def _follow(self, change, what):
        """Set ``configuration`` to ``change(conf)`` of the configuration requested last."""
        if not self._params['follow_configuration'] or not self.active:
            return
        try:
            initial = self._snapshot.initial
            conf = ros_convert.configuration_from_text(self._params['configuration'], initial)
            new = change(conf)
            if new is None or new == conf:
                return
            text = ros_convert.configuration_text(new, initial)
            result = self.set_parameters([Parameter('configuration', value=text)])[0]
            if not result.successful:
                self._warnings.warn(('follow', what), f'{what} not followed: {result.reason}')
        except Exception as exc:  # noqa: B902 - the node never dies on input
            self._warnings.warn(('follow', what), f'{what} not followed: {error_line(exc)}')

    def on_dock(self, msg):
        """Follow a docking (``header.frame_id``: the vehicle)."""
        self._follow(lambda conf: conf.with_vehicle(msg.header.frame_id), 'dock')

    def on_undock(self, msg):
        """Follow an undocking (``data``: the vehicle)."""
        self._follow(lambda conf: conf.with_vehicle(msg.data, docked=False), 'undock')

    def on_joint_states(self, msg):
        """Follow the articulation angles beyond ``articulation_step`` from those served."""
        names, positions, _ = ros_convert.joint_state_from_message(msg)
        step = self._params['articulation_step']

        def change(conf):
            angles = dict(conf.angles)
            if len(positions) != len(names):
                self.dropped_joints += len(names)
                return None
            for name, angle in zip(names, positions):
                # An angle: wrapped to (-pi, pi], compared the shortest way round.
                if name not in angles or not abs(angle) <= MAX_JOINT_POSITION:
                    self.dropped_joints += 1
                elif abs(angle_difference(angle, angles[name])) > step:
                    conf = conf.with_angle(name, wrap_angle(angle))
            return conf
        self._follow(change, 'joint_states')

    @guarded(refused)
    def on_set_parameters(self, params):
        """Validate parameter changes; load the model they describe in the background."""
        new, refusal = PARAMETERS.update(self._params, params)
        if refusal:
            return refusal
        if not self.configured:         # checked against the model by the next configure
            self._params = new
            return SetParametersResult(successful=True)
        key, changed = model_key(new), model_key(new) != model_key(self._params)
        # Only the file's metadata here: it is read on the loader's thread.
        reason = (changed and key != self._loader.in_service
                  and model_file_problem(new['model_file']))
        if not reason and changed and new['model_file'] == self._snapshot.model_file:
            try:        # the syntax and the appendages; a vehicle is checked by the load
                ros_convert.configuration_from_text(new['configuration'], self._snapshot.initial)
            except DiscusError as exc:
                reason = f'configuration: {error_line(exc)}'
        if not changed:
            reason = mode_out_of_range(new['animate_mode'], self._snapshot)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        old, self._params = self._params, new
        if changed:
            self.after_parameters_set(lambda: self._load(new))
        if self.active and any(new[n] != old[n] for n in ANIMATION_PARAMETERS):
            self._animation.configure(*(new[n] for n in ANIMATION_PARAMETERS))
        return SetParametersResult(successful=True)

    @guarded(failed_response)
    def on_get_modes(self, request, response):
        """Answer ``get_modes`` with the JSON of ``discus modes --json`` (while active)."""
        snapshot = self._snapshot
        response.success = self.active and snapshot is not None
        response.message = snapshot.json if response.success else (
            f'modal_server is {self.lifecycle_state}: no modes served until it is activated')
        return response

    @guarded(failed_response)
    def on_reload(self, request, response):
        """Re-read ``model_file`` (worker thread) and answer the outcome; keep the old on error."""
        error = self._loader.wait(self._request(self._params, force=True), RELOAD_TIMEOUT_S)
        response.success = error is None
        if error == 'timeout':
            error = (f'still loading after {RELOAD_TIMEOUT_S:g} s; the outcome will be on '
                     '/diagnostics')
        response.message = error or f'loaded {self._snapshot.model_file}'
        return response

    @guarded(lambda self, exc: None)
    def on_diagnostics(self):
        """Publish the node status on /diagnostics."""
        snap, loader = self._snapshot, self._loader
        problems, values = self._watch.check()
        values['lifecycle_state'] = self.lifecycle_state
        if snap is None or loader is None:
            self._publish_status(ros_convert.diagnostic_status(
                f'{self.get_fully_qualified_name()}: model', *lifecycle_status(self), '',
                values))
            return
        res = snap.result
        more, load_values = loader.status()
        level, message = summarise(problems + more, 'model loaded' if self.active else 'inactive')
        freqs = ', '.join(f'{f:.4g}' for f in res.frequencies_hz[:6])
        status = ros_convert.diagnostic_status(
            f'{self.get_fully_qualified_name()}: model', level, message,
            res.system.station.name,
            {'model_file': snap.model_file, 'configuration': snap.configuration.describe(),
             'dropped_joints': self.dropped_joints, 'dof': res.system.dof,
             'rigid_body_modes': res.rigid_body_modes, 'elastic_modes': res.count,
             'first_frequencies_hz': freqs, **load_values, **values})
        self._publish_status(status)

    def _publish_status(self, status):
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [status]
        self._diag_pub.publish(msg)


def main(args=None):
    """Run the ``modal_server`` node until shutdown."""
    # Several threads: get_modes answers while a reload_model call waits for its load.
    return run_node('modal_server', ModalServer, lambda: MultiThreadedExecutor(num_threads=3),
                    args)


if __name__ == '__main__':
    sys.exit(main())
