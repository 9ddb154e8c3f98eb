"""
Draw docs/img/docking_loads.png: the interface loads of the Skylab docking scenario.

A thin caller of ``discus plot scenario`` (docs/pictures.md, "Time histories"): runs
config/skylab_docking.yaml (the Rescue_CSM capturing at the MDA radial port at 0.03 m/s,
the OWS wing drives from 30 s) and draws the capture interface's axial force with the loads
it sends through the station (the CSM's and the ATM's interfaces), the changes marked. Run
from the repository root: ``python tools/scenario_figure.py [-o FILE]``.
"""

import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

#: The command line of the picture (after ``discus``), without ``-o``.
COMMAND = ['plot', 'scenario', os.path.join(ROOT, 'config', 'skylab_docking.yaml'),
           os.path.join(ROOT, 'config', 'skylab.yaml'), '--duration', '40', '--dt', '0.005',
           '--series', 'Rescue_CSM.fx,CSM.fz,ATM.fz,CSM.ty', '--size', '1100x700',
           '--title', 'Skylab: a CSM-class vehicle capturing at the MDA radial port at 0.03 m/s']


def main(argv=None):
    """Run ``discus plot scenario`` for the docking picture; return its exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('-o', default=os.path.join(ROOT, 'docs', 'img', 'docking_loads.png'))
    args = parser.parse_args(argv)
    from discus_ros.cli import main as discus
    return discus(COMMAND + ['-o', args.o])


if __name__ == '__main__':
    sys.exit(main())
