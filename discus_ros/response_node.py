"""
Old path of :mod:`discus_ros.nodes.response_node`, kept for one release.

Import from ``discus_ros.nodes.response_node`` instead (docs/architecture.md, "Old paths");
this module re-exports its public names and warns once (DeprecationWarning).
"""

import warnings

from discus_ros.nodes.response_node import *  # noqa: F401,F403 - the old path's names
from discus_ros.nodes.response_node import main

warnings.warn('discus_ros.response_node moved to discus_ros.nodes.response_node',
              DeprecationWarning, stacklevel=2)

if __name__ == '__main__':
    raise SystemExit(main())
