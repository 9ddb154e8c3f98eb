r"""
Random vibration (core/vibration): checks against references independent of the code.

* The full-order integral :math:`\int H S H^H df` of the example station: the frequency
  response solved directly from the separately assembled M, C, K
  (test/response_reference.py, no modal core), accelerations, loads and poses by their
  definitions, integrated by scipy's adaptive ``quad_vec`` on every PSD segment with the
  modes as break points; uncorrelated and correlated inputs, 2 % and 0.1 % damping.
* A single mode under white noise, in closed form (one-sided PSD in hertz, force PSD
  :math:`S_0` in N^2/Hz on a mass *m*): :math:`\sigma_x^2 = S_0 / (8\zeta\omega_n^3 m^2)`,
  :math:`\sigma_v^2 = S_0 / (8\zeta\omega_n m^2)`; so :math:`\omega_n^4\sigma_x^2 =
  (\pi/2) f_n Q S_0/m^2`, Miles' equation with :math:`Q = 1/(2\zeta)`.
* Parseval: the variance and band spectrum of a simulated white-noise history (the exact
  zero-order hold) against the PSD route, within the standard error of the estimate.
* One-third-octave centres and edges against the table of IEC 61260-1 / ANSI S1.11.
* The time-history route against ``run_scenario`` (the response node's integrator).
"""

import math

from discus_ros.core.errors import InputError, ModelError
from discus_ros.core.model import load_model
from discus_ros.core.plant import parse_input, parse_output, Plant, plant
from discus_ros.core.vibration import (band_margins, bands_covering, coherence_matrix,
                                       history_response, Limit, match_band, nominal_center,
                                       psd_from_points, random_response, read_limit, read_psd,
                                       response_psd, scenario_frames, scenario_response,
                                       simulate_outputs)
import numpy as np
import pytest
from response_reference import EXAMPLE, Reference
from scipy.integrate import quad, quad_vec


@pytest.fixture(scope='module')
def station():
    return load_model(EXAMPLE)


# ---------------------------------------------------------------------------- full order

def full_order_h(ref, inputs, outputs, f_hz):
    """Return H (outputs, inputs) at one frequency by a direct solve of the full model."""
    st = ref.st
    s = 2j * np.pi * f_hz
    cols = []
    for spec in inputs:
        frame, comps = parse_input(spec)
        jf = ref.frame_map(frame)
        cols += [jf[c] for c in comps]
    q = np.linalg.solve(ref.k + s * ref.c + s * s * ref.m, np.array(cols).T.astype(complex))
    rows = []
    names = [m.name for m in st.modules]
    for spec in outputs:
        kind, name, comps = parse_output(spec)
        if kind == 'load':                   # module children only here: -K_i q_i
            i = names.index(name)
            rows.append((-st.modules[i].interface.stiffness @ q[6 * i:6 * i + 6])[list(comps)])
            continue
        if name in names:
            jf, (r, _) = ref.g[name], ref.poses[name]
        else:
            app, node = name.split('/')
            a = st.component(app)
            ra, _ = ref.poses[a.name]
            jf, r = ref.node_map(app, node), ra
        v = jf @ q                                       # inertial motion (all DOF)
        v = np.vstack([r @ v[:3], v[3:]])
        v = v * {'pose': 1.0, 'velocity': s, 'acceleration': s * s}[kind]
        rows.append(v[list(comps)])
    return np.vstack(rows)


def full_order_integral(ref, inputs, outputs, spectra, gamma, breaks):
    """Return the mean square of each output: quad_vec of h S h^H over every PSD segment."""
    def sz(f):
        h = full_order_h(ref, inputs, outputs, f)
        root = np.sqrt([s(f) for s in spectra])
        cross = gamma * np.outer(root, root)                 # S_ij = Gamma_ij sqrt(S_i S_j)
        return np.real(np.einsum('oi,ij,oj->o', h, cross, h.conj()))

    knots = np.unique(np.concatenate([s.frequencies_hz for s in spectra]))
    total = 0.0
    for a, b in zip(knots[:-1], knots[1:]):
        pts = [p for p in breaks if a < p < b]
        val, _ = quad_vec(sz, a, b, points=pts or None, epsabs=0.0, epsrel=1e-11,
                          limit=20000)
        total = total + val
    return np.asarray(total)


