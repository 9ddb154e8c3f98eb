"""
Known calibration parameters of the example station and the station they give, by hand.

``TRUE`` are the parameters a calibration must recover; ``truth_data()`` the example's model
data with the same changes written out by hand (not through the package), from which the
target frequencies are solved; ``example_data()`` the unchanged data.
"""

import copy

from discus_ros.core.model import load_model
import numpy as np
from repo_paths import EXAMPLE

TRUE = {'stiffness:Lab': 1.3, 'stiffness:Arm:ry': 0.7, 'frequency:Solar Wing:1': 1.1}


def example_data():
    """Return the example station's model data (a copy)."""
    return load_model(EXAMPLE).raw_copy()


def truth_data():
    """Return the example's model data with the changes of ``TRUE`` made by hand."""
    # The same changes written out by hand (not through the package): Lab stiffness x 1.3,
    # Arm's ry row and column x sqrt(0.7) (so its diagonal x 0.7), wing mode 1 x 1.1.
    data = copy.deepcopy(example_data())
    mods = {m['name']: m for m in data['modules']}
    mods['Lab']['interface']['stiffness'] = [1.3 * k for k in
                                             mods['Lab']['interface']['stiffness']]
    k = np.array(mods['Arm']['interface']['stiffness'], dtype=float)
    d = np.ones(6)
    d[4] = np.sqrt(0.7)
    mods['Arm']['interface']['stiffness'] = (d[:, None] * k * d[None, :]).tolist()
    for app in data['appendages']:
        app['modes']['frequencies_hz'][0] *= 1.1
    return data
