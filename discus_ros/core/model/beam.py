r"""
Beam idealisation of an appendage: cantilever modes from section properties.

An appendage given with a ``beam`` mapping (docs/model-format.md, "Beam
idealisation of an appendage") is a straight, uniform beam along the
appendage frame's x axis from the mount point (x = 0, clamped) to x = L,
optionally carrying a tip mass. :func:`expand_beam` turns it into the explicit
appendage fields: rigid mass properties about the mount, cantilever modes
(mass-normalised), participation factors, labels and recovery nodes.

Finite elements. ``elements`` equal elements, 6 DOF per node
``[u, v, w, rx, ry, rz]``: linear axial (EA) and torsion (GJ) elements, Hermite
cubic bending elements in the x-y plane (``EI_in_plane``, :math:`r_z = v'`)
and the x-z plane (``EI_out_of_plane``, :math:`r_y = -w'`), all with
consistent mass matrices, including the rotary inertia of the section
(:math:`\int y^2 dm` per length for :math:`r_z`, :math:`\int z^2 dm` for
:math:`r_y`, their sum for the twist). A stiffness that is not given makes
that deformation rigid (its DOF follow the mount). The four deformations do not
couple, so each one's eigenproblem on its free DOF is solved by itself with
``scipy.linalg.eigh``; a mode is of the deformation it comes from, and the
modes are ordered by frequency (a tie: axial, in-plane, out-of-plane, torsion).

Participation factors. With *R* the rigid-body influence matrix (a mount
motion ``[d; theta]`` moves the node at x by :math:`d + \theta \times x`),
the factors of mode *n* are :math:`L_n = \phi_n^T M R` (rows
:math:`[\int\phi\,dm, \int x\times\phi\,dm]`), and the rigid mass matrix is
:math:`R^T M R`. The shape functions reproduce rigid motion exactly, so these
are the exact integrals of the discretised beam, and the residual mass
:math:`R^T M R - \sum_n L_n^T L_n` is positive semi-definite.
"""

from functools import lru_cache
from types import SimpleNamespace

import numpy as np
import scipy.linalg as sla

from ..inputs import integer, number

#: Fields of the ``beam`` mapping.
BEAM_KEYS = {'length', 'mass_per_length', 'EI_out_of_plane', 'EI_in_plane', 'GJ', 'EA',
             'mass_moments_per_length', 'tip_mass', 'tip_inertia', 'elements', 'mode_count',
             'max_frequency_hz', 'damping_ratio', 'labels', 'nodes', 'frequency_scale'}
#: Deformation kinds and their default labels.
DEFAULT_LABELS = {'out_of_plane': 'Bending', 'in_plane': 'In-Plane Bending',
                  'torsion': 'Twisting', 'axial': 'Axial'}
#: Appendage fields that the beam computes (they may not be given beside it).
COMPUTED_KEYS = ('mass', 'center_of_mass', 'inertia', 'modes', 'nodes')

_STIFFNESS_FIELD = {'out_of_plane': 'EI_out_of_plane', 'in_plane': 'EI_in_plane',
                    'torsion': 'GJ', 'axial': 'EA'}
_KIND_ORDER = ('axial', 'in_plane', 'out_of_plane', 'torsion')
_MAX_ELEMENTS = 400


