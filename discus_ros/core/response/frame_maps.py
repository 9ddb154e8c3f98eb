r"""
The named frames of a station and the maps from the coordinates to their small motion.

Every frame *F* is rigidly attached to a module (module frames, load points,
appendage mounts) or moves with an appendage's modes (appendage nodes). Its
small motion :math:`[d;\,\theta]` (translation of its origin and rotation
vector, both in *F*'s own axes, :mod:`discus_ros.core.frames`) is linear in the
paper's generalised coordinates *q* (:mod:`discus_ros.core.modes.assembly`):

.. math:: v_F = J_F\,q, \qquad J_F \in \mathbb{R}^{6\times n},

* module *i*: the rows :math:`6i..6i+5` of the kinematic map *J*;
* load point at :math:`(R, p)` on module *p*: :math:`T(R, p)\,J_p`, with
  :math:`T` the rigid motion transform (:func:`~discus_ros.core.frames.motion_transform`);
* mount of appendage *j* on module *p*: :math:`X_j J_p` (the mount transform);
* node at *r* of appendage *j*: :math:`T(I, r)\,X_j J_p` plus the node's
  modal shapes :math:`\psi^T` on the appendage's modal columns.

The transpose maps a wrench :math:`w_F` at *F* to the generalised force
:math:`f = J_F^T w_F`.

Frame sets (names are ROS frame ids):

* wrench frames, where a wrench may act: module frames, then appendage nodes
  ``<appendage>/<node>``, then load points;
* pose frames, whose pose is recovered: module frames, appendage mounts (named
  after the appendage), appendage nodes;
* interface children, whose interface load is recovered: the non-primary
  modules, then the appendages, in model order.

Pose reference. A pose relative to the primary module's body is the motion
of *F* less the motion *F* would have if the whole station moved rigidly with
the primary. In the paper's coordinates :math:`q_{0..5}` is the primary's own
(absolute) motion and every other coordinate is relative to its parent, so
this is :math:`J_F` with the primary's six columns removed:
:math:`J_F^{rel} = J_F\,(I - E_0 E_0^T)`, :math:`E_0` the first six columns
of the identity (:meth:`StationFrames.relative_pose_maps`).
"""

from dataclasses import dataclass, field

import numpy as np

from ..frames import matrix_to_quaternion, motion_transform


@dataclass(frozen=True)
class StationFrames:
    """
    The named frames of a station, their nominal poses and small-motion maps.

    Attributes
    ----------
    wrench_names : tuple of str
        Frames a wrench may act at.
    wrench_maps : ndarray (F, 6, n)
        :math:`J_F` of each wrench frame.
    pose_names : tuple of str
        Frames whose pose is recovered.
    pose_maps : ndarray (P, 6, n)
        :math:`J_F` of each pose frame.
    nominal_rotations : ndarray (P, 3, 3)
        Pose frames' axes in the primary frame (columns).
    nominal_positions : ndarray (P, 3)
        Their origins in the primary frame (m).
    nominal_quaternions : ndarray (P, 4)
        The rotations as quaternions ``[x, y, z, w]``, ``w >= 0``.
    interface_names : tuple of str
        Children whose interface load is recovered.
    module_maps : ndarray (modules, 6, n)
        :math:`J_i` of each module (its frame's small motion).
    mount_maps : ndarray (appendages, 6, n)
        :math:`X_j J_p` of each appendage mount.

    """

    wrench_names: tuple
    wrench_maps: np.ndarray
    pose_names: tuple
    pose_maps: np.ndarray
    nominal_rotations: np.ndarray
    nominal_positions: np.ndarray
    nominal_quaternions: np.ndarray
    interface_names: tuple
    module_maps: np.ndarray
    mount_maps: np.ndarray
    _index: dict = field(default_factory=dict, repr=False, compare=False)

    def wrench_index(self, name):
        """Return the index of wrench frame ``name``, or None if there is none."""
        try:
            return self._index.get(name)
        except TypeError:       # an unhashable "name"
            return None

    def relative_pose_maps(self):
        """Return the pose maps relative to the primary's body: :math:`J_F (I - E_0 E_0^T)`."""
        rel = self.pose_maps.copy()
        rel[:, :, :6] = 0.0
        return rel


def station_frames(station, system):
    """
    Return the :class:`StationFrames` of a station.

    Parameters
    ----------
    station : Station
        A validated model.
    system : System
        Its assembly (:func:`~discus_ros.core.modes.assembly.assemble`).

    Returns
    -------
    StationFrames

    """
    n = system.dof
    mods = np.array([system.kinematic_map[6 * i:6 * i + 6].toarray()
                     for i in range(system.n_modules)]).reshape(-1, 6, n)
    index = {m.name: i for i, m in enumerate(station.modules)}
    wrench_names = [m.name for m in station.modules]
    wrench_maps = list(mods)
    pose_names = list(wrench_names)
    pose_maps = list(mods)
    poses = [system.module_pose(i) for i in range(system.n_modules)]
    mounts, nodes, mount_maps = [], [], []
    for j, a in enumerate(station.appendages):
        p = system.appendage_parent[j]
        x = system.mount_transform[j] @ mods[p]
        mount_maps.append(x)
        rot, pos = system.appendage_pose(j)
        mounts.append((a.name, x, (rot, pos)))
        cols = system.components[system.n_modules + j].dofs
        for nd in a.nodes:
            jn = motion_transform(np.eye(3), nd.position) @ x
            jn[:, cols] += nd.shapes.T
            nodes.append((f'{a.name}/{nd.name}', jn, (rot, pos + rot @ nd.position)))
    for name, jn, _ in nodes:
        wrench_names.append(name)
        wrench_maps.append(jn)
    for lp in station.load_points:
        wrench_names.append(lp.name)
        wrench_maps.append(motion_transform(lp.rotation, lp.position) @ mods[index[lp.parent]])
    for name, jmap, pose in mounts + nodes:
        pose_names.append(name)
        pose_maps.append(jmap)
        poses.append(pose)
    rotations = np.array([r for r, _ in poses]).reshape(-1, 3, 3)
    return StationFrames(
        wrench_names=tuple(wrench_names),
        wrench_maps=np.array(wrench_maps).reshape(len(wrench_names), 6, n),
        pose_names=tuple(pose_names),
        pose_maps=np.array(pose_maps).reshape(len(pose_names), 6, n),
        nominal_rotations=rotations,
        nominal_positions=np.array([p for _, p in poses]).reshape(-1, 3),
        nominal_quaternions=np.array([matrix_to_quaternion(r) for r in rotations]
                                     ).reshape(-1, 4),
        interface_names=tuple([m.name for m in station.modules[1:]]
                              + [a.name for a in station.appendages]),
        module_maps=mods,
        mount_maps=np.array(mount_maps).reshape(-1, 6, n),
        _index={name: f for f, name in enumerate(wrench_names)})
