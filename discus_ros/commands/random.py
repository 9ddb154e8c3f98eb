# noqa: A005 (the module of the "discus random" command; imports are absolute)
r"""
``discus random``: random vibration of any plant output, its band spectrum and limit margins.

Two routes to the same report (:mod:`discus_ros.core.vibration`, docs/random-vibration.md):

* **PSD inputs**: ``--input FRAME[:COMPONENTS] --psd FILE.csv`` (repeatable, paired in
  order; every component of an input gets the file's PSD, uncorrelated with the others
  unless ``--coherence`` says otherwise): the response PSD and RMS of every ``--output`` by
  the exact integral of :math:`H S H^H` (adaptive refinement around every resonance);
* **time histories**: ``--scenario FILE.yaml --duration T [--dt DT] [--window T]``: the
  scenario's wrench events (constants, pulses, CSV histories) through the exact
  time-domain response; the band spectrum from the periodogram of the simulated outputs.

Every output gets its RMS, PSD and one-third-octave band RMS (base-10 bands); ``--limit
FILE.csv`` (``center_hz,rms_g|rms_ug|rms_m_s2|rms``) adds each band's margin and the worst
band. ``--band-figure`` draws the band spectrum against the limit, ``--psd-figure`` the output
PSD with the modes marked (as ``discus bode`` marks them). ``--json`` prints
``outputs: {"<signal>": {rms, psd: {frequency_hz, value}, bands: [{center_hz, rms, ...}]}}``
with the signal names of ``discus plant`` (``acceleration:Canister/center.ax``).
"""

import math
import os

from discus_ros.commands.common import number, positive_int
from discus_ros.commands.plant import add_plant_options

#: Display units of a translational acceleration: name -> (factor from m/s^2, label).
DISPLAY_UNITS = {'si': (1.0, 'm/s^2'), 'g': (1.0 / 9.80665, 'g'),
                 'ug': (1e6 / 9.80665, 'micro-g')}
#: Most outputs drawn in one picture.
MAX_PANELS = 6


def add_arguments(parser):
    """Add the arguments of ``discus random``."""
    add_plant_options(parser, scenario_state=False)
    parser.add_argument('--psd', action='append', default=[], metavar='FILE.csv',
                        help='PSD of the input given in the same position (CSV frequency_hz,'
                             'psd in the input unit^2/Hz, log-log between points, zero outside)')
    parser.add_argument('--coherence', action='append', default=[],
                        metavar='IN1,IN2,GAMMA[,PHASE_DEG]',
                        help='correlate two input signals (names such as OWS.fx, or numbers '
                             'from 1): S_12 = GAMMA e^(i PHASE) sqrt(S_1 S_2) (repeatable)')
    parser.add_argument('--scenario', metavar='FILE.yaml',
                        help='wrench events (constants, pulses, CSV histories) instead of PSDs: '
                             'the band spectrum of the simulated response')
    parser.add_argument('--duration', metavar='T', help='with --scenario: record length (s)')
    parser.add_argument('--dt', default='0.01', metavar='DT',
                        help='with --scenario: step (s; default 0.01; the Nyquist frequency is '
                             '1 / (2 DT))')
    parser.add_argument('--window', metavar='T',
                        help='with --scenario: spectrum window (s; default the whole record); '
                             'the band RMS is the largest over the windows')
    parser.add_argument('--limit', metavar='FILE.csv',
                        help='band limit: CSV center_hz,rms_g (or rms_ug, rms_m_s2, rms): each '
                             "band's margin and the worst band")
    parser.add_argument('--units', choices=tuple(DISPLAY_UNITS), default='si',
                        help='display unit of translational accelerations in the table and '
                             'pictures: si (m/s^2, default), g or ug (micro-g); JSON is SI')
    parser.add_argument('--points', type=positive_int, default=1000, metavar='N',
                        help='log-spaced frequencies of the output PSD (default 1000), plus the '
                             'modes and their half-power points')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--band-figure', metavar='FILE',
                        help='picture (.png, .svg): band spectra against the limit')
    parser.add_argument('--psd-figure', metavar='FILE',
                        help='picture (.png, .svg): output PSDs with the modes marked')
    parser.add_argument('--size', metavar='WxH', default='1200x900',
                        help='picture size in pixels (default 1200x900)')
    parser.add_argument('--title', help='picture title')


