"""Beam idealisation of appendages, checked against closed forms and published benchmarks."""

import math

from discus_ros.core.errors import ModelError
from discus_ros.core.model import expand_beam, model_from_dict
from discus_ros.core.modes import solve_modes
import numpy as np
import pytest
from scipy.optimize import brentq

# Uniform cantilever (Euler-Bernoulli): roots beta_n L and effective-mass fractions of the
# bending modes about the root (shared/benchmarks.md).
ROOTS = np.array([1.875104, 4.694091, 7.854757, 10.995541])
EFFECTIVE = np.array([0.6131, 0.1883, 0.0647, 0.0331])
L, MU, EI = 10.0, 2.0, 1000.0          # m, kg/m, N m^2


def _error(fld, message):
    return ModelError(message, 'test.yaml', "appendage 'W'", fld)


def _expand(**beam):
    return expand_beam({'name': 'W', 'parent': 'P', 'mount': {'position': [0, 0, 0]},
                        'beam': beam}, _error)


def _closed_bending_hz(n):
    return ROOTS[:n] ** 2 * math.sqrt(EI / (MU * L ** 4)) / (2 * math.pi)


def test_bending_roots_and_effective_mass():
    data = _expand(length=L, mass_per_length=MU, EI_out_of_plane=EI, elements=40,
                   mode_count=4, mass_moments_per_length=[0.0, 1e-6])
    f = np.array(data['modes']['frequencies_hz'])
    np.testing.assert_allclose(f, _closed_bending_hz(4), rtol=1e-5)
    part = np.array(data['modes']['participation'])
    # Out-of-plane bending: translation z and rotation about y only.
    assert np.allclose(part[:, [0, 1, 3, 5]], 0.0)
    np.testing.assert_allclose(part[:, 2] ** 2 / (MU * L), EFFECTIVE, atol=2e-4)
    assert data['modes']['labels'] == ['Bending'] * 4
    # Moment participation of a cantilever mode: int x phi dm = sigma-dependent closed form;
    # here its sign: rotation about +y lifts -z, so int (x cross phi)_y = -int x phi_z dm.
    assert np.all(part[:, 4] * part[:, 2] < 0)


def test_in_plane_bending_uses_y_and_rz():
    data = _expand(length=L, mass_per_length=MU, EI_in_plane=EI, elements=30, mode_count=2,
                   mass_moments_per_length=[1e-6, 0.0])
    part = np.array(data['modes']['participation'])
    assert np.allclose(part[:, [0, 2, 3, 4]], 0.0)
    assert np.all(part[:, 5] * part[:, 1] > 0)
    np.testing.assert_allclose(data['modes']['frequencies_hz'], _closed_bending_hz(2), rtol=1e-5)
    assert data['modes']['labels'] == ['In-Plane Bending'] * 2


def test_rigid_properties_and_residual_mass():
    iyy = MU * L ** 3 / 3 + 0.1 * L + 5.0 * L ** 2 + 2.0
    izz = MU * L ** 3 / 3 + 0.3 * L + 5.0 * L ** 2 + 3.0
    m = MU * L + 5.0
    previous = None
    for elements in (6, 24):
        data = _expand(length=L, mass_per_length=MU, EI_out_of_plane=EI, EI_in_plane=4 * EI,
                       GJ=300.0, EA=1e6, mass_moments_per_length=[0.3, 0.1], tip_mass=5.0,
                       tip_inertia=[1.0, 2.0, 3.0], elements=elements, mode_count=6 * elements)
        assert data['mass'] == pytest.approx(m)
        np.testing.assert_allclose(data['inertia'], [0.4 * L + 1.0, iyy, izz, 0, 0, 0],
                                   atol=1e-9)
        com = (MU * L * L / 2 + 5.0 * L) / m
        np.testing.assert_allclose(data['center_of_mass'], [com, 0, 0], atol=1e-12)
        # All the modes of the clamped beam carry all the mass except the share of the
        # clamped root node: the residual is positive; axially it vanishes with refinement
        # (the section's rotary inertia leaves a finite boundary-layer residual in bending).
        part = np.array(data['modes']['participation'])
        residual = np.array([m, m, m]) - np.diag(part.T @ part)[:3]
        assert np.all(residual > 0) and residual[0] < MU * L / elements
        if previous is not None:
            assert residual[0] < 0.55 * previous
        previous = residual[0]
    # Without rotary inertia the bending residual vanishes too.
    data = _expand(length=L, mass_per_length=MU, EI_out_of_plane=EI, elements=48,
                   mass_moments_per_length=[1e-9, 1e-9], mode_count=96)
    part = np.array(data['modes']['participation'])
    assert 0 < MU * L - np.sum(part[:, 2] ** 2) < MU * L / 48


