r"""
``discus bode``: magnitude and phase of the flexible plant, with the modes marked by name.

For every input-output pair the frequency response of the plant
(:meth:`~discus_ros.core.plant.Plant.frequency_response`, modal form) is drawn
over a logarithmic frequency range: one magnitude and one phase panel per
output (outputs have different units), one line per input. The grid holds
every retained mode's frequency and its half-power points, so the resonances
are sampled at their peaks.

Modes marked: an elastic mode is marked (a dotted line, its number and
description) when it dominates the response of some drawn pair at its own
frequency, i.e. when its resonant term

.. math:: |H_m(i\omega_m)| = \frac{|(c_{q,m} + i\omega_m c_{\dot q,m})\, b_m|}
                                  {\omega_m d_m}

is at least :data:`MARK_SHARE` of :math:`|H(i\omega_m)|`. Neighbouring marked
modes with the same description (within 3 % in frequency) share one label
(``17-20 ATM Solar Array Twisting``).

``--csv FILE`` writes the numbers: ``frequency_hz``, then for every pair
``<output> <- <input> magnitude`` and ``... phase_deg``.
"""

import os

from discus_ros.commands.common import number, positive_int
from discus_ros.commands.plant import add_plant_options, build_plant

#: Share of the response at its frequency above which a mode is marked.
MARK_SHARE = 0.5
#: Most input-output pairs drawn in one picture.
MAX_PAIRS = 24
#: Most outputs (panel pairs) in one picture.
MAX_OUTPUTS = 4
#: Frequencies a Bode plot may span (Hz): 1 nHz to 1 GHz.
FREQUENCY_RANGE_HZ = (1e-9, 1e9)
#: Most log-spaced frequencies (``--points``).
MAX_POINTS = 10 ** 7
#: Bytes per frequency and input-output pair: the complex response, magnitude, phase and
#: their copies (the frequencies themselves and the modal gains of a chunk besides).
BYTES_PER_POINT_PAIR = 64


def add_arguments(parser):
    """Add the arguments of ``discus bode``."""
    add_plant_options(parser)
    parser.add_argument('--fmin', metavar='HZ',
                        help='lowest frequency, 1e-9 to 1e9 Hz (default: a fifth of the lowest '
                             'elastic mode)')
    parser.add_argument('--fmax', metavar='HZ',
                        help='highest frequency, 1e-9 to 1e9 Hz (default: 1.5 x the highest '
                             'retained mode)')
    parser.add_argument('--points', type=positive_int, default=1500, metavar='N',
                        help='log-spaced frequencies (default 1500, at most 1e7), plus the '
                             'modes')
    parser.add_argument('-o', '--output-file', metavar='FILE',
                        help='picture, .png or .svg')
    parser.add_argument('--csv', metavar='FILE', help='write the numbers to FILE')
    parser.add_argument('--size', metavar='WxH', default='1200x900',
                        help='picture size in pixels (default 1200x900)')
    parser.add_argument('--title', help='picture title (default: model, inputs, outputs)')
    parser.add_argument('--db', action='store_true',
                        help='magnitude in dB (20 log10 |H|) on a linear axis; the --csv '
                             'magnitudes stay |H|')


def frequency_grid(p, fmin=None, fmax=None, points=1500):
    """Return log-spaced frequencies (Hz) with every mode in range and its half-power points."""
    import numpy as np

    from discus_ros.core.errors import InputError
    elastic = p.frequencies_hz[p.frequencies_hz > 0]
    lo = fmin if fmin is not None else (elastic[0] / 5 if len(elastic) else 0.01)
    hi = fmax if fmax is not None else (elastic[-1] * 1.5 if len(elastic) else 10.0)
    if not hi > lo:
        raise InputError(f'--fmax {hi:g} Hz must be above --fmin {lo:g} Hz')
    zeta = p.damping_ratios[p.frequencies_hz > 0]
    near = np.concatenate([elastic, elastic * (1 - zeta), elastic * (1 + zeta)])
    grid = np.concatenate([np.geomspace(lo, hi, points), near[(near >= lo) & (near <= hi)]])
    return np.unique(grid)