# ---------------------------------------------------------------------------- options

def _plant_options(args):
    from discus_ros.commands.common import count
    return {
        'max_modes': None if args.modes is None else count(args.modes, '--modes', lo=0),
        'max_frequency_hz': None if args.max_frequency is None else number(
            args.max_frequency, '--max-frequency', positive=True),
        'damping_ratio': None if args.damping is None else number(
            args.damping, '--damping', nonnegative=True),
        'rigid_body': not args.flex_only, 'pose_reference': args.pose_reference,
        'residual_correction': not args.no_residual,
    }


def parse_coherence(texts, input_names):
    """Return the ``(i, j, gamma, phase_deg)`` of ``--coherence`` options (0-based i, j)."""
    from discus_ros.core.errors import InputError
    out = []
    for text in texts:
        parts = [p.strip() for p in text.split(',')]
        if len(parts) not in (3, 4):
            raise InputError(f'--coherence {text!r}: expected IN1,IN2,GAMMA[,PHASE_DEG]')
        ij = []
        for part in parts[:2]:
            if part in input_names:
                ij.append(input_names.index(part))
                continue
            try:
                k = int(part)
            except ValueError:
                k = 0
            if not 1 <= k <= len(input_names):
                raise InputError(f'--coherence {text!r}: {part!r} is no input (inputs: '
                                 + ', '.join(input_names) + ', or 1..'
                                 + f'{len(input_names)})')
            ij.append(k - 1)
        gamma = number(parts[2], f'--coherence {text}', nonnegative=True)
        phase = number(parts[3], f'--coherence {text}') if len(parts) == 4 else 0.0
        out.append((ij[0], ij[1], gamma, phase))
    return out


def _figure_paths(args):
    from discus_ros.core.errors import InputError
    for option, path in (('--band-figure', args.band_figure), ('--psd-figure', args.psd_figure)):
        if path:
            suffix = os.path.splitext(path)[1].lower()
            if suffix not in ('.png', '.svg'):
                raise InputError(f'{option} {path}: unsupported picture format '
                                 f'{suffix or "(none)"!r} (use .png or .svg)')


# ---------------------------------------------------------------------------- the two routes

def psd_route(args, station):
    """Return (RandomResponse, Plant) of the PSD inputs."""
    from discus_ros.core.errors import InputError
    from discus_ros.core.plant import parse_input, plant
    from discus_ros.core.vibration import coherence_matrix, random_response, read_psd
    if not args.input:
        raise InputError('give --input FRAME[:COMPONENTS] --psd FILE.csv (or --scenario)')
    if len(args.psd) != len(args.input):
        raise InputError(f'{len(args.input)} --input and {len(args.psd)} --psd: give one '
                         '--psd after each --input')
    for option in ('duration', 'window'):
        if getattr(args, option) is not None:
            raise InputError(f'--{option} goes with --scenario, not with --psd')
    if not args.output:
        raise InputError('give at least one --output KIND:NAME[:COMPONENTS]')
    spectra = []
    for spec, path in zip(args.input, args.psd):
        psd = read_psd(path)
        spectra += [psd] * len(parse_input(spec)[1])
    p = plant(station, args.input, args.output, **_plant_options(args))
    gamma = None
    if args.coherence:
        gamma = coherence_matrix(len(p.input_names),
                                 parse_coherence(args.coherence, list(p.input_names)))
    return random_response(p, spectra, gamma, points=args.points), p


def scenario_route(args, station):
    """Return (RandomResponse, Plant) of the scenario's wrenches."""
    from discus_ros.core.errors import InputError
    from discus_ros.core.scenario import load_scenario
    from discus_ros.core.vibration import scenario_response
    if args.input or args.psd or args.coherence:
        raise InputError('--scenario gives the inputs: no --input, --psd or --coherence with it')
    if args.duration is None:
        raise InputError('--scenario needs --duration T (s)')
    if not args.output:
        raise InputError('give at least one --output KIND:NAME[:COMPONENTS]')
    duration = number(args.duration, '--duration', positive=True)
    dt = number(args.dt, '--dt', positive=True)
    window = None if args.window is None else number(args.window, '--window', positive=True)
    steps = duration / dt
    if steps > 1e8:
        raise InputError(f'--duration {args.duration} / --dt {args.dt}: {steps:.3g} steps, more '
                         'than 1e8 (raise --dt)')
    scenario = load_scenario(args.scenario, station)
    result, _, _, p = scenario_response(station, scenario, args.output, duration, dt, window,
                                        **_plant_options(args))
    return result, p