def expand_beam(data, error):
    """
    Return the appendage dict of a beam idealisation, with its modes computed.

    Parameters
    ----------
    data : dict
        Appendage data with a ``beam`` mapping (not modified).
    error : callable
        ``error(field, message)`` returns the ModelError to raise.

    Returns
    -------
    dict
        A new appendage dict without ``beam``, with ``mass``,
        ``center_of_mass``, ``inertia`` (about the mount, appendage frame),
        ``modes`` and ``nodes``; every other key of ``data`` is kept.

    """
    beam = data['beam']
    if not isinstance(beam, dict):
        raise error('beam', f'expected a mapping, got {type(beam).__name__}')
    for key in COMPUTED_KEYS:
        if key in data:
            raise error(key, "computed from 'beam'; give one or the other")
    for key in beam:
        if key not in BEAM_KEYS:
            raise error(f'beam.{key}', f'unknown key (allowed: {", ".join(sorted(BEAM_KEYS))})')
    p = _parse(beam, error)
    freqs, part, m6, kinds, node_shapes = _solve(
        p['length'], p['mu'], p['ei_out'], p['ei_in'], p['gj'], p['ea'], p['iyy'], p['izz'],
        p['tip_mass'], p['tip_inertia'], p['elements'], p['stations'])

    keep = np.arange(len(freqs))
    if p['max_frequency_hz'] is not None:
        keep = keep[freqs <= p['max_frequency_hz']]
    if isinstance(p['mode_count'], dict):
        picked = []
        for kind, count in p['mode_count'].items():
            of_kind = [i for i in keep if kinds[i] == kind]
            if count > len(of_kind):
                raise error(f'beam.mode_count.{kind}', f'{count} modes asked, the beam has '
                                                       f'{len(of_kind)} (raise beam.elements '
                                                       'or max_frequency_hz)')
            picked += of_kind[:count]
        keep = np.array(sorted(picked), dtype=int)
    elif p['mode_count'] is not None:
        if p['mode_count'] > len(freqs):
            raise error('beam.mode_count', f'{p["mode_count"]} modes asked, the beam has '
                                           f'{len(freqs)} (raise beam.elements)')
        keep = keep[:p['mode_count']]
    if keep.size == 0:
        raise error('beam.max_frequency_hz', f'no cantilever mode below '
                                             f'{p["max_frequency_hz"]:g} Hz (lowest '
                                             f'{freqs[0]:.6g} Hz)')
    n = len(keep)
    scale = p['frequency_scale']
    if isinstance(scale, list):
        if len(scale) != n:
            raise error('beam.frequency_scale', f'expected 1 or {n} numbers (one per retained '
                                                f'mode), got {len(scale)}')
        scale = np.array(scale)
    freqs_out = freqs[keep] * scale

    out = {k: v for k, v in data.items() if k != 'beam'}
    mass = float(m6[0, 0])
    out['mass'] = mass
    out['center_of_mass'] = [float(m6[1, 5] / mass), float(-m6[0, 5] / mass),
                             float(m6[0, 4] / mass)]
    # Inertia about the mount: [ixx, iyy, izz, ixy, ixz, iyz].
    out['inertia'] = [float(m6[3, 3]), float(m6[4, 4]), float(m6[5, 5]), float(m6[3, 4]),
                      float(m6[3, 5]), float(m6[4, 5])]
    modes = {
        'frequencies_hz': [float(f) for f in freqs_out],
        'participation': [[float(v) for v in row] for row in part[keep]],
        'labels': [p['labels'][kinds[i]] for i in keep],
    }
    if p['damping_ratio'] is not None:
        modes['damping_ratios'] = [p['damping_ratio']] * n
    out['modes'] = modes
    out['nodes'] = [{'name': name, 'position': [float(x), 0.0, 0.0],
                     'shapes': [[float(v) for v in row] for row in node_shapes[j][keep]]}
                    for j, (name, x) in enumerate(zip(p['node_names'], p['stations']))]
    return out


# --------------------------------------------------------------------------- validation

def _num(beam, key, where, required=False, default=None, **checks):
    """Return ``beam[key]`` checked by :func:`~.schema.number` (``default`` if absent)."""
    if beam.get(key) is None:
        if required:
            raise where.error(f'beam.{key}', 'missing')
        return default
    return number(beam[key], where, f'beam.{key}', **checks)


def _vec(value, n, where, fld):
    """Return ``n`` numbers >= 0 (a bad element reads 'expected a finite number')."""
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise where.error(fld, f'expected a list of {n} numbers')
    out = []
    for i, v in enumerate(value):
        v = number(v, where, f'{fld}[{i}]', expected='a finite number')
        out.append(number(v, where, f'{fld}[{i}]', nonnegative=True))
    return tuple(out)


def _int(beam, key, where, lo, hi, default=None):
    if beam.get(key) is None:
        return default
    return integer(beam[key], where, f'beam.{key}', lo, hi)


