r"""
The flexible plant (issue 14): checks against independent references.

* The direct full-order solution of the assembled station,
  :math:`q = (K - \omega^2 M + i\omega C)^{-1} F`, with loads, poses,
  velocities and accelerations recovered from *q* by their definitions
  (test/response_reference.py, written without the modal core), all modes
  retained: equal to rounding (a bound derived per pair from the conditioning of
  the solve and LAPACK's eigen-solution error) at frequencies between and near
  the modes.
* Truncated plants: with the static correction in *D* the low-frequency loads
  are the full-order ones; without it they are not.
* Time domain: the plant's step response (scipy.signal, python-control)
  against ``discus simulate``; the discrete plant against the integrator step
  by step; python-control's own zero-order hold against ``discretise``.
* Closed forms at low frequency: a force at a module gives the rigid-body
  acceleration times the outboard masses in every interface; a torque at the
  primary gives the rigid-body attitude :math:`-I_c^{-1}\tau/\omega^2`.
"""

import json
import os
import subprocess
import sys

from discus_ros.core.errors import InputError
from discus_ros.core.frames import inertia_about_com, motion_transform, quaternion_left_matrices
from discus_ros.core.model import load_model
from discus_ros.core.plant import OUTPUT_KINDS, parse_input, parse_output, plant
from discus_ros.core.response import ResponseModel, ResponseSimulator
import numpy as np
import pytest
from repo_paths import ROOT
from response_reference import (damped_pin_station, EXAMPLE, nominal_poses, Reference, rel,
                                rigid_mass_about, subtree)
import scipy.signal

ZETA = 0.02
INPUTS = ['Core', 'WingA/tip', 'docking_port', 'Arm:fx,mz']
POSE_FRAMES = ['Core', 'Lab', 'Arm', 'WingA', 'WingA/tip']


@pytest.fixture(scope='module')
def station():
    return load_model(EXAMPLE)


def all_outputs(st):
    """Return every load and the pose, velocity and acceleration of POSE_FRAMES."""
    out = [f'load:{c}' for c in [m.name for m in st.modules[1:]] + [a.name for a in st.appendages]]
    for kind in ('pose', 'velocity', 'acceleration'):
        out += [f'{kind}:{f}' for f in POSE_FRAMES]
    return out


# ---------------------------------------------------------------------------- full-order reference

def pose_frames(ref):
    """Return {frame: (J_F, (R, p))} of the pose frames, from the reference's own maps."""
    st = ref.st
    out = {m.name: (ref.g[m.name], ref.poses[m.name]) for m in st.modules}
    for a in st.appendages:
        out[a.name] = (ref.mount_map(a), ref.poses[a.name])
        ra, pa = ref.poses[a.name]
        for nd in a.nodes:
            out[f'{a.name}/{nd.name}'] = (ref.node_map(a.name, nd.name),
                                          (ra, pa + ra @ nd.position))
    return out


