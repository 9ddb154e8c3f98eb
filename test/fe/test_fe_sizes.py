"""
FE files sized by their headers, and complex matrices: refused before the data is allocated.

A Matrix Market size line, the ``.npy`` header and zip directory entry of an ``.npz`` member,
the directory of an OP4 file and the lines of a grid table say how much memory reading them
takes. Each class of lie or excess (a header the file cannot hold, a matrix that cannot fit,
a complex element type, an id beyond 64 bits, a binary grid table, a coordinate of 1e300) is
tried here as a table of bad inputs: one :class:`ModelError` line naming the file, and the
peak memory of the refusal (``tracemalloc``) a small fraction of what the header declares.
The memory estimate itself is checked against the peak measured while reading real matrices.
"""

import io
import os
import re
import subprocess
import sys
import tracemalloc
import zipfile

from discus_ros.core.errors import ModelError
from discus_ros.core.fe import (load_component, read_bytes_estimate, read_grid_table, read_matrix,
                                read_op4)
from discus_ros.core.frames import rpy_to_matrix
from discus_ros.core.inputs import memory
from fe_reference import beam_matrices
import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FE_EXAMPLE = os.path.join(ROOT, 'docs', 'fe-example')
PROPS = {'e_mod': 7.0e10, 'g_mod': 2.6e10, 'area': 2.0e-3, 'iy': 4.0e-7, 'iz': 9.0e-7,
         'j_torsion': 6.0e-7, 'rho': 2700.0}
#: Peak memory a refusal may take (bytes): the file's bytes and the parse of its header.
REFUSAL_PEAK = 4 * 2 ** 20


def refused(call, path):
    """Run ``call``; return its one-line ModelError message (checked to name ``path``)."""
    tracemalloc.start()
    try:
        with pytest.raises(ModelError) as info:
            call()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    text = str(info.value)
    assert '\n' not in text and text.startswith(f'{path}: '), text
    assert peak < REFUSAL_PEAK, f'{peak} bytes allocated before the refusal: {text}'
    return text


# ----------------------------------------------------------------------------- Matrix Market

BANNER = '%%MatrixMarket matrix coordinate real symmetric\n'
MTX_CASES = [
    # (file text, message) -- every kind of size line a header can lie with.
    ('1000000000 1000000000 1\n1 1 1.0\n', r'mass matrix of 1000000000 x 1000000000 with 2 '
                                           r'stored entries needs about .* of memory'),
    ('100000 100000 1000000000\n1 1 1.0\n', r'declares 1000000000 entries of a 100000 x '
                                            r'100000 matrix but the 8 bytes after it hold at '
                                            r'most 1'),
    ('3 3 10\n1 1 1.0\n', r'declares 10 entries in a 3 x 3 matrix'),
    ('3 4 1\n1 1 1.0\n', r'mass matrix is not square \(shape 3 x 4\)'),
    ('0 0 0\n', r'mass matrix is not square \(shape 0 x 0\)'),
    ('-1 -1 1\n1 1 1.0\n', r'line 3: expected the size line "rows cols entries" \(3 whole '
                           r'numbers >= 0\)'),
    ('a b c\n', r'expected the size line'),
    ('1e9 1e9 1\n', r'expected the size line'),
    ('3 3\n', r'expected the size line'),
    ('9' * 5000 + ' 1 1\n', r"expected the size line .*got '9{57}\.\.\.'"),
    ('% only comments\n%\n', r'no size line after the Matrix Market header'),
]


@pytest.mark.parametrize('body, message', MTX_CASES,
                         ids=[f'mtx-{k}' for k in range(len(MTX_CASES))])
def test_matrix_market_size_line_lies_are_refused_before_allocating(tmp_path, body, message):
    path = tmp_path / 'M.mtx'
    path.write_text(BANNER + '% a comment\n' + body)
    text = refused(lambda: read_matrix(str(path), 'M'), path)
    assert re.search(message, text), text