# ---------------------------------------------------------------------------- report

def unit_of(name, p=None):
    """Return the SI unit of a plant output name (``p``: the plant, for internal loads)."""
    from discus_ros.commands.bode import _unit
    return _unit(name, p)


def is_translation(name):
    """Return whether an output is a translational acceleration."""
    return name.startswith('acceleration:') and name.endswith(('.ax', '.ay', '.az'))


def display(name, units, p=None):
    """Return (factor, unit) to show output ``name`` in: ``units`` for accelerations."""
    if is_translation(name):
        return DISPLAY_UNITS[units]
    return 1.0, unit_of(name, p)


def _finite(v):
    return float(v) if v is not None and math.isfinite(v) else None


def report(result, p, margins=None, marked=()):
    """Return the JSON document of a result (SI units)."""
    bands = result.bands
    outputs = {}
    for o, name in enumerate(result.output_names):
        rows = []
        for b in range(len(bands)):
            row = {'center_hz': float(bands.centers_hz[b]),
                   'nominal_hz': float(bands.nominal_hz[b]),
                   'lower_hz': float(bands.lower_hz[b]), 'upper_hz': float(bands.upper_hz[b]),
                   'rms': float(result.band_rms[b, o])}
            if margins is not None and not math.isnan(margins.ratio[b, o]):
                row.update({'limit': float(margins.allowed[b]),
                            'margin': _finite(margins.ratio[b, o]),
                            'margin_db': _finite(margins.margin_db[b, o]),
                            'meets': bool(margins.ratio[b, o] >= 1.0)})
            rows.append(row)
        doc = {'unit': unit_of(name, p), 'rms': float(result.rms[o]),
               'psd': {'frequency_hz': result.frequencies_hz.tolist(),
                       'value': result.psd[:, o].tolist()},
               'bands': rows}
        if margins is not None:
            k = margins.worst[o]
            doc['worst_band'] = None if k is None else rows[k]
        if result.quadrature is not None:
            doc['error_estimate'] = float(result.quadrature.error_estimate[o])
        outputs[name] = doc
    details = dict(result.details)
    if isinstance(details.get('coherence'), list):
        details['coherence'] = [[[complex(v).real, complex(v).imag] for v in row]
                                for row in details['coherence']]
    out = {
        'model': p.station_name, 'method': result.method,
        'integral': None if result.quadrature is None else result.quadrature.to_dict(),
        'details': details, 'inputs': list(p.input_names),
        'inertial_poses': p.inertial_poses,
        'modes_marked': [{'mode': p.mode_names[m], 'frequency_hz': f,
                          'description': p.mode_descriptions[m]} for m, f, _ in marked],
        'outputs': outputs,
    }
    if margins is not None:
        out['limit'] = {'file': margins.limit.source, 'unit': margins.limit.unit,
                        'centers_outside_hz': list(margins.outside)}
    return out


