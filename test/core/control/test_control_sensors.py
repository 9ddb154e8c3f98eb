r"""
What the sensors read, against the full-order reference's state.

The reference (test/control_reference.py) integrates the full closed loop in absolute
coordinates (DOP853, rtol 1e-11) under a held wrench and gives each frame's attitude
:math:`S q`, rate :math:`S\dot q` and origin acceleration :math:`T\ddot q` in its own axes,
:math:`\ddot q` from the first-order form (structure, control, wrench), and the primary's
inertial motion (its own coordinates). :class:`SensorMap` reads the same from discus_ros's
closed-loop (and open-loop) simulator after the same run: a module, a turned load point on
a secondary module, an appendage node (its elastic motion included) and the primary.
Tolerance: 1e-8 of each quantity's largest component (measured: below 1e-9, the
reference integrator's rtol 1e-11 over the run); accelerations 1e-6 (measured 2.4e-8: an
acceleration weighs the stiff Arm's modes by omega^2, 1e4 times the wing's, and so the
reference's error on them).
"""

import copy

from control_reference import ClosedLoopReference, CONTROL_STATION
from discus_ros.core.control import SensorMap, simulator_for
from discus_ros.core.model import model_from_dict
from discus_ros.core.response import ResponseModel
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

ZETA = 0.01
KP, KD, KI = [8.0e3, 1.2e4, 1.0e4], [2.5e4, 3.0e4, 2.0e4], [500.0, 0.0, 800.0]
FRAMES = ['Lab', 'dock', 'Wing/tip', 'Core', 'Arm']
WRENCH = {'dock': [50.0, 0.0, -20.0, 0.0, 30.0, 0.0]}
TOL = 1e-8
TOL_ACCELERATION = 1e-6


@pytest.mark.parametrize('closed', [True, False], ids=['closed-loop', 'open-loop'])
def test_sensor_readings_match_reference(closed):
    data = copy.deepcopy(CONTROL_STATION)
    data['control'] = [{'name': 'att', 'sensor': 'Lab', 'actuator': 'dock', 'kp': KP,
                        'kd': KD, 'ki': KI}] if closed else []
    data['sensors'] = [{'name': f'imu_{i}', 'frame': f} for i, f in enumerate(FRAMES)]
    rm = ResponseModel(model_from_dict(data), damping_ratio=ZETA, component_damping=False)
    sim = simulator_for(rm)
    sim.run(0.02, 60, WRENCH)
    sensors = SensorMap(rm)
    readings, primary = sensors.read_simulator(sim)
    assert [r.frame for r in readings] == FRAMES and not sensors.missing

    ref = ClosedLoopReference(data, ZETA)
    if closed:
        a = ref.attitude_loop('Lab', 'dock', KP, KD, KI)
    else:
        a = ref.attitude_loop('Lab', 'dock', [0.0] * 3, [0.0] * 3)
    b = ref.input_matrix(a)
    f = ref.wrench_force('dock', WRENCH['dock'])
    x = ref.integrate(a, b, f, 1.2, np.zeros(a.shape[0]))
    n = ref.n
    q, qd, qdd = x[:n], x[n:2 * n], (a @ x + b @ f)[n:2 * n]
    for r in readings:
        s, _ = ref.rotation_rows(r.frame)
        t = ref.translation_rows(r.frame)
        for got, want, tol in ((r.attitude, s @ q, TOL), (r.rate, s @ qd, TOL),
                               (r.acceleration, t @ qdd, TOL_ACCELERATION)):
            assert np.abs(got - want).max() <= tol * np.abs(want).max(), r.frame
        # The orientation is the exact rotation of the small vector.
        np.testing.assert_allclose(Rotation.from_quat(r.orientation).as_rotvec(), r.attitude,
                                   rtol=1e-12, atol=1e-16)
    for got, want in ((primary.position, q[:3]), (primary.rotation, q[3:6]),
                      (primary.linear_velocity, qd[:3]), (primary.angular_velocity, qd[3:6])):
        assert np.abs(got - want).max() <= TOL * np.abs(want).max()
    # Batch form: the stacked values of the same state.
    xm, vm = sim.modal_coordinates()
    stacked = sensors.values(xm[None], vm[None], sim.held_input[None])[0]
    np.testing.assert_array_equal(stacked[:3], readings[0].attitude)


def test_sensor_on_a_vehicle_is_missing_until_docked():
    data = copy.deepcopy(CONTROL_STATION)
    data['vehicles'] = [{'name': 'Visitor', 'parent': 'Lab', 'mass': 4000.0,
                         'center_of_mass': [2.0, 0.0, 0.0],
                         'inertia': [3000.0, 30000.0, 30000.0, 0, 0, 0],
                         'interface': {'position': [8.0, 0.0, 0.0],
                                       'stiffness': [3e6, 2e6, 2e6, 5e6, 4e6, 4e6]}}]
    data['sensors'] = [{'name': 'visitor_imu', 'frame': 'Visitor'},
                       {'name': 'lab_imu', 'frame': 'Lab'}]
    st = model_from_dict(data)
    sensors = SensorMap(ResponseModel(st))
    assert [s.name for s in sensors.sensors] == ['lab_imu']
    assert [s.name for s in sensors.missing] == ['visitor_imu']
    from discus_ros.core.response import Configuration, configured_station
    docked = configured_station(st, Configuration(('Visitor',), ()))
    assert [s.name for s in SensorMap(ResponseModel(docked)).sensors] == ['visitor_imu',
                                                                          'lab_imu']
