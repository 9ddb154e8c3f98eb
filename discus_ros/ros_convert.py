"""
Old path of :mod:`discus_ros.ros.convert`, kept for one release.

Import from ``discus_ros.ros.convert`` instead (docs/architecture.md, "Old paths"); this module
re-exports its public names and warns once (DeprecationWarning).
"""

import warnings

from discus_ros.ros.convert import *  # noqa: F401,F403 - the old path's names

warnings.warn('discus_ros.ros_convert moved to discus_ros.ros.convert', DeprecationWarning,
              stacklevel=2)
