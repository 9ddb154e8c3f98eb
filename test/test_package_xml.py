"""package.xml declares every ROS package the code imports (a rosdep install must get them)."""

import pathlib
import re
import xml.etree.ElementTree as ElementTree

ROOT = pathlib.Path(__file__).resolve().parent.parent
#: Import roots that are ROS packages (interfaces and client library).
ROS_IMPORT = re.compile(r'^\s*(?:from|import)\s+([a-z_]+(?:_msgs|_srvs|_interfaces)|rclpy)\b',
                        re.MULTILINE)


def test_every_imported_ros_package_is_an_exec_depend():
    tree = ElementTree.parse(ROOT / 'package.xml')
    declared = {e.text.strip() for e in tree.getroot().iter('exec_depend')}
    imported = {}
    for path in sorted((ROOT / 'discus_ros').rglob('*.py')) + sorted(
            (ROOT / 'launch').glob('*.py')):
        for name in ROS_IMPORT.findall(path.read_text()):
            imported.setdefault(name, str(path.relative_to(ROOT)))
    assert {'rclpy', 'geometry_msgs', 'lifecycle_msgs', 'sensor_msgs'} <= set(imported)
    missing = {name: where for name, where in imported.items() if name not in declared}
    assert not missing, f'imported but not in package.xml: {missing}'
