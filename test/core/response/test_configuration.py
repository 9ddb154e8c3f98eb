r"""
Configuration changes with the state carried over: docking, undocking, articulation.

Closed forms and independent references:

* two rigid bodies docking through an axial spring *k* at closing speed *v* through both
  centres of mass: the interface force peaks at :math:`v\sqrt{k\mu}` (:math:`\mu` the reduced
  mass) after a quarter of the period :math:`2\pi/\sqrt{k/\mu}`, the momentum is kept (the
  drift velocity after capture is :math:`m_2 v/(m_1 + m_2)`) and, undamped, the energy too;
* the modes at an articulation angle equal those of a model file written with the mount
  rotated by that angle;
* a no-op change leaves the state unchanged to round-off;
* an array turned about an axis through both centres of mass: total angular momentum stays
  zero, so the station counter-rotates by :math:`-I_w/(I_a + I_w)\,\Delta\theta`; slowly, the
  array's modes stay quiet, fast they ring;
* an undocking with a preloaded interface rings at the remaining station's frequencies.
"""

import copy

from discus_ros.core.errors import InputError, ModelError
from discus_ros.core.frames import matrix_to_rpy, rotation_vector_to_matrix
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import assemble, solve_modes
from discus_ros.core.response import (articulation_coupling, carry_state, ConfigurationCache,
                                      configured_station, initial_configuration,
                                      ResponseSimulator, slew_impulse)
import numpy as np
import pytest
from response_reference import EXAMPLE
import scipy.linalg as sla
from two_bodies_harness import (body_and_array, I_A, I_W, K, M1, M2, MU, OMEGA, two_bodies,
                                V, with_visitor)


def momentum(model, sim):
    """Return the generalised momentum M q_dot (n,): [0:3] linear, [3:6] angular (primary)."""
    _, v = sim.modal_coordinates()
    return model.system.mass @ (model.basis @ v)


def energy(model, sim):
    x, v = sim.modal_coordinates()
    q, qd = model.basis @ x, model.basis @ v
    return 0.5 * qd @ (model.system.mass @ qd) + 0.5 * q @ (model.system.stiffness @ q)


def test_model_file_vehicles_and_load_points_on_them():
    st = two_bodies()
    assert [m.name for m in st.modules] == ['A'] and [v.name for v in st.vehicles] == ['B']
    assert st.load_points == () and [p.name for p in st.vehicle_load_points] == ['B_thruster']
    docked = configured_station(st, initial_configuration(st).with_vehicle('B'))
    assert [m.name for m in docked.modules] == ['A', 'B']
    assert [p.name for p in docked.load_points] == ['B_thruster'] and docked.vehicles == ()
    with pytest.raises(ModelError, match=r"vehicle 'B', field 'parent': missing"):
        data = copy.deepcopy(st.raw)
        del data['vehicles'][0]['parent']
        model_from_dict(data)
    with pytest.raises(InputError, match="dock 'C': not a vehicle"):
        configured_station(st, initial_configuration(st).with_vehicle('C'))


def test_docking_two_rigid_bodies_closed_form():
    st = two_bodies()
    cache = ConfigurationCache(st, {'damping_ratio': 0.0, 'component_damping': False})
    free = cache.model(cache.initial)
    assert free.mode_count == 0 and free.rigid_body_modes == 6
    docked_conf = cache.initial.with_vehicle('B')
    docked = cache.model(docked_conf)
    sim = ResponseSimulator(free)
    x, v = carry_state(free, docked, *sim.modal_coordinates(),
                       capture={'B': [-V, 0.0, 0.0, 0.0, 0.0, 0.0]})
    sim.reconfigure(docked, x, v)
    # Momentum: only B moved, at -V (A at rest): M q_dot[0:3] = m2 (-V), kept from now on.
    p0 = momentum(docked, sim)
    np.testing.assert_allclose(p0[:3], [-M2 * V, 0, 0], rtol=1e-12, atol=1e-15)
    e0 = energy(docked, sim)
    assert e0 == pytest.approx(0.5 * M2 * V ** 2, rel=1e-12)
    period = 2 * np.pi / OMEGA
    dt = period / 2000
    loads, times = [], []
    for k in range(1, 4001):
        sim.step(dt)
        loads.append(sim.interface_loads()['B'].copy())
        times.append(k * dt)
    loads = np.array(loads)
    peak = np.max(loads[:, 0])
    assert peak == pytest.approx(V * np.sqrt(K * MU), rel=1e-6)
    first = int(np.argmax(loads[:, 0] >= peak * (1.0 - 1e-9)))
    assert times[first] == pytest.approx(period / 4, abs=dt)
    # Ringing at sqrt(k / mu): the load is back to zero after half a period, then pulls.
    assert abs(loads[999, 0]) < 1e-4 * peak
    assert np.min(loads[:, 0]) == pytest.approx(-peak, rel=1e-6)
    assert np.max(np.abs(loads[:, 1:])) < 1e-9 * peak          # through both CGs: axial only
    np.testing.assert_allclose(momentum(docked, sim)[:3], p0[:3], rtol=1e-10, atol=1e-15)
    assert energy(docked, sim) == pytest.approx(e0, rel=1e-9)
    # The drift: the centre of mass moves at m2 V / (m1 + m2) toward A.
    drift = docked.rigid_body_modes
    _, v = sim.modal_coordinates()
    qd = docked.basis[:, :drift] @ v[:drift]
    com_velocity = (docked.system.mass @ qd)[:3] / (M1 + M2)
    np.testing.assert_allclose(com_velocity, [-M2 * V / (M1 + M2), 0, 0], rtol=1e-10)


