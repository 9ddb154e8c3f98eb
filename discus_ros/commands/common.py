"""Helpers shared by the ``discus`` sub-commands."""

import math


def add_model_argument(parser):
    """Add the optional positional MODEL argument (default: the packaged model)."""
    parser.add_argument('model', nargs='?', metavar='MODEL',
                        help='station model file (YAML); default: the packaged Skylab model')


def load(args):
    """Load the model named by ``args.model`` (or the packaged default)."""
    from discus_ros.core.model import load_model
    from discus_ros.core.resources import default_model_path
    return load_model(args.model if args.model else default_model_path())


def positive_int(text):
    """Argparse type: an integer >= 1."""
    import argparse
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a whole number, got {text!r}') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {value}')
    return value


def positive_float(text):
    """Argparse type: a finite number > 0."""
    import argparse
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text}')
    return value
