"""
The sensor outputs of ``response_node`` as messages (docs/ros.md, "Flight controller in the loop").

:func:`imu_message` (sensor_msgs/Imu of ``sensors/<name>``: ``frame_id`` the sensor,
orientation from the attitude at rest, rate and acceleration in the frame's axes) and
:func:`odometry_message` (nav_msgs/Odometry of ``station_odometry``: the primary's inertial
pose and twist, ``frame_id`` ``<primary>/inertial``, ``child_frame_id`` the primary).
"""

from nav_msgs.msg import Odometry
import numpy as np
from sensor_msgs.msg import Imu

from .convert import stamp_nanoseconds

#: Suffix of the Odometry ``header.frame_id``: the inertial frame that coincides with the
#: primary module's body frame at rest (``<primary>/inertial``); ``child_frame_id`` the primary.
INERTIAL_SUFFIX = '/inertial'


def imu_message(name, orientation, rate, acceleration, stamp):
    """
    Return a sensor_msgs/Imu of one sensor reading.

    Parameters
    ----------
    name : str
        The sensor's name (``header.frame_id``).
    orientation : array_like (4,)
        The frame's attitude relative to its attitude at rest, ``[x, y, z, w]``.
    rate, acceleration : array_like (3,)
        Angular velocity (rad/s) and linear acceleration (m/s^2) in the frame's axes.
    stamp : builtin_interfaces.msg.Time
        Header stamp.

    Returns
    -------
    sensor_msgs.msg.Imu
        Covariances zero (the values are the model's, exact: unknown covariance).

    """
    msg = Imu()
    msg.header.frame_id = name
    return fill_imu_message(msg, orientation, rate, acceleration, stamp)


def fill_imu_message(msg, orientation, rate, acceleration, stamp):
    """Set the stamp and the values of an Imu in place; return it."""
    msg.header.stamp = stamp
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    q.x, q.y, q.z, q.w = (float(v) for v in orientation)
    w.x, w.y, w.z = (float(v) for v in rate)
    a.x, a.y, a.z = (float(v) for v in acceleration)
    return msg


def imu_from_message(msg):
    """Return (name, orientation (4,), rate (3,), acceleration (3,), stamp ns) of an Imu."""
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return (msg.header.frame_id, np.array([q.x, q.y, q.z, q.w]), np.array([w.x, w.y, w.z]),
            np.array([a.x, a.y, a.z]), stamp_nanoseconds(msg.header.stamp))


def odometry_message(primary, position, orientation, linear_velocity, angular_velocity, stamp):
    """
    Return a nav_msgs/Odometry of the primary module's inertial motion.

    Parameters
    ----------
    primary : str
        The primary module: ``child_frame_id``; ``header.frame_id`` is
        ``<primary>/inertial`` (:data:`INERTIAL_SUFFIX`), the inertial frame where the
        primary's body frame is at rest.
    position : array_like (3,)
        The primary origin's displacement from its place at rest (m), inertial axes.
    orientation : array_like (4,)
        Its attitude from rest, ``[x, y, z, w]``.
    linear_velocity, angular_velocity : array_like (3,)
        Its twist (m/s, rad/s), in the axes at rest (the same as its own to first order).
    stamp : builtin_interfaces.msg.Time
        Header stamp.

    Returns
    -------
    nav_msgs.msg.Odometry
        Covariances zero.

    """
    msg = Odometry()
    msg.header.frame_id = primary + INERTIAL_SUFFIX
    msg.child_frame_id = primary
    return fill_odometry_message(msg, position, orientation, linear_velocity, angular_velocity,
                                 stamp)


def fill_odometry_message(msg, position, orientation, linear_velocity, angular_velocity, stamp):
    """Set the stamp and the values of an Odometry in place; return it."""
    msg.header.stamp = stamp
    pose, twist = msg.pose.pose, msg.twist.twist
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
    o = pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in orientation)
    twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in linear_velocity)
    twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in angular_velocity)
    return msg


def odometry_from_message(msg):
    """Return (frame_id, child_frame_id, position, orientation, linear, angular, stamp ns)."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    return (msg.header.frame_id, msg.child_frame_id, np.array([p.x, p.y, p.z]),
            np.array([o.x, o.y, o.z, o.w]), np.array([lin.x, lin.y, lin.z]),
            np.array([ang.x, ang.y, ang.z]), stamp_nanoseconds(msg.header.stamp))
