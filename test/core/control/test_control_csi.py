"""
The gain sweep and the loop margins: each other, the full-order reference, a closed form.

* A loop acting on one axis is a single-input single-output loop: the factor at which its
  closed loop first goes unstable (:func:`gain_sweep`, eigenvalues, refined by bisection to
  1e-4) equals python-control's gain margin of the loop broken at the actuator
  (:func:`loop_margins`, Nyquist crossing of the frequency response), and the unstable
  mode's frequency the phase crossover. The two are different computations; they agree to
  5e-5, within the bisection's bracket (the margin interpolates the frequency response
  between grid points 0.6 % apart, denser at the modes); the tolerance is 1e-3. The
  full-order reference (test/control_reference.py) is stable just below that factor and
  unstable just above it (+-1 %).
* Bandwidth scaling of a rigid body's attitude loop (kp s^2, kd s): the closed-loop
  frequency is s times sqrt(kp/I), the damping ratio unchanged.
"""

import copy
import json
import os

from control_reference import ClosedLoopReference, CONTROL_STATION
from discus_ros import cli
from discus_ros.core.control import gain_sweep, loop_margins, parse_factors
from discus_ros.core.errors import InputError
from discus_ros.core.model import model_from_dict
from discus_ros.core.response import ResponseModel
import numpy as np
import pytest
import yaml

ZETA = 0.01
KP, KD = [2.0e4, 0.0, 0.0], [4.0e4, 0.0, 0.0]
LOOP = {'name': 'roll', 'sensor': 'Wing/tip', 'actuator': 'Core', 'kp': KP, 'kd': KD}


def model(loop=LOOP, base=CONTROL_STATION):
    data = copy.deepcopy(base)
    data['control'] = [loop]
    return data, ResponseModel(model_from_dict(data), damping_ratio=ZETA,
                               component_damping=False, recovery_dtype=np.float64)


def test_first_unstable_factor_is_the_gain_margin():
    data, rm = model()
    sweep = gain_sweep(rm, 'roll', parse_factors('0.003:3:25'))
    first = sweep.first_unstable
    assert first is not None and first['stable_below'] < first['factor']
    assert first['factor'] - first['stable_below'] <= 1e-4 * first['factor']
    # The gains act about the tip's x axis, the wing's span: Core's y axis (the wing frame
    # is turned 90 deg about z). That channel carries the loop; the other two none.
    # The margins of the loop at a factor where it is stable: the gain margin times that
    # factor is where it goes.
    at = 0.01
    assert first['stable_below'] > at
    margins = {m.channel: m for m in loop_margins(rm, 'roll', factor=at)}
    my = margins['Core.my']
    assert my.gain_margin * at == pytest.approx(first['factor'], rel=1e-3)
    assert my.phase_crossover_hz == pytest.approx(first['frequency_hz'], rel=1e-3)
    assert margins['Core.mx'].gain_margin == margins['Core.mz'].gain_margin == np.inf
    # The independent full-order closed loop crosses there too.
    ref = ClosedLoopReference(data, ZETA)
    for factor, stable in ((0.99 * first['factor'], True), (1.01 * first['factor'], False)):
        a = ref.attitude_loop('Wing/tip', 'Core', [factor * k for k in KP],
                              [factor * k for k in KD])
        lam, _ = ref.eigenvalues(a, 1e-4)
        assert (lam.real.max() < 1e-9) == stable
    # The mode that goes is followed through the sweep: its damping crosses zero there.
    j = sweep.tracked.index(f"mode {first['open_loop_mode']}")
    zeta = sweep.damping_ratios[:, j]
    below = sweep.factors < first['factor']
    assert np.all(zeta[below] > 0) and zeta[~below][0] < 0


def test_bandwidth_scaling_closed_form():
    # A rigid body, principal axes along its frame: omega_n = s sqrt(kp/I), zeta unchanged.
    inertia = np.array([1200.0, 2500.0, 3100.0])
    kp, kd = np.array([300.0, 900.0, 4000.0]), np.array([500.0, 700.0, 2000.0])
    body = {'name': 'rigid body', 'modules': [
        {'name': 'B', 'mass': 500.0, 'center_of_mass': [0.0, 0.0, 0.0],
         'inertia': inertia.tolist() + [0.0, 0.0, 0.0]}]}
    _, rm = model({'name': 'pd', 'sensor': 'B', 'actuator': 'B', 'kp': kp.tolist(),
                   'kd': kd.tolist()}, body)
    factors = np.array([0.5, 1.0, 2.0, 3.0])
    sweep = gain_sweep(rm, 'pd', factors, scale='bandwidth', track=0)
    assert sweep.first_unstable is None and not sweep.unstable_factors.any()
    assert sweep.tracked == [f'Rigid-body rotation about {a}' for a in 'xyz']
    omega = np.sqrt(kp / inertia)
    zeta = kd / (2.0 * np.sqrt(kp * inertia))
    np.testing.assert_allclose(sweep.frequencies_hz, factors[:, None] * omega / (2 * np.pi),
                               rtol=1e-12)
    np.testing.assert_allclose(sweep.damping_ratios, np.broadcast_to(zeta, (4, 3)),
                               rtol=1e-12)


@pytest.mark.parametrize('text, expected', [
    ('0.1:10:3', [0.1, 1.0, 10.0]), ('2,0.5,1', [0.5, 1.0, 2.0])])
def test_parse_factors(text, expected):
    np.testing.assert_allclose(parse_factors(text), expected, rtol=1e-12)


@pytest.mark.parametrize('text', ['1:0.1:5', '0.1:10:1', 'a:b:c', '0,1', '1,-2', '1:2:3:4',
                                  'inf,1'])
def test_parse_factors_refuses(text):
    with pytest.raises(InputError, match='--gain-factor'):
        parse_factors(text)


def test_csi_command(tmp_path, capsys):
    data, _ = model()
    path = tmp_path / 'station.yaml'
    path.write_text(yaml.safe_dump(data))
    picture = tmp_path / 'csi.png'
    args = ['csi', os.fspath(path), '--loop', 'roll', '--gain-factor', '0.003:3:8']
    assert cli.main(args + ['-o', os.fspath(picture)]) == 0
    text = capsys.readouterr().out
    assert 'first unstable at factor' in text and 'Core.my' in text
    assert picture.stat().st_size > 10000
    assert cli.main(args + ['--json', '--no-margins']) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc['loop'] == 'roll' and len(doc['factors']) == 8 and doc['margins'] == []
    assert doc['first_unstable']['factor'] > doc['first_unstable']['stable_below']
    for bad, fragment in ((['--loop', 'yaw'], "--loop 'yaw'"),
                          (['--gain-factor', '3:1:4'], '--gain-factor')):
        argv = ['csi', os.fspath(path), '--loop', 'roll', '--gain-factor', '0.003:3:8']
        argv[argv.index(bad[0]) + 1] = bad[1]
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and fragment in err


def test_control_package_imports_no_extra():
    # python-control and matplotlib are imported only by the margins and the picture.
    import subprocess
    import sys
    code = ('import sys, discus_ros.core.control, discus_ros.commands.csi\n'
            "print(sorted(m for m in ('control', 'matplotlib', 'rclpy') if m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.strip() == '[]'