OUTPUTS = ['acceleration:Lab:ax,az', 'acceleration:WingA/tip:ay,az', 'load:Lab:fz,my',
           'pose:Arm:x']


@pytest.mark.parametrize('zeta', [0.02, 0.001], ids=['zeta2pc', 'zeta0.1pc'])
@pytest.mark.parametrize('correlated', [False, True], ids=['uncorrelated', 'correlated'])
def test_integral_equals_full_order_quad(station, zeta, correlated):
    inputs = ['Core:fx,fz', 'docking_port:fy']
    p = plant(station, inputs, OUTPUTS, damping_ratio=zeta, component_damping=False)
    ref = Reference(station, zeta, component=False)
    f1 = np.geomspace(0.3, 60.0, 9)
    spectra = [psd_from_points(f1, 100.0 * (f1 / 2.0) ** -0.5),                 # -1.5 dB/oct
               psd_from_points([0.2, 3.0, 70.0], [1.0, 400.0, 4.0]),
               psd_from_points([0.4, 50.0], [25.0, 25.0])]
    gamma = np.eye(3, dtype=complex)
    if correlated:
        gamma = coherence_matrix(3, [(0, 1, 0.6, 40.0), (0, 2, 0.3, -120.0)])
    got = random_response(p, spectra, gamma if correlated else None)
    # The reference's own modes (its eigen-solution) as break points of quad.
    freqs = np.sqrt(np.maximum(np.linalg.eigvals(np.linalg.solve(ref.m, ref.k)).real, 0))
    freqs = freqs / (2 * np.pi)
    want = full_order_integral(ref, inputs, list(OUTPUTS), spectra, gamma,
                               sorted(freqs[freqs > 1e-6]))
    # quad_vec is asked for 1e-11; the graded Gauss rule is below 1e-9 (module docstring).
    assert np.max(np.abs(got.mean_square - want) / want) < 1e-7
    assert np.all(got.quadrature.error_estimate < 1e-5)
    # The bands add up to the total: their edges are mesh points.
    assert np.allclose(got.band_mean_square.sum(axis=0), got.mean_square, rtol=1e-12)


def test_response_psd_equals_full_order(station):
    inputs = ['Core:fx', 'WingA/tip:fz']
    p = plant(station, inputs, OUTPUTS, damping_ratio=0.02, component_damping=False)
    ref = Reference(station, 0.02, component=False)
    spectra = [psd_from_points([0.1, 100.0], [4.0, 4.0]),
               psd_from_points([0.1, 1.0, 100.0], [1.0, 10.0, 0.1])]
    f = np.array([0.3, 0.5013, 0.9, 2.2, 4.4, 13.0, 42.4])
    got = response_psd(p, spectra, f)
    for k, fk in enumerate(f):
        h = full_order_h(ref, inputs, OUTPUTS, fk)
        s = np.array([sp(fk) for sp in spectra])
        want = np.sum(np.abs(h) ** 2 * s, axis=1)
        assert np.max(np.abs(got[k] - want) / np.max(want)) < 1e-8


# ---------------------------------------------------------------------------- single mode

def one_mode_plant(m, fn, zeta):
    """Return a one-mode plant: a mass m on a spring, force input; outputs x and v."""
    w = 2 * np.pi * fn
    d = 2 * zeta * w
    a = np.array([[0.0, 1.0], [-w * w, -d]])
    b = np.array([[0.0], [1.0 / m]])
    return Plant(A=a, B=b, C=np.eye(2), D=np.zeros((2, 1)), state_names=('q1', 'qd1'),
                 input_names=('M.fx',), output_names=('pose:M.x', 'velocity:M.vx'),
                 mode_names=('mode1',), mode_descriptions=('mode 1',),
                 omega_rad_s=np.array([w]), damping=np.array([d]),
                 modal_input=np.array([[1.0 / m]]),
                 modal_output_displacement=np.array([[1.0], [0.0]]),
                 modal_output_velocity=np.array([[0.0], [1.0]]), rigid_body_modes=0, dt=None,
                 pose_reference='primary', inertial_poses=False, station_name='oscillator')


