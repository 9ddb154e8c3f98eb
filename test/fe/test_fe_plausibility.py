"""
Unit slips: an FE source must state its units, and implausible numbers are warned of.

The slip of the report that asked for this: pyYeti's outboard model (mm-kg-s)
read as SI passes every consistency check (the mass is the same in both
systems) with a centre of mass 415 m from the mount of a 1.59 kg part and
356,933 kg m^2 about x through the centre of mass. The expected numbers are
NASTRAN's own (outboard.out: centre of mass x = 184.6398 mm, mount at x = 600
mm) and pyYeti's published cbcheck (356932.7348 kg mm^2, 486.443 mm largest
radius of gyration about the principal axes), read in the wrong unit.
"""

import os
import subprocess
import sys

from discus_ros.core.errors import ModelError
from discus_ros.core.fe import (component_checks, format_component, load_component, model_checks,
                                part_warnings)
from discus_ros.core.inputs import load_yaml
from discus_ros.core.model import load_model, model_from_dict
import numpy as np
import pytest

pyyeti = pytest.importorskip('pyyeti')
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXTSEOUT = os.path.join(os.path.dirname(pyyeti.__file__), 'tests', 'nas2cam_extseout')
OP4 = os.path.join(EXTSEOUT, 'outboard.op4')
ASM = os.path.join(EXTSEOUT, 'outboard.asm')
KNOWN = 'SI, mm-kg-s, tonne-mm-s, in-lbf-s'


