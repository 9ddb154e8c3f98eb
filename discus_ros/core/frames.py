r"""
Frames, small motions and the conventions used throughout discus_ros.

Conventions (written down once, here and in docs/model-format.md):

* SI units: m, kg, s, rad, N, N m. Frequencies are in Hz where a name says
  ``_hz`` and in rad/s where it says ``omega``.
* A frame's pose in its parent is ``position`` p (m) and ``rpy`` (roll, pitch,
  yaw; fixed axes x, y, z, URDF convention), giving the rotation
  :math:`R = R_z(\text{yaw}) R_y(\text{pitch}) R_x(\text{roll})`, so that a
  point with coordinates x in the child frame has coordinates
  :math:`R x + p` in the parent frame.
* A small rigid motion of a frame is the 6-vector ``[dx, dy, dz, rx, ry, rz]``:
  translation of the frame origin and small rotation vector, both in that
  frame's own axes. Wrenches are ``[Fx, Fy, Fz, Mx, My, Mz]`` in the same order.
* Inertia ``[ixx, iyy, izz, ixy, ixz, iyz]`` are tensor components (URDF:
  ``ixy = -integral(x y dm)``).
* Quaternions are ``[x, y, z, w]`` (ROS order), Hamilton product, returned
  with ``w >= 0``. A small rotation vector :math:`\theta` in a frame's own
  axes turns its nominal orientation :math:`q_0` into
  :math:`q_0 \otimes [\sin(|\theta|/2)\,\hat\theta,\; \cos(|\theta|/2)]`
  (:func:`small_rotation_quaternions`): the exact rotation of that vector, so
  a pose built from the linear (small-motion) theory is still a unit
  quaternion.
"""

import numpy as np


