#!/usr/bin/env bash
# Create (or update) the virtual environment .venv with everything discus_ros needs:
# the ROS 2 Jazzy wheels, numpy, scipy, pyyaml, the test and lint tools, and the package itself,
# at the exact versions of requirements-lock.txt (pip constraints: the versions the suite was
# verified with, transitive dependencies included). Sourced by tools/main.sh and tools/test.sh;
# safe to run again: it reinstalls when requirements*.txt, the lock or setup.py change.
# Debian's chromium (the headless browser test/cli/test_cli_view.py opens `discus view`'s page
# in) is installed with apt-get when it is missing: as root directly, else through a sudo that
# needs no password; without either it says so on stderr and goes on (that test then fails).
# With DISCUS_LATEST=1 (tools/test.sh --latest) it sets up .venv-latest instead, without the
# lock, upgraded to the newest versions the requirements allow every time.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
python="${PYTHON:-python3}"
if [ "${DISCUS_LATEST:-0}" = 1 ]; then
  venv=.venv-latest
else
  venv=.venv
fi
if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv"
fi
# shellcheck disable=SC1091
. "$venv/bin/activate"
quiet_pip() {
  python -m pip install --quiet --disable-pip-version-check "$@" 2>&1 \
    | grep -v "is ignored: it is neither a file nor a directory" || true
}
stamp="$venv/.discus-requirements"
if [ "$venv" = .venv-latest ]; then
  quiet_pip --upgrade --upgrade-strategy eager -r requirements-dev.txt
  quiet_pip --no-deps -e .
  python -c 'import numpy, scipy, yaml, rclpy' || { echo "setup: installation failed" >&2; exit 1; }
else
  want="$(cat requirements.txt requirements-dev.txt requirements-lock.txt setup.py \
    | sha256sum | cut -d' ' -f1)"
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    quiet_pip -c requirements-lock.txt -r requirements-dev.txt
    quiet_pip --no-deps -e .
    python -c 'import numpy, scipy, yaml, rclpy' || { echo "setup: installation failed" >&2; exit 1; }
    # The lock holds: every locked distribution that is installed has its locked version.
    python - <<'EOF' || { echo "setup: .venv does not match requirements-lock.txt" >&2; exit 1; }
import importlib.metadata as md
import sys
bad = []
for line in open('requirements-lock.txt'):
    line = line.split('#')[0].strip()
    if line:
        name, version = line.split('==')
        try:
            have = md.version(name)
        except md.PackageNotFoundError:
            continue          # a dependency the requirements no longer pull in
        if have != version:
            bad.append(f'{name} {have} (locked {version})')
if bad:
    print('setup: not the locked versions: ' + ', '.join(bad), file=sys.stderr)
    sys.exit(1)
EOF
    echo "$want" > "$stamp"
  fi
fi
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then
    apt=(env DEBIAN_FRONTEND=noninteractive apt-get)
  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    apt=(sudo -n env DEBIAN_FRONTEND=noninteractive apt-get)
  else
    apt=()
  fi
  if [ "${#apt[@]}" -gt 0 ]; then
    echo "setup: installing chromium (apt-get; the browser of test/cli/test_cli_view.py)" >&2
    { "${apt[@]}" update -qq && "${apt[@]}" install -y -qq --no-install-recommends chromium; } \
      >/dev/null 2>&1 || echo "setup: apt-get could not install chromium" >&2
  else
    echo "setup: chromium is missing and this is not root (no sudo): apt-get install" \
      "chromium as root, or test/cli/test_cli_view.py fails" >&2
  fi
fi
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
