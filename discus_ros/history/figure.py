"""
The picture of a time history: series by unit in stacked panels, the changes marked.

matplotlib is imported when a picture is drawn (:mod:`discus_ros.plotting`'s Agg canvas).
"""

import numpy as np

from .records import unit_of

#: Unit prefixes used when a panel's values reach 1e4 (N -> kN, N m -> kN m).
_PREFIXES = ((1e6, 'M'), (1e3, 'k'))
_ACTION_COLORS = {'dock': (0.1, 0.45, 0.1), 'undock': (0.65, 0.15, 0.1),
                  'articulate': (0.2, 0.3, 0.7), 'articulation_end': (0.2, 0.3, 0.7)}


def _scale(unit, peak):
    """Return (factor, unit text) of a panel: values divided by factor."""
    if unit in ('N', 'N m', 'Pa'):
        prefixes = ((1e9, 'G'),) + _PREFIXES if unit == 'Pa' else _PREFIXES
        for factor, prefix in prefixes:
            if peak >= 10.0 * factor:
                return factor, prefix + unit
    return 1.0, unit


def _unit_label(unit, shown):
    """Return a panel's y label: ``[kN m]``, ``[-]`` (a ratio), ``[unit not known]``."""
    if unit == '1':
        return '[-]'
    if unit == '?':
        return "[unit not known: give the run's --json]"
    return f'[{shown}]'


def history_figure(history, selected, size=(1200, 800), title=None, start=None, end=None):
    """
    Draw the ``selected`` series of ``history`` (:func:`~discus_ros.history.select`).

    One panel per unit (N, N m, Pa, m, 1), stacked on one time axis; each series labelled with
    its peak magnitude and the time of the peak; the configuration changes of
    ``history.marks`` as vertical lines (dashed: exact; dotted: inferred from the samples,
    within one sample before the line), named above the top panel.

    Returns
    -------
    matplotlib.figure.Figure
        With ``discus_lines``: name -> the Line2D drawn (its data are the values selected,
        scaled by the panel's unit prefix ``discus_factors[name]``).

    """
    from ..plotting import check_size, new_figure, style
    from ..scene import group_color
    size = check_size(size)
    units = list(dict.fromkeys(unit_of(name, history.units) for name, _, _ in selected))
    t0, t1 = history.time_range()
    lo = start if start is not None else t0
    hi = end if end is not None else t1
    if not hi > lo:
        hi = lo + 1.0
    marks = [m for m in history.marks if lo <= m.time_s <= hi]
    lines, factors = {}, {}
    with style(size):
        fig = new_figure(size)
        gs = fig.add_gridspec(len(units), 1, left=0.09, right=0.72, top=0.86, bottom=0.08,
                              hspace=0.12)
        axes = []
        for row, unit in enumerate(units):
            ax = fig.add_subplot(gs[row, 0], sharex=axes[0] if axes else None)
            axes.append(ax)
            mine = [s for s in selected if unit_of(s[0], history.units) == unit]
            peak = max((float(np.max(np.abs(v))) for _, _, v in mine if len(v)), default=0.0)
            factor, shown = _scale(unit, peak)
            for k, (name, times, values) in enumerate(mine):
                colour = group_color(len(lines))
                if len(values):
                    j = int(np.argmax(np.abs(values)))
                    label = (f'{name}\n  peak {values[j] / factor:.4g} {shown} at '
                             f'{times[j]:.4g} s')
                else:
                    label = f'{name}\n  (no samples in range)'
                line, = ax.plot(times, values / factor, color=colour, lw=1.1, label=label,
                                drawstyle='steps-post' if name in history.held else 'default')
                lines[name] = line
                factors[name] = factor
            ax.set_ylabel(_unit_label(unit, shown))
            ax.grid(True, color=(0.92, 0.92, 0.92))
            ax.set_axisbelow(True)
            ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), frameon=False,
                      fontsize='small')
            for m in marks:
                ax.axvline(m.time_s, color=_ACTION_COLORS.get(m.action, (0.4, 0.4, 0.4)),
                           lw=0.9, ls='--' if m.exact else ':')
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
        axes[-1].set_xlabel('time [s]')
        axes[0].set_xlim(lo, hi)
        for k, m in enumerate(marks):
            axes[0].annotate(m.label() + ('' if m.exact else ' (from the samples)'),
                             xy=(m.time_s, 1.0), xycoords=('data', 'axes fraction'),
                             xytext=(2, 3 + 11 * (k % 3)), textcoords='offset points',
                             ha='left', va='bottom', fontsize='x-small',
                             color=_ACTION_COLORS.get(m.action, (0.4, 0.4, 0.4)))
        import os
        name = history.title or os.path.basename(history.source.split(' + ')[0].rstrip('/'))
        fig.suptitle(title or f'{name}: time history', x=0.09, ha='left',
                     y=0.975, fontweight='bold')
        what = (f'{len(marks)} configuration change{"s" if len(marks) != 1 else ""} marked'
                if marks else 'no configuration change in range')
        fig.text(0.09, 0.935, f'{history.source}; {what}', ha='left', va='center',
                 color=(0.3, 0.3, 0.3), fontsize='small')
    fig.discus_lines = lines
    fig.discus_factors = factors
    return fig
