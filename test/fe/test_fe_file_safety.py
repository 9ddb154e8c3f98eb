"""
Every FE input file goes through the one safe reader before it is hashed or parsed.

A FIFO, ``/dev/zero``, a symbolic link to it or a directory named by an ``fe:`` source
(each file key of both formats), by ``discus import`` / ``discus check`` options, with the
FE cache on or off, is refused in one line naming the model file, the appendage and the
file, without blocking (a bounded wait: a FIFO opened for reading blocks for ever) and
without growing. An ``fe:`` mapping holding a YAML alias bomb (a billion shared items in a
few lines) is refused by its field before anything is keyed or quoted, in bounded memory.
"""

import os
import resource
import subprocess
import sys
import threading

from discus_ros.core.errors import ModelError
from discus_ros.core.fe import load_component
from discus_ros.core.model import load_model
import pytest
from repo_paths import ROOT

BOOM = os.path.join(ROOT, 'docs', 'fe-example')
OP4_DIR = None
try:
    import pyyeti
    OP4_DIR = os.path.join(os.path.dirname(pyyeti.__file__), 'tests', 'nas2cam_extseout')
except ImportError:     # pragma: no cover - the extra fe is in requirements.txt
    pass
#: The files of an fe: source of each format.
MATRICES = {'mass': os.path.join(BOOM, 'boom_M.mtx'),
            'stiffness': os.path.join(BOOM, 'boom_K.mtx'),
            'grids': os.path.join(BOOM, 'boom_grids.csv')}
OP4 = {'file': os.path.join(str(OP4_DIR), 'outboard.op4'),
       'boundary_grids': os.path.join(str(OP4_DIR), 'outboard.asm')}
KINDS = ('FIFO', '/dev/zero', 'symlink to /dev/zero', 'directory')


def model_text(files, fmt):
    """Return a model file with one appendage of an fe: source of ``files``."""
    extra = (', boundary: 1, units: mm-kg-s, mode_count: 4' if fmt == 'matrices' else
             ', units: mm-kg-s')
    spec = ', '.join(f'{k}: {v}' for k, v in files.items())
    return ('name: fe station\nmodules:\n'
            '  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], '
            'inertia: [9, 11, 13, 0, 0, 0]}\n'
            'appendages:\n  - name: boom\n    parent: hub\n    mount: {position: [0.5, 0, 0]}\n'
            f'    fe: {{format: {fmt}, {spec}{extra}}}\n')


def special(tmp_path, kind):
    """Make a special file of ``kind`` in ``tmp_path``; return its path and what it is."""
    path = tmp_path / 'special.dat'
    if kind == 'FIFO':
        os.mkfifo(path)
        return str(path), 'a FIFO (named pipe)'
    if kind == '/dev/zero':
        return '/dev/zero', 'a character device'
    if kind == 'symlink to /dev/zero':
        os.symlink('/dev/zero', path)
        return str(path), 'a character device'
    path.mkdir()
    return str(path), 'a directory'


def bounded(call, path):
    """Run ``call()`` in a thread with a bounded wait; return what it raised."""
    done = {}

    def run():
        try:
            call()
        except Exception as exc:  # noqa: B902 - the test looks at it
            done['error'] = exc
    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(60.0)
    if worker.is_alive():
        if os.path.exists(path) and not os.path.isdir(path):
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))      # release a FIFO
        pytest.fail(f'blocked on {path}')
    return done.get('error')


def cases():
    for key in MATRICES:
        for kind in KINDS:
            yield pytest.param('matrices', key, kind, id=f'matrices-{key}-{kind}')
    if OP4_DIR is not None:
        for key in OP4:
            for kind in KINDS:
                yield pytest.param('op4', key, kind, id=f'op4-{key}-{kind}')


@pytest.mark.parametrize('cache', ['cache on', 'cache off'])
@pytest.mark.parametrize('fmt, key, kind', list(cases()))
def test_special_fe_file_in_a_model_is_refused_at_once(tmp_path, monkeypatch, cache, fmt, key,
                                                       kind):
    monkeypatch.setenv('DISCUS_CACHE_DIR', str(tmp_path / 'cache'))
    if cache == 'cache off':
        monkeypatch.setenv('DISCUS_FE_CACHE', 'off')
    else:
        monkeypatch.delenv('DISCUS_FE_CACHE', raising=False)
    files = dict(MATRICES if fmt == 'matrices' else OP4)
    files[key], what = special(tmp_path, kind)
    model = tmp_path / 'station.yaml'
    model.write_text(model_text(files, fmt))
    error = bounded(lambda: load_model(model), files[key])
    assert isinstance(error, ModelError)
    text = str(error)
    assert text.startswith(f"{model}: appendage 'boom', field 'fe': {files[key]}: "
                           f'not a regular file ({what})'), text
    assert '\n' not in text
    assert not (tmp_path / 'cache' / 'fe').exists() or not any(
        (tmp_path / 'cache' / 'fe').iterdir())