@pytest.mark.parametrize('zeta', [0.05, 0.01, 0.001])
def test_single_mode_white_noise_closed_form(zeta):
    m, fn, s0 = 250.0, 1.7, 30.0
    wn = 2 * np.pi * fn
    fa, fb = 1e-4 * fn, 1e4 * fn
    r = random_response(one_mode_plant(m, fn, zeta), [psd_from_points([fa, fb], [s0, s0])])
    # One-sided in Hz: integral over 0..inf less the exact leading tails outside [fa, fb]
    # (relative corrections of the tails ~ (fa / fn)^2 and (fn / fb)^2: 1e-8 of 1e-6).
    var_x = s0 / (8 * zeta * wn ** 3 * m ** 2) - s0 * fa / (m ** 2 * wn ** 4) \
        - s0 / (3 * m ** 2 * (2 * np.pi) ** 4 * fb ** 3)
    var_v = s0 / (8 * zeta * wn * m ** 2) \
        - s0 * (2 * np.pi) ** 2 * fa ** 3 / (3 * m ** 2 * wn ** 4) \
        - s0 / (m ** 2 * (2 * np.pi) ** 2 * fb)
    assert abs(r.mean_square[0] / var_x - 1) < 1e-9
    assert abs(r.mean_square[1] / var_v - 1) < 1e-9
    # Miles: wn^4 sigma_x^2 = (pi / 2) fn Q S0 / m^2, Q = 1 / (2 zeta) (the whole axis).
    q = 1 / (2 * zeta)
    miles = math.pi / 2 * fn * q * s0 / m ** 2
    assert abs(wn ** 4 * s0 / (8 * zeta * wn ** 3 * m ** 2) / miles - 1) < 1e-14
    assert abs(wn ** 4 * r.mean_square[0] / miles - 1) < 2e-5      # the tails above


def test_half_power_band_of_light_damping_is_resolved():
    # 0.1 % damping: the half-power band (fn (1 +- zeta)) holds half the mean square.
    zeta, fn = 0.001, 3.0
    p = one_mode_plant(1.0, fn, zeta)
    flat = psd_from_points([1.0, 9.0], [1.0, 1.0])
    whole = random_response(p, [flat]).mean_square[0]
    half = random_response(p, [psd_from_points([fn * (1 - zeta), fn * (1 + zeta)], [1, 1])])
    # |H|^2 integrated over the half-power band: (2 / pi) atan(...) of the whole, ~ 1/2.
    x1, x2 = 1 - zeta, 1 + zeta
    # exact fraction of the light-damping Lorentzian over [x1, x2] (to O(zeta))
    frac = (math.atan((x2 - 1) / zeta) - math.atan((x1 - 1) / zeta)) / math.pi
    assert abs(half.mean_square[0] / whole - frac) < 5e-3     # O(zeta) Lorentzian asymmetry


# ---------------------------------------------------------------------------- PSD specs

def test_log_log_interpolation_and_closed_form_mean_square(tmp_path):
    path = tmp_path / 'spec.csv'
    path.write_text('# a -3 dB/octave, then +6 dB/octave specification\nfrequency_hz,psd\n'
                    '1,2.0\n4,0.5\n\n8,2.0\n')
    s = read_psd(path)
    # Straight lines on log-log axes: the geometric mean in the middle (in log f).
    assert s(2.0) == pytest.approx(1.0, rel=1e-14)
    assert s(np.sqrt(32.0)) == pytest.approx(1.0, rel=1e-14)
    assert s(0.5) == 0.0 and s(9.0) == 0.0
    want = quad(lambda f: 2.0 / f, 1, 4)[0] + quad(lambda f: 0.5 * (f / 4) ** 2, 4, 8)[0]
    assert s.mean_square() == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize('text, message', [
    ('freq,psd\n1,2\n2,3\n', 'row 1: expected the header frequency_hz,psd'),
    ('frequency_hz,psd\n1,2\n2,x\n', "row 3, field 'psd': expected a number, got 'x'"),
    ('frequency_hz,psd\n1,2\n1,3\n', "row 3, field 'frequency_hz': 1 Hz does not increase"),
    ('frequency_hz,psd\n0,2\n1,3\n', "row 2, field 'frequency_hz': expected a frequency > 0"),
    ('frequency_hz,psd\n1,2\n2,-3\n', "row 3, field 'psd': expected a finite number >= 0"),
    ('frequency_hz,psd\n1,2\n2,nan\n', "row 3, field 'psd': expected a finite number"),
    ('frequency_hz,psd\n1,2,3\n', 'row 2: expected 2 comma-separated numbers'),
    ('frequency_hz,psd\n1,2\n', 'at least 2 rows'),
], ids=['header', 'text', 'order', 'zero', 'negative', 'nan', 'columns', 'one-row'])
def test_bad_psd_file_is_one_line(tmp_path, text, message):
    path = tmp_path / 'bad.csv'
    path.write_text(text)
    with pytest.raises(ModelError) as err:
        read_psd(path)
    assert str(err.value).startswith(str(path) + ': ')
    assert message in str(err.value)
    assert '\n' not in str(err.value)


