"""
Readers of finite-element data: matrices, grid tables, NASTRAN OP4 and bulk data.

Every file is read through :func:`discus_ros.core.yamlio.read_bytes` (regular
files only, within the size limit; a FIFO or a device is refused before it is
opened), or given as the bytes a caller read that way (``data``: the ``fe:``
source reads each file once, for its cache key and its parsing), and every
problem is one :class:`~discus_ros.core.errors.ModelError` line naming the file:

* :func:`read_matrix` -- a square matrix from Matrix Market (``.mtx``, via
  ``scipy.io.mmread``) or ``.npz`` (``scipy.sparse.save_npz``, or
  ``numpy.savez`` with arrays ``M`` and ``K``); it must be finite and
  symmetric (relative tolerance :data:`SYMMETRY_RTOL`) and is returned
  symmetrised, as a ``scipy.sparse`` CSC matrix.
* :func:`read_grid_table` -- a CSV grid table with the header
  ``id,x,y,z`` (and optionally ``roll,pitch,yaw``, the output frame of the
  grid's DOF, rad, URDF convention; default: the component frame).
* :func:`read_op4` -- the matrices of a NASTRAN OP4 file, read with pyYeti's
  maintained reader (``pyyeti.nastran.op4``, the optional extra ``fe``);
  :func:`read_op4_matrix` one more of them by name (a recovery matrix).
* :func:`read_bulk_grids` -- GRID and CORD2R/C/S cards of NASTRAN bulk data
  (``.asm`` of an EXTSEOUT run, ``.dat``, ``.blk``, ``.bdf``, ``.pch``) with
  ``pyyeti.nastran.bulk``: positions in the basic frame and each grid's output
  frame (CD), in the order of the .asm's SECONCT card (else sorted by id).

A :class:`GridTable` gives, per grid, its id, position and output frame: the
rotation ``R`` whose columns are the output axes in the component frame, so a
grid's translation in the component frame is ``R u`` for the ``u`` the FE code
writes.
"""

import csv
from dataclasses import dataclass
import io
import os
import tempfile

import numpy as np

from ..core.errors import ModelError
from ..core.frames import rpy_to_matrix
from ..core.yamlio import read_bytes

#: Relative asymmetry accepted in a matrix file: max|A - A^T| <= rtol max|A|.
SYMMETRY_RTOL = 1e-6
#: Extensions read as NASTRAN bulk data (others are CSV grid tables).
BULK_EXTENSIONS = ('.asm', '.dat', '.blk', '.bdf', '.nas', '.pch', '.bulk')
#: Names of the Craig-Bampton (mass, stiffness) pairs looked for in an OP4 file.
OP4_PAIRS = (('maa', 'kaa'), ('mxx', 'kxx'), ('mbb', 'kbb'), ('mhh', 'khh'), ('m', 'k'))


@dataclass(frozen=True)
class GridTable:
    """Grids of an FE component: ids, positions (FE length unit) and output frames."""

    ids: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    source: str

    def __len__(self):
        """Return the number of grids."""
        return len(self.ids)

    def index(self, grid_id, what='grid'):
        """Return the row of ``grid_id``; a ModelError naming this file if absent."""
        hits = np.nonzero(self.ids == grid_id)[0]
        if hits.size == 0:
            raise ModelError(f'{what} {grid_id} not found (the table has {len(self.ids)} '
                             f'grids, ids {self.ids.min()} to {self.ids.max()})', self.source)
        return int(hits[0])


def _name(path):
    return os.fspath(path)


