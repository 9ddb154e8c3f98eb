"""``discus calibrate``: fit model parameters to target natural frequencies (and shapes)."""

from discus_ros.commands.common import load_station, positive_int


def add_arguments(parser):
    """Add the arguments of ``discus calibrate``."""
    parser.add_argument('model', metavar='MODEL', help='station model file to calibrate (YAML)')
    parser.add_argument('--targets', '-t', required=True, metavar='FILE',
                        help='targets file: frequencies, optional mode shapes at measured '
                             'frames, pairing (order, description or mac), parameters (YAML)')
    parser.add_argument('--params', nargs='+', metavar='NAME',
                        help="parameters to fit instead of the targets file's: "
                             'stiffness:MODULE[:DOF[,DOF2]], frequency:NAME[:MODE], mass:NAME, '
                             'beam:NAME:FIELD, e.g. stiffness:ATM:rz stiffness:ATM:x,ry '
                             '"frequency:ATM Solar Array:2" mass:CSM (bounds from the targets '
                             'file when it names them, else [0.1, 10])')
    parser.add_argument('--output', '-o', required=True, metavar='OUT.yaml',
                        help='calibrated model file to write (only written on success)')
    parser.add_argument('--max-evaluations', type=positive_int, metavar='N',
                        help='limit of model evaluations per fit (default: targets file, 2000)')


def run(args):
    """Run ``discus calibrate``."""
    import dataclasses
    import os

    from discus_ros.core.calibration import calibrate, format_report, load_targets, write_model
    from discus_ros.core.errors import CalibrationError

    if os.path.abspath(args.output) == os.path.abspath(args.model):
        raise CalibrationError(f'{args.output}: the output must not overwrite the input model')
    station = load_station(args.model)
    targets = load_targets(args.targets)
    if args.max_evaluations:
        targets = dataclasses.replace(targets, max_evaluations=args.max_evaluations)
    params = None
    if args.params:
        known = {name: (bounds, initial) for name, bounds, initial in targets.parameters}
        params = [(name, *known.get(name, (None, None))) for name in args.params]
    result = calibrate(station, targets, params)
    print(format_report(result))
    header = (f'# Calibrated by: discus calibrate {os.path.basename(args.model)} --targets '
              f'{os.path.basename(args.targets)}\n'
              f'# RMS difference to the targets: {result.rms_percent(result.after):.2f} %'
              + (f' ({len(result.unpaired())} target(s) unpaired)' if result.unpaired() else '')
              + '\n')
    write_model(result.raw, args.output, header)
    print(f'\nwrote {args.output}')
    return 0