def _parse(beam, error):
    where = SimpleNamespace(error=error)      # the location of schema's validators
    p = {}
    p['length'] = length = _num(beam, 'length', where, required=True, positive=True)
    p['mu'] = _num(beam, 'mass_per_length', where, required=True, positive=True)
    p['ei_out'] = _num(beam, 'EI_out_of_plane', where, positive=True)
    p['ei_in'] = _num(beam, 'EI_in_plane', where, positive=True)
    p['gj'] = _num(beam, 'GJ', where, positive=True)
    p['ea'] = _num(beam, 'EA', where, positive=True)
    if all(p[k] is None for k in ('ei_out', 'ei_in', 'gj', 'ea')):
        raise error('beam', 'give at least one of EI_out_of_plane, EI_in_plane, GJ, EA '
                            '(the others are rigid)')
    moments = beam.get('mass_moments_per_length', [0.0, 0.0])
    p['iyy'], p['izz'] = _vec(moments, 2, where, 'beam.mass_moments_per_length')
    if p['gj'] is not None and p['iyy'] + p['izz'] <= 0.0:
        raise error('beam.mass_moments_per_length', 'torsion (GJ) needs a polar mass moment '
                                                    '> 0 (iyy + izz per length, kg m)')
    p['tip_mass'] = _num(beam, 'tip_mass', where, nonnegative=True, default=0.0)
    p['tip_inertia'] = _vec(beam.get('tip_inertia', [0.0, 0.0, 0.0]), 3, where,
                            'beam.tip_inertia')
    if p['iyy'] + p['izz'] + p['tip_inertia'][0] <= 0.0:
        raise error('beam.mass_moments_per_length', 'a line of mass has no inertia about its '
                                                    'axis: give the section mass moments '
                                                    '[iyy, izz] (kg m) or a tip_inertia')
    p['elements'] = _int(beam, 'elements', where, 1, _MAX_ELEMENTS, default=20)
    if isinstance(beam.get('mode_count'), dict):
        counts = {}
        active = {'out_of_plane': p['ei_out'], 'in_plane': p['ei_in'], 'torsion': p['gj'],
                  'axial': p['ea']}
        for kind, count in beam['mode_count'].items():
            fld = f'beam.mode_count.{kind}'
            if kind not in DEFAULT_LABELS:
                raise error(fld, 'unknown key (allowed: axial, in_plane, out_of_plane, torsion)')
            integer(count, where, fld, lo=0)
            if count and active[kind] is None:
                raise error(fld, f'{kind} modes asked but the beam is rigid that way (no '
                                 f'{_STIFFNESS_FIELD[kind]})')
            counts[kind] = count
        if not sum(counts.values()):
            raise error('beam.mode_count', 'asks for no mode')
        p['mode_count'] = counts
    else:
        p['mode_count'] = _int(beam, 'mode_count', where, 1, 6 * _MAX_ELEMENTS)
    p['max_frequency_hz'] = _num(beam, 'max_frequency_hz', where, positive=True)
    if p['mode_count'] is None and p['max_frequency_hz'] is None:
        raise error('beam.mode_count', 'missing (give mode_count, max_frequency_hz or both)')
    p['damping_ratio'] = _num(beam, 'damping_ratio', where, nonnegative=True)

    labels = dict(DEFAULT_LABELS)
    given = beam.get('labels') or {}
    if not isinstance(given, dict):
        raise error('beam.labels', 'expected a mapping of out_of_plane, in_plane, torsion, '
                                   'axial to labels')
    for key, value in given.items():
        if key not in DEFAULT_LABELS:
            raise error(f'beam.labels.{key}', 'unknown key (allowed: axial, in_plane, '
                                              'out_of_plane, torsion)')
        if not isinstance(value, str) or not value.strip():
            raise error(f'beam.labels.{key}', 'expected a non-empty string')
        labels[key] = value.strip()
    p['labels'] = labels

    nodes = beam.get('nodes', [{'name': 'tip', 'x': length}])
    if not isinstance(nodes, list):
        raise error('beam.nodes', 'expected a list of {name, x}')
    names, stations = [], []
    for i, nd in enumerate(nodes):
        fld = f'beam.nodes[{i}]'
        if not isinstance(nd, dict) or set(nd) != {'name', 'x'}:
            raise error(fld, 'expected a mapping with name and x')
        x = number(nd['x'], where, f'{fld}.x', nonnegative=True)
        if x > length * (1 + 1e-12):
            raise error(f'{fld}.x', f'{x:g} m is beyond the beam length {length:g} m')
        names.append(nd['name'])
        stations.append(min(x, length))
    p['node_names'] = names
    p['stations'] = tuple(stations)

    scale = beam.get('frequency_scale', 1.0)
    if isinstance(scale, list):
        p['frequency_scale'] = [number(s, where, f'beam.frequency_scale[{i}]', positive=True)
                                for i, s in enumerate(scale)]
    else:
        p['frequency_scale'] = _num(beam, 'frequency_scale', where, positive=True, default=1.0)
    return p


# --------------------------------------------------------------------------- finite elements