def check_square_symmetric(mat, source, what):
    """
    Check a square, finite, symmetric matrix; return it symmetrised (CSC).

    Raises
    ------
    ModelError
        Naming ``source`` and ``what`` (``'mass matrix'``, ...).

    """
    import scipy.sparse as sp
    mat = sp.csc_matrix(mat, dtype=float)
    if mat.ndim != 2 or mat.shape[0] != mat.shape[1] or mat.shape[0] == 0:
        raise ModelError(f'{what} is not square (shape {mat.shape[0]} x {mat.shape[1]})',
                         source)
    if not np.all(np.isfinite(mat.data)):
        raise ModelError(f'{what} has non-finite entries', source)
    scale = float(abs(mat).max()) if mat.nnz else 0.0
    if scale == 0.0:
        raise ModelError(f'{what} is zero', source)
    diff = abs(mat - mat.T)
    asym = float(diff.max()) if diff.nnz else 0.0
    if asym > SYMMETRY_RTOL * scale:
        coo = diff.tocoo()
        at = int(np.argmax(coo.data))
        i, j = int(coo.row[at]), int(coo.col[at])
        raise ModelError(f'{what} is not symmetric (entry [{i}][{j}] = {mat[i, j]:.10g}, '
                         f'[{j}][{i}] = {mat[j, i]:.10g}; relative tolerance '
                         f'{SYMMETRY_RTOL:g})', source)
    return sp.csc_matrix(0.5 * (mat + mat.T))


def read_matrix(path, which, data=None):
    """
    Read the mass (``which='M'``) or stiffness (``'K'``) matrix of a component file.

    ``data``: the file's bytes, already read by :func:`read_bytes` (else read here).

    Returns
    -------
    scipy.sparse.csc_matrix
        Square, finite, symmetrised.

    """
    source = _name(path)
    what = {'M': 'mass matrix', 'K': 'stiffness matrix'}[which]
    data = read_bytes(source) if data is None else data
    ext = os.path.splitext(source)[1].lower()
    try:
        if ext == '.mtx':
            import scipy.io
            mat = scipy.io.mmread(io.BytesIO(data))
        elif ext == '.npz':
            mat = _read_npz(data, which, source)
        else:
            raise ModelError(f'unknown matrix format {ext or "(no extension)"!r} (.mtx: '
                             'Matrix Market; .npz: scipy.sparse.save_npz or numpy.savez '
                             'with arrays M and K)', source)
    except ModelError:
        raise
    except Exception as exc:  # noqa: B902 - any parser failure is one line naming the file
        raise ModelError(f'cannot read the {what}: {str(exc).splitlines()[0][:200]}',
                         source) from None
    return check_square_symmetric(mat, source, what)


def _read_npz(data, which, source):
    import scipy.sparse as sp
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        keys = set(npz.files)
        if {'format', 'shape', 'data'} <= keys:
            return sp.load_npz(io.BytesIO(data))
        if which in keys:
            return npz[which]
        if len(keys) == 1:
            return npz[next(iter(keys))]
        raise ModelError(f'no array {which!r} (arrays: {", ".join(sorted(keys))})', source)


def read_grid_table(path, data=None):
    """
    Read a CSV grid table: header ``id,x,y,z`` (optional ``roll,pitch,yaw``, rad).

    Positions are in the component frame, FE length unit; ``roll, pitch, yaw``
    orient the grid's output frame in the component frame (default 0).
    ``data``: the file's bytes, already read by :func:`read_bytes` (else read here).
    """
    source = _name(path)
    ext = os.path.splitext(source)[1].lower()
    if ext in BULK_EXTENSIONS:
        return read_bulk_grids(source, data)
    text = _text(read_bytes(source) if data is None else data, source)
    try:
        rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)
                and not r[0].lstrip().startswith('#')]
    except csv.Error as exc:        # e.g. a line break inside a field: not a grid table
        raise ModelError(f'grid table: not CSV ({exc})', source) from None
    if not rows:
        raise ModelError('empty grid table (expected a header id,x,y,z)', source)
    header = [c.strip().lower() for c in rows[0]]
    for col in ('id', 'x', 'y', 'z'):
        if col not in header:
            raise ModelError(f"grid table: no column '{col}' in the header (expected "
                             f"id,x,y,z[,roll,pitch,yaw]; got {','.join(header)})", source)
    has_rpy = all(c in header for c in ('roll', 'pitch', 'yaw'))
    cols = ['x', 'y', 'z'] + (['roll', 'pitch', 'yaw'] if has_rpy else [])
    ids, values = [], []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ModelError(f'grid table row {line}: {len(row)} values, the header has '
                             f'{len(header)}', source)
        cells = dict(zip(header, (c.strip() for c in row)))
        try:
            gid = int(cells['id'])
            vals = [float(cells[c]) for c in cols]
        except ValueError:
            raise ModelError(f'grid table row {line}: not a number in {row!r}'[:200],
                             source) from None
        if not np.all(np.isfinite(vals)):
            raise ModelError(f'grid table row {line}: non-finite value', source)
        ids.append(gid)
        values.append(vals)
    if not ids:
        raise ModelError('grid table has no grids', source)
    ids = np.array(ids, dtype=np.int64)
    uniq, counts = np.unique(ids, return_counts=True)
    if np.any(counts > 1):
        raise ModelError(f'grid table: duplicate grid id {uniq[counts > 1][0]}', source)
    values = np.array(values)
    rots = np.array([rpy_to_matrix(v[3:6]) for v in values]) if has_rpy else \
        np.repeat(np.eye(3)[None], len(ids), axis=0)
    return GridTable(ids, values[:, :3], rots, source)