def output_maps(ref, cols, outputs, s, motion, frames):
    """
    Return (C, D): the outputs at s = i omega are C q + D u for the full-order state q.

    ``cols`` are the input columns (frame, component, J_F^T e_c); ``motion`` as for
    :func:`full_order_response`. Every output is linear in q: loads from the interface
    deflections (module) or the appendage's momentum rate less the wrenches at its nodes
    (the only feedthrough), poses from the frame maps.
    """
    st, sysm = ref.st, ref.sys
    n = ref.n
    eye = np.eye(n, dtype=complex)
    b6 = eye[:, :6]
    proj = np.linalg.solve(b6.T @ ref.m @ b6, b6.T @ ref.m)          # drift of q
    crows, drows = [], []
    for spec in outputs:
        kind, name, comps = parse_output(spec)
        d = np.zeros((6, len(cols)), dtype=complex)
        if kind == 'load':
            if name in [m.name for m in st.modules]:
                i = [m.name for m in st.modules].index(name)
                m = st.modules[i]
                c = np.zeros((6, n), dtype=complex)
                c[:, 6 * i:6 * i + 6] = -m.interface.stiffness
                if ref.cc.any() and m.interface.damping is not None:
                    c[:, 6 * i:6 * i + 6] -= s * m.interface.damping
            else:
                a = st.component(name)
                sl = sysm.components[sysm.component_names.index(name)].dofs
                qdd = s * s * eye
                c = a.mass_matrix @ (ref.mount_map(a) @ qdd) + a.participation.T @ qdd[sl]
                for k, (frame, comp, _) in enumerate(cols):
                    for nd in a.nodes:
                        if frame == f'{a.name}/{nd.name}':
                            d[:, k] -= motion_transform(np.eye(3), nd.position).T[:, comp]
        else:
            jf, (r, _) = frames[name]
            qm = eye
            if motion == 'primary':
                qm = eye.copy()
                qm[:6] = 0.0
            elif motion == 'mean_axes':
                qm = eye - b6 @ proj
            v = jf @ qm
            c = np.vstack([r @ v[:3], v[3:]])            # position rows in primary axes
            c = c * {'pose': 1.0, 'velocity': s, 'acceleration': s * s}[kind]
        crows.append(c[list(comps)])
        drows.append(d[list(comps)])
    return np.vstack(crows), np.vstack(drows)


def full_order_response(ref, inputs, outputs, omegas, motion='inertial', bound=False):
    r"""
    Return H (F, outputs, inputs) of the full station by direct solution at each omega.

    ``motion``: 'inertial' (J_F q), 'primary' (J_F with the primary's columns removed) or
    'mean_axes' (q less its M-projection on the rigid-body motion). With ``bound``, return
    (H, E): E (F, outputs, inputs) bounds the rounding error of H here and of a modal
    solution from LAPACK's modes, to first order (:math:`A = K + i\omega C - \omega^2 M`,
    :math:`H_{ij} = c_i^T A^{-1} b_j + d_{ij}`, perturbations :math:`\delta H_{ij} =
    -c_i^T A^{-1}\,\delta A\,A^{-1} b_j`):

    * this direct solve is backward stable (LU with partial pivoting): the solution for
      :math:`A + \delta A`, :math:`\|\delta A\|_2 \lesssim \epsilon\,\|A\|_2 \le \epsilon
      (\|K\| + \omega\|C\| + \omega^2\|M\|)`, so :math:`|\delta H_{ij}| \lesssim
      \epsilon\,\|A\|\,\|A^{-T} c_i\|\,\|A^{-1} b_j\|`;
    * LAPACK's (K, M) modes are exact for the M-orthonormal problem
      :math:`L^{-1} K L^{-T}` (:math:`M = L L^T`) perturbed by up to
      :math:`\epsilon\,\|K\|\,\|M^{-1}\|` (the LAPACK Users' Guide, generalized symmetric
      definite eigenproblem; with the diagonal scaling :math:`D = \mathrm{diag}(M)^{-1/2}`
      it gives for a mass diagonal spanning decades, here 1 to 1e6: *DKD*, *DMD*), a
      perturbation seen through :math:`L^T A^{-1}`: :math:`|\delta H_{ij}| \lesssim
      \epsilon\,\|DKD\|\,\|(DMD)^{-1}\|\,\|A^{-T} c_i\|_M\,\|A^{-1} b_j\|_M`
      (:math:`\|x\|_M^2 = x^H M x`). The damping is built from the modes, so it follows.

    E is the sum of the two (the modal sum's own rounding, N times epsilon times the sum of
    the N modal terms' magnitudes, is under 1e-2 of it here).
    """
    cols = []                           # (frame, component, J_F^T e_c)
    for spec in inputs:
        frame, comps = parse_input(spec)
        jf = ref.frame_map(frame)
        cols += [(frame, c, jf[c]) for c in comps]
    fmat = np.array([c[2] for c in cols]).T.astype(complex)          # n x inputs
    frames = pose_frames(ref)
    eps = np.finfo(float).eps
    norms = [np.linalg.norm(x, 2) for x in (ref.k, ref.c, ref.m)]
    dsc = 1.0 / np.sqrt(np.diag(ref.m))
    lapack = (np.linalg.norm(dsc[:, None] * ref.k * dsc, 2)
              * np.linalg.norm(np.linalg.inv(dsc[:, None] * ref.m * dsc), 2))
    chol = np.linalg.cholesky(ref.m)
    out, err = [], []
    for w in omegas:
        s = 1j * w
        a = ref.k + s * ref.c + s * s * ref.m
        cmat, dmat = output_maps(ref, cols, outputs, s, motion, frames)
        q = np.linalg.solve(a, fmat)
        out.append(cmat @ q + dmat)
        if bound:
            y = np.linalg.solve(a.T, cmat.T)                         # A^-T c_i
            direct = (norms[0] + w * norms[1] + w * w * norms[2]) * np.outer(
                np.linalg.norm(y, axis=0), np.linalg.norm(q, axis=0))
            modal = lapack * np.outer(np.linalg.norm(chol.T @ y, axis=0),
                                      np.linalg.norm(chol.T @ q, axis=0))
            err.append(eps * (direct + modal))
    return (np.array(out), np.array(err)) if bound else np.array(out)


