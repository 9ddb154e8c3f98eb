"""
``discus csi``: control-structure interaction, a control loop's gain swept over a range.

For each factor of ``--gain-factor`` (``LOW:HIGH:COUNT``, log-spaced, or a list), the loop
``--loop`` is scaled (its output, or with ``--scale bandwidth`` an attitude law's bandwidth)
and the closed-loop modes solved (:mod:`discus_ros.core.control.sweep`). Printed: the damping
ratio of the controlled rigid-body modes and of the lowest elastic modes against the factor,
the first unstable factor (refined) and the mode that goes, and the loop's gain and phase
margins broken at each wrench component of its actuator (python-control). ``-o FILE`` draws
the damping ratios and the root locus (matplotlib); ``--json`` prints it all as JSON.
"""

from discus_ros.commands.common import (add_configuration_options, add_model_argument, configured,
                                        load, positive_int)


def add_arguments(parser):
    """Add the arguments of ``discus csi``."""
    add_model_argument(parser)
    parser.add_argument('--loop', required=True, metavar='NAME',
                        help="the model's control loop to sweep")
    parser.add_argument('--gain-factor', default='0.1:10:60', metavar='LOW:HIGH:COUNT',
                        help='factors on the loop: COUNT log-spaced from LOW to HIGH, or a '
                             'list F1,F2,... (default 0.1:10:60)')
    parser.add_argument('--scale', choices=('gain', 'bandwidth'), default='gain',
                        help="what the factor scales: the loop's output (default), or an "
                             "attitude law's bandwidth (kp f^2, kd f, ki f^3)")
    parser.add_argument('--track', type=positive_int, default=6, metavar='N',
                        help='lowest elastic modes followed (default 6)')
    parser.add_argument('--modes', type=positive_int, metavar='N',
                        help='retained elastic modes (default: all)')
    parser.add_argument('--no-margins', action='store_true',
                        help='skip the margins (they need python-control)')
    parser.add_argument('-o', '--output', metavar='FILE',
                        help='picture of the damping ratios and the root locus (.png, .svg)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    add_configuration_options(parser, 'the sweep')


def run(args):
    """Run ``discus csi``."""
    import json

    import numpy as np

    from discus_ros.core.control import ClosedLoop, gain_sweep, loop_margins, parse_factors
    from discus_ros.core.errors import InputError
    from discus_ros.core.response import ResponseModel
    factors = parse_factors(args.gain_factor)
    station = configured(load(args), args)
    if not station.control:
        raise InputError(f'{station.source}: the model has no control loops '
                         '(docs/model-format.md, "Control")')
    rm = ResponseModel(station, max_modes=args.modes, recovery_dtype=np.float64)
    base = ClosedLoop(rm)
    sweep = gain_sweep(rm, args.loop, factors, args.scale, args.track, loop=base)
    if not args.no_margins:
        sweep.margins = loop_margins(rm, args.loop, loop=base)
    if args.output:
        from discus_ros.plotting import save_figure
        from discus_ros.plotting_control import csi_figure
        save_figure(csi_figure(sweep, title=f'{station.name}: loop {args.loop!r}'),
                    args.output)
    if args.json:
        doc = {'model': station.name, **sweep.to_dict()}
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    print(report(station, base, sweep))
    if args.output:
        print(f'picture: {args.output}')
    return 0


def report(station, base, sweep):
    """Return the text report of a gain sweep."""
    loop = [lp for lp in base.loops if lp.name == sweep.loop][0]
    where = (f'sensor {loop.sensor}, actuator {loop.actuator}' if hasattr(loop, 'sensor')
             else f'controller {loop.file}')
    f = sweep.factors
    lines = [f'{station.name}: loop {sweep.loop!r} ({where}); {sweep.scale} factor '
             f'{f[0]:.4g} to {f[-1]:.4g}, {len(f)} points', '']
    first = sweep.first_unstable
    if first is None:
        lines.append('stable over the whole sweep')
    else:
        below = first['stable_below']
        lines.append(f"first unstable at factor {first['factor']:.5g}"
                     + (f' (stable at {below:.5g})' if below is not None else
                        ' (already at the lowest factor)')
                     + f": {first['mode']}"
                     + (f" (open-loop mode {first['open_loop_mode']})"
                        if first['open_loop_mode'] else '')
                     + f" at {first['frequency_hz']:.4g} Hz")
    lines.append('')
    heads = [t.replace('Rigid-body rotation about ', 'rigid ').replace(
        'Rigid-body translation along ', 'rigid t') for t in sweep.tracked]
    lines.append('damping ratio of the followed modes (negative: growing)')
    lines.append(f'{"factor":>10} ' + ' '.join(f'{h:>9}' for h in heads) + '  stable')
    z = sweep.damping_ratios
    for i, fac in enumerate(f):
        row = ' '.join(f'{v:>9.4f}' if v == v else f'{"-":>9}' for v in z[i])
        lines.append(f'{fac:>10.4g} {row}  {"no" if sweep.unstable_factors[i] else "yes"}')
    lines.append('')
    for key, label in zip(sweep.tracked, sweep.labels):
        if key.startswith('mode'):
            freq = sweep.frequencies_hz[0, sweep.tracked.index(key)]
            lines.append(f'{key:>9}: {label} ({freq:.4g} Hz at factor {f[0]:.3g})')
    if sweep.margins:
        at_one = [r for fac, r in zip(f, sweep.results) if fac == 1.0]
        lines.append('')
        lines.append("margins of the model's gains (factor 1), the loop broken at each actuator "
                     'component, the others closed')
        if at_one and not at_one[0].stable:
            lines.append('(the closed loop is unstable at factor 1: the margins are those of an '
                         'unstable loop)')
        lines.append(f'{"channel":<20} {"gain margin":>12} {"(dB)":>8} {"at (Hz)":>9} '
                     f'{"lower":>8} {"phase margin":>13} {"at (Hz)":>9}')
        for m in sweep.margins:
            lines.append(f'{m.channel:<20} {m.gain_margin:>12.4g} {m.gain_margin_db:>8.2f} '
                         f'{m.phase_crossover_hz:>9.4g} {m.lower_gain_margin:>8.3g} '
                         f'{m.phase_margin_deg:>9.1f} deg {m.gain_crossover_hz:>9.4g}')
    return '\n'.join(lines)