@pytest.mark.parametrize('fmt, key, kind', list(cases()))
def test_special_file_as_import_option_is_refused_at_once(tmp_path, fmt, key, kind):
    """``discus import`` and ``discus check`` read through load_component: the same reader."""
    files = dict(MATRICES if fmt == 'matrices' else OP4)
    files[key], what = special(tmp_path, kind)
    spec = dict(files, format=fmt, units='mm-kg-s',
                **({'boundary': 1} if fmt == 'matrices' else {}))
    error = bounded(lambda: load_component(spec), files[key])
    assert isinstance(error, ModelError)
    assert str(error) == f'{files[key]}: not a regular file ({what})'


def alias_bomb(levels=9, width=10):
    """Return YAML notes defining ``*l<levels-1>``: width**levels shared leaves (1e9)."""
    lines = ['    notes:', f'      l0: &l0 [{", ".join(["1"] * width)}]']
    for i in range(1, levels):
        lines.append(f'      l{i}: &l{i} [{", ".join([f"*l{i - 1}"] * width)}]')
    return '\n'.join(lines) + '\n'


def limit_memory():
    """Cap the child's address space (4 GiB): a regression fails, it cannot take the machine."""
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))


@pytest.mark.parametrize('field, value, message', [
    ('nodes', '*l8', "field 'fe.nodes[0]': expected a grid id from"),
    ('mode_count', '*l8', "field 'fe.mode_count': expected a whole number >= 1, got [[["),
    ('units', '*l8', "field 'fe.units': expected a non-empty string, got list"),
    ('boundary', '*l8', "field 'fe.boundary[0]': expected a grid id from"),
    ('reference_point', '[*l8, *l8, *l8]',
     "field 'fe.reference_point[0]': expected a number, got list [[["),
    ('format', '*l8', "field 'fe.format': expected matrices or op4, got list"),
    ('extra', '*l8', "field 'fe.extra': unknown key"),
], ids=['nodes', 'mode_count', 'units', 'boundary', 'reference_point', 'format', 'extra'])
def test_alias_bomb_in_an_fe_key_is_refused_by_its_field(tmp_path, field, value, message):
    text = model_text(MATRICES, 'matrices')
    if field == 'format':
        text = text.replace('format: matrices', f'format: {value}')
    elif field in ('boundary', 'mode_count', 'units'):
        old = {'boundary': 'boundary: 1', 'mode_count': 'mode_count: 4',
               'units': 'units: mm-kg-s'}[field]
        text = text.replace(old, f'{field}: {value}')
    else:
        text = text.replace('mode_count: 4', f'mode_count: 4, {field}: {value}')
    model = tmp_path / 'station.yaml'
    model.write_text(text.replace('    fe: ', alias_bomb() + '    fe: '))   # anchors first
    env = dict(os.environ, DISCUS_CACHE_DIR=str(tmp_path / 'cache'))
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'modes', str(model)],
                          capture_output=True, text=True, timeout=300, env=env,
                          preexec_fn=limit_memory)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and len(lines[0]) < 600, proc.stderr[-2000:]
    assert f"{model}: appendage 'boom', {message}" in lines[0], lines[0]


def test_random_bytes_as_a_grid_table_are_one_model_error():
    """Random bytes (a line break inside a field made csv raise its own error) are refused."""
    import random
    from discus_ros.core.fe import read_grid_table
    rng = random.Random(2412)
    for case in range(300):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 2048)))
        with pytest.raises(ModelError) as info:
            read_grid_table('grids.csv', data)
        assert str(info.value).startswith('grids.csv: ') and '\n' not in str(info.value)
    with pytest.raises(ModelError, match=r'^grids.csv: grid table: not a CSV table \('):
        read_grid_table('grids.csv', b'id,x,y,z\n1,0\r0,0,0\n')
