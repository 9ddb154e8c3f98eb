"""
``discus campaign report DIR``: statistics and pictures of a campaign's table.

Writes into ``DIR`` (:func:`write_report`):

* ``report.md`` -- the campaign (runs, cases, the sampled factors), then per recorded quantity
  the count, mean, standard deviation, largest value, the distribution-free upper bound of
  the *p*-quantile at confidence *c* and the normal tolerance bound beside it
  (:mod:`~discus_ros.campaign.stats`; P99.73/90 by default), the modes over every run (tracked
  against the nominal modes by MAC, named after them; the runs whose MAC is below the
  threshold counted and named, left out), the peak loads, internal loads and deflections per
  case (with the median time of each interface load's peak), and the strongest rank
  correlations of the quantities with the sampled factors;
* ``frequencies.png`` -- histograms of the lowest (up to 6) tracked modes (a table of an
  earlier version, without them: of the sorted frequencies, said so);
* ``envelope_<case>.png`` -- per interface and load component, the largest peak over the
  case's runs (bars), the order-statistics bound (black ticks; where there is none, "no
  bound: needs N samples"), the normal tolerance bound (crosses) and the mean (dots), forces
  and torques (``<case>``: the case's name made a safe, short and distinct file name,
  :func:`file_parts`);
* ``sensitivity_<case>.png`` -- the rank correlation of every recorded quantity with every
  sampled factor (a heat map, -1 to 1; a row per quantity, at least :data:`ROW_PIXELS` high,
  its label at most :data:`LABEL_CHARS` characters).

matplotlib is imported here only (the Agg canvas, no pyplot, no display).
"""

import math
import os
import re

import numpy as np

from .spec import COMPONENTS
from .stats import bound_rank, MAC_THRESHOLD, rank_correlation, samples_needed, summarise
from .table import read_table, safe_columns
from ..core.errors import DiscusError

_DPI = 100
#: Most rows of the sensitivity table per case (the strongest correlations).
TOP_CORRELATIONS = 12
#: Height of a row of the sensitivity heat map (pixels: an 8-point label is 11 pixels high).
ROW_PIXELS = 18
#: Most characters of a label in a picture (longer ones keep their start and end).
LABEL_CHARS = 40
#: Font size of the labels of the pictures (points).
LABEL_FONT = 8


def _figure(width, height):
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise DiscusError('campaign pictures need matplotlib (pip install matplotlib)') \
            from None
    fig = Figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI)
    FigureCanvasAgg(fig)
    return fig


#: Most characters of a case name in a picture's file name (a longer one is cut, then hashed).
FILE_PART = 60
#: Most characters of a case name in a picture's title.
TITLE_PART = 80


def file_parts(cases):
    """
    Return case -> the part of its pictures' file names: safe, short and distinct.

    The name's letters, digits and ``_.-`` (other runs of characters, ``/`` and ``=`` of a
    grid point among them, become ``_``), at most :data:`FILE_PART` of them. A name kept as
    it is has its part; a changed name whose part
    is taken by another case (``a b`` and ``a_b``), or a cut one, gets the first 8 hex digits
    of its SHA-256 after a ``-``.
    """
    import hashlib
    out, taken = {}, set()
    plain = {c: re.sub(r'[^A-Za-z0-9_.-]+', '_', c).strip('_.') or 'case' for c in cases}
    order = [c for c in cases if plain[c] == c] + [c for c in cases if plain[c] != c]
    for case in order:
        part = plain[case]
        if part in taken or len(part) > FILE_PART:
            digest = hashlib.sha256(case.encode('utf-8', 'surrogatepass')).hexdigest()[:8]
            part = f'{part[:FILE_PART]}-{digest}'
        base, k = part, 2
        while part in taken:
            part, k = f'{base}-{k}', k + 1
        taken.add(part)
        out[case] = part
    return out


def _short(text, width=TITLE_PART):
    """Return ``text`` cut to ``width`` characters (with an ellipsis)."""
    return text if len(text) <= width else text[:width - 1] + '\u2026'


