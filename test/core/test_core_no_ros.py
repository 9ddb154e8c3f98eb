"""
The numerical core and the ``discus modes`` command import no ROS package.

Each check runs in a fresh interpreter so that modules other tests imported
(rclpy for the node tests) cannot hide an import.
"""

import os
import pkgutil
import subprocess
import sys

import discus_ros.core
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: Every module of the core, its sub-packages walked (a moved module cannot escape).
CORE_MODULES = sorted(m.name for m in pkgutil.walk_packages(discus_ros.core.__path__,
                                                            'discus_ros.core.'))
#: The core's packages and ground modules, each with its modules: one interpreter each.
CORE_UNITS = {}
for _name in CORE_MODULES:
    CORE_UNITS.setdefault('.'.join(_name.split('.')[:3]), []).append(_name)
ROS_PREFIXES = ('rclpy', 'rosidl', 'rcl_interfaces', 'geometry_msgs', 'std_msgs',
                'std_srvs', 'builtin_interfaces', 'diagnostic_msgs', 'visualization_msgs',
                'ament_index_python', 'launch', 'rmw')

PROBE = """
import importlib, sys
for name in sys.argv[1:]:
    importlib.import_module(name)
prefixes = {prefixes!r}
ros = sorted(m for m in sys.modules if m.split('.')[0] in prefixes)
print(' '.join(ros))
""".format(prefixes=ROS_PREFIXES)


def imported_ros_modules(*modules, run=None):
    """Import ``modules`` (and run code) in a fresh interpreter; return the ROS ones loaded."""
    code = PROBE + (run or '')
    proc = subprocess.run([sys.executable, '-c', code, *modules], capture_output=True,
                          text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


def test_core_module_list_is_complete():
    for name in ('errors', 'frames', 'model.parse', 'modes.assembly', 'modes.solve',
                 'inputs.resources', 'fe.readers', 'realtime.resynthesis_worker',
                 'control.loop', 'vibration.response', 'peaks.sampling'):
        assert f'discus_ros.core.{name}' in CORE_MODULES
    assert len(CORE_MODULES) > 70


@pytest.mark.parametrize('unit', sorted(CORE_UNITS))
def test_core_module_imports_no_ros(unit):
    assert imported_ros_modules(*CORE_UNITS[unit]) == []


def test_all_core_cli_and_modes_command_together_import_no_ros():
    mods = CORE_MODULES + ['discus_ros.cli', 'discus_ros.commands.modes',
                           'discus_ros.commands.common']
    assert imported_ros_modules(*mods) == []


def test_solving_and_printing_modes_imports_no_ros():
    # Running the whole `discus modes --json` path (load, assemble, solve, describe) too.
    run = """
import contextlib, io
from discus_ros import cli
with contextlib.redirect_stdout(io.StringIO()):
    assert cli.main(['modes', 'config/example_station.yaml', '--json']) == 0
ros = sorted(m for m in sys.modules if m.split('.')[0] in prefixes)
assert not ros, ros
assert 'rclpy' not in sys.modules
"""
    assert imported_ros_modules('discus_ros.cli', run=run) == []