def _bending(ei, mu, rot_inertia, le):
    """Hermite element [v1, t1, v2, t2] with t = dv/dx: stiffness and consistent mass."""
    l2 = le * le
    k = ei / le ** 3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * l2, -6 * le, 2 * l2],
                                 [-12, -6 * le, 12, -6 * le], [6 * le, 2 * l2, -6 * le, 4 * l2]])
    m = mu * le / 420.0 * np.array([[156, 22 * le, 54, -13 * le],
                                    [22 * le, 4 * l2, 13 * le, -3 * l2],
                                    [54, 13 * le, 156, -22 * le],
                                    [-13 * le, -3 * l2, -22 * le, 4 * l2]])
    m = m + rot_inertia / (30.0 * le) * np.array([[36, 3 * le, -36, 3 * le],
                                                  [3 * le, 4 * l2, -3 * le, -l2],
                                                  [-36, -3 * le, 36, -3 * le],
                                                  [3 * le, -l2, -3 * le, 4 * l2]])
    return k, m


def _bar(stiff, inertia, le):
    """Linear element [a1, a2]: stiffness and consistent mass."""
    return (stiff / le * np.array([[1.0, -1.0], [-1.0, 1.0]]),
            inertia * le / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]]))


@lru_cache(maxsize=256)
def _solve(length, mu, ei_out, ei_in, gj, ea, iyy, izz, tip_mass, tip_inertia, ne, stations):
    """Cantilever modes of the beam (cached: calibration re-expands the same beam often)."""
    nn = ne + 1
    n = 6 * nn
    le = length / ne
    kk = np.zeros((n, n))
    mm = np.zeros((n, n))

    def put(mat, offsets, block):
        # Every element's block at DOF 6 e + offsets, accumulated in element order.
        dofs = 6 * np.arange(ne)[:, None] + np.asarray(offsets)
        np.add.at(mat, (dofs[:, :, None], dofs[:, None, :]),
                  np.broadcast_to(block, (ne,) + block.shape))

    kb_in, mb_in = _bending(ei_in or 0.0, mu, iyy, le)
    kb_out, mb_out = _bending(ei_out or 0.0, mu, izz, le)
    flip = np.diag([1.0, -1.0, 1.0, -1.0])        # r_y = -w'
    kb_out, mb_out = flip @ kb_out @ flip, flip @ mb_out @ flip
    ka, ma = _bar(ea or 0.0, mu, le)
    kt, mt = _bar(gj or 0.0, iyy + izz, le)
    for offsets, k_e, m_e in (([0, 6], ka, ma), ([3, 9], kt, mt),
                              ([1, 5, 7, 11], kb_in, mb_in), ([2, 4, 8, 10], kb_out, mb_out)):
        put(kk, offsets, k_e)
        put(mm, offsets, m_e)
    tip = 6 * ne
    mm[tip + 0, tip + 0] += tip_mass
    mm[tip + 1, tip + 1] += tip_mass
    mm[tip + 2, tip + 2] += tip_mass
    for d in range(3):
        mm[tip + 3 + d, tip + 3 + d] += tip_inertia[d]

    # Rigid-body influence: node at x moves by d + theta x (x, 0, 0).
    r = np.zeros((n, 6))
    for i in range(nn):
        x = i * le
        r[6 * i:6 * i + 6] = np.eye(6)
        r[6 * i + 1, 5] = x
        r[6 * i + 2, 4] = -x
    m6 = r.T @ mm @ r
    m6 = 0.5 * (m6 + m6.T)

    # The four deformations do not couple (no element and no tip term joins their DOF), so
    # each is its own eigenproblem on the free DOF (every node but the root) of its
    # directions; a mode's kind is the problem it comes from. The modes are merged by
    # frequency, a tie (to rounding) in _KIND_ORDER.
    kind_dofs = {'axial': [0], 'in_plane': [1, 5], 'out_of_plane': [2, 4], 'torsion': [3]}
    active = {'axial': ea, 'in_plane': ei_in, 'out_of_plane': ei_out, 'torsion': gj}
    lams, shapes, kinds = [], [], []
    for kind in _KIND_ORDER:
        if not active[kind]:
            continue
        free = (6 * np.arange(1, nn)[:, None] + np.array(kind_dofs[kind])).ravel()
        lam_k, phi_k = sla.eigh(kk[np.ix_(free, free)], mm[np.ix_(free, free)])
        full = np.zeros((n, len(free)))
        full[free] = phi_k
        lams.append(lam_k)
        shapes.append(full)
        kinds += [kind] * len(free)
    lam = np.concatenate(lams)
    order = _frequency_order(lam, [_KIND_ORDER.index(k) for k in kinds])
    lam = lam[order]
    phi = np.hstack(shapes)[:, order]
    kinds = tuple(kinds[i] for i in order)
    freqs = np.sqrt(np.maximum(lam, 0.0)) / (2.0 * np.pi)
    # Deterministic sign: largest translation (else rotation) component positive.
    columns = np.arange(phi.shape[1])
    phi *= np.where(phi[np.argmax(np.abs(phi), axis=0), columns] < 0, -1.0, 1.0)
    part = phi.T @ mm @ r

    node_shapes = [_interpolate(phi, x, le, ne) for x in stations]
    return freqs, part, m6, kinds, node_shapes


