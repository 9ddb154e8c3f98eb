"""
The picture of a control-structure interaction study (``discus csi -o FILE``).

Two panels from a :class:`~discus_ros.core.control.sweep.GainSweep`: the damping ratio of
each followed mode against the gain factor (log scale; below zero the mode grows, the first
unstable factor marked), and the root locus of the same modes (each eigenvalue as the factor
rises, from a circle at the lowest factor to a square at the highest, frequency in Hz
against the real part). matplotlib is imported lazily through :mod:`discus_ros.plotting`
(Agg canvas, no display).
"""

import numpy as np

from .plotting import check_size, new_figure, style

#: Picture size (pixels).
DEFAULT_SIZE = (1400, 700)


def csi_figure(sweep, title=None, size=DEFAULT_SIZE):
    """Draw the damping ratios against the gain factor and the root locus of ``sweep``."""
    size = check_size(size)
    import matplotlib
    colours = matplotlib.colormaps['tab10']
    lam = sweep.eigenvalues
    zeta = sweep.damping_ratios
    with style(size):
        fig = new_figure(size)
        left = fig.add_axes([0.07, 0.13, 0.38, 0.74])
        right = fig.add_axes([0.55, 0.13, 0.28, 0.74])
        for j, (key, label) in enumerate(zip(sweep.tracked, sweep.labels)):
            colour = colours(j % 10)
            name = key if key.startswith('Rigid') else f'{key}: {label}'
            name = name.replace('Rigid-body ', 'rigid ').replace('Solar Array', 'SA')
            left.semilogx(sweep.factors, zeta[:, j], '-', color=colour, lw=1.6, label=name)
            good = np.isfinite(lam[:, j])
            if good.any():
                pts = lam[good, j]
                right.plot(pts.real, np.abs(pts.imag) / (2 * np.pi), '-', color=colour, lw=1.2)
                right.plot(pts.real[0], abs(pts.imag[0]) / (2 * np.pi), 'o', color=colour,
                           ms=5)
                right.plot(pts.real[-1], abs(pts.imag[-1]) / (2 * np.pi), 's', color=colour,
                           ms=5)
        left.axhline(0.0, color='k', lw=0.8)
        right.axvline(0.0, color='k', lw=0.8)
        first = sweep.first_unstable
        if first is not None:
            left.axvline(first['factor'], color=(0.8, 0.1, 0.1), lw=1.0, ls='--')
            left.text(first['factor'], left.get_ylim()[1], f" unstable at {first['factor']:.3g}",
                      color=(0.8, 0.1, 0.1), va='top', ha='left')
        finite = zeta[np.isfinite(zeta)]
        if finite.size:
            low = min(-0.02, float(finite.min()) * 1.1)
            left.set_ylim(low, min(1.05, max(0.05, float(finite.max()) * 1.1)))
        left.set_xlabel(f'{sweep.scale} factor of loop {sweep.loop!r}')
        left.set_ylabel('damping ratio')
        left.grid(True, which='both', color=(0.9, 0.9, 0.9))
        right.set_xlabel('real part [1/s]')
        right.set_ylabel('frequency [Hz]')
        right.grid(True, color=(0.9, 0.9, 0.9))
        right.set_title('root locus (o lowest, [] highest factor)', loc='left')
        handles, names = left.get_legend_handles_labels()
        fig.legend(handles, names, loc='upper left', bbox_to_anchor=(0.84, 0.87),
                   frameon=False)
        if title:
            fig.suptitle(title)
    return fig