def marked_modes(p, response, share=MARK_SHARE):
    """
    Return the elastic modes that dominate some pair at their own frequency.

    Returns a list of ``(index, frequency_hz, resonant share)``, ``index`` into
    the plant's modes, for the modes inside the response's frequency range.
    """
    import numpy as np
    f = response.frequencies_hz
    out = []
    for m in np.flatnonzero(p.frequencies_hz > 0):
        fm = p.frequencies_hz[m]
        if not f[0] <= fm <= f[-1] or p.damping[m] <= 0:
            continue
        w = 2 * np.pi * fm
        c = p.modal_output_displacement[:, m] + 1j * w * p.modal_output_velocity[:, m]
        term = np.abs(np.outer(c, p.modal_input[m])) / (w * p.damping[m])
        total = np.abs(p.frequency_response([fm]).response[0])
        scale = np.max(total)
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio = np.where(total > 1e-9 * scale, term / total, 0.0)
        best = float(np.max(ratio)) if ratio.size else 0.0
        if best >= share:
            out.append((int(m), float(fm), best))
    return out


def mode_labels(p, marked):
    """
    Return ``(frequency_hz, number, description)`` per group of neighbouring modes.

    Neighbours: the same description, within 3 % in frequency (``'17-20'``).
    """
    groups = []
    for m, fm, _ in marked:
        text = p.mode_descriptions[m].split(', ', 2)
        desc = text[2] if len(text) > 2 else ''
        number = p.mode_names[m][4:]
        if groups and groups[-1][2] == desc and fm <= groups[-1][1] * 1.03:
            groups[-1][3].append(number)
            groups[-1][1] = fm
            continue
        groups.append([fm, fm, desc, [number]])
    out = []
    for f0, f1, desc, numbers in groups:
        tag = numbers[0] if len(numbers) == 1 else f'{numbers[0]}-{numbers[-1]}'
        out.append(((f0 * f1) ** 0.5, tag, desc))
    return out


def _unit(name, p=None):
    """
    Return the unit of a signal name (``load:ATM.mx`` -> ``N m``, ``OWS.mx`` -> ``N m``).

    ``p``: the plant, whose ``output_units`` name an internal load's by its quantity.
    """
    from discus_ros.core.plant.signals import signal_unit
    if p is not None and name in p.output_names and getattr(p, 'output_units', ()):
        return p.output_units[p.output_names.index(name)]
    return signal_unit(name)


