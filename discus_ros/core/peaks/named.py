"""Peak magnitudes by name: a scenario's internal-load peaks, whose names change with it."""

import numpy as np


class NamedPeaks:
    """
    Peak magnitudes and their times by name, raised a model's names at a time (vectorised).

    A configuration change changes the names (a vehicle's appendages come and go); each
    name set's positions are found once.
    """

    def __init__(self):
        self.names = []
        self.values = np.zeros(0)
        self.times = np.zeros(0)
        self._positions = {}            # tuple of names -> their positions

    def raise_to(self, names, values, times):
        """Raise the peaks of ``names`` to ``values`` (>= 0) reached at ``times``."""
        key = tuple(names)
        pos = self._positions.get(key)
        if pos is None:
            known = {n: i for i, n in enumerate(self.names)}
            new = [n for n in key if n not in known]
            known.update((n, len(self.names) + i) for i, n in enumerate(new))
            self.names += new
            self.values = np.concatenate([self.values, np.full(len(new), -1.0)])
            self.times = np.concatenate([self.times, np.zeros(len(new))])
            pos = self._positions[key] = np.array([known[n] for n in key], dtype=int)
        better = np.asarray(values) > self.values[pos]
        self.values[pos[better]] = np.asarray(values)[better]
        self.times[pos[better]] = np.broadcast_to(times, better.shape)[better]

    def as_dict(self):
        """Return name -> (peak magnitude, its time)."""
        return {n: (float(v), float(t)) for n, v, t in zip(self.names, self.values, self.times)}
