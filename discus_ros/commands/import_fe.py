"""
``discus import``: an appendage entry of the model file from a finite-element model.

Two sources (docs/fe-import.md; each command on one line)::

    discus import matrices --mass M.mtx --stiffness K.mtx --grids grids.csv
        --boundary 100 --modes 8 --name beam --parent hub --mount 0,0,0 -o beam.yaml
    discus import op4 outboard.op4 --boundary-grids outboard.asm --units mm-kg-s
        --name outboard --parent hub -o outboard.yaml

The component checks (:mod:`discus_ros.core.fe.checks`) are printed (on stdout
with ``-o``, else on stderr beside the YAML on stdout); a failed check stops
the import with one line and exit status 2 unless ``--accept-failed-checks``.
"""

import sys

from discus_ros.commands.common import positive_float, positive_int

SOURCES = ('matrices', 'op4')


def _argument():
    import argparse

    from discus_ros.core.inputs import CommandLine
    return CommandLine(argparse.ArgumentTypeError)


def id_list(text):
    """Argparse type: grid ids ``ID[,ID...]``."""
    out = []
    for part in text.split(','):
        try:
            out.append(int(part))
        except ValueError:
            raise _argument().error(None, f'expected grid ids ID[,ID...], got {text!r}') \
                from None
    return out


def numbers(count_ok):
    """Return an argparse type: comma-separated numbers, as many as one of ``count_ok``."""
    def parse(text):
        from discus_ros.core.inputs import parse_number
        values = [parse_number(p, _argument()) for p in text.split(',')]
        if len(values) not in count_ok:
            raise _argument().error(None, f'expected {" or ".join(map(str, count_ok))} '
                                          f'comma-separated numbers, got {text!r}')
        return values
    return parse


def add_fe_arguments(parser):
    """Add the options that describe an FE source (shared with ``discus check``)."""
    fe = parser.add_argument_group('FE source')
    fe.add_argument('--mass', metavar='FILE', help='matrices: mass matrix (.mtx or .npz)')
    fe.add_argument('--stiffness', metavar='FILE', help='matrices: stiffness matrix (.mtx, .npz)')
    fe.add_argument('--grids', metavar='FILE.csv',
                    help='matrices: grid table, header id,x,y,z[,roll,pitch,yaw] (component '
                         'frame, FE units; DOF order per grid x, y, z, rx, ry, rz)')
    fe.add_argument('--boundary', type=id_list, metavar='ID[,ID...]',
                    help='matrices: grid(s) clamped to the mount (several: tied rigidly)')
    fe.add_argument('--boundary-grids', metavar='FILE',
                    help='op4: boundary grids in the order of the boundary DOF: a CSV table '
                         'or NASTRAN bulk data (.asm/.dat/.blk/.bdf/.pch, output frames CD read)')
    fe.add_argument('--mass-name', metavar='NAME', help='op4: mass matrix name (default: MAA, '
                                                        'MXX, ...)')
    fe.add_argument('--stiffness-name', metavar='NAME', help='op4: stiffness matrix name')
    fe.add_argument('--units', metavar='SYSTEM',
                    help='unit system of the FE model, required (no default): SI, mm-kg-s '
                         '(force mN), tonne-mm-s (force N), in-lbf-s (mass lbf s^2/in)')
    fe.add_argument('--modes', type=positive_int, metavar='N', help='keep the lowest N modes')
    fe.add_argument('--max-frequency', type=positive_float, metavar='HZ',
                    help='keep the modes up to HZ')
    fe.add_argument('--reference-point', type=numbers((3,)), metavar='X,Y,Z',
                    help='mount point in the FE frame, FE units (default: the boundary grid, '
                         'or the centre of the boundary grids)')
    fe.add_argument('--nodes', type=id_list, metavar='ID[,ID...]',
                    help='recovery nodes: matrices, grids (default: 4 grids out to the '
                         'farthest); op4 with --dtm, recovered grids (default: all but the '
                         'boundary grids)')
    fe.add_argument('--dtm', metavar='NAME',
                    help='op4: displacement recovery matrix in the same file (e.g. MUG1): its '
                         'recovered grids become nodes (pictures, poses, RViz)')
    fe.add_argument('--dtm-grids', metavar='FILE',
                    help='op4: the grids the DTM recovers (CSV or NASTRAN bulk data, output '
                         'frames read; 6 DTM rows per grid in increasing id)')
    fe.add_argument('--atm', metavar='NAME',
                    help="op4, with --dtm: acceleration recovery matrix of the DTM's grids "
                         '(e.g. MUG1 again): checked equal to the DTM, whose shapes give the '
                         "nodes' accelerations")
    fe.add_argument('--ltm', metavar='NAME',
                    help='op4: load recovery matrix in the same file (e.g. MEF1, element '
                         'forces): its rows become named internal loads (simulate, campaign, '
                         'plant, response_node)')
    fe.add_argument('--ltm-rows', metavar='FILE',
                    help='op4: the LTM rows: a CSV table name,quantity (force, moment, '
                         'stress), or a NASTRAN punch file with its TEF1 table (--ltm-element)')
    fe.add_argument('--ltm-element', metavar='TYPE',
                    help="op4: the element type of a punch file's TEF1 items (CBAR: rows "
                         'CBAR<id>_BM1A ... _TRQ)')