# ---------------------------------------------------------------------------- bands

# IEC 61260-1:2014 Annex E / ANSI S1.11-2004 Table A1 (base 10): nominal, exact mid-band,
# lower and upper edge frequencies (Hz), as printed in the standard.
STANDARD_TABLE = [
    (25.0, 25.119, 22.387, 28.184),
    (31.5, 31.623, 28.184, 35.481),
    (63.0, 63.096, 56.234, 70.795),
    (100.0, 100.00, 89.125, 112.20),
    (125.0, 125.89, 112.20, 141.25),
    (1000.0, 1000.0, 891.25, 1122.0),
    (1250.0, 1258.9, 1122.0, 1412.5),
    (6300.0, 6309.6, 5623.4, 7079.5),
    (12500.0, 12589.0, 11220.0, 14125.0),
    (20000.0, 19953.0, 17783.0, 22387.0),
]


@pytest.mark.parametrize('nominal, exact, lower, upper', STANDARD_TABLE)
def test_third_octave_bands_match_the_standard_table(nominal, exact, lower, upper):
    n = match_band(nominal)
    b = bands_covering(exact * 0.999, exact * 1.001)
    assert list(b.numbers) == [n]
    # The table prints 5 significant figures.
    assert b.centers_hz[0] == pytest.approx(exact, rel=5e-5)
    assert b.lower_hz[0] == pytest.approx(lower, rel=5e-5)
    assert b.upper_hz[0] == pytest.approx(upper, rel=5e-5)
    assert nominal_center(n) == nominal


def test_bands_tile_and_cover():
    b = bands_covering(0.01, 300.0)
    assert b.nominal_hz[0] == 0.01 and b.nominal_hz[-1] == 315.0
    assert np.allclose(b.upper_hz[:-1], b.lower_hz[1:], rtol=1e-14)
    assert np.allclose(b.upper_hz / b.lower_hz, 10 ** 0.1, rtol=1e-14)
    assert [nominal_center(n) for n in range(10)] == [1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8]
    assert match_band(7.0) is None and match_band(3.15) == 5


# ---------------------------------------------------------------------------- limits

def test_margins_and_worst_band(tmp_path):
    p = one_mode_plant(1.0, 2.0, 0.02)
    r = random_response(p, [psd_from_points([0.5, 8.0], [1e-4, 1e-4])])
    path = tmp_path / 'limit.csv'
    path.write_text('center_hz,rms\n1.6,1e-3\n2,1e-3\n2.5,1e-3\n500,1\n')
    m = band_margins(r, read_limit(path))
    k2 = list(r.bands.nominal_hz).index(2.0)
    # The 2 Hz band holds the resonance: the smallest margin of the three.
    assert m.worst[0] == k2
    assert m.ratio[k2, 0] == pytest.approx(1e-3 / r.band_rms[k2, 0], rel=1e-14)
    assert m.margin_db[k2, 0] == pytest.approx(20 * math.log10(m.ratio[k2, 0]), rel=1e-14)
    assert np.isnan(m.allowed[list(r.bands.nominal_hz).index(1.25)])
    assert m.outside == (pytest.approx(10 ** 2.7),)


