r"""
What a GNC stack's sensors read: attitude, rate and acceleration at named frames.

For each sensor of the model's ``sensors:`` list (a frame, :class:`~.spec.Sensor`) and the
state of a response (modal displacements *y*, velocities :math:`\dot y`, the input vector
acting *u*, :attr:`ResponseSimulator.held_input
<discus_ros.core.response.simulator.ResponseSimulator.held_input>`), :class:`SensorMap` gives, in
the sensor frame's own axes, rigid-body and elastic motion together (inertial, small-motion
theory):

* ``attitude`` -- the small rotation :math:`\theta` of the frame from its attitude at rest
  (rad), and ``orientation``, the same as a quaternion ``[x, y, z, w]`` (the exact rotation
  of that vector);
* ``rate`` -- its angular velocity :math:`\omega` (rad/s);
* ``acceleration`` -- the linear acceleration of its origin (m/s^2): what an accelerometer
  there reads in orbit (free fall), the kinematic acceleration of the structure;

and, for the station as a whole, the primary module's inertial pose (position of its origin
from its place at rest, m, in its axes at rest; orientation) and twist (linear velocity, m/s,
and angular velocity, rad/s, both in those axes: the same as in its own axes to first order).

Every reading is a row of the plant's outputs (:func:`~discus_ros.core.plant.plant`,
inertial poses): a frame's ``pose`` rotation rows, ``velocity`` rate rows and
``acceleration`` rows, applied to :math:`[y, \dot y]` plus their direct part from *u*
(:func:`~discus_ros.core.plant.input_feedthrough`: the static correction of the truncated
modes, the input's share of an acceleration). A load point reads its module's motion carried
to it (:math:`a = Q^T (R_P^T a_P - [p]_\times \alpha_P)`, *Q* its orientation in its module,
*p* its position there, :math:`a_P` the module origin's acceleration in the primary's axes,
:math:`\alpha_P` the module's angular acceleration in its axes).
"""

from dataclasses import dataclass

import numpy as np

from .loop import frame_rotation
from ..frames import skew, small_rotation_quaternions
from ..plant import input_feedthrough, plant

__all__ = ['PrimaryMotion', 'SensorMap', 'SensorReading']