def _check_options(args):
    """Refuse grid ids beyond 64 bits, a node given twice, a mount point beyond the bound."""
    from discus_ros.core.errors import InputError
    from discus_ros.core.fe import MAX_COORDINATE, MAX_GRID_ID
    for option, ids in (('--boundary', args.boundary), ('--nodes', args.nodes)):
        seen = set()
        for gid in ids or ():
            if abs(gid) > MAX_GRID_ID:
                raise InputError(f'{option}: grid id {gid} is beyond the 64-bit range (at most '
                                 f'{MAX_GRID_ID})')
            if gid in seen:
                raise InputError(f'{option}: grid {gid} given twice')
            seen.add(gid)
    if args.reference_point is not None:
        worst = max(abs(v) for v in args.reference_point)
        if worst > MAX_COORDINATE:
            raise InputError(f'--reference-point: coordinate {worst:g} beyond '
                             f'{MAX_COORDINATE:g} (FE length units)')


def fe_spec(args, source, file=None):
    """Return the ``fe:`` mapping of the command-line options (see fe.appendage)."""
    from discus_ros.core.errors import InputError
    from discus_ros.core.fe import MISSING
    _check_options(args)
    spec = {'format': source, 'units': args.units}
    if source == 'matrices':
        for opt in ('mass', 'stiffness', 'grids', 'boundary'):
            if getattr(args, opt) is None:
                raise InputError(f'--{opt}: required with matrices')
        spec.update(mass=args.mass, stiffness=args.stiffness, grids=args.grids,
                    boundary=args.boundary)
    else:
        if file is None:
            raise InputError('op4: the OP4 file is required (discus import op4 FILE ...)')
        if args.boundary_grids is None:
            raise InputError('--boundary-grids: required with op4')
        spec.update(file=file, boundary_grids=args.boundary_grids)
        if args.mass_name:
            spec['mass_name'] = args.mass_name
        if args.stiffness_name:
            spec['stiffness_name'] = args.stiffness_name
    for key in ('dtm', 'dtm_grids', 'atm', 'ltm', 'ltm_rows', 'ltm_element'):
        if getattr(args, key):              # with matrices: refused by the spec's check
            spec[key] = getattr(args, key)
    if args.nodes is not None:
        spec['nodes'] = args.nodes
    if args.units is None:
        raise InputError(f'--units: {MISSING}')
    if args.modes is not None:
        spec['mode_count'] = args.modes
    if args.max_frequency is not None:
        spec['max_frequency_hz'] = args.max_frequency
    if args.reference_point is not None:
        spec['reference_point'] = args.reference_point
    return spec


