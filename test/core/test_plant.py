r"""
The flexible plant (issue 14): checks against independent references.

* The direct full-order solution of the assembled station,
  :math:`q = (K - \omega^2 M + i\omega C)^{-1} F`, with loads, poses,
  velocities and accelerations recovered from *q* by their definitions
  (test/response_reference.py, written without the modal core), all modes
  retained: equal to 1e-8 at frequencies between and near the modes.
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
from discus_ros.core.frames import (inertia_about_com, motion_transform, quaternion_left_matrices)
from discus_ros.core.model import load_model
from discus_ros.core.plant import (OUTPUT_KINDS, parse_input, parse_output, plant)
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


def full_order_response(ref, inputs, outputs, omegas, motion='inertial'):
    """
    Return H (F, outputs, inputs) of the full station by direct solution at each omega.

    ``motion``: 'inertial' (J_F q), 'primary' (J_F with the primary's columns removed) or
    'mean_axes' (q less its M-projection on the rigid-body motion).
    """
    st, sysm = ref.st, ref.sys
    n = ref.n
    cols = []                           # (frame, component, J_F^T e_c)
    for spec in inputs:
        frame, comps = parse_input(spec)
        jf = ref.frame_map(frame)
        cols += [(frame, c, jf[c]) for c in comps]
    fmat = np.array([c[2] for c in cols]).T                          # n x inputs
    frames = pose_frames(ref)
    b6 = np.eye(n)[:, :6]
    proj = np.linalg.solve(b6.T @ ref.m @ b6, b6.T @ ref.m)          # drift of q
    out = []
    for w in omegas:
        s = 1j * w
        q = np.linalg.solve(ref.k + s * ref.c + s * s * ref.m, fmat.astype(complex))
        rows = []
        for spec in outputs:
            kind, name, comps = parse_output(spec)
            if kind == 'load':
                if name in [m.name for m in st.modules]:
                    i = [m.name for m in st.modules].index(name)
                    m = st.modules[i]
                    qi = q[6 * i:6 * i + 6]
                    load = -m.interface.stiffness @ qi
                    if ref.cc.any() and m.interface.damping is not None:
                        load -= s * (m.interface.damping @ qi)
                else:
                    a = st.component(name)
                    sl = sysm.components[sysm.component_names.index(name)].dofs
                    qdd = s * s * q
                    load = a.mass_matrix @ (ref.mount_map(a) @ qdd) + a.participation.T @ qdd[sl]
                    for k, (frame, c, _) in enumerate(cols):
                        for nd in a.nodes:
                            if frame == f'{a.name}/{nd.name}':
                                load[:, k] -= motion_transform(np.eye(3), nd.position).T[:, c]
                rows.append(load[list(comps)])
                continue
            jf, (r, _) = frames[name]
            qm = q.copy()
            if motion == 'primary':
                qm[:6] = 0.0
            elif motion == 'mean_axes':
                qm = q - b6 @ (proj @ q)
            v = jf @ qm
            v = np.vstack([r @ v[:3], v[3:]])            # position rows in primary axes
            v = v * {'pose': 1.0, 'velocity': s, 'acceleration': s * s}[kind]
            rows.append(v[list(comps)])
        out.append(np.vstack(rows))
    return np.array(out)


def pair_errors(got, ref):
    """
    Return the largest error of an input-output pair relative to its largest response.

    Errors and responses are maxima over the frequencies. A pair with no response (below 1e-10
    of the largest of its output row: structurally zero, rounding only) must be as small.
    """
    scale = np.max(np.abs(ref), axis=0)                      # (outputs, inputs)
    err = np.max(np.abs(got - ref), axis=0)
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
    want = full_order_response(ref, INPUTS, outputs, 2 * np.pi * freqs, motion)
    assert got.shape == want.shape == (len(freqs), len(p.output_names), len(p.input_names))
    assert pair_errors(got, want) < 1e-8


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
    assert pair_errors(full.frequency_response(freqs).response, want) < 1e-8
