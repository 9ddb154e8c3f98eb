"""
Benchmark of the forced response: cost of one step with all loads and poses recovered.

One synthetic station with 20 interfaces (9 secondary modules, 11 appendages)
and 50 recovered poses (10 module frames, 11 mounts, 29 appendage nodes),
about 5,100 elastic modes; the response model retains the lowest 10, 100,
1,000 and 5,000. Per row: one ``step`` (two wrenches held, exact
discretisation cached for the constant step), then the step with every
interface load and pose recovered (arrays, and the dicts the node publishes),
against a direct ``solve_ivp`` (RK45, rtol 1e-8) over the same step of the same
retained modal equations with the same recovery. A direct ``solve_ivp`` of the
full M, C, K equations (no modal reduction) is timed over a few steps.

Then ``discus simulate`` of the Skylab model (config/skylab.yaml when present)
for 1,000 s at 1 kHz, in process and as a whole command.

Run: ``. .venv/bin/activate && python benchmarks/bench_response.py [--quick]``.
"""

import argparse
import os
import platform
import subprocess
import sys
import time

# One BLAS thread: the per-step products are too small to gain from a second thread, and on a
# shared machine OpenBLAS threads spinning for a busy core cost milliseconds per product.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from discus_ros.core.frames import rigid_mass_matrix  # noqa: E402
from discus_ros.core.model import load_model, model_from_dict  # noqa: E402
from discus_ros.core.modes import solve_modes  # noqa: E402
from discus_ros.core.response import (  # noqa: E402
    FLOAT64_RECOVERY_LIMIT, ResponseModel, ResponseSimulator)
import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
sys.path.insert(0, HERE)
from synthetic import physical_participation  # noqa: E402, I100


def bench_station(modes_per_appendage=460, seed=7):
    """Return model data: 10 modules in a tree, 11 appendages, 29 nodes (50 poses)."""
    rng = np.random.default_rng(seed)
    modules = [{'name': 'M0', 'mass': 50000.0, 'center_of_mass': [5.0, 0.0, 0.0],
                'inertia': [4.0e5, 2.0e6, 2.0e6, 0.0, 0.0, 0.0]}]
    for i in range(1, 10):
        mass = float(rng.uniform(2000, 10000))
        k_t, k_r = float(rng.uniform(5e7, 5e8)), float(rng.uniform(1e8, 1e9))
        modules.append({
            'name': f'M{i}', 'parent': f'M{int(rng.integers(0, i))}', 'mass': mass,
            'center_of_mass': [3.0, 0.0, 0.0],
            'inertia': [mass, mass * 12 + mass / 2, mass * 12 + mass / 2, 0.0, 0.0, 0.0],
            'interface': {'position': [float(x) for x in rng.uniform(-5, 5, 3)],
                          'rpy': [float(x) for x in rng.uniform(-np.pi, np.pi, 3)],
                          'stiffness': [k_t, k_t, 2 * k_t, k_r, k_r, 0.5 * k_r]}})
    appendages = []
    n_nodes = 0
    for j in range(11):
        mass = float(rng.uniform(50, 800))
        length = float(rng.uniform(5, 20))
        com = [length / 2, 0.0, 0.0]
        ixx = mass * 2.0
        iyy = mass * length ** 2 / 3 + ixx / 2
        inertia = [ixx, iyy, iyy, 0.0, 0.0, 0.0]
        m6 = rigid_mass_matrix(mass, np.array(com), np.diag(inertia[:3]))
        part = physical_participation(rng, m6, modes_per_appendage)
        freqs = np.sort(rng.uniform(0.1, 40.0, modes_per_appendage))
        count = 3 if j < 7 else 2
        nodes = [{'name': f'n{k}', 'position': [length * (k + 1) / count, 0.0, 0.0],
                  'shapes': (0.1 * rng.standard_normal((modes_per_appendage, 6))).tolist()}
                 for k in range(count)]
        n_nodes += count
        appendages.append({
            'name': f'A{j}', 'parent': f'M{int(rng.integers(0, 10))}', 'mass': mass,
            'center_of_mass': com, 'inertia': inertia,
            'mount': {'position': [float(x) for x in rng.uniform(-4, 4, 3)],
                      'rpy': [float(x) for x in rng.uniform(-np.pi, np.pi, 3)]},
            'modes': {'frequencies_hz': freqs.tolist(), 'participation': part.tolist()},
            'nodes': nodes})
    assert n_nodes == 29
    return {'format_version': 1, 'name': 'Benchmark station', 'modules': modules,
            'appendages': appendages}


