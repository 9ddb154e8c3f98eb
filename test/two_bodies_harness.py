r"""
Small stations with closed forms, shared by the configuration, scenario and bounds tests.

* ``two_bodies``: a free body A and a vehicle B on the x axis (both centres of mass on it)
  joined through an axial spring *K*; docking at closing speed *V* peaks the interface force
  at :math:`V\sqrt{K\mu}` (:math:`\mu` = ``MU`` the reduced mass) after a quarter of the
  period :math:`2\pi/\Omega` (``OMEGA``);
* ``body_and_array``: a body (roll inertia ``I_A``) and an array (``I_W``) on the x axis, the
  array articulated about x: turning it by an angle turns the body back by
  :math:`I_w / (I_a + I_w)` of it (conservation of angular momentum);
* ``with_visitor``: the example station with a visiting vehicle.
"""

from discus_ros.core.model import model_from_dict
import numpy as np
from response_reference import example_with_visitor

M1, M2 = 2000.0, 500.0              # kg
K = 4.0e4                           # N/m, axial
V = 0.03                            # m/s, closing speed
MU = M1 * M2 / (M1 + M2)
OMEGA = np.sqrt(K / MU)


def two_bodies(lateral=4.0e6, rotational=4.0e7):
    """Return a free body and a vehicle on the x axis (both CGs on it), port at x = 3 m."""
    return model_from_dict({
        'name': 'docking pair',
        'modules': [{'name': 'A', 'mass': M1, 'center_of_mass': [0.0, 0.0, 0.0],
                     'inertia': [800.0, 900.0, 900.0, 0, 0, 0]}],
        'vehicles': [{'name': 'B', 'parent': 'A', 'mass': M2,
                      'center_of_mass': [1.5, 0.0, 0.0],
                      'inertia': [100.0, 1500.0, 1500.0, 0, 0, 0],
                      'interface': {'position': [3.0, 0.0, 0.0],
                                    'stiffness': [K, lateral, lateral, rotational, rotational,
                                                  rotational]}}],
        'load_points': [{'name': 'B_thruster', 'parent': 'B', 'position': [3.0, 0.0, 0.0]}],
    })


I_A, I_W = 3000.0, 400.0               # roll inertias of the body and the array (kg m^2)


def body_and_array(torsion_hz):
    """Return a body and an array on the x axis, the array driven about x (its torsion)."""
    lrx = 0.8 * np.sqrt(I_W)          # participation of the torsion mode (unit modal mass)
    return model_from_dict({
        'name': 'body and array',
        'modules': [{'name': 'A', 'mass': 1000.0, 'center_of_mass': [0, 0, 0],
                     'inertia': [I_A, 2000.0, 2000.0, 0, 0, 0]}],
        'appendages': [{'name': 'W', 'parent': 'A', 'mount': {'position': [0, 0, 0]},
                        'mass': 50.0, 'center_of_mass': [4.0, 0, 0],
                        'inertia': [I_W, 1200.0, 1200.0, 0, 0, 0],
                        'articulation': {'axis': [1.0, 0.0, 0.0]},
                        'modes': {'frequencies_hz': [torsion_hz], 'labels': ['Twisting'],
                                  'participation': [[0, 0, 0, lrx, 0, 0]]}}]})


def with_visitor():
    """Return the example station with the visiting vehicle (response_reference)."""
    data = example_with_visitor()
    return model_from_dict(data)
