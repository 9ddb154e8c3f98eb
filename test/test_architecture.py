"""
The house rules of docs/architecture.md, read from the source: who may import whom.

Every ``import`` and ``from ... import`` of the package, at module level and inside
functions (a lazy import is an arrow too), is resolved to the module it names and
mapped to its *unit*: a package of the core (``core.modes``), a ground module of the
core (``core.errors``), or a top-level package or module (``ros``, ``nodes``,
``commands``, ``plotting.py``). The rules:

- the core imports nothing of the package outside the core, and no ROS package;
- ``ros`` imports no ``nodes``, ``commands`` or ``cli``; ``nodes`` import the ROS edge,
  the core and the ROS-free libraries, never ``commands`` or ``cli``;
- no circle between units, and the core's ground modules import no core package;
- every package of the core has a face naming its API (``__all__``), and every name
  of a face is defined where the face says.
"""

import ast
import importlib
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(ROOT, 'discus_ros')
ROS_PACKAGES = ('rclpy', 'rosidl', 'rcl_interfaces', 'geometry_msgs', 'std_msgs', 'std_srvs',
                'builtin_interfaces', 'diagnostic_msgs', 'visualization_msgs', 'sensor_msgs',
                'nav_msgs', 'lifecycle_msgs', 'ament_index_python', 'launch', 'rmw',
                'rosbags', 'mcap')


def modules():
    """Return {module name: (path, is a package)} of every module of discus_ros."""
    out = {}
    for folder, dirs, files in os.walk(PACKAGE):
        dirs[:] = [d for d in dirs if d != '__pycache__']
        for f in files:
            if f.endswith('.py'):
                path = os.path.join(folder, f)
                rel = os.path.relpath(path, ROOT)[:-3].replace(os.sep, '.')
                package = rel.endswith('.__init__')
                out[rel[:-9] if package else rel] = (path, package)
    return out


MODULES = modules()


def imports_of(name):
    """Return the absolute names imported by module ``name`` (module-level and lazy)."""
    path, package = MODULES[name]
    tree = ast.parse(open(path).read(), path)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split('.') if package else name.split('.')[:-1]
                base = base[:len(base) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            found.append(target)
            found.extend(f'{target}.{a.name}' for a in node.names
                         if f'{target}.{a.name}' in MODULES)
    return found


def unit(name):
    """Return the unit of a module of the package (see the module docstring)."""
    parts = name.split('.')
    if len(parts) == 1:
        return 'discus_ros'
    if parts[1] == 'core' and len(parts) > 2:
        return f'core.{parts[2]}'
    if parts[1] == 'core':
        return 'core'
    return parts[1]


def is_core_package(u):
    return u.startswith('core.') and MODULES.get(f'discus_ros.{u}', (None, False))[1]


ARROWS = {}
for _name in MODULES:
    for _target in imports_of(_name):
        if _target.startswith('discus_ros.') and _target in MODULES:
            a, b = unit(_name), unit(_target)
            if a != b:
                ARROWS.setdefault(a, set()).add(b)


def test_the_core_imports_nothing_outside_it_and_no_ros():
    bad = []
    for name in MODULES:
        if not name.startswith('discus_ros.core'):
            continue
        for target in imports_of(name):
            top = target.split('.')[0]
            if top in ROS_PACKAGES or (top == 'discus_ros' and target != 'discus_ros'
                                       and not target.startswith('discus_ros.core')):
                bad.append(f'{name} imports {target}')
    assert not bad, bad


def test_the_ros_edge_imports_no_node_and_nodes_import_no_command():
    assert not ARROWS.get('ros', set()) & {'nodes', 'commands', 'cli'}, ARROWS['ros']
    assert not ARROWS.get('nodes', set()) & {'commands', 'cli'}, ARROWS['nodes']
    allowed = {'ros', 'scene'}
    for target in ARROWS.get('nodes', ()):
        assert target in allowed or target.startswith('core'), target


def test_the_ground_imports_no_core_package():
    for ground in ('core.errors', 'core.frames', 'core.lazy'):
        assert not {u for u in ARROWS.get(ground, ()) if u != 'discus_ros'}, ARROWS[ground]


def test_no_circle_between_units():
    state, path = {}, []

    def visit(u):
        state[u] = 'open'
        path.append(u)
        for v in sorted(ARROWS.get(u, ())):
            if state.get(v) == 'open':
                raise AssertionError('circle: ' + ' -> '.join(path[path.index(v):] + [v]))
            if v not in state:
                visit(v)
        path.pop()
        state[u] = 'done'
    for u in sorted(ARROWS):
        if u not in state:
            visit(u)


def test_the_rules_can_fail():
    # The walk sees lazy imports inside functions, and an arrow back up is a circle.
    assert 'discus_ros.core.fe' in imports_of('discus_ros.core.model.parse')
    assert 'core.fe' in ARROWS['core.model'] and 'core.model' not in ARROWS['core.fe']
    saved = {u: set(v) for u, v in ARROWS.items()}
    try:
        ARROWS['core.fe'].add('core.model')
        with pytest.raises(AssertionError, match='circle: '):
            test_no_circle_between_units()
    finally:
        ARROWS.clear()
        ARROWS.update(saved)


@pytest.mark.parametrize('package', sorted(u for u in {unit(n) for n in MODULES}
                                           if is_core_package(u)))
def test_every_core_package_has_a_face(package):
    face = importlib.import_module(f'discus_ros.{package}')
    assert face.__doc__ and len(face.__doc__.strip().splitlines()) >= 2, package
    assert face.__all__, package
    for name in face.__all__:
        value = getattr(face, name)
        home = getattr(value, '__module__', None)
        if home is not None and callable(value):
            assert home.startswith(f'discus_ros.{package}'), (package, name, home)


def test_the_response_node_module_is_thin():
    # Parameters, QoS, lifecycle and callbacks; the work is in its helpers (docs/architecture.md).
    path = os.path.join(PACKAGE, 'nodes', 'response_node.py')
    with open(path, encoding='utf-8') as fh:
        assert len(fh.read().splitlines()) < 350
