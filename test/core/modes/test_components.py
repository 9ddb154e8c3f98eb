"""Component contributions and coordinate maps of the assembled system."""

from discus_ros.core.model import load_model
from discus_ros.core.modes import assemble, count_below, solve_modes
import numpy as np
import pytest
from repo_paths import EXAMPLE


@pytest.fixture(scope='module')
def system():
    return assemble(load_model(EXAMPLE))


def test_component_matrices_sum_to_system_matrices(system):
    m_sum = sum(system.component_mass(n) for n in system.component_names)
    k_sum = sum(system.component_stiffness(n) for n in system.component_names)
    assert np.allclose(m_sum.toarray(), system.mass.toarray(), rtol=0, atol=1e-9)
    assert np.allclose(k_sum.toarray(), system.stiffness.toarray(), rtol=0, atol=1e-3)


def test_component_energies_are_quadratic_forms_of_component_matrices(system):
    rng = np.random.default_rng(3)
    x = rng.standard_normal((system.dof, 4))
    kin, strain = system.component_energies(x)
    for c, name in enumerate(system.component_names):
        mc = system.component_mass(name).toarray()
        kc = system.component_stiffness(name).toarray()
        assert np.allclose(kin[c], np.einsum('ik,ij,jk->k', x, mc, x), rtol=1e-10)
        assert np.allclose(strain[c], np.einsum('ik,ij,jk->k', x, kc, x), rtol=1e-10)
        # Each contribution is a mass or stiffness of its own: positive semi-definite.
        assert np.linalg.eigvalsh(mc).min() > -1e-8 * np.abs(mc).max()


@pytest.mark.parametrize('block', [1 << 21, 1])
def test_appendage_energies_stacked_in_blocks_are_the_quadratic_forms(monkeypatch, block):
    """Skylab (appendages of 2 to 8 modes on four modules), stacked whole or one by one."""
    from discus_ros.core.modes import assembly
    from repo_paths import SKYLAB
    monkeypatch.setattr(assembly, 'ENERGY_BLOCK', block)
    system = assemble(load_model(SKYLAB))
    counts = {a.mode_count for a in system.station.appendages}
    assert len(counts) > 1
    x = np.random.default_rng(5).standard_normal((system.dof, 3))
    kin, strain = system.component_energies(x)
    kin1, strain1 = system.component_energies(x[:, 1])
    for c, name in enumerate(system.component_names):
        mc = system.component_mass(name).toarray()
        kc = system.component_stiffness(name).toarray()
        assert np.allclose(kin[c], np.einsum('ik,ij,jk->k', x, mc, x), rtol=1e-10, atol=0)
        assert np.allclose(strain[c], np.einsum('ik,ij,jk->k', x, kc, x), rtol=1e-10, atol=0)
        assert kin1[c] == pytest.approx(kin[c, 1], rel=1e-12)
        assert strain1[c] == pytest.approx(strain[c, 1], rel=1e-12, abs=1e-300)


def test_absolute_coordinates_are_a_congruence_with_the_paper_coordinates(system):
    g = system.kinematic_map
    assert np.allclose((g.T @ system.mass_absolute @ g).toarray(), system.mass.toarray())
    x = np.random.default_rng(4).standard_normal(system.dof)
    assert np.allclose(system.to_absolute(x), g @ x)
    assert np.allclose(system.from_absolute(system.to_absolute(x)), x)


def test_stiffness_is_block_diagonal_in_paper_coordinates(system):
    k = system.stiffness.toarray()
    mask = np.zeros_like(k, dtype=bool)
    for info in system.components:
        mask[info.dofs, info.dofs] = True
    assert np.all(k[~mask] == 0.0)


def test_sturm_count_matches_the_spectrum(system):
    result = solve_modes(system)
    lam = result.omega_rad_s ** 2
    for k in (0, 3, 10):
        # Eigenvalues below a point between mode k and k+1: 6 rigid-body modes + k + 1.
        mid = 0.5 * (lam[k] + lam[k + 1])
        assert count_below(system, mid) == 6 + k + 1


def test_numeric_strings_in_a_matrix_are_rejected():
    from discus_ros.core.errors import ModelError
    from discus_ros.core.model import model_from_dict
    data = load_model(EXAMPLE).raw_copy()
    data['appendages'][0]['modes']['participation'][0][2] = '7.8'
    with pytest.raises(ModelError, match=r"appendage 'WingA', field "
                                         r"'modes.participation\[0\]\[2\]': expected a number"):
        model_from_dict(data, 'x.yaml')
