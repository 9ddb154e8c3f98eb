r"""
Configurations of a station that changes during a run: docked vehicles, articulated appendages.

A *configuration* is the model plus the set of docked vehicles (modules of the model file's
``vehicles``, attached at their port's module through their capture interface) and the
angles of the articulated appendages (an ``articulation`` rotates the appendage rigidly
about an axis through its mount point: its frame is the mount frame turned by the angle).
:func:`configured_station` makes the :class:`~discus_ros.core.model.station.Station` of a
configuration: docked vehicles follow the modules (in docking order), an articulated
appendage's mount rotation is :math:`R_m R(n, \theta)`. :class:`ConfigurationCache` keeps the
response models of the configurations in use.

Carrying the state over a change (:func:`carry_state`). The paper's coordinates *q* make the
change exact: a module's relative coordinates keep their meaning when a vehicle docks or
leaves elsewhere, and an articulation keeps every coordinate and changes only the matrices.
The rules, linear (small-motion) theory throughout:

* **Dock** at *t*: every coordinate common to both configurations keeps its displacement and
  velocity; the vehicle's relative coordinates start at zero displacement and at the capture
  velocity (the vehicle relative to its port, interface frame), so the capture load comes out
  of the interface spring and damper and the vehicle's momentum enters the station's drift.
* **Undock** at *t*: the vehicle's coordinates are dropped; the others keep their displacement
  and velocity, and the released interface spring rings the station.
* **Articulation**. A drive turning appendage *j* at the rate :math:`\dot\theta_j` adds the
  rotation rate :math:`n_j\dot\theta_j` to the appendage's rigid motion, so the kinetic energy
  gains the coupling :math:`\dot q^T m_j \dot\theta_j` with

  .. math:: m_j = (X_j J_p)^T M_{6,j}\,e_j + E_j^T L_j\,e_j, \qquad e_j = [0, 0, 0, n_j],

  (:func:`articulation_coupling`: :math:`X_j J_p` the mount's motion map, :math:`L_j` the
  participation rows, :math:`E_j` the appendage's modal coordinates). With the drive as a
  prescribed motion, Lagrange's equation for *q* is
  :math:`\frac{d}{dt}(M\dot q + \sum_j m_j\dot\theta_j) + K q = f`: the generalised momentum
  :math:`p = M\dot q + \sum_j m_j \dot\theta_j` is continuous through every change of angle or
  rate, and *q* is continuous. A rate that starts or stops changes :math:`\dot q` by
  :math:`-M^{-1} m_j \Delta\dot\theta_j` (the station's counter-rotation: total angular momentum
  is kept); a re-synthesis at a new angle keeps *p* with the new *M* and :math:`m_j`. An angle
  *step* is the limit of a fast slew: :math:`\Delta q = -M^{-1} m_j \Delta\theta`, taken in
  sub-steps of at most ``articulation_step``.

Bounds. Each sub-step and each sub-interval of a drive is a re-synthesis (a model built): one
change may take at most :data:`MAX_ARTICULATION_SUBSTEPS` of them (:func:`substep_count`
refuses more in one line), a drive rate is at most :data:`MAX_ARTICULATION_RATE`. An angle is
periodic: the configuration at :math:`\theta + 2\pi` is the one at :math:`\theta`; a joint
position reported live is wrapped to :math:`(-\pi, \pi]` (:func:`wrap_angle`) and followed the
shortest way (:func:`angle_difference`), as sampled positions of a turning joint are.

In modal coordinates (:math:`q = \Phi x`, :math:`\Phi^T M \Phi = I`) the projections need no
solve: :math:`x' = \Phi'^T M' q`, :math:`v' = \Phi'^T (p - \sum_j m'_j \dot\theta'_j)`, exact
when every mode is retained, the M-orthogonal projection on the retained ones otherwise.
"""

from collections import OrderedDict
from dataclasses import dataclass, replace
import math
import time

