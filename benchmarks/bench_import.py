"""
Benchmark: ``discus import`` of a 50,000-DOF component (sparse), lowest 50 cantilever modes.

The component is a flat grillage of 3D beam elements (the repository's FE
reference element, test/fe_reference.py), 100 x 83 grids = 49,800 DOF,
clamped along one edge (83 boundary grids tied rigidly to the mount). Its
sparse M and K are written with ``scipy.sparse.save_npz`` and the grid table
as CSV; the timed part is what ``discus import`` does: read the files, check
them (symmetry, mass definiteness, Sturm and pivot checks of the clamped
stiffness), solve the lowest 50 clamped modes by shift-invert Lanczos,
participation, rigid mass, labels, nodes and the component checks. Run:
``python benchmarks/bench_import.py``. Target: under 10 s on this machine.
"""

import os
from pathlib import Path
import platform
import sys
import tempfile
import time

from discus_ros.core.fe import component_checks, load_component
import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from fe_reference import frame_element_local  # noqa: E402, I100

PROPS = {'e_mod': 7.0e10, 'g_mod': 2.6e10, 'area': 2.0e-4, 'iy': 2.0e-9, 'iz': 2.0e-9,
         'j_torsion': 3.0e-9, 'rho': 2700.0}


def grillage(nx=100, ny=83, spacing=0.1):
    """Return (K, M, positions, edge ids) of a flat grillage, beams along x and y."""
    xy = np.array([(i * spacing, j * spacing, 0.0) for i in range(nx) for j in range(ny)])
    node = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, kv, mv = [], [], [], []
    kl, ml = frame_element_local(spacing, **PROPS)
    # Local axes: along x (y up in plane) and along y (x' = y, y' = -x).
    rot_x = np.eye(3)
    rot_y = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    blocks = {}
    for name, lam in (('x', rot_x), ('y', rot_y)):
        t = np.kron(np.eye(4), lam)
        blocks[name] = (t.T @ kl @ t, t.T @ ml @ t)
    pairs = [('x', node[i, j], node[i + 1, j]) for i in range(nx - 1) for j in range(ny)] + \
        [('y', node[i, j], node[i, j + 1]) for i in range(nx) for j in range(ny - 1)]
    for name, a, b in pairs:
        dof = np.concatenate([6 * a + np.arange(6), 6 * b + np.arange(6)])
        ke, me = blocks[name]
        rows.append(np.repeat(dof, 12))
        cols.append(np.tile(dof, 12))
        kv.append(ke.ravel())
        mv.append(me.ravel())
    n = 6 * nx * ny
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    k = sp.csc_matrix((np.concatenate(kv), (rows, cols)), shape=(n, n))
    m = sp.csc_matrix((np.concatenate(mv), (rows, cols)), shape=(n, n))
    return k, m, xy, [int(v) + 1 for v in node[0]]


def cpu_name():
    """Return the CPU model name."""
    try:
        for line in open('/proc/cpuinfo'):
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def main():
    """Build the component, write it, time the import."""
    k, m, xy, edge = grillage()
    with tempfile.TemporaryDirectory(prefix='discus-bench-import-') as tmp:
        sp.save_npz(os.path.join(tmp, 'M.npz'), m)
        sp.save_npz(os.path.join(tmp, 'K.npz'), k)
        with open(os.path.join(tmp, 'grids.csv'), 'w') as fh:
            fh.write('id,x,y,z\n')
            fh.writelines(f'{i + 1},{p[0]:.6g},{p[1]:.6g},{p[2]:.6g}\n' for i, p in
                          enumerate(xy))
        spec = {'format': 'matrices', 'mass': os.path.join(tmp, 'M.npz'),
                'stiffness': os.path.join(tmp, 'K.npz'),
                'grids': os.path.join(tmp, 'grids.csv'), 'boundary': edge, 'mode_count': 50,
                'units': 'SI',
                'reference_point': [0.0, 4.1, 0.0]}
        t0 = time.perf_counter()
        model = load_component(spec)
        report = component_checks(model)
        elapsed = time.perf_counter() - t0
        loads = model_file_loads(tmp, spec)
    print(f'Machine: {cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}')
    print(f'Component: {k.shape[0]} DOF, {k.nnz} stiffness non-zeros, {len(edge)} boundary '
          f'grids tied to the mount')
    print(f'Import of the lowest 50 cantilever modes ({model.method}): {elapsed:.2f} s '
          f'(target < 10 s); checks {"ok" if report["passed"] else report["failures"]}')
    print(f'Modes 1-5 (Hz): {", ".join(f"{f:.4f}" for f in model.frequencies_hz[:5])}; '
          f'mode 50: {model.frequencies_hz[-1]:.4f} Hz; labels {", ".join(model.labels[:4])}')
    print('Model file with this component as an fe: source, load_model (s), alternately with '
          'an empty cache and with the entry of the previous load (discus_ros.core.fe.cache):')
    for kind, times in loads.items():
        print(f'  {kind}: best {min(times):.3f}, median {sorted(times)[len(times) // 2]:.3f} '
              f'({len(times)} runs)')


def model_file_loads(tmp, spec, rounds=3):
    """Time ``load_model`` of a hub carrying the component, cold and warm, side by side."""
    import shutil
    import yaml
    from discus_ros.core.model import load_model
    path = os.path.join(tmp, 'station.yaml')
    with open(path, 'w') as fh:
        yaml.safe_dump({'name': 'grillage station', 'modules': [
            {'name': 'hub', 'mass': 500.0, 'center_of_mass': [0, 0, 0],
             'inertia': [90, 110, 130, 0, 0, 0]}], 'appendages': [
            {'name': 'grillage', 'parent': 'hub', 'mount': {'position': [1.0, 0, 0]},
             'fe': dict(spec, boundary=[int(b) for b in spec['boundary']])}]}, fh)
    cache = os.path.join(tmp, 'cache')
    os.environ['DISCUS_CACHE_DIR'] = cache
    times = {'cold (reduced)': [], 'warm (cached)': []}
    for _ in range(rounds):
        shutil.rmtree(cache, ignore_errors=True)
        for kind in times:
            t0 = time.perf_counter()
            load_model(path)
            times[kind].append(time.perf_counter() - t0)
    return times


if __name__ == '__main__':
    main()
