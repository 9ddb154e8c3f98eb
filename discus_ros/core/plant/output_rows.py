"""
The plant's outputs as rows of the response model's recovery (:mod:`.state_space` uses them).

:func:`output_rows` turns output specs (:mod:`.signals`) into recovery rows and the map that
adds the reference's rigid-body motion to the inertial pose kinds (:math:`T_F`, the
:mod:`.state_space` docstring); :func:`dense_rows` reads those rows' displacement, velocity and
acceleration maps out of the recovery's blocks; :func:`input_feedthrough` is an output's
direct part from an input vector (what the control loops add); :func:`output_units` the SI
unit of each output.
"""

import numpy as np

from .signals import OUTPUT_KINDS, parse_output
from ..errors import InputError
from ..frames import skew


def output_units(rm, names):
    """Return the SI unit of each output signal name of a plant of ``rm``."""
    from .signals import signal_unit
    units = dict(zip(rm.internal_load_names, rm.internal_load_units))
    return tuple(signal_unit(n, units) for n in names)


def input_feedthrough(rm, outputs, rigid_body=True):
    r"""
    Return *F* (outputs, N + rows): the outputs' direct part from an input vector.

    For any wrenches *w* acting together, ``F @ rm.input_vector(w)`` is the direct
    part :math:`D w` of the outputs ``outputs`` (the *D* of :func:`plant` for the
    inputs at those frames): for loads and poses the feed-through rows of the
    input vector (inertial poses: with the reference's rows carried to the frame),
    for accelerations the pose rows applied to the modal forces, for velocities none.

    Parameters
    ----------
    rm : ResponseModel
        The response model (its input vectors).
    outputs : iterable of str or tuple
        Output specs, as for :func:`plant`.
    rigid_body : bool
        Inertial poses (True, as :func:`plant` with the rigid-body modes kept).

    """
    out_specs = [parse_output(s) for s in listed_specs(outputs, 'outputs')]
    rows, post, kinds, _ = output_rows(rm, out_specs, rigid_body)
    n = rm.n_modal
    width = n + rm.recovery.rows
    f = np.zeros((len(rows), width))
    picked = np.concatenate([rows, rigid_rows(rm)]) + n
    np.add.at(f, (slice(None), picked), post)
    cy, cv, ca = dense_rows(rm.recovery, rows)
    cy, ca = (post @ np.vstack([m, r]) for m, r in
              zip((cy, ca), dense_rows(rm.recovery, rigid_rows(rm))[::2]))
    for kind, sl in kinds:
        if kind == 'velocity':
            f[sl] = 0.0
        elif kind == 'acceleration':
            f[sl] = 0.0
            f[sl, :n] = cy[sl] - ca[sl] * rm.omega_squared
    return f


def listed_specs(specs, what):
    """Return signal specs as a non-empty list (one spec may be given alone)."""
    if isinstance(specs, (str, tuple)):
        specs = [specs]
    specs = list(specs)
    if not specs:
        raise InputError(f'plant: no {what}')
    return specs


def rigid_rows(rm):
    """Return the recovery rows of the reference's own motion (``rigid_body()``)."""
    start = rm.n_load_rows + rm.n_pose_rows
    return np.arange(start, start + 6)


def output_rows(rm, specs, inertial):
    """
    Return the recovery rows, the map ``post`` and the kinds of the outputs.

    ``post`` (outputs, rows + 6) combines the selected recovery rows and the 6
    rigid-body rows: identity on the rows, plus :math:`T_F` on the rigid rows
    for the inertial pose kinds.
    """
    rows, names, kinds, carry = [], [], [], []
    for kind, name, comps in specs:
        start = len(rows)
        if kind == 'load':
            try:
                child = rm.interface_names.index(name)
            except ValueError:
                raise InputError(f'output load:{name}: unknown interface child (children: '
                                 + ', '.join(rm.interface_names) + ')') from None
            base = 6 * child
            transport = None
        elif kind == 'internal':
            try:
                base = rm.internal_start + rm.internal_load_names.index(name)
            except ValueError:
                known = ', '.join(rm.internal_load_names[:8]) + (
                    ', ...' if len(rm.internal_load_names) > 8 else '')
                known = known or 'none: no appendage has a load recovery matrix'
                raise InputError(f'output internal:{name}: unknown internal load (internal '
                                 f'loads: {known})') from None
            transport = None
        else:
            try:
                p = rm.pose_names.index(name)
            except ValueError:
                raise InputError(f'output {kind}:{name}: unknown pose frame (frames: '
                                 + ', '.join(rm.pose_names) + ')') from None
            base = rm.n_load_rows + 6 * p
            transport = transport_map(rm.nominal_positions[p], rm.nominal_rotations[p])
        for c in comps:
            rows.append(base + c)
            names.append(f'{kind}:{name}.{OUTPUT_KINDS[kind][c]}')
            carry.append(None if transport is None or not inertial else transport[c])
        kinds.append((kind, slice(start, len(rows))))
    post = np.zeros((len(rows), len(rows) + 6))
    post[:, :len(rows)] = np.eye(len(rows))
    for r, t in enumerate(carry):
        if t is not None:
            post[r, len(rows):] = t
    return np.array(rows, dtype=int), post, kinds, names


def transport_map(position, rotation):
    r"""Return :math:`T_F`: a small motion at the reference carried to frame F (state_space)."""
    t = np.zeros((6, 6))
    t[:3, :3] = np.eye(3)
    t[:3, 3:] = -skew(position)
    t[3:, 3:] = np.asarray(rotation).T
    return t


def dense_rows(recovery, rows):
    """Return the dense (C_y, C_v, C_a) of recovery rows ``rows`` (float64, len(rows) x N)."""
    n = len(recovery.omega_squared)
    rows, back = np.unique(rows, return_inverse=True)        # an output row may repeat
    out = {s: np.zeros((len(rows), n)) for s in ('displacement', 'velocity', 'acceleration')}
    where = np.full(recovery.rows, -1)
    where[rows] = np.arange(len(rows))
    for b in recovery.blocks:
        block_rows = np.arange(recovery.rows)[b.rows]
        at = where[block_rows]
        pick = at >= 0
        if not pick.any():
            continue
        if b.source == 'coordinates':
            mat = b.post[pick].astype(float) @ b.matrix.astype(float)
            target = out['displacement']
        else:
            mat = b.matrix[pick].astype(float)
            target = out[b.source]
        target[at[pick]] += mat
    return out['displacement'][back], out['velocity'][back], out['acceleration'][back]