def _text(data, source):
    try:
        return data.decode('utf-8-sig')
    except UnicodeDecodeError:
        try:
            return data.decode('latin-1')
        except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes every byte
            raise ModelError('not a text file', source) from None


def _pyyeti(module, source):
    """Import ``pyyeti.<module>`` lazily (the optional extra ``fe``)."""
    import importlib
    try:
        return importlib.import_module(f'pyyeti.{module}')
    except ImportError:
        raise ModelError('reading NASTRAN files needs pyyeti (pip install pyyeti, or '
                         "the package's extra: pip install discus_ros[fe])", source) from None


def read_bulk_grids(path, data=None):
    """
    Read the GRID and CORD2x cards of NASTRAN bulk data (pyyeti.nastran.bulk).

    Grids are returned in the order of the SECONCT card of an EXTSEOUT ``.asm``
    file (the order of the OP4 boundary DOF), else sorted by id; positions in
    the basic frame, rotations from each grid's output frame (CD) to basic,
    evaluated at the grid (so cylindrical and spherical frames are honoured).
    ``data``: the file's bytes, already read by :func:`read_bytes` (else read here).
    """
    source = _name(path)
    text = _text(read_bytes(source) if data is None else data, source)
    bulk = _pyyeti('nastran.bulk', source)
    n2p = _pyyeti('nastran.n2p', source)
    try:
        if 'SECONCT' in text.upper():
            uset = bulk.asm2uset(io.StringIO(text))[0]
        else:
            uset = bulk.bulk2uset(io.StringIO(text))[0]
    except Exception as exc:  # noqa: B902 - any parser failure is one line naming the file
        raise ModelError(f'cannot read the bulk data: {str(exc).splitlines()[0][:200]}',
                         source) from None
    dof = uset.index.get_level_values('dof').to_numpy()
    ids_all = uset.index.get_level_values('id').to_numpy()
    grid_rows = np.nonzero(dof == 1)[0]
    if grid_rows.size == 0:
        raise ModelError('no GRID cards found', source)
    ids = ids_all[grid_rows].astype(np.int64)
    xyz = uset.to_numpy()[:, 1:4]
    positions = xyz[grid_rows].astype(float)
    rb = n2p.rbgeom_uset(uset.iloc[np.concatenate([np.arange(r, r + 6) for r in grid_rows])],
                         [0.0, 0.0, 0.0])
    # rbgeom's translation block of grid i maps a basic translation to output axes: T^T.
    rots = np.array([rb[6 * i:6 * i + 3, :3].T for i in range(len(ids))])
    return GridTable(ids, positions, rots, source)


