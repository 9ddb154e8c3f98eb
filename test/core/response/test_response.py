r"""
Forced modal response: checks against a direct integration and closed forms.

References, independent of :mod:`discus_ros.core.response`:

* a direct integration of the full :math:`M\\ddot q + C\\dot q + Kq = f`
  (scipy ``solve_ivp``, DOP853, rtol 1e-10) over piecewise-constant wrenches,
  with loads and poses recovered from *q* by their definitions
  (test/response_reference.py, shared with the real-time tests);
* rigid-body closed forms: a force through the centre of mass accelerates
  everything by F / m; a torque gives :math:`\\alpha = I_c^{-1}\\tau`; once the
  transient has decayed every interface carries the inertial load of what is
  outboard of it, :math:`M_{6,sub}\\,a_{child}`, summed from mass properties.
"""

import json
import subprocess
import sys

from discus_ros.cli import main as cli_main
from discus_ros.core.errors import InputError
from discus_ros.core.frames import (inertia_about_com, matrix_to_quaternion, motion_transform,
                                    rotation_vector_to_matrix)
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.response import ResponseModel, ResponseSimulator, zoh_discretise
import numpy as np
import pytest
from response_reference import (damped_pin_station, EXAMPLE, nominal_poses, Reference, rel,
                                rigid_mass_about, subtree, wrench_schedule)
import scipy.linalg as sla


@pytest.fixture(scope='module')
def station():
    return load_model(EXAMPLE)


# ---------------------------------------------------------------------------- discretisation

@pytest.mark.parametrize('omega, damping', [
    (0.0, 0.0), (0.0, 0.4), (1e-7, 0.0), (0.2, 0.0), (3.0, 0.06), (3.0, 6.0), (3.0, 30.0),
    (300.0, 0.3), (6000.0, 12.0),
], ids=['rigid', 'damped-free', 'tiny', 'undamped', 'light', 'critical', 'overdamped',
        'stiff', 'very-stiff'])
@pytest.mark.parametrize('dt', [1e-4, 0.01, 1.0, 50.0])
def test_discretisation_matches_matrix_exponential(omega, damping, dt):
    # The augmented exponential expm([[A, b], [0, 0]] dt) holds e^{A dt} and its input integral.
    aug = np.array([[0.0, 1.0, 0.0], [-omega ** 2, -damping, 1.0], [0.0, 0.0, 0.0]])
    e = sla.expm(aug * dt)
    ref = np.array([e[0, 0], e[0, 1], e[1, 0], e[1, 1], e[0, 2], e[1, 2]])
    got = np.array(zoh_discretise([omega], [damping], dt))[:, 0]
    # Relative accuracy, or absolute against the natural scale of each coefficient (a decayed
    # entry is compared with its undecayed size): [1, 1/c, c, 1, 1/c^2, 1/c].
    c = max(omega, damping, 1.0 / dt)
    scale = np.array([1.0, 1.0 / c, c, 1.0, 1.0 / c ** 2, 1.0 / c])
    assert np.all(np.abs(got - ref) <= 1e-11 * np.abs(ref) + 1e-13 * scale)


def test_rigid_modes_are_exact_double_integrators():
    dt = 123.456
    a11, a12, a21, a22, g1, g2 = zoh_discretise([0.0], [0.0], dt)
    assert (a11[0], a12[0], a21[0], a22[0]) == (1.0, dt, 0.0, 1.0)
    assert g1[0] == pytest.approx(0.5 * dt ** 2, rel=1e-15)
    assert g2[0] == pytest.approx(dt, rel=1e-15)


# ---------------------------------------------------------------------------- direct integration