def best(fn, number, repeat=5):
    """Return the best mean time (s) of ``number`` calls over ``repeat`` runs."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return min(out)


def modal_ivp_step(model, dt, wrenches):
    """Return a function doing one solve_ivp step of the retained modal equations + recovery."""
    sim = ResponseSimulator(model)
    feed = model.input_vector(model.wrenches(wrenches))
    n = model.n_modal
    n0 = model.rigid_body_modes
    u = feed[:n]
    w2 = model.omega_rad_s ** 2
    d = model.damping
    state = {'y': np.zeros(2 * n)}

    def rhs(_, y):
        return np.concatenate([y[n:], u - d * y[n:] - w2 * y[:n]])

    def step():
        sol = solve_ivp(rhs, (0.0, dt), state['y'], method='RK45', rtol=1e-8, atol=1e-12)
        y = state['y'] = sol.y[:, -1]
        sim.set_modal_state(np.concatenate([y[:n0], y[n:n + n0], y[n0:n], y[n + n0:]]))
        sim.hold_input(feed)
        sim.interface_load_array()
        sim.pose_arrays()

    return step


def full_ivp_step(station, dt, wrenches, zeta=0.005):
    """Return a function doing one solve_ivp step of the full M, C, K equations + recovery."""
    model0 = ResponseModel(station, max_modes=0)
    f = model0.generalised_force(wrenches)
    sysm = model0.system
    m = sysm.mass.toarray()
    k = sysm.stiffness.toarray()
    n = sysm.dof
    # Stiffness-proportional damping of the order of zeta at 1 Hz (a direct model has no modes).
    c = (2 * zeta / (2 * np.pi)) * k
    mk = np.linalg.solve(m, k)
    mc = np.linalg.solve(m, c)
    mf = np.linalg.solve(m, f)
    loads = np.vstack([-mod.interface.stiffness @ np.eye(n)[6 * i:6 * i + 6]
                       for i, mod in enumerate(station.modules[1:], start=1)])
    poses = model0.frames.pose_maps.reshape(-1, n)
    state = {'y': np.zeros(2 * n), 'evals': 0}

    def rhs(_, y):
        state['evals'] += 1
        return np.concatenate([y[n:], mf - mk @ y[:n] - mc @ y[n:]])

    def step():
        sol = solve_ivp(rhs, (0.0, dt), state['y'], method='RK45', rtol=1e-8, atol=1e-12)
        state['y'] = sol.y[:, -1]
        loads @ state['y'][:n]
        poses @ state['y'][:n]

    return step, state, n


def machine():
    """Return a one-line description of this machine."""
    name = platform.processor() or ''
    try:
        with open('/proc/cpuinfo') as fh:
            for line in fh:
                if line.startswith('model name'):
                    name = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    return (f'{name} ({os.cpu_count()} cores), Python {platform.python_version()}, '
            f'numpy {np.__version__}, {time.strftime("%Y-%m-%d")}')


def bench_row(station, modes, count, dtype, dt, wrenches):
    """Print one row of the step table."""
    t0 = time.perf_counter()
    model = ResponseModel(station, modes=modes, max_modes=count, recovery_dtype=dtype)
    t_build = time.perf_counter() - t0
    assert len(model.interface_names) == 20 and len(model.pose_names) == 50
    sim = ResponseSimulator(model)
    sim.step(dt, wrenches)

    def step_only():
        sim.step(dt, wrenches)

    def step_arrays():
        sim.step(dt, wrenches)
        sim.interface_load_array()
        sim.pose_arrays()

    def step_dicts():
        sim.step(dt, wrenches)
        sim.interface_loads()
        sim.poses()

    number = 2000 if count <= 1000 else 300
    t_step = best(step_only, number)
    t_arr = best(step_arrays, number)
    t_dict = best(step_dicts, number)
    ivp = modal_ivp_step(model, dt, wrenches)
    t_ivp = best(ivp, max(5, number // 20), repeat=3)
    size = sum(b.matrix.size for b in model.recovery.blocks)
    auto = np.float64 if size <= FLOAT64_RECOVERY_LIMIT else np.float32
    label = np.dtype(dtype).name + (' (default)' if np.dtype(auto) == np.dtype(dtype) else '')
    print(f'| {model.mode_count:,} | {label} | {t_build:.2f} | '
          f'{t_step * 1e6:.1f} | {t_arr * 1e6:.1f} | {t_dict * 1e6:.1f} | {t_ivp * 1e6:.0f} '
          f'| {t_ivp / t_arr:.0f} |')


def main():
    """Run the benchmark and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='smaller station (quick check)')
    parser.add_argument('--simulate-only', action='store_true',
                        help='only the offline simulate figures')
    parser.add_argument('--periods-only', action='store_true',
                        help='only the per-period integration figures')
    args = parser.parse_args()
    print(machine())
    if args.periods_only:
        bench_periods(args)
        return
    if not args.simulate_only:
        bench_steps(args)
        bench_periods(args)
    bench_simulate()


