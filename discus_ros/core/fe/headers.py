"""
Sizes and element types of FE matrix files, read from their headers before their data.

A matrix file says how large it is before it holds anything: the size line of a Matrix
Market file (``rows cols entries``), the shape and dtype in the ``.npy`` header of each
member of an ``.npz`` archive (and the member's unpacked size in the zip directory), the
directory of an OP4 file (rows, columns and NASTRAN type of each matrix). The readers of
:mod:`discus_ros.core.fe.readers` check those numbers here before the data is parsed, so that a
header declaring a matrix that cannot exist in the file or cannot fit in memory is refused in
one :class:`~discus_ros.core.errors.ModelError` line naming the file and the matrix instead
of being allocated:

* a declared size the file cannot hold (more entries than its bytes can spell, an ``.npy``
  array larger than its member), a size line that is not three whole numbers, a matrix that
  is not square;
* a matrix whose reading would need more than the memory guard allows
  (:func:`discus_ros.core.inputs.memory.check_bytes`; :func:`read_bytes_estimate` is the
  estimate, measured on the readers: about 96 bytes per stored entry, 24 per row and
  column, plus the dense array of a dense format);
* a complex matrix (Matrix Market field ``complex`` or symmetry ``hermitian``, an ``.npz``
  array of a complex dtype, an OP4 matrix of NASTRAN type 3 or 4): a mass or stiffness
  matrix is real, and reading it as real would drop the imaginary part without a word.
"""

from dataclasses import dataclass
import io

from ..errors import ModelError
from ..inputs import check_bytes

#: Bytes the readers take per stored entry of a sparse matrix (measured peak, 76-84, rounded up).
BYTES_PER_ENTRY = 96
#: Bytes the readers take per row or column (index pointers and their copies).
BYTES_PER_ROW = 24
#: Largest ``.npy`` header read (numpy's own default).
MAX_NPY_HEADER = 10000


def read_bytes_estimate(rows, cols, entries, dense=False):
    """
    Return the peak bytes of reading a matrix into the symmetrised sparse form.

    Parameters
    ----------
    rows, cols : int
        Its dimensions.
    entries : int
        Stored entries after a symmetric file is mirrored (at most ``rows * cols``).
    dense : bool
        The file holds a dense array (it is allocated first, 8 bytes an element).

    """
    need = BYTES_PER_ENTRY * entries + BYTES_PER_ROW * (rows + cols + 2)
    return need + (8 * rows * cols if dense else 0)


def check_fits(rows, cols, entries, source, what, dense=False):
    """Refuse in one line a matrix whose reading would not fit in memory."""
    def error(message):
        return ModelError(message, source)
    check_bytes(read_bytes_estimate(rows, cols, entries, dense),
                f'{what} of {rows} x {cols} with {entries} stored entries', error)


def _complex(source, what, how):
    return ModelError(f'{what} is complex ({how}): a mass or stiffness matrix is real, and '
                      'its imaginary part would be dropped', source)


@dataclass(frozen=True)
class MatrixMarketHeader:
    """The banner and size line of a Matrix Market file."""

    layout: str         # 'coordinate' or 'array'
    field: str          # 'real', 'double', 'integer', 'pattern'
    symmetry: str       # 'general', 'symmetric', 'skew-symmetric'
    rows: int
    cols: int
    entries: int        # entries written in the file
    stored: int         # entries once a symmetric file is mirrored


def _whole(token):
    try:
        value = int(token)
    except ValueError:
        return None
    return value if value >= 0 else None


