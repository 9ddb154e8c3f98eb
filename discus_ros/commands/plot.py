"""
``discus plot``: pictures of mode shapes, the spectrum, the energy maps and time histories.

Exactly one of ``--mode N``, ``--all DIR``, ``--spectrum`` and ``--energy``; or
``discus plot history RUN.csv|BAG [RUN.json]`` and ``discus plot scenario SCENARIO
[MODEL]``, the time histories of a run (:mod:`discus_ros.commands.plot_history`).
The format follows the output file's suffix (``.png`` or ``.svg``). Errors in
the arguments (a mode number out of range, a bad size, an unknown format) are
one line on stderr with exit status 2. Needs matplotlib (Agg canvas, no
display).
"""

import os

from discus_ros.commands.common import (add_configuration_options, add_model_argument, configured,
                                        figure_size, load, positive_int, wrote)


def add_arguments(parser):
    """Add the arguments of ``discus plot``."""
    from discus_ros.commands.plot_history import add_history_options
    add_model_argument(parser)
    parser.add_argument('files', nargs='*', metavar='FILE',
                        help='after history: RUN.csv or BAG, and RUN.json; after scenario: '
                             'SCENARIO [MODEL] (the files before the options)')
    what = parser.add_argument_group('picture (exactly one)')
    what.add_argument('--mode', metavar='N',
                      help='draw elastic mode N (numbered from 1, as in the paper) in 3 views')
    what.add_argument('--all', metavar='DIR',
                      help='draw every computed mode into DIR/mode_NN.png (or --format)')
    what.add_argument('--spectrum', action='store_true',
                      help='chart of the frequencies coloured by dominant group')
    what.add_argument('--energy', action='store_true',
                      help='heat maps of the kinetic and strain energy fractions')
    parser.add_argument('-o', '--output', metavar='FILE',
                        help='output file, .png or .svg (default: mode_NN.png, spectrum.png, '
                             'energy.png in the current directory)')
    parser.add_argument('--scale', metavar='S',
                        help='magnification of the mass-normalised mode shape (default: the '
                             'largest displacement is 12%% of the station size)')
    parser.add_argument('--size', metavar='WxH', default='1200x900',
                        help='picture size in pixels (default 1200x900)')
    parser.add_argument('--format', choices=('png', 'svg'), default='png',
                        help='picture format of --all (default png)')
    parser.add_argument('--count', '-n', type=positive_int, metavar='N',
                        help='number of elastic modes (default: all, or 100 for large models)')
    parser.add_argument('--by', choices=('component', 'group'), default='component',
                        help='columns of --energy (default: component)')
    add_configuration_options(parser, 'the modes drawn')
    add_history_options(parser)


def _scale(text):
    import math
    from discus_ros.core.errors import InputError
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise InputError(f'--scale: expected a number, got {text!r}') from None
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f'--scale: must be a finite number > 0, got {text}')
    return value


def _mode_number(text):
    from discus_ros.core.errors import InputError
    try:
        return int(text)
    except ValueError:
        raise InputError(f'--mode: expected a whole number, got {text!r}') from None


def _output(path, default):
    from discus_ros.core.errors import InputError
    from discus_ros.plotting import FORMATS
    path = path or default
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in FORMATS:
        raise InputError(f'{path}: unsupported picture format {suffix or "(none)"!r} '
                         '(use .png or .svg)')
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(f'{path}: directory {folder} does not exist')
    return path


def _say_hidden(result, mode, fig):
    """Print on stderr what the picture of ``mode`` cannot show (nothing when it shows it)."""
    import sys
    summary = fig.discus_visibility.summary()
    if summary:
        d = result.descriptions()[mode - 1]
        print(f'discus: warning: mode {mode} ({d.frequency_hz:.4g} Hz, {d.description}): '
              f'{summary}', file=sys.stderr)


def run(args):
    """Run ``discus plot``."""
    from discus_ros.core.errors import InputError
    if args.model in ('history', 'scenario'):
        from discus_ros.commands import plot_history
        output = _output(args.output, f'{args.model}.png')
        draw = (plot_history.run_history if args.model == 'history'
                else plot_history.run_scenario_picture)
        draw(args, figure_size(args.size), output)
        return 0
    if args.files:
        raise InputError(f'plot: unexpected arguments {" ".join(args.files)} (a model file, '
                         'or history FILES, or scenario SCENARIO [MODEL])')
    chosen = [name for name, on in (('--mode', args.mode is not None),
                                    ('--all', args.all is not None),
                                    ('--spectrum', args.spectrum), ('--energy', args.energy))
              if on]
    if len(chosen) != 1:
        raise InputError('choose exactly one of --mode N, --all DIR, --spectrum, --energy'
                         + (f' (got {", ".join(chosen)})' if chosen else ''))
    size = figure_size(args.size)
    scale = _scale(args.scale)
    mode = _mode_number(args.mode) if args.mode is not None else None
    if args.all is not None:
        if args.output:
            raise InputError('--all writes DIR/mode_NN.FORMAT; -o does not apply')
        if not os.path.isdir(args.all):
            raise InputError(f'--all: {args.all} is not a directory')
    else:
        default = (f'mode_{mode:02d}.png' if mode is not None and mode >= 0 else
                   'spectrum.png' if args.spectrum else 'energy.png')
        output = _output(args.output, default)

    from discus_ros import plotting
    from discus_ros.core.modes import solve_modes
    from discus_ros.scene import Scene
    station = configured(load(args), args, label=True)
    count = args.count
    if mode is not None:
        if mode < 1:
            raise InputError(f'--mode: elastic modes are numbered from 1, got {mode}')
        count = max(mode, count or 0)
    result = solve_modes(station, count=count)
    if mode is not None and mode > result.count:
        raise InputError(f'--mode {mode}: out of range, {station.source} has '
                         f'{result.count} elastic modes')
    written = []
    if args.all is not None:
        scene = Scene(result.system)
        for k in range(1, result.count + 1):
            path = os.path.join(args.all, f'mode_{k:02d}.{args.format}')
            fig = plotting.mode_figure(result, k, scale, size, scene)
            _say_hidden(result, k, fig)
            plotting.save_figure(fig, path)
            written.append(path)
    elif mode is not None:
        fig = plotting.mode_figure(result, mode, scale, size)
        _say_hidden(result, mode, fig)
        written.append(plotting.save_figure(fig, output))
    elif args.spectrum:
        written.append(plotting.save_figure(plotting.spectrum_figure(result, size), output))
    else:
        written.append(plotting.save_figure(
            plotting.energy_figure(result, size, args.by), output))
    for path in written:
        wrote(path)
    return 0
