"""
The eigenvalue checks of a model, run in batches, report what the checks one by one did.

``model_from_dict`` collects the inertia check (positive definite, triangle inequality) of
every module and appendage and the residual-mass check of every appendage, and runs them
in two batched eigenvalue calls. The error raised must be the one the checks run one by
one raise: the first in the file, also when a later field of the same component or a later
component is wrong too, with the same message.
"""

import copy

from discus_ros.core.errors import ModelError
from discus_ros.core.frames import rigid_mass_matrix
from discus_ros.core.model import model_from_dict, parse as model
import numpy as np
import pytest


def station(n_modules=5, n_appendages=12, modes=8, seed=3):
    """Return model data with physical participation factors (residual mass > 0)."""
    rng = np.random.default_rng(seed)
    modules = [{'name': 'M0', 'mass': 5e4, 'center_of_mass': [5.0, 0.0, 0.0],
                'inertia': [4e5, 2e6, 2e6, 0.0, 0.0, 0.0]}]
    for i in range(1, n_modules):
        modules.append({'name': f'M{i}', 'parent': f'M{i - 1}', 'mass': 4000.0 + i,
                        'center_of_mass': [3.0, 0.0, 0.0], 'inertia': [2e4, 6e4, 6e4, 0, 0, 0],
                        'interface': {'position': [6.0, 0.0, 0.0], 'rpy': [0.1 * i, 0.0, 0.0],
                                      'stiffness': [1e8, 1e8, 2e8, 3e8, 3e8, 1e8]}})
    appendages = []
    for j in range(n_appendages):
        mass, com = 300.0 + j, [float(x) for x in rng.uniform(-1, 1, 3)]
        inertia = [1200.0, 1500.0, 1800.0, 10.0, -20.0, 5.0]
        appendages.append({'name': f'A{j}', 'parent': f'M{j % n_modules}',
                           'mount': {'position': [float(x) for x in rng.uniform(-2, 2, 3)]},
                           'mass': mass, 'center_of_mass': com, 'inertia': inertia,
                           'modes': {'frequencies_hz':
                                     np.sort(rng.uniform(0.2, 9, modes)).tolist(),
                                     'participation': participation(rng, mass, com, inertia,
                                                                    modes, 0.9)}})
    return {'name': 'Checks', 'modules': modules, 'appendages': appendages,
            'load_points': [{'name': 'P', 'parent': 'M1', 'position': [1.0, 0.0, 0.0]}]}