def abbreviate(text, width=LABEL_CHARS):
    """Return ``text`` in at most ``width`` characters: its start, an ellipsis, its end."""
    if len(text) <= width:
        return text
    head = (width - 1) // 2
    return text[:head] + '\u2026' + text[len(text) - (width - 1 - head):]


class _Table:
    """The table's columns as arrays (numbers as float, NaN where empty)."""

    def __init__(self, meta, header, rows, source='runs.csv'):
        self.meta = meta
        self.header = header
        if 'case' not in header:
            raise DiscusError(f'{source}: no column case (not a campaign table)')
        self.cases = [row[header.index('case')] for row in rows]
        self.values = {}
        for k, name in enumerate(header):
            if name == 'case':
                continue
            column = np.empty(len(rows))
            for i, r in enumerate(rows):
                cell = r[k]
                try:
                    column[i] = float(cell) if cell != '' else math.nan
                except ValueError:
                    shown = cell if len(cell) <= 40 else cell[:37] + '...'
                    raise DiscusError(f'{source}: line {i + 2}, column {_short(name)}: '
                                      f'{shown!r} is not a number') from None
            self.values[name] = column
        names = [p['parameter'] for p in meta.get('parameters', [])]
        #: The factors' columns (the parameters' names made safe), by parameter name.
        self.factor_column = dict(zip(names, safe_columns(names)))
        self.parameters = [self.factor_column[p] for p in names]
        self.frequencies = [h for h in header if h.startswith('frequency_hz_')]
        self.modes = [h for h in header if re.fullmatch(r'mode_[0-9]+_hz', h)]
        nominal = meta.get('nominal_modes') if isinstance(meta.get('nominal_modes'), list) \
            else []
        self.nominal = {int(m['mode']): m for m in nominal
                        if isinstance(m, dict) and isinstance(m.get('mode'), int)}
        threshold = meta.get('mac_threshold', MAC_THRESHOLD)
        self.mac_threshold = float(threshold) if isinstance(threshold, (int, float)) \
            else MAC_THRESHOLD
        peaks = [h for h in header if h.startswith('peak_') and not h.startswith('peak_time_')]
        # An interface child's name has no '.', an internal load '<appendage>.<load>' has.
        self.peaks = [h for h in peaks if '.' not in h]
        self.internal = [h for h in peaks if '.' in h]
        self.deflections = [h for h in header if h.startswith(('deflection_', 'rotation_'))]
        self.vibration = [h for h in header if h.startswith(('rms_', 'worst_margin_'))]

    def rows_of(self, case):
        return np.array([c == case for c in self.cases], dtype=bool)

    def label(self, name):
        """Return the label of a column: a tracked mode by its nominal number and name."""
        match = re.fullmatch(r'mode_([0-9]+)_hz', name)
        if not match:
            return name
        k = int(match.group(1))
        info = self.nominal.get(k, {})
        text = f'mode {k}'
        if info.get('description'):
            text += f' {info["description"]}'
        if isinstance(info.get('frequency_hz'), (int, float)):
            text += f' ({info["frequency_hz"]:.4g} Hz)'
        return text


