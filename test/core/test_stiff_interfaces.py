r"""
Very stiff ("rigid") interfaces: the low frequencies converge to the rigidly joined model.

The example station's Lab interface is given a uniform stiffness *s* from 1e8 to 1e20
N/m (N m/rad). The reference is written here independently: the same station with Core
and Lab merged into one rigid module (mass properties summed by the parallel-axis
theorem about the Core origin, the Arm and the docking port re-parented on it). As *s*
grows, every frequency can only rise (Rayleigh: more stiffness, same mass) and tends to
the merged model's from below. The stiffness form of the eigenproblem loses the low
frequencies to rounding once *s* is 1e8 times the rest (the drift the issue reports: 0.553
Hz became 0.533 Hz at 1e20); the dense path recomputes them in flexibility form, so there
is no drift at the high end.
"""

import copy

from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import solve_modes, stiffness_warnings
import numpy as np
import pytest
from response_reference import EXAMPLE

MODES = 10                     # compared: every elastic mode of the merged model (12) but 2


def merged_reference():
    """Return the example with Core and Lab merged into one rigid module (Lab at x = 6 m)."""
    data = load_model(EXAMPLE).raw_copy()
    core, lab, arm = data['modules']
    offset = np.array(lab['interface']['position'])
    m_core, m_lab = core['mass'], lab['mass']
    c_core = np.array(core['center_of_mass'])
    c_lab = np.array(lab['center_of_mass']) + offset            # Lab CoM in Core axes

    def tensor(i):
        ixx, iyy, izz, ixy, ixz, iyz = i
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)

    def steiner(mass, d):
        """Return m (|d|^2 1 - d d^T): the parallel-axis term for the CoM at d."""
        return mass * (d @ d * np.eye(3) - np.outer(d, d))

    # Lab's inertia is about its frame origin (CoM at c_l there): to its CoM, then to Core's.
    c_l = np.array(lab['center_of_mass'])
    i_lab = tensor(lab['inertia']) - steiner(m_lab, c_l) + steiner(m_lab, c_lab)
    i_core = tensor(core['inertia'])
    mass = m_core + m_lab
    inertia = i_core + i_lab
    com = (m_core * c_core + m_lab * c_lab) / mass
    core = dict(core, mass=mass, center_of_mass=com.tolist(),
                inertia=[inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1],
                         inertia[0, 2], inertia[1, 2]])
    arm = copy.deepcopy(arm)
    arm['parent'] = core['name']
    arm['interface']['position'] = (offset + arm['interface']['position']).tolist()
    data['modules'] = [core, arm]
    for lp in data.get('load_points') or []:
        if lp['parent'] == lab['name']:
            lp['parent'] = core['name']
            lp['position'] = (offset + lp['position']).tolist()
    return model_from_dict(data)


def with_lab_stiffness(s):
    data = load_model(EXAMPLE).raw_copy()
    data['modules'][1]['interface']['stiffness'] = [s] * 6
    return model_from_dict(data)


@pytest.fixture(scope='module')
def sweep():
    ref = solve_modes(merged_reference(), method='dense').frequencies_hz[:MODES]
    exponents = np.arange(8, 21)
    freqs = np.array([solve_modes(with_lab_stiffness(10.0 ** e), method='dense',
                                  count=MODES).frequencies_hz for e in exponents])
    return exponents, freqs, ref


def test_the_reference_is_the_limit_of_the_sweep(sweep):
    _, freqs, ref = sweep
    assert freqs.shape[1] == MODES
    assert np.max(np.abs(freqs[-1] / ref - 1.0)) < 1e-9


def test_frequencies_rise_monotonically_with_the_stiffness(sweep):
    _, freqs, ref = sweep
    assert np.all(np.diff(freqs, axis=0) >= -1e-12 * freqs[1:])
    assert np.all(freqs <= ref * (1.0 + 1e-12))            # from below
    assert np.max(ref / freqs[0] - 1.0) > 1e-3              # 1e8 is far from rigid: not vacuous


def test_within_1e6_once_a_million_times_the_other_interfaces_and_no_drift(sweep):
    exponents, freqs, ref = sweep
    other = 5.0e6        # the largest of the model's other interface stiffnesses (Arm's)
    error = np.max(np.abs(freqs / ref - 1.0), axis=1)
    stiff = 10.0 ** exponents >= 1e6 * other
    assert stiff.any() and np.all(error[stiff] < 1e-6), error
    # No drift at the high end: from 1e16 to 1e20 the error only falls.
    high = exponents >= 16
    assert np.all(error[high] < 1e-9), error[high]


def test_the_sparse_path_warns_about_the_stiff_interface():
    warnings = stiffness_warnings(solve_modes(with_lab_stiffness(1e20), method='dense').system)
    assert warnings and all("module 'Lab'" in w for w in warnings), warnings
    dofs = {w.split('DOF ')[1].split(':')[0] for w in warnings}
    assert dofs == {'x', 'y', 'z', 'rx', 'ry', 'rz'}
    assert stiffness_warnings(solve_modes(load_model(EXAMPLE)).system) == []
