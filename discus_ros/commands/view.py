"""
``discus view``: the station in 3D in one self-contained HTML page (plotly).

The page (docs/view.md) lists every elastic mode (number, frequency, description), animates
the one selected and, with ``--run``, replays a recorded run's deformation. Needs plotly
(``pip install plotly``, the ``view`` extra). Bad input (a missing model, a run that is not
a discus recording of this model, an output that cannot be written) is one line on stderr,
exit status 2.
"""

import os

from discus_ros.commands.common import (add_configuration_options, add_model_argument, configured,
                                        load, positive_int, wrote)


def add_arguments(parser):
    """Add the arguments of ``discus view``."""
    add_model_argument(parser)
    parser.add_argument('-o', '--output', metavar='FILE.html', default='station.html',
                        help='the page to write (default station.html)')
    parser.add_argument('--run', metavar='RUN',
                        help='replay a recorded run: a discus simulate --csv file (.csv), a '
                             '--bag directory or a --json document (its final state); the '
                             'poses recorded give the deformation (the configuration viewed '
                             'must be that of the run: --dock, --angle)')
    parser.add_argument('--count', '-n', type=positive_int, metavar='N',
                        help='number of elastic modes (default: all, or 100 for large models)')
    parser.add_argument('--samples', type=positive_int, metavar='N', default=100,
                        help='largest number of samples of the run replayed, evenly spaced '
                             '(default 100)')
    add_configuration_options(parser, 'the modes viewed', scenario_state=False)


def run(args):
    """Run ``discus view``."""
    from discus_ros.core.errors import InputError
    output = args.output
    if not output.lower().endswith(('.html', '.htm')):
        raise InputError(f'{output}: the page is HTML: name it .html')
    folder = os.path.dirname(os.path.abspath(output))
    if not os.path.isdir(folder):
        raise InputError(f'{output}: directory {folder} does not exist')
    if args.run is not None and not os.path.exists(args.run):
        raise InputError(f'{args.run}: no such file or bag directory (--run)')
    from discus_ros.core.modes import solve_modes
    from discus_ros.scene import Scene
    from discus_ros.view import read_replay, view_document, write_page
    from discus_ros.view import require_plotly
    require_plotly()                     # before the work: one line when plotly is missing
    station = configured(load(args), args, label=True)
    result = solve_modes(station, count=args.count)
    scene = Scene(result.system)
    replay = (read_replay(args.run, scene, max_samples=args.samples)
              if args.run is not None else None)
    doc = view_document(result, replay, scene)
    write_page(doc, output)
    detail = f'{result.count} modes'
    if replay is not None:
        count = len(replay.times_s)
        detail += (f', {count} sample{"s" if count != 1 else ""} of {replay.source} replayed '
                   f'({len(replay.frames)} frames fitted)')
    wrote(output, args, detail)
    return 0