def bench_steps(args):
    """Print the step-cost table for 10 to 5,000 retained modes."""
    data = bench_station(46 if args.quick else 460)
    station = model_from_dict(data)
    t0 = time.perf_counter()
    modes = solve_modes(station, method='dense')
    t_modes = time.perf_counter() - t0
    print(f'station: {station.dof} DOF, {modes.count} elastic modes (dense eigh {t_modes:.1f} s), '
          f'{len(station.modules) - 1 + len(station.appendages)} interfaces')
    wrenches = {'M3': [100.0, 0.0, 50.0, 0.0, 10.0, 0.0], 'A2/n1': [0.0, 2.0, 1.0, 0.0, 0.0, 0.0]}
    dt = 1e-3
    print('')
    print('| retained modes | recovery | model build s | step us | step + loads + poses '
          '(arrays) us | + dicts us | solve_ivp modal step + recovery us | speed-up |')
    print('| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |')
    counts = [10, 100, 1000, 5000] if not args.quick else [10, 100, 400]
    for count in counts:
        if count > modes.count:
            continue
        for dtype in (np.float64, np.float32):
            bench_row(station, modes, count, dtype, dt, wrenches)
    step, state, n = full_ivp_step(station, dt, wrenches)
    t0 = time.perf_counter()
    steps = 3
    for _ in range(steps):
        step()
    t_full = (time.perf_counter() - t0) / steps
    print('')
    print(f'solve_ivp of the full M, C, K equations ({n:,} DOF, RK45 rtol 1e-8): '
          f'{t_full * 1e3:.0f} ms per 1 ms step ({state["evals"] / steps:.0f} RHS evaluations)')