def matrix_market_header(data, source, what):
    """
    Return the :class:`MatrixMarketHeader` of a Matrix Market file's bytes, checked.

    Raises
    ------
    ModelError
        Naming ``source`` and ``what``: no banner, an unknown layout, field or symmetry, a
        complex matrix, a size line that is not whole numbers, a non-square matrix, more
        entries than the file can hold, or a matrix that would not fit in memory.

    """
    def unreadable(message):
        return ModelError(f'cannot read the {what}: {message}', source)

    end = data.find(b'\n')
    banner = data[:end if end >= 0 else len(data)].decode('latin-1').split()
    if len(banner) != 5 or [b.lower() for b in banner[:2]] != ['%%matrixmarket', 'matrix']:
        raise unreadable('not a Matrix Market file (line 1 is not "%%MatrixMarket matrix '
                         '<layout> <field> <symmetry>")')
    layout, field, symmetry = (b.lower() for b in banner[2:])
    if field == 'complex' or symmetry == 'hermitian':
        raise _complex(source, what, f'Matrix Market field {field}, symmetry {symmetry}')
    if layout not in ('coordinate', 'array') or \
            field not in ('real', 'double', 'integer', 'pattern') or \
            symmetry not in ('general', 'symmetric', 'skew-symmetric'):
        raise unreadable(f'unsupported Matrix Market header {" ".join(banner[2:])[:80]!r} '
                         '(coordinate or array; real, double, integer or pattern; general, '
                         'symmetric or skew-symmetric)')
    # The size line: the first line after the banner that is neither blank nor a comment.
    pos, line, number = end + 1 if end >= 0 else len(data), None, 1
    while pos < len(data):
        stop = data.find(b'\n', pos)
        stop = len(data) if stop < 0 else stop
        number += 1
        text = data[pos:stop].strip()
        pos = stop + 1
        if text and not text.startswith(b'%'):
            line = text.decode('latin-1')
            break
    if line is None:
        raise unreadable('no size line after the Matrix Market header')
    tokens = line.split()
    want = 3 if layout == 'coordinate' else 2
    sizes = [_whole(t) for t in tokens]
    if len(tokens) != want or None in sizes:
        shown = line if len(line) <= 60 else line[:57] + '...'
        raise unreadable(f'line {number}: expected the size line "rows cols'
                         f'{" entries" if want == 3 else ""}" ({want} whole numbers >= 0), '
                         f'got {shown!r}')
    rows, cols = sizes[:2]
    if rows != cols or rows == 0:
        raise ModelError(f'{what} is not square (shape {rows} x {cols})', source)
    n = rows
    if layout == 'array':
        entries = {'general': n * n, 'symmetric': n * (n + 1) // 2,
                   'skew-symmetric': n * (n - 1) // 2}[symmetry]
        per_entry = 2                               # a digit and a line break
    else:
        entries = sizes[2]
        if entries > n * n:
            raise unreadable(f'the size line declares {entries} entries in a {n} x {n} '
                             'matrix')
        per_entry = 4 if field == 'pattern' else 6  # '1 1\n' or '1 1 1\n'
    room = max(0, len(data) - pos + 1) // per_entry
    if entries > room:
        raise unreadable(f'the size line declares {entries} entries of a {n} x {n} matrix '
                         f'but the {max(0, len(data) - pos)} bytes after it hold at most '
                         f'{room}')
    stored = entries if symmetry == 'general' else min(2 * entries, n * n)
    check_fits(n, n, stored, source, what, dense=layout == 'array')
    return MatrixMarketHeader(layout, field, symmetry, rows, cols, entries, stored)


@dataclass(frozen=True)
class NpyMember:
    """An array of an ``.npz`` archive as its zip directory and ``.npy`` header give it."""

    name: str
    shape: tuple
    dtype: object
    unpacked: int       # the member's size in the zip directory (bytes)

    @property
    def nbytes(self):
        """Return the bytes of the array the header declares."""
        count = 1
        for d in self.shape:
            count *= int(d)
        return count * self.dtype.itemsize


def npz_members(data, source):
    """
    Return the :class:`NpyMember` of every array of an ``.npz`` archive, without unpacking it.

    Each member's ``.npy`` header (magic, dtype, shape) is read from the start of the member;
    its data is not. The unpacked size is the zip directory's, which Python's zip reader
    never reads beyond.

    Raises
    ------
    ModelError
        Naming ``source``: not a zip archive, a member that is not an ``.npy`` array, an
        object array, an array larger than its member.

    """
    import zipfile

    import numpy as np
    from numpy.lib import format as npy

    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise ModelError(f'not an .npz file ({str(exc).splitlines()[0][:120]})', source) \
            from None
    out = []
    with archive:
        for info in archive.infolist():
            name = info.filename[:-4] if info.filename.endswith('.npy') else info.filename
            try:
                with archive.open(info) as member:
                    version = npy.read_magic(member)
                    reader = npy.read_array_header_1_0 if version == (1, 0) else \
                        npy.read_array_header_2_0
                    shape, _, dtype = reader(member, max_header_size=MAX_NPY_HEADER)
            except Exception as exc:  # noqa: B902 - any broken member is one line naming it
                raise ModelError(f'array {name!r}: not an .npy array '
                                 f'({str(exc).splitlines()[0][:120] if str(exc) else exc!r})',
                                 source) from None
            dtype = np.dtype(dtype)
            if dtype.hasobject:
                raise ModelError(f'array {name!r}: an object array (not read: it would need '
                                 'pickle)', source)
            member = NpyMember(name, tuple(int(d) for d in shape), dtype, info.file_size)
            if member.nbytes > info.file_size:
                raise ModelError(f'array {name!r}: its header declares {member.shape} '
                                 f'{dtype} ({member.nbytes} bytes) but the member holds '
                                 f'{info.file_size} bytes', source)
            out.append(member)
    return out


def check_npz_matrix(members, which, source, what):
    """
    Check, before unpacking, the matrix ``which`` of an ``.npz`` archive's members.

    A ``scipy.sparse.save_npz`` archive (``data``, ``indices``, ``indptr``, ``shape``,
    ``format``) is checked by its data (complex?) and its stored entries and shape (read
    from the small ``shape`` member by the caller: pass it as ``members``' ``shape``
    value); a ``numpy.savez`` archive by the array ``which`` (or its only array): a 2-D
    real array whose reading fits in memory.

    Parameters
    ----------
    members : dict
        Name -> :class:`NpyMember` (and, for a sparse archive, ``'shape'`` -> the
        (rows, cols) it holds).
    which : str
        ``'M'`` or ``'K'``.
    source, what : str
        The file and the matrix (``'mass matrix'``), named in errors.

    Returns
    -------
    (str or None, int)
        The name of the array to read (None for a sparse archive) and the dimension.

    """
    if {'format', 'shape', 'data'} <= set(members):
        data = members['data']
        if data.dtype.kind == 'c':
            raise _complex(source, what, f'sparse data of dtype {data.dtype}')
        shape = members['shape']
        if len(shape) != 2:
            raise ModelError(f'{what}: the sparse shape has {len(shape)} dimensions, not 2',
                             source)
        rows, cols = shape
        if rows != cols or rows <= 0:
            raise ModelError(f'{what} is not square (shape {rows} x {cols})', source)
        entries = data.nbytes // max(1, data.dtype.itemsize)
        check_fits(rows, cols, entries, source, what)
        return None, rows
    if which in members:
        name = which
    elif len(members) == 1:
        name = next(iter(members))
    else:
        raise ModelError(f'no array {which!r} (arrays: {", ".join(sorted(members))})', source)
    array = members[name]
    if array.dtype.kind == 'c':
        raise _complex(source, what, f'array {name!r} of dtype {array.dtype}')
    if array.dtype.kind not in 'fiub':
        raise ModelError(f'{what}: array {name!r} of dtype {array.dtype} is not numbers',
                         source)
    if len(array.shape) != 2 or array.shape[0] != array.shape[1] or array.shape[0] == 0:
        shown = ' x '.join(map(str, array.shape)) or 'a scalar'
        raise ModelError(f'{what} is not square (array {name!r} of shape {shown})', source)
    n = array.shape[0]
    check_fits(n, n, n * n, source, what, dense=True)
    return name, n


#: NASTRAN matrix types of an OP4 file: 1, 2 real (single, double), 3, 4 complex.
OP4_COMPLEX_TYPES = (3, 4)


def check_op4_matrix(name, size, mtype, source, what, square=True):
    """
    Check one OP4 matrix from the file's directory before it is read (dense, 8 bytes each).

    ``square=False``: a rectangular matrix (a recovery matrix) is accepted.

    Raises
    ------
    ModelError
        Naming ``source`` and the matrix: complex, not square, or too large for memory.

    """
    label = f'{what} {name.upper()}'
    if mtype in OP4_COMPLEX_TYPES:
        raise _complex(source, label, f'NASTRAN type {mtype}')
    rows, cols = (abs(int(v)) for v in size)
    if rows == 0 or cols == 0 or (square and rows != cols):
        raise ModelError(f'{label} is not square (shape {rows} x {cols})' if square else
                         f'{label} is empty', source)
    check_fits(rows, cols, rows * cols, source, label, dense=True)
