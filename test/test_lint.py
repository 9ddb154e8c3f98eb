"""ament_flake8 and ament_pep257 over the whole package, as ros2/examples' lint tests do."""

import json
import os
import subprocess
import sys

from ament_pep257.main import main as pep257_main
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Package directories checked (paths relative to the package root).
CHECKED = [p for p in ('discus_ros', 'test', 'launch', 'benchmarks', 'setup.py')
           if os.path.exists(os.path.join(ROOT, p))]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    """
    Check PEP 8, import order, quotes and line length (ament_flake8's configuration).

    In a fresh interpreter: flake8 forks its workers, and a fork of this test process,
    which may hold rclpy contexts and DDS threads of the ROS tests run before, can crash
    in the child's garbage collector (seen: a segfault, then the pool restarting
    crashed workers for ever).
    """
    code = ('import json, sys\n'
            'from ament_flake8.main import main_with_errors\n'
            'rc, errors = main_with_errors(argv=sys.argv[1:])\n'
            'print(json.dumps([rc, errors]))\n')
    proc = subprocess.run([sys.executable, '-c', code, *CHECKED], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rc, errors = json.loads(proc.stdout.strip().splitlines()[-1])
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)


@pytest.mark.pep257
@pytest.mark.linter
def test_pep257():
    """Check docstrings (ament_pep257's configuration)."""
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        rc = pep257_main(argv=CHECKED)
    finally:
        os.chdir(cwd)
    assert rc == 0, 'Found code style errors / warnings'