def pair_errors(got, ref, bound=None):
    """
    Return the largest error of an input-output pair relative to its largest response.

    Errors and responses are maxima over the frequencies. A pair with no response (below 1e-10
    of the largest of its output row: structurally zero, rounding only) must be as small.
    With ``bound`` (the rounding bound E of :func:`full_order_response`), return the largest
    ratio of a pair's error to its bound instead (maxima over the frequencies), over every
    pair (a pair bound to 0, an output that does not depend on the state, must be exact).
    """
    err = np.max(np.abs(got - ref), axis=0)
    if bound is not None:
        b = np.max(bound, axis=0)
        assert np.all(err[b == 0.0] == 0.0)
        return float(np.max(err[b > 0.0] / b[b > 0.0]))
    scale = np.max(np.abs(ref), axis=0)                      # (outputs, inputs)
    row = np.max(scale, axis=1, keepdims=True)
    live = scale > 1e-10 * row
    assert np.all((err <= 1e-10 * row + 1e-300)[~live])
    return float(np.max(err[live] / scale[live]))


def probe_frequencies(p):
    """Return frequencies (Hz) between and near the elastic modes, below and above them."""
    f = p.frequencies_hz[p.frequencies_hz > 0]
    near = np.concatenate([f * (1 - 2e-3), f, f * (1 + 2e-3)])
    between = 0.5 * (f[1:] + f[:-1])
    return np.sort(np.concatenate([[0.05 * f[0], 0.3 * f[0]], near, between, [2.0 * f[-1]]]))


@pytest.mark.parametrize('case', ['example', 'dampers-and-pin'])
@pytest.mark.parametrize('reference_frame', ['primary', 'mean_axes'])
@pytest.mark.parametrize('rigid_body', [True, False], ids=['rigid', 'flex-only'])
def test_frequency_response_equals_full_order_solution(station, case, reference_frame,
                                                       rigid_body):
    st = station if case == 'example' else damped_pin_station()
    component = case != 'example'
    outputs = all_outputs(st)
    p = plant(st, INPUTS, outputs, damping_ratio=ZETA, component_damping=component,
              rigid_body=rigid_body, pose_reference=reference_frame)
    assert p.mode_count == st.dof - (0 if rigid_body else 6)
    ref = Reference(st, ZETA, component=component)
    freqs = probe_frequencies(p)
    got = p.frequency_response(freqs).response
    motion = 'inertial' if rigid_body else reference_frame
    want, bound = full_order_response(ref, INPUTS, outputs, 2 * np.pi * freqs, motion,
                                      bound=True)
    assert got.shape == want.shape == (len(freqs), len(p.output_names), len(p.input_names))
    # Equal to rounding: every pair's error (its maximum over the frequencies) within its
    # rounding bound (full_order_response: the conditioning of this solve and LAPACK's
    # eigen-solution error, seen through the pair's response). Measured: at most 0.083 of
    # it (flex-only, primary axes, acceleration:Arm.alpha_y from Core.my). The largest
    # relative errors, 1.1e-8 and 5.1e-8 of the pair's response (load:Arm.mx from
    # WingA/tip.fz), are on a weakly coupled pair whose bound is 2e-5 and 2e-4 of it.
    assert pair_errors(got, want, bound) < 1.0