def write_report(directory, probability=0.9973, confidence=0.90):
    """
    Write ``report.md`` and the pictures of the campaign in ``directory``; return the paths.

    Raises
    ------
    ModelError
        No campaign table in ``directory``.

    """
    meta, header, rows = read_table(directory)
    table = _Table(meta, header, rows, os.path.join(directory, 'runs.csv'))
    written = []
    present = set(table.cases)
    cases = [c for c in meta.get('cases', []) if isinstance(c, str) and c in present]
    parts = file_parts(cases)
    lines = _heading(table, probability, confidence)
    if table.modes:
        lines += ['', '## Modes (every run; the dispersed model as read, tracked by MAC)', '']
        lines += _mode_lines(table)
        lines += _stats_table([(table.label(name), name, table.values[name])
                               for name in table.modes], probability, confidence, 'Hz')
    elif table.frequencies:
        lines += ['', '## Frequencies (every run; the dispersed model as read)', '',
                  'Sorted frequencies: this table has no tracked modes (written by an earlier '
                  'version), so a column may hold different modes in different runs.', '']
        lines += _stats_table([(name, name, table.values[name]) for name in table.frequencies],
                              probability, confidence, 'Hz')
    if table.modes or table.frequencies:
        path = os.path.join(directory, 'frequencies.png')
        _histograms(table, path)
        written.append(path)
        lines += ['', '![frequencies](frequencies.png)']
    for case in cases:
        mask = table.rows_of(case)
        part = parts[case]
        lines += ['', f'## Case {case} ({int(mask.sum())} runs)']
        if table.peaks:
            lines += ['', 'Peak interface loads (N, N m), the median time of the peak (s):', '']
            lines += _peak_table(table, mask, probability, confidence)
            path = os.path.join(directory, f'envelope_{part}.png')
            if _envelope(table, mask, case, probability, confidence, path):
                written.append(path)
                lines += ['', f'![envelope](envelope_{part}.png)']
        if table.internal:
            lines += ['', "Peak internal loads (N, N m or Pa, as the model file's quantity):",
                      '']
            lines += _stats_table([(n[len('peak_'):], n, table.values[n][mask])
                                   for n in table.internal], probability, confidence, '')
        if table.deflections:
            lines += ['', 'Peak deflections (m, rad):', '']
            lines += _stats_table([(n, n, table.values[n][mask]) for n in table.deflections],
                                  probability, confidence, '')
        if table.vibration:
            lines += ['', 'Random vibration (RMS in SI units; worst-band margins):', '']
            lines += _stats_table([(n, n, table.values[n][mask]) for n in table.vibration],
                                  probability, confidence, '')
        if table.parameters:
            quantities = _sensitive_quantities(table, mask)
            rho = np.array([[rank_correlation(table.values[p][mask], table.values[q][mask])
                             for p in table.parameters] for q in quantities])
            if quantities and np.isfinite(rho).any():
                lines += ['', 'Strongest rank correlations (Spearman) with the sampled factors:',
                          '']
                lines += _correlation_table(table, quantities, rho)
                path = os.path.join(directory, f'sensitivity_{part}.png')
                _save(heat_map_figure([table.label(q) for q in quantities],
                                      list(table.factor_column), rho, case), path)
                written.append(path)
                lines += ['', f'![sensitivity](sensitivity_{part}.png)']
    path = os.path.join(directory, 'report.md')
    try:
        with open(path, 'w') as handle:
            handle.write('\n'.join(lines) + '\n')
    except OSError as exc:
        raise DiscusError(f'{path}: cannot write: {exc.strerror or exc}') from None
    return [path] + written


def _save(fig, path):
    """Lay out and write a picture; one line if it cannot be written."""
    fig.tight_layout()
    try:
        fig.savefig(path)
    except OSError as exc:
        raise DiscusError(f'{path}: cannot write: {exc.strerror or exc}') from None