def bode_figure(p, response, marked, size=(1200, 900), title=None, db=False):
    """
    Draw magnitude and phase of every pair of ``response``; mark the ``marked`` modes.

    ``db``: magnitude as ``20 log10 |H|`` (dB) on a linear axis. One legend for the
    figure (each input's colour, the same in every panel), at the right of the panels,
    above the list of the modes marked: it covers no curve.
    """
    import numpy as np

    from discus_ros.core.errors import InputError
    from discus_ros.plotting import check_size, new_figure, style
    from discus_ros.scene import group_color
    size = check_size(size)
    n_out, n_in = len(response.output_names), len(response.input_names)
    if n_out > MAX_OUTPUTS or n_out * n_in > MAX_PAIRS:
        raise InputError(f'{n_out} outputs x {n_in} inputs: a picture shows at most '
                         f'{MAX_OUTPUTS} outputs and {MAX_PAIRS} pairs (use --csv for more)')
    f = response.frequencies_hz
    mag = response.magnitude
    phase = response.phase_deg
    labels = mode_labels(p, marked)
    with style(size):
        fig = new_figure(size)
        heights = []
        for _ in range(n_out):
            heights += [1.6, 1.0]
        gs = fig.add_gridspec(2 * n_out, 1, height_ratios=heights, left=0.09, right=0.7,
                              top=0.86, bottom=0.08, hspace=0.1)
        axes = []
        for o, out_name in enumerate(response.output_names):
            ax_m = fig.add_subplot(gs[2 * o, 0], sharex=axes[0] if axes else None)
            ax_p = fig.add_subplot(gs[2 * o + 1, 0], sharex=ax_m)
            axes += [ax_m, ax_p]
            for i, in_name in enumerate(response.input_names):
                col = group_color(i)
                if db:
                    with np.errstate(divide='ignore'):
                        ax_m.semilogx(f, 20.0 * np.log10(mag[:, o, i]), color=col, lw=1.3)
                else:
                    ax_m.loglog(f, mag[:, o, i], color=col, lw=1.3)
                ax_p.semilogx(f, phase[:, o, i], color=col, lw=1.1)
            in_units = sorted({_unit(n) for n in response.input_names})
            per = in_units[0] if len(in_units) == 1 else 'input'
            unit = f'{_unit(out_name, p)}/{per}'
            magnitude = f'|H| [dB re 1 {unit}]' if db else f'|H| [{unit}]'
            ax_m.set_ylabel(f'{out_name}\n{magnitude}')
            ax_p.set_ylabel('phase [deg]')
            for ax in (ax_m, ax_p):
                ax.grid(True, which='both', color=(0.92, 0.92, 0.92))
                ax.set_axisbelow(True)
                for fm, _, _ in labels:
                    ax.axvline(fm, color=(0.45, 0.45, 0.45), lw=0.8, ls=':')
            lo, hi = np.nanmin(phase[:, o]), np.nanmax(phase[:, o])
            step = 90.0 if hi - lo <= 720 else 180.0
            ax_p.set_yticks(np.arange(np.floor(lo / step) * step,
                                      np.ceil(hi / step) * step + 1, step))
        for ax in axes[:-1]:
            ax.tick_params(which='both', labelbottom=False)
        axes[-1].set_xlabel('frequency [Hz]')
        axes[0].set_xlim(f[0], f[-1])
        # Mode numbers above the top panel (staggered where they crowd), names at the right.
        span = np.log10(f[-1] / f[0])
        last = [-np.inf] * 3
        for fm, tag, _ in labels:
            x = np.log10(fm / f[0]) / span
            row = next((r for r in range(3) if x - last[r] > 0.035), 0)
            last[row] = x
            axes[0].annotate(tag, xy=(fm, 1.0), xycoords=('data', 'axes fraction'),
                             xytext=(0, 3 + 11 * row), textcoords='offset points', ha='center',
                             va='bottom', fontsize='x-small', color=(0.25, 0.25, 0.25))
        # The inputs' legend, then the modes marked, in the column right of the panels.
        from matplotlib.lines import Line2D
        handles = [Line2D([], [], color=group_color(i), lw=1.3) for i in range(n_in)]
        names = [f'{n} [{_unit(n)}]' for n in response.input_names]
        legend = fig.legend(handles, names, loc='upper left', bbox_to_anchor=(0.72, 0.86),
                            frameon=False, title='inputs', alignment='left')
        fig.canvas.draw()
        box = legend.get_window_extent().transformed(fig.transFigure.inverted())
        lines = ['modes marked (dotted):'] + [f'{tag:>6}  {fm:7.3f} Hz  {desc}'
                                              for fm, tag, desc in labels]
        fig.text(0.72, box.y0 - 0.02, '\n'.join(lines), ha='left', va='top',
                 family='monospace', fontsize='x-small', color=(0.2, 0.2, 0.2))
        fig.discus_legend = legend
        what = 'inertial poses' if p.inertial_poses else f'poses relative to {p.pose_reference}'
        fig.suptitle(title or f'{p.station_name}: frequency response', x=0.09, ha='left',
                     y=0.975, fontweight='bold')
        elastic = p.mode_count - p.rigid_body_modes
        fig.text(0.09, 0.935, f'{elastic} elastic and {p.rigid_body_modes} zero-frequency '
                 f'modes, {what}; a mode is marked where it dominates a pair',
                 ha='left', va='center', color=(0.3, 0.3, 0.3), fontsize='small')
    return fig