# ---------------------------------------------------------------------------- truncation

def row_errors(got, ref):
    """Return the largest error relative to the largest response of its output row."""
    row = np.max(np.abs(ref), axis=(0, 2))
    return float(np.max(np.max(np.abs(got - ref), axis=(0, 2)) / row))


def test_static_correction_gives_the_low_frequency_loads_of_the_full_model(station):
    loads = [f'load:{c}' for c in ('Lab', 'Arm', 'WingA', 'WingB')]
    ref = Reference(station, ZETA, component=False)
    full = plant(station, INPUTS, loads, damping_ratio=ZETA, component_damping=False)
    f1 = full.frequencies_hz[6]
    freqs = np.array([1e-3, 3e-3, 1e-2]) * f1
    want = full_order_response(ref, INPUTS, loads, 2 * np.pi * freqs)
    errors = {}
    for correction in (True, False):
        p = plant(station, INPUTS, loads, max_modes=3, damping_ratio=ZETA,
                  component_damping=False, residual_correction=correction)
        assert p.mode_count == 6 + 3
        errors[correction] = row_errors(p.frequency_response(freqs).response, want)
    # Mode acceleration: exact at 0 Hz, off by the truncated modes' damping forces
    # (~ 2 zeta f / f_k) and inertia (~ (f / f_k)^2).
    assert errors[True] < 1e-3
    # Mode displacement: the static part of 15 truncated modes is missing.
    assert errors[False] > 0.1
    # The full plant: to rounding (the bound of full_order_response; measured 1e-6 of it).
    want, bound = full_order_response(ref, INPUTS, loads, 2 * np.pi * freqs, bound=True)
    assert pair_errors(full.frequency_response(freqs).response, want, bound) < 1.0


# ---------------------------------------------------------------------------- time domain

def rotation_vector(nominal, quaternion):
    """Return theta (..., 3) with quaternion = nominal * q(theta) (the inverse of the pose map)."""
    x, y, z, w = np.moveaxis(np.asarray(nominal, dtype=float), -1, 0)
    conj = np.stack([-x, -y, -z, w], axis=-1)
    rel_q = (quaternion_left_matrices(conj.reshape(-1, 4))
             @ np.asarray(quaternion).reshape(-1, 4, 1))[..., 0]
    rel_q *= np.sign(rel_q[:, 3:])
    v = rel_q[:, :3]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, rel_q[:, 3])
    return v * np.where(s > 0, angle / np.maximum(s, 1e-300), 2.0)[:, None]


def small_motions(model, positions, quaternions):
    """Return (P, 6) small motions of the pose frames from positions and quaternions."""
    return np.hstack([positions - model.nominal_positions,
                      rotation_vector(model.nominal_quaternions, quaternions)])