def participation(rng, mass, com, inertia, modes, total, one_direction=False):
    """
    Return rows whose effective mass is ``total`` of the rigid mass (as listed numbers).

    Spread over the six directions, or all in the first (``one_direction``).
    """
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    m6 = rigid_mass_matrix(mass, np.array(com),
                           np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    chol = np.linalg.cholesky(m6)
    frac = rng.dirichlet(np.ones(modes)) * total
    dirs = np.zeros((modes, 6))
    dirs[np.arange(modes), 0 if one_direction else np.arange(modes) % 6] = 1.0
    return ((np.sqrt(frac)[:, None] * dirs) @ chol.T).tolist()


class OneByOne:
    """Stands for ``model._Checks``: every check runs at once, where it is reached."""

    class _Now(list):
        def __init__(self, check):
            super().__init__()
            self.check = check

        def append(self, entry):
            self.check(*entry[1:])

    def __init__(self):
        self.inertia = self._Now(model._check_inertia)
        self.residual = self._Now(model._check_residual)

    def run(self):
        pass

    def first(self):
        return None


def messages(data, monkeypatch):
    """Return the error messages of ``data`` checked in batches and one by one."""
    out = []
    for checks in (model._Checks, OneByOne):
        monkeypatch.setattr(model, '_Checks', checks)
        try:
            model_from_dict(copy.deepcopy(data), 'm.yaml')
        except ModelError as exc:
            out.append(str(exc))
        else:
            out.append(None)
    return out


def too_much_mass(d, j):
    d['appendages'][j]['modes']['participation'] = (
        3.0 * np.array(d['appendages'][j]['modes']['participation'])).tolist()


def flat_inertia(d, j):
    d['appendages'][j]['inertia'] = [1.0, 1.0, 900.0, 0.0, 0.0, 0.0]


def singular_module(d, i):
    d['modules'][i]['inertia'] = [0.0, 6e4, 6e4, 0, 0, 0]


EDITS = {
    'residual before inertia': lambda d: (too_much_mass(d, 3), flat_inertia(d, 5)),
    'inertia before residual': lambda d: (too_much_mass(d, 2), flat_inertia(d, 1)),
    'residual, then a bad node of the same appendage': lambda d: (
        too_much_mass(d, 4), d['appendages'][4].update(nodes=[{'name': 'n'}])),
    'inertia, then bad frequencies of the same appendage': lambda d: (
        flat_inertia(d, 4), d['appendages'][4]['modes'].update(frequencies_hz=[-1.0] * 8)),
    'a bad key before the residual': lambda d: (
        too_much_mass(d, 6), d['appendages'][6].update(colour='red')),
    'residual, then a bad load point': lambda d: (
        too_much_mass(d, 11), d['load_points'][0].update(parent=3)),
    'residual, then an unknown parent': lambda d: (
        too_much_mass(d, 7), d['appendages'][1].update(parent='M99')),
    'module inertia, then a bad appendage name': lambda d: (
        singular_module(d, 2), d['appendages'][0].update(name='1x')),
    'module inertia, then the modules list': lambda d: (
        singular_module(d, 3), d.update(appendages={'a': 1})),
    'appendages of one module wrong': lambda d: (too_much_mass(d, 9), too_much_mass(d, 10)),
    'triangle inequality': lambda d: d['appendages'][8].update(
        center_of_mass=[0.0, 0.0, 0.0], inertia=[100.0, 100.0, 300.0, 0.0, 0.0, 0.0]),
    'vehicle inertia': lambda d: d.update(vehicles=[{
        'name': 'V', 'parent': 'M1', 'mass': 1e3, 'center_of_mass': [0.0, 0.0, 0.0],
        'inertia': [1.0, 1.0, 10.0, 0.0, 0.0, 0.0]}]),
    'nothing wrong': lambda d: None,
}


@pytest.mark.parametrize('name', list(EDITS))
def test_batched_checks_raise_the_error_of_the_checks_one_by_one(name, monkeypatch):
    data = station()
    EDITS[name](data)
    batched, one_by_one = messages(data, monkeypatch)
    assert batched == one_by_one
    assert (batched is None) == (name == 'nothing wrong')


@pytest.mark.parametrize('total', [1.0, 1.0 + 5e-10, 1.0 + 1e-9, 1.0 + 2e-9, 1.0 + 1e-6])
def test_residual_mass_at_the_limit_is_judged_alike(total, monkeypatch):
    # All the effective mass in one direction: the scaled residual's lowest eigenvalue is
    # about 1 - total, against the limit -1e-9 (1 + 1e-9 is just inside it).
    data = station(n_appendages=4)
    rng = np.random.default_rng(11)
    app = data['appendages'][2]
    app['modes']['participation'] = participation(rng, app['mass'], app['center_of_mass'],
                                                  app['inertia'], 8, total, one_direction=True)
    batched, one_by_one = messages(data, monkeypatch)
    assert batched == one_by_one
    assert (batched is not None) == (total > 1.0 + 1.5e-9)
    if batched is not None:
        assert "appendage 'A2', field 'modes.participation'" in batched


def test_the_first_error_names_the_file_component_and_field():
    data = station()
    too_much_mass(data, 5)
    flat_inertia(data, 9)
    with pytest.raises(ModelError) as info:
        model_from_dict(data, 'm.yaml')
    assert str(info.value).startswith("m.yaml: appendage 'A5', field 'modes.participation': "
                                      'modal effective mass exceeds the rigid mass properties')


def test_rigid_mass_matrix_is_the_block_formula_to_the_bit():
    # [[m I, -m [c]x], [m [c]x, I_o]] built entry by entry: the same bits as the products of
    # the matrices, zeros' signs included (a negative or zero mass, tiny and huge offsets).
    rng = np.random.default_rng(5)
    for trial in range(300):
        mass = [float(rng.uniform(1.0, 1e4)), -2.5, 0.0, -0.0][trial % 4]
        com = rng.standard_normal(3) * [0.0, 1.0, 1e-300, 1e300][trial % 4 - 1]
        inertia = rng.standard_normal((3, 3))
        x, y, z = com
        skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        expected = np.block([[mass * np.eye(3), -(mass * skew)], [mass * skew, inertia]])
        for given in (com, list(com)):
            assert rigid_mass_matrix(mass, given, inertia).tobytes() == expected.tobytes()
