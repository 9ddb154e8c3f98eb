"""
Old path of :mod:`discus_ros.nodes.modal_server`, kept for one release.

Import from ``discus_ros.nodes.modal_server`` instead (docs/architecture.md, "Old paths");
this module re-exports its public names and warns once (DeprecationWarning).
"""

import warnings

from discus_ros.nodes.modal_server import *  # noqa: F401,F403 - the old path's names
from discus_ros.nodes.modal_server import main

warnings.warn('discus_ros.modal_server moved to discus_ros.nodes.modal_server',
              DeprecationWarning, stacklevel=2)

if __name__ == '__main__':
    raise SystemExit(main())
