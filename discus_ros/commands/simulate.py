"""``discus simulate``: forced response of a station to constant wrenches applied from t = 0."""

import math

from discus_ros.commands.common import add_model_argument, load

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
    parser.add_argument('--damping', metavar='Z',
                        help='modal damping ratio of every elastic mode (default: the damping '
                             'given in the model file, else 0.005)')
    parser.add_argument('--modes', metavar='N', help='retained elastic modes (default: all)')
    parser.add_argument('--no-residual', action='store_true',
                        help='no static correction for the truncated modes')
    parser.add_argument('--pose-reference', choices=('primary', 'mean_axes'), default='primary',
                        help="poses relative to the primary module's body (default), or in "
                             "the station's mean axes (frame <primary>/mean_axes)")
    parser.add_argument('--json', action='store_true', help='print the final state as JSON')
    parser.add_argument('--csv', metavar='FILE', help='write the time series to FILE')
    parser.add_argument('--every', default='1', metavar='K',
                        help='write every K-th step to the CSV file (default: 1)')


def _number(text, option, positive=False, nonnegative=False):
    from discus_ros.core.schema import CommandLine, parse_number
    return parse_number(text, CommandLine(), option, positive=positive, nonnegative=nonnegative)


def _count(text, option):
    from discus_ros.core.schema import CommandLine, parse_count
    return parse_count(text, CommandLine(), option)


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
    out = [_number(p, f'--wrench {frame}') for p in parts]
    return frame, out


def _header(model):
    cols = ['time', 'rigid_x', 'rigid_y', 'rigid_z', 'rigid_qx', 'rigid_qy', 'rigid_qz',
            'rigid_qw']
    for child in model.interface_names:
        cols += [f'{child}.{c}' for c in ('fx', 'fy', 'fz', 'tx', 'ty', 'tz')]
    for frame in model.pose_names:
        cols += [f'{frame}.{c}' for c in ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')]
    return cols


def run(args):
    """Run ``discus simulate``."""
    import numpy as np

    # An overflow shows as a non-finite state, refused in one line (no numpy warnings).
    with np.errstate(over='ignore', invalid='ignore'):
        return _run(args)


def _run(args):
    import json

    import numpy as np

    from discus_ros.core.errors import InputError
    from discus_ros.core.response import ResponseModel, ResponseSimulator, RunResult

    duration = _number(args.duration, '--duration', positive=True)
    dt = _number(args.dt, '--dt', positive=True)
    damping = None if args.damping is None else _number(args.damping, '--damping',
                                                        nonnegative=True)
    modes = None if args.modes is None else _count(args.modes, '--modes')
    every = _count(args.every, '--every')
    wrenches = {}
    for text in args.wrench:
        frame, values = parse_wrench(text)
        if frame in wrenches:
            raise InputError(f'--wrench {frame}: given twice')
        wrenches[frame] = values
    station = load(args)
    model = ResponseModel(station, damping_ratio=damping, max_modes=modes,
                          residual_correction=not args.no_residual,
                          pose_reference=args.pose_reference)
    model.wrenches(wrenches)        # checked before any output is written
    sim = ResponseSimulator(model)

    steps = int(math.floor(duration / dt + 1e-9))
    if steps > MAX_STEPS:
        raise InputError(f'--duration {args.duration} / --dt {args.dt}: {steps:.3g} steps, '
                         f'more than {MAX_STEPS:.0e} (raise --dt: the integration is exact '
                         'for any step)')
    last = duration - steps * dt
    if last <= 1e-12 * duration:
        last = 0.0
    csv_file = open(args.csv, 'w') if args.csv else None
    try:
        if csv_file:
            csv_file.write(','.join(_header(model)) + '\n')

        def write(rec):
            rows = np.hstack([rec.times[:, None], rec.rigid_positions, rec.rigid_quaternions,
                              rec.interface_loads.reshape(len(rec.times), -1),
                              np.concatenate([rec.positions, rec.quaternions],
                                             axis=2).reshape(len(rec.times), -1)])
            np.savetxt(csv_file, rows, fmt='%.10g', delimiter=',')

        result = sim.run(dt, steps, wrenches, every=every if csv_file else steps + 1,
                         poses=csv_file is not None, sink=write if csv_file else None)
        peaks = result.load_peaks
        if last:
            sim.step(last, wrenches)
            loads = sim.interface_load_array()
            np.maximum(peaks, np.abs(loads), out=peaks)
            if csv_file:
                pos, quat = sim.pose_arrays()
                rpos, rquat = sim.rigid_body()
                write(RunResult(np.array([sim.time]), loads[None], pos[None], quat[None],
                                rpos[None], rquat[None], None, None, (), ()))
    finally:
        if csv_file:
            csv_file.close()
    unhealthy = sim.health()
    if unhealthy:
        raise InputError(f'the response overflowed ({unhealthy}): shorten --duration or '
                         'reduce the wrenches')
    loads = sim.interface_loads()
    poses = sim.poses()
    rpos, rquat = sim.rigid_body()
    if args.json:
        doc = {
            'time': sim.time,
            'interface_loads': {c: {'force': w[:3].tolist(), 'torque': w[3:].tolist()}
                                for c, w in loads.items()},
            'poses': {f: {'position': p.tolist(), 'orientation': q.tolist()}
                      for f, (p, q) in poses.items()},
            'rigid_body': {'position': rpos.tolist(), 'orientation': rquat.tolist()},
            'pose_frame': model.pose_frame_id,
        }
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    print(f'{station.name}: {model.mode_count} elastic modes, t = {sim.time:g} s')
    what = ('motion of the primary' if model.pose_reference == 'primary'
            else 'rigid-body drift of the primary')
    print(f'{what}: position '
          + ' '.join(f'{v:.6g}' for v in rpos) + ' m, quaternion '
          + ' '.join(f'{v:.6g}' for v in rquat))
    print('')
    print(f'{"interface load (N, N m)":<24} {"fx":>11} {"fy":>11} {"fz":>11} {"tx":>11} '
          f'{"ty":>11} {"tz":>11}')
    for (child, w), peak in zip(loads.items(), peaks):
        print(f'{child + " final":<24} ' + ' '.join(f'{v:>11.4g}' for v in w))
        print(f'{child + " peak |.|":<24} ' + ' '.join(f'{v:>11.4g}' for v in peak))
    print('')
    print(f'{"pose in " + model.pose_frame_id:<24} {"x":>11} {"y":>11} {"z":>11} {"qx":>11} '
          f'{"qy":>11} {"qz":>11} {"qw":>11}')
    for frame, (p, q) in poses.items():
        print(f'{frame:<24} ' + ' '.join(f'{v:>11.6g}' for v in p) + ' '
              + ' '.join(f'{v:>11.6g}' for v in q))
    return 0
