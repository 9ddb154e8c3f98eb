r"""
Scenarios: timelines of wrenches and configuration changes, offline (``discus simulate``).

References: the docking closed form (two rigid bodies, axial spring *k*, closing speed *v*:
peak :math:`v\sqrt{k\mu}` a quarter period after capture); the same changes stepped by hand
with :func:`~discus_ros.core.response.configuration.carry_state`; a direct integration of the full
M, C, K (:class:`response_reference.Reference`) for histories and pulses.
"""

import json

from discus_ros.cli import main as cli_main
from discus_ros.core.errors import InputError, ModelError
from discus_ros.core.inputs import dump
from discus_ros.core.model import load_model
from discus_ros.core.response import carry_state, ConfigurationCache, ResponseSimulator
from discus_ros.core.scenario import load_scenario, run_scenario, scenario_from_dict
import numpy as np
import pytest
from response_reference import EXAMPLE, Reference, rel
from two_bodies_harness import K, M1, M2, MU, OMEGA, two_bodies, V, with_visitor


def write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(dump(data) if not isinstance(data, str) else data)
    return str(path)


@pytest.fixture()
def pair_files(tmp_path):
    model = write(tmp_path, 'pair.yaml', two_bodies().raw)
    scenario = write(tmp_path, 'dock.yaml', {'events': [
        {'time': 0.5, 'dock': 'B', 'velocity': [-V, 0, 0, 0, 0, 0]}]})
    return model, scenario


def test_docking_scenario_peak_and_time_from_the_cli(pair_files, capsys):
    model, scenario = pair_files
    period = 2 * np.pi / OMEGA
    rc = cli_main(['simulate', model, '--scenario', scenario, '--duration', '3',
                   '--dt', str(period / 1000), '--damping', '0', '--json'])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    peak = doc['interface_load_peaks']['B']
    assert peak['force'][0] == pytest.approx(V * np.sqrt(K * MU), rel=1e-5)
    # The first peak (compression) a quarter period after the capture at 0.5 s, then a
    # tension of the same size half a period later: the recorded time is the first reached.
    assert peak['time_s'][0] == pytest.approx(0.5 + period / 4, abs=2 * period / 1000)
    assert max(peak['force'][1:] + peak['torque']) < 1e-6 * peak['force'][0]
    (event,) = doc['events']
    assert (event['time_s'], event['action'], event['target']) == (0.5, 'dock', 'B')
    assert event['velocity'] == [-V, 0, 0, 0, 0, 0] and event['resynthesis_s'] > 0
    assert doc['configuration'] == 'docked: B'


def test_scenario_equals_the_changes_stepped_by_hand():
    st = with_visitor()
    options = {'damping_ratio': 0.02}
    scenario = scenario_from_dict({'events': [
        {'time': 0.0, 'wrench': {'frame': 'docking_port', 'value': [200, 0, 50, 0, 0, 10]}},
        {'time': 0.33, 'dock': 'Visitor', 'velocity': [-0.05, 0.01, 0, 0, 0, 0.002]},
        {'time': 0.61, 'wrench': {'frame': 'docking_port', 'value': [0, 0, 0, 0, 0, 0],
                                  'until': 0.9}},
        {'time': 1.27, 'undock': 'Visitor'},
    ]}, '<test>', st)
    result = run_scenario(st, scenario, 2.0, 0.05, options)
    cache = ConfigurationCache(st, options)
    conf = cache.initial
    model = cache.model(conf)
    sim = ResponseSimulator(model)
    w1 = {'docking_port': [200, 0, 50, 0, 0, 10]}
    sim.step(0.33, w1)

    def switch(new_conf, **kw):
        nonlocal model, conf
        new = cache.model(new_conf)
        sim.reconfigure(new, *carry_state(model, new, *sim.modal_coordinates(), **kw))
        model, conf = new, new_conf

    switch(conf.with_vehicle('Visitor'), capture={'Visitor': [-0.05, 0.01, 0, 0, 0, 0.002]})
    sim.step(0.61 - 0.33, w1)
    sim.step(0.9 - 0.61, {'docking_port': [0] * 6})
    sim.step(1.27 - 0.9)                   # the pulse of zero replaced W1, then stopped
    switch(conf.with_vehicle('Visitor', docked=False))
    sim.step(2.0 - 1.27)
    got = result.simulator
    scale = np.abs(sim.modal_state).max()
    np.testing.assert_allclose(got.modal_state, sim.modal_state, rtol=0, atol=1e-9 * scale)
    assert rel(got.interface_load_array(), sim.interface_load_array()) < 1e-8
    assert [e['action'] for e in result.events] == ['wrench', 'dock', 'wrench', 'undock']
    assert 'Visitor' in result.load_peaks and result.configuration.docked == ()


