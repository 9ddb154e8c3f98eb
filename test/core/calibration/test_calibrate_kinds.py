"""
Calibration parameter kinds: couplings, mass, per-appendage and group frequency factors.

Every expected value is a closed form written in the test (two bodies on a
spring, the normalised-stiffness eigenvalues) or a hand-made change of the
model data, never the package's own output.
"""

import copy
import math
import os

from discus_ros.core.calibration import calibrate, targets_from_dict
from discus_ros.core.errors import CalibrationError, ModelError
from discus_ros.core.frames import rigid_mass_matrix
from discus_ros.core.model import (apply_parameters, coupling_interval, load_model,
                                   model_from_dict, resolve_parameters)
from discus_ros.core.modes import solve_modes
import numpy as np
import pytest
from repo_paths import ROOT

EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')
FE_EXAMPLE = os.path.join(ROOT, 'docs', 'fe-example', 'station_fe.yaml')
TWO_PI = 2.0 * np.pi
M1, M2 = 1200.0, 300.0
I1, I2 = (500.0, 800.0, 900.0), (40.0, 70.0, 90.0)


def two_body(k6):
    """
    Return a model: primary (M1, I1) + interface ``k6`` + child B (M2, I2).

    Both centres of mass sit at the interface point, so the relative motion has
    the reduced masses M1 M2 / (M1 + M2) and I1 I2 / (I1 + I2) per axis.
    """
    return {
        'name': 'two body',
        'modules': [
            {'name': 'A', 'mass': M1, 'center_of_mass': [1.0, 0.0, 0.0],
             'inertia': [I1[0], I1[1] + M1, I1[2] + M1, 0.0, 0.0, 0.0]},
            {'name': 'B', 'parent': 'A', 'mass': M2, 'center_of_mass': [0.0, 0.0, 0.0],
             'inertia': list(I2) + [0.0, 0.0, 0.0],
             'interface': {'position': [1.0, 0.0, 0.0], 'stiffness': k6}},
        ],
    }


def _fit(data, modes, params, pairing='order'):
    doc = {'pairing': pairing, 'modes': modes,
           'parameters': [{'name': n, 'bounds': [0.05, 20.0]} for n in params]}
    return calibrate(model_from_dict(data, 'model.yaml'), targets_from_dict(doc, 'targets'))


def test_stiffness_and_mass_factors_in_closed_form():
    # Lowest two modes: x and y translation, w^2 = k (1/m1 + 1/(s_m m2)) (s_k k for x).
    kx, ky = 1.0e5, 2.0e5
    data = two_body([kx, ky, 5.0e6, 1.0e7, 1.0e7, 1.0e7])
    f1, f2 = 2.0, 3.5
    w1, w2 = (TWO_PI * f1) ** 2, (TWO_PI * f2) ** 2
    s_m = 1.0 / (M2 * (w2 / ky - 1.0 / M1))
    s_k = w1 / (kx * (1.0 / M1 + 1.0 / (s_m * M2)))
    fit = _fit(data, [{'mode': 1, 'frequency_hz': f1}, {'mode': 2, 'frequency_hz': f2}],
               ['stiffness:B:x', 'mass:B'])
    np.testing.assert_allclose(fit.values, [s_k, s_m], rtol=1e-7)
    b = fit.station.component('B')
    assert b.mass == pytest.approx(s_m * M2, rel=1e-7)
    np.testing.assert_allclose(np.diag(b.inertia), s_m * np.array(I2), rtol=1e-7)
    k = np.array(fit.raw['modules'][1]['interface']['stiffness'])
    assert k[0] == pytest.approx(s_k * kx, rel=1e-7) and k[1] == ky


def test_off_diagonal_term_fitted_to_its_closed_form():
    # x-ry block: det([[kx - mt w^2, c], [c, kry - mr w^2]]) = 0 at the lower root, so
    # c^2 = (kx - mt w^2)(kry - mr w^2) for a target w below both uncoupled frequencies.
    kx, kry = 2.0e5, 1.0e5
    c0 = 0.2 * math.sqrt(kx * kry)
    k = np.diag([kx, 5.0e5, 5.0e5, 1.0e6, kry, 1.0e6])
    k[0, 4] = k[4, 0] = c0
    mt, mr = M1 * M2 / (M1 + M2), I1[1] * I2[1] / (I1[1] + I2[1])
    w2 = 700.0
    c = math.sqrt((kx - mt * w2) * (kry - mr * w2))
    fit = _fit(two_body(k.tolist()), [{'mode': 1, 'frequency_hz': math.sqrt(w2) / TWO_PI}],
               ['stiffness:B:x,ry'])
    assert fit.values[0] == pytest.approx(c / c0, rel=1e-7)
    fitted = np.array(fit.raw['modules'][1]['interface']['stiffness'])
    assert fitted[0, 4] == fitted[4, 0] == pytest.approx(c, rel=1e-7)
    np.testing.assert_array_equal(np.diag(fitted), np.diag(k))
    # DOF order does not matter (ry,x is x,ry).
    assert resolve_parameters(model_from_dict(two_body(k.tolist())),
                              [('stiffness:B:ry,x', None, None)])[0].sub == (0, 4)


