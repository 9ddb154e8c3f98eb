#!/usr/bin/env bash
# Build discus_ros with colcon (ament_python) in a temporary workspace, check the installed
# layout that `ros2 run` / `ros2 launch` use, run `colcon test` and fail on any test failure
# (`colcon test` itself exits 0 when tests fail; `colcon test-result` gives the verdict).
# Needs the environment of tools/setup.sh (sourced here). Extra arguments go to pytest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$root/tools/setup.sh"
ws="$(mktemp -d "${TMPDIR:-/tmp}/discus-colcon.XXXXXX")"
trap 'rm -rf "$ws"' EXIT
mkdir -p "$ws/src/discus_ros"
# A copy of the working tree, so that the build never writes into the checkout.
tar -C "$root" --exclude=./.venv --exclude=./.venv-latest --exclude=./.git --exclude='*.egg-info' \
  --exclude=./build --exclude=./install --exclude=./log --exclude='__pycache__' -cf - . \
  | tar -C "$ws/src/discus_ros" -xf -
cd "$ws"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV"
colcon build --event-handlers console_cohesion- 2>&1 | tail -n 3
prefix="$ws/install/discus_ros"
for f in lib/discus_ros/modal_server lib/discus_ros/response_node \
         share/ament_index/resource_index/packages/discus_ros share/discus_ros/package.xml \
         share/discus_ros/config/discus.yaml share/discus_ros/launch/discus.launch.py; do
  [ -e "$prefix/$f" ] || { echo "colcon: $prefix/$f missing" >&2; exit 1; }
done
# The packaged default model is found in the colcon layout.
AMENT_PREFIX_PATH="$prefix:$VIRTUAL_ENV" python -c \
  'from discus_ros.core.inputs.resources import default_model_path as d; p = str(d()); print("default model:", p); assert "/install/" in p, p'
pytest_args=()
if [ $# -gt 0 ]; then
  pytest_args=(--pytest-args "$@")
fi
colcon test --event-handlers console_cohesion- "${pytest_args[@]}" 2>&1 | tail -n 5
colcon test-result --all --verbose
