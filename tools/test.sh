#!/usr/bin/env bash
# Set up .venv (the locked versions, requirements-lock.txt), run the whole test suite, then
# build the package with colcon in a temporary workspace and run, from the installed layout,
# the lint tests and the ROS tests of the package plumbing (messages, parameter tables, node
# start-up; judged by `colcon test-result`). The multi-process node tests run once, in the
# first stage.
# `--latest` (first argument): the same in .venv-latest, set up without the lock on the newest
# versions the requirements allow (tools/refresh_lock.sh writes the lock from such a run).
# Exits non-zero when any test fails. Other arguments go to the first pytest run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ "${1:-}" = --latest ]; then
  shift
  export DISCUS_LATEST=1
fi
# shellcheck disable=SC1091
. "$root/tools/setup.sh"
cd "$root"
python -m pytest test -p no:cacheprovider "$@"
bash tools/colcon_test.sh test/test_lint.py test/ros/test_ros_convert.py test/ros/test_node_common.py