def discus(*args):
    """Run ``python -m discus_ros.cli ARGS``; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_outboard_read_as_si_is_warned_of_and_as_mm_kg_s_is_not():
    slip = component_checks(load_component({'format': 'op4', 'file': OP4,
                                            'boundary_grids': ASM, 'units': 'SI'}))
    # The slip is consistent: every check passes (why a warning is needed at all).
    assert slip['passed'], slip['failures']
    assert slip['center_of_mass_m'][0] == pytest.approx(184.6398 - 600.0, abs=1e-4)
    i_xx = slip['mass_properties']['inertia_cg_kg_m2'][0][0]
    assert i_xx == pytest.approx(356932.7348, abs=1e-4)
    warns = slip['warnings']
    assert len(warns) == 2
    assert warns[0].startswith('component: centre of mass 415.4 m from its frame origin for '
                               '1.59 kg (more than 100 m')
    # 1.590384 kg / (486.443 m)^3 = 1.38e-8 kg/m^3.
    assert warns[1].startswith('component: 1.59 kg with a radius of gyration of 486.4 m (mass /'
                               ' r^3 = 1.38e-08 kg/m^3, below 1e-06')
    text = format_component(slip)
    assert text.splitlines()[0].endswith(': ok, 2 warnings')
    assert 'WARNING: component: centre of mass 415.4 m' in text
    right = component_checks(load_component({'format': 'op4', 'file': OP4,
                                             'boundary_grids': ASM, 'units': 'mm-kg-s'}))
    assert right['passed'] and right['warnings'] == []


def test_nastran_files_need_units_on_the_command_line():
    for cmd in (['check', 'op4', OP4, '--boundary-grids', ASM],
                ['import', 'op4', OP4, '--boundary-grids', ASM, '--name', 'ob',
                 '--parent', 'hub']):
        proc = discus(*cmd)
        assert proc.returncode == 2, cmd
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and proc.stdout == ''
        assert lines[0] == ("discus: error: --units: missing: the FE model's unit system has no "
                            f'default (a NASTRAN file carries none): give one of {KNOWN}')


def test_check_of_the_slip_warns_exit_0_and_strict_exit_1():
    args = ['check', 'op4', OP4, '--boundary-grids', ASM, '--units', 'SI']
    proc = discus(*args)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0].endswith('ok, 2 warnings')
    assert 'WARNING: component: centre of mass 415.4 m' in proc.stdout
    assert discus(*args, '--strict').returncode == 1
    assert discus('check', 'op4', OP4, '--boundary-grids', ASM, '--units', 'mm-kg-s',
                  '--strict').returncode == 0


def test_fe_source_in_a_model_file_needs_its_units(tmp_path):
    model = tmp_path / 'station.yaml'
    model.write_text(
        'name: s\nmodules:\n  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], '
        'inertia: [9, 11, 13, 0, 0, 0]}\nappendages:\n  - name: outboard\n    parent: hub\n'
        f'    mount: {{position: [0, 0, 0]}}\n    fe: {{format: op4, file: {OP4}, '
        f'boundary_grids: {ASM}}}\n')
    with pytest.raises(ModelError) as exc:
        load_model(model)
    text = str(exc.value)
    assert '\n' not in text
    assert text == (f"{model}: appendage 'outboard', field 'fe.units': missing: the FE model's "
                    'unit system has no default (a NASTRAN file carries none): give one of '
                    f'{KNOWN}')


def test_the_packaged_fe_model_names_its_units():
    data = load_yaml(os.path.join(ROOT, 'docs', 'fe-example', 'station_fe.yaml'), 'model')
    sources = [a['fe'] for a in data['appendages'] if 'fe' in a]
    assert sources and all(s.get('units') == 'mm-kg-s' for s in sources)


@pytest.mark.parametrize('path', ['config/example_station.yaml', 'config/skylab.yaml',
                                  'docs/skylab_initial.yaml', 'docs/fe-example/station_fe.yaml'])
def test_packaged_models_raise_no_warning(path):
    assert model_checks(load_model(os.path.join(ROOT, path)))['warnings'] == []


def example(**change):
    """Return the example station as a dict, with ``change`` applied to the Lab module."""
    data = load_yaml(os.path.join(ROOT, 'config', 'example_station.yaml'), 'model')
    lab = next(m for m in data['modules'] if m['name'] == 'Lab')
    lab.update(change)
    return data


def test_inertia_in_another_unit_than_the_lengths_is_warned_of():
    data = example()
    lab = next(m for m in data['modules'] if m['name'] == 'Lab')
    # The Lab's inertia given in kg mm^2 beside lengths in m: a million times too large.
    lab['inertia'] = [1e6 * v for v in lab['inertia']]
    warns = model_checks(model_from_dict(data))['warnings']
    # Its largest radius of gyration about the centre of mass: sqrt(1e11 / 8000) (Iyy, less
    # the centre of mass 3 m out); its own extent: the farthest of that centre, the arm's
    # interface (4, 0, 1.5) and the docking port (8, 0, 0) on it: 8 m.
    r_g = np.sqrt((1e6 * 100000.0 - 8000.0 * 9.0) / 8000.0)
    assert warns == [
        f"module 'Lab': 8000 kg with a radius of gyration of {r_g:.4g} m (mass / r^3 = "
        f'{8000.0 / r_g ** 3:.3g} kg/m^3, below 1e-06: lengths or inertia in another unit? '
        'check the units)',
        f"module 'Lab': radius of gyration {r_g:.4g} m is {r_g / 8.0:.3g} times the part's own "
        'extent (8 m; more than 10): inertia in another unit than the lengths?']
    # A thousand times too large only: r_g = 112 m, 14 times the extent (caught), 5.7e-3
    # kg/m^3 (not diffuse enough for the density warning).
    lab['inertia'] = [9.0e6, 1.0e8, 1.0e8, 0.0, 0.0, 0.0]
    warns = model_checks(model_from_dict(data))['warnings']
    assert len(warns) == 1 and "times the part's own extent (8 m" in warns[0]


def test_frequencies_that_do_not_fit_the_size_are_warned_of():
    i_cg = np.diag([10.0, 20.0, 25.0])
    low = part_warnings('appendage x', 10.0, [1.0, 0.0, 0.0], i_cg, 2.0, lowest_hz=5e-5)
    assert low == ['appendage x: lowest mode 5e-05 Hz (period 2e+04 s, longer than an orbit): '
                   'mass and stiffness in inconsistent units?']
    # 2 pi 5000 Hz x 1 m = 3.1e4 m/s: faster than sound in any structural material.
    high = part_warnings('appendage x', 10.0, [1.0, 0.0, 0.0], i_cg, 2.0, lowest_hz=5000.0)
    assert len(high) == 1 and 'needs a wave speed of 3.14e+04 m/s' in high[0]
    assert part_warnings('appendage x', 10.0, [1.0, 0.0, 0.0], i_cg, 2.0, lowest_hz=1.0) == []


def test_a_large_light_sail_is_not_a_slip():
    # A 100 m x 100 m solar sail of 50 kg on a 50 m boom: unusual, and right.
    side, mass = 100.0, 50.0
    i_cg = mass * side ** 2 / 12 * np.diag([1.0, 1.0, 2.0])
    assert part_warnings('appendage sail', mass, [0.0, 0.0, 50.0], i_cg, 71.0) == []
