"""
``discus campaign report DIR``: statistics and pictures of a campaign's table.

Writes into ``DIR`` (:func:`write_report`):

* ``report.md`` -- the campaign (runs, cases, the sampled factors), then per recorded quantity
  the count, mean, standard deviation, largest value and the distribution-free upper bound of
  the *p*-quantile at confidence *c* (:mod:`~discus_ros.campaign.stats`; P99.73/90 by
  default), the frequencies over every run, the peak loads and deflections per case (with the
  median time of each peak), and the strongest rank correlations of the quantities with the
  sampled factors;
* ``frequencies.png`` -- histograms of the lowest (up to 6) recorded frequencies;
* ``envelope_<case>.png`` -- per interface and load component, the largest peak over the
  case's runs (bars), the upper bound (black ticks) and the mean (dots), forces and torques
  (``<case>``: the case's name made a safe, short and distinct file name, :func:`file_parts`);
* ``sensitivity_<case>.png`` -- the rank correlation of every recorded quantity with every
  sampled factor (a heat map, -1 to 1).

matplotlib is imported here only (the Agg canvas, no pyplot, no display).
"""

import math
import os
import re

import numpy as np

from .spec import COMPONENTS
from .stats import bound_rank, rank_correlation, samples_needed, summarise
from .table import read_table
from ..core.errors import DiscusError

