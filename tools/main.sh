#!/usr/bin/env bash
# The main job: set up .venv, then show the modes of the packaged Skylab model.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$root/tools/setup.sh"
discus modes "$@"
