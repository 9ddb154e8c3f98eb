"""
``discus campaign``: dispersed runs of a station over cases, on this machine or a Dask cluster.

``discus campaign SPEC.yaml [-o DIR] [--workers N | --scheduler ADDRESS | --serial]
[--resume] [--limit N] [--batch K]`` runs a campaign file (docs/campaigns.md) and streams
one row per run to ``DIR/runs.csv``; ``discus campaign report DIR`` writes the statistics
and pictures of a campaign's table (:mod:`discus_ros.campaign`).
"""

from discus_ros.commands.common import positive_float, positive_int


def add_arguments(parser):
    """Add the arguments of ``discus campaign``."""
    parser.add_argument('spec', metavar='SPEC.yaml | report',
                        help='the campaign file (YAML), or "report" followed by DIR')
    parser.add_argument('directory', nargs='?', metavar='DIR',
                        help='(report) the output directory of a campaign')
    parser.add_argument('-o', '--output', metavar='DIR',
                        help='output directory (default: <name of SPEC>_campaign)')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--workers', type=positive_int, metavar='N',
                       help='worker processes of a local Dask cluster (default: the CPUs)')
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='run on an existing Dask cluster (e.g. tcp://host:8786)')
    where.add_argument('--serial', action='store_true',
                       help='run in this process without Dask (the same table)')
    parser.add_argument('--resume', action='store_true',
                        help='continue the campaign in DIR: run only the runs it lacks')
    parser.add_argument('--limit', type=positive_int, metavar='N',
                        help='run at most N of the missing runs, then stop (the rest with '
                             '--resume)')
    parser.add_argument('--batch', type=positive_int, metavar='K',
                        help="runs per Dask task (default: the file's batch, else at most "
                             '8, at least 4 tasks per worker)')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    parser.add_argument('--probability', type=positive_float, default=0.9973, metavar='P',
                        help='(report) probability of the upper bound (default: 0.9973)')
    parser.add_argument('--confidence', type=positive_float, default=0.90, metavar='C',
                        help='(report) confidence of the upper bound (default: 0.90)')


def run(args):
    """Run ``discus campaign``."""
    from discus_ros.core.errors import InputError

    if args.spec == 'report':
        if not args.directory:
            raise InputError('discus campaign report DIR: missing DIR')
        return _report(args)
    if args.directory:
        raise InputError(f'unexpected argument {args.directory!r} (the output directory is '
                         '-o DIR)')
    return _run(args)


def _report(args):
    from discus_ros.campaign.report import write_report
    from discus_ros.core.errors import InputError

    for name, value in (('--probability', args.probability),
                        ('--confidence', args.confidence)):
        if not 0.0 < value < 1.0:
            raise InputError(f'{name}: must be between 0 and 1 (exclusive), got {value:g}')
    written = write_report(args.directory, args.probability, args.confidence)
    for path in written:
        print(f'wrote {path}')
    return 0


def _run(args):
    import os
    import sys

    from discus_ros.campaign.execution import run_campaign
    from discus_ros.campaign.spec import load_campaign

    campaign = load_campaign(args.spec)
    directory = args.output or (os.path.splitext(os.path.basename(args.spec))[0]
                                + '_campaign')

    def log(text):
        print(f'discus campaign: {text}', file=sys.stderr, flush=True)

    print(f'{campaign.name}: {len(campaign.cases)} cases x {campaign.samples} samples = '
          f'{campaign.total_runs} runs, {len(campaign.dispersions)} dispersed parameters; '
          f'-> {os.path.join(directory, "runs.csv")}', flush=True)
    outcome = run_campaign(campaign, directory, workers=args.workers, scheduler=args.scheduler,
                           serial=args.serial, resume=args.resume, limit=args.limit,
                           batch=args.batch, progress=not args.quiet, log=log)
    where = 'in this process' if not outcome.workers else (
        f'on {outcome.workers} worker{"s" if outcome.workers > 1 else ""} (of which '
        f'{outcome.startup:.1f} s to start or connect to the cluster)')
    rate = outcome.ran / outcome.seconds if outcome.seconds > 0 else 0.0
    print(f'{outcome.ran} runs in {outcome.seconds:.1f} s {where} ({rate:.3g} runs/s); '
          f'{outcome.done} of {outcome.total} in the table'
          + ('' if outcome.complete else ': continue with --resume'))
    if outcome.resubmitted:
        print(f'{outcome.resubmitted} tasks submitted again after a worker was lost')
    for name in ('runs.csv', 'campaign.json'):
        print(f'wrote {os.path.join(directory, name)}')
    return 0
