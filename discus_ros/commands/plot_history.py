"""
``discus plot history`` and ``discus plot scenario``: time-history pictures of runs.

``discus plot history RUN.csv|BAG [RUN.json] [--series A.fx,B.mz] [--from T] [--to T] -o
FILE`` draws recorded signals of ``discus simulate --csv`` or ``--bag`` with the
configuration changes marked (exact ones from the run's ``--json`` document when given,
else inferred from the samples). ``discus plot scenario SCENARIO [MODEL] [--duration T]
[--dt DT] ...`` runs the scenario (:func:`~discus_ros.core.scenario.run_scenario`, as
``discus simulate --scenario`` does) and draws the same picture with its exact changes.
Without ``--series``, the largest interface loads. Series and readers:
:mod:`discus_ros.history`; docs/pictures.md.
"""

import os

from discus_ros.commands.common import number

#: Seconds a scenario runs after its last event or drive end, when --duration is not given.
AFTER_LAST_EVENT_S = 10.0


def add_history_options(parser):
    """Add the options of ``discus plot history`` and ``discus plot scenario``."""
    group = parser.add_argument_group(
        'time histories: discus plot history RUN.csv|BAG [RUN.json] ..., discus plot '
        'scenario SCENARIO [MODEL] ...')
    group.add_argument('--series', metavar='NAMES',
                       help='comma-separated series, e.g. Rescue_CSM.fx,ATM.mz (default: the '
                            'largest interface loads)')
    group.add_argument('--from', dest='start', metavar='T', help='start of the time range (s)')
    group.add_argument('--to', dest='end', metavar='T', help='end of the time range (s)')
    group.add_argument('--duration', metavar='T',
                       help='scenario: simulated time (s; default: 10 s after the last event)')
    group.add_argument('--dt', default='0.01', metavar='DT',
                       help='scenario: output step (s, default 0.01)')
    group.add_argument('--title', help='picture title')


def _draw(history, args, size, output):
    """Select, draw and write; return the path written."""
    from discus_ros.commands.common import wrote
    from discus_ros.history import default_series, history_figure, parse_series, select
    from discus_ros.plotting import save_figure
    start, end = number(args.start, '--from'), number(args.end, '--to')
    names = parse_series(args.series) if args.series is not None else default_series(history)
    if not names:
        from discus_ros.core.errors import InputError
        raise InputError(f'{history.source}: no interface loads to draw: name the series '
                         'with --series')
    selected = select(history, names, start, end)
    save_figure(history_figure(history, selected, size, args.title, start, end), output)
    for m in history.marks:
        how = '' if m.exact else ' (inferred from the samples)'
        print(f'  {m.time_s:10.4f} s  {m.label()}{how}')
    wrote(output)
    return output


def run_history(args, size, output):
    """Run ``discus plot history FILES``."""
    from discus_ros.core.errors import InputError
    from discus_ros.history import read_history
    if not args.files:
        raise InputError("plot history: give the run's --csv file or --bag directory "
                         '(and its --json document)')
    _only_history_options(args, 'history')
    return _draw(read_history(args.files), args, size, output)


def run_scenario_picture(args, size, output):
    """Run ``discus plot scenario SCENARIO [MODEL]``."""
    from discus_ros.commands.common import load_station
    from discus_ros.core.errors import InputError
    from discus_ros.core.inputs import default_model_path
    from discus_ros.core.scenario import load_scenario, run_scenario
    from discus_ros.history import Collector, marks_of_events
    if not args.files or len(args.files) > 2:
        raise InputError('plot scenario: expected SCENARIO [MODEL]')
    _only_history_options(args, 'scenario')
    scenario_file = args.files[0]
    station = load_station(args.files[1] if len(args.files) > 1 else default_model_path())
    scenario = load_scenario(scenario_file, station)
    dt = number(args.dt, '--dt', positive=True)
    duration = number(args.duration, '--duration', positive=True)
    if duration is None:
        ends = [e.until if e.until is not None else e.time for e in scenario.events]
        duration = max(ends, default=0.0) + AFTER_LAST_EVENT_S
    if duration / dt > 1e7:
        raise InputError(f'--duration {duration:g} / --dt {dt:g}: more than 1e7 samples '
                         '(raise --dt)')
    collector = Collector()
    result = run_scenario(station, scenario, duration, dt, sink=collector, poses=True)
    unhealthy = result.simulator.health()
    if unhealthy:
        raise InputError(f'the response overflowed ({unhealthy})')
    history = collector.history(f'{os.path.basename(scenario_file)}, {duration:g} s at dt '
                                f'{dt:g} s', marks_of_events(result.events), station.name)
    return _draw(history, args, size, output)


def _only_history_options(args, what):
    """Refuse the mode-picture options with a history picture."""
    from discus_ros.core.errors import InputError
    used = [name for name, on in (('--mode', args.mode is not None),
                                  ('--all', args.all is not None),
                                  ('--spectrum', args.spectrum), ('--energy', args.energy),
                                  ('--dock', bool(args.dock)), ('--angle', bool(args.angle)),
                                  ('--scenario', args.state_scenario is not None))
            if on]
    if used:
        raise InputError(f'plot {what}: {", ".join(used)} draw modes, not a time history')
    if what == 'history' and args.duration is not None:
        raise InputError('plot history: --duration is for plot scenario (the file has the '
                         'run)')