_IDENTITY = np.array([[0.0, 0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class SensorReading:
    """
    What one sensor reads (own axes).

    Attributes
    ----------
    name, frame : str
        The sensor and its frame.
    attitude : ndarray (3,)
        Small rotation from the attitude at rest (rad).
    orientation : ndarray (4,)
        That rotation as a quaternion ``[x, y, z, w]``.
    rate : ndarray (3,)
        Angular velocity (rad/s).
    acceleration : ndarray (3,)
        Linear acceleration of the origin (m/s^2).

    """

    name: str
    frame: str
    attitude: np.ndarray
    orientation: np.ndarray
    rate: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class PrimaryMotion:
    """
    The primary module's inertial motion (its axes at rest).

    Attributes
    ----------
    frame : str
        The primary module.
    position : ndarray (3,)
        Its origin's displacement (m).
    orientation : ndarray (4,)
        Its attitude from rest, ``[x, y, z, w]``.
    rotation : ndarray (3,)
        The same as a small rotation vector (rad).
    linear_velocity, angular_velocity : ndarray (3,)
        Its twist (m/s, rad/s).

    """

    frame: str
    position: np.ndarray
    orientation: np.ndarray
    rotation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray


class SensorMap:
    """
    The readings of a model's sensors as linear maps of the response state.

    Parameters
    ----------
    rm : ResponseModel
        The response model (a configuration).
    sensors : sequence of Sensor, optional
        Default: the model's ``sensors``. Those whose frame is not in this configuration
        (on a vehicle not docked) are left out (:attr:`missing`).

    Attributes
    ----------
    sensors : tuple of Sensor
        The sensors read, in order.
    missing : tuple of Sensor
        The sensors whose frame is not in this configuration.
    rows : ndarray (9 S + 12, N) x 2, and (9 S + 12, N + rows)
        ``displacement``, ``velocity`` and ``feedthrough`` maps of the stacked readings:
        per sensor ``[attitude, rate, acceleration]``, then the primary's ``[position,
        rotation, linear velocity, angular velocity]``.

    """

    def __init__(self, rm, sensors=None):
        self.model = rm
        sensors = tuple(rm.station.sensors if sensors is None else sensors)
        found = [(s, frame_rotation(rm, s.frame)) for s in sensors]
        self.sensors = tuple(s for s, f in found if f is not None)
        self.missing = tuple(s for s, f in found if f is None)
        primary = self.primary = rm.station.primary.name
        specs, blocks = [], []
        for sensor, (rot, pose_frame, q) in ((s, f) for s, f in found if f is not None):
            base = len(specs)
            specs += [('pose', pose_frame, (3, 4, 5)), ('velocity', pose_frame, (3, 4, 5)),
                      ('acceleration', pose_frame, (0, 1, 2, 3, 4, 5))]
            r_p = rm.nominal_rotations[rm.pose_names.index(pose_frame)]
            offset = np.zeros(3)
            if pose_frame != sensor.frame:           # a load point on its module
                offset = [lp for lp in rm.station.load_points
                          if lp.name == sensor.frame][0].position
            mix = np.zeros((9, 12))
            mix[0:3, 0:3] = q
            mix[3:6, 3:6] = q
            mix[6:9, 6:9] = q @ r_p.T
            mix[6:9, 9:12] = -q @ skew(offset)
            blocks.append((base, mix))
        specs += [('pose', primary, tuple(range(6))), ('velocity', primary, tuple(range(6)))]
        # Each signal once (sensors may share a module), then its rows where they are read.
        single = [(k, name, (c,)) for k, name, comps in specs for c in comps]
        unique = list(dict.fromkeys(single))
        index = [unique.index(one) for one in single]
        # (The plant's input is any frame: only its output rows are used.)
        pl = plant(rm, [rm.frame_names[0]], unique)
        cq = pl.modal_output_displacement[index]
        cv = pl.modal_output_velocity[index]
        f = input_feedthrough(rm, unique)[index]
        # Stack: per sensor 9 rows (its 12 plant rows mixed), then the primary's 12.
        maps = [np.zeros((9 * len(blocks) + 12, m.shape[1])) for m in (cq, cv, f)]
        for k, (base, mix) in enumerate(blocks):
            rows = slice(12 * k, 12 * k + 12)
            for out, src in zip(maps, (cq, cv, f)):
                out[9 * k:9 * k + 9] = mix @ src[rows]
        for out, src in zip(maps, (cq, cv, f)):
            out[9 * len(blocks):] = src[12 * len(blocks):]
        self.rows = tuple(maps)

    def values(self, y, v, u):
        """Return the stacked readings (..., 9 S + 12) of states ``y``, ``v`` and input ``u``."""
        cq, cv, f = self.rows
        return y @ cq.T + v @ cv.T + u @ f.T

    def read(self, y, v, u):
        """Return ``(readings, primary)``: a :class:`SensorReading` per sensor and the primary."""
        out = self.values(np.asarray(y), np.asarray(v), np.asarray(u))
        readings = []
        for k, s in enumerate(self.sensors):
            att, rate, acc = (out[9 * k + 3 * i:9 * k + 3 * i + 3] for i in range(3))
            quat = small_rotation_quaternions(_IDENTITY, att[None, None])[0, 0]
            readings.append(SensorReading(s.name, s.frame, att, quat, rate, acc))
        p = out[9 * len(self.sensors):]
        quat = small_rotation_quaternions(_IDENTITY, p[None, None, 3:6])[0, 0]
        return readings, PrimaryMotion(self.primary, p[0:3], quat, p[3:6], p[6:9], p[9:12])

    def read_simulator(self, sim):
        """Return :meth:`read` of a simulator's state and the input acting now."""
        x, v = sim.modal_coordinates()
        return self.read(x, v, sim.held_input)
