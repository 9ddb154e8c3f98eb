r"""
A recorded run's deformation: the generalised coordinates fitted to its recorded poses.

A run written by ``discus simulate --csv``, ``--bag`` or ``--json`` (docs/response.md,
docs/recordings.md) holds, per sample, the pose (position and quaternion ``[x, y, z, w]``) of
the station's pose frames (module frames, appendage mounts ``<appendage>``, appendage nodes
``<appendage>/<node>``) in the primary module's frame, or in the mean axes
(``--pose-reference mean_axes``). It does not hold the generalised coordinates; they are
fitted here so that the replay draws the same bodies as the mode pictures
(:class:`~discus_ros.scene.Scene`).

Small-motion theory (:func:`~discus_ros.core.response.frame_maps.station_frames`): frame *f*, of
nominal axes :math:`R_f` and origin :math:`p_f`, with motion map :math:`J_f` (6 x n, its
displacement and rotation in its own axes), is recorded at

.. math:: p = p_f + R_f J_f^{(1..3)} q, \qquad R = R_f \exp([J_f^{(4..6)} q]_\times).

The observations of a sample are :math:`\Delta p = p - p_f` (primary axes) and the rotation
vector :math:`\theta` of :math:`R_f^T R` (the frame's axes); the coordinates are the
minimum-norm least-squares solution over every frame recorded and present in the model's
configuration (:func:`numpy.linalg.lstsq`). With every module frame recorded the module
motions are determined; an appendage's modal amplitudes are determined as far as its node
frames see them (a motion no recorded frame sees is not drawn: it could not be drawn from
the record either). In the primary reference the primary's pose is the identity, so its fitted
motion is zero; in the mean axes it moves, as recorded. The rigid-body drift of the run
(``rigid_*``) is not replayed: the view shows the deformation.

Sources:

* a ``.csv`` file: the ``<frame>.x .. <frame>.qw`` columns; a sample is used when every
  fitted frame has a value there (a vehicle's frames exist only while it is docked: give the
  view the run's configuration, ``--dock``, to see them);
* a bag (a directory): ``/module_poses`` (a PoseArray in the model's pose-frame order); a
  sample is used when it has as many poses as the configuration has pose frames;
* a ``.json`` document: its final ``poses``, one sample at its ``time``.
"""

from dataclasses import dataclass
import json
import os

import numpy as np

from ..core.errors import InputError
from ..core.response import station_frames

#: Largest number of samples a replay keeps (evenly spaced over the run).
MAX_SAMPLES = 100
_POSE = ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')


@dataclass(frozen=True)
class Replay:
    """
    The deformation of a recorded run, sample by sample.

    Attributes
    ----------
    source : str
        The file or bag read.
    times_s : ndarray (T,)
        Sample times (s).
    coordinates : ndarray (T, n)
        Fitted generalised coordinates (the scene's system).
    frames : tuple of str
        The recorded frames fitted.
    residual_m : float
        Largest distance between a recorded frame origin and the fitted one (m).
    samples_in_run : int
        Samples in the record usable for the configuration (before thinning).

    """

    source: str
    times_s: np.ndarray
    coordinates: np.ndarray
    frames: tuple
    residual_m: float
    samples_in_run: int


def _rotation_vectors(quats):
    """Return the rotation vectors (..., 3) of unit quaternions (..., 4) ``[x, y, z, w]``."""
    q = np.asarray(quats, dtype=float)
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    vec, w = q[..., :3], q[..., 3]
    norm = np.linalg.norm(vec, axis=-1)
    angle = 2.0 * np.arctan2(norm, w)
    with np.errstate(invalid='ignore', divide='ignore'):
        factor = np.where(norm > 1e-12, angle / np.where(norm > 0, norm, 1.0), 2.0)
    return vec * factor[..., None]


def _conjugate_product(base, quats):
    """Return ``conj(base) * quats`` (Hamilton, ``[x, y, z, w]``), base (P, 4), quats (T, P, 4)."""
    b = np.asarray(base, dtype=float)
    bx, by, bz, bw = -b[:, 0], -b[:, 1], -b[:, 2], b[:, 3]
    x, y, z, w = (quats[..., k] for k in range(4))
    return np.stack([bw * x + bx * w + by * z - bz * y,
                     bw * y - bx * z + by * w + bz * x,
                     bw * z + bx * y - by * x + bz * w,
                     bw * w - bx * x - by * y - bz * z], axis=-1)


def fit_coordinates(station, system, names, poses):
    """
    Return the coordinates (T, n) fitted to recorded poses, and the largest position misfit.

    Parameters
    ----------
    station, system : Station, System
        The configuration viewed.
    names : sequence of str
        Frames recorded (each in ``station_frames(...).pose_names``).
    poses : ndarray (T, F, 7)
        Their recorded poses per sample: position (m, 3) and quaternion ``[x, y, z, w]``.

    """
    frames = station_frames(station, system)
    index = [frames.pose_names.index(n) for n in names]
    maps = frames.pose_maps[index]                                      # F x 6 x n
    rot = frames.nominal_rotations[index]
    rows = np.concatenate([np.einsum('fij,fjn->fin', rot, maps[:, :3]), maps[:, 3:]],
                          axis=1).reshape(-1, system.dof)               # 6F x n
    poses = np.asarray(poses, dtype=float)
    dp = poses[..., :3] - frames.nominal_positions[index]
    quats = poses[..., 3:] / np.linalg.norm(poses[..., 3:], axis=-1, keepdims=True)
    theta = _rotation_vectors(_conjugate_product(frames.nominal_quaternions[index], quats))
    obs = np.concatenate([dp, theta], axis=2).reshape(len(poses), -1)  # T x 6F
    coords, *_ = np.linalg.lstsq(rows, obs.T, rcond=None)
    misfit = (rows @ coords).T.reshape(len(poses), len(index), 6)[..., :3] - dp
    residual = float(np.max(np.linalg.norm(misfit, axis=-1))) if misfit.size else 0.0
    return coords.T, residual