def test_limit_units_and_errors(tmp_path):
    path = tmp_path / 'ug.csv'
    path.write_text('center_hz,rms_ug\n0.1,1.6\n1,16\n')
    lim = read_limit(path)
    assert lim.rms[1] == pytest.approx(16e-6 * 9.80665, rel=1e-15)
    p = one_mode_plant(1.0, 2.0, 0.02)
    r = random_response(p, [psd_from_points([0.5, 8.0], [1e-4, 1e-4])])
    with pytest.raises(InputError, match='applies to translational accelerations'):
        band_margins(r, lim)
    bad = Limit(np.array([7.0]), np.array([1.0]), 'SI', 'x.csv', (2,))
    with pytest.raises(ModelError, match=r"x.csv: row 2, field 'center_hz': 7 Hz is not a "):
        band_margins(r, bad)
    path.write_text('center_hz,rms_g\n1,0\n')
    with pytest.raises(ModelError, match=r"row 2, field 'rms_g': expected a limit > 0"):
        read_limit(path)


def test_coherence_checks():
    with pytest.raises(InputError, match='positive semi-definite'):
        coherence_matrix(3, [(0, 1, 1.0, 0.0), (1, 2, 1.0, 0.0), (0, 2, 1.0, 180.0)])
    with pytest.raises(InputError, match=r'gamma must be in \[0, 1\]'):
        coherence_matrix(2, [(0, 1, 1.5, 0.0)])


def test_fully_coherent_inputs_add_as_amplitudes(station):
    # Two inputs, coherence 1: S = |H1 sqrt(S1) + e^{i phi} H2 sqrt(S2)|^2 at every frequency,
    # and in antiphase at the same point and direction they cancel.
    p = plant(station, ['Core:fx', 'Core:fy'], ['acceleration:Lab:ax,ay'], damping_ratio=0.02)
    s = psd_from_points([0.1, 30.0], [1.0, 1.0])
    both = random_response(p, [s, s], coherence_matrix(2, [(0, 1, 1.0, 0.0)]))
    diagonal = plant(station, ['Core'], ['acceleration:Lab:ax,ay'], damping_ratio=0.02)
    f = both.frequencies_hz
    h = diagonal.frequency_response(f).response[:, :, :2].sum(axis=2)      # fx + fy together
    assert np.allclose(both.psd, np.abs(h) ** 2, rtol=1e-10, atol=0)


def test_undamped_mode_under_the_psd_is_refused():
    with pytest.raises(InputError, match='has no damping'):
        random_response(one_mode_plant(1.0, 2.0, 0.0), [psd_from_points([1, 3], [1, 1])])


# ---------------------------------------------------------------------------- time histories

def test_parseval_simulated_white_noise_against_the_psd_route(station):
    # Two modes, 10 % damping, loads without the static correction (no feed-through: the
    # response decays above the modes, so the record holds no power aliased from above the
    # Nyquist frequency, where the PSD route is not asked to integrate).
    p = plant(station, ['Core:fz'], ['load:Lab:fz', 'load:Arm:my'], max_modes=2,
              damping_ratio=0.1, rigid_body=False, residual_correction=False)
    dt, sigma, k = 0.02, 300.0, 2 ** 21                 # f_n dt ~ 0.01; 11.6 h of record
    rng = np.random.default_rng(20261222)
    w = rng.normal(0.0, sigma, (k, 1))
    z = simulate_outputs(p, w, dt)
    hist = history_response(dt, z, p.output_names)
    # The held white sequence has the one-sided PSD 2 sigma^2 dt sinc^2(pi f dt).
    f = np.geomspace(0.5 / (k * dt), 0.5 / dt, 3000)
    held = psd_from_points(f, 2 * sigma ** 2 * dt * np.sinc(f * dt) ** 2)
    exact = random_response(p, [held])
    # Standard error of a mean-square estimate over T: 1 / sqrt(B T), B = (int S)^2 / int S^2
    # (Bendat & Piersol); B from the PSD route on a fine grid.
    g = np.geomspace(f[0], f[-1], 200000)
    sz = response_psd(p, [held], g)
    b = np.trapezoid(sz, g, axis=0) ** 2 / np.trapezoid(sz ** 2, g, axis=0)
    eps = 1.0 / np.sqrt(b * k * dt)
    assert np.all(eps < 0.01)
    # 5 standard errors (a fixed seed: the check is deterministic; a statistical check
    # cannot keep 10x without a 100x longer record). The held input's sampling between
    # samples is below 1e-3.
    assert np.all(np.abs(hist.mean_square / exact.mean_square - 1) < 5 * eps)
    # Band by band, in the bands that hold a tenth of the power or more.
    bands = exact.bands
    for j, n in enumerate(bands.numbers):
        for o in range(2):
            if exact.band_mean_square[j, o] < 0.1 * exact.mean_square[o]:
                continue
            jj = list(hist.bands.numbers).index(n)
            inband = (g >= bands.lower_hz[j]) & (g < bands.upper_hz[j])
            bb = (np.trapezoid(sz[inband, o], g[inband]) ** 2
                  / np.trapezoid(sz[inband, o] ** 2, g[inband]))
            eps_b = 1.0 / np.sqrt(bb * k * dt)
            ratio = hist.band_mean_square[jj, o] / exact.band_mean_square[j, o]
            assert abs(ratio - 1) < 5 * eps_b + 2e-3        # + the bins at the band edges


