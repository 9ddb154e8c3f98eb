"""
The configuration requests of ``response_node``: docking, undocking and joint states.

:class:`ConfigurationRequests` takes the node, as
:class:`~discus_ros.nodes.response_outputs.ResponseOutputs` does: it subscribes to ``dock``
(geometry_msgs/TwistStamped: ``frame_id`` the vehicle, the twist its capture velocity, the
stamp when), ``undock`` (std_msgs/String: the vehicle) and ``joint_states``
(sensor_msgs/JointState: articulation angles and rates), turns each request into a pending
change of the node's :class:`~discus_ros.core.realtime.LiveConfiguration`, has its models built
off the executor (a worker process, waited for on a loader's thread), advertises the new
interface topics once they are ready and lets
:class:`~discus_ros.core.realtime.RealtimeResponse` swap the model in at a grid time; after a
swap it logs the change and destroys the topics of interfaces gone. A bad request is one
throttled warning, never an exception in the executor. Docs: docs/ros.md ("Configuration
changes").
"""

import functools

from discus_ros.core.errors import clipped, InputError
from discus_ros.nodes.response_params import CHANGE_QOS
from discus_ros.ros import convert as ros_convert
from discus_ros.ros.failures import error_line
from discus_ros.ros.loader import BackgroundLoader
from discus_ros.ros.parameters import nanoseconds
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String


def prepare_change(live, change, scene=True, simulator=None):
    """
    Build the models of a configuration change and, if asked, the new Scene (worker).

    ``simulator`` (the one in service) prepares to continue on the last model (its closed
    loops, :meth:`ResponseSimulator.prepare_model`), off the integration thread.
    """
    from discus_ros.scene import Scene
    live.prepare(change)
    if simulator is not None:
        simulator.prepare_model(change.models[-1])
    return change, Scene(change.models[-1].system) if scene else None


