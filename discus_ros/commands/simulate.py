"""
``discus simulate``: forced response of a station to wrenches and configuration changes.

``--wrench`` gives constant wrenches from t = 0; ``--scenario FILE`` a timeline of wrenches
(constant, pulses, histories), dockings, undockings and articulations
(:mod:`discus_ros.core.scenario`, docs/scenarios.md). A model with ``control:`` loops is
simulated with them closed (:mod:`discus_ros.core.control`: the exact zero-order hold of the
closed loop, the controller states carried through every configuration change).
"""

from discus_ros.commands.common import (add_model_argument, add_response_model_options, count,
                                        load, number, wrote)

#: Most integration steps one ``discus simulate`` takes (a typo such as --dt 1e-9 is refused
#: with the count instead of running for days).
MAX_STEPS = 10 ** 9


def add_arguments(parser):
    """Add the arguments of ``discus simulate``."""
    add_model_argument(parser)
    parser.add_argument('--wrench', action='append', default=[], metavar='FRAME=fx,fy,fz,tx,ty,tz',
                        help='constant wrench (N, N m) at a frame, in its axes (repeatable); '
                             'frames: modules, <appendage>/<node>, load points')
    parser.add_argument('--duration', required=True, metavar='T', help='simulated time (s)')
    parser.add_argument('--dt', default='0.01', metavar='DT',
                        help='output step (s); the integration is exact for any step '
                             '(default: 0.01)')
    add_response_model_options(parser)
    parser.add_argument('--scenario', metavar='FILE',
                        help='a timeline of wrenches, dockings and articulations (YAML, '
                             'docs/scenarios.md)')
    parser.add_argument('--articulation-step', default='0.0175', metavar='RAD',
                        help='largest angle between two re-syntheses of a driven '
                             'articulation (default: 0.0175 rad, 1 deg; one event takes at '
                             'most 360, docs/scenarios.md)')
    parser.add_argument('--json', action='store_true', help='print the final state as JSON')
    parser.add_argument('--csv', metavar='FILE', help='write the time series to FILE')
    parser.add_argument('--every', default='1', metavar='K',
                        help='write every K-th step to the CSV file (default: 1)')
    parser.add_argument('--bag', metavar='DIR',
                        help='record the run as a rosbag2 MCAP bag in DIR, every step: the '
                             'topics of response_node and the applied wrenches '
                             '(docs/recordings.md)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace an existing bag at --bag DIR')


def parse_wrench(text):
    """Parse ``FRAME=fx,fy,fz,tx,ty,tz``; return (frame, list of 6 floats)."""
    from discus_ros.core.errors import InputError
    frame, sep, values = text.partition('=')
    frame = frame.strip()
    if not sep or not frame:
        raise InputError(f'--wrench {text!r}: expected FRAME=fx,fy,fz,tx,ty,tz')
    parts = values.split(',')
    if len(parts) != 6:
        raise InputError(f'--wrench {frame}: expected 6 comma-separated numbers, '
                         f'got {len(parts)}')
    out = [number(p, f'--wrench {frame}') for p in parts]
    return frame, out