import numpy as np

from ..errors import InputError
from ..frames import matrix_to_rpy, rotation_vector_to_matrix

#: Largest articulation angle (rad) between two re-syntheses of a driven angle (about 1 deg).
DEFAULT_ARTICULATION_STEP = 0.0175
#: Configurations whose response models a :class:`ConfigurationCache` keeps.
DEFAULT_CACHE_SIZE = 32
#: Most re-syntheses one change may take: the sub-steps of an angle step (live or in a
#: scenario), the sub-intervals of a scenario's drive (360: a full turn at the default step).
MAX_ARTICULATION_SUBSTEPS = 360
#: Largest drive rate (rad/s): 10 rad/s, a hundred times an arm joint's (0.1 rad/s) and ten
#: thousand times a solar array's (orbital rate, 1.1e-3 rad/s); the linear theory here leaves
#: out the drive's centrifugal terms, negligible only for slow drives.
MAX_ARTICULATION_RATE = 10.0
#: Largest joint position (rad) taken from a joint state: beyond, a double's spacing
#: (1.2e-7 rad at 1e9 rad) no longer tells one degree from the next.
MAX_JOINT_POSITION = 1e9


def wrap_angle(angle):
    """Return ``angle`` (rad) wrapped to (-pi, pi]."""
    wrapped = math.remainder(float(angle), 2.0 * math.pi)
    return math.pi if wrapped <= -math.pi else wrapped


def angle_difference(angle, reference):
    """Return ``angle - reference`` the shortest way round, in (-pi, pi] (rad)."""
    return wrap_angle(float(angle) - float(reference))


def substep_count(delta, step):
    """
    Return the number of sub-steps of at most ``step`` (rad) covering ``delta`` (at least 1).

    Raises
    ------
    InputError
        More than :data:`MAX_ARTICULATION_SUBSTEPS` (each a re-synthesis), in one line.

    """
    ratio = abs(float(delta)) / float(step)
    if not ratio <= MAX_ARTICULATION_SUBSTEPS:
        raise InputError(f'{abs(float(delta)):.6g} rad in sub-steps of at most the articulation '
                         f'step {float(step):.6g} rad takes {ratio:.3g} re-syntheses, more than '
                         f'the {MAX_ARTICULATION_SUBSTEPS} of one change (a larger articulation '
                         'step, or a smaller change)')
    return max(1, int(math.ceil(ratio)))


@dataclass(frozen=True)
class Configuration:
    """
    Docked vehicles and articulation angles: the key of a station's configuration.

    Attributes
    ----------
    docked : tuple of str
        Vehicles docked, in docking order (the order of their coordinates).
    angles : tuple of (str, float)
        ``(appendage, angle rad)`` of every articulated appendage, in model order.

    """

    docked: tuple = ()
    angles: tuple = ()

    def angle(self, appendage):
        """Look up the articulation of an appendage, by name: its angle in rad."""
        for name, value in self.angles:
            if name == appendage:
                return value
        raise InputError(f'appendage {appendage!r} is not articulated '
                         f'(articulated: {", ".join(n for n, _ in self.angles) or "none"})')

    def with_angle(self, appendage, angle):
        """Return this configuration with ``appendage`` at ``angle`` (rad)."""
        self.angle(appendage)
        if not math.isfinite(angle):
            raise InputError(f'articulation of {appendage!r}: angle must be finite')
        return replace(self, angles=tuple((n, float(angle) if n == appendage else a)
                                          for n, a in self.angles))

    def with_vehicle(self, vehicle, docked=True):
        """Return this configuration with ``vehicle`` docked (or undocked)."""
        if docked:
            if vehicle in self.docked:
                raise InputError(f'dock {vehicle!r}: already docked')
            return replace(self, docked=self.docked + (vehicle,))
        if vehicle not in self.docked:
            raise InputError(f'undock {vehicle!r}: not docked (docked: '
                             f'{", ".join(self.docked) or "none"})')
        return replace(self, docked=tuple(v for v in self.docked if v != vehicle))

    def describe(self):
        """Return a one-line description (for logs and /diagnostics)."""
        parts = ['docked: ' + (', '.join(self.docked) or 'none')]
        parts += [f'{n} {a:.6g} rad' for n, a in self.angles]
        return '; '.join(parts)