class ConfigurationRequests:
    """
    The ``dock``, ``undock`` and ``joint_states`` requests of a response node.

    Created at configure (``configure``): the subscriptions, the loader waiting for the
    re-syntheses and the guard condition of the swaps are entities the node owns.

    Attributes
    ----------
    loader : BackgroundLoader
        Waits for the re-syntheses (on a thread of its own).
    failures : int
        Changes whose models could not be built.
    error : str
        The last such failure, one line ('' if none).

    """

    def __init__(self, node):
        self._node = node
        self._swapped = []
        self.loader = None
        self.failures, self.error = 0, ''

    def configure(self):
        """Create the loader, the swap guard and the three subscriptions (owned by the node)."""
        node = self._node
        self.loader = node.own(BackgroundLoader(node, self._on_prepared, None),
                               BackgroundLoader.close)
        self._swap_guard = node.own(node.create_guard_condition(self._after_swap),
                                    node.destroy_guard_condition)
        for msg_type, topic, callback in ((JointState, 'joint_states', self.on_joint_states),
                                          (TwistStamped, 'dock', self.on_dock),
                                          (String, 'undock', self.on_undock)):
            node.own(node.create_subscription(msg_type, topic, callback, CHANGE_QOS),
                     node.destroy_subscription)

    def release(self):
        """Forget the swaps not yet logged (cleanup; the entities go with the node's)."""
        self._swapped = []
        self.loader = None

    def status(self):
        """Return the (problems, values) of /diagnostics: failed changes (under the lock)."""
        problems = ([('WARN', f'last configuration change failed: {self.error}')]
                    if self.error else [])
        return problems, {'failed_changes': self.failures, 'last_change_error': self.error}

    def change_time_ns(self, stamp, now_ns):
        """Return the time a change stamped ``stamp`` applies at or after, else raise."""
        node = self._node
        sec, nanosec = stamp.sec, stamp.nanosec
        at = sec * 1000000000 + nanosec
        why = None
        if sec < 0 or not 0 <= nanosec < 1000000000:
            why = f'stamp sec={sec}, nanosec={nanosec} is not a time'
        elif at - now_ns > nanoseconds(node.params['max_change_lead_s']):
            why = (f'stamped {(at - now_ns) * 1e-9:.3f} s ahead of the clock, more than '
                   'max_change_lead_s')
        if why:
            node.response.live.dropped['refused_change'] += 1      # (under the lock)
            raise InputError(why)
        return max(at, now_ns)

    def on_dock(self, msg):
        """Request a docking: frame_id the vehicle, twist its capture velocity, stamp when."""
        self.request(lambda live, now: live.dock(
            *ros_convert.twist_from_message(msg), self.change_time_ns(msg.header.stamp, now)),
            'dock', msg.header.frame_id)

    def on_undock(self, msg):
        """Request an undocking of the vehicle named by the message."""
        self.request(lambda live, now: live.undock(msg.data, now), 'undock', msg.data)

    def on_joint_states(self, msg):
        """Follow the articulation angles (and rates) of a joint state."""
        node = self._node
        if not node.active:
            return
        try:
            names, positions, velocities = ros_convert.joint_state_from_message(msg)
            with node.lock:
                live = node.response.live
                change, drops = live.joints(names, positions, velocities,
                                            node.get_clock().now().nanoseconds)
            for reason, message in drops:
                node.warnings.warn((reason, message[:100]), message)
            if change is not None:
                self._prepare(live, change)
        except Exception as exc:  # noqa: B902 - the node never dies on input
            node.warnings.warn('error', f'joint state ignored: {error_line(exc)}')

    def request(self, make, action, target):
        """Ask for the change ``make(live, now_ns)`` returns; warn (throttled) if refused."""
        node = self._node
        if not node.active:
            node.warnings.warn(('change', action), f'{action} ignored: the node is '
                               f'{node.lifecycle_state}')
            return
        try:
            with node.lock:
                live = node.response.live
                change = make(live, node.get_clock().now().nanoseconds)
            self._prepare(live, change)
            node.get_logger().info(f'{action} {clipped(target)!r} requested: preparing '
                                   f'{change.configuration.describe()}')
        except InputError as exc:
            node.warnings.warn(('change', action), f'{action} refused: {error_line(exc)}')
        except Exception as exc:  # noqa: B902 - the node never dies on input
            node.warnings.warn('error', f'{action} ignored: {error_line(exc)}')

    def _prepare(self, live, change):
        """Build the change's models on the worker (a newer change supersedes it)."""
        node = self._node
        # The Scene (markers only, some 30 ms of Python for Skylab) only when drawn.
        self.loader.request(change, functools.partial(
            prepare_change, live, change, node.params['marker_rate_hz'] > 0.0,
            node.response.simulator))

    def _on_prepared(self, change, prepared, error):
        """Advertise a prepared change's topics, apply it at a grid time (executor thread)."""
        node = self._node
        if error:
            self.failures += 1
            self.error = error
            node.get_logger().error(f'configuration change failed (the station stays as it '
                                    f'is): {error}')
            with node.lock:
                if node.response.live.pending is change:
                    node.response.live.pending = None
            return
        change, scene = prepared
        change.scene = scene
        with node.lock:
            if node.response.live.pending is not change:
                return          # superseded, or a model reload came in between
            # New interface topics are advertised now, before the swap (discovery takes time).
            node.outputs.prepare(change.models[-1])
            node.response.change_ready(change, node.get_clock().now().nanoseconds)

    def on_swap(self, change):
        """Right after a swap (under the lock): the outputs and the scene of the new model."""
        node = self._node
        node.outputs.install(change.models[-1])
        node.scene = change.scene
        run = node.response
        self._swapped.append((change, run.last_swap_ns, list(run.stopped_frames)))
        self._swap_guard.trigger()

    def _after_swap(self):
        """Executor side of a swap: log it, destroy the topics of interfaces gone."""
        node = self._node
        with node.lock:
            swapped, self._swapped = self._swapped, []
            pending = node.response.live.pending
            node.outputs.release(() if pending is None else
                                 pending.models[-1].interface_names if pending.ready else ())
        for change, time_ns, stopped in swapped:
            node.get_logger().info(
                f'configuration changed at {time_ns * 1e-9:.6f} s: {change.describe()} '
                f'(re-synthesis {change.resynthesis_s * 1e3:.1f} ms)'
                + (f'; wrenches stopped at {", ".join(stopped)}' if stopped else ''))
