"""
Benchmark of the flexible plant (issue 14): export and frequency response of large stations.

Two synthetic stations, 20 inputs and 100 outputs each:

* the station of ``bench_response.py`` (5,120 DOF: 10 modules, 11 appendages, 20
  interfaces, 50 pose frames), the lowest 1,000 elastic modes retained (plus the
  6 rigid-body modes: 2,012 states). Inputs: M0, M3 and A2/n1 in full, A7/n0 fx
  and fz; outputs: the loads of 10 interfaces, the poses of 5 frames, one
  velocity and 4 acceleration components. The eigen-solution is timed once on
  its own (it is the modes' cost, not the plant's); the export is the response
  model from those modes, the plant (with the mode descriptions) and the .npz
  file. Then the .mat file, the exact discretisation, and the frequency response
  at 1,000 frequencies in modal form against a direct complex solve of the same
  state-space model at 10 frequencies (scaled to 1,000).
* ``synthetic.py``'s 1,000-DOF station (990 DOF, 5 modules, 40 appendages, all
  984 elastic modes): the whole export from the model data (modes, response
  model, plant, .npz), as ``discus plant`` does it after reading the file.

Run: ``. .venv/bin/activate && python benchmarks/bench_plant.py [--quick]``.
"""

import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

from bench_response import bench_station, machine  # noqa: E402
from discus_ros.commands.plant import write_plant  # noqa: E402
from discus_ros.core.model import model_from_dict  # noqa: E402
from discus_ros.core.modes import ModalResult, solve_modes  # noqa: E402
from discus_ros.core.plant import plant  # noqa: E402
from discus_ros.core.response import ResponseModel  # noqa: E402
import numpy as np  # noqa: E402
from synthetic import synthetic_station  # noqa: E402, I100

INPUTS = ['M0', 'M3', 'A2/n1', 'A7/n0:fx,fz']


def outputs(model):
    """Return the 100 output specs: 10 loads, 5 poses, 1 velocity, 4 acceleration components."""
    out = [f'load:{c}' for c in model.interface_names[:10]]
    out += [f'pose:{f}' for f in ('M1', 'M4', 'A0', 'A3/n2', 'A9/n1')]
    out += ['velocity:M5', 'acceleration:A1/n0:ax,ay,az,alpha_z']
    return out


def timed(fn, repeat=3):
    """Return (best time in s, result of that call) of ``repeat`` calls."""
    best, result = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t = time.perf_counter() - t0
        if t < best:
            best, result = t, out
    return best, result


def fresh(modes):
    """Return a copy of a ModalResult without its cached mode descriptions."""
    return ModalResult(modes.system, modes.frequencies_hz, modes.shapes, modes.rigid_body_shapes,
                       modes.method)


def main():
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='100 retained modes')
    args = parser.parse_args()
    count = 100 if args.quick else 1000
    print(machine())
    station = model_from_dict(bench_station(46 if args.quick else 460))
    t_solve, modes = timed(lambda: solve_modes(station, count=count), repeat=1)
    rows = [(f'eigen-solution, lowest {count:,} modes of {station.dof:,} DOF (sparse; once)',
             t_solve)]
    tmp = tempfile.mkdtemp()
    npz = os.path.join(tmp, 'plant.npz')

    def export():
        t0 = time.perf_counter()
        model = ResponseModel(station, modes=fresh(modes), recovery_dtype=np.float64)
        t1 = time.perf_counter()
        p = plant(model, INPUTS, outputs(model))
        t2 = time.perf_counter()
        write_plant(p, npz)
        return p, {'model': t1 - t0, 'plant': t2 - t1, 'write': time.perf_counter() - t2}

    t_export, (p, parts) = timed(export)
    assert p.mode_count == count + 6 and len(p.input_names) == 20 and len(p.output_names) == 100
    rows.append(('**export**: response model + plant + .npz', t_export))
    rows.append(('  response model from the modes (maps, static correction)', parts['model']))
    rows.append(('  plant (signals, A, B, C, D, mode descriptions)', parts['plant']))
    rows.append((f'  write .npz ({os.path.getsize(npz) / 2 ** 20:.0f} MiB)', parts['write']))
    mat = os.path.join(tmp, 'plant.mat')
    t_mat, _ = timed(lambda: write_plant(p, mat))
    rows.append((f'write .mat ({os.path.getsize(mat) / 2 ** 20:.0f} MiB)', t_mat))
    t_disc, _ = timed(lambda: p.discretise(1e-3))
    rows.append(('discretise (exact zero-order hold)', t_disc))
    elastic = p.frequencies_hz[p.frequencies_hz > 0]
    freqs = np.geomspace(elastic[0] / 5, elastic[-1] * 1.5, 1000)
    t_fr, resp = timed(lambda: p.frequency_response(freqs))
    rows.append(('**frequency response**, 1,000 frequencies, modal form', t_fr))
    # The same model by a direct complex solve of (sI - A) x = B at 10 frequencies.
    probe = freqs[::100]
    t0 = time.perf_counter()
    direct = []
    for f in probe:
        s = 2j * np.pi * f
        x = np.linalg.solve(s * np.eye(p.A.shape[0]) - p.A, p.B.astype(complex))
        direct.append(p.C @ x + p.D)
    t_direct = (time.perf_counter() - t0) / len(probe) * len(freqs)
    rows.append(('direct solve of C (sI - A)^-1 B + D, scaled to 1,000 frequencies', t_direct))
    err = np.max(np.abs(np.array(direct) - resp.response[::100])) / np.max(np.abs(direct))

    small = synthetic_station(100 if args.quick else 1000)

    def whole():
        st = model_from_dict(small)
        names = [m.name for m in st.modules]
        ins = [names[0], names[1], names[2], f'{names[3]}:fx,mz']
        children = [m.name for m in st.modules[1:]] + [a.name for a in st.appendages]
        outs = [f'load:{c}' for c in children[:15]] + [f'pose:{names[4]}',
                                                       f'velocity:{children[-1]}:vx,vy,wx,wz']
        q = plant(st, ins, outs, max_modes=st.dof)         # every elastic mode
        write_plant(q, npz)
        return st, q

    t_whole, (st, q) = timed(whole)
    assert len(q.input_names) == 20 and len(q.output_names) == 100
    rows.append((f'**export, synthetic {st.dof:,} DOF** ({q.mode_count - 6} elastic modes): '
                 'model, modes, response model, plant, .npz', t_whole))
    print(f'station: {station.dof:,} DOF; plant: {len(p.state_names):,} states, '
          f'{len(p.input_names)} inputs, {len(p.output_names)} outputs; modal form against the '
          f'direct solve: {err:.1e} (largest difference / largest response)')
    print('')
    print('| step | s |')
    print('| --- | ---: |')
    for label, t in rows:
        print(f'| {label} | {t:.3f} |')
    for name in (npz, mat):
        os.remove(name)
    os.rmdir(tmp)


if __name__ == '__main__':
    main()