def test_history_and_pulse_against_the_direct_integration(tmp_path):
    st = load_model(EXAMPLE)
    write(tmp_path, 'ramp.csv', 'time,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0\n'
          '0.4,400,0,-100,0,0,30\n1.0,0,0,0,0,0,0\n')
    scenario = write(tmp_path, 'events.yaml', {'events': [
        {'time': 0.1, 'wrench': {'frame': 'docking_port', 'file': 'ramp.csv'}},
        {'time': 0.25, 'wrench': {'frame': 'WingA/tip', 'value': [0, 0, 8, 0, 0, 0],
                                  'until': 0.45}},
    ]})
    zeta = 0.01
    dt = 0.002
    result = run_scenario(st, load_scenario(scenario, st), 1.5, dt,
                          {'damping_ratio': zeta, 'component_damping': False})
    # The reference: the full equations, the ramp held at its midpoint value per step of
    # dt/10 (converges to the continuous ramp), the pulse exact.
    ref = Reference(st, zeta)
    segments, t, h = [], 0.0, dt / 10
    times, values = np.array([0, 0.4, 1.0]) + 0.1, np.array([[0] * 6, [400, 0, -100, 0, 0, 30],
                                                             [0] * 6], dtype=float)
    while t < 1.5 - 1e-12:
        mid = t + h / 2
        w = {}
        if times[0] <= mid <= times[-1]:
            w['docking_port'] = [np.interp(mid, times, values[:, c]) for c in range(6)]
        if 0.25 <= mid <= 0.45:
            w['WingA/tip'] = [0, 0, 8, 0, 0, 0]
        segments.append((h, w))
        t += h
    q, qd, f, w = ref.integrate(segments)[-1]
    loads = ref.loads(q, qd, f, w)
    got = result.simulator.interface_loads()
    for child in ('Lab', 'Arm', 'WingA'):
        assert rel(got[child], loads[child]) < 2e-3, child
    assert [e['history'] for e in result.events if e['action'] == 'wrench'] == [True, False]


def test_driven_articulation_in_a_scenario_keeps_angular_momentum():
    from two_bodies_harness import body_and_array, I_A, I_W
    st = body_and_array(torsion_hz=20.0)
    scenario = scenario_from_dict({'events': [
        {'time': 1.0, 'articulate': {'appendage': 'W', 'rate': 0.05, 'until': 11.0}}]},
        '<test>', st)
    result = run_scenario(st, scenario, 12.0, 0.01, {'damping_ratio': 0.0,
                                                     'component_damping': False})
    sim = result.simulator
    model = sim.model
    x, v = sim.modal_coordinates()
    q, qd = model.basis @ x, model.basis @ v
    assert result.configuration.angle('W') == pytest.approx(0.5, abs=1e-12)
    assert q[3] == pytest.approx(-I_W / (I_A + I_W) * 0.5, rel=1e-3)
    assert abs((model.system.mass @ qd)[3]) < 1e-9
    starts = [e for e in result.events if e['action'] == 'articulate']
    assert len(starts) == 1 and starts[0]['rate'] == 0.05


def test_angle_step_in_a_scenario_turns_the_station_back():
    from two_bodies_harness import body_and_array, I_A, I_W
    st = body_and_array(torsion_hz=20.0)
    scenario = scenario_from_dict({'events': [
        {'time': 0.0, 'articulate': {'appendage': 'W', 'angle': 0.3}}]}, '<test>', st)
    result = run_scenario(st, scenario, 0.01, 0.01, {'damping_ratio': 0.0})
    model = result.simulator.model
    x, _ = result.simulator.modal_coordinates()
    # The rigid-body part (the torsion the instant slew excites rings on top of it).
    rigid = model.basis[:, :6] @ x[:6]
    assert rigid[3] == pytest.approx(-I_W / (I_A + I_W) * 0.3, rel=1e-9)