def test_torsion_and_axial_closed_forms():
    gj, ip, ea = 400.0, 0.25, 2.0e5
    data = _expand(length=L, mass_per_length=MU, GJ=gj, mass_moments_per_length=[0.2, 0.05],
                   elements=60, mode_count=3)
    n = np.arange(1, 4)
    closed = (2 * n - 1) * math.pi / 2 * math.sqrt(gj / (ip * L ** 2)) / (2 * math.pi)
    np.testing.assert_allclose(data['modes']['frequencies_hz'], closed, rtol=1e-3)
    assert data['modes']['labels'] == ['Twisting'] * 3
    # Torsion effective inertia fractions 8 / ((2n-1)^2 pi^2).
    part = np.array(data['modes']['participation'])
    np.testing.assert_allclose(part[:, 3] ** 2 / (ip * L), 8 / ((2 * n - 1) * math.pi) ** 2,
                               rtol=1e-3)
    data = _expand(length=L, mass_per_length=MU, EA=ea, mass_moments_per_length=[0.2, 0.05],
                   elements=60, mode_count=2, labels={'axial': 'Stretching'})
    closed = (2 * n[:2] - 1) * math.pi / 2 * math.sqrt(ea / (MU * L ** 2)) / (2 * math.pi)
    np.testing.assert_allclose(data['modes']['frequencies_hz'], closed, rtol=1e-3)
    assert data['modes']['labels'] == ['Stretching'] * 2


def test_tip_mass_first_frequency():
    # Cantilever with tip mass Mt: 1 + cos b cosh b + r b (cos b sinh b - sin b cosh b) = 0,
    # b = beta L, r = Mt / (mu L) (no tip rotary inertia).
    r = 0.8
    b = brentq(lambda b: 1 + math.cos(b) * math.cosh(b) + r * b * (
        math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b)), 0.5, 1.875)
    closed = b ** 2 * math.sqrt(EI / (MU * L ** 4)) / (2 * math.pi)
    data = _expand(length=L, mass_per_length=MU, EI_out_of_plane=EI, tip_mass=r * MU * L,
                   mass_moments_per_length=[0.0, 1e-6], elements=30, mode_count=1)
    assert data['modes']['frequencies_hz'][0] == pytest.approx(closed, rel=1e-5)


def test_nodes_and_frequency_scale():
    data = _expand(length=L, mass_per_length=MU, EI_out_of_plane=EI, elements=20, mode_count=2,
                   mass_moments_per_length=[0.0, 1e-6], frequency_scale=[1.0, 0.5],
                   nodes=[{'name': 'mid', 'x': L / 2}, {'name': 'tip', 'x': L}],
                   damping_ratio=0.02)
    # Mass-normalised uniform cantilever modes have |phi(L)| = 2 / sqrt(mu L).
    tip = np.array(data['nodes'][1]['shapes'])
    np.testing.assert_allclose(np.abs(tip[:, 2]), 2 / math.sqrt(MU * L), rtol=1e-4)
    assert data['nodes'][0]['position'] == [L / 2, 0.0, 0.0]
    f = data['modes']['frequencies_hz']
    assert f[1] == pytest.approx(0.5 * _closed_bending_hz(2)[1], rel=1e-5)
    assert data['modes']['damping_ratios'] == [0.02, 0.02]


