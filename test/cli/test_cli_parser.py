"""
The parser of one sub-command: the same arguments and messages as the whole parser.

``discus COMMAND ...`` builds the parser of that sub-command alone, without importing the
other sub-commands' modules.
"""

import ast
import gc
import subprocess
import sys

from discus_ros import cli
from discus_ros.core.inputs import config_file
import pytest

ARGV = [
    ['modes', 'm.yaml', '--count', '3', '--json'],
    ['modes', '--count', '0'],
    ['modes', '--bad'],
    ['modes', 'a', 'b'],
    ['modes', '--method', 'x'],
    ['modes', '--help'],
    ['simulate', '--help'],
]


def parse(parser, argv, capsys):
    """Return (namespace or exit status, stdout, stderr) of parsing ``argv``."""
    try:
        args = vars(parser.parse_args(argv))
        args.pop('_run')
        out = args
    except SystemExit as exc:
        out = exc.code
    captured = capsys.readouterr()
    return out, captured.out, captured.err


@pytest.mark.parametrize('argv', ARGV, ids=' '.join)
def test_the_parser_of_one_command_reads_as_the_whole(argv, capsys):
    assert parse(cli.build_parser(argv[0]), argv, capsys) == \
        parse(cli.build_parser(), argv, capsys)


def test_an_unknown_or_absent_command_gets_the_whole_parser(monkeypatch):
    assert cli.build_parser('nothing') is None
    monkeypatch.setitem(cli.COMMANDS, 'absent', ('discus_ros.commands.absent', 'not there'))
    assert cli.build_parser('absent') is None
    assert 'absent' not in cli.build_parser().format_help()


def test_only_the_named_command_is_imported():
    code = ('import sys\n'
            'from discus_ros.cli import main\n'
            'try:\n'
            '    main(["modes", "--help"])\n'
            'except SystemExit:\n'
            '    pass\n'
            'print(sorted(m for m in sys.modules if m.startswith("discus_ros.commands.")))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == \
        "['discus_ros.commands.common', 'discus_ros.commands.modes']"


def test_a_small_stations_modes_import_only_what_they_use():
    # Skylab (96 DOF: the dense eigensolver) needs neither the sparse solvers, nor the
    # response, control or plotting packages, nor ROS (issue 28: the CLI's start).
    code = ('import contextlib, io, sys\n'
            'from discus_ros.cli import main\n'
            'with contextlib.redirect_stdout(io.StringIO()):\n'
            f'    main(["modes", {str(config_file("skylab.yaml"))!r}, "--json"])\n'
            'print(sorted(m for m in sys.modules))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    loaded = set(ast.literal_eval(out.strip().splitlines()[-1]))
    assert 'discus_ros.core.modes.dense' in loaded
    unused = ('scipy.sparse.linalg', 'discus_ros.core.response', 'discus_ros.core.control',
              'discus_ros.core.plant', 'discus_ros.scene', 'matplotlib', 'rclpy', 'dask')
    assert not sorted(m for m in loaded if any(m == u or m.startswith(u + '.') for u in unused))


def test_the_command_line_of_the_process_freezes_the_collector_at_the_end(capsys):
    # Called with arguments (as tests and other programs do), nothing is frozen.
    before = gc.get_freeze_count()
    assert cli.main(['modes', str(config_file('skylab.yaml')), '--count', '2']) == 0
    assert gc.get_freeze_count() == before
    code = ('import gc, sys\n'
            'from discus_ros.cli import main\n'
            f'sys.argv = ["discus", "modes", {str(config_file("skylab.yaml"))!r}, "-n", "2"]\n'
            'status = main()\n'
            'print(status, gc.get_freeze_count() > 0)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == '0 True'
