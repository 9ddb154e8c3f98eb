r"""
Whether a drawing can show a motion: the share of its kinetic energy the drawn points miss.

A picture draws a component as points (its geometry, or a stick figure) moved by the motion
``q``. Some motions move none of those points: a wing twisting about the line it is drawn
as, a module turning about its stick, the elastic motion of an appendage without nodes
(an FE part with no recovery). The mode is real, its energy is there, and the picture shows
an undeformed station.

For a component *c* of mass :math:`m_c` with kinetic-energy measure
:math:`T_c = q^T M_c q` (:meth:`~discus_ros.core.modes.assembly.System.component_energies`), the
mass-weighted r.m.s. motion of its material is

.. math:: u_c = \sqrt{T_c / m_c}

(m, for the same scale of ``q``; it includes rotations, at the radius of gyration). Its drawn
points move by at most :math:`d_c`. A component is *not drawn moving* when both

* :math:`d_c < r\,u_c` (:data:`DRAWN_RATIO`, a tenth): the drawing misses most of its
  material's motion, and
* :math:`s\,d_c < f\,L` (:data:`VISIBLE_FRACTION`, 0.5 %): magnified by the picture's
  automatic scale *s* (:meth:`~discus_ros.scene.Scene.auto_scale`: the largest displacement
  12 % of the station size *L*, no rotation beyond 0.25 rad) its points move by less than a
  few pixels (a heavy module moving little in a mode is drawn moving little, correctly: it
  passes the first test).

When such components hold at least
:data:`HIDDEN_SHARE` of :math:`\sum_c T_c`, the drawing cannot show the motion
(:attr:`Visibility.shown` false); when they hold at least :data:`PARTIAL_SHARE`, it shows
only part of it (:attr:`Visibility.partial`). The measure is independent of the scale of
``q``.
"""

from dataclasses import dataclass

import numpy as np

#: A component whose drawn points move less than this fraction of its r.m.s. motion is not
#: drawn moving (a drawing's points are at or beyond the radius of gyration for a rotation
#: they can show: a ratio of 1 or more; a motion they cannot show gives ~0).
DRAWN_RATIO = 0.1
#: A displacement below this fraction of the station size (at the automatic scale) is not
#: seen: about 2 pixels of a 500-pixel view.
VISIBLE_FRACTION = 0.005
#: Share of the kinetic energy in components not drawn moving at which a drawing cannot show
#: the motion.
HIDDEN_SHARE = 0.5
#: Share at which a drawing shows only part of the motion (said, not refused).
PARTIAL_SHARE = 0.1
#: Components with a smaller share of the kinetic energy are not examined.
MIN_SHARE = 0.01


@dataclass(frozen=True)
class HiddenPart:
    """
    A component whose motion the drawing misses.

    Attributes
    ----------
    component : str
        Module or appendage name.
    kinetic_share : float
        Its share of the kinetic energy of the motion (0..1).
    drawn_m, motion_m : float
        Largest displacement of its drawn points, and its r.m.s. motion :math:`u_c` (m, for
        ``q`` as given).
    reason, fix : str
        Why the drawing misses it, and what would show it.

    """

    component: str
    kinetic_share: float
    drawn_m: float
    motion_m: float
    reason: str
    fix: str


