r"""
Recovery matrices of a Craig-Bampton component: node shapes (DTM), internal loads (LTM).

Internal loads from a load transformation matrix: :func:`ltm_loads`, the second part of
this module.

A displacement transformation matrix (DTM: NASTRAN's ``MUG1`` of an EXTSEOUT
run, or the DTM of a coupled-loads data-recovery set) maps the Craig-Bampton
coordinates :math:`[x_b; q]` (6 boundary DOF per boundary grid in each grid's
output frame, then the modal DOF) to the displacements of the recovered grids,
6 rows per grid ``[x, y, z, rx, ry, rz]`` in the grid's output frame:
:math:`u = D_b x_b + D_q q`.

Node shapes. With the boundary tied to the mount (:math:`x_b = T v`) and the
mount held, cantilever mode *n* (:math:`\phi_n` of :math:`(K_{qq}, M_{qq})`)
moves recovered grid *g* by :math:`u_g = (D_q \phi_n)_g`; in the appendage
frame (:math:`R_g` the grid's output axes) its node shape is
:math:`[R_g u_t;\ R_g u_r]` at the grid's position less the mount point. In SI
(:mod:`discus_ros.core.fe.units`: a translation scales by :math:`\ell`, a modal
coordinate by :math:`\sqrt{m_u}\,\ell`)
:math:`u_{SI} = C_{out} D\, C_{in}^{-1} x_{SI}`, :math:`C_{out}` :math:`\ell` on
translation rows and 1 on rotation rows, :math:`C_{in}` :math:`\ell`, 1,
:math:`\sqrt{m_u}\,\ell` on boundary translations, rotations and modal columns.

Rigid-body check (what pyYeti's ``rbmultchk`` checks of a DRM): moving the
boundary rigidly must move every recovered grid rigidly, :math:`D_b T = R_{rec}`
with :math:`R_{rec}` the rigid-body vectors of the recovered grids about the
mount (:func:`~discus_ros.core.fe.rigid.rigid_body_vectors`); the largest
difference over the largest term of :math:`R_{rec}` must stay below
:data:`RIGID_TOLERANCE`, else the DTM does not belong to these grids (their
order, output frames or units). The recovered grids are those of a grid table
(CSV or NASTRAN bulk data, :mod:`discus_ros.core.fe.readers`), 6 DTM rows each in
increasing grid id (NASTRAN's order of ``MUG1`` for a set of grids).
"""

import os

import numpy as np

from .rigid import rigid_body_vectors
from ..errors import ModelError

#: Largest relative difference between D_b T and the recovered grids' rigid-body vectors
#: (NASTRAN's own rounding: 1.1e-7 on the outboard MUG1; a wrong order or frame gives ~1).
RIGID_TOLERANCE = 1e-5


def dtm_nodes(dtm, grids, boundary, units, reference_fe, phi_q, node_ids=None,
              source='<op4>', name='DTM'):
    """
    Return (nodes, rigid-body check) of a DTM; nodes as ``CantileverModel.nodes``.

    Parameters
    ----------
    dtm : ndarray (6 g, nb + nq)
        The DTM, FE units, rows 6 per recovered grid in increasing id.
    grids : GridTable
        The recovered grids (FE length unit, output frames).
    boundary : GridTable
        The boundary grids, in the order of the boundary DOF.
    units : UnitSystem
        The FE unit system.
    reference_fe : ndarray (3,)
        The mount point (FE frame, FE length unit).
    phi_q : ndarray (nq, k)
        The kept cantilever modes, per unit amplitude of the component's modal
        coordinates, on the modal DOF in SI (those of the converted matrices).
    node_ids : sequence of int, optional
        The recovered grids made nodes (default: every one that is not a
        boundary grid), named ``g<id>``.
    source, name : str
        The OP4 file and the DTM's name, for messages.

    Returns
    -------
    (tuple, dict)
        The nodes ``(name, grid id, position (m, appendage frame), shapes (k, 6))``
        and ``{'name', 'grids', 'rigid_error', 'passed'}``.

    """
    dtm = np.asarray(dtm, dtype=float)
    order = np.argsort(grids.ids, kind='stable')
    ids = grids.ids[order]
    nb = 6 * len(boundary)
    nq = phi_q.shape[0]
    if dtm.shape != (6 * len(ids), nb + nq):
        raise ModelError(f'{name} is {dtm.shape[0]} x {dtm.shape[1]}; the {len(ids)} recovered '
                         f'grids of {grids.source} need {6 * len(ids)} rows (6 per grid) and the '
                         f'Craig-Bampton model {nb + nq} columns', source)
    if not np.all(np.isfinite(dtm)):
        raise ModelError(f'{name} has non-finite entries', source)
    ell, root = units.length_m, np.sqrt(units.mass_kg)
    c_out = np.tile([ell, ell, ell, 1.0, 1.0, 1.0], len(ids))
    c_in = np.concatenate([np.tile([ell, ell, ell, 1.0, 1.0, 1.0], len(boundary)),
                           np.full(nq, root * ell)])
    d_si = c_out[:, None] * dtm / c_in[None, :]
    pos = grids.positions[order] * ell
    rot = grids.rotations[order]
    ref = np.asarray(reference_fe, dtype=float) * ell
    tie = rigid_body_vectors(boundary.positions * ell, boundary.rotations, ref)
    rigid = rigid_body_vectors(pos, rot, ref)
    scale = max(float(np.max(np.abs(rigid))), 1e-300)
    error = float(np.max(np.abs(d_si[:, :nb] @ tie - rigid))) / scale
    check = {'name': name, 'grids': [int(g) for g in ids], 'rigid_error': error,
             'passed': bool(error <= RIGID_TOLERANCE)}
    per = (d_si[:, nb:] @ phi_q).reshape(len(ids), 6, -1)          # grid, dof, mode
    shapes = np.concatenate([np.einsum('gij,gjm->gmi', rot, per[:, :3]),
                             np.einsum('gij,gjm->gmi', rot, per[:, 3:])], axis=2)
    if node_ids is None:
        skip = {int(g) for g in boundary.ids}
        rows = [r for r, g in enumerate(ids) if int(g) not in skip]
    else:
        rows = []
        for g in node_ids:
            hit = np.nonzero(ids == int(g))[0]
            if hit.size == 0:
                raise ModelError(f'node grid {g} is not a recovered grid of {name} (grids '
                                 f'{ids.min()} to {ids.max()})', grids.source)
            rows.append(int(hit[0]))
    nodes = tuple((f'g{ids[r]}', int(ids[r]), pos[r] - ref, shapes[r]) for r in rows)
    return nodes, check


