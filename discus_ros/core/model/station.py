"""
The station data: immutable dataclasses of a validated DISCUS station.

A station is a tree of rigid modules joined by massless 6x6 elastic interfaces
(:class:`RigidModule`, :class:`Interface`), plus flexible appendages
cantilevered on rigid modules and described by their cantilever modes
(:class:`Appendage`, :class:`Node`), named load points (:class:`LoadPoint`)
and model-level modal damping (:class:`DampingSpec`). All quantities are SI,
in the component's own frame; the conventions for frames, DOF order and signs
are in :mod:`discus_ros.core.frames`.

These objects are built by :mod:`discus_ros.core.model` from a model file and
are never half-valid: whoever holds a :class:`Station` may rely on every check
of docs/model-format.md having passed.
"""

import copy
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..frames import rigid_mass_matrix


@dataclass(frozen=True)
class Interface:
    """Elastic interface of a secondary module with its parent (child frame, SI)."""

    position: np.ndarray
    rpy: np.ndarray
    rotation: np.ndarray
    stiffness: np.ndarray
    damping: Optional[np.ndarray] = None


@dataclass(frozen=True)
class RigidModule:
    """Rigid module: mass properties about its frame origin, optional interface."""

    name: str
    group: str
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    parent: Optional[str] = None
    interface: Optional[Interface] = None
    longitudinal_axis: Optional[int] = None
    geometry: Optional[dict] = None

    @property
    def mass_matrix(self):
        """6x6 rigid mass matrix about the module frame origin."""
        return rigid_mass_matrix(self.mass, self.center_of_mass, self.inertia)


@dataclass(frozen=True)
class Articulation:
    """
    A drive of an appendage: rigid rotation about ``axis`` through the mount point.

    ``axis`` is a unit vector in the mount frame; ``angle`` (rad) the angle at
    the start (the appendage frame is the mount frame turned by ``angle`` about
    ``axis``). See :mod:`discus_ros.core.response.configuration`.
    """

    axis: np.ndarray
    angle: float = 0.0


@dataclass(frozen=True)
class Node:
    """Recovery node of an appendage: position and per-mode shapes [t(3), r(3)]."""

    name: str
    position: np.ndarray
    shapes: np.ndarray


@dataclass(frozen=True)
class InternalLoad:
    """
    A named internal load of an appendage: a load per unit of each cantilever modal coordinate.

    ``quantity`` is ``force`` (N), ``moment`` (N m) or ``stress`` (Pa); ``coefficients`` (n,)
    the load of each cantilever mode per unit of its modal coordinate (a load transformation
    matrix's rows times the modes, :mod:`discus_ros.core.fe.recovery`). Loads are elastic:
    the appendage's rigid motion with its mount strains nothing.
    """

    name: str
    quantity: str
    coefficients: np.ndarray


@dataclass(frozen=True)
class Appendage:
    """Flexible module cantilevered at a mount on a rigid module (appendage frame, SI)."""

    name: str
    group: str
    parent: str
    mount_position: np.ndarray
    mount_rpy: np.ndarray
    mount_rotation: np.ndarray
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    frequencies_hz: np.ndarray
    modal_masses: np.ndarray
    participation: np.ndarray
    labels: tuple
    damping_ratios: Optional[np.ndarray] = None
    nodes: tuple = ()
    geometry: Optional[dict] = None
    longitudinal_axis: Optional[int] = None
    articulation: Optional[Articulation] = None
    internal_loads: tuple = ()

    @property
    def mode_count(self):
        """Return the number of retained cantilever modes."""
        return len(self.frequencies_hz)

    @property
    def omega_rad_s(self):
        """Cantilever circular frequencies (rad/s)."""
        return 2.0 * np.pi * self.frequencies_hz

    @property
    def mass_matrix(self):
        """6x6 rigid mass matrix of the whole appendage about the mount point."""
        return rigid_mass_matrix(self.mass, self.center_of_mass, self.inertia)


@dataclass(frozen=True)
class LoadPoint:
    """Named point on a rigid module where wrenches may act (docking port, thruster)."""

    name: str
    parent: str
    position: np.ndarray
    rpy: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class DampingSpec:
    """Model-level modal damping: default ratio and overrides per mode range."""

    ratio: Optional[float] = None
    overrides: tuple = ()   # ((first_mode, last_mode, ratio), ...), elastic numbering


@dataclass(frozen=True)
class Station:
    """
    A validated station model.

    ``modules[0]`` is the primary module; the other modules follow in file
    order, then the appendages in file order. This is the order of the
    generalised coordinates (see :mod:`discus_ros.core.modes.assembly`).
    ``vehicles`` are modules that are not attached (they dock during a run:
    :mod:`discus_ros.core.response.configuration` puts a docked one after the modules);
    ``vehicle_load_points`` are the load points on them (wrench frames once
    docked). ``control`` holds the attitude-control loops and ``sensors`` the
    named sensor frames (:mod:`discus_ros.core.control`).
    """

    name: str
    modules: tuple
    appendages: tuple = ()
    load_points: tuple = ()
    damping: DampingSpec = field(default_factory=DampingSpec)
    source: str = '<dict>'
    raw: dict = field(default_factory=dict, repr=False, compare=False)
    vehicles: tuple = ()
    vehicle_load_points: tuple = ()
    control: tuple = ()
    sensors: tuple = ()

    @property
    def primary(self):
        """Return the free module that carries the station (no parent)."""
        return self.modules[0]

    @property
    def dof(self):
        """Total number of generalised coordinates."""
        return 6 * len(self.modules) + sum(a.mode_count for a in self.appendages)

    def component(self, name):
        """Return the module or appendage called ``name``."""
        for comp in self.modules + self.appendages:
            if comp.name == name:
                return comp
        raise KeyError(name)

    @property
    def total_mass(self):
        """Total mass of the station (kg)."""
        return sum(m.mass for m in self.modules) + sum(a.mass for a in self.appendages)

    def raw_copy(self):
        """Return a deep copy of the data the model was built from (for editing)."""
        return copy.deepcopy(self.raw)