def test_mode_count_per_kind_keeps_frequency_order():
    data = _expand(length=L, mass_per_length=MU, EI_out_of_plane=EI, EI_in_plane=9 * EI,
                   GJ=500.0, mass_moments_per_length=[0.2, 0.05], elements=20,
                   mode_count={'out_of_plane': 2, 'in_plane': 1, 'torsion': 1},
                   labels={'in_plane': 'Bending'})
    f = data['modes']['frequencies_hz']
    assert f == sorted(f) and len(f) == 4
    assert data['modes']['labels'].count('Bending') == 3


def test_a_round_section_gives_each_plane_its_own_modes():
    # Equal stiffness and rotary inertia in both planes: every bending frequency is double.
    # The planes do not couple, so each mode of a pair is of one plane (an eigensolver of
    # the whole beam may return any two combinations of the pair), and a count per kind
    # takes one of each.
    data = _expand(length=L, mass_per_length=MU, EI_out_of_plane=EI, EI_in_plane=EI,
                   mass_moments_per_length=[1e-6, 1e-6], elements=30,
                   mode_count={'in_plane': 3, 'out_of_plane': 3})
    f = np.array(data['modes']['frequencies_hz'])
    np.testing.assert_allclose(f, np.repeat(_closed_bending_hz(3), 2), rtol=1e-5)
    # Tie: in-plane first (axial, in-plane, out-of-plane, torsion).
    assert data['modes']['labels'] == ['In-Plane Bending', 'Bending'] * 3
    part = np.array(data['modes']['participation'])
    assert np.all(part[0::2, [0, 2, 3, 4]] == 0.0) and np.all(part[1::2, [0, 1, 3, 5]] == 0.0)
    np.testing.assert_allclose(part[0::2, 1] ** 2 / (MU * L), EFFECTIVE[:3], atol=2e-4)
    np.testing.assert_allclose(part[1::2, 2] ** 2 / (MU * L), EFFECTIVE[:3], atol=2e-4)


def _pinned_station(modes):
    # MacLean, Huynh and Quiocho (ASME IDETC 2007-35511): beam pinned at one end with a tip
    # mass. The pin is a hub module on an interface free about z; the ground is a very heavy
    # primary; only in-plane bending (about the pin axis) is flexible.
    rho, length = 2.82, 3.372
    ei = 5.974 ** 2 * rho
    stiff = 1e8
    return {
        'name': 'pinned beam',
        'modules': [
            {'name': 'Ground', 'mass': 1e6, 'center_of_mass': [0, 0, 0],
             'inertia': [1e6, 1e6, 1e6, 0, 0, 0]},
            {'name': 'Hub', 'parent': 'Ground', 'mass': 0.1, 'center_of_mass': [0, 0, 0],
             'inertia': [1e-3, 1e-3, 1e-3, 0, 0, 0],
             'interface': {'position': [0, 0, 0],
                           'stiffness': [stiff, stiff, stiff, stiff, stiff, 0.0]}},
        ],
        'appendages': [{
            'name': 'Beam', 'parent': 'Hub', 'mount': {'position': [0, 0, 0]},
            'beam': {'length': length, 'mass_per_length': rho, 'EI_in_plane': ei,
                     'tip_mass': 5.18 * rho * length, 'mass_moments_per_length': [1e-9, 1e-9],
                     'elements': 40, 'mode_count': modes}}],
    }


def test_pinned_beam_with_tip_mass_benchmark():
    result = solve_modes(model_from_dict(_pinned_station(12)))
    assert result.rigid_body_modes == 7          # free ground + the pin
    omega = 2 * math.pi * result.frequencies_hz[:4]
    np.testing.assert_allclose(omega, [5.28, 20.9, 46.7, 83.4], rtol=0.01)
    # Fewer cantilever modes: Rayleigh-Ritz, so every frequency can only go up.
    coarse = solve_modes(model_from_dict(_pinned_station(5)))
    assert np.all(coarse.frequencies_hz[:4] >= result.frequencies_hz[:4] * (1 - 1e-9))