def test_coupling_bounds_keep_k_positive_definite():
    station = load_model(EXAMPLE)
    # Arm: K[y][rz] = 1e6 with K_yy = 5e6, K_rzrz = 2e6, a 2x2 block of its own, so the
    # normalised stiffness has eigenvalues 1 -+ rho s, rho = 1e6 / sqrt(1e13).
    rho = 1.0e6 / math.sqrt(5.0e6 * 2.0e6)
    par, = resolve_parameters(station, [('stiffness:Arm:y,rz', None, None)])
    assert par.lower == 0.1
    assert par.upper == pytest.approx((1.0 - 1e-3) / rho, rel=1e-9)
    assert 'positive definite' in par.note
    k = station.component('Arm').interface.stiffness
    lo, hi = coupling_interval(k, (1, 5))
    assert lo == 0.0 and hi == pytest.approx(1.0 / rho, rel=1e-9)
    # A value beyond it is refused, naming the interval (the Monte Carlo path).
    with pytest.raises(CalibrationError, match=r"indefinite.*'stiffness:Arm:y,rz' must lie "
                                               r'in \[0, 3.16228\]'):
        apply_parameters(station.raw, station, (par,), [3.3])
    data = apply_parameters(station.raw, station, (par,), [3.1])
    assert data['modules'][2]['interface']['stiffness'][1][5] == pytest.approx(3.1e6)
    model_from_dict(data)


def test_two_couplings_of_one_interface_bounded_jointly():
    # Translations block [[1, a, 0], [a, 1, b], [0, b, 1]]: smallest eigenvalue
    # 1 - sqrt(a^2 + b^2), a = b = 0.5 s.
    k = np.diag([1.0e6] * 3 + [1.0e7] * 3)
    k[0, 1] = k[1, 0] = k[1, 2] = k[2, 1] = 0.5e6
    station = model_from_dict(two_body(k.tolist()))
    pa, pb = resolve_parameters(station, [('stiffness:B:x,y', [0.1, 5.0], None),
                                          ('stiffness:B:y,z', [0.1, 5.0], None)])
    for sa in (pa.lower, pa.upper):
        for sb in (pb.lower, pb.upper):
            assert 1.0 - 0.5 * math.hypot(sa, sb) >= 1e-3 - 1e-9
    assert 1.0 - 0.5 * math.hypot(pa.upper, pb.upper) == pytest.approx(1e-3, abs=1e-6)
    # Fitting both inside these bounds never meets an indefinite stiffness.
    fit = _fit(two_body(k.tolist()), [{'mode': 1, 'frequency_hz': 1.0},
                                      {'mode': 2, 'frequency_hz': 9.0}],
               ['stiffness:B:x,y', 'stiffness:B:y,z'])
    assert np.linalg.eigvalsh(np.array(fit.raw['modules'][1]['interface']['stiffness']))[0] > 0


def test_zero_coupling_refused():
    station = load_model(EXAMPLE)
    with pytest.raises(ModelError, match=r"K\[x\]\[ry\] of 'Lab' is 0: a scale factor "
                                         'cannot create a coupling'):
        resolve_parameters(station, [('stiffness:Lab:x,ry', None, None)])


def test_appendage_mass_scaling_keeps_cantilever_frequencies():
    station = load_model(EXAMPLE)
    s = 1.8
    par, = resolve_parameters(station, [('mass:WingA', None, None)])
    assert par.members == ('WingA',)
    scaled = model_from_dict(apply_parameters(station.raw, station, (par,), [s]))
    a0, a1 = station.component('WingA'), scaled.component('WingA')
    # Rigid mass exactly s times; participation sqrt(s); node shapes 1/sqrt(s).
    np.testing.assert_allclose(a1.mass_matrix, s * a0.mass_matrix, rtol=1e-14)
    np.testing.assert_allclose(a1.participation, math.sqrt(s) * a0.participation, rtol=1e-14)
    np.testing.assert_allclose(a1.nodes[0].shapes, a0.nodes[0].shapes / math.sqrt(s),
                               rtol=1e-14)
    np.testing.assert_array_equal(a1.frequencies_hz, a0.frequencies_hz)
    np.testing.assert_array_equal(a1.modal_masses, a0.modal_masses)
    residual = a0.mass_matrix - a0.participation.T @ a0.participation
    np.testing.assert_allclose(a1.mass_matrix - a1.participation.T @ a1.participation,
                               s * residual, atol=1e-10 * np.abs(residual).max())
    assert scaled.total_mass == pytest.approx(station.total_mass + (s - 1.0) * 100.0)
    assert scaled.component('WingB').mass == 100.0
    # Clamped: on a base 1e9 times heavier the system modes are the cantilever modes, for
    # the wing as given and scaled alike.
    for model in (station, scaled):
        data = copy.deepcopy(model.raw)
        data['modules'] = [dict(data['modules'][0], mass=2.0e13,
                                inertia=[4.0e13, 1.8e14, 1.8e14, 0.0, 0.0, 0.0])]
        data['appendages'] = data['appendages'][:1]
        data.pop('load_points')
        f = solve_modes(model_from_dict(data)).frequencies_hz
        np.testing.assert_allclose(f, [0.5, 1.6, 2.2], rtol=1e-7)


