"""
Running peaks of the interface loads: the largest load of each interface since a start.

:class:`LoadPeaks` keeps, per interface (child), the signed value of largest magnitude of each
of the six load components, the largest force and torque magnitudes, and the time each was
first reached (:data:`COLUMNS`), over every sample it is given; it grows a row for every child
it meets (a vehicle docking adds one, an undocking keeps it) and merges with another
(:meth:`LoadPeaks.merge`). :class:`LoadSampler` gives it the loads of every state a
:class:`~discus_ros.core.realtime.time_grid.GridIntegrator` passes, rebuilt from one state per
run of periods under one input; the response node's peaks are so over every integration step,
whatever the output rate and whether outputs were published late or skipped (docs/ros.md,
``interface_load_peaks``). :class:`NamedPeaks` keeps the peak magnitude and its time of each
named signal (a scenario's internal loads), raised a model's names at a time.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'COLUMNS': 'running',
    'LoadPeaks': 'running',
    'LoadSampler': 'sampling',
    'NamedPeaks': 'named',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