@pytest.mark.parametrize('beam, fld, match', [
    ({'length': None}, 'beam.length', 'missing'),
    ({'length': -1.0}, 'beam.length', 'must be > 0'),
    ({'mass_per_length': 'heavy'}, 'beam.mass_per_length', 'expected a number'),
    ({'EI_out_of_plane': float('nan')}, 'beam.EI_out_of_plane', 'finite'),
    ({'EI_out_of_plane': None}, 'beam', 'at least one'),
    ({'elements': 0}, 'beam.elements', 'whole number'),
    ({'mode_count': 500}, 'beam.mode_count', 'the beam has'),
    ({'mode_count': None}, 'beam.mode_count', 'missing'),
    ({'mode_count': {'torsion': 1}}, 'beam.mode_count.torsion', 'rigid'),
    ({'mode_count': {'twist': 1}}, 'beam.mode_count.twist', 'unknown key'),
    ({'max_frequency_hz': 1e-6}, 'beam.max_frequency_hz', 'no cantilever mode'),
    ({'mass_moments_per_length': [0.0, 0.0]}, 'beam.mass_moments_per_length', 'no inertia'),
    ({'mass_moments_per_length': [1.0]}, 'beam.mass_moments_per_length', '2 numbers'),
    ({'GJ': 1.0, 'mass_moments_per_length': [0.0, 0.0], 'tip_inertia': [1, 1, 1]},
     'beam.mass_moments_per_length', 'polar'),
    ({'tip_mass': -1.0}, 'beam.tip_mass', '>= 0'),
    ({'tip_inertia': [1.0, -1.0, 0.0]}, 'beam.tip_inertia[1]', '>= 0'),
    ({'frequency_scale': [1.0, 2.0]}, 'beam.frequency_scale', 'one per retained'),
    ({'frequency_scale': 0.0}, 'beam.frequency_scale', '> 0'),
    ({'labels': {'torsion': ''}}, 'beam.labels.torsion', 'non-empty'),
    ({'nodes': [{'name': 'far', 'x': 11.0}]}, 'beam.nodes[0].x', 'beyond'),
    ({'damping_ratio': -0.1}, 'beam.damping_ratio', '>= 0'),
    ({'stiffness': 3.0}, 'beam.stiffness', 'unknown key'),
], ids=lambda v: str(v)[:40])
def test_bad_beam_fields(beam, fld, match):
    good = {'length': L, 'mass_per_length': MU, 'EI_out_of_plane': EI, 'mode_count': 3,
            'mass_moments_per_length': [0.1, 0.1]}
    good.update(beam)
    good = {k: v for k, v in good.items() if v is not None}      # None: leave the key out
    model = {'name': 's', 'modules': [{'name': 'P', 'mass': 100.0, 'center_of_mass': [0, 0, 0],
                                       'inertia': [10.0, 10.0, 10.0, 0, 0, 0]}],
             'appendages': [{'name': 'W', 'parent': 'P', 'mount': {'position': [0, 0, 0]},
                             'beam': good}]}
    with pytest.raises(ModelError, match=match) as info:
        model_from_dict(model, 'station.yaml')
    text = str(info.value)
    assert text.startswith("station.yaml: appendage 'W'") and f"field '{fld}'" in text
    assert '\n' not in text


def test_beam_with_explicit_modes_is_rejected():
    model = {'name': 's', 'modules': [{'name': 'P', 'mass': 100.0, 'center_of_mass': [0, 0, 0],
                                       'inertia': [10.0, 10.0, 10.0, 0, 0, 0]}],
             'appendages': [{'name': 'W', 'parent': 'P', 'mount': {'position': [0, 0, 0]},
                             'mass': 3.0,
                             'beam': {'length': 1.0, 'mass_per_length': 1.0, 'EA': 1.0,
                                      'mode_count': 1,
                                      'mass_moments_per_length': [0.1, 0.1]}}]}
    with pytest.raises(ModelError, match="field 'mass': computed from 'beam'"):
        model_from_dict(model, 'station.yaml')