def _frequency_order(lam, rank):
    """
    Return the order of eigenvalues ``lam`` by value, equal ones (to 1e-8) by ``rank``.

    The deformations' eigenproblems are solved apart, so the two planes of a round section
    give the same frequency to rounding only: a tie is ordered by kind, not by rounding.
    """
    order = np.argsort(lam, kind='stable')
    rank = np.asarray(rank)
    start = 0
    for i in range(1, len(order) + 1):
        if i == len(order) or lam[order[i]] - lam[order[start]] > 1e-8 * abs(lam[order[start]]):
            group = order[start:i]
            order[start:i] = group[np.argsort(rank[group], kind='stable')]
            start = i
    return order


def hermite_basis(xi, length):
    r"""
    Return the cubic Hermite shape functions of a segment and their x derivatives.

    On a segment of length *L* with local coordinate :math:`\xi = x / L \in [0, 1]`,
    the cubic through end values :math:`v_1, v_2` and end slopes
    :math:`v'_1, v'_2` (d/dx) is :math:`v = N_1 v_1 + N_2 v'_1 + N_3 v_2 + N_4 v'_2` with

    .. math::

        N_1 = 1 - 3\xi^2 + 2\xi^3,\quad N_2 = L(\xi - 2\xi^2 + \xi^3),\quad
        N_3 = 3\xi^2 - 2\xi^3,\quad N_4 = L(-\xi^2 + \xi^3),

    the interpolation of the Hermite bending elements (their stiffness and
    consistent mass, and the node shapes at the stations) and of the scene's
    spine (:mod:`discus_ros.scene.spine`).

    Parameters
    ----------
    xi : float or ndarray
        Local coordinate(s) :math:`\xi`.
    length : float or ndarray
        Segment length(s) *L* (m), broadcast against ``xi``.

    Returns
    -------
    shape : ndarray (4, ...)
        :math:`N_1 \ldots N_4`.
    slope : ndarray (4, ...)
        :math:`dN_k/dx` (per m for :math:`N_1, N_3`; dimensionless for
        :math:`N_2, N_4`).

    """
    xi, length = np.broadcast_arrays(np.asarray(xi, dtype=float),
                                     np.asarray(length, dtype=float))
    shape = np.stack([1 - 3 * xi ** 2 + 2 * xi ** 3,
                      length * (xi - 2 * xi ** 2 + xi ** 3),
                      3 * xi ** 2 - 2 * xi ** 3,
                      length * (-xi ** 2 + xi ** 3)])
    slope = np.stack([(-6 * xi + 6 * xi ** 2) / length,
                      1 - 4 * xi + 3 * xi ** 2,
                      (6 * xi - 6 * xi ** 2) / length,
                      -2 * xi + 3 * xi ** 2])
    return shape, slope


def _interpolate(phi, x, le, ne):
    """Return the (modes, 6) shapes [tx, ty, tz, rx, ry, rz] at station x."""
    e = min(int(x / le), ne - 1)
    xi = x / le - e
    a, b = 6 * e, 6 * (e + 1)
    (n1, n2, n3, n4), (d1, d2, d3, d4) = hermite_basis(xi, le)
    out = np.zeros((phi.shape[1], 6))
    out[:, 0] = (1 - xi) * phi[a] + xi * phi[b]
    out[:, 3] = (1 - xi) * phi[a + 3] + xi * phi[b + 3]
    v1, t1, v2, t2 = phi[a + 1], phi[a + 5], phi[b + 1], phi[b + 5]
    out[:, 1] = n1 * v1 + n2 * t1 + n3 * v2 + n4 * t2
    out[:, 5] = d1 * v1 + d2 * t1 + d3 * v2 + d4 * t2
    w1, s1, w2, s2 = phi[a + 2], -phi[a + 4], phi[b + 2], -phi[b + 4]
    out[:, 2] = n1 * w1 + n2 * s1 + n3 * w2 + n4 * s2
    out[:, 4] = -(d1 * w1 + d2 * s1 + d3 * w2 + d4 * s2)
    return out