def test_step_response_equals_discus_simulate(station, capsys):
    from discus_ros.cli import main as cli_main
    wrench = [120.0, -40.0, 60.0, 15.0, -25.0, 30.0]
    duration = 3.0
    argv = ['simulate', EXAMPLE, '--wrench', 'docking_port=' + ','.join(map(str, wrench)),
            '--duration', str(duration), '--dt', '0.01', '--damping', '0.02', '--json']
    assert cli_main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    model = ResponseModel(station, damping_ratio=0.02)
    children, frames = model.interface_names, model.pose_names
    loads = [f'load:{c}' for c in children]
    poses = [f'pose:{f}' for f in frames]
    times = np.linspace(0.0, duration, 301)
    u = np.tile(wrench, (len(times), 1))
    want_loads = np.array([doc['interface_loads'][c]['force'] + doc['interface_loads'][c]['torque']
                           for c in children])
    pos = np.array([doc['poses'][f]['position'] for f in frames])
    quat = np.array([doc['poses'][f]['orientation'] for f in frames])
    relative = small_motions(model, pos, quat)                      # relative to the primary
    rigid = np.concatenate([doc['rigid_body']['position'], rotation_vector(
        [0, 0, 0, 1], doc['rigid_body']['orientation'])[0]])        # the primary's motion
    # Inertial small motion: the pose composed (to first order) with the primary's motion.
    inertial = relative.copy()
    inertial[:, :3] += rigid[:3] + np.cross(rigid[3:], model.nominal_positions)
    inertial[:, 3:] += np.einsum('pji,j->pi', model.nominal_rotations, rigid[3:])
    for rigid_body, want_poses in ((True, inertial), (False, relative)):
        p = plant(station, ['docking_port'], loads + poses, damping_ratio=0.02,
                  rigid_body=rigid_body)
        _, y, _ = scipy.signal.lsim((p.A, p.B, p.C, p.D), u, times)
        got = y[-1]
        n = 6 * len(children)
        assert rel(got[:n].reshape(-1, 6), want_loads) < 1e-8
        assert rel(got[n:].reshape(-1, 6), want_poses) < 1e-8
        import control      # the control extra: installed by the test command
        resp = control.forced_response(p.to_control(), times, u.T)
        assert rel(resp.outputs[:, -1], got) < 1e-9


def test_discrete_plant_equals_the_integrator_step_by_step(station):
    model = ResponseModel(station, damping_ratio=0.01, max_modes=8, recovery_dtype=np.float64)
    children = model.interface_names
    outputs = [f'load:{c}' for c in children] + [f'pose:{f}' for f in model.pose_names]
    dt = 0.02
    flex = plant(model, ['Core', 'WingA/tip'], outputs, rigid_body=False, dt=dt)
    full = plant(model, ['Core', 'WingA/tip'], outputs[:len(children)], dt=dt)
    assert flex.dt == full.dt == dt
    sim = ResponseSimulator(model)
    rng = np.random.default_rng(5)
    x_flex = np.zeros(flex.A.shape[0])
    x_full = np.zeros(full.A.shape[0])
    n0, k = model.rigid_body_modes, model.mode_count
    worst = 0.0
    for _ in range(200):
        u = rng.normal(size=12) * np.array([100, 100, 100, 50, 50, 50, 5, 5, 5, 1, 1, 1])
        sim.step(dt, {'Core': u[:6], 'WingA/tip': u[6:]})
        x_flex = flex.A @ x_flex + flex.B @ u
        x_full = full.A @ x_full + full.B @ u
        # The simulator's outputs after a step are those with the step's wrench still held.
        z = flex.C @ x_flex + flex.D @ u
        loads = sim.interface_load_array()
        relative = small_motions(model, *sim.pose_arrays())
        s = sim.modal_state
        y_modal = np.concatenate([s[:n0], s[2 * n0:2 * n0 + k]])
        v_modal = np.concatenate([s[n0:2 * n0], s[2 * n0 + k:]])
        assert rel(x_full[0::2], y_modal) < 1e-11
        assert rel(x_full[1::2], v_modal) < 1e-11
        assert rel(x_flex[0::2], y_modal[6:]) < 1e-11
        n = 6 * len(children)
        worst = max(worst, rel(z[:n].reshape(-1, 6), loads),
                    rel(full.C @ x_full + full.D @ u, loads.ravel()),
                    rel(z[n:].reshape(-1, 6), relative))
    assert worst < 1e-10


