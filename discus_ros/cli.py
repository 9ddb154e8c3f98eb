"""
The ``discus`` command line: offline modal analysis of station models.

Each sub-command lives in :mod:`discus_ros.commands` as a module with
``add_arguments(parser)`` and ``run(args) -> int``; heavy imports happen inside
``run`` so that ``discus --help`` stays fast. Errors of the core
(:class:`~discus_ros.core.errors.DiscusError`) are printed as one line on
stderr with exit status 2, never as a traceback.
"""

import argparse
import gc
import importlib
import sys

from discus_ros import __version__
from discus_ros.core.errors import DiscusError

#: name -> (module, one-line help). Modules that are not present are left out.
COMMANDS = {
    'modes': ('discus_ros.commands.modes', 'free-free modes of a station (table or JSON)'),
    'simulate': ('discus_ros.commands.simulate', 'forced response to constant wrenches'),
    'plant': ('discus_ros.commands.plant', 'the flexible plant (A, B, C, D) for control design'),
    'bode': ('discus_ros.commands.bode', 'Bode plot of the plant, the modes marked by name'),
    'random': ('discus_ros.commands.random',
               'random vibration: RMS, PSD and one-third-octave bands of any output, margins'),
    'plot': ('discus_ros.commands.plot', 'mode-shape, spectrum and energy pictures'),
    'csi': ('discus_ros.commands.csi',
            "control-structure interaction: a control loop's gain swept, margins"),
    'calibrate': ('discus_ros.commands.calibrate', 'fit model parameters to target frequencies'),
    'run': ('discus_ros.commands.run', 'run a node, as ros2 run discus_ros NODE would'),
    'launch': ('discus_ros.commands.launch', 'start both nodes with config/discus.yaml'),
    'lifecycle': ('discus_ros.commands.lifecycle',
                  'drive managed nodes (nodes, get, list, set), as ros2 lifecycle does'),
    'import': ('discus_ros.commands.import_fe',
               'an appendage entry from an FE model (matrices or NASTRAN OP4)'),
    'check': ('discus_ros.commands.check', 'model checks of an FE component or a model file'),
    'demo': ('discus_ros.commands.demo', 'both nodes on Skylab: modes, a docking impulse, loads'),
    'replay': ('discus_ros.commands.replay', "publish a bag's wrenches again on wrench"),
    'campaign': ('discus_ros.commands.campaign',
                 'dispersed runs over cases on Dask; campaign report DIR for statistics'),
    'call': ('discus_ros.commands.ros_call',
             'call a Trigger service (get_modes: the modes), as ros2 service call'),
    'echo': ('discus_ros.commands.ros_echo', "print a topic's messages, as ros2 topic echo"),
    'pub': ('discus_ros.commands.ros_pub', 'publish a wrench, as ros2 topic pub'),
    'topics': ('discus_ros.commands.ros_topics', 'list topics and types, as ros2 topic list -t'),
    'view': ('discus_ros.commands.view', 'the station in 3D: modes and a run, one HTML page'),
}


def build_parser(only=None):
    """
    Return the argument parser of ``discus`` with every available sub-command.

    With ``only`` (a name of :data:`COMMANDS`), the parser of that sub-command alone: the
    modules of the others are not imported (their imports cost a fresh process tens of
    milliseconds). None if its module is not present.
    """
    parser = argparse.ArgumentParser(
        prog='discus', description='Modal synthesis of space stations (the DISCUS method).')
    parser.add_argument('--version', action='version', version=f'discus_ros {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    for name, (module_name, help_text) in COMMANDS.items():
        if only is not None and name != only:
            continue
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:
                continue
            raise
        cmd = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
        if only is not None:
            return parser
    return None if only is not None else parser


def main(argv=None):
    """Entry point of the ``discus`` console script; returns the exit status."""
    own = argv is None          # the command line of this process, which ends after it
    argv = sys.argv[1:] if argv is None else list(argv)
    # A sub-command named first: only its module is imported (the others cannot be chosen).
    parser = build_parser(argv[0]) if argv and argv[0] in COMMANDS else None
    if parser is None:
        parser = build_parser()
    if argv and argv[0] in ('run', 'launch'):
        # Everything after the node name belongs to ROS (--ros-args ...): keep it unparsed.
        args, rest = parser.parse_known_args(argv)
        args.ros_args = rest
    else:
        args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except DiscusError as exc:
        print(f'discus: error: {exc}', file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        if own:
            # The process ends next: the collector need not walk every object of the
            # imported modules (SciPy's are many) again on the way out (0.05-0.1 s).
            gc.freeze()


if __name__ == '__main__':
    sys.exit(main())
