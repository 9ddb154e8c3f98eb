"""
Locate the files shipped with discus_ros (the packaged models), in every install mode.

Order: ``share/discus_ros/config`` under each prefix in ``AMENT_PREFIX_PATH``
(colcon install, or pip install with that variable set), then under
``sys.prefix`` (pip install into a virtual environment), then the source
checkout (``pip install -e .`` installs no data files). No ROS package is
imported.
"""

import os
from pathlib import Path
import sys

PACKAGE = 'discus_ros'
DEFAULT_MODEL = 'skylab.yaml'
FALLBACK_MODEL = 'example_station.yaml'


def config_dirs():
    """Return the candidate config directories, most specific first."""
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share' / PACKAGE / 'config')
    dirs.append(Path(sys.prefix) / 'share' / PACKAGE / 'config')
    dirs.append(Path(__file__).resolve().parents[3] / 'config')
    return dirs


def config_file(name):
    """Return the path of packaged config file ``name``, or raise FileNotFoundError."""
    for d in config_dirs():
        candidate = d / name
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'{name} not found in ' + ', '.join(str(d) for d in config_dirs()))


def default_model_path():
    """Return the packaged default station model (Skylab, else the small example)."""
    try:
        return config_file(DEFAULT_MODEL)
    except FileNotFoundError:
        return config_file(FALLBACK_MODEL)
