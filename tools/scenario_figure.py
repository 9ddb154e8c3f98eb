"""
Draw docs/img/docking_loads.png: the interface loads of the Skylab docking scenario.

Runs config/skylab_docking.yaml (the Rescue_CSM capturing at the MDA radial port at
0.03 m/s) with the core scenario runner and plots the capture interface's axial force and
the loads it sends through the station (the CSM's and the ATM's interfaces). Run from the
repository root: ``python tools/scenario_figure.py [-o FILE]``.
"""

import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def main(argv=None):
    """Run the scenario and draw the figure."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('-o', default=os.path.join(ROOT, 'docs', 'img', 'docking_loads.png'))
    args = parser.parse_args(argv)
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    from discus_ros.core.model import load_model
    from discus_ros.core.scenario import load_scenario, run_scenario

    station = load_model(os.path.join(ROOT, 'config', 'skylab.yaml'))
    scenario = load_scenario(os.path.join(ROOT, 'config', 'skylab_docking.yaml'), station)
    series = {}

    def sink(model, rec):
        for k, child in enumerate(rec.interface_names):
            times, loads = series.setdefault(child, ([], []))
            times.extend(rec.times)
            loads.extend(rec.interface_loads[:, k])

    result = run_scenario(station, scenario, 40.0, 0.005, sink=sink, poses=False)
    fig, axes = plt.subplots(2, 1, figsize=(8.0, 6.0), sharex=True)
    t, w = (np.array(v) for v in series['Rescue_CSM'])
    axes[0].plot(t, w[:, 0] / 1e3, color='tab:red', lw=1.0, label='Rescue_CSM capture, $F_x$')
    peak, when = result.load_peaks['Rescue_CSM']
    axes[0].annotate(f'peak {peak[0] / 1e3:.1f} kN at {when[0]:.2f} s', (when[0], peak[0] / 1e3),
                     xytext=(when[0] + 4, peak[0] / 1e3 * 0.8),
                     arrowprops={'arrowstyle': '->', 'lw': 0.8})
    axes[0].set_ylabel('force (kN)')
    axes[0].legend(loc='upper right')
    for child, comp, label, color in (('CSM', 2, 'CSM interface $F_z$', 'tab:blue'),
                                      ('ATM', 2, 'ATM interface $F_z$', 'tab:green'),
                                      ('CSM', 4, 'CSM interface $M_y$ / 10 m', 'tab:purple')):
        t, w = (np.array(v) for v in series[child])
        scale = 10.0 if comp >= 3 else 1.0
        axes[1].plot(t, w[:, comp] / scale / 1e3, lw=0.9, color=color, label=label)
    axes[1].set_ylabel('force (kN)')
    axes[1].set_xlabel('time (s): capture at 10 s, wing drives from 30 s')
    axes[1].legend(loc='upper right', fontsize=8)
    for ax in axes:
        ax.axvline(10.0, color='0.6', lw=0.6, ls='--')
        ax.grid(True, lw=0.3)
    fig.suptitle('Skylab: a CSM-class vehicle capturing at the MDA radial port at 0.03 m/s')
    fig.tight_layout()
    fig.savefig(args.o, dpi=110)
    print(f'wrote {args.o}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
