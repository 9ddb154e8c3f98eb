"""
Pictures of a station: mode shapes in three views, the spectrum, energy maps.

An optional extra: it needs matplotlib, which is imported only when a picture
is drawn, with the non-interactive Agg canvas (no display, no pyplot, no global
backend switch), so it works on headless machines. The numerical core and the
ROS nodes never import this module.

* :func:`deformation_figure` / :func:`mode_figure`: three orthogonal views
  (front, top, end, as the paper's Fig. 3) of the undeformed station (light)
  and the deformed one (bold, coloured by group), with a bar chart of the
  kinetic and strain energy per group; a mode the drawing cannot show (a twist about a
  line, an appendage without nodes: :mod:`discus_ros.scene.visibility`) says so in red
  under the title, with how to show it;
* :func:`spectrum_figure`: the frequencies, coloured by the dominant group;
* :func:`energy_figure`: heat maps of the kinetic and strain energy fractions
  (modes x components or groups);
* :func:`save_figure`: write a figure as PNG or SVG at its pixel size.
"""

import os

import numpy as np

from .core.errors import DiscusError, InputError
from .scene import group_color, mode_vector, Scene

#: Picture formats by file suffix.
FORMATS = ('.png', '.svg')
#: Default picture size (pixels).
DEFAULT_SIZE = (1200, 900)
#: Fraction of the station size the largest displacement is scaled to by default.
AUTO_FRACTION = 0.12
#: Margin around the undeformed station in the views (fraction of its size).
MARGIN = 0.14
_DPI = 100
_AXIS_NAMES = 'xyz'


def _matplotlib():
    """Return (Figure, FigureCanvasAgg, collections), importing matplotlib lazily."""
    try:
        from matplotlib import collections
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise DiscusError('pictures need matplotlib (pip install matplotlib)') from None
    return Figure, FigureCanvasAgg, collections


def new_figure(size):
    """Return a matplotlib Figure of ``size`` pixels with its Agg canvas (no pyplot)."""
    figure_cls, canvas_cls, _ = _matplotlib()
    width, height = size
    fig = figure_cls(figsize=(width / _DPI, height / _DPI), dpi=_DPI)
    canvas_cls(fig)
    return fig


def _font_size(size):
    """Return a base font size (pt) that stays legible from small to large pictures."""
    width, height = size
    return float(np.clip(11.0 * min(width / 1200.0, height / 900.0) ** 0.5, 6.0, 16.0))


def style(size):
    """Return the rc context of the package's pictures for a picture of ``size`` pixels."""
    import matplotlib
    fs = _font_size(size)
    return matplotlib.rc_context({'font.size': fs, 'axes.titlesize': fs, 'axes.labelsize': fs,
                                  'xtick.labelsize': 0.85 * fs, 'ytick.labelsize': 0.85 * fs,
                                  'legend.fontsize': 0.85 * fs, 'figure.titlesize': 1.2 * fs})


def check_size(size):
    """Return ``(width, height)`` in pixels, or raise InputError."""
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise InputError(f'picture size must be two whole numbers, got {size!r}') from None
    if not (100 <= width <= 10000 and 100 <= height <= 10000):
        raise InputError(f'picture size {width}x{height} out of range (100 to 10000 pixels)')
    return width, height


