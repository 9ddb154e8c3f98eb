r"""
The running peaks of the interface loads (:class:`LoadPeaks`).

Per child (an interface of the station: the module or appendage the load acts on, as
``ResponseModel.interface_names``), over every sample given since the start:

* ``fx, fy, fz, tx, ty, tz``: the value of largest magnitude of each load component
  (N, N m; signed: the value itself, so a compression and a tension of the same size
  are told apart by the sign of the one reached first);
* ``force``, ``torque``: the largest :math:`|F| = (f_x^2 + f_y^2 + f_z^2)^{1/2}` and
  :math:`|M| = (t_x^2 + t_y^2 + t_z^2)^{1/2}`;

each with the time (integer nanoseconds of the caller's clock) it was first reached
(:data:`COLUMNS`). A sample with a value that is not finite or beyond
:data:`~discus_ros.core.response.simulator.STATE_LIMIT` is left out (a state that is not
physical; the node resets it).
"""

import numpy as np

from ..response import STATE_LIMIT

#: The peak columns of a child (values, then the same order for their times).
COLUMNS = ('fx', 'fy', 'fz', 'tx', 'ty', 'tz', 'force', 'torque')
_WIDTH = len(COLUMNS)


class LoadPeaks:
    """
    The largest interface loads since a start, and when each was first reached.

    Parameters
    ----------
    start_ns : int, optional
        The start (ns); None: the time of the first sample.

    Attributes
    ----------
    start_ns : int or None
        Since when the peaks run.
    through_ns : int or None
        The time of the latest sample taken (None: none yet).
    changed : bool
        Set when a peak changes or the peaks are reset (the caller clears it).

    """

    def __init__(self, start_ns=None):
        self.reset(start_ns)

    def reset(self, start_ns=None):
        """Forget every peak and child; start again at ``start_ns`` (None: the next sample)."""
        self.start_ns = None if start_ns is None else int(start_ns)
        self.through_ns = None
        self._children = []
        self._row = {}              # child -> row
        self._rows = {}             # tuple of children -> their rows (an index array)
        self._value = np.zeros((0, _WIDTH))
        self._mag = np.zeros((0, _WIDTH))       # -1: no sample yet
        self._time = np.zeros((0, _WIDTH), dtype=np.int64)
        self.changed = True

    # ------------------------------------------------------------------ reading

    @property
    def children(self):
        """Return the children met since the start, in the order they were first met."""
        return tuple(self._children)

    @property
    def values(self):
        """Return the peaks (children, 8): :data:`COLUMNS` (N, N m), a copy."""
        return self._value.copy()

    @property
    def times_ns(self):
        """Return the time each peak was first reached (children, 8), integer ns (a copy)."""
        return self._time.copy()

    def of(self, child):
        """Return {column: (value, time_ns)} of ``child`` (KeyError: not met)."""
        row = self._row[child]
        return {c: (float(self._value[row, j]), int(self._time[row, j]))
                for j, c in enumerate(COLUMNS)}

    # ------------------------------------------------------------------ taking samples

    def _rows_of(self, children):
        """Return the rows of ``children``: a slice when they are consecutive (a view)."""
        key = tuple(children)
        rows = self._rows.get(key)
        if rows is None:
            new = [c for c in dict.fromkeys(key) if c not in self._row]
            for c in new:
                self._row[c] = len(self._children)
                self._children.append(c)
            if new:
                k = len(new)
                self._value = np.concatenate([self._value, np.zeros((k, _WIDTH))])
                self._mag = np.concatenate([self._mag, np.full((k, _WIDTH), -1.0)])
                self._time = np.concatenate([self._time, np.zeros((k, _WIDTH), np.int64)])
            index = [self._row[c] for c in key]
            first = index[0] if index else 0
            rows = (slice(first, first + len(index)) if index == list(range(
                first, first + len(index))) else np.array(index, dtype=np.intp))
            self._rows[key] = rows
        return rows

    def observe(self, children, times_ns, loads):
        """
        Take samples: the loads (S, C, 6) of ``children`` (C,) at ``times_ns`` (S,).

        One sample may be given as loads (C, 6) and a time. Returns whether a peak
        changed.
        """
        loads = np.asarray(loads, dtype=float)
        times = np.asarray(times_ns, dtype=np.int64).reshape(-1)
        if loads.ndim == 2:
            loads = loads[None]
        count, c = loads.shape[0], loads.shape[1]
        if count == 0 or c == 0:
            return False
        values = np.empty((count, c, _WIDTH))
        values[..., :6] = loads
        halves = loads.reshape(count, c, 2, 3)
        np.sqrt(np.einsum('scij,scij->sci', halves, halves), out=values[..., 6:])
        mags = np.abs(values)
        if not mags.max() <= STATE_LIMIT:               # NaN compares false
            ok = (mags <= STATE_LIMIT).all(axis=(1, 2))
            if not ok.any():
                return False
            values, mags, times = values[ok], mags[ok], times[ok]
            count = len(times)
        rows = self._rows_of(children)
        self._span(int(times[0]), int(times[-1]))
        top = mags[0] if count == 1 else mags.max(axis=0)
        better = top > self._mag[rows]
        if not better.any():
            return False                # (the usual case: no new peak)
        if count == 1:
            value, when = values[0], int(times[0])
        else:
            best = mags.argmax(axis=0)                  # the first sample reaching the max
            grid = np.indices((c, _WIDTH))
            value, when = values[best, grid[0], grid[1]], times[best]
        return self._set(rows, better, top, value, when)

    def observe_one(self, children, time_ns, loads):
        """
        Take one sample, the loads (C, 6) of ``children`` at ``time_ns``; return if one changed.

        The same as :meth:`observe` of one sample, in fewer array operations (the node
        takes one at every output).
        """
        loads = np.asarray(loads, dtype=float)
        c = loads.shape[0]
        if c == 0:
            return False
        values = np.empty((c, _WIDTH))
        values[:, :6] = loads
        np.sqrt((loads * loads).reshape(c, 2, 3).sum(axis=2), out=values[:, 6:])
        mags = np.abs(values)
        if not mags.max() <= STATE_LIMIT:               # NaN compares false
            return False
        rows = self._rows_of(children)
        time_ns = int(time_ns)
        self._span(time_ns, time_ns)
        better = mags > self._mag[rows]
        if not better.any():
            return False
        return self._set(rows, better, mags, values, time_ns)

    def merge(self, other):
        """Take the peaks of ``other`` (a LoadPeaks) as samples; return whether one changed."""
        if not other._children:
            return False
        rows = self._rows_of(other._children)
        self._span(other.start_ns, other.through_ns)
        better = other._mag > self._mag[rows]
        if not better.any():
            return False
        return self._set(rows, better, other._mag, other._value, other._time)

    def _span(self, first_ns, last_ns):
        if self.start_ns is None:
            self.start_ns = first_ns
        if self.through_ns is None or last_ns > self.through_ns:
            self.through_ns = last_ns

    def _set(self, rows, better, top, value, when):
        r, j = np.nonzero(better)
        dest = r + rows.start if isinstance(rows, slice) else rows[r]
        self._mag[dest, j] = top[r, j]
        self._value[dest, j] = value[r, j]
        self._time[dest, j] = when if isinstance(when, int) else when[r, j]
        self.changed = True
        return True
