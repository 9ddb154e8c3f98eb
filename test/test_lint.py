"""ament_flake8 and ament_pep257 over the whole package, as ros2/examples' lint tests do."""

import os

from ament_flake8.main import main_with_errors
from ament_pep257.main import main as pep257_main
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Package directories checked (paths relative to the package root).
CHECKED = [p for p in ('discus_ros', 'test', 'launch', 'benchmarks', 'setup.py')
           if os.path.exists(os.path.join(ROOT, p))]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    """Check PEP 8, import order, quotes and line length (ament_flake8's configuration)."""
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        rc, errors = main_with_errors(argv=CHECKED)
    finally:
        os.chdir(cwd)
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