def bench_period(label, model, wrenches, periods=20000):
    """
    Print the per-period cost of the grid integration, before and after issue 10's point 3.

    Before: every period validated the held wrenches and recomputed their modal input
    (``ResponseSimulator.step`` with the wrench dict). After: the wrenches are checked once
    (``ResponseModel.wrench``) and the input vector is recomputed only when the held set
    changes (``GridIntegrator``); the steady period is ``step_input``. Same run, alternated.
    """
    from discus_ros.core.realtime import GridIntegrator

    period_ns = 1000000
    sim_a = ResponseSimulator(model)
    sim_b = ResponseSimulator(model)
    integ = GridIntegrator(sim_b, period_ns)
    integ.advance(0)
    for frame, w in wrenches.items():
        integ.hold(model.wrench(frame, w), 0)
    held = {f: tuple(w) for f, w in wrenches.items()}

    def before():
        sim_a.step(1e-3, held)

    state = {'k': 0}

    def after():
        state['k'] += 1
        integ.advance_index(state['k'])

    t_before, t_after = [], []
    for _ in range(5):
        t_before.append(best(before, periods // 5, repeat=1))
        t_after.append(best(after, periods // 5, repeat=1))
    assert np.allclose(sim_a.modal_state[:model.rigid_body_modes],
                       sim_b.modal_state[:model.rigid_body_modes], rtol=1e-9, atol=0)
    print(f'| {label} | {model.mode_count:,} | {len(wrenches)} | {min(t_before) * 1e6:.1f} | '
          f'{min(t_after) * 1e6:.1f} | {integ.input_updates} |')


def bench_periods(args):
    """Print the per-period integration cost table (Skylab and the synthetic station)."""
    print('')
    print('Per-period integration (no output), best of 5 alternated batches:')
    print('')
    print('| model | retained modes | wrenches held | before: step(dict) us | '
          'after: GridIntegrator period us | input vector updates |')
    print('| --- | ---: | ---: | ---: | ---: | ---: |')
    skylab = os.path.join(ROOT, 'config', 'skylab.yaml')
    st = load_model(skylab)
    frames = [lp.name for lp in st.load_points][:2] or [st.modules[-1].name]
    model = ResponseModel(st)
    bench_period('Skylab', model, {f: [100.0, 50.0, 20.0, 0.0, 0.0, 10.0] for f in frames})
    station = model_from_dict(bench_station(46 if args.quick else 460))
    model = ResponseModel(station, max_modes=100 if args.quick else 1000)
    bench_period('synthetic', model, {'M3': [100.0, 0.0, 50.0, 0.0, 10.0, 0.0],
                                      'A2/n1': [0.0, 2.0, 1.0, 0.0, 0.0, 0.0]})


def bench_simulate():
    """Print the 1,000 s at 1 kHz figures of the Skylab model (or the example)."""
    print('')
    skylab = os.path.join(ROOT, 'config', 'skylab.yaml')
    if os.path.exists(skylab):
        st = load_model(skylab)
        label = 'config/skylab.yaml'
        frame = st.load_points[0].name if st.load_points else st.modules[-1].name
        path = skylab
    else:
        print('config/skylab.yaml not present: using the example station instead')
        st = load_model(os.path.join(ROOT, 'config', 'example_station.yaml'))
        label = 'config/example_station.yaml'
        frame = 'docking_port'
        path = os.path.join(ROOT, 'config', 'example_station.yaml')
    t0 = time.perf_counter()
    model = ResponseModel(st)
    t_build = time.perf_counter() - t0
    sim = ResponseSimulator(model)

    t0 = time.perf_counter()
    sim.run(1e-3, 1000000, {frame: [100.0, 50.0, 20.0, 0.0, 0.0, 10.0]},
            sink=lambda chunk: None)
    t_run = time.perf_counter() - t0
    sim.reset()
    t0 = time.perf_counter()
    sim.run(1e-3, 1000000, {frame: [100.0, 50.0, 20.0, 0.0, 0.0, 10.0]}, every=10 ** 7,
            poses=False)
    t_loads = time.perf_counter() - t0
    print(f'{label}: {st.dof} DOF, {model.mode_count} modes, {len(model.interface_names)} '
          f'interfaces, {len(model.pose_names)} poses')
    print(f'1,000 s at 1 kHz (10^6 steps): model {t_build:.2f} s; run with every load and '
          f'pose at every step {t_run:.2f} s; with every load (peaks) {t_loads:.2f} s')
    t0 = time.perf_counter()
    subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'simulate', path, '--wrench',
                    f'{frame}=100,50,20,0,0,10', '--duration', '1000', '--dt', '0.001',
                    '--json'], check=True, stdout=subprocess.DEVNULL)
    print(f'whole command `discus simulate {label} --duration 1000 --dt 0.001 --json`: '
          f'{time.perf_counter() - t0:.2f} s wall')


if __name__ == '__main__':
    main()