def _heading(table, probability, confidence):
    meta = table.meta
    n_rows = len(table.cases)
    lines = [f'# Campaign: {meta.get("name", "")}', '',
             f'{n_rows} of {meta.get("total_runs", n_rows)} runs'
             + ('' if meta.get('complete') else ' (incomplete: discus campaign --resume)')
             + f'; {len(meta.get("cases", []))} cases x {meta.get("samples")} samples, '
             f'seed {meta.get("seed")}, model {os.path.basename(str(meta.get("model")))}, '
             f'{meta.get("duration_s")} s at dt {meta.get("dt_s")} s.', '']
    if table.parameters:
        lines += ['| parameter | distribution | numbers | sampled mean | sampled std |',
                  '| --- | --- | --- | ---: | ---: |']
        for p in meta['parameters']:
            values = table.values[table.factor_column[p['parameter']]]
            numbers = ', '.join(f'{k} {v:g}' for k, v in p.items()
                                if k not in ('parameter', 'distribution'))
            lines.append(f'| `{p["parameter"]}` | {p["distribution"]} | {numbers} | '
                         f'{np.nanmean(values):.6g} | {_std(values):.4g} |')
        lines.append('')
    pct = f'{100 * probability:.4g}'
    need = samples_needed(probability, confidence)
    lines.append(f'Upper bound "P{pct}/{100 * confidence:.4g}": the smallest sample rank k with '
                 f'P(X_(k) >= x_{probability:g}) >= {confidence:g}, from the binomial '
                 f'distribution of the samples below the quantile (no assumption on the '
                 f'distribution); it needs at least {need} samples (then k = n, the largest). '
                 + _rank_note(n_rows, table, probability, confidence))
    lines += ['', 'Beside it, "normal": the one-sided normal tolerance bound mean + k std, k '
              "from the noncentral t distribution (k = t'_"
              f'{confidence:g}(n - 1, z_{probability:g} sqrt(n)) / sqrt(n)); it exists from 2 '
              'samples but holds only if the quantity is normally distributed.']
    return lines


def _mode_lines(table):
    """Return the lines on the tracking: the threshold and the runs below it."""
    lines = ["Each run's modes are assigned one to one to the nominal modes (those of the "
             'model as read) by the mass-weighted MAC (the largest total); a run whose MAC '
             f'with a nominal mode is below {table.mac_threshold:g} has no value for it '
             f'(left out; its sorted frequencies stay in runs.csv, frequency_hz_N).']
    clusters = {tuple(m['cluster']) for m in table.nominal.values()
                if isinstance(m.get('cluster'), list)}
    if clusters:
        shown = '; '.join(' and '.join(str(k) for k in c) for c in sorted(clusters))
        lines.append(f'Repeated nominal frequencies (modes {shown}): assigned as a block, the '
                     'nominal basis of each turned to one component per mode.')
    runs = table.values.get('run')
    for name in table.modes:
        mac = table.values.get(name[:-len('_hz')] + '_mac')
        if mac is None:
            continue
        low = np.isfinite(mac) & (mac < table.mac_threshold)
        if low.any():
            where = [int(r) for r in runs[low][:10]] if runs is not None else []
            more = f' and {int(low.sum()) - 10} more' if low.sum() > 10 else ''
            lines.append(f'{table.label(name)}: {int(low.sum())} runs below MAC '
                         f'{table.mac_threshold:g} (runs {", ".join(map(str, where))}{more}; '
                         f'lowest {float(np.nanmin(mac)):.3f}): left out.')
    return [*lines, '']


def _rank_note(n_rows, table, probability, confidence):
    counts = sorted({int(table.rows_of(c).sum()) for c in set(table.cases)})
    notes = []
    for n in counts:
        k = bound_rank(n, probability, confidence)
        notes.append(f'{n} samples: k = {k}' if k else f'{n} samples: too few, no bound')
    return 'Per case: ' + '; '.join(notes) + '.' if notes else ''


def _std(values):
    x = values[np.isfinite(values)]
    return float(x.std(ddof=1)) if len(x) > 1 else math.nan


def _fmt(value):
    return '-' if value is None or (isinstance(value, float) and not math.isfinite(value)) \
        else f'{value:.5g}'


def _stats_table(items, probability, confidence, unit):
    pct = f'P{100 * probability:.4g}/{100 * confidence:.4g}'
    out = [f'| quantity{f" ({unit})" if unit else ""} | runs | mean | std | max | {pct} | '
           f'{pct} normal (k) |',
           '| --- | ---: | ---: | ---: | ---: | ---: | ---: |']
    for label, _, values in items:
        s = summarise(values, probability, confidence)
        out.append(f'| {label} | {s.count} | {_fmt(s.mean)} | {_fmt(s.std)} | '
                   f'{_fmt(s.maximum)} | {_fmt(s.bound)} | {_normal(s)} |')
    return out


