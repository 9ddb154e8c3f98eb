r"""
Poses relative to the primary's body and in the mean axes: closed forms for two bodies.

Two rigid bodies on the x axis, A (the primary, mass :math:`m_1`, roll inertia
:math:`I_1`) and B (:math:`m_2`, :math:`I_2`, its frame 4 m along x), joined
by an interface of axial stiffness *k* and torsional stiffness :math:`k_r`.
Once the transient has decayed (damping ratio 0.3):

* a force *F* along x at B (its line through both centres of mass) gives the
  acceleration :math:`a = F/(m_1+m_2)` and stretches the spring by
  :math:`\delta = (F - m_2 a)/k = F m_1/((m_1+m_2)k)`;
* a torque *M* about x at A gives :math:`\alpha = M/(I_1+I_2)`, and the spring
  twists B behind A by :math:`\theta = -I_2\alpha/k_r` (it drives B's inertia).

Relative to A's body, B is displaced by :math:`\delta` (turned by
:math:`\theta`), A not at all, and the primary's motion is A's own motion:
the drift :math:`a t^2/2` plus A's share :math:`-m_2\delta/(m_1+m_2)` of the
stretch. In the mean axes the stretch is shared in inverse proportion to the
masses (inertias), :math:`-m_2\delta/(m_1+m_2)` for A and
:math:`m_1\delta/(m_1+m_2)` for B, and the rigid body is the drift alone.
"""

from discus_ros.core.frames import small_rotation_quaternions
from discus_ros.core.model import model_from_dict
from discus_ros.core.response import ResponseModel, ResponseSimulator
import numpy as np
import pytest

M1, M2 = 1000.0, 500.0          # kg
I1, I2 = 2000.0, 500.0          # kg m^2 about x
K, KR = 1.0e4, 1.0e5            # N/m, N m/rad
L = 4.0                         # m
T = 40.0                        # s: the transient has decayed as exp(-0.3 * 5.5 * T)


def two_bodies():
    """Return the two-body station of the module docstring."""
    return model_from_dict({
        'name': 'two bodies',
        'modules': [
            {'name': 'A', 'group': 'A', 'mass': M1, 'center_of_mass': [0.0, 0.0, 0.0],
             'inertia': [I1, 3000.0, 3000.0, 0.0, 0.0, 0.0]},
            {'name': 'B', 'group': 'B', 'parent': 'A', 'mass': M2,
             'center_of_mass': [0.0, 0.0, 0.0], 'inertia': [I2, 800.0, 800.0, 0.0, 0.0, 0.0],
             'interface': {'position': [L, 0.0, 0.0], 'rpy': [0.0, 0.0, 0.0],
                           'stiffness': [K, K, K, KR, KR, KR]}},
        ]})


def run(reference, wrenches):
    model = ResponseModel(two_bodies(), damping_ratio=0.3, pose_reference=reference)
    sim = ResponseSimulator(model)
    sim.step(T, wrenches)
    return model, sim


def quat_x(angle):
    return small_rotation_quaternions([[0.0, 0.0, 0.0, 1.0]], [[angle, 0.0, 0.0]])[0]


@pytest.mark.parametrize('reference', ['primary', 'mean_axes'])
def test_axial_force_at_the_child(reference):
    force = 200.0
    model, sim = run(reference, {'B': [force, 0.0, 0.0, 0.0, 0.0, 0.0]})
    a = force / (M1 + M2)
    delta = force * M1 / ((M1 + M2) * K)
    share_a, share_b = -M2 / (M1 + M2) * delta, M1 / (M1 + M2) * delta
    poses = sim.poses()
    rigid_pos, rigid_quat = sim.rigid_body()
    if reference == 'primary':
        assert model.pose_frame_id == 'A'
        expect_a, expect_b, expect_rigid = 0.0, L + delta, 0.5 * a * T ** 2 + share_a
    else:
        assert model.pose_frame_id == 'A/mean_axes'
        expect_a, expect_b, expect_rigid = share_a, L + share_b, 0.5 * a * T ** 2
    np.testing.assert_allclose(poses['A'][0], [expect_a, 0, 0], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(poses['B'][0], [expect_b, 0, 0], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(rigid_pos, [expect_rigid, 0, 0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(rigid_quat, [0, 0, 0, 1], atol=1e-15)
    # The interface load does not depend on the reference: the spring pulls B back.
    np.testing.assert_allclose(sim.interface_loads()['B'], [-K * delta, 0, 0, 0, 0, 0],
                               rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize('reference', ['primary', 'mean_axes'])
def test_roll_torque_at_the_primary(reference):
    torque = 5.0
    model, sim = run(reference, {'A': [0.0, 0.0, 0.0, torque, 0.0, 0.0]})
    alpha = torque / (I1 + I2)
    theta = -I2 * alpha / KR
    share_a, share_b = -I2 / (I1 + I2) * theta, I1 / (I1 + I2) * theta
    poses = sim.poses()
    if reference == 'primary':
        expect_a, expect_b, expect_rigid = 0.0, theta, 0.5 * alpha * T ** 2 + share_a
    else:
        expect_a, expect_b, expect_rigid = share_a, share_b, 0.5 * alpha * T ** 2
    np.testing.assert_allclose(poses['A'][1], quat_x(expect_a), rtol=0, atol=1e-12)
    np.testing.assert_allclose(poses['B'][1], quat_x(expect_b), rtol=0, atol=1e-12)
    assert abs(theta) > 1e-6                                   # not vacuous at this tolerance
    np.testing.assert_allclose(sim.rigid_body()[1], quat_x(expect_rigid), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.interface_loads()['B'][3], -KR * theta, rtol=1e-9)


def rotation_vector(q):
    """Return the rotation vector of a unit quaternion [x, y, z, w]."""
    v = np.asarray(q[:3], dtype=float)
    s = np.linalg.norm(v)
    return np.zeros(3) if s == 0.0 else 2.0 * np.arctan2(s, q[3]) * v / s


def test_primary_pose_is_the_identity_and_references_compose():
    """A frame's inertial small motion is the same in both forms: rigid body + pose."""
    wrenches = {'B': [30.0, -20.0, 10.0, 1.0, 2.0, -3.0], 'A': [0.0, 5.0, 0.0, 0.0, 0.0, 4.0]}
    out = {}
    for reference in ('primary', 'mean_axes'):
        model = ResponseModel(two_bodies(), damping_ratio=0.01, pose_reference=reference)
        sim = ResponseSimulator(model)
        for _ in range(37):
            sim.step(0.013, wrenches)
        out[reference] = (sim.poses(), sim.rigid_body())
    rel, (ppos, pquat) = out['primary']
    mean, (mpos, mquat) = out['mean_axes']
    assert np.all(rel['A'][0] == 0.0) and np.all(rel['A'][1] == [0, 0, 0, 1])
    nominal_b = np.array([L, 0.0, 0.0])
    for name, nominal in (('A', np.zeros(3)), ('B', nominal_b)):
        # Linear theory: inertial motion = reference motion carried to the frame + pose.
        inertial = []
        for poses, pos, quat in ((rel, ppos, pquat), (mean, mpos, mquat)):
            theta = rotation_vector(quat)
            inertial.append(np.concatenate([
                pos + np.cross(theta, nominal) + poses[name][0] - nominal,
                theta + rotation_vector(poses[name][1])]))
        assert np.max(np.abs(inertial[1])) > 1e-6, name          # not vacuous
        np.testing.assert_allclose(inertial[0], inertial[1], rtol=1e-6,
                                   atol=1e-9 * np.max(np.abs(inertial[1])))