def save_figure(fig, path):
    """Write ``fig`` to ``path`` (``.png`` or ``.svg``) at the figure's pixel size."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in FORMATS:
        raise InputError(f'{path}: unsupported picture format {suffix or "(none)"!r} '
                         '(use .png or .svg)')
    try:
        fig.savefig(path, dpi=_DPI, format=suffix[1:])
    except OSError as exc:
        raise InputError(f'{path}: cannot write: {exc.strerror or exc}') from None
    return path


# --------------------------------------------------------------------------- three views

def view_axes(scene):
    """
    Return the (horizontal, vertical) coordinate indices of the front, top and end views.

    The primary module's ``longitudinal_axis`` (else the station's longest
    extent) is horizontal in the front and top views; the primary frame's z is
    vertical where it can be.
    """
    h = scene.system.station.primary.longitudinal_axis
    if h is None:
        h = int(np.argmax(scene.bounds[1] - scene.bounds[0]))
    if h == 2:
        return (2, 0), (2, 1), (1, 0)
    other = ({0, 1} - {h}).pop()
    return (h, 2), (h, other), (other, 2)


def _pale(rgb, amount):
    return tuple(1.0 - amount * (1.0 - c) for c in rgb)


def _draw_bodies(ax, bodies, hv, frames, deformed, lw):
    """Draw bodies projected on coordinates ``hv``, far ones first."""
    _, _, collections = _matplotlib()
    h, v = hv
    out_dir = np.cross(np.eye(3)[h], np.eye(3)[v])     # towards the viewer
    order = sorted(range(len(bodies)), key=lambda k: float(np.mean(bodies[k].points @ out_dir)))
    z_fill, z_line = (2, 4) if deformed else (1, 3)
    for k in order:
        body = bodies[k]
        pts2 = body.points[:, [h, v]]
        if deformed:
            fill = _pale(body.color[:3], 0.45)
            edge = tuple(0.75 * c for c in body.color[:3])
            width = lw * (1.6 if body.shape == 'stick' else 1.0)
        else:
            fill = (0.88, 0.88, 0.88)
            edge = (0.55, 0.55, 0.55)
            width = 0.45 * lw
        if len(body.triangles):
            ax.add_collection(collections.PolyCollection(
                pts2[body.triangles], facecolors=[fill], edgecolors=[fill], linewidths=0.3,
                zorder=z_fill))
        segs = [pts2[line] for line in body.lines if len(line) > 1]
        if segs:
            ax.add_collection(collections.LineCollection(
                segs, colors=[edge], linewidths=width, zorder=z_line,
                linestyles='solid', capstyle='round', joinstyle='round'))
    pts = np.array(list(frames.values()))
    if len(pts):
        ax.plot(pts[:, h], pts[:, v], 'o', ms=1.5 * lw,
                color=(0.15, 0.15, 0.15) if deformed else (0.6, 0.6, 0.6),
                zorder=z_line + 0.5, linestyle='none')


def _energy_by_group(system, q):
    kin, strain = system.component_energies(q)
    kin, strain = np.maximum(kin, 0.0), np.maximum(strain, 0.0)
    groups = system.groups
    ke = np.zeros(len(groups))
    pe = np.zeros(len(groups))
    for c, info in enumerate(system.components):
        g = groups.index(info.group)
        ke[g] += kin[c]
        pe[g] += strain[c]
    ke = ke / ke.sum() if ke.sum() > 0 else ke
    pe = pe / pe.sum() if pe.sum() > 0 else pe
    return groups, ke, pe


def deformation_figure(scene, q, scale=None, title=None, size=DEFAULT_SIZE, subtitle=None,
                       warning=None):
    """
    Draw the station undeformed (light) and deformed by ``scale * q`` (bold), in three views.

    Parameters
    ----------
    scene : Scene
        The station's scene.
    q : ndarray (n,)
        Generalised coordinates (paper coordinates), e.g. a mode shape.
    scale : float, optional
        Magnification; default: the largest displacement becomes
        :data:`AUTO_FRACTION` of the station size.
    title, subtitle : str, optional
        Figure title (default: the model name) and a second line.
    warning : str, optional
        A note drawn under them in red (wrapped): e.g. what the drawing cannot show.
    size : (int, int)
        Picture size in pixels.

    Returns
    -------
    matplotlib.figure.Figure
        With an attribute ``discus_views``: list of (axes, (h, v)) of the
        three views, and ``discus_scale``, the magnification used.

    """
    size = check_size(size)
    q = np.asarray(q, dtype=float)
    if scale is None:
        scale = scene.auto_scale(q, AUTO_FRACTION)
    scale = float(scale)
    if not np.isfinite(scale) or scale < 0.0:
        raise InputError(f'scale must be a finite number >= 0, got {scale}')
    deformed = scene.deformed(q, scale)
    frames_def = {k: scene.frames[k] + scale * u
                  for k, u in scene.frame_displacements(q).items()}
    peak = max((float(np.max(np.linalg.norm(u, axis=1))) for u in scene.displacements(q)
                if len(u)), default=0.0)

    lo = scene.bounds[0] - MARGIN * scene.size
    hi = scene.bounds[1] + MARGIN * scene.size
    allpts = np.vstack([b.points for b in deformed] + [lo, hi])
    lo, hi = np.minimum(lo, allpts.min(axis=0)), np.maximum(hi, allpts.max(axis=0))
    ext = hi - lo
    front, top, end = view_axes(scene)
    lw = max(0.8, 1.6 * _font_size(size) / 11.0)
    warning_lines = []
    if warning:
        import textwrap
        # About 0.6 em per character of the small font across the figure's width.
        width = max(40, int(0.86 * size[0] / (0.6 * 0.85 * _font_size(size) * _DPI / 72)))
        warning_lines = textwrap.wrap(warning, width)[:5]
    line_h = 1.3 * 0.85 * _font_size(size) * _DPI / 72 / size[1]
    top_edge = 0.88 - line_h * len(warning_lines)

    with style(size):
        fig = new_figure(size)
        gs = fig.add_gridspec(2, 2, width_ratios=[ext[front[0]], ext[end[0]]],
                              height_ratios=[ext[front[1]], ext[top[1]]],
                              left=0.07, right=0.98, bottom=0.07, top=top_edge,
                              wspace=0.18, hspace=0.22)
        views = []
        for cell, hv, name in ((gs[0, 0], front, 'Front'), (gs[1, 0], top, 'Top'),
                               (gs[0, 1], end, 'End')):
            ax = fig.add_subplot(cell)
            h, v = hv
            _draw_bodies(ax, scene.bodies, hv, scene.frames, False, lw)
            _draw_bodies(ax, deformed, hv, frames_def, True, lw)
            ax.set_xlim(lo[h], hi[h])
            ax.set_ylim(lo[v], hi[v])
            ax.set_aspect('equal', adjustable='box')
            ax.set_xlabel(f'{_AXIS_NAMES[h]} [m]')
            ax.set_ylabel(f'{_AXIS_NAMES[v]} [m]')
            ax.set_title(f'{name} view ({_AXIS_NAMES[h]}-{_AXIS_NAMES[v]})', loc='left')
            ax.grid(True, color=(0.93, 0.93, 0.93), linewidth=0.6, zorder=0)
            ax.set_axisbelow(True)
            views.append((ax, hv))

        # Energy shares per group in the fourth cell.
        groups, ke, pe = _energy_by_group(scene.system, q)
        keep = np.argsort(-(ke + pe))[:6]
        keep = [g for g in keep if max(ke[g], pe[g]) >= 0.01] or list(keep[:1])
        ax = fig.add_subplot(gs[1, 1])
        y = np.arange(len(keep))
        colors = [group_color(g) for g in keep]
        ax.barh(y, 100 * ke[keep], height=0.28, color=colors, label='kinetic')
        ax.barh(y + 0.3, 100 * pe[keep], height=0.28, color=colors, alpha=0.45, hatch='//',
                edgecolor='white', label='strain')
        ax.set_yticks([])
        for k, g in zip(y, keep):
            ax.text(1.0, k - 0.2, f'{groups[g]}: kinetic {100 * ke[g]:.0f} %, strain '
                    f'{100 * pe[g]:.0f} %', va='bottom', ha='left', fontsize='small')
        ax.set_ylim(max(len(keep), 4) - 0.4, -0.6)
        ax.set_xlim(0, 100)
        ax.set_xlabel('energy share [%]')
        ax.legend(loc='lower right', frameon=False)
        ax.set_title('Energy by group', loc='left')

        fig.suptitle(title or scene.system.station.name, x=0.07, ha='left', y=0.975,
                     fontweight='bold')
        note = (f'light: undeformed   bold: deformed x {scale:.3g} '
                f'(largest displacement {scale * peak:.3g} m)')
        fig.text(0.07, 0.925, (subtitle + '   ' if subtitle else '') + note, ha='left',
                 va='center', color=(0.3, 0.3, 0.3))
        if warning_lines:
            fig.text(0.07, 0.905, '\n'.join(warning_lines), ha='left', va='top',
                     color=(0.7, 0.1, 0.05), fontsize='small', linespacing=1.15)
    fig.discus_views = views
    fig.discus_scale = scale
    return fig


def mode_figure(result, mode, scale=None, size=DEFAULT_SIZE, scene=None):
    """
    Draw elastic mode ``mode`` (from 1) of a ModalResult in three views.

    The title gives the mode number, frequency and description, as the
    paper's figures do; ``scene`` may be passed to reuse one across modes.
    """
    from .scene import visibility
    q = mode_vector(result, mode)
    scene = scene or Scene(result.system)
    d = result.descriptions()[mode - 1]
    seen = visibility(scene, q)
    title = (f'{result.system.station.name}: mode {mode}, {d.frequency_hz:.3f} Hz, '
             f'{d.description}' + ('' if seen.shown else ' (not visible in this drawing)'))
    summary = seen.summary()
    fig = deformation_figure(scene, q, scale=scale, title=title, size=size,
                             warning=summary[0].upper() + summary[1:] if summary else None)
    fig.discus_visibility = seen
    return fig


# --------------------------------------------------------------------------- spectrum, energy

def spectrum_figure(result, size=DEFAULT_SIZE):
    """Draw the elastic frequencies against mode number, coloured by dominant group."""
    size = check_size(size)
    system = result.system
    desc = result.descriptions()
    from matplotlib import ticker
    with style(size):
        fig = new_figure(size)
        ax = fig.add_axes([0.08, 0.1, 0.62, 0.8])
        modes = np.array([d.mode for d in desc])
        freqs = np.array([d.frequency_hz for d in desc])
        groups = [d.dominant for d in desc]
        seen = list(dict.fromkeys(groups))
        for g in seen:
            sel = np.array([x == g for x in groups])
            col = group_color(system.groups.index(g))
            ax.vlines(modes[sel], 0.0, freqs[sel], colors=[col], linewidth=1.4)
            ax.plot(modes[sel], freqs[sel], 'o', color=col, ms=5, label=g)
        ax.set_xlim(0, max(modes.max() if len(modes) else 1, 1) + 1)
        ax.set_ylim(0, (freqs.max() if len(freqs) else 1.0) * 1.05)
        ax.xaxis.set_major_locator(ticker.MaxNLocator(integer=True))
        ax.set_xlabel('elastic mode')
        ax.set_ylabel('frequency [Hz]')
        ax.grid(True, color=(0.9, 0.9, 0.9))
        ax.set_axisbelow(True)
        ax.legend(title='dominant group', loc='upper left', bbox_to_anchor=(1.02, 1.0),
                  frameon=False)
        ax.set_title(f'{system.station.name}: {result.count} elastic modes '
                     f'({result.rigid_body_modes} rigid-body modes not shown)', loc='left')
    return fig


def energy_figure(result, size=DEFAULT_SIZE, by='component'):
    """
    Draw heat maps of the kinetic and strain energy fractions, modes x substructures.

    ``by`` is ``'component'`` (every module and appendage) or ``'group'``.
    """
    size = check_size(size)
    if by not in ('component', 'group'):
        raise InputError(f"energy maps are by 'component' or 'group', got {by!r}")
    system = result.system
    desc = result.descriptions()
    names = system.component_names
    ke = np.array([[d.kinetic_energy[n] for n in names] for d in desc]).reshape(-1, len(names))
    pe = np.array([[d.strain_energy[n] for n in names] for d in desc]).reshape(-1, len(names))
    if by == 'group':
        cols = system.groups
        pick = np.array([[c.group == g for c in system.components] for g in cols], float).T
        ke, pe = ke @ pick, pe @ pick
    else:
        cols = names
    with style(size):
        fig = new_figure(size)
        gs = fig.add_gridspec(1, 3, width_ratios=[1, 1, 0.05], left=0.07, right=0.93,
                              bottom=0.2, top=0.9, wspace=0.12)
        image = None
        modes = [d.mode for d in desc]
        for k, (data, name) in enumerate(((ke, 'kinetic'), (pe, 'strain'))):
            ax = fig.add_subplot(gs[0, k])
            image = ax.imshow(100 * data, aspect='auto', cmap='viridis', vmin=0.0, vmax=100.0,
                              interpolation='nearest',
                              extent=(-0.5, len(cols) - 0.5, len(modes) + 0.5, 0.5))
            ax.set_xticks(range(len(cols)), cols, rotation=55, ha='right',
                          rotation_mode='anchor')
            step = 1 if len(modes) <= 30 else 5
            ax.set_yticks([m for m in modes if m == 1 or m % step == 0])
            if k == 0:
                ax.set_ylabel('elastic mode')
            ax.set_title(f'{name} energy [%]', loc='left')
        fig.colorbar(image, cax=fig.add_subplot(gs[0, 2]), label='share of the mode [%]')
        fig.suptitle(f'{system.station.name}: energy by {by}', x=0.07, ha='left',
                     fontweight='bold')
    return fig
