"""
Time histories of runs: the recorded signals and configuration changes, and their picture.

* :mod:`~discus_ros.history.records` -- :class:`History` (named series with their own sample
  times, the configuration changes as :class:`Mark`) read from ``discus simulate --csv``
  files, rosbag2 bags and ``--json`` documents (:func:`read_history`), or collected from a
  run (:class:`Collector`); :func:`select` picks series by name and time range.
* :mod:`~discus_ros.history.figure` -- :func:`history_figure`, the picture (matplotlib,
  imported when drawn);
* :mod:`~discus_ros.history.replay` -- :func:`replay_plan`, what ``discus replay`` publishes
  of a bag's wrenches, and when.

``discus plot history`` and ``discus plot scenario`` use them (docs/pictures.md).
"""

from .figure import history_figure
from .records import (available_text, Collector, default_series, History, Mark, marks_of_events,
                      parse_series, read_bag, read_csv, read_history, read_json_events, select,
                      unit_of)
from .replay import replay_plan

__all__ = ['Collector', 'History', 'Mark', 'available_text', 'default_series',
           'history_figure', 'marks_of_events', 'parse_series', 'read_bag', 'read_csv',
           'read_history', 'read_json_events', 'replay_plan', 'select', 'unit_of']