def _print_text(result, p, margins, units):
    lo, hi = result.bands.lower_hz[0], result.bands.upper_hz[-1]
    if result.method == 'psd':
        q = result.quadrature
        how = (f'exact integral of the input PSDs ({q.intervals} graded intervals, '
               f'{q.order}-point Gauss-Legendre; error estimate '
               f'{max(q.error_estimate, default=0.0):.1e})')
    else:
        d = result.details
        how = (f'simulated response, {d["samples"]} steps of {d["dt_s"]:g} s, '
               f'{d["windows"]} window(s) of {d["window_s"]:g} s')
    print(f'{p.station_name}: {len(result.output_names)} outputs, '
          f'{p.mode_count - p.rigid_body_modes} elastic modes; {how}')
    for o, name in enumerate(result.output_names):
        fac, unit = display(name, units, p)
        line = f'  {name}: RMS {result.rms[o] * fac:.4g} {unit}'
        if margins is not None and margins.worst[o] is not None:
            k = margins.worst[o]
            r = margins.ratio[k, o]
            line += (f'; worst band {result.bands.nominal_hz[k]:g} Hz: '
                     f'{result.band_rms[k, o] * fac:.3g} against {margins.allowed[k] * fac:.3g} '
                     f'{unit} (margin {r:.3g}, {20 * math.log10(r):+.1f} dB, '
                     + ('meets' if r >= 1 else 'EXCEEDS') + ')')
        print(line)
    print('')
    head = f'{"band (Hz)":>10}'
    for o, name in enumerate(result.output_names):
        head += f' {f"[{o + 1}] RMS":>11}' + (f' {"margin":>8}' if margins is not None else '')
    print(head)
    for b in range(len(result.bands)):
        line = f'{result.bands.nominal_hz[b]:>10g}'
        for o, name in enumerate(result.output_names):
            fac, _ = display(name, units, p)
            line += f' {result.band_rms[b, o] * fac:>11.4g}'
            if margins is not None:
                r = margins.ratio[b, o]
                line += f' {"" if math.isnan(r) else f"{r:.3g}":>8}'
        print(line)
    print('bands from {:.4g} to {:.4g} Hz; '.format(lo, hi) + '; '.join(
        f'[{o + 1}] {name} ({display(name, units, p)[1]})'
        for o, name in enumerate(result.output_names)))


# ---------------------------------------------------------------------------- pictures

def band_figure(result, p, margins=None, units='si', size=(1200, 900), title=None):
    """Draw each output's band RMS (steps over the band edges) against the limit."""
    import numpy as np

    from discus_ros.plotting import check_size, new_figure, style
    size = check_size(size)
    names = result.output_names[:MAX_PANELS]
    edges = result.bands.edges_hz
    with style(size):
        fig = new_figure(size)
        axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
        for o, (ax, name) in enumerate(zip(axes, names)):
            fac, unit = display(name, units, p)
            rms = result.band_rms[:, o] * fac
            ax.stairs(np.where(rms > 0, rms, np.nan), edges, color=(0.1, 0.35, 0.7), lw=1.6,
                      label='response, band RMS')
            if margins is not None and margins.worst[o] is not None:
                allowed = margins.allowed * fac
                ax.stairs(allowed, edges, color=(0.8, 0.15, 0.1), lw=1.4, ls='--',
                          label=f'limit ({os.path.basename(margins.limit.source)})')
                k = margins.worst[o]
                if k is not None:
                    r = margins.ratio[k, o]
                    ax.annotate(f'worst {result.bands.nominal_hz[k]:g} Hz: margin {r:.3g} '
                                f'({20 * math.log10(r):+.1f} dB)',
                                xy=(result.bands.centers_hz[k], rms[k]), xytext=(0, 14),
                                textcoords='offset points', ha='center', fontsize='small',
                                arrowprops={'arrowstyle': '-', 'color': (0.3, 0.3, 0.3)})
            ax.set_xscale('log')
            ax.set_yscale('log')
            ax.set_ylabel(f'RMS [{unit}]')
            ax.text(0.01, 0.04, f'{name}: RMS {result.rms[o] * fac:.3g} {unit}',
                    transform=ax.transAxes, fontweight='bold', ha='left', va='bottom')
            ax.grid(True, which='both', color=(0.92, 0.92, 0.92))
            ax.set_axisbelow(True)
            ax.legend(loc='upper right', frameon=False, fontsize='small')
        axes[-1].set_xlabel('one-third-octave band [Hz]')
        axes[-1].set_xlim(edges[0], edges[-1])
        how = ('input PSDs, exact integral' if result.method == 'psd'
               else 'simulated time history')
        fig.suptitle(title or f'{p.station_name}: one-third-octave band spectra ({how})',
                     x=0.02, ha='left', fontweight='bold')
    return fig