def test_discretise_equals_python_control_zero_order_hold(station):
    import control          # the control extra: installed by the test command
    p = plant(station, INPUTS, ['load:Lab', 'pose:WingA/tip'], damping_ratio=0.01)
    for dt in (0.001, 0.05, 1.0):
        mine = p.discretise(dt)
        theirs = control.c2d(p.to_control(), dt, method='zoh')
        assert rel(mine.A, theirs.A) < 1e-11
        assert rel(mine.B, theirs.B) < 1e-11
        assert np.array_equal(mine.C, theirs.C) and np.array_equal(mine.D, theirs.D)
    # The discrete frequency response against python-control's.
    d = p.discretise(0.05)
    freqs = np.array([0.01, 0.2, 0.5, 1.6, 4.0])
    ours = d.frequency_response(freqs).response
    resp = control.frequency_response(d.to_control(), 2 * np.pi * freqs)
    theirs = np.moveaxis(resp.complex.reshape(len(d.output_names), len(d.input_names), -1),
                         -1, 0)
    assert rel(ours, theirs) < 1e-9


def test_to_control_names_and_frequency_response(station):
    import control          # the control extra: installed by the test command
    p = plant(station, ['Core:mx,my', 'WingA/tip:fz'], ['load:Lab:fx,mz', 'velocity:Arm:wx'],
              max_modes=4)
    sys_c = p.to_control()
    assert isinstance(sys_c, control.StateSpace) and sys_c.isctime()
    assert sys_c.input_labels == ['Core_mx', 'Core_my', 'WingA/tip_fz']
    assert sys_c.output_labels == ['load:Lab_fx', 'load:Lab_mz', 'velocity:Arm_wx']
    assert sys_c.state_labels[:2] == ['q_rigid1', 'qd_rigid1']
    assert sys_c.state_labels[12:] == ['q1', 'qd1', 'q2', 'qd2', 'q3', 'qd3', 'q4', 'qd4']
    freqs = np.array([0.02, 0.5, 0.52, 3.0])
    resp = control.frequency_response(sys_c, 2 * np.pi * freqs)
    theirs = np.moveaxis(resp.complex.reshape(3, 3, -1), -1, 0)
    assert rel(p.frequency_response(freqs).response, theirs) < 1e-9


# ---------------------------------------------------------------------------- closed forms

def station_inertia(st):
    """Return (mass, centre of mass, inertia about it) of the whole station, primary axes."""
    bodies = {c.name for c in st.modules + st.appendages}
    m6 = rigid_mass_about(st, (np.eye(3), np.zeros(3)), bodies)
    mass = m6[0, 0]
    com = np.array([m6[5, 1], m6[3, 2], m6[4, 0]]) / mass          # M6[3:, :3] = m [c]x
    return mass, com, inertia_about_com(mass, com, m6[3:, 3:])


def test_low_frequency_loads_are_the_outboard_inertial_loads(station):
    # A force at a module (Lab, off the centre of mass): at low frequency the station moves as
    # a rigid body, a0 = M6^-1 T^T w about the primary origin, and every interface carries the
    # inertia of what is outboard of it, M6_sub (T_child a0), less the force itself where it
    # acts outboard (on the Lab's own interface).
    poses = nominal_poses(station)
    bodies = {c.name for c in station.modules + station.appendages}
    m6 = rigid_mass_about(station, (np.eye(3), np.zeros(3)), bodies)
    children = [m.name for m in station.modules[1:]] + [a.name for a in station.appendages]
    w = np.array([300.0, -120.0, 80.0, 0.0, 0.0, 0.0])
    r_lab, p_lab = poses['Lab']
    a0 = np.linalg.solve(m6, motion_transform(r_lab, p_lab).T @ w)
    expected = []
    for c in children:
        r, p = poses[c]
        load = rigid_mass_about(station, (r, p), subtree(station, c)) @ (motion_transform(r, p)
                                                                         @ a0)
        if 'Lab' in subtree(station, c):
            load -= motion_transform(r.T @ r_lab, r.T @ (p_lab - p)).T @ w
        expected.append(load)
    expected = np.concatenate(expected)
    f = 1e-5 * 0.5                    # Hz, 1e-5 of the first mode
    for max_modes in (None, 3):
        for rigid_body in (True, False):
            p = plant(station, ['Lab:fx,fy,fz'], [f'load:{c}' for c in children],
                      max_modes=max_modes, rigid_body=rigid_body)
            got = p.frequency_response([f]).response[0] @ w[:3]
            assert rel(got, expected) < 1e-7, (max_modes, rigid_body)
            # At 0 Hz itself the flex-only plant is finite: D carries the rigid-body inertia.
            if not rigid_body:
                assert rel(p.frequency_response([0.0]).response[0] @ w[:3], expected) < 1e-8


