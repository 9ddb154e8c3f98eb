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
    guard (:func:`~discus_ros.core.memory.check_memory`): a model too large
    for this host's memory is refused with one ModelError line.
    """
    from discus_ros.core.memory import check_memory
    from discus_ros.core.model import load_model
    station = load_model(path)
    check_memory(station)
    return station


def load(args):
    """Load the model named by ``args.model`` (or the packaged default), memory-checked."""
    from discus_ros.core.resources import default_model_path
    return load_station(args.model if args.model else default_model_path())


def _argument():
    """Location of argparse type values: errors are argparse's (usage line, exit status 2)."""
    from discus_ros.core.schema import CommandLine
    return CommandLine(argparse.ArgumentTypeError)


def positive_int(text):
    """Argparse type: an integer >= 1."""
    from discus_ros.core.schema import parse_count
    return parse_count(text, _argument())


def positive_float(text):
    """Argparse type: a finite number > 0."""
    from discus_ros.core.schema import parse_number
    return parse_number(text, _argument(), positive=True, must='a finite number > 0')
