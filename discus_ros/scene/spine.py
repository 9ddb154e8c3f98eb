r"""
Elastic field of an appendage, interpolated from its node shapes.

An appendage's recovery nodes give, per cantilever mode *n*, the translation
:math:`t_n` and small rotation :math:`r_n` of each node (appendage frame, per
unit modal amplitude). The drawing needs the displacement :math:`\psi_n(x)` of
every mesh point *x*; :class:`Spine` builds it as follows.

Spine. The nodes are chained into a polyline from the root (the mount point,
:math:`x = 0`), each next node the nearest remaining one. The root is clamped
(:math:`t = r = 0`) unless a node sits at the mount point: then that node's
shapes give the root's motion.

Along a segment from node *a* to node *b*, of length *L* and direction *e*,
with :math:`\xi \in [0, 1]` the position along it, the displacement is the cubic
Hermite interpolation (:func:`discus_ros.core.model.beam.hermite_basis`)

.. math::

    u(\xi) = N_1 t_a + N_2 s_a + N_3 t_b + N_4 s_b,

whose end slopes :math:`s = du/ds` are :math:`r \times e` (zero at a clamped
root; for a node whose shapes carry no rotation, the central difference of the
neighbouring translations), and the rotation is linear,
:math:`r(\xi) = (1 - \xi) r_a + \xi r_b`. A point *x* off the spine takes the
motion of its closest spine point *c* plus the rotation's lever arm:

.. math:: \psi(x) = u(c) + r(c) \times (x - c).

At a node this is the node's shape exactly; a cubic deflection along a
straight spine is reproduced exactly, and so is a rigid motion when a node
sits at the mount.
"""

import numpy as np

from ..core.model import hermite_basis


class Spine:
    """
    Interpolated elastic field of an appendage from its node shapes (appendage frame).

    Parameters
    ----------
    appendage : Appendage
        An appendage of a validated model, with at least one node.

    Attributes
    ----------
    points : ndarray (S + 1, 3)
        Root then the chained nodes (m).
    t, r : ndarray (S + 1, n_modes, 3)
        Translation and rotation shapes at the spine points.
    length : ndarray (S,)
        Segment lengths (m).
    slope : ndarray (S, 2, n_modes, 3)
        :math:`du/ds` at both ends of each segment.

    """

    def __init__(self, appendage):
        nodes = list(appendage.nodes)
        # A node at the mount point gives the root's motion (else the root is clamped).
        extent = max([np.linalg.norm(nd.position) for nd in nodes] + [1e-300])
        roots = [nd for nd in nodes if np.linalg.norm(nd.position) <= 1e-9 * extent]
        nodes = [nd for nd in nodes if all(nd is not r for r in roots)]
        chain, here = [], np.zeros(3)
        while nodes:
            k = int(np.argmin([np.linalg.norm(nd.position - here) for nd in nodes]))
            here = nodes[k].position
            chain.append(nodes.pop(k))
        n_modes = appendage.mode_count
        self.points = np.vstack([np.zeros(3)] + [nd.position for nd in chain])
        self.t = np.zeros((len(self.points), n_modes, 3))
        self.r = np.zeros_like(self.t)
        for k, nd in enumerate(roots[:1] + chain, start=0 if roots else 1):
            self.t[k] = nd.shapes[:, :3]
            self.r[k] = nd.shapes[:, 3:]
        # Slopes du/ds at both ends of each segment: r x e, or (for a node whose shapes give
        # no rotation) a finite difference of the translations.
        seg = np.diff(self.points, axis=0)
        self.length = np.linalg.norm(seg, axis=1)
        self.dir = seg / np.maximum(self.length, 1e-300)[:, None]
        n_seg = len(seg)
        self.slope = np.zeros((n_seg, 2, n_modes, 3))
        has_rot = np.any(self.r != 0.0, axis=(1, 2))
        for s in range(n_seg):
            for end, k in ((0, s), (1, s + 1)):
                if has_rot[k] or k == 0:    # a clamped root has zero slope
                    self.slope[s, end] = np.cross(self.r[k], self.dir[s])
                else:
                    lo, hi = max(k - 1, 0), min(k + 1, len(self.points) - 1)
                    span = np.linalg.norm(self.points[hi] - self.points[lo])
                    if span > 0.0:
                        self.slope[s, end] = (self.t[hi] - self.t[lo]) / span

    def sample(self, per_segment=10):
        """Return points along the spine (root first), ``per_segment`` pieces per segment."""
        out = [self.points[:1]]
        for s in range(len(self.length)):
            u = np.arange(1, per_segment + 1) / per_segment
            out.append(self.points[s] + u[:, None] * (self.points[s + 1] - self.points[s]))
        return np.vstack(out)

    def field(self, x):
        """Return psi (P, n_modes, 3): displacement of points ``x`` per unit modal amplitude."""
        x = np.asarray(x, dtype=float).reshape(-1, 3)
        n_modes = self.t.shape[1]
        out = np.zeros((len(x), n_modes, 3))
        valid = np.nonzero(self.length > 0.0)[0]
        if len(valid) == 0:
            return out
        # Closest point on every (non-degenerate) segment; keep the nearest segment.
        a = self.points[valid]
        e = self.points[valid + 1] - a
        s = np.einsum('psk,sk->ps', x[:, None, :] - a[None], e) / np.einsum('sk,sk->s', e, e)
        s = np.clip(s, 0.0, 1.0)
        closest = a[None] + s[..., None] * e[None]
        best = np.argmin(np.linalg.norm(x[:, None, :] - closest, axis=2), axis=1)
        rows = np.arange(len(x))
        seg = valid[best]
        u = s[rows, best]
        c = closest[rows, best]
        (n1, n2, n3, n4), _ = hermite_basis(u, self.length[seg])
        disp = (n1[:, None, None] * self.t[seg] + n2[:, None, None] * self.slope[seg, 0]
                + n3[:, None, None] * self.t[seg + 1] + n4[:, None, None] * self.slope[seg, 1])
        rot = (1.0 - u)[:, None, None] * self.r[seg] + u[:, None, None] * self.r[seg + 1]
        out[:] = disp + np.cross(rot, (x - c)[:, None, :])
        return out