# ---------------------------------------------------------------------------- load recovery

#: Quantities of a load recovery row: the SI value of one FE unit (``units`` -> factor).
QUANTITY_SCALE = {
    'force': lambda u: u.mass_kg * u.length_m,                  # m l / s^2
    'moment': lambda u: u.mass_kg * u.length_m ** 2,            # m l^2 / s^2
    'stress': lambda u: u.mass_kg / u.length_m,                 # force / l^2
}
#: NASTRAN's CBAR element-force items in a TEF1 data-recovery table (item codes 1 to 8, the
#: OEF order), their names and quantities.
CBAR_FORCE_ITEMS = (('BM1A', 'moment'), ('BM2A', 'moment'), ('BM1B', 'moment'),
                    ('BM2B', 'moment'), ('TS1', 'force'), ('TS2', 'force'), ('AF', 'force'),
                    ('TRQ', 'moment'))
#: Element types whose TEF1 items are named here.
ELEMENT_ITEMS = {'CBAR': CBAR_FORCE_ITEMS}


def read_load_rows(path, data=None, element=None):
    """
    Return the rows ``[(name, quantity), ...]`` of a load recovery matrix.

    ``path`` is a CSV table with the header ``name,quantity`` (one row per LTM row, names
    of letters, digits and underscores, quantities of :data:`QUANTITY_SCALE`), or a NASTRAN
    punch file (``.pch``) whose TEF1 table lists (element id, item code) per row, with
    ``element`` the element type (:data:`ELEMENT_ITEMS`): rows ``CBAR66_AF`` and so on.
    ``data``: the file's bytes, already read (else read here).
    """
    import csv
    import io
    from ..inputs import read_bytes
    from ..inputs.schema import NAME_PATTERN
    source = str(path)
    data = read_bytes(source) if data is None else data
    if b'\0' in data:
        raise ModelError('load rows: not a text file (a NUL byte: binary data?)', source)
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ModelError(f'load rows: not UTF-8 text (byte {exc.start})', source) from None
    if os.path.splitext(source)[1].lower() == '.pch':
        return _punch_rows(text, source, element)
    if element is not None:
        raise ModelError(f'load rows: an element type ({element}) names the items of a '
                         'NASTRAN punch file (.pch), not of a CSV table', source)
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)
            and not r[0].lstrip().startswith('#')]
    if not rows or [c.strip().lower() for c in rows[0]] != ['name', 'quantity']:
        raise ModelError('load rows: expected the header name,quantity', source)
    out, seen = [], set()
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != 2:
            raise ModelError(f'load rows: row {line}: expected name,quantity, got {len(row)} '
                             'columns', source)
        name, quantity = row[0].strip(), row[1].strip().lower()
        if not NAME_PATTERN.match(name):
            raise ModelError(f'load rows: row {line}: {name[:60]!r} is not a valid name '
                             '(letters, digits, underscore; starting with a letter)', source)
        if name in seen:
            raise ModelError(f'load rows: row {line}: name {name!r} given twice', source)
        if quantity not in QUANTITY_SCALE:
            raise ModelError(f'load rows: row {line}: quantity {quantity[:40]!r} is not one of '
                             + ', '.join(QUANTITY_SCALE), source)
        seen.add(name)
        out.append((name, quantity))
    if not out:
        raise ModelError('load rows: no rows after the header', source)
    return out