def test_periodogram_parseval_is_exact():
    rng = np.random.default_rng(7)
    for m in (1000, 1001):
        x = rng.normal(size=(m, 2)) + 3.0
        r = history_response(0.01, x, ('a', 'b'))
        assert np.allclose(r.band_mean_square.sum(axis=0), np.var(x, axis=0), rtol=1e-12)
        assert np.allclose(r.mean_square, np.var(x, axis=0), rtol=1e-12)


def test_scenario_route_equals_the_scenario_integrator(station, tmp_path):
    from discus_ros.core.scenario import run_scenario, scenario_from_dict
    hist = tmp_path / 'push.csv'
    hist.write_text('time,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0\n0.1,100,20,0,0,5,0\n'
                    '0.3,-50,0,10,3,0,0\n0.5,0,0,0,0,0,0\n')
    for interpolation in ('linear', 'held'):
        sc = scenario_from_dict({'events': [
            {'time': 0.2, 'wrench': {'frame': 'Core', 'file': str(hist),
                                     'interpolation': interpolation}},
            {'time': 0.5, 'wrench': {'frame': 'WingA/tip', 'value': [1, 2, 3, 0, 0, 0],
                                     'until': 0.9}},
            {'time': 0.7, 'wrench': {'frame': 'WingA/tip', 'value': [0, 0, -4, 0, 0, 0]}}]},
            str(tmp_path / 's.yaml'), station)
        assert scenario_frames(sc) == ['Core', 'WingA/tip']
        res, t, z, p = scenario_response(station, sc, ['load:Lab', 'load:WingA'], 2.0, 0.01,
                                         damping_ratio=0.02)
        rows = []
        run_scenario(station, sc, 2.0, 0.01, {'damping_ratio': 0.02}, poses=False,
                     sink=lambda m, rec: rows.append((rec.times, rec.interface_loads,
                                                      list(rec.interface_names))))
        times = np.concatenate([r[0] for r in rows])
        loads = np.concatenate([r[1] for r in rows])
        names = rows[0][2]
        want = np.hstack([loads[:, names.index('Lab')], loads[:, names.index('WingA')]])
        assert np.allclose(times, t, rtol=0, atol=1e-12)
        assert np.max(np.abs(z - want)) < 1e-10 * np.max(np.abs(want))
        assert res.method == 'history' and res.output_names == p.output_names


def test_scenario_with_a_docking_is_refused(station):
    from discus_ros.core.scenario import scenario_from_dict
    from response_reference import example_with_visitor
    from discus_ros.core.model import model_from_dict
    st = model_from_dict(example_with_visitor())
    sc = scenario_from_dict({'events': [{'time': 1.0, 'dock': 'Visitor'}]}, 's.yaml', st)
    with pytest.raises(InputError, match=r's.yaml: events\[0\]: dock changes the configuration'):
        scenario_frames(sc)