def _normal(s):
    """Return the normal tolerance bound of a summary with its k."""
    if s.k_factor is None or not math.isfinite(s.normal_bound):
        return '-'
    return f'{_fmt(s.normal_bound)} ({s.k_factor:.3f})'


def _peak_table(table, mask, probability, confidence):
    pct = f'P{100 * probability:.4g}/{100 * confidence:.4g}'
    out = [f'| interface | component | runs | mean | std | max | {pct} | {pct} normal (k) '
           '| time (s) |',
           '| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |']
    for name in table.peaks:
        values = table.values[name][mask]
        if not np.isfinite(values).any():
            continue
        child, comp = name[len('peak_'):].rsplit('_', 1)
        s = summarise(values, probability, confidence)
        times = table.values.get(f'peak_time_{child}_{comp}')
        median = float(np.nanmedian(times[mask])) if times is not None else math.nan
        out.append(f'| {child} | {comp} | {s.count} | {_fmt(s.mean)} | {_fmt(s.std)} | '
                   f'{_fmt(s.maximum)} | {_fmt(s.bound)} | {_normal(s)} | {_fmt(median)} |')
    return out


def _sensitive_quantities(table, mask):
    """Return the quantities worth correlating: varying, present in the case."""
    out = []
    for name in (table.modes or table.frequencies) + table.peaks + table.internal + \
            table.deflections:
        x = table.values[name][mask]
        x = x[np.isfinite(x)]
        if len(x) > 2 and np.ptp(x) > 1e-12 * max(1.0, float(np.abs(x).max())):
            out.append(name)
    return out


def _correlation_table(table, quantities, rho):
    parameters = list(table.factor_column)
    pairs = [(abs(rho[i, j]), table.label(quantities[i]), parameters[j], rho[i, j])
             for i in range(len(quantities)) for j in range(len(parameters))
             if math.isfinite(rho[i, j])]
    pairs.sort(key=lambda item: -item[0])
    out = ['| quantity | parameter | rank correlation |', '| --- | --- | ---: |']
    out += [f'| {q} | `{p}` | {r:+.3f} |' for _, q, p, r in pairs[:TOP_CORRELATIONS]]
    return out


def _histograms(table, path):
    names = (table.modes or table.frequencies)[:6]
    cols = min(3, len(names))
    rows = int(math.ceil(len(names) / cols))
    fig = _figure(380 * cols + 60, 300 * rows + 60)
    for k, name in enumerate(names):
        ax = fig.add_subplot(rows, cols, k + 1)
        x = table.values[name]
        x = x[np.isfinite(x)]
        ax.hist(x, bins=max(5, min(40, int(math.sqrt(len(x))) + 1)), color='tab:blue',
                alpha=0.8)
        title = (abbreviate(table.label(name)) if table.modes
                 else f'sorted frequency {name.rsplit("_", 1)[1]}')
        mean = f'{np.mean(x):.4g} Hz' if len(x) else 'no run'
        ax.set_title(f'{title}\nmean {mean}', fontsize=9)
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel('runs')
    _save(fig, path)


def _envelope(table, mask, case, probability, confidence, path):
    fig = envelope_figure(table, mask, case, probability, confidence)
    if fig is None:
        return False
    _save(fig, path)
    return True


