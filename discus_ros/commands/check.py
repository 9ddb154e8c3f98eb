"""
``discus check``: the model checks of an FE component or of a whole model file.

::

    discus check matrices --mass M.mtx --stiffness K.mtx --grids grids.csv --boundary 100
    discus check op4 outboard.op4 --boundary-grids outboard.asm --units mm-kg-s
    discus check MODEL [--json]

A component is checked as ``discus import`` checks it (rigid-body mass about
the mount and about the centre of mass, modal mass, boundary-modal coupling,
residual stiffness of the rigid tie, effective masses, residual mass, and the
checks of pyYeti's cbcheck on its Craig-Bampton form); a model file per
appendage, interface and vehicle, with the station's mass summary and its
effective-mass table (:mod:`discus_ros.core.fe.checks`,
:mod:`discus_ros.core.fe.station_checks`). Both warn of lengths,
inertias or frequencies implausible for the mass (:mod:`discus_ros.core.fe.plausibility`).
Exit status 0 when every check passes (warnings included, unless
``--strict``), 1 when one fails, 2 on an input error.
"""

from discus_ros.commands.import_fe import add_fe_arguments, fe_spec, report_text, SOURCES


def add_arguments(parser):
    """Add the arguments of ``discus check``."""
    parser.add_argument('source', metavar='SOURCE',
                        help='matrices or op4 (an FE component), else a station model file')
    parser.add_argument('file', nargs='?', metavar='FILE.op4', help='op4: the OP4 file')
    add_fe_arguments(parser)
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--strict', action='store_true',
                        help='exit status 1 on a plausibility warning too (a centre of mass, '
                             'radius of gyration or frequency that does not fit the mass)')


def run(args):
    """Run ``discus check``."""
    import json

    from discus_ros.core.errors import InputError
    from discus_ros.core.fe import component_checks, format_model, model_checks

    if args.source in SOURCES:
        from discus_ros.core.fe import load_component
        report = component_checks(load_component(fe_spec(args, args.source, args.file)))
        print(report_text(report, args.json))
        return _exit_status(report, args.strict)
    if args.file:
        raise InputError(f'a model file takes no second argument (got {args.file!r})')
    from discus_ros.commands.common import load_station
    report = model_checks(load_station(args.source))
    print(json.dumps(report, indent=2, allow_nan=False) if args.json else format_model(report))
    return _exit_status(report, args.strict)


def _exit_status(report, strict):
    if not report['passed']:
        return 1
    return 1 if strict and report.get('warnings') else 0
