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
from discus_ros.core.modes import assemble, solve_modes, SPREAD_LIMIT, stiffness_warnings
import numpy as np
import pytest
from response_reference import EXAMPLE
import scipy.linalg as sla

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


def accuracy(station, freqs):
    r"""
    Return the dense solver's stated relative accuracy of each frequency in ``freqs``.

    LAPACK's eigenvalues of (K, M) in the stiffness form are off by up to
    :math:`p(n)\,\epsilon\lambda_{max}` (absolute), a relative
    :math:`p(n)\,\epsilon\lambda_{max}/\lambda_i`; *p(n)* is the growth of the rounding
    of the Householder reduction with the size, at most like *n* (the LAPACK Users' Guide
    sets it to 1 in its error-bound fragments; here *n*, the DOF). Where
    :math:`\lambda_{max}/\lambda_{min}` passes ``SPREAD_LIMIT`` the dense path recomputes
    the low modes in flexibility form, so no relative error exceeds
    :math:`p(n)\,\epsilon` ``SPREAD_LIMIT`` (for spreads up to its square; the sweep's
    reach 7e15). A frequency's relative error is half its eigenvalue's. The top eigenvalue
    comes from LAPACK on the assembled matrices (accurate to rounding).
    """
    system = assemble(station)
    n = system.dof
    lam_max = sla.eigh(system.stiffness.toarray(), system.mass.toarray(), eigvals_only=True,
                       subset_by_index=[n - 1, n - 1])[0]
    lam = (2 * np.pi * np.asarray(freqs)) ** 2
    return 0.5 * n * np.finfo(float).eps * np.minimum(lam_max / lam, SPREAD_LIMIT)


@pytest.fixture(scope='module')
def sweep():
    merged = merged_reference()
    ref = solve_modes(merged, method='dense').frequencies_hz[:MODES]
    exponents = np.arange(8, 21)
    stations = [with_lab_stiffness(10.0 ** e) for e in exponents]
    freqs = np.array([solve_modes(st, method='dense', count=MODES).frequencies_hz
                      for st in stations])
    tol = np.array([accuracy(st, f) for st, f in zip(stations, freqs)])
    return exponents, freqs, ref, tol, accuracy(merged, ref)


def test_the_reference_is_the_limit_of_the_sweep(sweep):
    _, freqs, ref, _, _ = sweep
    assert freqs.shape[1] == MODES
    assert np.max(np.abs(freqs[-1] / ref - 1.0)) < 1e-9


def test_frequencies_rise_monotonically_with_the_stiffness(sweep):
    _, freqs, ref, tol, tol_ref = sweep
    # Rayleigh: a stiffer interface never lowers a frequency. Two solutions differ by their
    # rounding, at most the sum of their stated accuracies (accuracy()). Measured: every fall
    # is under 6e-4 of its allowance (the largest, 2.2e-11, from 1e11 to 1e12 N/m); a real
    # fall (without the flexibility form mode 7 falls 1.1 %, 4.354 to 4.307 Hz, from 1e19
    # to 1e20 N/m) is 4e4 times the largest allowance (2.7e-7).
    assert np.all(np.diff(freqs, axis=0) >= -(tol[1:] + tol[:-1]) * freqs[1:])
    # From below, to the two accuracies; measured: under 5e-3 of the allowance (mode 5,
    # 2.2 Hz, which the Lab interface does not move: 5e-14 of rounding).
    assert np.all(freqs <= ref * (1.0 + tol + tol_ref))
    assert np.max(ref / freqs[0] - 1.0) > 1e-3              # 1e8 is far from rigid: not vacuous


def test_within_1e6_once_a_million_times_the_other_interfaces_and_no_drift(sweep):
    exponents, freqs, ref, _, _ = sweep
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
