"""Paths of the repository the tests read (the tests live in sub-folders of test/)."""

import os

#: The repository root.
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: The packaged configuration folder.
CONFIG = os.path.join(ROOT, 'config')
#: The small example station.
EXAMPLE = os.path.join(CONFIG, 'example_station.yaml')
#: The packaged Skylab model.
SKYLAB = os.path.join(CONFIG, 'skylab.yaml')