@pytest.mark.parametrize('banner, message', [
    ('%%MatrixMarket matrix coordinate complex general', r'complex \(Matrix Market field '
                                                         r'complex, symmetry general\)'),
    ('%%MatrixMarket matrix coordinate COMPLEX symmetric', r'is complex'),
    ('%%MatrixMarket matrix coordinate real hermitian', r'is complex'),
    ('%%MatrixMarket matrix array complex general', r'is complex'),
    ('%%MatrixMarket matrix coordinate quaternion general', r'unsupported Matrix Market header'),
    ('%%MatrixMarket matrix banded real general', r'unsupported Matrix Market header'),
    ('%%MatrixMarket vector coordinate real general', r'not a Matrix Market file'),
    ('MatrixMarket matrix coordinate real general', r'not a Matrix Market file'),
    ('\x00\x01\x02 binary', r'not a Matrix Market file'),
])
def test_matrix_market_element_types_other_than_real_are_refused(tmp_path, banner, message):
    path = tmp_path / 'K.mtx'
    path.write_bytes(banner.encode('latin-1') + b'\n2 2 2\n1 1 1.0 0.5\n2 2 1.0 0.0\n')
    text = refused(lambda: read_matrix(str(path), 'K'), path)
    assert re.search(message, text) and 'stiffness matrix' in text, text


def test_array_layout_declaring_more_than_the_file_holds(tmp_path):
    path = tmp_path / 'M.mtx'
    path.write_text('%%MatrixMarket matrix array real general\n100000 100000\n1.0\n')
    text = refused(lambda: read_matrix(str(path), 'M'), path)
    assert 'declares 10000000000 entries' in text


def test_a_header_that_fits_is_read_and_one_that_does_not_is_refused(tmp_path, monkeypatch):
    # The guard compares the estimate with the memory available: the shipped boom reads, and
    # with 1 kB available the same file is refused by its header alone.
    boom = os.path.join(FE_EXAMPLE, 'boom_M.mtx')
    assert read_matrix(boom, 'M').shape == (66, 66)
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 1000)
    text = refused(lambda: read_matrix(boom, 'M'), boom)
    assert 'mass matrix of 66 x 66 with' in text and 'of memory, 800 B available' in text


def banded(n, offsets=(1, 2, 6, 12)):
    """Return a symmetric banded sparse matrix of order n."""
    upper = sp.diags([np.full(n - k, 0.1) for k in offsets], list(offsets), shape=(n, n))
    return (sp.identity(n) * 10.0 + upper + upper.T).tocoo()


@pytest.mark.parametrize('layout', ['coordinate-symmetric', 'coordinate-general', 'npz-csr',
                                    'npz-dense'])
def test_the_estimate_bounds_the_measured_peak_of_reading(tmp_path, layout):
    # Independent: tracemalloc's peak while the reader runs (numpy reports its buffers).
    n = 600 if layout == 'npz-dense' else 60000
    mat = banded(n)
    path = tmp_path / ('M.npz' if layout.startswith('npz') else 'M.mtx')
    if layout.startswith('coordinate'):
        scipy.io.mmwrite(path, mat, symmetry=layout.split('-')[1])
    elif layout == 'npz-csr':
        sp.save_npz(path, mat.tocsr())
    else:
        np.savez(path, M=mat.toarray())
    tracemalloc.start()
    try:
        got = read_matrix(str(path), 'M')
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert abs(got - mat).max() == 0.0
    dense = layout == 'npz-dense'
    estimate = read_bytes_estimate(n, n, n * n if dense else mat.nnz, dense=dense)
    # The estimate covers the peak, and is not a gross overestimate (within 10 times).
    assert peak <= estimate <= 10 * peak, (peak, estimate)


# ----------------------------------------------------------------------------- .npz

def npz_with(tmp_path, members, name='M.npz'):
    """Write an .npz (a zip of .npy members): name -> bytes of the member."""
    path = tmp_path / name
    with zipfile.ZipFile(path, 'w', zipfile.ZIP_DEFLATED) as archive:
        for member, data in members.items():
            archive.writestr(member + '.npy', data)
    return path


def npy_header(shape, descr='<f8', payload=b''):
    """Return the bytes of an .npy file whose header declares ``shape`` (data: ``payload``)."""
    from numpy.lib import format as npy
    out = io.BytesIO()
    npy.write_array_header_1_0(out, {'descr': descr, 'fortran_order': False, 'shape': shape})
    return out.getvalue() + payload