def _thin(count, limit):
    """Return the indices of at most ``limit`` of ``count`` samples, evenly spaced, last kept."""
    if count <= limit:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, limit)).astype(int))


def _from_csv(path, names):
    from ..history import read_csv
    history = read_csv(path)
    found = [n for n in names if all(f'{n}.{c}' in history.series for c in _POSE)]
    if not found:
        raise InputError(f"{path}: no pose columns of the model's frames (<frame>.x .. "
                         f'<frame>.qw for {", ".join(names[:3])}, ...): not a run of this '
                         'model')
    times = history.series[f'{found[0]}.x'][0]
    poses = np.stack([np.stack([history.series[f'{n}.{c}'][1] for c in _POSE], axis=-1)
                      for n in found], axis=1)
    keep = np.all(np.isfinite(poses), axis=(1, 2))
    return found, times[keep], poses[keep]


def _from_bag(path, names):
    from ..history import read_bag
    history = read_bag(path)
    width = 0
    while f'module_poses[{width}].x' in history.series:
        width += 1
    if width == 0:
        raise InputError(f'{path}: no /module_poses topic in the bag: nothing to replay')
    times = history.series['module_poses[0].x'][0]
    poses = np.stack([np.stack([history.series[f'module_poses[{k}].{c}'][1] for c in _POSE],
                               axis=-1) for k in range(width)], axis=1)
    counts = np.sum(np.all(np.isfinite(poses), axis=2), axis=1)
    keep = counts == len(names)
    if not np.any(keep):
        raise InputError(f'{path}: /module_poses has {", ".join(map(str, np.unique(counts)))} '
                         f"poses a sample, the model's configuration {len(names)} frames: "
                         'view the configuration of the run (--dock, --angle)')
    return list(names), times[keep], poses[keep][:, :len(names)]


def _from_json(path, names):
    try:
        with open(path, encoding='utf-8') as fh:
            doc = json.load(fh)
    except OSError as exc:
        raise InputError(f'{path}: cannot read: {exc.strerror or exc}') from None
    except ValueError as exc:
        raise InputError(f'{path}: not JSON: {exc}') from None
    poses = doc.get('poses') if isinstance(doc, dict) else None
    if not isinstance(poses, dict):
        raise InputError(f'{path}: not a discus simulate --json document (no poses)')
    found = [n for n in names if n in poses]
    if not found:
        raise InputError(f"{path}: poses: none of the model's frames ({', '.join(names[:3])}, "
                         '...): not a run of this model')
    try:
        time = float(doc.get('time', 0.0))
        values = np.array([[list(map(float, poses[n]['position']))
                            + list(map(float, poses[n]['orientation']))] for n in found])
    except (KeyError, TypeError, ValueError):
        raise InputError(f'{path}: poses: each frame needs position [3] and orientation '
                         '[4] numbers') from None
    if values.shape != (len(found), 1, 7) or not np.all(np.isfinite(values)):
        raise InputError(f'{path}: poses: each frame needs position [3] and orientation [4] '
                         'finite numbers')
    return found, np.array([time]), values.transpose(1, 0, 2)


def read_replay(path, scene, max_samples=MAX_SAMPLES):
    """
    Return the :class:`Replay` of a recorded run for ``scene``'s configuration.

    ``path``: a ``discus simulate --csv`` file, a bag directory or a ``--json`` document
    (module docstring). Raises InputError naming the file for anything else.
    """
    source = os.fspath(path)
    system = scene.system
    names = list(station_frames(system.station, system).pose_names)
    if os.path.isdir(source):
        found, times, poses = _from_bag(source, names)
    elif not os.path.exists(source):
        raise InputError(f'{source}: no such file or bag directory')
    elif source.lower().endswith('.json'):
        found, times, poses = _from_json(source, names)
    elif source.lower().endswith('.csv'):
        found, times, poses = _from_csv(source, names)
    else:
        raise InputError(f'{source}: --run takes a discus simulate --csv file (.csv), a '
                         '--json document (.json) or a --bag directory')
    if len(times) == 0:
        raise InputError(f'{source}: no sample with every pose of the configuration viewed '
                         '(view the configuration of the run: --dock, --angle)')
    norms = np.linalg.norm(poses[..., 3:], axis=-1)
    if not np.all(np.isfinite(poses)) or np.any(norms < 0.5):
        raise InputError(f'{source}: poses: non-finite numbers or non-unit quaternions')
    usable = len(times)
    keep = _thin(usable, max_samples)
    coords, residual = fit_coordinates(system.station, system, found, poses[keep])
    return Replay(source, np.asarray(times[keep], dtype=float), coords, tuple(found),
                  residual, usable)