def initial_configuration(station):
    """Return the configuration a model file starts in: nothing docked, the given angles."""
    return Configuration((), tuple((a.name, a.articulation.angle) for a in station.appendages
                                   if a.articulation is not None))


def configured_station(station, configuration):
    """
    Return the :class:`~discus_ros.core.model.station.Station` of a configuration.

    Raises
    ------
    InputError
        An unknown vehicle, or an angle for an appendage without articulation.

    """
    vehicles = {v.name: v for v in station.vehicles}
    for name in configuration.docked:
        if name not in vehicles:
            raise InputError(f'dock {name!r}: not a vehicle of the model (vehicles: '
                             f'{", ".join(vehicles) or "none"})')
    angles = dict(configuration.angles)
    apps = []
    for a in station.appendages:
        if a.name in angles:
            if a.articulation is None:
                raise InputError(f'appendage {a.name!r} has no articulation')
            turn = rotation_vector_to_matrix(a.articulation.axis * angles.pop(a.name))
            rot = a.mount_rotation @ turn
            a = replace(a, mount_rotation=rot, mount_rpy=matrix_to_rpy(rot))
        apps.append(a)
    if angles:
        raise InputError(f'articulation of {next(iter(angles))!r}: not an articulated appendage')
    docked = tuple(vehicles[n] for n in configuration.docked)
    return replace(station, modules=station.modules + docked, appendages=tuple(apps),
                   load_points=station.load_points + tuple(
                       p for p in station.vehicle_load_points if p.parent in configuration.docked),
                   vehicles=tuple(v for v in station.vehicles if v.name not in
                                  configuration.docked),
                   vehicle_load_points=tuple(p for p in station.vehicle_load_points
                                             if p.parent not in configuration.docked))


def articulation_coupling(model, appendage):
    r"""
    Return :math:`m_j` (n,): the coupling of the drive rate of ``appendage`` with :math:`\dot q`.

    See the module docstring; ``model`` is a ResponseModel of the configuration.
    """
    station, system = model.station, model.system
    names = [a.name for a in station.appendages]
    if appendage not in names:
        raise InputError(f'unknown appendage {appendage!r}')
    j = names.index(appendage)
    app = station.appendages[j]
    if app.articulation is None:
        raise InputError(f'appendage {appendage!r} has no articulation')
    e = np.concatenate([np.zeros(3), app.articulation.axis])
    m = model.frames.mount_maps[j].T @ (app.mass_matrix @ e)
    m[system.components[system.n_modules + j].dofs] += app.participation @ e
    return m


def _coupled_momentum(model, rates):
    r"""Return :math:`\sum_j m_j \dot\theta_j` (n,) for a mapping appendage -> rate."""
    out = np.zeros(model.system.dof)
    for name, rate in (rates or {}).items():
        if rate:
            out += articulation_coupling(model, name) * rate
    return out


def _embed(old_system, new_system, vec):
    """Return ``vec`` in the new coordinates: each common component keeps its slice."""
    out = np.zeros(new_system.dof)
    new = {c.name: c.dofs for c in new_system.components}
    for c in old_system.components:
        if c.name in new:
            out[new[c.name]] = vec[c.dofs]
    return out


