"""
``discus simulate`` with articulations beyond the bounds: one line, exit status 2, no hang.

Before, an articulate event of 1e300 or 1e6 rad, a rate of 1e4 rad/s or
``--articulation-step 1e-300`` kept the command busy past 120 s (the sub-step count
unbounded). Each case is run as a user runs it (a subprocess; a hang fails by its timeout).
"""

import json
import os
import subprocess
import sys

import pytest

#: A body and an array on the x axis, the array articulated about x (two_bodies_harness).
MODEL = """name: body and array
modules:
  - {name: A, mass: 1000.0, center_of_mass: [0, 0, 0], inertia: [3000.0, 2000.0, 2000.0, 0, 0, 0]}
appendages:
  - name: W
    parent: A
    mount: {position: [0, 0, 0]}
    mass: 50.0
    center_of_mass: [4.0, 0, 0]
    inertia: [400.0, 1200.0, 1200.0, 0, 0, 0]
    articulation: {axis: [1.0, 0.0, 0.0]}
    modes: {frequencies_hz: [20.0], labels: [Twisting], participation: [[0, 0, 0, 16.0, 0, 0]]}
"""


def simulate(tmp_path, event, *options):
    model = tmp_path / 'model.yaml'
    model.write_text(MODEL)
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text(json.dumps({'events': [dict(event, time=0.5)]}))
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'simulate', str(model),
                           '--scenario', str(scenario), '--duration', '2', '--dt', '0.01',
                           '--json', *options], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ))


@pytest.mark.parametrize('event, options, needle', [
    ({'articulate': {'appendage': 'W', 'angle': 1e300}}, (), "field 'articulate.angle'"),
    ({'articulate': {'appendage': 'W', 'angle': 1e6}}, (), "field 'articulate.angle'"),
    ({'articulate': {'appendage': 'W', 'angle': -1e6}}, (), "field 'articulate.angle'"),
    ({'articulate': {'appendage': 'W', 'rate': 1e4, 'until': 1.5}}, (), 'is beyond 10 rad/s'),
    ({'articulate': {'appendage': 'W', 'rate': -1e4, 'until': 1.5}}, (), 'is beyond 10 rad/s'),
    ({'articulate': {'appendage': 'W', 'angle': 0.1}}, ('--articulation-step', '1e-300'),
     'more than the 360 of one change'),
    ({'articulate': {'appendage': 'W', 'rate': 0.01, 'until': 1.5}},
     ('--articulation-step', '1e-300'), 'more than the 360 of one change'),
    ({'articulate': {'appendage': 'W', 'angle': 0.1}}, ('--articulation-step', 'nan'),
     '--articulation-step'),
    ({'articulate': {'appendage': 'W', 'angle': 0.1}}, ('--articulation-step', '-1'),
     '--articulation-step'),
], ids=['angle 1e300', 'angle 1e6', 'angle -1e6', 'rate 1e4', 'rate -1e4', 'step 1e-300',
        'drive, step 1e-300', 'step nan', 'step -1'])
def test_articulation_beyond_the_bounds_is_one_line_and_exit_2(tmp_path, event, options,
                                                               needle):
    proc = simulate(tmp_path, event, *options)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_a_drive_past_the_run_and_a_turn_and_more_run(tmp_path):
    """A drive to 1e12 s (its sub-intervals within the run only) and a step of 7 rad run."""
    proc = simulate(tmp_path, {'articulate': {'appendage': 'W', 'rate': 0.25, 'until': 1e12}})
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = simulate(tmp_path, {'articulate': {'appendage': 'W', 'angle': 7.0}},
                    '--articulation-step', '0.05')             # 140 sub-steps
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout)['configuration'].endswith('W 7 rad')
