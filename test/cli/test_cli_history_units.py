"""
An appendage's internal loads in ``discus plot history`` / ``plot scenario``: drawn in their units.

A model whose WingA carries a root moment (N m), a root stress (Pa) and a root shear (N):
``discus simulate --json`` gives each load's unit by its quantity (``internal_load_units``),
``plot history`` with that document draws each in the panel of its unit, with the CSV's
numbers; from the CSV alone the panel says the unit is not known (not "[-]", a ratio);
``plot scenario`` collects the loads itself, with the model's units, and draws the same
numbers as the CSV; a ``--bag`` recording's ``/internal_loads`` gives them too.
"""

import copy
import json

from conftest import EXAMPLE_MODEL, simulate_files
from discus_ros.cli import main as cli_main
import numpy as np
import pytest
import yaml

DT = 0.01
#: The loads of WingA (3 cantilever modes), per unit of each modal coordinate.
LOADS = [{'name': 'root_moment', 'quantity': 'moment', 'modes': [-5.6e4, 1.2e3, 0.0]},
         {'name': 'root_stress', 'quantity': 'stress', 'modes': [3.1e9, -4.0e7, 2.0e6]},
         {'name': 'root_shear', 'quantity': 'force', 'modes': [770.0, 0.0, -12.0]}]
#: The SI unit of each quantity (docs/model-format.md), written here.
UNITS = {'moment': 'N m', 'stress': 'Pa', 'force': 'N'}


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    with open(EXAMPLE_MODEL) as fh:
        doc = yaml.safe_load(fh)
    wing = next(a for a in doc['appendages'] if a['name'] == 'WingA')
    wing['internal_loads'] = copy.deepcopy(LOADS)
    return simulate_files(tmp_path_factory.mktemp('units'), doc, [
        {'time': 0.0, 'wrench': {'frame': 'WingA/tip', 'value': [0, 0, 800.0, 0, 0, 0]}}], DT)


NAMES = [f'WingA.{ld["name"]}' for ld in LOADS]


def test_the_json_gives_each_internal_load_its_unit(run):
    doc = json.loads(run['json'].read_text())
    assert doc['internal_load_units'] == {f'WingA.{ld["name"]}': UNITS[ld['quantity']]
                                          for ld in LOADS}


def test_plot_history_draws_each_load_in_its_units_panel(run, tmp_path, saved_figures, capsys):
    from discus_ros.history import read_history, select
    figures = saved_figures
    out = tmp_path / 'loads.png'
    assert cli_main(['plot', 'history', str(run['csv']), str(run['json']), '--series',
                     ','.join(NAMES + ['WingA.fz']), '-o', str(out)]) == 0
    fig = figures[-1]
    labels = {name: fig.discus_lines[name].axes.get_ylabel() for name in NAMES + ['WingA.fz']}
    # The stress reaches MPa here: its panel scaled to the prefix of its peak.
    assert labels['WingA.root_moment'] in ('[N m]', '[kN m]', '[MN m]')
    assert labels['WingA.root_stress'] in ('[kPa]', '[MPa]', '[GPa]')
    # A force load shares the panel of the interface forces.
    assert labels['WingA.root_shear'] == labels['WingA.fz'] and labels['WingA.fz'].endswith('N]')
    assert len({labels[n] for n in NAMES}) == 3
    for name, times, values in select(read_history([str(run['csv'])]), NAMES):
        line = fig.discus_lines[name]
        assert np.max(np.abs(values)) > 0
        np.testing.assert_array_equal(line.get_xdata(), times)
        np.testing.assert_allclose(np.asarray(line.get_ydata()) * fig.discus_factors[name],
                                   values, rtol=1e-15)
    # From the CSV alone the unit is not known, and the panel says so.
    assert cli_main(['plot', 'history', str(run['csv']), '--series', NAMES[1],
                     '-o', str(tmp_path / 'alone.png')]) == 0
    assert figures[-1].discus_lines[NAMES[1]].axes.get_ylabel() == \
        "[unit not known: give the run's --json]"
    capsys.readouterr()


def test_plot_scenario_collects_the_loads_with_the_models_units(run, tmp_path,
                                                                saved_figures, capsys):
    from discus_ros.history import read_history, select
    figures = saved_figures
    assert cli_main(['plot', 'scenario', str(run['scenario']), str(run['model']),
                     '--duration', '2', '--dt', str(DT), '--series', ','.join(NAMES),
                     '-o', str(tmp_path / 'scenario.png')]) == 0
    fig = figures[-1]
    assert fig.discus_lines[NAMES[1]].axes.get_ylabel().endswith('Pa]')
    assert fig.discus_lines[NAMES[0]].axes.get_ylabel().endswith('N m]')
    for name, times, values in select(read_history([str(run['csv'])]), NAMES):
        line = fig.discus_lines[name]
        np.testing.assert_allclose(line.get_xdata(), times, rtol=1e-12)
        scale = np.max(np.abs(values))
        np.testing.assert_allclose(np.asarray(line.get_ydata()) * fig.discus_factors[name],
                                   values, rtol=2e-9, atol=2e-9 * scale)
    capsys.readouterr()


def test_a_bags_internal_loads_are_the_csvs(run, tmp_path, saved_figures, capsys):
    # response_node's internal_loads layout in the bag (docs/recordings.md); with the run's
    # JSON they are drawn in their units as from the CSV.
    from discus_ros.history import read_history, select
    from_bag = select(read_history([str(run['bag'])]), NAMES)
    from_csv = select(read_history([str(run['csv'])]), NAMES)
    for (name, t_bag, v_bag), (_, t_csv, v_csv) in zip(from_bag, from_csv):
        np.testing.assert_allclose(t_bag, t_csv, rtol=1e-12)
        # The CSV holds 10 significant digits.
        np.testing.assert_allclose(v_bag, v_csv, rtol=2e-9, atol=2e-9 * np.max(np.abs(v_csv)))
    figures = saved_figures
    assert cli_main(['plot', 'history', str(run['bag']), str(run['json']), '--series',
                     NAMES[1], '-o', str(tmp_path / 'bag.png')]) == 0
    assert figures[-1].discus_lines[NAMES[1]].axes.get_ylabel().endswith('Pa]')
    capsys.readouterr()
