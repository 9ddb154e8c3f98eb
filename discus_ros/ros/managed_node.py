"""
Managed (lifecycle) nodes: the base of ``modal_server`` and ``response_node``.

Both nodes are ROS 2 managed nodes (``rclpy.lifecycle.LifecycleNode``, the
standard state machine, services ``~/change_state``, ``~/get_state``,
``~/get_available_states``, ``~/get_available_transitions``,
``~/get_transition_graph`` and the topic ``~/transition_event``):

``configure``
    loads and checks the model and creates the node's topics and services; a
    bad model fails the transition (the node stays *unconfigured*, nothing of
    it kept) with its one-line reason logged and on ``/diagnostics``.
``activate``
    starts the work (integration, animation) and enables the publishers
    (lifecycle publishers: while the node is not active they publish nothing).
``deactivate``
    stops the work and keeps the state (the model, the response's state).
``cleanup``
    drops the model and destroys what ``configure`` created.
``shutdown``
    from any primary state; the node is *finalized* (the process stays until it
    is stopped, as every ROS 2 managed node).

Every ``change_state`` request is answered, whatever it names: by label or by
transition id (lifecycle managers such as nav2's send ids), valid or not, from
any number of callers. One that is not a transition of the current state
(``activate`` to an unconfigured node, an id that does not exist, a request
while a transition runs) is refused (``success=false``) with a throttled log
line, the state unchanged. (rclpy 7.1.6 checks labels but not ids: an invalid
id raised out of its service callback and ended the process.)

The parameter ``autostart`` (default true) configures and activates the node in
its constructor, for users without a lifecycle manager: a bad model is then one
error line and exit status 2, as for a plain node. With ``autostart:=false`` the
node starts *unconfigured* and waits for a lifecycle manager. Parameters can be
set in every state; a model parameter set while unconfigured is used by the
next ``configure``. ``/diagnostics`` is published in every state (the state and
the last ``configure`` failure are in its values).

QoS. The main publications and the wrench subscription take the standard QoS
overrides (``QoSOverridingOptions.with_default_policies``: read-only parameters
``qos_overrides.<resolved topic>.publisher|subscription.{history,depth,reliability}``,
set at start, e.g. in the parameter file); their defaults are documented in
docs/ros.md. A bad override fails ``configure`` with its one-line reason.
"""

import threading

from discus_ros.core.errors import clipped, DiscusError
from discus_ros.ros.diagnostics import summarise
from discus_ros.ros.failures import error_line
from discus_ros.ros.parameters import flag, Param
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos import QoSProfile
from rclpy.qos_overriding_options import QoSOverridingOptions

#: The states in which a node has its model (configured).
CONFIGURED = ('inactive', 'active')
#: Ids of the primary states (lifecycle_msgs/State: unconfigured, inactive, active, finalized).
PRIMARY_STATES = (1, 2, 3, 4)
#: The ``autostart`` parameter of both nodes.
AUTOSTART = Param('autostart', True, 'Configure and activate at start (false: start '
                  'unconfigured and wait for a lifecycle manager)', flag())


def lifecycle_status(node):
    """Return the /diagnostics (level, message) of a node that is not configured."""
    state = node.lifecycle_state
    if node.configure_error:
        return summarise([('ERROR', f'{state}: configure failed: {node.configure_error}')], '')
    return summarise([], state + (': waiting for configure' if state == 'unconfigured' else ''))


def fresh_qos(qos):
    """
    Return a copy of a QoS profile (or depth) that QoS overrides may change.

    rclpy applies the overrides to the profile object it is given, in place; a
    module-level default must never be that object.
    """
    if isinstance(qos, int):
        return QoSProfile(depth=qos)
    return QoSProfile(history=qos.history, depth=qos.depth, reliability=qos.reliability,
                      durability=qos.durability)


def overridable():
    """Return the QoS overriding options of the main topics (history, depth, reliability)."""
    return QoSOverridingOptions.with_default_policies()


