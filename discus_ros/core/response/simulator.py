r"""
The simulator of a forced modal response: a state stepped exactly, runs vectorised over time.

:class:`ResponseSimulator` holds the modal state of a
:class:`~discus_ros.core.response.ResponseModel` (whose module docstring has the
equations, frames and conventions) and steps it with the exact zero-order-hold
discretisation of each mode (:mod:`discus_ros.core.response.discretisation`);
:meth:`ResponseSimulator.run` integrates a run of constant wrenches vectorised over
time and returns a :class:`RunResult` (outputs every ``every`` steps, peaks over every
step). Both are in the face of :mod:`discus_ros.core.response`.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .discretisation import step_table, StepCache
from ..errors import InputError
from ..frames import small_rotation_quaternions

__all__ = ['ResponseSimulator', 'RunResult', 'STATE_LIMIT']

_IDENTITY_QUATERNION = np.array([[0.0, 0.0, 0.0, 1.0]])
#: A modal coordinate or output beyond this is not a physical state (products with omega^2
#: and the recovery maps would overflow): the state is reported unhealthy.
STATE_LIMIT = 1.0e100


@dataclass(frozen=True)
class RunResult:
    """
    What :meth:`ResponseSimulator.run` recorded.

    Samples are taken every ``every`` steps (at ``every * dt``, ``2 every * dt``, ...);
    the peaks are over every step of the run.

    Attributes
    ----------
    times : ndarray (L,)
        Sample times (s).
    interface_loads : ndarray (L, C, 6)
        Interface loads (N, N m), children in ``interface_names`` order.
    positions : ndarray (L, P, 3) or None
        Pose positions (m, primary axes), ``pose_names`` order (None: not recorded).
    quaternions : ndarray (L, P, 4) or None
        Pose orientations ``[x, y, z, w]``.
    rigid_positions : ndarray (L, 3) or None
        :meth:`ResponseSimulator.rigid_body` position at the samples.
    rigid_quaternions : ndarray (L, 4) or None
        Its orientation.
    load_peaks : ndarray (C, 6)
        Largest magnitude of each load component over the run.
    load_peak_times : ndarray (C, 6)
        The time of each peak (s; the first time it was reached).
    interface_names, pose_names : tuple of str
        Row names.
    modal_states : ndarray (L, 2 (n0 + k)) or None
        The modal state at the samples, in the layout of
        :attr:`ResponseSimulator.modal_state` (with ``poses``).
    internal_loads : ndarray (L, I)
        The appendages' internal loads (N, N m or Pa), ``internal_load_names`` order.
    internal_load_peaks, internal_load_peak_times : ndarray (I,)
        Their largest magnitudes over every step of the run, and when.
    internal_load_names : tuple of str
        ``'<appendage>.<load>'`` (:attr:`ResponseModel.internal_load_names`).

    """

    times: np.ndarray
    interface_loads: np.ndarray
    positions: Optional[np.ndarray]
    quaternions: Optional[np.ndarray]
    rigid_positions: Optional[np.ndarray]
    rigid_quaternions: Optional[np.ndarray]
    load_peaks: np.ndarray
    load_peak_times: np.ndarray
    interface_names: tuple
    pose_names: tuple
    modal_states: Optional[np.ndarray] = None
    internal_loads: Optional[np.ndarray] = None
    internal_load_peaks: Optional[np.ndarray] = None
    internal_load_peak_times: Optional[np.ndarray] = None
    internal_load_names: tuple = ()


class ResponseSimulator:
    """
    State of a forced response and its exact stepping.

    Parameters
    ----------
    model : ResponseModel
        The precomputed model; the simulator starts at rest.

    """

    def __init__(self, model):
        self.model = model
        self._steps = StepCache(model.omega_rad_s, model.damping)
        self._n = model.n_modal
        self._feed = np.zeros(model.input_maps.shape[1])
        self._x = np.zeros(self._n)
        self._v = np.zeros(self._n)
        self.time = 0.0
        self._out = None

    def reset(self):
        """Put the station at rest at time 0 with no wrench."""
        self._x[:] = 0.0
        self._v[:] = 0.0
        self._feed = np.zeros_like(self._feed)
        self.time = 0.0
        self._out = None

    @property
    def modal_state(self):
        """Return [rigid q (n0), rigid q_dot (n0), elastic eta (k), eta_dot (k)] (copy)."""
        n0 = self.model.rigid_body_modes
        x, v = self._x, self._v
        return np.concatenate([x[:n0], v[:n0], x[n0:], v[n0:]])

    def set_modal_state(self, state):
        """Set the modal state (the layout of :attr:`modal_state`); keeps the held wrenches."""
        n0 = self.model.rigid_body_modes
        k = self.model.mode_count
        s = np.asarray(state, dtype=float)
        if s.shape != (2 * (n0 + k),) or not np.all(np.isfinite(s)):
            raise InputError(f'modal state: expected {2 * (n0 + k)} finite numbers')
        self._x = np.concatenate([s[:n0], s[2 * n0:2 * n0 + k]])
        self._v = np.concatenate([s[n0:2 * n0], s[2 * n0 + k:]])
        self._out = None

    def health(self):
        """
        Return None when the state is a physical one, else the reason it is not (one line).

        Unhealthy: a non-finite modal coordinate or output, or one beyond
        :data:`STATE_LIMIT` (the squares and map products would overflow). A
        caller that finds it unhealthy resets the simulator (the node does,
        with an ERROR on /diagnostics): a non-finite state never recovers.
        """
        # One pass each, no floating-point state changes: this runs at every output
        # (1 kHz), where Python-level overhead is most of its cost. abs().max() of a
        # vector with a NaN is NaN, without a warning.
        for name, vec in (('modal state', self._x), ('modal velocity', self._v),
                          ('outputs', self._outputs())):
            big = abs(vec).max() if vec.size else 0.0
            if not big <= STATE_LIMIT:      # NaN too
                return f'{name} beyond {STATE_LIMIT:g}' if big < np.inf else \
                    f'{name} not finite'
        return None

    def modal_coordinates(self):
        """Return (x, v): modal displacements and velocities in the basis order (copies)."""
        return self._x.copy(), self._v.copy()

    def reconfigure(self, model, x, v):
        """
        Continue on another model (a new configuration) from the modal state ``(x, v)``.

        The time is kept; the held input is cleared (the caller sets the wrenches acting
        in the new configuration). :func:`discus_ros.core.response.configuration.carry_state`
        gives ``(x, v)`` from the physical state.
        """
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        if x.shape != (model.n_modal,) or v.shape != (model.n_modal,):
            raise InputError(f'reconfigure: expected {model.n_modal} modal coordinates, got '
                             f'{x.shape} and {v.shape}')
        self.model = model
        self._steps = StepCache(model.omega_rad_s, model.damping)
        self._n = model.n_modal
        self._feed = np.zeros(model.input_maps.shape[1])
        self._x, self._v = x.copy(), v.copy()
        self._out = None

    def prepare_model(self, model):
        """Do ahead the work of continuing on ``model`` (any thread): none for the open loop."""

    def coordinates(self, drift=False):
        """
        Return the paper's generalised coordinates q = Phi x of the retained modes (n,).

        Parameters
        ----------
        drift : bool
            Include the free-body drift (the first six rigid-body modes).
            By default it is left out, as in the poses: q is then the elastic
            deformation (mechanism modes, if any, included). The static part of
            truncated modes (residual correction) is not included.

        Returns
        -------
        ndarray (n,)

        """
        shapes = self.model.basis
        if drift:
            return shapes @ self._x
        n6 = min(6, self.model.rigid_body_modes)
        return shapes[:, n6:] @ self._x[n6:]

    # ------------------------------------------------------------------ stepping

    def set_wrenches(self, wrenches=None):
        """
        Set the wrenches acting now, without advancing (their feed-through shows in outputs).

        :meth:`step` holds its wrenches over the step and leaves them acting at
        its end; a caller whose input changes exactly at the current time sets
        the new value here, so that the outputs at this instant are
        ``C x + D u`` with the new ``u``. The state is unchanged.

        Raises
        ------
        InputError
            Unknown frame or not 6 finite numbers; nothing is changed.

        """
        self.hold_input(self.model.input_vector(self.model.wrenches(wrenches)))

    @property
    def held_input(self):
        """Return the input vector acting now (:meth:`hold_input`, or the last step's)."""
        return self._feed

    def hold_input(self, u):
        """
        Set the input acting now, without advancing: see :meth:`set_wrenches`.

        ``u`` is an input vector of :meth:`ResponseModel.input_vector` (not checked).
        """
        self._feed = u
        self._out = None

    def step(self, dt, wrenches=None):
        """
        Advance by ``dt`` seconds with ``wrenches`` held constant over the step.

        Parameters
        ----------
        dt : float
            Step (s), finite and > 0; may differ from call to call.
        wrenches : dict, optional
            Frame name -> ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m) in that frame's
            axes. Frames not named carry no wrench.

        Raises
        ------
        InputError
            Unknown frame, not 6 finite numbers, or a bad ``dt``; the state is
            then unchanged.

        """
        h = checked_dt(dt)
        self.step_input(h, self.model.input_vector(self.model.wrenches(wrenches)))

    def step_input(self, dt, u):
        """
        Advance by ``dt`` seconds with the input vector ``u`` held over the step.

        The per-period path of a caller that has already checked its wrenches
        (:meth:`ResponseModel.input_vector`); ``dt`` is not checked either.
        """
        c_y, c_v, c_u = self._steps(dt)
        new = c_y * self._x
        new += c_v * self._v
        new += c_u * u[:self._n]
        self._x, self._v = new
        self._feed = u
        self.time += dt
        self._out = None

    # ------------------------------------------------------------------ outputs

    def _outputs(self):
        if self._out is None:
            self._out = self.model.recovery.apply(self._x, self._v, self._feed[self._n:])
        return self._out

    def interface_load_array(self):
        """Return the interface loads as an array (children, 6), order of interface_names."""
        return self._outputs()[:self.model.n_load_rows].reshape(-1, 6)

    def pose_arrays(self):
        """Return (positions (P, 3), quaternions (P, 4)) in the order of pose_names."""
        return _poses(self.model, self._outputs())

    def internal_load_array(self):
        """Return the appendages' internal loads (I,), order of internal_load_names."""
        start = self.model.internal_start
        return self._outputs()[start:start + self.model.n_internal_rows]

    def internal_loads(self):
        """Return dict ``'<appendage>.<load>'`` -> internal load (N, N m or Pa)."""
        return dict(zip(self.model.internal_load_names, self.internal_load_array()))

    def interface_loads(self):
        """Return dict child -> (6,) wrench the parent exerts on it (interface, child axes)."""
        return dict(zip(self.model.interface_names, self.interface_load_array()))

    def poses(self):
        """Return dict frame -> (position (3,), quaternion xyzw (4,)), see ``pose_reference``."""
        pos, quat = self.pose_arrays()
        return dict(zip(self.model.pose_names, zip(pos, quat)))

    def rigid_body(self):
        """
        Return (position (3,), quaternion xyzw (4,)) of the primary's motion.

        With ``pose_reference='primary'``: the primary module's whole motion
        (drift and elastic motion), so that a frame's inertial pose is this
        pose composed with the frame's pose. With ``'mean_axes'``: the drift
        along the 6 rigid-body modes.
        """
        return _rigid(self.model, self._outputs())

    # ------------------------------------------------------------------ batch runs

    def run(self, dt, steps, wrenches=None, every=1, poses=True, chunk=256, sink=None):
        """
        Advance ``steps`` steps of ``dt`` under constant wrenches, vectorised over time.

        The result equals ``steps`` calls of :meth:`step` (the discretisation is
        exact, so the state after step *j* is the exact response at ``j * dt``).

        Parameters
        ----------
        dt : float
            Step (s), > 0.
        steps : int
            Number of steps.
        wrenches : dict, optional
            Held over the whole run.
        every : int
            Record every ``every``-th step (the peaks are over every step).
        poses : bool
            Recover the poses and the rigid body at the samples too.
        chunk : int
            Steps computed at once (small enough for the arrays to stay in cache).
        sink : callable, optional
            Called with a :class:`RunResult` per chunk of samples (to stream a
            long run); the returned result then holds the peaks and no samples.

        Returns
        -------
        RunResult

        """
        h = checked_dt(dt)
        steps = int(steps)
        every = max(1, int(every))
        chunk = max(1, int(chunk))
        m = self.model
        u = m.input_vector(m.wrenches(wrenches))
        n, n_loads = self._n, m.n_load_rows
        loads_rec = m.recovery.select(0, n_loads).without_acceleration()
        # The poses and the rigid body (the internal loads, after them, are InternalPeaks').
        rest_rec = m.recovery.select(n_loads, m.internal_start).without_acceleration()
        feed_loads, feed_rest = u[n:n + n_loads], u[n + n_loads:n + m.internal_start]
        peaks = np.zeros(n_loads)
        peak_times = np.zeros(n_loads)
        internal = InternalPeaks(m, u[n:])
        kept = []
        t0 = self.time
        length = min(chunk, max(steps, 1))
        a11, a12, a21, a22, g1, g2 = step_table(m.omega_rad_s, m.damping, h, length)
        g1 = g1 * u[:n]             # the input is constant over the run
        g2 = g2 * u[:n]
        done = 0
        while done < steps:
            count = min(length, steps - done)
            x, v = self._x, self._v
            xs = a11[:count] * x
            xs += a12[:count] * v
            xs += g1[:count]
            vs = a21[:count] * x
            vs += a22[:count] * v
            vs += g2[:count]
            index = np.arange(done + 1, done + count + 1)
            times = t0 + h * index
            loads = loads_rec.apply(xs, vs, feed_loads)
            track_peaks(loads, times, peaks, peak_times)
            values = internal.track(xs, vs, times)
            pick = index % every == 0
            if pick.any():
                rec = chunk_result(m, times[pick], loads[pick],
                                   rest_rec.apply(xs[pick], vs[pick], feed_rest) if poses
                                   else None,
                                   (xs[pick], vs[pick]) if poses else None, values[pick])
                if sink is not None:
                    sink(rec)
                else:
                    kept.append(rec)
            self._x, self._v = xs[-1].copy(), vs[-1].copy()
            done += count
        self.time = t0 + h * steps
        self._feed = u
        self._out = None
        return joined_result(m, kept, peaks, peak_times, poses, internal)


def track_peaks(values, times, peaks, peak_times):
    """Raise ``peaks`` (rows,) to the magnitudes of ``values`` (count, rows) at ``times``."""
    if values.shape[-1] == 0 or len(values) == 0:
        return
    mag = np.abs(values)
    best = np.argmax(mag, axis=0)
    top = mag[best, np.arange(mag.shape[1])]
    better = top > peaks
    peaks[better] = top[better]
    peak_times[better] = times[best[better]]


class InternalPeaks:
    """
    The internal loads of a batch run: their values at every step and their peaks.

    ``feed`` is the outputs' part of an input vector (``u[N:]``, or per step); the rows are
    the model's last ``n_internal_rows`` (:mod:`discus_ros.core.response.recovery`).
    """

    def __init__(self, model, feed=None):
        count, start = model.n_internal_rows, model.internal_start
        self.start, self.stop = start, start + count
        self.recovery = (model.recovery.select(start, start + count).without_acceleration()
                         if count else None)
        self.feed = None if feed is None else feed[start:start + count]
        self.peaks = np.zeros(count)
        self.peak_times = np.zeros(count)

    def track(self, xs, vs, times, feeds=None):
        """Return the internal loads (count, I) of the states; raise the peaks."""
        if self.recovery is None:
            return np.zeros((len(times), 0))
        feed = self.feed if feeds is None else feeds[:, self.start:self.stop]
        values = self.recovery.apply(xs, vs, feed)
        track_peaks(values, times, self.peaks, self.peak_times)
        return values


def _poses(model, out):
    """Return (positions, quaternions) (..., P, 3/4) from output rows (..., rows)."""
    start = model.n_load_rows
    d = out[..., start:start + model.n_pose_rows].reshape(out.shape[:-1] + (-1, 6))
    return (model.nominal_positions + d[..., :3],
            small_rotation_quaternions(model.nominal_quaternions, d[..., 3:],
                                       model.quaternion_left))


def _rigid(model, out):
    """Return (position, quaternion) (..., 3/4) of the rigid-body rows of the outputs."""
    start = model.n_load_rows + model.n_pose_rows
    d = out[..., start:start + 6]
    quat = small_rotation_quaternions(_IDENTITY_QUATERNION, d[..., None, 3:])[..., 0, :]
    return d[..., :3].copy(), quat


def chunk_result(model, times, loads, rest, states=None, internal=None):
    """
    Return the samples of one chunk as a RunResult.

    ``rest``: the pose and rigid rows, or None; ``states``: (x, v) of the samples, or None;
    ``internal``: the internal loads (samples, I), or None (none).
    """
    names = (tuple(model.interface_names), tuple(model.pose_names))
    pos = quat = rpos = rquat = modal = None
    if rest is not None:
        full = np.concatenate([loads, rest], axis=1)
        pos, quat = _poses(model, full)
        rpos, rquat = _rigid(model, full)
    if states is not None:
        n0 = model.rigid_body_modes
        x, v = states
        modal = np.concatenate([x[:, :n0], v[:, :n0], x[:, n0:], v[:, n0:]], axis=1)
    if internal is None:
        internal = np.zeros((len(times), model.n_internal_rows))
    return RunResult(times, loads.reshape(len(times), -1, 6), pos, quat, rpos, rquat,
                     None, None, *names, modal_states=modal, internal_loads=internal,
                     internal_load_names=tuple(model.internal_load_names))


def joined_result(model, parts, peaks, peak_times, poses, internal=None):
    """
    Return one :class:`RunResult` from the chunks kept and the peaks.

    ``internal``: the run's :class:`InternalPeaks`, or None.
    """
    def cat(attr, shape):
        if not poses and attr not in ('times', 'interface_loads', 'internal_loads'):
            return None
        if not parts:
            return np.zeros(shape)
        return np.concatenate([getattr(p, attr) for p in parts])

    c, p = len(model.interface_names), len(model.pose_names)
    return RunResult(cat('times', (0,)), cat('interface_loads', (0, c, 6)),
                     cat('positions', (0, p, 3)), cat('quaternions', (0, p, 4)),
                     cat('rigid_positions', (0, 3)), cat('rigid_quaternions', (0, 4)),
                     peaks.reshape(-1, 6), peak_times.reshape(-1, 6),
                     tuple(model.interface_names), tuple(model.pose_names),
                     modal_states=cat('modal_states', (0, 2 * model.n_modal)),
                     internal_loads=cat('internal_loads', (0, model.n_internal_rows)),
                     internal_load_peaks=(internal.peaks if internal is not None
                                          else np.zeros(model.n_internal_rows)),
                     internal_load_peak_times=(internal.peak_times if internal is not None
                                               else np.zeros(model.n_internal_rows)),
                     internal_load_names=tuple(model.internal_load_names))


def checked_dt(dt):
    """Return the step ``dt`` (s) as a float (InputError: not a finite number > 0)."""
    try:
        h = float(dt)
    except (TypeError, ValueError):
        raise InputError(f'step: dt must be a number of seconds, got {dt!r}') from None
    if not math.isfinite(h) or h <= 0.0:
        raise InputError(f'step: dt must be a finite number > 0 s, got {dt!r}')
    return h