def carry_state(old_model, new_model, x, v, old_rates=None, new_rates=None, capture=None):
    """
    Return the modal state (x', v') on ``new_model`` of the physical state (x, v) on the old.

    Parameters
    ----------
    old_model, new_model : ResponseModel
        The configurations before and after the change.
    x, v : ndarray
        Modal displacements and velocities on the old model (its basis order).
    old_rates, new_rates : dict, optional
        Articulation rates (rad/s) per appendage before and after.
    capture : dict, optional
        Vehicle -> capture velocity ``[vx, vy, vz, wx, wy, wz]`` (m/s, rad/s; relative to the
        port, interface frame) of the vehicles that dock with this change.

    Returns
    -------
    x_new, v_new : ndarray

    """
    q = old_model.basis @ x
    qd = old_model.basis @ v
    old_sys, new_sys = old_model.system, new_model.system
    same = [(c.name, c.dofs) for c in old_sys.components] == \
        [(c.name, c.dofs) for c in new_sys.components]
    phi = new_model.basis
    mass = new_sys.mass
    if same:
        p = old_sys.mass @ qd + _coupled_momentum(old_model, old_rates)
        x_new = phi.T @ (mass @ q)
        v_new = phi.T @ (p - _coupled_momentum(new_model, new_rates))
        return x_new, v_new
    q_new = _embed(old_sys, new_sys, q)
    qd_new = _embed(old_sys, new_sys, qd)
    for vehicle, velocity in (capture or {}).items():
        c = new_sys.components[new_sys.component_names.index(vehicle)]
        qd_new[c.dofs] = velocity
    x_new = phi.T @ (mass @ q_new)
    v_new = phi.T @ (mass @ qd_new + _embed(old_sys, new_sys, _coupled_momentum(
        old_model, old_rates)) - _coupled_momentum(new_model, new_rates))
    return x_new, v_new


def slew_impulse(model, appendage, delta_angle):
    r"""Return the modal displacement change :math:`-\Phi^T m_j \Delta\theta` of a fast slew."""
    return -(model.basis.T @ articulation_coupling(model, appendage)) * delta_angle


class ConfigurationCache:
    """
    The response models of a station's configurations, built on demand and kept.

    Parameters
    ----------
    station : Station
        The model (as read from its file: nothing docked, the initial angles).
    model_options : dict
        Keyword arguments of :class:`~discus_ros.core.response.ResponseModel` (damping,
        retained modes, residual correction, pose reference, wrench bounds).
    size : int
        Configurations kept (least recently used dropped first).
    builder : ModelWorker, optional
        Builds the models not cached
        (:meth:`~discus_ros.core.realtime.resynthesis_worker.ModelWorker.build`: in a worker
        process); None: in the calling thread.

    Attributes
    ----------
    build_seconds : dict
        Configuration -> seconds its re-synthesis took (the last ``size``; with a
        builder, the wall time of the request: the build and the transfer).

    """

    def __init__(self, station, model_options=None, size=DEFAULT_CACHE_SIZE, builder=None):
        self.station = station
        self.model_options = dict(model_options or {})
        self.size = int(size)
        self.builder = builder
        self._models = OrderedDict()
        self.build_seconds = OrderedDict()
        self.initial = initial_configuration(station)

    def model(self, configuration, local=False):
        """
        Return the ResponseModel of ``configuration`` (built now if not cached).

        Built by the ``builder`` unless ``local`` (then in the calling thread).
        """
        from .model import ResponseModel
        model = self._models.get(configuration)
        if model is not None:
            self._models.move_to_end(configuration)
            return model
        start = time.perf_counter()
        if self.builder is None or local:
            model = ResponseModel(configured_station(self.station, configuration),
                                  **self.model_options)
        else:
            model = self.builder.build(self.station, configuration, self.model_options)
        self.build_seconds[configuration] = time.perf_counter() - start
        self._models[configuration] = model
        while len(self._models) > self.size:
            old, _ = self._models.popitem(last=False)
            self.build_seconds.pop(old, None)
        return model

    def cached(self, configuration):
        """Return whether the model of ``configuration`` is built."""
        return configuration in self._models