def test_low_frequency_attitude_is_the_rigid_body_attitude(station):
    # A torque at the primary: alpha = I_c^-1 tau about the centre of mass, so every frame
    # turns by -alpha / omega^2 (its own axes) and its origin moves by -(alpha x (p - c)) / w^2.
    mass, com, inertia = station_inertia(station)
    tau = np.array([20.0, -50.0, 35.0])
    alpha = np.linalg.solve(inertia, tau)
    poses = nominal_poses(station)
    frames = ['Core', 'Lab', 'Arm', 'WingA']
    p = plant(station, ['Core:mx,my,mz'], [f'pose:{f}' for f in frames])
    flex = plant(station, ['Core:mx,my,mz'], [f'pose:{f}' for f in frames], rigid_body=False)
    for f in (1e-4, 1e-3):
        w = 2 * np.pi * f
        got = (p.frequency_response([f]).response[0] @ tau).reshape(-1, 6)
        for frame, g in zip(frames, got):
            r, pos = poses[frame]
            want = -np.concatenate([np.cross(alpha, pos - com), r.T @ alpha]) / w ** 2
            assert rel(g.real, want) < 1e-6 and np.max(np.abs(g.imag)) < 1e-6 * np.max(
                np.abs(want)), frame
        # Flex-only: the relative poses tend to the static (inertia-relief) deformation.
        low = flex.frequency_response([f, f / 10]).response @ tau
        assert rel(low[0], low[1]) < 1e-4           # the damping term falls as f
        assert np.max(np.abs(low[0])) < 1e-6 * np.max(np.abs(got))


# ---------------------------------------------------------------------------- signals, errors

def test_names_and_modal_form(station):
    outputs = ['load:Lab', 'pose:Arm:rx,ry', 'velocity:WingA/tip:vz',
               'acceleration:Lab:ax,alpha_z']
    p = plant(station, ['Core', 'WingA/tip:fz'], outputs, max_modes=5, damping_ratio=0.03,
              component_damping=False)
    assert p.input_names == ('Core.fx', 'Core.fy', 'Core.fz', 'Core.mx', 'Core.my', 'Core.mz',
                             'WingA/tip.fz')
    assert p.output_names == ('load:Lab.fx', 'load:Lab.fy', 'load:Lab.fz', 'load:Lab.mx',
                              'load:Lab.my', 'load:Lab.mz', 'pose:Arm.rx', 'pose:Arm.ry',
                              'velocity:WingA/tip.vz', 'acceleration:Lab.ax',
                              'acceleration:Lab.alpha_z')
    assert p.state_names[:2] == ('q_rigid1', 'qd_rigid1')
    assert p.state_names[12:14] == ('q1', 'qd1') and len(p.state_names) == 2 * (6 + 5)
    assert p.mode_names[6] == 'mode1'
    assert p.mode_descriptions[6].startswith('mode 1, 0.5') and 'Solar Wing' in \
        p.mode_descriptions[6]
    assert np.allclose(p.damping_ratios[6:], 0.03) and np.all(p.damping_ratios[:6] == 0)
    assert np.all(p.frequencies_hz[:6] == 0) and np.all(np.diff(p.frequencies_hz[6:]) >= 0)
    # A is block diagonal per mode: [[0, 1], [-omega^2, -d]]; C is the modal maps interleaved.
    blocks = np.array([p.A[2 * m:2 * m + 2, 2 * m:2 * m + 2] for m in range(p.mode_count)])
    assert np.allclose(blocks[:, 1, 0], -p.omega_rad_s ** 2)
    assert np.count_nonzero(p.A) == np.count_nonzero(blocks)
    assert np.array_equal(p.B[1::2], p.modal_input) and not p.B[0::2].any()
    assert np.array_equal(p.C[:, 0::2], p.modal_output_displacement)
    assert np.array_equal(p.C[:, 1::2], p.modal_output_velocity)
    assert set(OUTPUT_KINDS) == {'load', 'pose', 'velocity', 'acceleration', 'internal'}
    flex = plant(station, ['Core'], ['load:Lab'], rigid_body=False)
    assert flex.rigid_body_modes == 0 and flex.state_names[:2] == ('q1', 'qd1')
    assert not flex.inertial_poses and p.inertial_poses