def test_beam_and_module_mass_scaling():
    data = load_model(EXAMPLE).raw_copy()
    data['appendages'][1] = {
        'name': 'Boom', 'group': 'Boom', 'parent': 'Core',
        'mount': {'position': [0.0, -3.0, 0.0], 'rpy': [0.0, 0.0, -1.5707963267948966]},
        'beam': {'length': 10.0, 'mass_per_length': 10.0, 'EI_out_of_plane': 2.0e5,
                 'GJ': 3.0e4, 'mass_moments_per_length': [0.3, 0.01], 'tip_mass': 5.0,
                 'mode_count': 3}}
    station = model_from_dict(data)
    s = 0.7
    pars = resolve_parameters(station, [('mass:Boom', None, None), ('mass:Lab', None, None)])
    scaled = model_from_dict(apply_parameters(station.raw, station, pars, [s, s]))
    b0, b1 = station.component('Boom'), scaled.component('Boom')
    assert b0.mass == pytest.approx(105.0)
    np.testing.assert_allclose(b1.mass_matrix, s * b0.mass_matrix, rtol=1e-12)
    np.testing.assert_allclose(b1.frequencies_hz, b0.frequencies_hz, rtol=1e-8)
    np.testing.assert_allclose(np.abs(b1.participation), math.sqrt(s) * np.abs(b0.participation),
                               rtol=1e-8, atol=1e-9)
    lab0, lab1 = station.component('Lab'), scaled.component('Lab')
    assert lab1.mass == pytest.approx(s * lab0.mass)
    np.testing.assert_array_equal(lab1.center_of_mass, lab0.center_of_mass)
    np.testing.assert_allclose(rigid_mass_matrix(lab1.mass, lab1.center_of_mass, lab1.inertia),
                               s * rigid_mass_matrix(lab0.mass, lab0.center_of_mass,
                                                     lab0.inertia), rtol=1e-14)


def test_group_and_per_appendage_factors():
    station = load_model(EXAMPLE)
    group, one = resolve_parameters(station, [('frequency:Solar Wing:1', None, None),
                                              ('frequency:WingB:1', None, None)])
    assert group.members == ('WingA', 'WingB') and one.members == ('WingB',)
    data = apply_parameters(station.raw, station, (group, one), [1.1, 1.2])
    f = [a['modes']['frequencies_hz'][0] for a in data['appendages']]
    assert f == [pytest.approx(0.55), pytest.approx(0.5 * 1.1 * 1.2)]
    mass, = resolve_parameters(station, [('mass:Solar Wing', None, None)])
    assert mass.members == ('WingA', 'WingB')
    # A name that is one appendage's and the group of another is ambiguous.
    raw = station.raw_copy()
    raw['appendages'][1]['group'] = 'WingA'
    with pytest.raises(ModelError, match='ambiguous'):
        resolve_parameters(model_from_dict(raw), [('frequency:WingA', None, None)])


def test_vehicle_interface_and_mass():
    data = two_body([1.0e5] * 6)
    data['vehicles'] = [dict(copy.deepcopy(data['modules'][1]), name='V')]
    station = model_from_dict(data)
    pars = resolve_parameters(station, [('stiffness:V:z', None, None), ('mass:V', None, None)])
    out = apply_parameters(station.raw, station, pars, [2.0, 3.0])
    assert out['vehicles'][0]['interface']['stiffness'][2] == pytest.approx(2.0e5)
    assert out['vehicles'][0]['mass'] == pytest.approx(3.0 * M2)
    assert out['modules'][1] == data['modules'][1]


def test_fe_appendage_frequency_and_mass():
    station = load_model(FE_EXAMPLE)
    a0 = station.component('boom_a')
    pars = resolve_parameters(station, [('frequency:boom_a:2', None, None),
                                        ('mass:boom_a', None, None)])
    scaled = model_from_dict(apply_parameters(station.raw, station, pars, [1.1, 2.0]),
                             FE_EXAMPLE)
    a1 = scaled.component('boom_a')
    expected = a0.frequencies_hz.copy()
    expected[1] *= 1.1
    np.testing.assert_allclose(a1.frequencies_hz, expected, rtol=1e-12)
    np.testing.assert_allclose(a1.mass_matrix, 2.0 * a0.mass_matrix, rtol=1e-12)
    np.testing.assert_allclose(a1.participation, math.sqrt(2.0) * a0.participation,
                               rtol=1e-12)