def psd_figure(result, p, marked, units='si', size=(1200, 900), title=None):
    """Draw each output's PSD, the marked modes as dotted lines with their numbers."""
    from discus_ros.commands.bode import mode_labels
    from discus_ros.plotting import check_size, new_figure, style
    size = check_size(size)
    names = result.output_names[:MAX_PANELS]
    f = result.frequencies_hz
    labels = mode_labels(p, marked)
    with style(size):
        fig = new_figure(size)
        axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
        fig.subplots_adjust(right=0.7, top=0.86)
        for o, (ax, name) in enumerate(zip(axes, names)):
            fac, unit = display(name, units, p)
            ax.loglog(f, result.psd[:, o] * fac ** 2, color=(0.1, 0.35, 0.7), lw=1.1)
            ax.set_ylabel(f'PSD [{unit}$^2$/Hz]')
            ax.text(0.01, 0.04, name, transform=ax.transAxes, fontweight='bold', ha='left',
                    va='bottom')
            ax.grid(True, which='both', color=(0.92, 0.92, 0.92))
            ax.set_axisbelow(True)
            for fm, _, _ in labels:
                ax.axvline(fm, color=(0.45, 0.45, 0.45), lw=0.8, ls=':')
        span = math.log10(f[-1] / f[0]) if f[-1] > f[0] else 1.0
        last = [-math.inf] * 3
        for fm, tag, _ in labels:           # staggered where they crowd, as discus bode
            x = math.log10(fm / f[0]) / span
            row = next((r for r in range(3) if x - last[r] > 0.035), 0)
            last[row] = x
            axes[0].annotate(tag, xy=(fm, 1.0), xycoords=('data', 'axes fraction'),
                             xytext=(0, 3 + 11 * row), textcoords='offset points',
                             ha='center', va='bottom', fontsize='x-small',
                             color=(0.25, 0.25, 0.25))
        axes[-1].set_xlabel('frequency [Hz]')
        axes[-1].set_xlim(f[0], f[-1])
        lines = ['modes marked (dotted):'] + [f'{tag:>6}  {fm:7.3f} Hz  {desc}'
                                              for fm, tag, desc in labels]
        fig.text(0.72, 0.88, '\n'.join(lines), ha='left', va='top', family='monospace',
                 fontsize='x-small', color=(0.2, 0.2, 0.2))
        fig.suptitle(title or f'{p.station_name}: response PSD', x=0.02, ha='left',
                     fontweight='bold')
    return fig


def marked(result, p):
    """Return the modes ``discus bode`` would mark over the result's frequency range."""
    from discus_ros.commands.bode import marked_modes
    f = result.frequencies_hz
    if p.mode_count == 0 or not len(f):
        return []
    return marked_modes(p, p.frequency_response([f[0], f[-1]]))


# ---------------------------------------------------------------------------- run

def run(args):
    """Run ``discus random``."""
    import json

    import numpy as np

    from discus_ros.commands.common import configured, load
    from discus_ros.commands.common import figure_size
    from discus_ros.core.vibration import band_margins, read_limit
    _figure_paths(args)
    size = figure_size(args.size)
    limit = None
    if args.limit:
        limit = read_limit(args.limit)
    station = configured(load(args), args, label=True)
    with np.errstate(over='ignore', invalid='ignore'):
        if args.scenario:
            result, p = scenario_route(args, station)
        else:
            result, p = psd_route(args, station)
    if not np.all(np.isfinite(result.mean_square)):
        from discus_ros.core.errors import InputError
        raise InputError('the response is not finite (an undamped mode, or a pose of a '
                         'rigid-body mode at 0 Hz?)')
    margins = None
    if limit is not None:
        margins = band_margins(result, limit)
    modes = marked(result, p)
    from discus_ros.plotting import save_figure
    if args.band_figure:
        save_figure(band_figure(result, p, margins, args.units, size, args.title),
                    args.band_figure)
    if args.psd_figure:
        save_figure(psd_figure(result, p, modes, args.units, size, args.title),
                    args.psd_figure)
    if args.json:
        print(json.dumps(report(result, p, margins, modes), allow_nan=False))
        return 0
    _print_text(result, p, margins, args.units)
    for path in (args.band_figure, args.psd_figure):
        if path:
            print(f'wrote {path}')
    return 0
