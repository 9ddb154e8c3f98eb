#!/usr/bin/env bash
# The main job: set up .venv, then run the demo: both ROS nodes on the packaged Skylab model,
# get_modes, an impulse at the CSM docking port and its interface loads, then a CSM-class vehicle
# docking at the MDA radial port at 0.03 m/s and its capture load (discus demo).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$root/tools/setup.sh"
discus demo "$@"