def npy(array):
    """Return the .npy bytes of an array."""
    out = io.BytesIO()
    np.save(out, array)
    return out.getvalue()


NPZ_CASES = [
    ({'M': npy_header((100000, 100000), payload=b'\0' * 64)},
     r"array 'M': its header declares \(100000, 100000\) float64 \(80000000000 bytes\) but "
     r'the member holds 192 bytes'),
    ({'M': npy(np.eye(3) * (1 + 1j))},
     r"mass matrix is complex \(array 'M' of dtype complex128\)"),
    ({'M': npy(np.eye(3, dtype=np.complex64))}, r'is complex'),
    ({'M': npy(np.zeros((3, 3, 3)))}, r"mass matrix is not square \(array 'M' of shape "
                                      r'3 x 3 x 3\)'),
    ({'M': npy(np.zeros((3, 4)))}, r'is not square'),
    ({'M': npy(np.array(1.0))}, r'is not square \(array .M. of shape a scalar\)'),
    ({'M': npy(np.array([['a']]))}, r'is not numbers'),
    ({'M': npy_header((2, 2), descr='|O', payload=b'\0' * 32)}, r'an object array'),
    ({'M': b'not an npy member'}, r"array 'M': not an .npy array"),
    ({'A': npy(np.eye(3)), 'B': npy(np.eye(3))}, r"no array 'M' \(arrays: A, B\)"),
    ({'format': npy(np.array('csr')), 'shape': npy(np.array([3, 3])),
      'data': npy(np.ones(3) * 1j), 'indices': npy(np.arange(3)),
      'indptr': npy(np.arange(4))}, r'complex \(sparse data of dtype complex128\)'),
    ({'format': npy(np.array('csr')), 'shape': npy(np.array([10 ** 12, 10 ** 12])),
      'data': npy(np.ones(3)), 'indices': npy(np.arange(3)),
      'indptr': npy(np.arange(4))}, r'mass matrix of 1000000000000 x 1000000000000 with 3 '
                                    r'stored entries needs about .* of memory'),
    ({'format': npy(np.array('csr')), 'shape': npy(np.array([3, 4])),
      'data': npy(np.ones(3)), 'indices': npy(np.arange(3)),
      'indptr': npy(np.arange(4))}, r'not square \(shape 3 x 4\)'),
]


@pytest.mark.parametrize('members, message', NPZ_CASES,
                         ids=[f'npz-{k}' for k in range(len(NPZ_CASES))])
def test_npz_members_are_checked_before_unpacking(tmp_path, members, message):
    path = npz_with(tmp_path, members)
    text = refused(lambda: read_matrix(str(path), 'M'), path)
    assert re.search(message, text), text


def test_not_a_zip_archive(tmp_path):
    path = tmp_path / 'M.npz'
    path.write_bytes(b'PK\x03\x04 truncated')
    text = refused(lambda: read_matrix(str(path), 'M'), path)
    assert 'not an .npz file' in text


def test_a_compressed_member_is_refused_by_its_directory_size(tmp_path, monkeypatch):
    # 72 MB of zeros unpacked from a file of about 70 kB (the .npz of the issue: 3 MB for
    # 3.2 GB): refused from the zip directory and the .npy header before anything is unpacked.
    path = tmp_path / 'M.npz'
    np.savez_compressed(path, M=np.zeros((3000, 3000)))
    assert path.stat().st_size < 200_000
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 50 * 2 ** 20)
    text = refused(lambda: read_matrix(str(path), 'M'), path)
    assert 'mass matrix of 3000 x 3000 with 9000000 stored entries needs about' in text
    monkeypatch.undo()
    with pytest.raises(ModelError, match='mass matrix is zero'):      # read, then checked
        read_matrix(str(path), 'M')


# ----------------------------------------------------------------------------- OP4

def op4_file(tmp_path, mats, binary, name='c.op4'):
    """Write an OP4 file with pyYeti."""
    from pyyeti.nastran import op4
    path = tmp_path / name
    op4.write(str(path), mats, binary=binary)
    return path


