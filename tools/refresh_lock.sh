#!/usr/bin/env bash
# Refresh requirements-lock.txt to the newest versions: set up .venv-latest without the lock
# and run every test there (tools/test.sh --latest); only when all of it passes, write the
# lock from what .venv-latest holds (tools/freeze_lock.py). Then review `git diff
# requirements-lock.txt`, run `bash tools/test.sh` (it reinstalls .venv from the new lock)
# and commit the lock. Extra arguments go to the first pytest run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash tools/test.sh --latest "$@"
.venv-latest/bin/python tools/freeze_lock.py > requirements-lock.txt.new
mv requirements-lock.txt.new requirements-lock.txt
echo "refresh_lock: requirements-lock.txt written from the green run in .venv-latest:"
sed -n 3p requirements-lock.txt
