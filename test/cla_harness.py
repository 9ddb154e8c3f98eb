"""
pyYeti's coupled-loads test data of the outboard superelement, and pyYeti's own step run of it.

``cla_file`` names a file of pyyeti/tests/cla_test_data (pyYeti imported when called: a test
module skips first when it is missing); ``hub_outboard`` writes a model file of a hub carrying
the outboard through an ``fe:`` source; ``pyyeti_step_run`` is the reference the recovery tests
compare with: the coupled system assembled from the OP4 matrices (the hub's rigid mass plus
``T^T M_bb T`` and ``T^T M_bq``, T pyYeti's rigid-body vectors of the boundary about
:data:`REF`), its free-free modes, the modal step response by ``pyyeti.ode.SolveUnc`` and a
data-recovery matrix ``[0, R_q] Phi`` applied by pyYeti's CLA data recovery (``cla.DR_Def``,
``cla.DR_Event``, ``DR_Results.time_data_recovery``). None of it is discus_ros code.
"""

import os

import numpy as np

#: The outboard's mount point, FE frame (mm): the centre of its four boundary grids.
REF = [600.0, 150.0, 150.0]


def cla_file(name):
    """Return the path of a file of pyYeti's cla_test_data."""
    import pyyeti
    return os.path.join(os.path.dirname(pyyeti.__file__), 'tests', 'cla_test_data', name)


def hub_outboard(tmp_path, fe_extra, hub_mass=5.0, hub_inertia=0.02):
    """Write a hub carrying the outboard (``fe:`` op4 source and ``fe_extra``); return it."""
    path = tmp_path / 'hub_outboard.yaml'
    path.write_text(
        'name: hub and outboard\nmodules:\n'
        f'  - {{name: hub, mass: {hub_mass}, center_of_mass: [0, 0, 0], '
        f'inertia: [{hub_inertia}, {hub_inertia}, {hub_inertia}, 0, 0, 0]}}\n'
        'appendages:\n  - name: outboard\n    parent: hub\n    mount: {position: [0, 0, 0]}\n'
        f'    fe: {{format: op4, file: {cla_file("outboard.op4")}, '
        f'boundary_grids: {cla_file("outboard.asm")}, units: mm-kg-s, {fe_extra}}}\n')
    return path


def pyyeti_step_run(recovery_q, force_fe, hub_mass, hub_inertia, dt, steps, units):
    """
    Return (times, recovered history (rows, steps + 1)) of a held hub load, by pyYeti.

    ``recovery_q`` (rows, 22) is a recovery matrix's modal columns (FE units), ``force_fe``
    the six hub load components (mN, mN mm), ``units`` the recovered rows' units (a label).
    """
    import scipy.linalg as sla
    from pyyeti import cla, ode
    from pyyeti.nastran import bulk, n2p, op4
    mats = op4.read(cla_file('outboard.op4'))
    mxx, kxx = mats['mxx'], mats['kxx']
    ub = bulk.asm2uset(cla_file('outboard.asm'))[0].iloc[:24]      # no SPOINTs
    t = n2p.rbgeom_uset(ub, REF)                       # boundary DOF from the hub's motion
    n = 6 + 22
    mass = np.zeros((n, n))
    hub = np.diag([hub_mass] * 3 + [hub_inertia * 1e6] * 3)       # kg, kg mm^2
    mass[:6, :6] = hub + t.T @ mxx[:24, :24] @ t
    mass[:6, 6:] = t.T @ mxx[:24, 24:]
    mass[6:, :6] = mass[:6, 6:].T
    mass[6:, 6:] = mxx[24:, 24:]
    stiff = np.zeros((n, n))
    stiff[6:, 6:] = kxx[24:, 24:]
    lam, phi = sla.eigh(stiff, mass)
    lam[:6] = 0.0                                      # the six rigid-body modes
    force = np.zeros((n, steps + 1))
    force[:6] = np.asarray(force_fe)[:, None]
    sol = ode.SolveUnc(None, np.zeros(n), lam, dt).tsolve(phi.T @ force, static_ic=0)
    rows = len(recovery_q)
    drm = np.hstack([np.zeros((rows, 6)), recovery_q]) @ phi      # relative to the boundary
    drdefs = cla.DR_Def({'se': 0})

    @cla.DR_Def.addcat
    def _():
        name = 'drm'
        desc = 'Outboard data recovery relative to its boundary'
        labels = [f'Row {i + 1}' for i in range(rows)]
        drms = {'drm': drm}
        drfunc = "Vars[se]['drm'] @ sol.d"
        histpv = 'all'
        drdefs.add(name=name, desc=desc, units=units, labels=labels, drms=drms,
                   drfunc=drfunc, histpv=histpv)

    event = cla.DR_Event()
    event.add(None, drdefs)
    results = event.prepare_results('discus', 'step')
    sol = event.apply_uf(sol, None, np.zeros(n), lam, 6, None)
    results.time_data_recovery(sol, None, 'step', event, 1, 0, dosrs=False)
    return sol[(1, 1, 1, 1)].t, results['drm'].hist[0]
