r"""
A station configuration followed live: docking, undocking and joint requests, their models.

:class:`LiveConfiguration` turns requests into a pending :class:`Change` (a sequence of
:class:`Stage`), builds its models off the integration path (:meth:`LiveConfiguration.prepare`)
and carries the state over it at a grid time (:meth:`LiveConfiguration.carry`, called by
:class:`~discus_ros.core.realtime.RealtimeResponse`). Docs: docs/ros.md ("Configuration
changes"), the physics :mod:`discus_ros.core.response.configuration`.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from ..errors import clipped, InputError
from ..response import (angle_difference, carry_state, ConfigurationCache,
                        DEFAULT_ARTICULATION_STEP, MAX_ARTICULATION_RATE, MAX_JOINT_POSITION,
                        slew_impulse, substep_count, wrap_angle)


#: Reasons :class:`LiveConfiguration` counts a joint state or a docking request dropped for.
CHANGE_DROP_REASONS = ('unknown_joint', 'non_finite_joint', 'malformed_joints', 'refused_change',
                       'joint_out_of_range')


@dataclass(frozen=True)
class Stage:
    """
    One step of a :class:`Change`: a configuration, its drive rates, an optional slew.

    Attributes
    ----------
    configuration : Configuration
        The configuration of this step's model.
    rates : tuple of (str, float)
        Drive rates (rad/s) in the state's momentum after this step.
    slew : tuple or None
        ``(appendage, delta angle)``: after the carry-over, the displacement of a fast
        slew of that angle (:func:`~discus_ros.core.response.configuration.slew_impulse`).

    """

    configuration: object
    rates: tuple = ()
    slew: Optional[tuple] = None


@dataclass(eq=False)
class Change:
    """
    A configuration change requested, prepared off the integration path, applied at a grid time.

    Attributes
    ----------
    time_ns : int
        Earliest clock time it applies at (its grid time is the first at or after it,
        and after the models are ready).
    docking : tuple or None
        ``('dock', vehicle, velocity (6,))`` or ``('undock', vehicle, None)``.
    joints : dict
        Appendage -> ``(angle, rate)`` commanded (see :meth:`LiveConfiguration.joints`).
    stages : tuple of Stage
        The carry-overs, in order (the last one is the configuration after the change).
    models : tuple
        The ResponseModel of each stage (:meth:`LiveConfiguration.prepare`; empty before).
    resynthesis_s : float
        Seconds the models not cached took to build.

    """

    time_ns: int
    docking: Optional[tuple]
    joints: dict
    stages: tuple
    models: tuple = ()
    resynthesis_s: float = 0.0

    @property
    def configuration(self):
        """Return the configuration after the change."""
        return self.stages[-1].configuration

    @property
    def ready(self):
        """Return whether the models are built (:meth:`LiveConfiguration.prepare`)."""
        return len(self.models) == len(self.stages)

    def describe(self):
        """Return a one-line description: what changes, and the configuration after."""
        what = []
        if self.docking is not None:
            what.append(f'{self.docking[0]} {self.docking[1]}')
        for name, (angle, rate) in self.joints.items():
            what.append(f'{name} to {angle:.6g} rad' + (f' at {rate:.6g} rad/s' if rate else ''))
        return ', '.join(what) + ' -> ' + self.configuration.describe()


class LiveConfiguration:
    r"""
    The configuration of a station in a run on a clock: requests, their models, the carry-over.

    The ROS-free part of following docking, undocking and articulation commands in the
    response node (docs/ros.md, "Configuration changes"). A request (:meth:`dock`,
    :meth:`undock`, :meth:`joints`) makes a :class:`Change`, the latest pending one; a
    request made while a change is pending replaces it by one that includes both (an
    articulation command supersedes the pending articulation; one docking or undocking
    is pending at a time). :meth:`prepare` builds the change's models (the re-synthesis,
    on a worker thread: :class:`~discus_ros.core.response.configuration.ConfigurationCache` keeps
    them, and it is the only thread that uses the cache); :meth:`carry` carries a state
    over it at a grid time (:class:`RealtimeResponse` calls it).

    Joints. An articulated appendage is driven when its joint has a velocity: a rate
    :math:`\dot\theta \ne 0` is in the state's momentum :math:`p = M\dot q + \sum m_j
    \dot\theta_j` (kept by every carry-over), and the model in use is at the middle angle of
    the sub-interval of ``articulation_step`` the position starts, :math:`\theta +
    \mathrm{sign}(\dot\theta)\,s/2`; it is re-synthesised when a position reported leaves that
    sub-interval or the rate changes. A rate back to 0 stops the drive at the position
    (momentum kept). Without a velocity (or 0, the drive stopped), a position more than
    ``articulation_step`` from the model's angle is a step: the limit of a fast slew,
    :math:`\Delta q = -M^{-1} m_j \Delta\theta` in sub-steps of at most the articulation step
    at their middle angles (as a scenario's ``articulate: angle``); a smaller change is left
    until it adds up to more. Positions are not extrapolated. A position is an angle: wrapped
    to (-pi, pi] and followed the shortest way (a position beyond
    :data:`~discus_ros.core.response.configuration.MAX_JOINT_POSITION` or a velocity beyond
    :data:`~discus_ros.core.response.configuration.MAX_ARTICULATION_RATE` is dropped); a step
    taking more than :data:`~discus_ros.core.response.configuration.MAX_ARTICULATION_SUBSTEPS`
    sub-steps is refused (``refused_change``).

    Parameters
    ----------
    station : Station
        The model as read (nothing docked, the file's angles).
    model_options : dict, optional
        Keyword arguments of :class:`~discus_ros.core.response.ResponseModel`.
    articulation_step : float
        Largest angle (rad) between two re-syntheses of a driven appendage (> 0).
    builder : ModelWorker, optional
        Builds the models of the changes
        (:class:`~discus_ros.core.realtime.resynthesis_worker.ModelWorker`: in a worker
        process, started now when the station can change: it has vehicles or articulated
        appendages); None: :meth:`prepare` builds them in its thread. The model of the initial
        configuration is built here, in this thread.

    Attributes
    ----------
    configuration : Configuration
        The configuration of the model in service.
    rates : dict
        Appendage -> drive rate (rad/s) in the state's momentum.
    model : ResponseModel
        The model of ``configuration``.
    pending : Change or None
        The change requested and not yet applied.
    changes : int
        Changes applied.
    last_change : Change or None
        The last change applied (its ``resynthesis_s``).
    dropped : dict
        Reason (:data:`CHANGE_DROP_REASONS`) -> joints or requests dropped.

    """

    def __init__(self, station, model_options=None, articulation_step=DEFAULT_ARTICULATION_STEP,
                 builder=None):
        step = float(articulation_step)
        if not (math.isfinite(step) and step > 0.0):
            raise InputError(f'articulation step must be > 0 rad, got {articulation_step!r}')
        self.step = step
        self.cache = ConfigurationCache(station, model_options, builder=builder)
        self.configuration = self.cache.initial
        self.model = self.cache.model(self.configuration, local=True)
        self.rates = {}
        self.pending = None
        self.changes = 0
        self.last_change = None
        self.vehicles = tuple(v.name for v in station.vehicles)
        self.articulated = tuple(a.name for a in station.appendages
                                 if a.articulation is not None)
        if builder is not None and not builder.local and (self.vehicles or self.articulated):
            builder.start()
        self.dropped = dict.fromkeys(CHANGE_DROP_REASONS, 0)
        self._reported = 0

    # ------------------------------------------------------------------ requests

    def _refuse(self, reason, message):
        self.dropped[reason] += 1
        return InputError(message)

    def _base(self):
        """Return (docked vehicles after the pending docking, joints pending)."""
        pending = self.pending
        docked = self.configuration.docked
        if pending is not None and pending.docking is not None:
            docked = pending.stages[0].configuration.docked
        return docked, dict(pending.joints) if pending is not None else {}

    def dock(self, vehicle, velocity, time_ns):
        """
        Request the capture of ``vehicle`` at ``velocity`` (6,) from ``time_ns``; return a Change.

        Raises
        ------
        InputError
            Not a vehicle of the model, already docked, a docking or undocking pending,
            or a velocity not 6 finite numbers (counted as ``refused_change``).

        """
        values = [float(c) for c in velocity]
        if len(values) != 6 or not all(math.isfinite(c) for c in values):
            raise self._refuse('refused_change', f'dock {clipped(vehicle)!r}: the capture '
                               'velocity must be 6 finite numbers')
        return self._docking('dock', vehicle, values, time_ns)

    def undock(self, vehicle, time_ns):
        """Request the release of ``vehicle`` from ``time_ns``; return the change (see dock)."""
        return self._docking('undock', vehicle, None, time_ns)

    def _docking(self, action, vehicle, velocity, time_ns):
        quoted = clipped(vehicle)
        if vehicle not in self.vehicles:
            raise self._refuse('refused_change', f'{action} {quoted!r}: not a vehicle of the '
                               f'model (vehicles: {", ".join(self.vehicles) or "none"})')
        if self.pending is not None and self.pending.docking is not None:
            raise self._refuse('refused_change', f'{action} {quoted!r}: refused, '
                               f'{" ".join(self.pending.docking[:2])} is pending (one docking '
                               'or undocking at a time)')
        docked, joints = self._base()
        if (vehicle in docked) == (action == 'dock'):
            raise self._refuse('refused_change', f'{action} {quoted!r}: '
                               + ('already docked' if action == 'dock' else 'not docked'))
        when = int(time_ns) if self.pending is None else max(int(time_ns), self.pending.time_ns)
        return self._make(when, (action, vehicle, None if velocity is None else
                                 np.array(velocity)), joints)

    def joints(self, names, positions, velocities, time_ns):
        """
        Take one joint state (sensor_msgs/JointState's arrays); return (change or None, drops).

        ``velocities`` may be empty (positions only). A joint that is not an articulated
        appendage, or whose position or velocity is not finite, is dropped; a message
        whose arrays do not match is dropped whole. ``drops`` is [(reason, message)],
        counted. The change (None: nothing to change) replaces the pending one.
        """
        names, positions, velocities = list(names), list(positions), list(velocities)
        if len(positions) != len(names) or (velocities and len(velocities) != len(names)):
            self.dropped['malformed_joints'] += 1
            return None, [('malformed_joints', f'joint state dropped: {len(names)} names, '
                           f'{len(positions)} positions, {len(velocities)} velocities')]
        drops, wanted = [], {}
        for i, name in enumerate(names):
            quoted = clipped(name)
            if name not in self.articulated:
                self.dropped['unknown_joint'] += 1
                drops.append(('unknown_joint', f'joint {quoted!r} dropped: not an articulated '
                              f'appendage (articulated: {", ".join(self.articulated) or "none"})'))
                continue
            angle = float(positions[i])
            rate = float(velocities[i]) if velocities else 0.0
            if not (math.isfinite(angle) and math.isfinite(rate)):
                self.dropped['non_finite_joint'] += 1
                drops.append(('non_finite_joint', f'joint {quoted!r} dropped: position '
                              f'{angle!r}, velocity {rate!r} (finite numbers expected)'))
                continue
            if abs(angle) > MAX_JOINT_POSITION or abs(rate) > MAX_ARTICULATION_RATE:
                self.dropped['joint_out_of_range'] += 1
                drops.append(('joint_out_of_range', f'joint {quoted!r} dropped: position '
                              f'{angle:.6g} rad, velocity {rate:.6g} rad/s (at most '
                              f'{MAX_JOINT_POSITION:g} rad and {MAX_ARTICULATION_RATE:g} rad/s)'))
                continue
            wanted[name] = (wrap_angle(angle), rate)
        docked, joints = self._base()
        changed = False
        for name, (angle, rate) in wanted.items():
            model_angle, model_rate = self._target(name, joints)
            off = abs(angle_difference(angle, model_angle))
            if rate != 0.0:
                half = math.copysign(0.5 * self.step, rate)
                if rate != model_rate or off > 0.5 * self.step:
                    joints[name] = (wrap_angle(angle + half), rate)
                    changed = True
            elif model_rate != 0.0 or off > self.step:
                joints[name] = (angle, 0.0)
                changed = True
        if not changed:
            return None, drops
        pending = self.pending
        when = int(time_ns) if pending is None else max(int(time_ns), pending.time_ns)
        try:
            return self._make(when, None if pending is None else pending.docking, joints), drops
        except InputError as exc:       # a step beyond the sub-step budget: the pending kept
            self.dropped['refused_change'] += 1
            return None, drops + [('refused_change', f'joint state refused: {exc}')]

    def _target(self, name, joints):
        """Return (model angle, rate) of appendage ``name`` once ``joints`` are applied."""
        if name in joints:
            return joints[name]
        return self.configuration.angle(name), self.rates.get(name, 0.0)

    def _make(self, time_ns, docking, joints):
        """Make the change from the configuration in service; it becomes the pending one."""
        conf, rates = self.configuration, dict(self.rates)
        stages = []
        if docking is not None:
            conf = conf.with_vehicle(docking[1], docked=docking[0] == 'dock')
            stages.append(Stage(conf, tuple(rates.items())))
        for name, (angle, rate) in joints.items():
            start = conf.angle(name)
            delta = angle_difference(angle, start)
            if rate == 0.0 and rates.get(name, 0.0) == 0.0 and delta != 0.0:
                # A step, the shortest way: a fast slew in sub-steps of at most the
                # articulation step (at most MAX_ARTICULATION_SUBSTEPS, else InputError).
                count = substep_count(delta, self.step)
                for k in range(count):
                    a0 = start + delta * k / count
                    a1 = start + delta * (k + 1) / count
                    stages.append(Stage(conf.with_angle(name, wrap_angle(0.5 * (a0 + a1))),
                                        tuple(rates.items()), (name, a1 - a0)))
            conf = conf.with_angle(name, angle)
            if rate:
                rates[name] = rate
            else:
                rates.pop(name, None)
        stages.append(Stage(conf, tuple(rates.items())))
        self.pending = Change(int(time_ns), docking, dict(joints), tuple(stages))
        return self.pending

    # ------------------------------------------------------------------ models and carry-over

    def prepare(self, change):
        """
        Build the models of ``change`` (the re-synthesis: worker thread); return it, ready.

        Only this method and the constructor use the cache. With a ``builder`` the
        models not cached are built in its worker process, this thread waiting on the
        pipe (the GIL released); a failure is its one-line DiscusError.
        """
        models, built = [], 0.0
        for stage in change.stages:
            cached = self.cache.cached(stage.configuration)
            models.append(self.cache.model(stage.configuration))
            if not cached:
                built += self.cache.build_seconds.get(stage.configuration, 0.0)
        change.models, change.resynthesis_s = tuple(models), built
        return change

    def carry(self, change, x, v):
        """
        Carry the modal state (x, v) over ``change`` (prepared); return (model, x, v).

        The change is then in service: ``configuration``, ``rates`` and ``model`` follow
        it, and it is no longer pending.
        """
        if not change.ready:
            raise InputError('carry: the change is not prepared')
        model, rates = self.model, self.rates
        for i, (stage, new) in enumerate(zip(change.stages, change.models)):
            new_rates = dict(stage.rates)
            capture = None
            if i == 0 and change.docking is not None and change.docking[0] == 'dock':
                capture = {change.docking[1]: change.docking[2]}
            x, v = carry_state(model, new, x, v, rates, new_rates, capture)
            if stage.slew is not None:
                x = x + slew_impulse(new, *stage.slew)
            model, rates = new, new_rates
        self.configuration, self.rates, self.model = change.configuration, rates, model
        self.changes += 1
        self.last_change = change
        if self.pending is change:
            self.pending = None
        return model, x, v

    def take_new_drops(self):
        """Return the joints and requests dropped since the previous call."""
        total = sum(self.dropped.values())
        fresh, self._reported = total - self._reported, total
        return fresh
