"""
``discus`` commands given a FIFO or a device as an input file: one line, exit status 2, no hang.

Before, the FE cache hashed ``fe:`` files with a plain ``open()`` (even with
``DISCUS_FE_CACHE=off``): a FIFO hung the command. Each command is run as a user runs it
(a subprocess, a bounded wait); a FIFO a regression opened is released by the timeout.
"""

import os
import subprocess
import sys

import pytest
from repo_paths import ROOT

BOOM = os.path.join(ROOT, 'docs', 'fe-example')
OPTIONS = ['--stiffness', os.path.join(BOOM, 'boom_K.mtx'),
           '--grids', os.path.join(BOOM, 'boom_grids.csv'), '--boundary', '1',
           '--units', 'mm-kg-s']


def discus(*args, env=None):
    """Run ``python -m discus_ros.cli ARGS`` (at most 120 s); return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, **(env or {})))


def special(tmp_path, kind):
    if kind == '/dev/zero':
        return '/dev/zero', 'a character device'
    path = str(tmp_path / 'pipe.mtx')
    os.mkfifo(path)
    return path, 'a FIFO (named pipe)'


@pytest.mark.parametrize('cache', ['on', 'off'])
@pytest.mark.parametrize('kind', ['FIFO', '/dev/zero'])
@pytest.mark.parametrize('command', ['modes', 'simulate', 'import', 'check'])
def test_special_fe_file_is_one_line_and_exit_2(tmp_path, command, kind, cache):
    path, what = special(tmp_path, kind)
    env = {'DISCUS_CACHE_DIR': str(tmp_path / 'cache'),
           'DISCUS_FE_CACHE': 'on' if cache == 'on' else 'off'}
    if command in ('import', 'check'):
        args = [command, *(['matrices', '--name', 'boom', '--parent', 'hub']
                           if command == 'import' else ['matrices']), '--mass', path, *OPTIONS]
    else:
        model = tmp_path / 'station.yaml'
        model.write_text(
            'name: fe station\nmodules:\n'
            '  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], '
            'inertia: [9, 11, 13, 0, 0, 0]}\n'
            'appendages:\n  - name: boom\n    parent: hub\n    mount: {position: [0.5, 0, 0]}\n'
            f'    fe: {{format: matrices, mass: {path}, '
            f'stiffness: {os.path.join(BOOM, "boom_K.mtx")}, '
            f'grids: {os.path.join(BOOM, "boom_grids.csv")}, boundary: 1, units: mm-kg-s}}\n')
        args = [command, model] if command == 'modes' else [
            command, model, '--duration', '0.1', '--dt', '0.01']
    proc = discus(*args, env=env)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f'{path}: not a regular file ({what})' in lines[0], proc.stderr


@pytest.mark.parametrize('kind', ['FIFO', '/dev/zero'])
def test_special_launch_parameter_file_is_one_line_and_exit_2(tmp_path, kind):
    """The parameter file ``discus launch`` hands to the nodes (rcl reads it) is checked too."""
    path, what = special(tmp_path, kind)
    proc = discus('launch', '--params-file', path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.strip() == f'discus: error: {path}: not a regular file ({what})'