def _punch_rows(text, source, element):
    """Return the rows of a punch file's TEF1 table, named by the items of ``element``."""
    if element is None:
        raise ModelError('load rows: a NASTRAN punch file needs the element type of its TEF1 '
                         f'items (ltm_element: one of {", ".join(ELEMENT_ITEMS)})', source)
    items = ELEMENT_ITEMS.get(str(element).upper())
    if items is None:
        raise ModelError(f'load rows: element type {element!r} is not one of '
                         + ', '.join(ELEMENT_ITEMS), source)
    import tempfile
    from pyyeti import nastran
    with tempfile.NamedTemporaryFile('w', suffix='.pch') as tmp:
        tmp.write(text)
        tmp.flush()
        try:
            table = nastran.rddtipch(tmp.name, 'TEF1')
        except Exception as exc:            # pyyeti's own message, one line
            raise ModelError(f'load rows: no TEF1 table read ({type(exc).__name__}: '
                             f'{str(exc)[:120]})', source) from None
    table = np.asarray(table, dtype=np.int64).reshape(-1, 2)
    out = []
    for eid, code in table:
        if not 1 <= code <= len(items):
            raise ModelError(f'load rows: TEF1 item {code} of element {eid} is not a '
                             f'{element.upper()} force item (1 to {len(items)})', source)
        name, quantity = items[code - 1]
        out.append((f'{element.upper()}{eid}_{name}', quantity))
    if not out:
        raise ModelError('load rows: the TEF1 table is empty', source)
    return out


def ltm_loads(ltm, rows, boundary, units, reference_fe, phi_q, source='<op4>', name='LTM'):
    r"""
    Return (internal loads, rigid-body check) of a load transformation matrix.

    An LTM maps the Craig-Bampton coordinates to loads, :math:`f = L_b x_b + L_q q`
    (element forces, stresses: the displacement form NASTRAN's ``MEF1`` and ``MES1`` of an
    EXTSEOUT run have). With the boundary on the mount, cantilever mode *n* gives the loads
    :math:`L_q \phi_n` per unit of its modal coordinate; in SI
    :math:`L_{SI} = C_{out} L\, C_{in}^{-1}`, :math:`C_{out}` the SI value of one FE unit of
    each row's quantity (:data:`QUANTITY_SCALE`), :math:`C_{in}` as for the DTM (module
    docstring). Rigid-body check: a rigid motion of the boundary loads nothing,
    :math:`L_b T = 0`; the largest :math:`|L_b T|` of each quantity over its largest
    :math:`|L_b|` times the largest term of T must stay below :data:`RIGID_TOLERANCE`
    (NASTRAN's rounding on the outboard's MEF1: 1.7e-8; another matrix's columns or the
    wrong units give order 1).

    Parameters
    ----------
    ltm : ndarray (r, nb + nq)
        The LTM, FE units.
    rows : list of (str, str)
        Each row's name and quantity (:func:`read_load_rows`).
    boundary, units, reference_fe, phi_q, source, name
        As for :func:`dtm_nodes`.

    Returns
    -------
    (tuple, dict)
        ``(name, quantity, coefficients (k,))`` per row, and ``{'name', 'rows',
        'rigid_error', 'passed'}``.

    """
    ltm = np.asarray(ltm, dtype=float)
    nb = 6 * len(boundary)
    nq = phi_q.shape[0]
    if ltm.shape != (len(rows), nb + nq):
        raise ModelError(f'{name} is {ltm.shape[0]} x {ltm.shape[1]}; its {len(rows)} load rows '
                         f'and the Craig-Bampton model need {len(rows)} x {nb + nq}', source)
    if not np.all(np.isfinite(ltm)):
        raise ModelError(f'{name} has non-finite entries', source)
    ell, root = units.length_m, np.sqrt(units.mass_kg)
    quantities = np.array([q for _, q in rows])
    c_out = np.array([QUANTITY_SCALE[q](units) for q in quantities])
    c_in = np.concatenate([np.tile([ell, ell, ell, 1.0, 1.0, 1.0], len(boundary)),
                           np.full(nq, root * ell)])
    l_si = c_out[:, None] * ltm / c_in[None, :]
    tie = rigid_body_vectors(boundary.positions * ell, boundary.rotations,
                             np.asarray(reference_fe, dtype=float) * ell)
    rigid = l_si[:, :nb] @ tie
    error = 0.0
    for q in set(quantities):
        sel = quantities == q
        scale = float(np.max(np.abs(l_si[sel, :nb]))) * float(np.max(np.abs(tie)))
        if scale > 0.0:
            error = max(error, float(np.max(np.abs(rigid[sel]))) / scale)
    check = {'name': name, 'rows': len(rows), 'rigid_error': error,
             'passed': bool(error <= RIGID_TOLERANCE)}
    per_mode = l_si[:, nb:] @ phi_q
    loads = tuple((n, q, per_mode[i]) for i, (n, q) in enumerate(rows))
    return loads, check