@pytest.mark.parametrize('inputs, outputs, options, match', [
    (['Nowhere'], ['load:Lab'], {}, 'unknown frame'),
    (['Core:fq'], ['load:Lab'], {}, "input 'Core:fq': unknown frame"),
    (['Core'], ['load:Core'], {}, 'unknown interface child'),
    (['Core'], ['pose:Nowhere'], {}, 'unknown pose frame'),
    (['Core'], ['speed:Lab'], {}, "unknown kind 'speed'"),
    (['Core'], ['Lab'], {}, 'expected KIND:NAME'),
    (['Core'], ['load:Lab:fx,fx'], {}, 'given twice'),
    (['Core', 'Core:fx'], ['load:Lab'], {}, "input 'Core.fx' given twice"),
    ([], ['load:Lab'], {}, 'no inputs'),
    (['Core'], [], {}, 'no outputs'),
    (['Core'], ['load:Lab'], {'dt': 0.0}, 'sample time'),
    (['Core'], ['load:Lab'], {'dt': float('nan')}, 'sample time'),
    (['Core'], ['load:Lab'], {'damping_ratio': -0.1}, 'damping ratio'),
    (['Core'], ['load:Lab'], {'pose_reference': 'inertial'}, 'pose reference'),
], ids=['frame', 'component', 'child', 'pose-frame', 'kind', 'no-kind', 'twice-component',
        'twice-input', 'no-inputs', 'no-outputs', 'dt-zero', 'dt-nan', 'damping',
        'reference'])
def test_bad_signals_and_options(station, inputs, outputs, options, match):
    with pytest.raises(InputError, match=match):
        plant(station, inputs, outputs, **options)


def test_model_options_are_refused_with_a_response_model(station):
    model = ResponseModel(station, max_modes=4)
    with pytest.raises(InputError, match='max_modes'):
        plant(model, ['Core'], ['load:Lab'], max_modes=3)
    assert plant(model, ['Core'], ['load:Lab']).mode_count == 6 + 4


def test_parse_specs():
    assert parse_input('WingA/tip') == ('WingA/tip', tuple(range(6)))
    assert parse_input('Core:mz,fx') == ('Core', (5, 0))
    assert parse_input(('Core', ['mx', 2])) == ('Core', (3, 2))
    assert parse_output('pose:WingA/tip:rx') == ('pose', 'WingA/tip', (3,))
    assert parse_output('acceleration:Lab:alpha_z') == ('acceleration', 'Lab', (5,))
    assert parse_output(('load', 'Lab', None)) == ('load', 'Lab', tuple(range(6)))


def test_plant_imports_no_ros():
    code = ('import sys; import discus_ros.core.plant; '
            "assert 'rclpy' not in sys.modules and 'control' not in sys.modules and "
            "'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, '-c', code], check=True, cwd=ROOT, env=dict(os.environ))
