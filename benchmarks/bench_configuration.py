"""
Benchmark of configuration changes: the re-synthesis of a new configuration and the carry-over.

For Skylab (config/skylab.yaml: the Rescue_CSM docking at the MDA radial port, an OWS wing
turned by one articulation step) and a synthetic station of about 1,000 modes (all modes
retained, dense solver) with a visiting vehicle and a driven appendage: the time to build the
response model of the new configuration (modes, damping, load and pose maps: what a cache miss
costs), and the time to carry the state over (``carry_state`` + ``reconfigure``: every change).
Best of 3, in one run.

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
from discus_ros.core.configuration import carry_state, ConfigurationCache  # noqa: E402
from discus_ros.core.model import load_model, model_from_dict  # noqa: E402
from discus_ros.core.response import ResponseSimulator  # noqa: E402
from synthetic import synthetic_station  # noqa: E402


def synthetic_with_vehicle():
    """Return a synthetic station of about 1,000 modes with a vehicle and a drive."""
    data = synthetic_station(1060, modes_per_appendage=24, seed=3)
    data['appendages'][0]['articulation'] = {'axis': [1.0, 0.0, 0.0]}
    data['vehicles'] = [{'name': 'Visitor', 'parent': 'M1', 'mass': 9000.0,
                         'center_of_mass': [3.0, 0.0, 0.0],
                         'inertia': [8000.0, 90000.0, 90000.0, 0, 0, 0],
                         'interface': {'position': [6.0, 0.0, 0.0],
                                       'stiffness': [3e7, 3e7, 3e7, 4e7, 1e7, 1e7]}}]
    return model_from_dict(data)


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


def main():
    """Print the table."""
    print(machine())
    print('')
    print('| station | DOF docked | modes retained | dock: re-synthesis ms | dock: carry-over ms '
          '| articulation step: re-synthesis ms | articulation: carry-over ms |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: |')
    skylab = load_model(os.path.join(ROOT, 'config', 'skylab.yaml'))
    row('Skylab', skylab, 'Rescue_CSM', 'OWS_SA_1', {})
    synth = synthetic_with_vehicle()
    row('synthetic', synth, 'Visitor', 'A0', {'solver': 'dense'})


if __name__ == '__main__':
    main()