def add_arguments(parser):
    """Add the arguments of ``discus import``."""
    parser.add_argument('source', choices=SOURCES, help='matrices (full M and K) or op4 '
                                                        '(Craig-Bampton, NASTRAN)')
    parser.add_argument('file', nargs='?', metavar='FILE.op4', help='op4: the OP4 file')
    add_fe_arguments(parser)
    out = parser.add_argument_group('appendage entry')
    out.add_argument('--name', required=True, help='appendage name')
    out.add_argument('--group', help='display group (default: the name)')
    out.add_argument('--parent', required=True, help='rigid module it is mounted on')
    out.add_argument('--mount', type=numbers((3, 6)), default=[0.0, 0.0, 0.0],
                     metavar='X,Y,Z[,ROLL,PITCH,YAW]',
                     help='pose of the appendage frame (FE axes, origin at the mount point) in '
                          'the parent frame: m and rad (default 0)')
    out.add_argument('--damping-ratio', type=float, metavar='ZETA',
                     help='modal damping ratio of every mode')
    out.add_argument('--output', '-o', metavar='OUT.yaml', help='file to write (default stdout)')
    out.add_argument('--json', action='store_true', help='print the check report as JSON')
    out.add_argument('--accept-failed-checks', action='store_true',
                     help='write the entry even when a component check fails')


def check_names(args):
    """Check the appendage names and values given on the command line."""
    from discus_ros.core.inputs import schema
    where = schema.CommandLine()
    schema.name(args.name, where, '--name')
    schema.name(args.parent, where, '--parent')
    if args.damping_ratio is not None:
        schema.number(args.damping_ratio, where, '--damping-ratio', nonnegative=True)
    if len(args.mount) == 6:
        schema.angles(args.mount[3:], where, '--mount')


def report_text(report, as_json):
    """Return the check report as text or JSON."""
    import json

    from discus_ros.core.fe import format_component
    return json.dumps(report, indent=2, allow_nan=False) if as_json else \
        format_component(report)


def run(args):
    """Run ``discus import``."""
    import os

    from discus_ros.core.inputs import yamlio
    from discus_ros.core.errors import ModelError
    from discus_ros.core.fe import appendage_entry, component_checks, load_component

    check_names(args)
    if args.source == 'matrices' and args.file:
        from discus_ros.core.errors import InputError
        raise InputError(f'matrices takes no FILE argument (got {args.file!r}); use --mass and '
                         '--stiffness')
    spec = fe_spec(args, args.source, args.file)
    model = load_component(spec)
    report = component_checks(model)
    text = report_text(report, args.json)
    if not report['passed'] and not args.accept_failed_checks:
        print(text, file=sys.stderr)
        main = spec.get('file') or spec.get('stiffness')
        raise ModelError('component check failed: ' + '; '.join(report['failures']) +
                         ' (nothing written; --accept-failed-checks writes it anyway)', main)
    files = ', '.join(os.path.basename(str(spec[k])) for k in
                      ('file', 'mass', 'stiffness', 'grids', 'boundary_grids') if k in spec)
    notes = (f'Imported by discus import {args.source} from {files}; units {model.units.name} '
             f'converted to SI; boundary grids {", ".join(map(str, model.boundary))}; mount '
             'point (FE frame, FE units) ' +
             ', '.join(f'{v:g}' for v in model.reference_point_fe) + '.')
    entry = appendage_entry(model, args.name, args.parent, args.mount[:3],
                            args.mount[3:] if len(args.mount) == 6 else (0.0, 0.0, 0.0),
                            args.group, args.damping_ratio, notes)
    body = yamlio.dump([entry])
    header = (f'# One appendage entry (discus import {args.source}): paste it under the '
              '"appendages:" of a model.\n')
    if args.output:
        try:
            with open(args.output, 'w', encoding='utf-8') as fh:
                fh.write(header + body)
        except OSError as exc:
            raise ModelError(f'cannot write: {exc.strerror or exc}', args.output) from None
        print(text)
        from discus_ros.commands.common import wrote
        wrote(args.output, args)         # (on stderr with --json: stdout is the document)
    else:
        print(text, file=sys.stderr)
        sys.stdout.write(header + body)
    return 0
