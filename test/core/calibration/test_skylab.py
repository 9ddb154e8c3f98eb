"""
The packaged Skylab model against the paper's Table 1 and Table 2.

The paper's tables are read from config/skylab_paper.yaml
(:mod:`discus_ros.core.calibration.skylab_paper`), as tools/build_skylab.py and
tools/skylab_report.py read them.
"""

from discus_ros.core.calibration import compare_table2, G0, load_paper, summarise
from discus_ros.core.inputs import default_model_path
from discus_ros.core.model import load_model
from discus_ros.core.modes import assemble, solve_modes
import numpy as np
import pytest

#: The paper's tables (config/skylab_paper.yaml), typed once.
PAPER = load_paper()


def table1_components():
    """Return component name -> Table 1 (mass, Ixx, Iyy, Izz), one entry per array."""
    out = {}
    for key, row in PAPER.table1.items():
        names = [key] if row.count == 1 else [f'{key}_{k + 1}' for k in range(row.count)]
        for name in names:
            out[name] = (row.mass,) + row.inertia
    return out


# Table 1: mass (kg) and Ixx, Iyy, Izz about the interface (kgf m s^2), station axes.
TABLE1 = table1_components()
# Documented in docs/skylab.md: modes 11 and 13 swap descriptions.
SWAPPED = {11, 13}


@pytest.fixture(scope='module')
def skylab():
    path = default_model_path()
    assert path.name == 'skylab.yaml'
    station = load_model(path)
    return station, solve_modes(station, count=65)


def test_dof_breakdown(skylab):
    station, result = skylab
    assert station.dof == 96 and result.system.dof == 96
    assert result.rigid_body_modes == 6
    assert [m.name for m in station.modules] == ['OWS', 'ATM', 'CSM']
    counts = {a.name: a.mode_count for a in station.appendages}
    assert counts == {'ATM_SA_1': 6, 'ATM_SA_2': 6, 'ATM_SA_3': 6, 'ATM_SA_4': 6,
                      'OWS_SA_1': 24, 'OWS_SA_2': 24, 'Canister': 6}
    groups = {c.name: c.group for c in station.modules + station.appendages}
    assert groups['OWS'] == 'OWS/AM/MDA' and groups['ATM_SA_3'] == 'ATM Solar Array'
    assert groups['OWS_SA_2'] == 'OWS Solar Array' and groups['Canister'] == 'Canister'


def test_table1_masses_and_converted_inertias(skylab):
    station, result = skylab
    system = assemble(station)
    index = {m.name: i for i, m in enumerate(station.modules)}
    for name, (mass, ixx, iyy, izz) in TABLE1.items():
        comp = station.component(name)
        assert comp.mass == pytest.approx(mass, rel=1e-9), name
        if name in index:
            rot = system.rotation[index[name]]
        else:
            rot = system.rotation[index[comp.parent]] @ comp.mount_rotation
        # Inertia about the interface (module frame origin / mount), in station axes.
        inertia = rot @ comp.inertia @ rot.T
        np.testing.assert_allclose(np.diag(inertia), np.array([ixx, iyy, izz]) * G0,
                                   rtol=2e-4, err_msg=name)
    # The primary's centre of mass is its frame origin (inertia about the centre of mass).
    assert np.allclose(station.primary.center_of_mass, 0.0)
    assert sum(TABLE1[n][0] for n in TABLE1) == pytest.approx(station.total_mass)


def test_table2_group_structure(skylab):
    _, result = skylab
    paper = {row.mode: row.description for row in PAPER.table2}
    assert sorted(paper) == list(range(1, 66))
    ours = {d.mode: d for d in result.descriptions()}
    differ = {m for m, desc in paper.items()
              if desc not in (ours[m].description, ours[m].dominant)}
    assert differ <= SWAPPED, sorted(differ)
    # Same number of modes of each description, and of each group, in the 65.
    for desc in set(paper.values()) - {'Canister'}:
        n_paper = sum(1 for d in paper.values() if d == desc)
        assert sum(1 for d in ours.values() if d.description == desc) == n_paper, desc
    for group in ('ATM Solar Array', 'OWS Solar Array', 'Canister', 'ATM', 'CSM'):
        n_paper = sum(1 for d in paper.values() if d == group or (
            d.startswith(group + ' ') and not d.startswith(group + ' Solar')))
        assert sum(1 for d in ours.values() if d.dominant == group) == n_paper, group
    # Headline modes of the paper: 21 ATM Twisting at 0.983 Hz, 36-37 CSM.
    assert ours[21].description == 'ATM Twisting'
    assert ours[21].frequency_hz == pytest.approx(0.983, rel=0.03)
    assert ours[36].description == ours[37].description == 'CSM Rotation'
    assert ours[55].description == 'Canister Z-Translation'


def test_system_below_cantilever_only_on_the_elastic_support(skylab):
    station, result = skylab
    atm_sa = min(min(a.frequencies_hz) for a in station.appendages
                 if a.group == 'ATM Solar Array')
    ows_sa = min(min(a.frequencies_hz) for a in station.appendages
                 if a.group == 'OWS Solar Array')
    # The paper's lowest cantilever values: the ATM one fixed, the OWS one a lower bound of
    # the calibration (the fit may end a hair above it).
    assert atm_sa == pytest.approx(0.224)
    assert 0.404 - 1e-12 <= ows_sa <= 0.404 * (1 + 1e-4)
    # ATM arrays sit on the elastically mounted ATM: mode 1 may (and does) fall below.
    assert result.frequencies_hz[0] < atm_sa
    # OWS arrays sit on the free primary: their modes cannot go below their cantilever value.
    ows_modes = [d.frequency_hz for d in result.descriptions()
                 if d.dominant == 'OWS Solar Array']
    assert min(ows_modes) >= ows_sa


#: The comparison with Table 2 as of the calibrated config/skylab.yaml (docs/skylab.md): RMS
#: relative frequency difference 1.6268 %, 60 of 65 modes within 3 %, 63 of 65 descriptions
#: (before the ATM interface couplings of issue 12 point 5: 1.7389 %, 59, 63).
#: A model change may improve these, not worsen them.
PINNED_RMS = 0.0163
PINNED_WITHIN_3_PERCENT = 60
PINNED_SAME_DESCRIPTION = 63


def table2_figures(result):
    """Return (RMS relative difference, modes within 3 %, same descriptions) against Table 2."""
    paper_hz = np.array([row.frequency_hz for row in PAPER.table2])
    ours = result.descriptions()[:len(PAPER.table2)]
    assert len(ours) == len(paper_hz) == 65
    rel = np.array([d.frequency_hz for d in ours]) / paper_hz - 1.0
    # The paper's description is ours, or our dominant group (mode 52 names only "Canister").
    same = sum(row.description in (d.description, d.dominant)
               for row, d in zip(PAPER.table2, ours))
    return float(np.sqrt(np.mean(rel ** 2))), int(np.sum(np.abs(rel) <= 0.03)), same


def test_table2_comparison_no_worse_than_pinned(skylab):
    _, result = skylab
    rms, within, same = table2_figures(result)
    assert rms <= PINNED_RMS, f'RMS difference {100 * rms:.4f} %'
    assert within >= PINNED_WITHIN_3_PERCENT
    assert same >= PINNED_SAME_DESCRIPTION
    # The report (tools/skylab_report.py, README and docs/skylab.md) shows the same figures.
    summary = summarise(compare_table2(result))
    assert summary.count == 65
    assert summary.rms_percent == pytest.approx(100.0 * rms, rel=1e-12)
    assert (summary.within, summary.same_description) == (within, same)
