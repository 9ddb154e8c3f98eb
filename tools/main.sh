#!/usr/bin/env bash
# The main job: set up .venv, then run the demo: both ROS nodes on the packaged Skylab model,
# get_modes, a docking impulse at the docking port, the resulting interface loads (discus demo).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$root/tools/setup.sh"
discus demo "$@"