def test_csv_across_a_docking_has_empty_columns_before(pair_files, tmp_path):
    model, scenario = pair_files
    out = tmp_path / 'series.csv'
    rc = cli_main(['simulate', model, '--scenario', scenario, '--duration', '1.05',
                   '--dt', '0.1', '--csv', str(out)])
    assert rc == 0
    rows = out.read_text().strip().splitlines()
    header = rows[0].split(',')
    assert 'B.fx' in header and 'B.qw' in header
    col = header.index('B.fx')
    cells = [r.split(',') for r in rows[1:]]
    assert [float(c[0]) for c in cells] == pytest.approx(list(np.arange(1, 11) * 0.1) + [1.05])
    assert all(c[col] == '' for c in cells[:4])            # before the capture at 0.5 s
    assert all(c[col] != '' for c in cells[5:])


@pytest.mark.parametrize('events, match', [
    ([{'time': 1.0, 'dock': 'Nobody'}], r"events\[0\], field 'dock': unknown vehicle 'Nobody'"),
    ([{'time': 1.0, 'undock': 'B'}], r"events\[0\], field 'undock': 'B' is not docked"),
    ([{'time': -1.0, 'dock': 'B'}], r"events\[0\], field 'time': must be >= 0"),
    ([{'time': 1.0}], r'events\[0\]: expected exactly one action'),
    ([{'time': 1.0, 'wrench': {'frame': 'A', 'value': [1, 2]}}],
     r"field 'wrench.value': expected 6 numbers"),
    ([{'time': 1.0, 'wrench': {'frame': 'A', 'value': [0] * 6, 'until': 0.5}}],
     r"field 'wrench.until': 0.5 s is not after the event time 1 s"),
    ([{'time': 1.0, 'articulate': {'appendage': 'A', 'angle': 0.1}}],
     r"'A' has no articulation"),
    ([{'time': 1.0, 'wrench': {'frame': 'A', 'file': 'missing.csv'}}],
     r'missing.csv: cannot read file'),
], ids=['vehicle', 'undock', 'time', 'action', 'value', 'until', 'articulation', 'history'])
def test_bad_scenario_is_one_line_naming_file_event_field(events, match, tmp_path, capsys):
    model = write(tmp_path, 'pair.yaml', two_bodies().raw)
    scenario = write(tmp_path, 'bad.yaml', {'events': events})
    rc = cli_main(['simulate', model, '--scenario', scenario, '--duration', '2'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert 'bad.yaml' in err[0] or 'missing.csv' in err[0]
    import re
    assert re.search(match, err[0]), err[0]


def test_bad_history_files(tmp_path):
    for text, match in [('t,fx\n0,1\n', 'expected the header'),
                        ('time,fx,fy,fz,mx,my,mz\n0,1,2,3,4,5,6\n', 'at least 2 samples'),
                        ('time,fx,fy,fz,mx,my,mz\n0,1,2,3,4,5,6\n0,1,2,3,4,5,6\n',
                         'line 3: times must increase'),
                        ('time,fx,fy,fz,mx,my,mz\n0,1,2,3,4,5,x\n1,1,2,3,4,5,6\n',
                         'line 2: expected 7 numbers')]:
        path = write(tmp_path, 'h.csv', text)
        with pytest.raises(ModelError, match=match):
            scenario_from_dict({'events': [{'time': 0, 'wrench': {'frame': 'A',
                                                                  'file': path}}]})


def test_wrench_at_a_vehicle_frame_before_it_docks_is_refused():
    st = two_bodies()
    scenario = scenario_from_dict({'events': [
        {'time': 0.1, 'wrench': {'frame': 'B_thruster', 'value': [1, 0, 0, 0, 0, 0]}}]},
        '<test>', st)
    with pytest.raises(InputError, match=r"wrench at 'B_thruster' at 0.1 s: no such frame"):
        run_scenario(st, scenario, 1.0, 0.1)
    assert M1 > M2


def test_modes_of_a_configuration_from_the_cli(tmp_path, capsys):
    st = with_visitor()
    path = write(tmp_path, 'visit.yaml', st.raw)
    assert cli_main(['modes', path, '--dock', 'Visitor', '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc['dof'] == st.dof + 6
    assert cli_main(['modes', path, '--dock', 'Nobody']) == 2
    assert "dock 'Nobody': not a vehicle" in capsys.readouterr().err
