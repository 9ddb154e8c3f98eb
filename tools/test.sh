#!/usr/bin/env bash
# Set up .venv, then run the whole test suite. Exits non-zero when any test fails.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$root/tools/setup.sh"
cd "$root"
python -m pytest test -p no:cacheprovider "$@"