def envelope_figure(table, mask, case, probability, confidence):
    """
    Return the envelope picture of a case (None: no interface load in it).

    Where the order-statistics bound does not exist (fewer samples than
    :func:`~discus_ros.campaign.stats.samples_needed`), the panel says so: "no bound: needs N
    samples (has n)".
    """
    children = []
    for name in table.peaks:
        child = name[len('peak_'):].rsplit('_', 1)[0]
        if child not in children and np.isfinite(table.values[name][mask]).any():
            children.append(child)
    if not children:
        return None
    pct = f'P{100 * probability:.4g}/{100 * confidence:.4g}'
    need = samples_needed(probability, confidence)
    fig = _figure(max(900, 90 * len(children) + 200), 800)
    colors = ('tab:blue', 'tab:orange', 'tab:green')
    for panel, (comps, unit) in enumerate(((COMPONENTS[:3], 'force (N)'),
                                           (COMPONENTS[3:], 'torque (N m)'))):
        ax = fig.add_subplot(2, 1, panel + 1)
        width = 0.8 / len(comps)
        short = set()
        for j, comp in enumerate(comps):
            stats = [summarise(table.values[f'peak_{c}_{comp}'][mask], probability, confidence)
                     for c in children]
            x = np.arange(len(children)) + (j - 1) * width
            ax.bar(x, [s.maximum for s in stats], width, color=colors[j], alpha=0.75,
                   label=f'{comp} max')
            ax.plot(x, [s.mean for s in stats], 'o', color='k', markersize=3,
                    label='mean' if j == 0 else None)
            bound = np.array([s.bound for s in stats])
            if np.isfinite(bound).any():
                ax.plot(x, bound, '_', color='k', markersize=12, markeredgewidth=2,
                        label=f'{pct} (order statistics)' if j == 0 else None)
            normal = np.array([s.normal_bound for s in stats])
            if np.isfinite(normal).any():
                ax.plot(x, normal, 'x', color='tab:red', markersize=6,
                        label=f'{pct} normal' if j == 0 else None)
            short |= {s.count for s in stats if s.count and not math.isfinite(s.bound)}
        if short:
            has = (f'{min(short)}' if len(short) == 1 else f'{min(short)} to {max(short)}')
            ax.text(0.01, 0.97, f'no {pct} order-statistics bound: needs {need} samples '
                                f'(has {has})', transform=ax.transAxes, va='top', ha='left',
                    fontsize=LABEL_FONT + 1, color='darkred',
                    bbox={'facecolor': 'white', 'alpha': 0.8, 'edgecolor': 'none'})
        ax.set_xticks(np.arange(len(children)))
        ax.set_xticklabels([abbreviate(c) for c in children], rotation=30, ha='right',
                           fontsize=LABEL_FONT)
        ax.set_ylabel(unit)
        ax.set_yscale('symlog', linthresh=1.0)
        ax.legend(fontsize=LABEL_FONT, loc='upper left', bbox_to_anchor=(1.01, 1.0),
                  borderaxespad=0.0)
        ax.grid(True, axis='y', alpha=0.3)
    fig.suptitle(f'{_short(case)}: peak interface loads over {int(mask.sum())} runs (bars: '
                 f'max, ticks: {pct} from order statistics, crosses: {pct} if normal, dots: '
                 f'mean)', fontsize=10)
    return fig


def heat_map_figure(labels, parameters, rho, case):
    """
    Return the sensitivity heat map: a row per quantity, a column per sampled factor.

    Each row is :data:`ROW_PIXELS` high at least and its label (abbreviated to
    :data:`LABEL_CHARS` characters, :func:`abbreviate`) in :data:`LABEL_FONT` points, so 38
    rows stay readable; the picture grows with the rows and the labels.
    """
    rows = [abbreviate(q) for q in labels]
    cols = [abbreviate(p, 28) for p in parameters]
    label_px = 7 * max((len(r) for r in rows), default=10)
    longest = max((len(c) for c in cols), default=10)
    height = max(360, ROW_PIXELS * len(rows) + 200 + 6 * longest)
    fig = _figure(max(700, 70 * len(cols) + label_px + 260), height)
    ax = fig.add_subplot(1, 1, 1)
    image = ax.imshow(np.nan_to_num(rho), cmap='RdBu_r', vmin=-1.0, vmax=1.0, aspect='auto')
    ax.set_xticks(np.arange(len(cols)))
    ax.set_xticklabels(cols, rotation=30, ha='right', fontsize=LABEL_FONT)
    ax.set_yticks(np.arange(len(rows)))
    ax.set_yticklabels(rows, fontsize=LABEL_FONT)
    fig.colorbar(image, ax=ax, label='rank correlation')
    ax.set_title(f'{_short(case)}: sensitivity to the sampled factors', fontsize=10)
    fig.tight_layout()
    return fig