def test_no_op_change_keeps_the_state():
    st = load_model(EXAMPLE)
    cache = ConfigurationCache(st)
    model = cache.model(cache.initial)
    sim = ResponseSimulator(model)
    for _ in range(25):
        sim.step(0.02, {'docking_port': [300.0, -50.0, 80.0, 10.0, 0.0, 40.0]})
    x, v = sim.modal_coordinates()
    x2, v2 = carry_state(model, model, x, v)
    np.testing.assert_allclose(x2, x, rtol=0, atol=1e-12 * np.abs(x).max())
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-12 * np.abs(v).max())
    assert cache.model(cache.initial) is model and cache.cached(cache.initial)


def articulated_example(axis=(1.0, 0.0, 0.0), angle=0.0):
    data = load_model(EXAMPLE).raw_copy()
    data['appendages'][0]['articulation'] = {'axis': list(axis), 'angle': angle}
    return model_from_dict(data)


def test_modes_at_an_angle_equal_a_file_with_the_mount_rotated():
    st = articulated_example(axis=(0.6, 0.0, 0.8))
    angle = 0.7
    conf = initial_configuration(st).with_angle('WingA', angle)
    got = solve_modes(configured_station(st, conf)).frequencies_hz
    data = load_model(EXAMPLE).raw_copy()
    mount = data['appendages'][0]['mount']
    rot = (rotation_vector_to_matrix(np.zeros(3)) @ _rpy(mount['rpy'])
           @ rotation_vector_to_matrix(np.array([0.6, 0.0, 0.8]) * angle))
    mount['rpy'] = matrix_to_rpy(rot).tolist()
    ref_model = model_from_dict(data)
    ref = solve_modes(ref_model).frequencies_hz
    # The two models differ by the rounding of the rotations (rpy round trip), the solutions
    # by LAPACK's, each within n eps lambda_max / lambda_i / 2 in frequency (n DOF, the
    # stiffness form; see test_stiff_interfaces.accuracy): 5.4e-11 for the lowest mode
    # here, the sum of the two; measured: 2.2e-13, at most 0.05 of the bound (a higher mode).
    system = assemble(ref_model)
    lam_max = sla.eigh(system.stiffness.toarray(), system.mass.toarray(), eigvals_only=True)[-1]
    tol = system.dof * np.finfo(float).eps * lam_max / (2 * np.pi * ref) ** 2
    assert np.all(np.abs(got / ref - 1) <= tol)
    base = solve_modes(st).frequencies_hz
    assert np.max(np.abs(got / base - 1)) > 1e-4                 # the angle matters
    with pytest.raises(InputError, match="'WingB' is not articulated"):
        conf.with_angle('WingB', 0.1)


def _rpy(rpy):
    from discus_ros.core.frames import rpy_to_matrix
    return rpy_to_matrix(rpy)


def drive(st, rate, angle, steps_per_switch=20, step=0.01):
    """Drive W from 0 to ``angle`` at ``rate``; return (model, sim, max elastic |x|, p history)."""
    cache = ConfigurationCache(st, {'damping_ratio': 0.0, 'component_damping': False})
    conf = cache.initial
    model = cache.model(conf)
    sim = ResponseSimulator(model)
    x, v = carry_state(model, model, *sim.modal_coordinates(), {}, {'W': rate})
    sim.reconfigure(model, x, v)
    theta, elastic, angular = 0.0, 0.0, []
    duration = angle / rate
    h = step / rate * 0.01                 # each switch turns the array by `step` rad
    t = 0.0
    while t < duration - 1e-12:
        dt = min(h * steps_per_switch, duration - t)
        # The configuration at the middle of the interval, the state carried (p kept).
        new_conf = conf.with_angle('W', theta + 0.5 * rate * dt)
        new = cache.model(new_conf)
        x, v = carry_state(model, new, *sim.modal_coordinates(), {'W': rate}, {'W': rate})
        sim.reconfigure(new, x, v)
        model, conf = new, new_conf
        sim.step(dt)
        t += dt
        theta += rate * dt
        xx, vv = sim.modal_coordinates()
        elastic = max(elastic, float(np.max(np.abs(xx[model.rigid_body_modes:]))))
        angular.append(model.system.mass @ (model.basis @ vv)
                       + articulation_coupling(model, 'W') * rate)
    final = cache.model(conf.with_angle('W', angle))
    x, v = carry_state(model, final, *sim.modal_coordinates(), {'W': rate}, {})
    sim.reconfigure(final, x, v)
    return final, sim, elastic, np.array(angular)