_DPI = 100
#: Most rows of the sensitivity table per case (the strongest correlations).
TOP_CORRELATIONS = 12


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

    The name's letters, digits and ``_.=-`` (other runs of characters become ``_``), at most
    :data:`FILE_PART` of them. A name kept as it is has its part; a changed name whose part
    is taken by another case (``a b`` and ``a_b``), or a cut one, gets the first 8 hex digits
    of its SHA-256 after a ``-``.
    """
    import hashlib
    out, taken = {}, set()
    plain = {c: re.sub(r'[^A-Za-z0-9_.=-]+', '_', c).strip('_.') or 'case' for c in cases}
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
        self.parameters = [p['parameter'] for p in meta.get('parameters', [])]
        self.frequencies = [h for h in header if h.startswith('frequency_hz_')]
        self.peaks = [h for h in header if h.startswith('peak_') and
                      not h.startswith('peak_time_')]
        self.deflections = [h for h in header if h.startswith(('deflection_', 'rotation_'))]
        self.vibration = [h for h in header if h.startswith(('rms_', 'worst_margin_'))]

    def rows_of(self, case):
        return np.array([c == case for c in self.cases], dtype=bool)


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
    if table.frequencies:
        lines += ['', '## Frequencies (every run; the dispersed model as read)', '']
        lines += _stats_table([(name, name, table.values[name]) for name in table.frequencies],
                              probability, confidence, 'Hz')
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
                lines += _correlation_table(quantities, table.parameters, rho)
                path = os.path.join(directory, f'sensitivity_{part}.png')
                _heat_map(quantities, table.parameters, rho, case, path)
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
            values = table.values[p['parameter']]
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
    return lines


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
    out = [f'| quantity{f" ({unit})" if unit else ""} | runs | mean | std | max | {pct} |',
           '| --- | ---: | ---: | ---: | ---: | ---: |']
    for label, _, values in items:
        s = summarise(values, probability, confidence)
        out.append(f'| {label} | {s.count} | {_fmt(s.mean)} | {_fmt(s.std)} | '
                   f'{_fmt(s.maximum)} | {_fmt(s.bound)} |')
    return out


def _peak_table(table, mask, probability, confidence):
    pct = f'P{100 * probability:.4g}/{100 * confidence:.4g}'
    out = [f'| interface | component | runs | mean | std | max | {pct} | time (s) |',
           '| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |']
    for name in table.peaks:
        values = table.values[name][mask]
        if not np.isfinite(values).any():
            continue
        child, comp = name[len('peak_'):].rsplit('_', 1)
        s = summarise(values, probability, confidence)
        times = table.values.get(f'peak_time_{child}_{comp}')
        median = float(np.nanmedian(times[mask])) if times is not None else math.nan
        out.append(f'| {child} | {comp} | {s.count} | {_fmt(s.mean)} | {_fmt(s.std)} | '
                   f'{_fmt(s.maximum)} | {_fmt(s.bound)} | {_fmt(median)} |')
    return out


def _sensitive_quantities(table, mask):
    """Return the quantities worth correlating: varying, present in the case."""
    out = []
    for name in table.frequencies + table.peaks + table.deflections:
        x = table.values[name][mask]
        x = x[np.isfinite(x)]
        if len(x) > 2 and np.ptp(x) > 1e-12 * max(1.0, float(np.abs(x).max())):
            out.append(name)
    return out


def _correlation_table(quantities, parameters, rho):
    pairs = [(abs(rho[i, j]), quantities[i], parameters[j], rho[i, j])
             for i in range(len(quantities)) for j in range(len(parameters))
             if math.isfinite(rho[i, j])]
    pairs.sort(key=lambda item: -item[0])
    out = ['| quantity | parameter | rank correlation |', '| --- | --- | ---: |']
    out += [f'| {q} | `{p}` | {r:+.3f} |' for _, q, p, r in pairs[:TOP_CORRELATIONS]]
    return out


def _histograms(table, path):
    names = table.frequencies[:6]
    cols = min(3, len(names))
    rows = int(math.ceil(len(names) / cols))
    fig = _figure(380 * cols + 60, 300 * rows + 60)
    for k, name in enumerate(names):
        ax = fig.add_subplot(rows, cols, k + 1)
        x = table.values[name]
        x = x[np.isfinite(x)]
        ax.hist(x, bins=max(5, min(40, int(math.sqrt(len(x))) + 1)), color='tab:blue',
                alpha=0.8)
        ax.set_title(f'mode {name.rsplit("_", 1)[1]}: mean {np.mean(x):.4g} Hz', fontsize=10)
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel('runs')
    _save(fig, path)


def _envelope(table, mask, case, probability, confidence, path):
    children = []
    for name in table.peaks:
        child = name[len('peak_'):].rsplit('_', 1)[0]
        if child not in children and np.isfinite(table.values[name][mask]).any():
            children.append(child)
    if not children:
        return False
    fig = _figure(max(900, 90 * len(children) + 200), 760)
    colors = ('tab:blue', 'tab:orange', 'tab:green')
    for panel, (comps, unit) in enumerate(((COMPONENTS[:3], 'force (N)'),
                                           (COMPONENTS[3:], 'torque (N m)'))):
        ax = fig.add_subplot(2, 1, panel + 1)
        width = 0.8 / len(comps)
        for j, comp in enumerate(comps):
            stats = [summarise(table.values[f'peak_{c}_{comp}'][mask], probability, confidence)
                     for c in children]
            x = np.arange(len(children)) + (j - 1) * width
            ax.bar(x, [s.maximum for s in stats], width, color=colors[j], alpha=0.75,
                   label=f'{comp} max')
            ax.plot(x, [s.mean for s in stats], 'o', color='k', markersize=3)
            bound = [s.bound for s in stats]
            if np.isfinite(bound).any():
                ax.plot(x, bound, '_', color='k', markersize=12, markeredgewidth=2)
        ax.set_xticks(np.arange(len(children)))
        ax.set_xticklabels(children, rotation=30, ha='right', fontsize=8)
        ax.set_ylabel(unit)
        ax.set_yscale('symlog', linthresh=1.0)
        ax.legend(fontsize=8, loc='upper right')
        ax.grid(True, axis='y', alpha=0.3)
    fig.suptitle(f'{_short(case)}: peak interface loads over {int(mask.sum())} runs (bars: max, '
                 f'ticks: P{100 * probability:.4g}/{100 * confidence:.4g}, dots: mean)',
                 fontsize=10)
    _save(fig, path)
    return True


def _heat_map(quantities, parameters, rho, case, path):
    fig = _figure(max(700, 160 * len(parameters) + 420), max(360, 16 * len(quantities) + 160))
    ax = fig.add_subplot(1, 1, 1)
    image = ax.imshow(np.nan_to_num(rho), cmap='RdBu_r', vmin=-1.0, vmax=1.0, aspect='auto')
    ax.set_xticks(np.arange(len(parameters)))
    ax.set_xticklabels(parameters, rotation=20, ha='right', fontsize=8)
    ax.set_yticks(np.arange(len(quantities)))
    ax.set_yticklabels(quantities, fontsize=6 if len(quantities) > 30 else 8)
    fig.colorbar(image, ax=ax, label='rank correlation')
    ax.set_title(f'{_short(case)}: sensitivity to the sampled factors', fontsize=10)
    _save(fig, path)