@pytest.mark.parametrize('binary', [True, False], ids=['binary', 'ascii'])
@pytest.mark.parametrize('which', ['maa', 'kaa'])
def test_complex_op4_matrices_are_refused_by_name(tmp_path, binary, which):
    n = 12
    mats = {'maa': np.eye(n), 'kaa': np.eye(n) * 100.0}
    mats[which] = mats[which] * (1 + 0.5j)
    path = op4_file(tmp_path, mats, binary)
    text = refused(lambda: read_op4(str(path)), path)
    what = 'mass' if which == 'maa' else 'stiffness'
    assert f'{what} matrix {which.upper()} is complex (NASTRAN type ' in text, text


def test_op4_directory_declaring_a_huge_matrix(tmp_path):
    # An ASCII OP4 whose MAA header and column records are edited to 10^6 x 10^6.
    n = 6
    path = op4_file(tmp_path, {'maa': np.eye(n), 'kaa': np.eye(n) * 100.0}, False, 'r.op4')
    lines = path.read_text().split('\n')
    lines[0] = '%8d%8d' % (10 ** 6, 10 ** 6) + lines[0][16:]
    end = next(k for k, line in enumerate(lines) if line.startswith('%8d%8d' % (n + 1, 1)))
    lines[end] = '%8d' % (10 ** 6 + 1) + lines[end][8:]
    path.write_text('\n'.join(lines))
    text = refused(lambda: read_op4(str(path)), path)
    assert 'mass matrix MAA of 1000000 x 1000000 with 1000000000000 stored entries needs' in text


def test_op4_non_square_and_unnamed_pairs(tmp_path):
    path = op4_file(tmp_path, {'maa': np.ones((6, 4)), 'kaa': np.eye(6)}, True)
    assert 'mass matrix MAA is not square (shape 6 x 4)' in refused(
        lambda: read_op4(str(path)), path)
    path = op4_file(tmp_path, {'m1': np.eye(6), 'k1': np.eye(6)}, True, 'n.op4')
    assert 'no mass/stiffness pair found' in refused(lambda: read_op4(str(path)), path)
    assert 'no matrix MXX (matrices: M1, K1)' in refused(
        lambda: read_op4(str(path), 'mxx', 'k1'), path)


# ----------------------------------------------------------------------------- grid tables

GRID_CASES = [
    ('id,x,y,z\n99999999999999999999,0,0,0\n',
     r'row 2: grid id 99999999999999999999 is beyond the 64-bit range'),
    ('id,x,y,z\n-9999999999999999999,0,0,0\n', r'beyond the 64-bit range'),
    ('id,x,y,z\nabc,0,0,0\n', r"row 2: grid id 'abc' is not a whole number"),
    ('id,x,y,z\n1.5,0,0,0\n', r"grid id '1.5' is not a whole number"),
    ('id,x,y,z\n1,1e300,0,0\n', r'row 2: coordinate 1e\+300 beyond 1e\+09 \(FE length units\)'),
    ('id,x,y,z\n1,0,0,-2e9\n', r'coordinate 2e\+09 beyond'),
    ('id,x,y,z\n1,0,inf,0\n', r'row 2: non-finite value'),
    ('id,x,y,z\n1,0,nan,0\n', r'non-finite value'),
    ('id,x,y,z\n1,0,0,x\n', r'row 2: not a number'),
    ('id,x,y,z,roll,pitch,yaw\n1,0,0,0,90,0,0\n', r'roll, pitch, yaw beyond 2 pi rad '
                                                  r'\(in degrees\?\)'),
    ('id,x,y,z\n1,0,0\n', r'row 2: 3 values, the header has 4'),
    ('id,x,y,z\n1,0,0,0\n1,1,0,0\n', r'duplicate grid id 1'),
    ('id,x,y\n1,0,0\n', r"no column 'z'"),
    ('id,' + 'w' * 5000 + '\n', r"no column 'x' .* got id,w+\.\.\.\)$"),
    ('id,x,y,z\n1,0,0,0\x00\n', r'not a text file \(a NUL byte at offset 16'),
    ('# only a comment\n', r'empty grid table'),
    ('id,x,y,z\n', r'has no grids'),
]