def test_driven_array_keeps_angular_momentum_and_counter_rotates():
    st = body_and_array(torsion_hz=20.0)
    model, sim, elastic, p = drive(st, rate=0.02, angle=0.5)
    # Total angular momentum (with the array's drive) stays zero through every re-synthesis.
    assert np.max(np.abs(p[:, 3:6])) < 1e-10 * I_W * 0.02
    # The body turned back by I_w / (I_a + I_w) of the array's angle (about x, both on the axis).
    x, v = sim.modal_coordinates()
    q = model.basis @ x
    assert q[3] == pytest.approx(-I_W / (I_A + I_W) * 0.5, rel=1e-3)
    np.testing.assert_allclose(q[4:6], 0.0, atol=1e-12)
    # Stopped: no drift left (the rigid-body modes are at rest); the body moves only with the
    # little torsion the drive's start and stop left ringing.
    n0 = model.rigid_body_modes
    assert np.max(np.abs(model.basis[:, :n0] @ v[:n0])) < 1e-10 * 0.02
    assert np.max(np.abs((model.basis @ v)[:6])) < 1e-2 * 0.02
    # Quasi-static: the torsion only rings from the drive's start (and stop), each an impulse
    # -Phi_e^T m rate of amplitude |Phi_e^T m| rate / omega; the re-syntheses add nothing.
    start = ConfigurationCache(st).model(initial_configuration(st))
    n0 = start.rigid_body_modes
    kick = np.abs(start.basis[:, n0:].T @ articulation_coupling(start, 'W')) * 0.02
    amplitude = float(np.max(kick / start.omega_rad_s[n0:]))
    assert elastic < 2.05 * amplitude
    # ... which is small: the twist it makes is a thousandth of a degree.
    twist = amplitude * np.max(np.abs(start.basis[3:6, n0:]))
    assert twist < 1e-4


def test_fast_drive_excites_the_array_mode():
    slow = drive(body_and_array(torsion_hz=2.0), rate=0.01, angle=0.2)[2]
    fast = drive(body_and_array(torsion_hz=2.0), rate=2.0, angle=0.2)[2]
    assert fast > 50 * slow


def test_angle_step_is_the_limit_of_a_fast_slew():
    st = body_and_array(torsion_hz=20.0)
    cache = ConfigurationCache(st, {'damping_ratio': 0.0, 'component_damping': False})
    model = cache.model(cache.initial)
    dx = slew_impulse(model, 'W', 0.3)
    q = model.basis @ dx
    # M dq = -m dtheta: the body turns back by I_w / (I_a + I_w) of the step (rigid part).
    rigid = model.basis[:, :6] @ dx[:6]
    assert rigid[3] == pytest.approx(-I_W / (I_A + I_W) * 0.3, rel=1e-12)
    assert np.isfinite(q).all()


def test_undocking_with_a_preloaded_interface_rings_at_the_remaining_frequencies():
    st = with_visitor()
    cache = ConfigurationCache(st, {'damping_ratio': 0.0, 'component_damping': False})
    docked_conf = cache.initial.with_vehicle('Visitor')
    docked = cache.model(docked_conf)
    alone = cache.model(cache.initial)
    # Preload: the static deflection under a steady thrust on the Visitor (inertia relief),
    # put in directly as the modal displacement of the steady state.
    sim = ResponseSimulator(docked)
    f = docked.generalised_force({'Visitor': [2000.0, 0.0, 500.0, 0.0, 0.0, 0.0]})
    n0 = docked.rigid_body_modes
    x = np.zeros(docked.n_modal)
    x[n0:] = (docked.basis[:, n0:].T @ f) / docked.omega_squared[n0:]
    x_new, v_new = carry_state(docked, alone, x, np.zeros_like(x))
    sim.reconfigure(alone, x_new, v_new)
    dt, count = 0.01, 8192
    loads = np.empty(count)
    for k in range(count):
        sim.step(dt)
        loads[k] = sim.interface_loads()['Lab'][0]
    spectrum = np.abs(np.fft.rfft(loads * np.hanning(count)))
    freqs = np.fft.rfftfreq(count, dt)
    peak = freqs[np.argmax(spectrum[1:]) + 1]
    remaining = solve_modes(alone.station).frequencies_hz
    together = solve_modes(docked.station).frequencies_hz
    nearest = remaining[np.argmin(np.abs(remaining - peak))]
    assert abs(peak - nearest) < 2 * freqs[1]
    assert np.min(np.abs(together - peak)) > 2 * freqs[1]     # not the docked station's
