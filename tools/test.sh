#!/usr/bin/env bash
# Set up .venv, run the whole test suite, then build the package with colcon in a temporary
# workspace and run the ROS and lint tests there (judged by `colcon test-result`).
# Exits non-zero when any test fails. Extra arguments go to the first pytest run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$root/tools/setup.sh"
cd "$root"
python -m pytest test -p no:cacheprovider "$@"
bash tools/colcon_test.sh test/test_lint.py test/ros
