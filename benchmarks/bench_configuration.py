"""
Benchmark of configuration changes: the re-synthesis of a new configuration and the carry-over.

For Skylab (config/skylab.yaml: the Rescue_CSM docking at the MDA radial port, an OWS wing
turned by one articulation step) and a synthetic station of about 1,000 modes (all modes
retained, dense solver) with a visiting vehicle and a driven appendage: the time to build the
response model of the new configuration (modes, damping, load and pose maps: what a cache miss
costs), and the time to carry the state over (``carry_state`` + ``reconfigure``: every change).
Best of 3, in one run.

With the re-synthesis in a worker process
(:class:`~discus_ros.core.realtime.resynthesis_worker.ModelWorker`, what the response node does
by default), a second table: the wall time of a docking request (build in the worker +
transfer), the CPU time of the calling thread (the pipe reads and the unpickling: an upper
bound of the GIL it holds, in pieces), the model's size (its arrays out of band, the rest in
the pickle stream) and the unpickling time.

Run: ``. .venv/bin/activate && python benchmarks/bench_configuration.py``.
"""

import os
import sys
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

from bench_response import machine  # noqa: E402
from discus_ros.core.model import load_model, model_from_dict  # noqa: E402
from discus_ros.core.realtime import ModelWorker  # noqa: E402
from discus_ros.core.response import carry_state, ConfigurationCache  # noqa: E402
from discus_ros.core.response import ResponseSimulator  # noqa: E402
from synthetic import synthetic_station  # noqa: E402


def synthetic_with_vehicle():
    """Return a synthetic station of about 1,000 modes with a vehicle and a drive."""
    return model_from_dict(synthetic_with_vehicle_data())


def synthetic_with_vehicle_data():
    """Return the model data of :func:`synthetic_with_vehicle` (vehicle Visitor, drive A0)."""
    data = synthetic_station(1060, modes_per_appendage=24, seed=3)
    data['appendages'][0]['articulation'] = {'axis': [1.0, 0.0, 0.0]}
    data['vehicles'] = [{'name': 'Visitor', 'parent': 'M1', 'mass': 9000.0,
                         'center_of_mass': [3.0, 0.0, 0.0],
                         'inertia': [8000.0, 90000.0, 90000.0, 0, 0, 0],
                         'interface': {'position': [6.0, 0.0, 0.0],
                                       'stiffness': [3e7, 3e7, 3e7, 4e7, 1e7, 1e7]}}]
    return data


def best(fn, repeat=3):
    """Return the best time (s) of ``repeat`` calls of ``fn``."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def row(label, station, vehicle, appendage, options):
    """Print the row of one station."""
    cache = ConfigurationCache(station, options)
    base = cache.initial
    model = cache.model(base)
    sim = ResponseSimulator(model)
    sim.step(0.5, {model.frame_names[0]: [1000.0, 0, 0, 0, 0, 100.0]})
    docked = base.with_vehicle(vehicle)
    turned = base.with_angle(appendage, base.angle(appendage) + 0.0175)

    def build(conf):
        def run():
            fresh = ConfigurationCache(station, options)
            fresh.model(conf)
        return run

    t_dock = best(build(docked))
    t_turn = best(build(turned))
    new_dock = cache.model(docked)
    new_turn = cache.model(turned)

    def carry(new, **kw):
        def run():
            x, v = carry_state(model, new, *sim.modal_coordinates(), **kw)
            ResponseSimulator(new).reconfigure(new, x, v)
        return run

    c_dock = best(carry(new_dock, capture={vehicle: [-0.03, 0, 0, 0, 0, 0]}))
    c_turn = best(carry(new_turn, old_rates={appendage: 0.001}, new_rates={appendage: 0.001}))
    print(f'| {label} | {new_dock.system.dof} | {new_dock.mode_count:,} | '
          f'{t_dock * 1e3:.0f} | {c_dock * 1e3:.2f} | {t_turn * 1e3:.0f} | '
          f'{c_turn * 1e3:.2f} |')


def worker_row(label, station, vehicle, options, worker):
    """Print the worker row of one station: request wall time, sizes, unpickling."""
    import pickle
    cache = ConfigurationCache(station, options)
    docked = cache.initial.with_vehicle(vehicle)
    worker.build(station, cache.initial, options)         # the station sent, the worker warm
    t_request = best(lambda: worker.build(station, docked, options))
    cpu = []
    for _ in range(3):
        c0 = time.thread_time()
        worker.build(station, docked, options)
        cpu.append(time.thread_time() - c0)
    model = cache.model(docked)
    buffers = []
    data = pickle.dumps(model, protocol=5, buffer_callback=buffers.append)
    raws = [bytearray(b.raw()) for b in buffers]
    t_loads = best(lambda: pickle.loads(data, buffers=raws), repeat=5)
    t_inband = best(lambda: pickle.loads(pickle.dumps(model, protocol=5)), repeat=3)
    print(f'| {label} | {t_request * 1e3:.0f} | {worker.last_seconds * 1e3:.0f} | '
          f'{min(cpu) * 1e3:.1f} | {sum(len(r) for r in raws) / 2 ** 20:.1f} MB in '
          f'{len(raws)} arrays + {len(data) / 1e3:.0f} kB | {t_loads * 1e3:.2f} | '
          f'{t_inband * 1e3:.1f} |')


def main():
    """Print the tables."""
    print(machine())
    print('')
    print('| station | DOF docked | modes retained | dock: re-synthesis ms | dock: carry-over ms '
          '| articulation step: re-synthesis ms | articulation: carry-over ms |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: |')
    skylab = load_model(os.path.join(ROOT, 'config', 'skylab.yaml'))
    row('Skylab', skylab, 'Rescue_CSM', 'OWS_SA_1', {})
    synth = synthetic_with_vehicle()
    row('synthetic', synth, 'Visitor', 'A0', {'solver': 'dense'})
    print('')
    print('| station | dock in the worker: request ms (wall) | of which the build ms | '
          'CPU of the calling thread ms | model transferred | unpickling here ms '
          '(out-of-band arrays) | unpickling ms, arrays in the stream (for comparison) |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: |')
    worker = ModelWorker(start=True)
    try:
        worker_row('Skylab', skylab, 'Rescue_CSM', {}, worker)
        worker_row('synthetic', synth, 'Visitor', {'solver': 'dense'}, worker)
    finally:
        worker.close()


if __name__ == '__main__':
    main()