class ManagedNode(LifecycleNode):
    """
    A lifecycle node whose model and topics live from ``configure`` to ``cleanup``.

    Subclasses implement :meth:`_configure` (load the model, create the entities,
    registering each with :meth:`own`; raise on a bad model or setting),
    :meth:`_activate`, :meth:`_deactivate`, :meth:`_release` (drop what
    :meth:`_configure` kept apart from the entities, which are destroyed here) and
    call :meth:`start` at the end of their constructor.

    Parameters
    ----------
    name : str
        Node name.
    table : ParameterTable
        The node's parameters (with ``autostart``); declared here into ``self._params``.

    Attributes
    ----------
    configure_error : str
        One-line reason of the last failed ``configure`` ('' after a success).

    """

    def __init__(self, name, table, **kwargs):
        super().__init__(name, **kwargs)
        self._params = table.declare(self)
        self._owned = []
        self._deferred = threading.local()
        self.configure_error = ''
        self.add_post_set_parameters_callback(self._after_parameters_set)
        # rclpy's change_state handler, behind the check of what the request names.
        self._rclpy_change_state = self._service_change_state.callback
        self._service_change_state.callback = self._on_change_state
        self._transition_lock = threading.Lock()

    # ------------------------------------------------------------------ state

    @property
    def lifecycle_state(self):
        """Return the label of the current lifecycle state (e.g. 'active')."""
        return self._state_machine.current_state[1]

    @property
    def configured(self):
        """Return whether the node has its model (inactive or active)."""
        return self.lifecycle_state in CONFIGURED

    @property
    def active(self):
        """Return whether the node is active."""
        return self.lifecycle_state == 'active'

    def start(self):
        """
        Configure and activate when ``autostart`` (a failure raises a one-line DiscusError).

        Without ``autostart`` the node stays unconfigured for a lifecycle manager.
        """
        if not self._params['autostart']:
            self.get_logger().info('unconfigured, waiting for a lifecycle manager '
                                   '(autostart is false)')
            return
        failure = None
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            failure = self.configure_error or 'configure failed'
        elif self.trigger_activate() != TransitionCallbackReturn.SUCCESS:
            failure = 'activate failed'
        if failure:
            # The constructor raises: nobody else could destroy this node (or see it leave).
            self.destroy_node()
            raise DiscusError(failure)

    # ------------------------------------------------------------------ parameters

    def after_parameters_set(self, action):
        """
        Run ``action()`` once the parameters being set are stored (from a set-parameters callback).

        A set-parameters callback runs before rclpy stores the new values. Work it
        starts that can call back into the parameters (a model load whose failure
        restores them) must start after, or the restore can land before the values
        it restores from and be overwritten by them.
        """
        pending = getattr(self._deferred, 'actions', None)
        if pending is None:
            pending = self._deferred.actions = []
        pending.append(action)

    def _after_parameters_set(self, params):
        actions = getattr(self._deferred, 'actions', None) or []
        self._deferred.actions = []
        for action in actions:
            try:
                action()
            except Exception as exc:  # noqa: B902 - the parameters are set; say what failed
                self.get_logger().error(f'after setting parameters: {error_line(exc)}')

    # ------------------------------------------------------------------ entities

    def own(self, entity, destroy):
        """Register an entity made by configure, destroyed by ``destroy(entity)``; return it."""
        self._owned.append((entity, destroy))
        return entity

    def create_managed_publisher(self, msg_type, topic, qos, overrides=False):
        """
        Return a lifecycle publisher owned until ``cleanup``, enabled now if the node is active.

        ``overrides``: the topic takes the standard QoS override parameters. It is
        destroyed at ``cleanup`` (or after a failed ``configure``) unless
        :meth:`destroy_managed_publisher` destroyed it before.
        """
        pub = self._with_overrides(topic, overrides, lambda options: (
            self.create_lifecycle_publisher(msg_type, topic, fresh_qos(qos),
                                            qos_overriding_options=options)))
        if self.active:
            pub.on_activate(None)
        return self.own(pub, self.destroy_lifecycle_publisher)

    def create_managed_subscription(self, msg_type, topic, callback, qos, overrides=False,
                                    **kwargs):
        """
        Return a subscription owned until ``cleanup``; ``qos`` is used (and overridden) in place.

        ``overrides``: the topic takes the standard QoS override parameters, applied
        to the profile object ``qos`` itself, so a caller keeping it (to compare
        with publishers' QoS) sees the QoS in use.
        """
        sub = self._with_overrides(topic, overrides, lambda options: self.create_subscription(
            msg_type, topic, callback, qos, qos_overriding_options=options, **kwargs))
        return self.own(sub, self.destroy_subscription)

    def _with_overrides(self, topic, overrides, create):
        """Create an entity, its QoS overrides' failure as a one-line DiscusError naming them."""
        if not overrides:
            return create(None)
        try:
            return create(overridable())
        except Exception as exc:  # noqa: B902 - a bad override is a bad setting
            raise DiscusError(f'parameter qos_overrides.{self.resolve_topic_name(topic)}: '
                              f'{error_line(exc)}') from None

    def destroy_managed_publisher(self, pub):
        """Destroy a publisher of :meth:`create_managed_publisher` now."""
        self._owned = [(e, d) for e, d in self._owned if e is not pub]
        self.destroy_lifecycle_publisher(pub)

    def _destroy_owned(self):
        owned, self._owned = self._owned, []
        for entity, destroy in reversed(owned):
            try:
                destroy(entity)
            except Exception as exc:  # noqa: B902 - cleanup goes on
                self.get_logger().warning(f'cleanup: {error_line(exc)}')

    # ------------------------------------------------------------------ subclass hooks

    def _configure(self):
        raise NotImplementedError

    def _activate(self):
        pass

    def _deactivate(self):
        pass

    def _release(self):
        pass

    def _teardown(self):
        """Destroy what configure made: the subclass's part first, then the owned entities."""
        try:
            self._release()
        finally:
            self._destroy_owned()

    # ------------------------------------------------------------------ transitions

    def transition_refusal(self, transition):
        """
        Return why a ``lifecycle_msgs/Transition`` request cannot run now ('' if it can).

        By label when it has one (as rclpy reads it), else by id; either must be
        a transition of the current primary state (its ``available_transitions``).
        """
        state_id, state = self._state_machine.current_state
        if state_id not in PRIMARY_STATES:
            return f'the node is {state} (a transition is running)'
        available = {t[0]: t[1] for t in self._state_machine.available_transitions
                     if t[2] == state_id}
        listed = ', '.join(f'{label} ({tid})' for tid, label in sorted(available.items()))
        if transition.label:
            if transition.label in available.values():
                return ''
            what = f'transition {clipped(transition.label)!r}'
        elif transition.id in available:
            return ''
        else:
            what = f'transition id {transition.id}'
        return f'{what} is not available from {state} (available: {listed or "none"})'

    def _on_change_state(self, request, response):
        """Answer a change_state request: refused unless it names a transition of the state."""
        try:
            with self._transition_lock:
                refusal = self.transition_refusal(request.transition)
                if not refusal:
                    return self._rclpy_change_state(request, response)
        except Exception as exc:  # noqa: B902 - every request gets its answer
            refusal = f'failed: {error_line(exc)}'
        self.get_logger().warning(f'change_state refused: {refusal}',
                                  throttle_duration_sec=1.0)
        response.success = False
        return response

    def on_configure(self, state):
        """Load the model and create the entities; a failure leaves nothing behind."""
        try:
            self._configure()
        except Exception as exc:  # noqa: B902 - a failed transition, with its reason
            self.configure_error = error_line(exc)
            self.get_logger().error(f'configure failed, the node stays unconfigured: '
                                    f'{self.configure_error}')
            try:
                self._teardown()
            except Exception as more:  # noqa: B902 - the reason above is what matters
                self.get_logger().warning(f'cleanup after the failure: {error_line(more)}')
            return TransitionCallbackReturn.FAILURE
        self.configure_error = ''
        return super().on_configure(state)

    def on_activate(self, state):
        """Enable the publishers, then start the work."""
        result = super().on_activate(state)
        if result == TransitionCallbackReturn.SUCCESS:
            self._activate()
        return result

    def on_deactivate(self, state):
        """Stop the work (the state is kept), then disable the publishers."""
        self._deactivate()
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Drop the model and destroy the entities."""
        self._teardown()
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        """Stop and drop everything, whatever the state."""
        if state.label == 'active':
            self._deactivate()
        if state.label in CONFIGURED:
            self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        """After an exception in a transition: drop everything, back to unconfigured."""
        self.get_logger().error(f'transition from {state.label} raised; the node is cleaned '
                                'up and unconfigured')
        try:
            self._deactivate()
        finally:
            self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self):
        """Stop the work and destroy what configure made, then the node."""
        if self.configured:
            try:
                if self.active:
                    self._deactivate()
            finally:
                self._teardown()
        try:
            return super().destroy_node()
        finally:
            # rclpy's state machine holds the node handle: without this the node stays in
            # the ROS graph until the process exits (seen with rclpy 7.1.6).
            self._state_machine.destroy_when_not_in_use()