def read_op4(path, mass_name=None, stiffness_name=None, data=None):
    """
    Read the Craig-Bampton mass and stiffness matrices of an OP4 file (pyyeti).

    Without names, the first pair found of :data:`OP4_PAIRS` (``MAA``/``KAA``,
    ``MXX``/``KXX`` of an EXTSEOUT run, ...) is used. ``data``: the file's bytes, already
    read by :func:`read_bytes` (else read here); pyyeti reads a private copy of them.

    Returns
    -------
    (mass, stiffness, names) : (ndarray, ndarray, (str, str))

    """
    source = _name(path)
    data = read_bytes(source) if data is None else data
    op4 = _pyyeti('nastran.op4', source)
    # pyyeti opens files by name: hand it a private copy of the bytes checked above.
    with tempfile.TemporaryDirectory(prefix='discus-op4-') as tmp:
        copy = os.path.join(tmp, 'component.op4')
        with open(copy, 'wb') as fh:
            fh.write(data)
        try:
            mats = op4.read(copy)
        except Exception as exc:  # noqa: B902 - any parser failure is one line naming the file
            raise ModelError(f'cannot read OP4: {str(exc).splitlines()[0][:200]}',
                             source) from None
    mats = {k.lower(): np.asarray(v, dtype=float) for k, v in mats.items()}
    if mass_name or stiffness_name:
        pair = ((mass_name or '').lower(), (stiffness_name or '').lower())
        for name in pair:
            if name not in mats:
                raise ModelError(f'no matrix {name.upper() or "(name not given)"} (matrices: '
                                 f'{", ".join(k.upper() for k in mats)})', source)
    else:
        found = [p for p in OP4_PAIRS if p[0] in mats and p[1] in mats]
        if not found:
            raise ModelError('no mass/stiffness pair found (looked for '
                             f'{", ".join(m.upper() + "/" + k.upper() for m, k in OP4_PAIRS)};'
                             f' matrices: {", ".join(k.upper() for k in mats)})', source)
        pair = found[0]
    m = check_square_symmetric(mats[pair[0]], source, f'mass matrix {pair[0].upper()}')
    k = check_square_symmetric(mats[pair[1]], source, f'stiffness matrix {pair[1].upper()}')
    if m.shape != k.shape:
        raise ModelError(f'{pair[0].upper()} is {m.shape[0]} x {m.shape[0]} but '
                         f'{pair[1].upper()} is {k.shape[0]} x {k.shape[0]}', source)
    return m.toarray(), k.toarray(), (pair[0].upper(), pair[1].upper())


def read_op4_matrix(path, name, data=None):
    """
    Read one named matrix of an OP4 file (a recovery matrix such as ``MUG1``), real and finite.

    Read as :func:`read_op4` reads the file (its checked bytes handed to pyyeti); ``data``:
    the file's bytes, already read by :func:`read_bytes` (else read here).

    Returns
    -------
    ndarray (2-D)

    """
    source = _name(path)
    data = read_bytes(source) if data is None else data
    op4 = _pyyeti('nastran.op4', source)
    with tempfile.TemporaryDirectory(prefix='discus-op4-') as tmp:
        copy = os.path.join(tmp, 'component.op4')
        with open(copy, 'wb') as fh:
            fh.write(data)
        try:
            mats = op4.read(copy)
        except Exception as exc:  # noqa: B902 - any parser failure is one line naming the file
            raise ModelError(f'cannot read OP4: {str(exc).splitlines()[0][:200]}',
                             source) from None
    mats = {k.lower(): v for k, v in mats.items()}
    if str(name).lower() not in mats:
        raise ModelError(f'no matrix {str(name).upper()} (matrices: '
                         f'{", ".join(k.upper() for k in mats)})', source)
    mat = np.asarray(mats[str(name).lower()])
    if np.iscomplexobj(mat):
        raise ModelError(f'{str(name).upper()} is complex (a real recovery matrix is expected)',
                         source)
    mat = np.atleast_2d(np.asarray(mat, dtype=float))
    if not np.all(np.isfinite(mat)):
        raise ModelError(f'{str(name).upper()} has non-finite entries', source)
    return mat