def write_csv(response, path):
    """Write the magnitude and phase of every pair to ``path``."""
    import numpy as np

    from discus_ros.core.errors import InputError
    cols = ['frequency_hz']
    data = [response.frequencies_hz]
    mag, phase = response.magnitude, response.phase_deg
    for o, out_name in enumerate(response.output_names):
        for i, in_name in enumerate(response.input_names):
            cols += [f'{out_name} <- {in_name} magnitude', f'{out_name} <- {in_name} phase_deg']
            data += [mag[:, o, i], phase[:, o, i]]
    try:
        with open(path, 'w') as fh:
            fh.write(','.join(cols) + '\n')
            np.savetxt(fh, np.column_stack(data), fmt='%.12g', delimiter=',')
    except OSError as exc:
        raise InputError(f'{path}: cannot write: {exc.strerror or exc}') from None


def run(args):
    """Run ``discus bode``."""
    import numpy as np

    from discus_ros.commands.common import figure_size
    from discus_ros.core.errors import InputError
    from discus_ros.plotting import save_figure
    if not args.output_file and not args.csv:
        raise InputError('give -o FILE.png|.svg, --csv FILE, or both')
    size = figure_size(args.size)
    if args.output_file:
        suffix = os.path.splitext(args.output_file)[1].lower()
        if suffix not in ('.png', '.svg'):
            raise InputError(f'{args.output_file}: unsupported picture format '
                             f'{suffix or "(none)"!r} (use .png or .svg)')
    fmin = None if args.fmin is None else number(args.fmin, '--fmin', positive=True)
    fmax = None if args.fmax is None else number(args.fmax, '--fmax', positive=True)
    lo, hi = FREQUENCY_RANGE_HZ
    for option, value in (('--fmin', fmin), ('--fmax', fmax)):
        if value is not None and not lo <= value <= hi:
            raise InputError(f'{option} {value:g}: must be from {lo:g} to {hi:g} Hz')
    if args.points > MAX_POINTS:
        raise InputError(f'--points {args.points}: at most {MAX_POINTS:.0e}')
    p = build_plant(args)
    from discus_ros.core.inputs import check_bytes
    pairs = len(p.output_names) * len(p.input_names)
    check_bytes((args.points + 3 * p.mode_count) * (16 + BYTES_PER_POINT_PAIR * pairs),
                f'a frequency response of {args.points} points x {pairs} pairs', InputError,
                'lower --points, or fewer --input/--output')
    grid = frequency_grid(p, fmin, fmax, args.points)
    response = p.frequency_response(grid)
    if not np.isfinite(response.response).all():
        bad = response.frequencies_hz[~np.isfinite(response.response).all(axis=(1, 2))]
        raise InputError(f'the response is not finite at {bad[0]:g} Hz (a zero-frequency mode '
                         'at 0 Hz?): give another --fmin')
    if args.csv:
        write_csv(response, args.csv)
    marked = marked_modes(p, response)
    if args.output_file:
        save_figure(bode_figure(p, response, marked, size, args.title, args.db),
                    args.output_file)
    names = ', '.join(f'{tag} {desc}' for _, tag, desc in mode_labels(p, marked))
    print(f'{p.station_name}: {len(response.output_names)} outputs x '
          f'{len(response.input_names)} inputs, {len(grid)} frequencies '
          f'{grid[0]:.3g}-{grid[-1]:.3g} Hz; modes marked: {names or "none"}')
    for path in (args.output_file, args.csv):
        if path:
            print(f'wrote {path}')
    return 0