def compare_with_direct(st, model, ref, segments):
    primary = model.pose_reference == 'primary'
    sim = ResponseSimulator(model)
    states = ref.integrate(segments)
    got_l, ref_l, got_p, ref_p, got_r, ref_r = [], [], [], [], [], []
    for (dt, wrenches), (q, qd, f, _) in zip(segments, states):
        sim.step(dt, wrenches)
        loads = ref.loads(q, qd, f, wrenches)
        got_l.append([sim.interface_loads()[c] for c in model.interface_names])
        ref_l.append([loads[c] for c in model.interface_names])
        poses = ref.pose_list(q, model.pose_reference)
        got = sim.poses()
        got_p.append([np.concatenate(got[p]) for p in model.pose_names])
        ref_p.append([np.concatenate(poses[p]) for p in model.pose_names])
        d6 = q[:6] if primary else ref.drift(q)[0]
        got_r.append(np.concatenate(sim.rigid_body()))
        ref_r.append(np.concatenate([d6[:3], matrix_to_quaternion(
            rotation_vector_to_matrix(d6[3:]))]))
    got_l, ref_l = np.array(got_l), np.array(ref_l)
    for c, child in enumerate(model.interface_names):
        for part in (slice(0, 3), slice(3, 6)):
            assert rel(got_l[:, c, part], ref_l[:, c, part]) < 1e-6, child
    got_p, ref_p = np.array(got_p), np.array(ref_p)
    for k, name in enumerate(model.pose_names):
        # Compare the deformation (pose minus its value at rest) to 1e-6 of its largest value.
        rest_pos = model.nominal_positions[k]
        rest_q = model.nominal_quaternions[k]
        if primary and k == 0:
            # The primary relative to its own body: the identity at every instant.
            assert np.all(got_p[:, k, :3] == 0.0) and np.all(got_p[:, k, 3:] == [0, 0, 0, 1])
            continue
        assert rel(got_p[:, k, :3] - rest_pos, ref_p[:, k, :3] - rest_pos) < 1e-6, name
        assert rel(got_p[:, k, 3:] - rest_q, ref_p[:, k, 3:] - rest_q) < 1e-6, name
    got_r, ref_r = np.array(got_r), np.array(ref_r)
    assert rel(got_r[:, :3], ref_r[:, :3]) < 1e-6
    assert rel(got_r[:, 3:6], ref_r[:, 3:6]) < 1e-6


@pytest.mark.parametrize('reference', ['primary', 'mean_axes'])
def test_matches_direct_integration(station, reference):
    zeta = 0.01
    model = ResponseModel(station, damping_ratio=zeta, component_damping=False,
                          pose_reference=reference)
    assert model.mode_count == station.dof - 6
    compare_with_direct(station, model, Reference(station, zeta), wrench_schedule(60))


@pytest.mark.parametrize('reference', ['primary', 'mean_axes'])
def test_matches_direct_integration_with_component_damping_and_pin(reference):
    st = damped_pin_station()
    zeta = 0.004
    model = ResponseModel(st, damping_ratio=zeta, pose_reference=reference)
    assert model.rigid_body_modes == 7
    compare_with_direct(st, model, Reference(st, zeta, component=True), wrench_schedule(60, 5))


def test_nominal_poses_at_rest(station):
    model = ResponseModel(station)
    sim = ResponseSimulator(model)
    poses = sim.poses()
    ref = nominal_poses(station)
    for name, (r, p) in ref.items():
        assert np.allclose(poses[name][0], p, atol=1e-12)
        assert np.allclose(poses[name][1], matrix_to_quaternion(r), atol=1e-12)
    ra, pa = ref['WingA']
    assert np.allclose(poses['WingA/tip'][0], pa + ra @ [10.0, 0.0, 0.0], atol=1e-12)
    pos, quat = sim.rigid_body()
    assert np.all(pos == 0.0) and np.allclose(quat, [0, 0, 0, 1])
    assert all(np.all(w == 0.0) for w in sim.interface_loads().values())


