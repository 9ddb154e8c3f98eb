"""
``discus modes``: the free-free modes of a station, as a table like the paper's Table 2.

``--closed-loop``: the modes with the model's ``control:`` loops closed
(:mod:`discus_ros.core.control.modes`): eigenvalue, frequency, damping ratio, description and
the open-loop mode each continues, with a stability verdict.
"""

from discus_ros.commands.common import (add_configuration_options, add_model_argument, configured,
                                        load, positive_float, positive_int)


def add_arguments(parser):
    """Add the arguments of ``discus modes``."""
    add_model_argument(parser)
    parser.add_argument('--count', '-n', type=positive_int, metavar='N',
                        help='number of elastic modes (default: all, or 100 for large models)')
    parser.add_argument('--max-frequency', type=positive_float, metavar='HZ',
                        help='only modes up to this frequency (Hz)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    parser.add_argument('--method', choices=('auto', 'dense', 'sparse'), default='auto',
                        help='eigen-solver (default: dense up to 800 DOF, else sparse)')
    add_configuration_options(parser)
    parser.add_argument('--closed-loop', action='store_true',
                        help="the modes with the model's control loops closed (eigenvalue, "
                             'frequency, damping ratio, stability; docs/control.md)')


def format_table(result):
    """Return the text table of a :class:`~discus_ros.core.modes.ModalResult`."""
    st = result.system.station
    zero = f'{min(result.rigid_body_modes, 6)} rigid-body modes'
    if result.mechanism_modes:
        zero += (f' and {result.mechanism_modes} mechanism mode'
                 f'{"s" if result.mechanism_modes > 1 else ""}')
    lines = [f'{st.name}: {result.system.dof} DOF, {zero}, '
             f'{result.count} elastic modes ({result.method} solver)',
             '',
             f'{"Mode":>4}  {"Frequency (Hz)":>14}  {"Description":<36}  {"KE %":>5}  '
             f'{"PE %":>5}']
    for d in result.descriptions():
        ke, pe = 100.0 * d.kinetic_share, 100.0 * d.strain_share
        lines.append(f'{d.mode:>4}  {d.frequency_hz:>14.4f}  {d.description:<36}  {ke:>5.1f}  '
                     f'{pe:>5.1f}')
    lines.append('')
    lines.append('KE %, PE %: share of the kinetic and strain energy in the dominant group.')
    return '\n'.join(lines)


def run(args):
    """Run ``discus modes``."""
    import sys

    from discus_ros.core.inputs import collection_paused
    with collection_paused():
        # (Imports and the model: new objects, no garbage; the collector would walk them.)
        from discus_ros.core.modes import solve_modes
        station = configured(load(args), args)
    result = solve_modes(station, count=args.count, max_frequency_hz=args.max_frequency,
                         method=args.method)
    for warning in result.warnings:
        print(f'discus: warning: {warning}', file=sys.stderr)
    closed = closed_loop_of(station, result) if args.closed_loop else None
    if args.json:
        from discus_ros.core.modes.json_text import Shares, write_json
        doc = result.to_dict(shares=Shares)
        if closed is not None:
            doc['closed_loop'] = closed.to_dict()
        write_json(doc, sys.stdout)
        sys.stdout.write('\n')
    elif closed is not None:
        print(format_closed_loop(closed, result))
    else:
        print(format_table(result))
    return 0


def closed_loop_of(station, result):
    """Return the closed-loop modes of ``station`` on the modes ``result`` (InputError: none)."""
    import numpy as np

    from discus_ros.core.control import closed_loop_modes
    from discus_ros.core.errors import InputError
    from discus_ros.core.response import ResponseModel
    if not station.control:
        raise InputError(f'--closed-loop: {station.source}: the model has no control loops '
                         '(docs/model-format.md, "Control")')
    rm = ResponseModel(station, modes=result, recovery_dtype=np.float64)
    closed = closed_loop_modes(rm)
    if not closed.loops:
        raise InputError('--closed-loop: no control loop is active in this configuration '
                         '(a loop on a vehicle closes when it is docked: --dock)')
    return closed


def format_closed_loop(closed, result):
    """Return the text table of :class:`~discus_ros.core.control.ClosedLoopModes`."""
    st = result.system.station
    loops = ', '.join(closed.loops)
    lines = [f'{st.name}: {result.system.dof} DOF, {result.count} elastic modes, closed loop '
             f'({loops}); {closed.rigid_body_modes} free rigid-body modes (directions the '
             'loops neither see nor drive)',
             '',
             f'{"Mode":>4}  {"Frequency (Hz)":>14}  {"Damping":>8}  {"Eigenvalue (1/s)":>24}  '
             f'{"Description":<36}  Continues (MAC)']
    for i, m in enumerate(closed.modes, start=1):
        lam = m.eigenvalue
        eig = f'{lam.real:+.5g} {"+" if lam.imag >= 0 else "-"} {abs(lam.imag):.5g}j'
        cont = ('rigid body' if m.kind == 'rigid' else
                f'mode {m.open_loop_mode}' if m.open_loop_mode is not None else m.kind)
        lines.append(f'{i:>4}  {m.frequency_hz:>14.4f}  {m.damping_ratio:>8.4f}  {eig:>24}  '
                     f'{m.description:<36}  {cont} ({m.mac:.2f})')
    lines.append('')
    lines.append(closed.verdict())
    return '\n'.join(lines)


def __getattr__(name):
    """``write_json`` and ``Shares`` (in :mod:`~discus_ros.core.modes.json_text`), as before."""
    if name in ('write_json', 'Shares'):
        from discus_ros.core.modes import json_text
        return getattr(json_text, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
