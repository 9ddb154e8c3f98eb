r"""
One run of a campaign: disperse the model, solve its frequencies, run the case's scenario.

Run *i* (:mod:`~discus_ros.campaign.sampling` for its seed and factors):

1. the scale factors are applied to the model data by
   :func:`~discus_ros.core.model.parameters.apply_parameters` (the model of ``discus calibrate``'s
   parameters) and the model rebuilt (:func:`~discus_ros.core.model.model_from_dict`); with no
   dispersions the model as read is used;
2. the lowest ``record.frequencies`` elastic frequencies of that model as read (nothing docked,
   the initial angles) by :func:`~discus_ros.core.modes.solve_modes`, then the same modes
   tracked against the nominal ones (:func:`~discus_ros.campaign.stats.tracked_modes`);
3. the case's scenario from rest by :func:`~discus_ros.core.scenario.run_scenario` with the
   campaign's duration, step and model options (the same call as ``discus simulate
   --scenario``, so a run without dispersion reproduces it exactly): the peak magnitude of
   each interface load component over every step and the time it was first reached; with
   ``record.pose_deflections``, the largest deflection of each frame from its nominal pose on
   the output grid (translation :math:`|\Delta p|` in m and rotation angle
   :math:`2\,\mathrm{atan2}(|v|, |w|)` of the relative quaternion
   :math:`q_0^{-1} q = (v, w)` in rad, the poses relative to the primary module's body);
   with ``record.internal_loads``, the peak magnitude of each appendage internal load named
   there over every step (and its time, with ``peak_times``);
4. with ``record.random``, the RMS and worst-band margin of outputs to input PSDs on the
   dispersed model as read (:mod:`~discus_ros.campaign.vibration`).

A row holds the values in the order of
:func:`~discus_ros.campaign.table.table_columns` (None where a quantity does not exist: an
interface of a vehicle that this case never docks). The runs use one BLAS thread (the same
arithmetic in every process, so a table does not depend on where its runs ran): every BLAS and
OpenMP library loaded is limited to one thread for the call of :func:`run_batch` and restored
after it. The libraries are looked for once per process (about 10-30 ms, a tenth of a run) and
again only when modules were imported since.
"""

import sys

import numpy as np

from .sampling import run_seed, sample_factors
from .stats import tracked_modes
from ..core.errors import DiscusError, InputError


def dispersed_station(campaign, factors):
    """Return the campaign's model with the scale factors ``factors`` applied."""
    if not campaign.parameters:
        return campaign.station
    from ..core.model import apply_parameters, model_from_dict
    for par, s in zip(campaign.parameters, factors):
        if not s > 0.0:
            raise InputError(f'{par.name}: sampled scale factor {s:g} is not > 0')
    station = campaign.station
    data = apply_parameters(station.raw, station, campaign.parameters, factors)
    return model_from_dict(data, station.source)


def run_one(campaign, run):
    """
    Run run ``run`` of ``campaign``; return its row (a list in the table's column order).

    Raises
    ------
    DiscusError
        The dispersed model is invalid or a solve failed; the message names the run.

    """
    case = campaign.cases[campaign.case_of(run)]
    seed = run_seed(campaign.seed, run)
    factors = sample_factors(campaign.dispersions, seed)
    row = [run, case.name, seed] + factors
    try:
        station = dispersed_station(campaign, factors)
        row += _quantities(campaign, case, station)
        if campaign.record.random is not None:
            from .vibration import random_quantities
            row += random_quantities(campaign.record.random, station, campaign.model_options)
    except DiscusError as exc:
        raise type(exc)(f'run {run} (case {case.name}, seed {seed}): {exc}') from None
    return row


def _quantities(campaign, case, station):
    from ..core.modes import solve_modes
    from ..core.scenario import run_scenario

    record = campaign.record
    out = []
    if record.frequencies:
        modes = solve_modes(station, count=record.frequencies)
        freqs = modes.frequencies_hz
        out += [float(f) for f in freqs] + [None] * (record.frequencies - len(freqs))
        out += tracked_modes(campaign, modes)
    if not record.interface_loads and not record.pose_deflections and \
            not record.internal_loads:
        return out
    sink = _Deflections(record.pose_deflections) if record.pose_deflections else None
    with np.errstate(over='ignore', invalid='ignore'):
        result = run_scenario(station, case.scenario, campaign.duration, campaign.dt,
                              campaign.model_options, campaign.articulation_step, sink=sink,
                              poses=sink is not None)
    unhealthy = result.simulator.health()
    if unhealthy:
        raise InputError(f'the response overflowed ({unhealthy})')
    if record.interface_loads:
        peaks, times = [], []
        for child in campaign.interfaces:
            if child in result.load_peaks:
                pk, tm = result.load_peaks[child]
                peaks += [float(v) for v in pk]
                times += [float(v) for v in tm]
            else:
                peaks += [None] * 6
                times += [None] * 6
        out += peaks + (times if record.peak_times else [])
    if sink is not None:
        for frame in record.pose_deflections:
            out += sink.peaks.get(frame, [None, None])
    if record.internal_loads:
        found = [result.internal_load_peaks.get(n) for n in record.internal_loads]
        out += [None if f is None else float(f[0]) for f in found]
        if record.peak_times:
            out += [None if f is None else float(f[1]) for f in found]
    return out


class _Deflections:
    """A scenario sink keeping each frame's largest deflection from its nominal pose."""

    def __init__(self, frames):
        self.frames = list(frames)
        self.peaks = {}
        self._index = {}

    def __call__(self, model, rec):
        key = tuple(model.pose_names)
        if key not in self._index:
            self._index[key] = [(f, key.index(f)) for f in self.frames if f in key]
        for frame, k in self._index[key]:
            moved = np.linalg.norm(rec.positions[:, k] - model.nominal_positions[k], axis=-1)
            angle = _angles(model.nominal_quaternions[k], rec.quaternions[:, k])
            old = self.peaks.get(frame, [0.0, 0.0])
            self.peaks[frame] = [max(old[0], float(moved.max(initial=0.0))),
                                 max(old[1], float(angle.max(initial=0.0)))]


def _angles(q0, q):
    """Return the rotation angles (rad) from the unit quaternion ``q0`` to each of ``q``."""
    # q0^-1 q for [x, y, z, w] quaternions: w = q0 . q, v = w0 v - w v0 - v0 x v.
    w = q @ q0
    v = q0[3] * q[:, :3] - q[:, 3:] * q0[:3] - np.cross(q0[:3], q[:, :3])
    return 2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))


def run_batch(campaign, runs):
    """Run the runs ``runs`` (a sequence of run numbers); return their rows, in order."""
    with _one_thread():
        return [run_one(campaign, run) for run in runs]


#: The thread-pool controller of this process and the number of modules when it was made.
_POOLS = {'controller': None, 'modules': -1}


def _one_thread():
    """Return a context limiting every BLAS and OpenMP library loaded to one thread."""
    from threadpoolctl import ThreadpoolController
    # The libraries a run uses are loaded with these modules: import them before looking.
    from ..core.modes import solve  # noqa: F401 (scipy.linalg, scipy.sparse)
    from ..core.scenario import run  # noqa: F401
    if _POOLS['modules'] != len(sys.modules):
        _POOLS['controller'] = ThreadpoolController()
        _POOLS['modules'] = len(sys.modules)
    return _POOLS['controller'].limit(limits=1)