def test_load_point_wrench_equals_transported_wrench(station):
    # A wrench at docking_port (Lab frame position [8, 0, 0]) is the wrench [F, r x F + M] at Lab.
    model = ResponseModel(station)
    w = np.array([10.0, -20.0, 5.0, 1.0, 2.0, 3.0])
    r = np.array([8.0, 0.0, 0.0])
    lab = np.concatenate([w[:3], np.cross(r, w[:3]) + w[3:]])
    a, b = ResponseSimulator(model), ResponseSimulator(model)
    for _ in range(5):
        a.step(0.05, {'docking_port': w})
        b.step(0.05, {'Lab': lab})
    assert np.allclose(a.modal_state, b.modal_state, rtol=1e-12, atol=1e-15)
    assert rel(a.interface_load_array(), b.interface_load_array()) < 1e-12


# ---------------------------------------------------------------------------- step size, energy

def test_step_size_independence(station):
    model = ResponseModel(station, damping_ratio=0.02)
    w = {'docking_port': [100.0, 20.0, -50.0, 0.0, 10.0, 30.0], 'WingA/tip': [0, 0, 5, 0, 0, 0]}
    runs = []
    for steps in ([3.0], [0.001] * 3000, [0.5, 0.25, 1.25, 0.999, 0.001], [0.3] * 10):
        sim = ResponseSimulator(model)
        for dt in steps:
            sim.step(dt, w)
        runs.append((sim.modal_state, sim.interface_load_array(), sim.pose_arrays()[0]))
    batch = ResponseSimulator(model)
    batch.run(0.001, 3000, w, every=7, chunk=100)
    runs.append((batch.modal_state, batch.interface_load_array(), batch.pose_arrays()[0]))
    for state, loads, pos in runs[1:]:
        assert rel(state, runs[0][0]) < 1e-9
        assert rel(loads, runs[0][1]) < 1e-9
        assert rel(pos - model.nominal_positions, runs[0][2] - model.nominal_positions) < 1e-9


def test_batch_run_records_the_same_samples_as_stepping(station):
    model = ResponseModel(station)
    w = {'docking_port': [100.0, 0.0, 0.0, 0.0, 0.0, 10.0]}
    result = ResponseSimulator(model).run(0.01, 250, w, every=5, chunk=16)
    streamed = []
    ResponseSimulator(model).run(0.01, 250, w, every=5, chunk=16, sink=streamed.append)
    assert np.array_equal(np.concatenate([r.interface_loads for r in streamed]),
                          result.interface_loads)
    times, loads, quats = result.times, result.interface_loads, result.quaternions
    assert np.allclose(times, 0.05 * np.arange(1, 51))
    sim = ResponseSimulator(model)
    peaks = np.zeros_like(result.load_peaks)
    peak_times = np.zeros_like(result.load_peak_times)
    for j in range(50):
        for k in range(5):
            sim.step(0.01, w)
            mag = np.abs(sim.interface_load_array())
            better = mag > peaks
            peaks[better] = mag[better]
            peak_times[better] = 0.05 * j + 0.01 * (k + 1)
        assert rel(loads[j], sim.interface_load_array()) < 1e-9
        assert np.allclose(quats[j], sim.pose_arrays()[1], atol=1e-12)
        pos, quat = sim.rigid_body()
        np.testing.assert_allclose(result.modal_states[j], sim.modal_state, rtol=1e-9,
                                   atol=1e-12 * np.abs(sim.modal_state).max())
        assert np.allclose(result.rigid_positions[j], pos, rtol=1e-9, atol=1e-15)
        assert np.allclose(result.rigid_quaternions[j], quat, atol=1e-12)
    # Peaks over every step (not only the recorded ones), with the time they were reached.
    assert rel(result.load_peaks, peaks) < 1e-9
    assert np.allclose(result.load_peak_times, peak_times, rtol=0, atol=1e-12)
    assert len(set(np.round(peak_times.ravel(), 6))) > 1


