"""Helpers shared by the ``discus`` sub-commands."""

import argparse


def add_model_argument(parser):
    """Add the optional positional MODEL argument (default: the packaged model)."""
    parser.add_argument('model', nargs='?', metavar='MODEL',
                        help='station model file (YAML); default: the packaged Skylab model')


def load_station(path):
    """
    Load the station model file ``path`` for solving it on this machine.

    Validation (:func:`~discus_ros.core.model.load_model`), then the memory
    guard (:func:`~discus_ros.core.modes.memory.check_memory`): a model too large
    for this host's memory is refused with one ModelError line.
    """
    from discus_ros.core.modes import check_memory
    from discus_ros.core.model import load_model
    station = load_model(path)
    check_memory(station)
    return station


def load(args):
    """Load the model named by ``args.model`` (or the packaged default), memory-checked."""
    from discus_ros.core.inputs import default_model_path
    return load_station(args.model if args.model else default_model_path())


def _argument():
    """Location of argparse type values: errors are argparse's (usage line, exit status 2)."""
    from discus_ros.core.inputs import CommandLine
    return CommandLine(argparse.ArgumentTypeError)


def positive_int(text):
    """Argparse type: an integer >= 1."""
    from discus_ros.core.inputs import parse_count
    return parse_count(text, _argument())


def positive_float(text):
    """Argparse type: a finite number > 0."""
    from discus_ros.core.inputs import parse_number
    return parse_number(text, _argument(), positive=True, must='a finite number > 0')


def number(text, option, positive=False, nonnegative=False):
    """Return the number ``text`` of ``option`` (None stays None); InputError naming it."""
    if text is None:
        return None
    from discus_ros.core.inputs import CommandLine, parse_number
    return parse_number(text, CommandLine(), option, positive=positive, nonnegative=nonnegative)


def count(text, option, lo=1):
    """Return the integer ``text`` of ``option``, at least ``lo``; InputError naming it."""
    from discus_ros.core.inputs import CommandLine, parse_count
    return parse_count(text, CommandLine(), option, lo=lo)


def figure_size(text):
    """Return ``--size WIDTHxHEIGHT`` (pixels) as checked by the plotting module."""
    from discus_ros.core.errors import InputError
    parts = str(text).lower().split('x')
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise InputError(f'--size: expected WIDTHxHEIGHT in pixels (e.g. 1200x900), '
                         f'got {text!r}')
    from discus_ros.plotting import check_size
    return check_size((int(parts[0]), int(parts[1])))


def add_response_model_options(parser, plant=False):
    """
    Add ``--damping``, ``--modes``, ``--no-residual``, ``--pose-reference``: the response model.

    The options of :class:`~discus_ros.core.response.ResponseModel` that ``discus simulate``
    and the plant commands share; ``plant`` words them for a state-space plant (``--modes
    0`` keeps the rigid-body modes only, the poses are those of ``--flex-only``).
    """
    parser.add_argument('--damping', metavar='Z',
                        help='modal damping ratio of every elastic mode (default: the damping '
                             'given in the model file, else 0.005)')
    parser.add_argument('--modes', metavar='N',
                        help='retained elastic modes (default: all; 0: rigid-body modes only, '
                             'the static correction in D)' if plant else
                        'retained elastic modes (default: all)')
    parser.add_argument('--no-residual', action='store_true',
                        help='no static correction of the truncated modes'
                             + (' in D' if plant else ''))
    parser.add_argument('--pose-reference', choices=('primary', 'mean_axes'), default='primary',
                        help=("flex-only poses relative to the primary module's body (default) "
                              "or in the station's mean axes") if plant else
                        ("poses relative to the primary module's body (default), or in the "
                         "station's mean axes (frame <primary>/mean_axes)"))


def add_configuration_options(parser, what='the modes', scenario_state=True):
    """
    Add ``--dock``, ``--angle``, ``--scenario`` and ``--at``: the configuration analysed.

    ``what`` names the result in the help (``'the plant'``); ``scenario_state=False`` leaves
    ``--scenario``/``--at`` out. Resolved by :func:`configured`.
    """
    group = parser.add_argument_group("configuration (default: the model file's)")
    group.add_argument('--dock', action='append', default=[], metavar='VEHICLE',
                       help=f'{what} with this vehicle docked (repeatable)')
    group.add_argument('--angle', action='append', default=[], metavar='APPENDAGE=RAD',
                       help=f'{what} with an articulated appendage at this angle (repeatable)')
    if not scenario_state:
        return
    group.add_argument('--scenario', metavar='FILE', dest='state_scenario',
                       help=f'{what} in the configuration of this scenario at --at T (its '
                            'dockings, undockings and angles up to T; --dock and --angle '
                            'then apply on top)')
    group.add_argument('--at', metavar='T', dest='state_time',
                       help='the time (s) of --scenario (events at T included)')


def configured(station, args, label=False):
    """
    Return the station of the configuration named by ``args`` (:func:`add_configuration_options`).

    The model file's configuration when no option is given (the same object). With
    ``label``, the station's name says the configuration (``Skylab (docked: Rescue_CSM;
    OWS_SA_1 0.3 rad)``): it then names the plant file, the pictures' titles.
    """
    from discus_ros.core.errors import InputError
    from discus_ros.core.inputs import CommandLine, parse_number
    docked, angles = list(args.dock), list(args.angle)
    scenario_file = getattr(args, 'state_scenario', None)
    at = getattr(args, 'state_time', None)
    if (scenario_file is None) != (at is None):
        raise InputError('--scenario FILE and --at T go together')
    if not docked and not angles and scenario_file is None:
        return station
    from dataclasses import replace

    from discus_ros.core.response import configured_station, initial_configuration
    if scenario_file is not None:
        from discus_ros.core.scenario import configuration_at, load_scenario
        time = parse_number(at, CommandLine(), '--at', nonnegative=True)
        conf = configuration_at(station, load_scenario(scenario_file, station), time)
    else:
        conf = initial_configuration(station)
    for vehicle in docked:
        conf = conf.with_vehicle(vehicle)
    for text in angles:
        name, sep, value = text.partition('=')
        if not sep:
            raise InputError(f'--angle {text!r}: expected APPENDAGE=RAD')
        conf = conf.with_angle(name.strip(), parse_number(value, CommandLine(),
                                                          f'--angle {name.strip()}'))
    out = configured_station(station, conf)
    if label:
        out = replace(out, name=f'{station.name} ({conf.describe()})')
    return out


def wrote(path, args=None, detail=None):
    """
    Print ``wrote PATH`` (``wrote PATH (DETAIL)``) for a file or directory a command wrote.

    On stdout, or on stderr when the command prints a JSON document on stdout (``--json``),
    which must stay a document alone.
    """
    import sys
    json_out = bool(getattr(args, 'json', False))
    text = f'wrote {path}' if detail is None else f'wrote {path} ({detail})'
    print(text, file=sys.stderr if json_out else sys.stdout, flush=True)