def _header(interfaces, poses, internal=()):
    cols = ['time', 'rigid_x', 'rigid_y', 'rigid_z', 'rigid_qx', 'rigid_qy', 'rigid_qz',
            'rigid_qw']
    for child in interfaces:
        cols += [f'{child}.{c}' for c in ('fx', 'fy', 'fz', 'tx', 'ty', 'tz')]
    for frame in poses:
        cols += [f'{frame}.{c}' for c in ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')]
    return cols + list(internal)         # internal loads: '<appendage>.<load>'


class _CsvWriter:
    """The time series across configuration changes: a column for every child and frame."""

    def __init__(self, handle, interfaces, poses, every, internal=()):
        self.handle = handle
        self.every = every
        self.count = 0
        self.rows = 0
        self.last_time = None
        self.load_col = {c: 8 + 6 * i for i, c in enumerate(interfaces)}
        base = 8 + 6 * len(interfaces)
        self.pose_col = {f: base + 7 * i for i, f in enumerate(poses)}
        base += 7 * len(poses)
        self.internal_col = {name: base + i for i, name in enumerate(internal)}
        self.width = base + len(internal)
        handle.write(','.join(_header(interfaces, poses, internal)) + '\n')

    def __call__(self, model, rec):
        import numpy as np
        n = len(rec.times)
        rows = np.full((n, self.width), np.nan)
        rows[:, 0] = rec.times
        rows[:, 1:4] = rec.rigid_positions
        rows[:, 4:8] = rec.rigid_quaternions
        for k, child in enumerate(rec.interface_names):
            c = self.load_col[child]
            rows[:, c:c + 6] = rec.interface_loads[:, k]
        for k, frame in enumerate(rec.pose_names):
            c = self.pose_col[frame]
            rows[:, c:c + 3] = rec.positions[:, k]
            rows[:, c + 3:c + 7] = rec.quaternions[:, k]
        for k, name in enumerate(rec.internal_load_names):
            rows[:, self.internal_col[name]] = rec.internal_loads[:, k]
        keep = (self.count + np.arange(1, n + 1)) % self.every == 0
        self.count += n
        for row in rows[keep]:
            self.handle.write(','.join('' if v != v else f'{v:.10g}' for v in row) + '\n')
        self.rows += int(keep.sum())
        if keep.any():
            self.last_time = rows[keep][-1, 0]


def _scenario(args, station, wrenches):
    """Return the scenario: the file's events, plus the --wrench ones from t = 0."""
    from discus_ros.core.scenario import load_scenario, scenario_from_dict, Scenario
    events = [{'time': 0.0, 'wrench': {'frame': f, 'value': list(v)}}
              for f, v in wrenches.items()]
    extra = scenario_from_dict({'events': events}, '--wrench')
    if not args.scenario:
        return extra
    scenario = load_scenario(args.scenario, station)
    first = [e.__class__(**{**e.__dict__, 'index': -1 - k}) for k, e in enumerate(extra.events)]
    return Scenario(tuple(sorted(first + list(scenario.events),
                                 key=lambda e: (e.time, e.index))), scenario.source)


def run(args):
    """Run ``discus simulate``."""
    import numpy as np

    # An overflow shows as a non-finite state, refused in one line (no numpy warnings).
    with np.errstate(over='ignore', invalid='ignore'):
        return _run(args)


def _run(args):
    """Validate the options, run the response (to the files as it goes), print the result."""
    from discus_ros.core.errors import InputError
    duration, dt, options, step, every, wrenches = _options(args)
    station = load(args)
    scenario = _checked_scenario(args, station, options, wrenches, duration, dt)
    result, writer, bag = _simulate(args, station, scenario, duration, dt, options, step, every)
    unhealthy = result.simulator.health()
    if unhealthy:
        raise InputError(f'the response overflowed ({unhealthy}): shorten --duration or '
                         'reduce the wrenches')
    if args.json:
        _print_json(station, result)
    else:
        _print_table(args, station, result)
    _written(args, writer, bag, every)
    return 0


def _options(args):
    """Return the checked numbers and wrenches of the command line (InputError naming one)."""
    from discus_ros.core.errors import InputError
    duration = number(args.duration, '--duration', positive=True)
    dt = number(args.dt, '--dt', positive=True)
    damping = None if args.damping is None else number(args.damping, '--damping',
                                                       nonnegative=True)
    modes = None if args.modes is None else count(args.modes, '--modes')
    every = count(args.every, '--every')
    step = number(args.articulation_step, '--articulation-step', positive=True)
    ratio = duration / dt                       # inf for --duration 1e308 --dt 1e-308
    if not ratio <= MAX_STEPS:
        raise InputError(f'--duration {args.duration} / --dt {args.dt}: {ratio:.3g} steps, '
                         f'more than {MAX_STEPS:.0e} (raise --dt: the integration is exact '
                         'for any step)')
    wrenches = {}
    for text in args.wrench:
        frame, values = parse_wrench(text)
        if frame in wrenches:
            raise InputError(f'--wrench {frame}: given twice')
        wrenches[frame] = values
    options = {'damping_ratio': damping, 'max_modes': modes,
               'residual_correction': not args.no_residual,
               'pose_reference': args.pose_reference}
    return duration, dt, options, step, every, wrenches


def _checked_scenario(args, station, options, wrenches, duration, dt):
    """Return the run's scenario, its wrenches and its memory checked before any output."""
    from discus_ros.core.response import ResponseModel
    from discus_ros.core.scenario import check_run_memory
    start = ResponseModel(station, **options)
    for frame, values in wrenches.items():     # checked before any output is written
        if frame in start.frame_names or not args.scenario:
            start.wrench(frame, values)
    scenario = _scenario(args, station, wrenches)
    check_run_memory(scenario, duration, dt, bag=bool(args.bag))
    return scenario


def _simulate(args, station, scenario, duration, dt, options, step, every):
    """Run the scenario, every sample to the CSV file and the bag as it comes; return them."""
    from discus_ros.core.scenario import run_scenario
    bag = None
    if args.bag:
        from discus_ros import recording
        recording.prepare_directory(args.bag, args.overwrite)
    csv_file = open(args.csv, 'w') if args.csv else None
    try:
        if args.bag:
            bag = recording.BagWriter(args.bag, recording.applied_wrenches(
                scenario, duration, station, dt=dt))
        writer = None
        if csv_file:
            from discus_ros.core.scenario import vehicles_in_order
            interfaces, poses, internal = _union_names(station, scenario, vehicles_in_order)
            writer = _CsvWriter(csv_file, interfaces, poses, every, internal)
        sinks = [s for s in (writer, bag) if s is not None]
        result = run_scenario(station, scenario, duration, dt, options, step,
                              sink=(lambda m, r: [s(m, r) for s in sinks]) if sinks else None,
                              poses=bool(sinks))
        sim = result.simulator
        if bag is not None:
            bag.finish(sim)
        if writer is not None and (writer.last_time is None or
                                   writer.last_time < sim.time - 1e-9 * max(dt, 1.0)):
            from discus_ros.core.scenario import sink_state_of
            writer(sim.model, sink_state_of(sim, sim.time))
    finally:
        if csv_file:
            csv_file.close()
        if bag is not None:
            bag.close()
    return result, writer, bag


def _final(result):
    """Return the final loads, poses, rigid-body pose and the peaks of a run."""
    import numpy as np
    sim = result.simulator
    peaks = {c: result.load_peaks.get(c, (np.zeros(6), np.zeros(6)))
             for c in result.interface_names}
    return sim.interface_loads(), sim.poses(), sim.rigid_body(), peaks


def _closed_loops(sim):
    return [lp.name for lp in getattr(getattr(sim, 'loop', None), 'loops', ())]


def _print_json(station, result):
    """Print the final state of the run as a JSON document (``--json``)."""
    import json
    sim = result.simulator
    loads, poses, (rpos, rquat), peaks = _final(result)
    doc = {
        'time': sim.time,
        'interface_loads': {c: {'force': w[:3].tolist(), 'torque': w[3:].tolist()}
                            for c, w in loads.items()},
        'poses': {f: {'position': p.tolist(), 'orientation': q.tolist()}
                  for f, (p, q) in poses.items()},
        'rigid_body': {'position': rpos.tolist(), 'orientation': rquat.tolist()},
        'pose_frame': sim.model.pose_frame_id,
        'interface_load_peaks': {c: {'force': pk[:3].tolist(), 'torque': pk[3:].tolist(),
                                     'time_s': tm.tolist()}
                                 for c, (pk, tm) in peaks.items()},
        'events': [_plain(e) for e in result.events],
        'configuration': result.configuration.describe(),
    }
    if result.internal_load_names:       # appendages with a load recovery matrix
        doc['internal_loads'] = {n: float(v) for n, v in sim.internal_loads().items()}
        doc['internal_load_peaks'] = {n: {'value': v, 'time_s': t} for n, (v, t) in
                                      result.internal_load_peaks.items()}
        # Their units (N, N m or Pa by quantity): what `discus plot history` labels them with.
        unit = dict(zip(sim.model.internal_load_names, sim.model.internal_load_units))
        doc['internal_load_units'] = {n: unit[n] for n in result.internal_load_names
                                      if n in unit}
    if station.control:
        doc['closed_loop'] = _closed_loops(sim)        # the loops active at the end
    print(json.dumps(doc, indent=2, allow_nan=False))


def _print_table(args, station, result):
    """Print the final state of the run as text: events, the primary, loads, poses."""
    sim = result.simulator
    model = sim.model
    closed = _closed_loops(sim)
    loads, poses, (rpos, rquat), peaks = _final(result)
    print(f'{station.name}: {model.mode_count} elastic modes, t = {sim.time:g} s'
          + (f', {result.configuration.describe()}' if result.events and args.scenario
             else '') + (f', loops closed: {", ".join(closed)}' if closed else ''))
    for e in result.events if args.scenario else ():
        extra = f', re-synthesis {e["resynthesis_s"] * 1e3:.1f} ms' \
            if e.get('resynthesis_s') else ''
        print(f'  {e["time_s"]:10.4f} s  {e["action"]} {e["target"]}{extra}')
    what = ('motion of the primary' if model.pose_reference == 'primary'
            else 'rigid-body drift of the primary')
    print(f'{what}: position '
          + ' '.join(f'{v:.6g}' for v in rpos) + ' m, quaternion '
          + ' '.join(f'{v:.6g}' for v in rquat))
    print('')
    print(f'{"interface load (N, N m)":<24} {"fx":>11} {"fy":>11} {"fz":>11} {"tx":>11} '
          f'{"ty":>11} {"tz":>11}')
    for child, (peak, _) in peaks.items():
        if child in loads:
            print(f'{child + " final":<24} ' + ' '.join(f'{v:>11.4g}' for v in loads[child]))
        print(f'{child + " peak |.|":<24} ' + ' '.join(f'{v:>11.4g}' for v in peak))
    print('')
    print(f'{"pose in " + model.pose_frame_id:<24} {"x":>11} {"y":>11} {"z":>11} {"qx":>11} '
          f'{"qy":>11} {"qz":>11} {"qw":>11}')
    for frame, (p, q) in poses.items():
        print(f'{frame:<24} ' + ' '.join(f'{v:>11.6g}' for v in p) + ' '
              + ' '.join(f'{v:>11.6g}' for v in q))
    _print_internal(result)


#: Internal loads of each quantity the text table lists (the largest peaks; --json and --csv
#: carry them all).
TABLE_INTERNAL_LOADS = 6


def _print_internal(result):
    """Print the largest internal-load peaks of the run (N, N m or Pa by quantity)."""
    from discus_ros.core.response import INTERNAL_LOAD_UNITS as units
    peaks = result.internal_load_peaks
    if not peaks:
        return
    final = result.simulator.internal_loads()
    quantity = dict(zip(result.simulator.model.internal_load_names,
                        result.simulator.model.internal_load_quantities))
    top = []
    for q in units:                      # forces, moments and stresses are not compared
        top += sorted(((n, pk) for n, pk in peaks.items() if quantity.get(n) == q),
                      key=lambda kv: -kv[1][0])[:TABLE_INTERNAL_LOADS]
    print('')
    print(f'{"internal load":<32} {"unit":>5} {"final":>11} {"peak |.|":>11} {"at (s)":>9}')
    for name, (value, t) in top:
        unit = units.get(quantity.get(name), '')
        now = f'{final[name]:>11.4g}' if name in final else f'{"-":>11}'
        print(f'{name:<32} {unit:>5} {now} {value:>11.4g} {t:>9.4f}')
    if len(peaks) > len(top):
        print(f'  ... the largest {TABLE_INTERNAL_LOADS} peaks of each quantity, of {len(peaks)}; '
              '--json or --csv gives all')


def _written(args, writer, bag, every):
    """
    Print a ``wrote`` line for the CSV file and the bag of the run.

    The samples went to the files as they were computed: none is kept in memory.
    """
    if writer is not None:
        wrote(args.csv, args, f'{writer.rows} rows, every {every} '
                              f'step{"s" if every > 1 else ""}, streamed')
    if bag is not None:
        wrote(args.bag, args, f'{bag.samples} samples, streamed')


def _union_names(station, scenario, vehicles_in_order):
    """Return (children, pose frames) of every configuration the run goes through."""
    from discus_ros.core.response import Configuration, configured_station, initial_configuration
    conf = initial_configuration(station)
    union = configured_station(station, Configuration(tuple(vehicles_in_order(scenario)),
                                                      conf.angles))
    interfaces = [m.name for m in union.modules[1:]] + [a.name for a in union.appendages]
    poses = ([m.name for m in union.modules] + [a.name for a in union.appendages]
             + [f'{a.name}/{nd.name}' for a in union.appendages for nd in a.nodes])
    internal = [f'{a.name}.{ld.name}' for a in union.appendages for ld in a.internal_loads]
    return interfaces, poses, internal


def _plain(entry):
    """Return an event log entry with JSON-ready values."""
    import numpy as np
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in entry.items()}