@pytest.mark.parametrize('text, message', GRID_CASES,
                         ids=[f'grid-{k}' for k in range(len(GRID_CASES))])
def test_bad_grid_tables_are_one_line(tmp_path, text, message):
    path = tmp_path / 'grids.csv'
    path.write_text(text)
    got = refused(lambda: read_grid_table(str(path)), path)
    assert re.search(message, got), got


def test_binary_grid_table(tmp_path):
    path = tmp_path / 'grids.csv'
    path.write_bytes(np.random.default_rng(3).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    got = refused(lambda: read_grid_table(str(path)), path)
    assert 'not a text file' in got or 'grid table' in got


def test_grid_table_memory_is_checked_before_the_rows(tmp_path, monkeypatch):
    path = tmp_path / 'grids.csv'
    path.write_text('id,x,y,z\n' + ''.join(f'{i},{i},0,0\n' for i in range(1, 2001)))
    assert len(read_grid_table(str(path))) == 2000
    monkeypatch.setattr(memory, 'available_memory_bytes', lambda: 100_000)
    got = refused(lambda: read_grid_table(str(path)), path)
    assert 'grid table of 2002 lines needs about' in got


def test_grid_rotations_are_the_frames_rpy_matrices(tmp_path):
    rng = np.random.default_rng(11)
    rpy = rng.uniform(-np.pi, np.pi, (50, 3))
    path = tmp_path / 'grids.csv'
    path.write_text('id,x,y,z,roll,pitch,yaw\n' + ''.join(
        f'{k + 1},0,0,0,{r!r},{p!r},{y!r}\n' for k, (r, p, y) in enumerate(rpy)))
    table = read_grid_table(str(path))
    want = np.array([rpy_to_matrix(v) for v in rpy])
    assert np.max(np.abs(table.rotations - want)) < 1e-15      # a few ulps of 1


def test_matrix_dimension_checked_against_the_grids_before_its_data(tmp_path):
    # 7 grids give 42 DOF; a mass matrix header of 10^8 is refused by that, not by memory.
    pts = np.outer(np.linspace(0.0, 2.0, 7), [1.0, 0.0, 0.0])
    k, m = beam_matrices(pts, [0.0, 1.0, 0.0], PROPS)
    (tmp_path / 'g.csv').write_text('id,x,y,z\n' + ''.join(
        f'{i + 1},{p[0]},{p[1]},{p[2]}\n' for i, p in enumerate(pts)))
    scipy.io.mmwrite(tmp_path / 'K.mtx', sp.coo_matrix(k))
    (tmp_path / 'M.mtx').write_text(BANNER + '100000000 100000000 1\n1 1 1.0\n')
    spec = {'format': 'matrices', 'mass': str(tmp_path / 'M.mtx'),
            'stiffness': str(tmp_path / 'K.mtx'), 'grids': str(tmp_path / 'g.csv'),
            'boundary': 1, 'units': 'SI'}
    text = refused(lambda: load_component(spec), tmp_path / 'g.csv')
    assert text.endswith('7 grids give 42 DOF (6 per grid) but the matrices have 100000000')


@pytest.mark.parametrize('field, value, message', [
    ('nodes', [2, 2], r"field 'fe.nodes\[1\]': grid 2 given twice"),
    ('nodes', [2 ** 70], r"field 'fe.nodes\[0\]': expected a grid id from"),
    ('boundary', [2 ** 64], r"field 'fe.boundary\[0\]': expected a grid id"),
    ('reference_point', [1e300, 0, 0], r"field 'fe.reference_point': coordinate 1e\+300 "
                                       r'beyond 1e\+09'),
])
def test_fe_source_values_in_a_model_file(tmp_path, field, value, message):
    from discus_ros.core.model import load_model
    import yaml
    spec = {'format': 'matrices', 'mass': os.path.join(FE_EXAMPLE, 'boom_M.mtx'),
            'stiffness': os.path.join(FE_EXAMPLE, 'boom_K.mtx'),
            'grids': os.path.join(FE_EXAMPLE, 'boom_grids.csv'), 'boundary': 1,
            'units': 'mm-kg-s', field: value}
    model = {'name': 'hub', 'modules': [{'name': 'hub', 'mass': 60.0,
                                         'center_of_mass': [0, 0, 0],
                                         'inertia': [9.0, 11.0, 13.0, 0, 0, 0]}],
             'appendages': [{'name': 'boom', 'parent': 'hub', 'fe': spec}]}
    path = tmp_path / 'station.yaml'
    path.write_text(yaml.safe_dump(model))
    with pytest.raises(ModelError) as info:
        load_model(str(path))
    text = str(info.value)
    assert '\n' not in text and text.startswith(f'{path}: ')
    assert re.search(message, text), text


# ----------------------------------------------------------------------------- command line

def discus(*args, cwd=ROOT):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=120)


