"""The example station with drawing geometry, shared by the scene and picture tests."""

import copy

from discus_ros.core.inputs import load_yaml
from repo_paths import EXAMPLE

#: Drawing geometry for the example station (module frames: x along the module).
GEOMETRY = {
    'Core': {'type': 'cylinder', 'radius': 2.0, 'length': 6.0, 'axis': 'x',
             'position': [3.0, 0.0, 0.0]},
    'Lab': [{'type': 'cylinder', 'radius': 1.5, 'length': 8.0, 'position': [4.0, 0.0, 0.0]},
            {'type': 'box', 'size': [1.0, 1.0, 0.5], 'position': [8.5, 0.0, 0.0]}],
    'Arm': {'type': 'box', 'size': [4.0, 0.3, 0.3], 'position': [2.0, 0.0, 0.0]},
    'WingA': {'type': 'panel', 'outline': [[0, -1, 0], [10, -1, 0], [10, 1, 0], [0, 1, 0]]},
    'WingB': {'type': 'panel', 'outline': [[0, -1, 0], [10, -1, 0], [10, 1, 0], [0, 1, 0]]},
}


def example_data(geometry=True):
    """Return the example station's data, with the drawing geometry if asked."""
    data = load_yaml(EXAMPLE)
    if geometry:
        for comp in data['modules'] + data['appendages']:
            comp['geometry'] = copy.deepcopy(GEOMETRY[comp['name']])
    return data