def test_undamped_free_vibration_conserves_energy(station):
    model = ResponseModel(station, damping_ratio=0.0, component_damping=False)
    sim = ResponseSimulator(model)
    sim.step(0.05, {'docking_port': [500.0, 300.0, -200.0, 0, 0, 100.0],
                    'WingA/tip': [0, 10.0, 20.0, 3.0, 0, 0]})
    n0, k = model.rigid_body_modes, model.mode_count
    omega = 2 * np.pi * model.frequencies_hz

    def energy(s):
        rigid_v = s[n0:2 * n0]
        eta, eta_d = s[2 * n0:2 * n0 + k], s[2 * n0 + k:]
        return 0.5 * rigid_v @ rigid_v, 0.5 * (eta_d @ eta_d + (omega * eta) @ (omega * eta))

    e_rigid, e0 = energy(sim.modal_state)
    assert e0 > 0
    for _ in range(100000):
        sim.step(0.01)
    e_rigid1, e1 = energy(sim.modal_state)
    assert sim.time == pytest.approx(1000.05)
    assert abs(e1 - e0) < 1e-10 * e0
    assert abs(e_rigid1 - e_rigid) < 1e-12 * e_rigid


# ---------------------------------------------------------------------------- closed forms

def mass_properties(st):
    """Return total mass, CoM (primary frame) and inertia about the CoM, from mass properties."""
    poses = nominal_poses(st)
    bodies = st.modules + st.appendages
    mass = sum(b.mass for b in bodies)
    com = sum(b.mass * (poses[b.name][1] + poses[b.name][0] @ b.center_of_mass)
              for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        r, p = poses[b.name]
        rc = p + r @ b.center_of_mass - com
        inertia += (r @ inertia_about_com(b.mass, b.center_of_mass, b.inertia) @ r.T
                    + b.mass * (rc @ rc * np.eye(3) - np.outer(rc, rc)))
    return mass, com, inertia


def outboard_inertial_loads(st, accel0):
    """Return {child: M6_sub a_child}: inertial load of everything outboard of each interface."""
    poses = nominal_poses(st)
    out = {}
    for child in [m.name for m in st.modules[1:]] + [a.name for a in st.appendages]:
        r, p = poses[child]
        a_child = motion_transform(r, p) @ accel0
        out[child] = rigid_mass_about(st, (r, p), subtree(st, child)) @ a_child
    return out


@pytest.mark.parametrize('max_modes', [None, 3])
def test_force_through_centre_of_mass(station, max_modes):
    mass, com, _ = mass_properties(station)
    force = np.array([300.0, -120.0, 80.0])
    wrench = np.concatenate([force, np.cross(com, force)])      # line of action through the CoM
    model = ResponseModel(station, damping_ratio=0.05, max_modes=max_modes,
                          pose_reference='mean_axes')      # rigid_body: the drift
    sim = ResponseSimulator(model)
    t = 400.0                       # the slowest transient decays as exp(-0.05 * 3.1 * t)
    sim.step(t, {'Core': wrench})
    pos, quat = sim.rigid_body()
    assert rel(pos, 0.5 * force / mass * t ** 2) < 1e-9
    assert np.allclose(quat, [0, 0, 0, 1], atol=1e-12)
    expected = outboard_inertial_loads(station, np.concatenate([force / mass, np.zeros(3)]))
    loads = sim.interface_loads()
    for child, w in expected.items():
        assert rel(loads[child], w) < 1e-8, child


@pytest.mark.parametrize('max_modes', [None, 3])
def test_static_torque(station, max_modes):
    mass, com, inertia = mass_properties(station)
    torque = np.array([20.0, -50.0, 35.0])
    alpha = np.linalg.solve(inertia, torque)
    accel0 = np.concatenate([np.cross(alpha, -com), alpha])      # a_o = alpha x (o - c)
    model = ResponseModel(station, damping_ratio=0.05, max_modes=max_modes,
                          pose_reference='mean_axes')      # rigid_body: the drift
    sim = ResponseSimulator(model)
    t = 400.0
    sim.step(t, {'Core': np.concatenate([np.zeros(3), torque])})
    pos, quat = sim.rigid_body()
    assert rel(pos, 0.5 * accel0[:3] * t ** 2) < 1e-9
    assert np.allclose(quat, matrix_to_quaternion(rotation_vector_to_matrix(0.5 * alpha * t ** 2)),
                       atol=1e-12)
    loads = sim.interface_loads()
    for child, w in outboard_inertial_loads(station, accel0).items():
        assert rel(loads[child], w) < 1e-8, child


def test_steady_load_needs_the_residual_correction(station):
    # Truncated to 3 modes, the mode-displacement loads miss the static part of the others.
    mass, com, _ = mass_properties(station)
    force = np.array([300.0, -120.0, 80.0])
    model = ResponseModel(station, damping_ratio=0.05, max_modes=3, residual_correction=False)
    sim = ResponseSimulator(model)
    sim.step(400.0, {'Core': np.concatenate([force, np.cross(com, force)])})
    expected = outboard_inertial_loads(station, np.concatenate([force / mass, np.zeros(3)]))
    errors = [rel(sim.interface_loads()[c], w) for c, w in expected.items()]
    assert max(errors) > 1e-2


def test_truncation_error_falls_as_modes_are_added(station):
    # A wrench ramped up over 2 s then held: compare the loads at 2.5 s with the full basis.
    def final_loads(max_modes, residual):
        model = ResponseModel(station, damping_ratio=0.02, max_modes=max_modes,
                              residual_correction=residual)
        sim = ResponseSimulator(model)
        for i in range(250):
            s = min(1.0, (i + 0.5) / 200)
            sim.step(0.01, {'docking_port': [400 * s, 100 * s, -200 * s, 0, 50 * s, 80 * s],
                            'WingA/tip': [0, 4 * s, 6 * s, 0, 0, 0]})
        return sim.interface_load_array()

    full = final_loads(None, True)
    assert rel(final_loads(None, False), full) < 1e-9     # all modes: both methods agree
    counts = [2, 4, 8, 12, 16]
    with_res = [rel(final_loads(k, True), full) for k in counts]
    without = [rel(final_loads(k, False), full) for k in counts]
    for a, b in zip(with_res, without):
        assert a < b
    assert with_res[-1] < 0.02 * with_res[0]
    assert without[-1] < 0.25 * without[0]
    assert all(b <= a * 1.5 for a, b in zip(with_res, with_res[1:]))
    assert all(b <= a * 1.5 for a, b in zip(without, without[1:]))


# ---------------------------------------------------------------------------- damping spec

def test_damping_spec_and_override(station):
    data = station.raw_copy()
    data['damping'] = {'ratio': 0.01, 'modes': [{'first': 2, 'last': 3, 'ratio': 0.05}]}
    st = model_from_dict(data)
    model = ResponseModel(st, component_damping=False)
    expected = np.full(model.mode_count, 0.01)
    expected[1:3] = 0.05
    assert np.array_equal(model.damping_ratios, expected)
    n0 = model.rigid_body_modes
    omega = 2 * np.pi * model.frequencies_hz
    assert np.allclose(model.damping[n0:], 2 * expected * omega)
    assert np.all(ResponseModel(st, damping_ratio=0.02).damping_ratios == 0.02)
    assert np.all(ResponseModel(station).damping_ratios == 0.005)


def test_component_damping_adds_projected_appendage_damping(station):
    # The wings' 0.5 % cantilever damping shows up in the wing-dominated modes only.
    plain = ResponseModel(station, damping_ratio=0.0, component_damping=False)
    damped = ResponseModel(station, damping_ratio=0.0)
    assert np.all(plain.damping == 0.0)
    assert np.all(damped.damping >= 0.0)
    n0 = damped.rigid_body_modes
    zeta = damped.damping[n0:] / (2 * 2 * np.pi * damped.frequencies_hz)
    wing = damped.frequencies_hz < 3.0          # the six wing-dominated modes
    assert np.count_nonzero(wing) == 6
    assert np.all(np.abs(zeta[wing] - 0.005) < 0.001)
    assert np.all(zeta[~wing] < 1e-4)           # module modes: the wings barely move


# ---------------------------------------------------------------------------- input errors

@pytest.mark.parametrize('dt, wrenches, match', [
    (0.01, {'nowhere': [0] * 6}, "wrench at 'nowhere': unknown frame"),
    (0.01, {'Lab': [1, 2, 3]}, "wrench at 'Lab': expected 6 numbers"),
    (0.01, {'Lab': [1, 2, 3, 4, 5, float('nan')]}, "wrench at 'Lab': non-finite"),
    (0.01, {'WingA/tip': [float('inf'), 0, 0, 0, 0, 0]}, "wrench at 'WingA/tip': non-finite"),
    (0.01, {'Lab': 'abc'}, "wrench at 'Lab': expected 6 numbers"),
    (0.0, {}, 'dt must be a finite number > 0'),
    (-1.0, {}, 'dt must be a finite number > 0'),
    (float('nan'), {}, 'dt must be a finite number > 0'),
    ('x', {}, 'dt must be a number'),
], ids=['frame', 'length', 'nan', 'inf', 'text', 'zero', 'negative', 'nan-dt', 'text-dt'])
def test_bad_input_leaves_state_unchanged(station, dt, wrenches, match):
    sim = ResponseSimulator(ResponseModel(station))
    sim.step(0.1, {'Lab': [10, 0, 0, 0, 0, 0]})
    before, t = sim.modal_state, sim.time
    loads = sim.interface_load_array().copy()
    with pytest.raises(InputError, match=match) as info:
        sim.step(dt, {'docking_port': [1, 0, 0, 0, 0, 0], **wrenches})
    assert '\n' not in str(info.value)
    assert np.array_equal(sim.modal_state, before) and sim.time == t
    assert np.array_equal(sim.interface_load_array(), loads)


def test_reset(station):
    sim = ResponseSimulator(ResponseModel(station))
    sim.step(1.0, {'Lab': [10, 0, 0, 0, 0, 0]})
    sim.reset()
    assert sim.time == 0.0 and not sim.modal_state.any()
    assert not sim.interface_load_array().any()


# ---------------------------------------------------------------------------- command line

def test_simulate_json_matches_core(station, capsys):
    rc = cli_main(['simulate', EXAMPLE, '--wrench', 'docking_port=100,0,-20,0,0,50',
                   '--wrench', 'WingA/tip=0,0,3,0,0,0', '--duration', '2.5', '--dt', '0.1',
                   '--json'])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {'time', 'interface_loads', 'poses', 'rigid_body', 'pose_frame',
                        'interface_load_peaks', 'events', 'configuration'}
    assert doc['pose_frame'] == 'Core'
    assert doc['time'] == pytest.approx(2.5)
    assert doc['configuration'] == 'docked: none'
    assert [(e['time_s'], e['action'], e['target']) for e in doc['events']] == [
        (0.0, 'wrench', 'docking_port'), (0.0, 'wrench', 'WingA/tip')]
    model = ResponseModel(station)
    sim = ResponseSimulator(model)
    wrenches = {'docking_port': [100, 0, -20, 0, 0, 50], 'WingA/tip': [0, 0, 3, 0, 0, 0]}
    peaks = {c: np.zeros(6) for c in model.interface_names}
    times = {c: np.zeros(6) for c in model.interface_names}
    for k in range(1, 26):                  # the peaks over every step of 0.1 s
        sim.step(0.1, wrenches)
        for c, w in sim.interface_loads().items():
            better = np.abs(w) > peaks[c]
            peaks[c][better] = np.abs(w)[better]
            times[c][better] = 0.1 * k
    for c in model.interface_names:
        got = doc['interface_load_peaks'][c]
        assert rel(got['force'] + got['torque'], peaks[c]) < 1e-9, c
        assert np.allclose(got['time_s'], times[c], atol=1e-9), c
    sim = ResponseSimulator(model)
    sim.step(2.5, wrenches)
    assert set(doc['interface_loads']) == set(model.interface_names)
    for child, w in sim.interface_loads().items():
        got = doc['interface_loads'][child]
        assert set(got) == {'force', 'torque'}
        assert rel(got['force'] + got['torque'], w) < 1e-9
    assert list(doc['poses']) == model.pose_names
    for frame, (p, q) in sim.poses().items():
        assert np.allclose(doc['poses'][frame]['position'], p, rtol=0, atol=1e-12)
        assert np.allclose(doc['poses'][frame]['orientation'], q, rtol=0, atol=1e-12)
    p, q = sim.rigid_body()
    assert rel(doc['rigid_body']['position'], p) < 1e-9
    assert np.allclose(doc['rigid_body']['orientation'], q, atol=1e-12)


def test_simulate_csv(tmp_path, capsys):
    out = tmp_path / 'series.csv'
    rc = cli_main(['simulate', EXAMPLE, '--wrench', 'Lab=0,50,0,0,0,0', '--duration', '1.05',
                   '--dt', '0.1', '--csv', str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert 'Lab final' in text and 'Lab peak' in text
    rows = out.read_text().strip().splitlines()
    header = rows[0].split(',')
    assert header[:2] == ['time', 'rigid_x'] and 'WingA/tip.qw' in header
    data = np.array([[float(x) for x in r.split(',')] for r in rows[1:]])
    assert np.allclose(data[:, 0], list(np.arange(1, 11) * 0.1) + [1.05])
    assert data.shape[1] == len(header)
    # Rigid drift columns: F t^2 / (2 m) along y for the translation (the torque of a force
    # off the centre of mass rotates the station but does not move the centre of mass).
    mass = load_model(EXAMPLE).total_mass
    sim = ResponseSimulator(ResponseModel(load_model(EXAMPLE)))
    sim.step(1.05, {'Lab': [0, 50, 0, 0, 0, 0]})
    pos, quat = sim.rigid_body()
    assert rel(data[-1, 1:4], pos) < 1e-8 and np.allclose(data[-1, 4:8], quat, atol=1e-12)
    assert data[-1, 2] > 0.5 * 50 / mass * 1.05 ** 2 * 0.5


@pytest.mark.parametrize('argv, match', [
    (['--wrench', 'Nowhere=1,0,0,0,0,0', '--duration', '1'], 'unknown frame'),
    (['--wrench', 'Lab=1,nan,0,0,0,0', '--duration', '1'], 'not a finite number'),
    (['--wrench', 'Lab=1,0,0', '--duration', '1'], 'expected 6 comma-separated'),
    (['--wrench', 'Lab', '--duration', '1'], 'expected FRAME='),
    (['--duration', '0'], '--duration: must be > 0'),
    (['--duration', '-2'], '--duration: must be > 0'),
    (['--duration', 'inf'], '--duration: not a finite number'),
    (['--duration', '1', '--dt', '0'], '--dt: must be > 0'),
    (['--duration', '1', '--damping', '-0.1'], '--damping: must be >= 0'),
], ids=['frame', 'nan', 'short', 'no-values', 'zero', 'negative', 'inf', 'dt', 'damping'])
def test_simulate_errors(argv, match, capsys):
    rc = cli_main(['simulate', EXAMPLE] + argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and match in err


def test_response_core_imports_no_ros():
    code = ('import sys; import discus_ros.core.response, discus_ros.commands.simulate; '
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == 'False'


def test_float32_recovery_agrees_with_float64(station):
    w = {'docking_port': [100.0, 20.0, -50.0, 0.0, 10.0, 30.0], 'WingA/tip': [0, 0, 5, 0, 0, 0]}
    double = ResponseModel(station)
    single = ResponseModel(station, recovery_dtype=np.float32)
    assert double.recovery_dtype == np.float64
    assert all(b.matrix.dtype == np.float32 for b in single.recovery.blocks)
    a, b = ResponseSimulator(double), ResponseSimulator(single)
    for _ in range(20):
        a.step(0.05, w)
        b.step(0.05, w)
    assert np.array_equal(a.modal_state, b.modal_state)
    assert rel(b.interface_load_array(), a.interface_load_array()) < 1e-6
    pa, pb = a.pose_arrays()[0], b.pose_arrays()[0]
    rest = double.nominal_positions
    assert rel(pb - rest, pa - rest) < 1e-6