@dataclass(frozen=True)
class Visibility:
    """
    What a drawing shows of a motion (:func:`visibility`).

    Attributes
    ----------
    hidden_share : float
        Share of the kinetic energy in components not drawn moving.
    parts : tuple of HiddenPart
        Those components, largest share first.
    drawn_peak_m : float
        Largest displacement of any drawn point (m, for ``q`` as given).

    """

    hidden_share: float
    parts: tuple
    drawn_peak_m: float

    @property
    def shown(self):
        """Return whether the drawing shows the motion (hidden share below HIDDEN_SHARE)."""
        return self.hidden_share < HIDDEN_SHARE

    @property
    def partial(self):
        """Return whether the drawing misses part of the motion (but shows most of it)."""
        return self.shown and self.hidden_share >= PARTIAL_SHARE

    def summary(self):
        """Return one line: what is not shown, why, how to show it ('' when all is shown)."""
        if self.shown and not self.partial:
            return ''
        groups = {}
        for p in self.parts:
            groups.setdefault((p.reason, p.fix), []).append(p.component)
        causes = '; '.join(f'{", ".join(names)}: {reason}, shown with {fix}'
                           for (reason, fix), names in groups.items())
        drawn = max(p.drawn_m for p in self.parts)
        motion = max(p.motion_m for p in self.parts)
        what = ('the drawing cannot show this motion' if not self.shown else
                'the drawing shows only part of this motion')
        return (f'{what}: {100 * self.hidden_share:.0f} % of the kinetic energy is in parts '
                f'whose drawn points move {drawn:.2g} m against {motion:.2g} m r.m.s. of '
                f'their material ({causes}; docs/pictures.md)')


def _diagnosis(scene, name, kind):
    """Return (reason, fix) for component ``name`` not drawn moving."""
    station = scene.system.station
    if kind == 'appendage':
        app = next(a for a in station.appendages if a.name == name)
        if not app.nodes:
            return ('no nodes, so its elastic motion is not drawn',
                    'nodes with mode shapes, a beam idealisation or recovery matrices')
        if not app.geometry:
            return ('a line through its nodes cannot show a twist about it',
                    'drawing geometry (a panel) or nodes off its axis')
        return ('its geometry does not move with its nodes here',
                'more nodes, or nodes off its axis')
    module = next(m for m in station.modules if m.name == name)
    if not module.geometry:
        return ('a stick figure cannot show a turn about its sticks',
                'drawing geometry (a cylinder or a box)')
    return ('its geometry does not show this turn', 'geometry off the axis it turns about')


def visibility(scene, q):
    """
    Return what the drawing of ``scene`` shows of the motion ``q`` (:class:`Visibility`).

    Parameters
    ----------
    scene : Scene
        The drawable station.
    q : ndarray (n,)
        Generalised coordinates (a mode shape).

    """
    system = scene.system
    station = system.station
    q = np.asarray(q, dtype=float)
    kinetic, _ = system.component_energies(q)
    kinetic = np.maximum(kinetic, 0.0)
    total = float(kinetic.sum())
    drawn = {}
    for body, u in zip(scene.bodies, scene.displacements(q)):
        if len(u):
            peak = float(np.max(np.linalg.norm(u, axis=1)))
            drawn[body.component] = max(drawn.get(body.component, 0.0), peak)
    for frame, u in scene.frame_displacements(q).items():
        owner = frame.split('/', 1)[0]
        drawn[owner] = max(drawn.get(owner, 0.0), float(np.linalg.norm(u)))
    peak_all = max(drawn.values(), default=0.0)
    if total <= 0.0:
        return Visibility(0.0, (), peak_all)
    scale = scene.auto_scale(q)
    seen = VISIBLE_FRACTION * scene.size
    masses = [m.mass for m in station.modules] + [a.mass for a in station.appendages]
    parts = []
    for c, info in enumerate(system.components):
        share = kinetic[c] / total
        if share < MIN_SHARE:
            continue
        motion = float(np.sqrt(kinetic[c] / masses[c]))
        shown = drawn.get(info.name, 0.0)
        if shown < DRAWN_RATIO * motion and scale * shown < seen:
            kind = 'module' if c < system.n_modules else 'appendage'
            reason, fix = _diagnosis(scene, info.name, kind)
            parts.append(HiddenPart(info.name, float(share), shown, motion, reason, fix))
    parts.sort(key=lambda p: -p.kinetic_share)
    return Visibility(float(sum(p.kinetic_share for p in parts)), tuple(parts), peak_all)
