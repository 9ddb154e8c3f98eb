"""
Running peaks of the interface loads: the largest load of each interface since a start.

:class:`LoadPeaks` keeps, per interface (child), the signed value of largest magnitude
of each of the six load components, the largest force and torque magnitudes, and the
time each was first reached (:data:`COLUMNS`), over every sample it is given; it grows
a row for every child it meets (a vehicle docking adds one, an undocking keeps it) and
merges with another (:meth:`LoadPeaks.merge`). The response node feeds it every
integration step (:mod:`discus_ros.core.grid`), so a peak does not depend on the
output rate or on outputs published late or skipped (docs/ros.md,
``interface_load_peaks``).
"""

from .running import COLUMNS, LoadPeaks

__all__ = ['COLUMNS', 'LoadPeaks']