def skew(v):
    """Return the matrix [v]x with [v]x w = v x w."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rpy_to_matrix(rpy):
    """Return the rotation matrix of fixed-axis roll, pitch, yaw (rad), URDF convention."""
    r, p, y = rpy
    cr, sr = np.cos(r), np.sin(r)
    cp, sp = np.cos(p), np.sin(p)
    cy, sy = np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def matrix_to_quaternion(rot):
    """Return the unit quaternion [x, y, z, w] (w >= 0) of a rotation matrix."""
    m = np.asarray(rot, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
             (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s,
             (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s,
             (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s,
             (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[3] >= 0.0 else -q


def rotation_vector_to_matrix(theta):
    """Return the rotation matrix of a rotation vector (axis times angle, rad)."""
    theta = np.asarray(theta, dtype=float)
    angle = np.linalg.norm(theta)
    k = skew(theta)
    if angle < 1e-12:
        return np.eye(3) + k
    return (np.eye(3) + np.sin(angle) / angle * k
            + (1.0 - np.cos(angle)) / angle ** 2 * (k @ k))


def motion_transform(rot, pos):
    r"""
    Map a small motion of frame A to the rigidly attached frame B.

    Frame B has orientation ``rot`` and origin ``pos`` in frame A. For a small
    motion ``[d; theta]`` of A (at A's origin, A's axes) the attached frame B
    moves by

    .. math::

        d_B = R^T (d_A + \theta_A \times p), \qquad \theta_B = R^T \theta_A .

    The transpose of the returned 6x6 matrix maps a wrench at B's origin in B's
    axes to the equivalent wrench at A's origin in A's axes.
    """
    rt = np.asarray(rot, dtype=float).T
    t = np.zeros((6, 6))
    t[:3, :3] = rt
    t[:3, 3:] = -rt @ skew(pos)
    t[3:, 3:] = rt
    return t


def rigid_mass_matrix(mass, com, inertia):
    r"""
    Return the 6x6 mass matrix of a rigid body about its frame origin.

    With ``c`` the centre of mass and ``I_o`` the inertia tensor about the
    origin, the kinetic energy of the motion ``[v; omega]`` is
    :math:`\tfrac12 [v;\omega]^T M_6 [v;\omega]` with

    .. math:: M_6 = \begin{bmatrix} m I & -m [c]_\times \\ m [c]_\times & I_o \end{bmatrix}.
    """
    # Entry by entry, the products of mass * eye(3) and +-mass * skew(com) (to the sign of
    # a zero): the same numbers, without building the small matrices.
    x, y, z = com
    zero = mass * 0.0
    mx, my, mz = mass * x, mass * y, mass * z
    m6 = np.empty((6, 6))
    m6[:3] = [[mass, zero, zero, -zero, mz, -my],
              [zero, mass, zero, -mz, -zero, mx],
              [zero, zero, mass, my, -mx, -zero]]
    m6[3:, :3] = [[zero, -mz, my], [mz, zero, -mx], [-my, mx, zero]]
    m6[3:, 3:] = inertia
    return m6


def inertia_tensor(components):
    """Return the 3x3 tensor of ``[ixx, iyy, izz, ixy, ixz, iyz]``."""
    ixx, iyy, izz, ixy, ixz, iyz = components
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def inertia_about_com(mass, com, inertia):
    """Return the inertia tensor about the centre of mass (parallel-axis theorem)."""
    c = np.asarray(com, dtype=float)
    return inertia - mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))


def quaternion_left_matrices(base):
    """
    Return the (P, 4, 4) matrices L with ``L @ p = base * p``.

    Hamilton product, quaternions ``[x, y, z, w]``; ``base`` is (P, 4).
    """
    b = np.asarray(base, dtype=float).reshape(-1, 4)
    x, y, z, w = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.stack([np.stack([w, -z, y, x], axis=-1),
                     np.stack([z, w, -x, y], axis=-1),
                     np.stack([-y, x, w, z], axis=-1),
                     np.stack([-x, -y, -z, w], axis=-1)], axis=1)


def small_rotation_quaternions(base, theta, left=None):
    r"""
    Return ``base * q(theta)``: the quaternions of :math:`R_{base}\,e^{[\theta]_\times}`.

    Parameters
    ----------
    base : array_like (P, 4)
        Nominal orientations.
    theta : array_like (..., P, 3)
        Rotation vectors (rad) in the rotated frames' own axes.
    left : ndarray (P, 4, 4), optional
        The precomputed :func:`quaternion_left_matrices` of ``base``.

    Returns
    -------
    ndarray (..., P, 4)
        Unit quaternions with ``w >= 0``.

    """
    theta = np.asarray(theta, dtype=float)
    if left is None:
        left = quaternion_left_matrices(base)
    angle = np.sqrt(np.einsum('...i,...i->...', theta, theta))
    half = 0.5 * angle
    q = np.empty(theta.shape[:-1] + (4, 1))
    # sin(angle / 2) / angle; at angle 0 theta is 0 and the factor does not matter.
    k = np.sin(half)
    k /= np.maximum(angle, 1e-300)
    np.multiply(theta, k[..., None], out=q[..., :3, 0])
    np.cos(half, out=q[..., 3, 0])
    out = np.matmul(left, q)[..., 0]
    out *= np.copysign(1.0, out[..., 3:])
    return out


def matrix_to_rpy(rot):
    """
    Return fixed-axis roll, pitch, yaw (rad) of a rotation matrix: the inverse of rpy_to_matrix.

    Pitch is in [-pi/2, pi/2]; at pitch +-pi/2 (gimbal lock) roll is set to 0.
    """
    m = np.asarray(rot, dtype=float)
    pitch = float(np.arcsin(np.clip(-m[2, 0], -1.0, 1.0)))
    if abs(m[2, 0]) < 1.0 - 1e-12:
        roll = float(np.arctan2(m[2, 1], m[2, 2]))
        yaw = float(np.arctan2(m[1, 0], m[0, 0]))
    else:
        roll = 0.0
        yaw = float(np.arctan2(-m[0, 1], m[1, 1]))
    return np.array([roll, pitch, yaw])