def _files(tmp_path):
    """Write the bad input files of the command-line table; return their paths."""
    files = {'big': tmp_path / 'big.mtx', 'cplx': tmp_path / 'cplx.mtx',
             'gid': tmp_path / 'gid.csv', 'gbin': tmp_path / 'gbin.csv',
             'g300': tmp_path / 'g300.csv', 'npzc': tmp_path / 'c.npz'}
    files['big'].write_text(BANNER + '1000000000 1000000000 1\n1 1 1.0\n')
    files['cplx'].write_text('%%MatrixMarket matrix coordinate complex symmetric\n'
                             '2 2 2\n1 1 1.0 0.5\n2 2 1.0 0.0\n')
    files['gid'].write_text('id,x,y,z\n99999999999999999999,0,0,0\n')
    files['gbin'].write_bytes(b'id,x,y,z\n\x00\xff\xfe binary')
    files['g300'].write_text('id,x,y,z\n1,1e300,0,0\n')
    np.savez(files['npzc'], M=np.eye(66) * 1j, K=np.eye(66))
    return files


BOOM = {'--mass': os.path.join(FE_EXAMPLE, 'boom_M.mtx'),
        '--stiffness': os.path.join(FE_EXAMPLE, 'boom_K.mtx'),
        '--grids': os.path.join(FE_EXAMPLE, 'boom_grids.csv'), '--boundary': '1'}
CLI_CASES = [
    # (options replaced in the boom's import command, file named, message)
    ({'--mass': 'big'}, 'big', r'mass matrix of 1000000000 x 1000000000 .* of memory'),
    ({'--stiffness': 'cplx'}, 'cplx', r'stiffness matrix is complex'),
    ({'--mass': 'npzc'}, 'npzc', r"mass matrix is complex \(array 'M'"),
    ({'--grids': 'gid'}, 'gid', r'grid id 99999999999999999999 is beyond the 64-bit range'),
    ({'--grids': 'gbin'}, 'gbin', r'not a text file'),
    ({'--grids': 'g300'}, 'g300', r'coordinate 1e\+300 beyond'),
    ({'--nodes': '6,6'}, None, r'^discus: error: --nodes: grid 6 given twice$'),
    ({'--boundary': '1,1'}, None, r'--boundary: grid 1 given twice'),
    ({'--boundary': '99999999999999999999'}, None, r'--boundary: grid id .* 64-bit range'),
    ({'--reference-point': '1e300,0,0'}, None, r'--reference-point: coordinate 1e\+300 '
                                               r'beyond 1e\+09'),
]


@pytest.mark.parametrize('command', ['import', 'check'])
@pytest.mark.parametrize('options, named, message', CLI_CASES,
                         ids=[f'cli-{k}' for k in range(len(CLI_CASES))])
def test_cli_refuses_in_one_line(tmp_path, command, options, named, message):
    files = _files(tmp_path)
    given = dict(BOOM)
    given.update({k: str(files[v]) if v in files else v for k, v in options.items()})
    args = [command, 'matrices'] + [x for kv in given.items() for x in kv] + ['--units',
                                                                              'mm-kg-s']
    if command == 'import':
        args += ['--name', 'boom', '--parent', 'hub', '-o', tmp_path / 'out.yaml']
    proc = discus(*args)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert 'Traceback' not in proc.stderr and proc.stdout == ''
    assert re.search(message, lines[0]), lines[0]
    if named:
        assert str(files[named]) in lines[0]
    assert not (tmp_path / 'out.yaml').exists()
