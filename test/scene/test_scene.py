"""
Drawable scene: geometry validation, rigid and elastic motion of the drawing, marker data.

References are written in the tests: rigid motions of the whole station
(u = a + b x p for every point), a relative interface rotation worked out by
hand on the example station, and a cubic deflection and a linear twist along
an appendage, which the node interpolation must reproduce exactly.
"""

import os
import subprocess
import sys

from discus_ros.core.errors import InputError, ModelError
from discus_ros.core.inputs import load_yaml
from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import solve_modes
from discus_ros.scene import marker_data, mode_vector, Scene, Spine
import numpy as np
import pytest
from scene_harness import example_data
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')


@pytest.fixture(scope='module')
def station():
    """Return the example station with geometry."""
    return model_from_dict(example_data(), 'example.yaml')


@pytest.fixture(scope='module')
def scene(station):
    """Return the scene of the example station with geometry."""
    return Scene(station)


def all_points(bodies):
    """Return every body's points stacked."""
    return np.vstack([b.points for b in bodies])


# --------------------------------------------------------------------------- validation

BAD_GEOMETRY = [
    ({'type': 'cone'}, r"field 'geometry.type'"),
    ('cylinder', r"field 'geometry'"),
    ({'type': 'cylinder', 'radius': 1.0}, r"field 'geometry.length': missing"),
    ({'type': 'cylinder', 'radius': 0.0, 'length': 1.0}, r"'geometry.radius': must be > 0"),
    ({'type': 'cylinder', 'radius': 1.0, 'length': float('inf')}, r"'geometry.length'.*finite"),
    ({'type': 'cylinder', 'radius': 1.0, 'length': 2.0, 'axis': 'w'}, r"'geometry.axis'"),
    ({'type': 'cylinder', 'radius': 1.0, 'length': 2.0, 'axis': [0, 0, 0]}, r"'geometry.axis'"),
    ({'type': 'box', 'size': [1.0, -1.0, 1.0]}, r"'geometry.size\[1\]': must be > 0"),
    ({'type': 'box', 'size': [1.0, 1.0]}, r"'geometry.size': expected 3 numbers"),
    ({'type': 'box', 'size': [1, 1, 1], 'radius': 2}, r"'geometry.radius': unknown key"),
    ({'type': 'box', 'size': [1, 1, 1], 'position': [0, 'a', 0]}, r"'geometry.position\[1\]'"),
    ({'type': 'panel', 'outline': [[0, 0, 0], [1, 0, 0]]}, r"'geometry.outline'"),
    ({'type': 'panel', 'outline': [[0, 0, 0], [1, 0, 0], [3, 0, 0]]}, r'collinear'),
    ({'type': 'panel', 'outline': [[0, 0, 0], [1, 0, 0], [1, 1]]}, r"'geometry.outline\[2\]'"),
    ({'type': 'box', 'size': [1, 1, 1], 'color': [0.5, 2.0, 0.0]}, r"'geometry.color'"),
    ([], r"field 'geometry': empty list"),
    ([{'type': 'box', 'size': [1, 1, 1]}, {'type': 'panel'}], r"'geometry\[1\].outline'"),
]


@pytest.mark.parametrize('geometry, message', BAD_GEOMETRY,
                         ids=[f'bad{i}' for i in range(len(BAD_GEOMETRY))])
def test_bad_geometry_is_one_line_naming_component_and_field(geometry, message):
    data = example_data(geometry=False)
    data['modules'][1]['geometry'] = geometry
    with pytest.raises(ModelError, match=message) as info:
        model_from_dict(data, 'station.yaml')
    text = str(info.value)
    assert text.startswith("station.yaml: module 'Lab', field 'geometry")
    assert '\n' not in text


def test_bad_appendage_geometry_names_the_appendage():
    data = example_data(geometry=False)
    data['appendages'][0]['geometry'] = {'type': 'panel', 'outline': [[0, 0, 0]] * 3}
    with pytest.raises(ModelError, match=r"appendage 'WingA', field 'geometry.outline'"):
        model_from_dict(data, 'station.yaml')


def test_geometry_is_normalised(station):
    core = station.component('Core').geometry
    assert core['axis'] == [1.0, 0.0, 0.0] and core['position'] == [3.0, 0.0, 0.0]
    lab = station.component('Lab').geometry
    assert isinstance(lab, tuple) and lab[0]['axis'] == [1.0, 0.0, 0.0]
    assert lab[1]['rpy'] == [0.0, 0.0, 0.0]


# --------------------------------------------------------------------------- undeformed scene

def test_scene_bodies_match_the_geometry(scene):
    shapes = [(b.component, b.shape) for b in scene.bodies]
    assert shapes == [('Core', 'cylinder'), ('Lab', 'cylinder'), ('Lab', 'box'),
                      ('Arm', 'box'), ('WingA', 'panel'), ('WingB', 'panel')]
    for body in scene.bodies:
        assert np.all(np.isfinite(body.points))
        assert body.triangles.size == 0 or body.triangles.max() < len(body.points)
        assert all(line.max() < len(body.points) for line in body.lines)
        assert all(0.0 <= c <= 1.0 for c in body.color) and len(body.color) == 4
    # The Core cylinder spans x in [0, 6], radius 2 (Core frame = primary frame).
    core = scene.bodies[0].points
    assert np.allclose([core[:, 0].min(), core[:, 0].max()], [0.0, 6.0])
    assert np.allclose(np.max(np.hypot(core[:, 1], core[:, 2])), 2.0)
    # The Arm box hangs from the Lab at [4, 0, 1.5] with its x axis along the Lab's +z.
    arm = scene.bodies[3].points
    assert np.allclose(arm.min(axis=0), [6.0 + 4.0 - 0.15, -0.15, 1.5])
    assert np.allclose(arm.max(axis=0), [6.0 + 4.0 + 0.15, 0.15, 1.5 + 4.0])
    # WingB's panel points along -y from its mount at y = -3.
    wing_b = scene.bodies[5].points
    assert np.isclose(wing_b[:, 1].min(), -13.0) and np.isclose(wing_b[:, 1].max(), -3.0)
    assert np.isclose(scene.size, 26.0)


def test_stick_figure_without_geometry():
    station = model_from_dict(example_data(geometry=False), 'example.yaml')
    scene = Scene(station)
    assert [b.shape for b in scene.bodies] == ['stick'] * 5
    lab = scene.bodies[1]
    ends = {tuple(np.round(lab.points[line[-1]], 9)) for line in lab.lines}
    # Lab (origin [6, 0, 0]): to twice its centre of mass ([3, 0, 0]), the Arm interface and
    # the docking port.
    assert ends == {(12.0, 0.0, 0.0), (10.0, 0.0, 1.5), (14.0, 0.0, 0.0)}
    wing_a = scene.bodies[3].points
    assert np.allclose(wing_a[0], [0.0, 3.0, 0.0]) and np.allclose(wing_a[-1], [0.0, 13.0, 0.0])
    # WingB has no nodes: a line from its mount to twice its centre of mass ([5, 0, 0]).
    wing_b = scene.bodies[4].points
    assert np.allclose(wing_b, [[0.0, -3.0, 0.0], [0.0, -13.0, 0.0]])
    assert set(scene.frames) == {'Core', 'Lab', 'Arm', 'WingA', 'WingA/tip', 'WingB'}


def test_geometry_colour_overrides_the_group_colour():
    data = example_data()
    data['modules'][0]['geometry']['color'] = [0.1, 0.2, 0.3]
    scene = Scene(model_from_dict(data, 'example.yaml'))
    assert scene.bodies[0].color == (0.1, 0.2, 0.3, 1.0)
    core = [m for m in marker_data(scene, alpha=0.4) if m.namespace == 'station/Core']
    assert core[0].color == (0.1, 0.2, 0.3, 0.4)


# --------------------------------------------------------------------------- rigid motion

def rigid_fit_residual(points, disp):
    """Fit u = a + b x p to the displacements; return the largest residual."""
    rows = []
    for p in points:
        rows.append(np.hstack([np.eye(3), -np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]],
                                                     [-p[1], p[0], 0]])]))
    a = np.vstack(rows)
    sol, *_ = np.linalg.lstsq(a, disp.ravel(), rcond=None)
    return float(np.max(np.abs(a @ sol - disp.ravel())))


def test_primary_translation_moves_everything_uniformly(scene):
    q = np.zeros(scene.system.dof)
    q[0], q[2] = 1.0, -0.5
    for body, u in zip(scene.bodies, scene.displacements(q)):
        assert np.allclose(u, [1.0, 0.0, -0.5], atol=1e-12), body.component
    for name, u in scene.frame_displacements(q).items():
        assert np.allclose(u, [1.0, 0.0, -0.5], atol=1e-12), name
    moved = scene.deformed(q, 2.0)
    assert np.allclose(all_points(moved) - all_points(scene.bodies), [2.0, 0.0, -1.0])
    for before, after in zip(scene.bodies, moved):
        if before.primitive is not None:
            assert np.allclose(after.primitive['center'] - before.primitive['center'],
                               [2.0, 0.0, -1.0])
            assert np.allclose(after.primitive['rotation'], before.primitive['rotation'])


def test_primary_rotation_turns_everything_about_the_origin(scene):
    theta = np.array([0.01, -0.02, 0.03])
    q = np.zeros(scene.system.dof)
    q[3:6] = theta
    for body, u in zip(scene.bodies, scene.displacements(q)):
        assert np.allclose(u, np.cross(theta, body.points), atol=1e-12), body.component


def test_rigid_body_modes_move_the_scene_rigidly(station, scene):
    result = solve_modes(station)
    assert result.rigid_body_modes == 6
    pts = all_points(scene.bodies)
    for k in range(6):
        disp = np.vstack(scene.displacements(result.rigid_body_shapes[:, k]))
        assert np.max(np.abs(disp)) > 1e-4
        assert rigid_fit_residual(pts, disp) < 1e-9 * np.max(np.abs(disp))
    # An elastic mode is not a rigid motion (the check above can fail).
    disp = np.vstack(scene.displacements(result.shapes[:, 0]))
    assert rigid_fit_residual(pts, disp) > 1e-2 * np.max(np.abs(disp))


def test_relative_interface_rotation_by_hand(scene):
    """Rotate the Lab about its interface by theta (z); worked out by hand."""
    system = scene.system
    theta = 1e-3
    q = np.zeros(system.dof)
    lab = system.component_names.index('Lab')
    q[6 * lab + 5] = theta
    disp = dict(zip([(b.component, b.shape) for b in scene.bodies], scene.displacements(q)))
    # Core and the wings on it do not move.
    for key in (('Core', 'cylinder'), ('WingA', 'panel'), ('WingB', 'panel')):
        assert np.allclose(disp[key], 0.0, atol=1e-15)
    # A Lab point p turns about the Lab origin [6, 0, 0]: u = theta z x (p - o).
    body = scene.bodies[1]
    expect = np.cross([0.0, 0.0, theta], body.points - [6.0, 0.0, 0.0])
    assert np.allclose(disp[('Lab', 'cylinder')], expect, atol=1e-15)
    # The Arm origin, [4, 0, 1.5] from the Lab origin: z x [4, 0, 1.5] = [0, 4, 0].
    frames = scene.frame_displacements(q)
    assert np.allclose(frames['Arm'], [0.0, 4.0 * theta, 0.0], atol=1e-15)
    assert np.allclose(frames['Core'], 0.0) and np.allclose(frames['Lab'], 0.0)
    # The same from System.module_motion (module axes, rotated into the primary frame).
    motion = system.module_motion(q)
    for i, m in enumerate(system.station.modules):
        assert np.allclose(frames[m.name], system.rotation[i] @ motion[i, :3], atol=1e-15)


def test_deformed_is_linear_in_scale(station, scene):
    result = solve_modes(station)
    q = result.shapes[:, 6]
    base = all_points(scene.bodies)
    zero = all_points(scene.deformed(q, 0.0))
    one = all_points(scene.deformed(q, 1.0))
    three = all_points(scene.deformed(q, 3.0))
    assert np.array_equal(zero, base)
    assert np.allclose(three - base, 3.0 * (one - base), atol=1e-12)
    assert np.all(np.isfinite(three))
    with pytest.raises(ValueError):
        scene.deformed(q[:-1], 1.0)


def test_auto_scale_makes_the_motion_visible(station, scene):
    result = solve_modes(station)
    for k in range(result.count):
        q = result.shapes[:, k]
        s = scene.auto_scale(q)
        peak = max(np.max(np.linalg.norm(u, axis=1)) for u in scene.displacements(q))
        turn = np.max(np.linalg.norm(scene.rotations(q), axis=1))
        assert s * peak <= 0.12 * scene.size * (1 + 1e-12)
        assert s * turn <= 0.25 * (1 + 1e-12)
        assert np.isclose(s * peak, 0.12 * scene.size) or np.isclose(s * turn, 0.25)
    assert scene.auto_scale(np.zeros(scene.system.dof)) == 0.0


def test_mode_vector_range(station):
    result = solve_modes(station, count=4)
    assert np.array_equal(mode_vector(result, 4), result.shapes[:, 3])
    for bad in (0, 5, -1, 1.5):
        with pytest.raises(InputError, match='out of range'):
            mode_vector(result, bad)


# --------------------------------------------------------------------------- elastic field

def wing_with_nodes(shapes_of):
    """Return the example station whose WingA has nodes at x = 10, 2.5, 7.5, 5 (scrambled)."""
    data = example_data()
    xs = [10.0, 2.5, 7.5, 5.0]
    data['appendages'][0]['nodes'] = [
        {'name': f'n{i}', 'position': [x, 0.0, 0.0], 'shapes': shapes_of(x)}
        for i, x in enumerate(xs)]
    return Scene(model_from_dict(data, 'wing.yaml'))


def wing_field(scene, mode):
    """Return WingA's panel points and their displacement (appendage frame) for one mode."""
    system = scene.system
    q = np.zeros(system.dof)
    q[system.components[system.component_names.index('WingA')].dofs.start + mode] = 1.0
    body = [b for b in scene.bodies if b.component == 'WingA'][0]
    assert scene.is_flexible(body)
    # The appendage frame is turned by +90 deg about z: station = Rz(90) local.
    u = scene.displacements(q)[scene.bodies.index(body)]
    return scene.local_points(body), u @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])


def test_cubic_deflection_and_linear_twist_are_reproduced():
    length = 10.0

    def bend(x):
        return x ** 2 * (3 * length - x) / (2 * length ** 3)

    def slope(x):
        return 3 * x * (2 * length - x) / (2 * length ** 3)

    def shapes_of(x):
        return [[0.0, 0.0, bend(x), 0.0, -slope(x), 0.0],   # bending in z (rotation about -y)
                [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.3 * x / length, 0.0, 0.0]]  # linear twist about x

    scene = wing_with_nodes(shapes_of)
    local, u = wing_field(scene, 0)
    x = local[:, 0]
    inside = (x >= 0.0) & (x <= length)
    assert np.allclose(u[inside, 2], bend(x[inside]), atol=1e-12)
    # Points off the spine at y = +-1 turn with the spine rotation about y: no x, y motion.
    assert np.allclose(u[inside, :2], 0.0, atol=1e-12)
    local, u = wing_field(scene, 1)
    assert np.allclose(u, 0.0)
    local, u = wing_field(scene, 2)
    # Twist phi(x) = 0.3 x / L: a point at (x, y, 0) moves by phi x-hat cross (0, y, 0).
    expect_z = 0.3 * local[:, 0] / length * local[:, 1]
    assert np.allclose(u[:, 2], expect_z, atol=1e-12)
    assert np.allclose(u[:, :2], 0.0, atol=1e-12)
    # The clamped root does not move.
    root = np.isclose(local[:, 0], 0.0)
    assert root.any() and np.allclose(u[root], 0.0)


def test_a_node_at_the_mount_frees_the_root():
    """Nodes with the shapes of a rigid motion (one at the mount) give that rigid motion."""
    t0, r0 = np.array([0.1, -0.2, 0.3]), np.array([0.02, 0.05, -0.04])
    data = example_data()
    data['appendages'][0]['nodes'] = [
        {'name': f'n{i}', 'position': [x, 0.0, 0.0],
         'shapes': [list(t0 + np.cross(r0, [x, 0.0, 0.0])) + list(r0)] * 3}
        for i, x in enumerate((4.0, 0.0, 10.0))]
    scene = Scene(model_from_dict(data, 'wing.yaml'))
    local, u = wing_field(scene, 1)
    assert np.allclose(u, t0 + np.cross(r0, local), atol=1e-12)


def test_node_frames_follow_their_shapes_exactly():
    rng = np.random.default_rng(7)
    table = {x: rng.standard_normal((3, 6)).tolist() for x in (10.0, 2.5, 7.5, 5.0)}
    scene = wing_with_nodes(lambda x: table[x])
    system = scene.system
    a = system.station.component('WingA')
    q = rng.standard_normal(system.dof) * 1e-3
    frames = scene.frame_displacements(q)
    amps = q[system.components[system.component_names.index('WingA')].dofs]
    v = system.module_motion(q)[0]                 # WingA hangs on the primary
    mount = system.mount_transform[0] @ v
    rot = system.station.component('WingA').mount_rotation
    for nd in a.nodes:
        own = nd.shapes[:, :3].T @ amps
        expect = rot @ (mount[:3] + np.cross(mount[3:], nd.position) + own)
        assert np.allclose(frames[f'WingA/{nd.name}'], expect, atol=1e-15)
    # The interpolated field at a node is the node's own shape.
    field = Spine(a).field(np.array([nd.position for nd in a.nodes]))
    for k, nd in enumerate(a.nodes):
        assert np.allclose(field[k], nd.shapes[:, :3], atol=1e-12)


# --------------------------------------------------------------------------- markers

def check_markers(markers, frame_id):
    """Check the invariants of marker data; return them keyed by (namespace, id)."""
    keyed = {}
    for m in markers:
        assert m.frame_id == frame_id
        assert m.kind in ('line_list', 'triangle_list', 'sphere_list', 'cylinder', 'cube')
        assert len(m.color) == 4 and all(0.0 <= c <= 1.0 for c in m.color)
        assert np.all(np.isfinite(m.points)) and m.points.ndim == 2 and m.points.shape[1] == 3
        assert np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.scale))
        assert np.all(m.scale > 0.0)
        assert np.isclose(np.linalg.norm(m.orientation), 1.0)
        if m.kind == 'line_list':
            assert len(m.points) % 2 == 0 and len(m.points)
        if m.kind == 'triangle_list':
            assert len(m.points) % 3 == 0 and len(m.points)
        if m.kind in ('cylinder', 'cube'):
            assert len(m.points) == 0
        key = (m.namespace, m.marker_id)
        assert key not in keyed
        keyed[key] = m
    return keyed


def test_marker_data_undeformed_and_deformed(station, scene):
    base = check_markers(marker_data(scene), 'Core')
    assert {k[0] for k in base} == {'station/Core', 'station/Lab', 'station/Arm',
                                    'station/WingA', 'station/WingB', 'station/frames'}
    core = base[('station/Core', 0)]
    assert core.kind == 'cylinder'
    assert np.allclose(core.position, [3.0, 0.0, 0.0]) and np.allclose(core.scale, [4, 4, 6])
    # The cylinder's axis (the pose's z) is the Core's x axis.
    x, y, z, w = core.orientation
    axis = [2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)]
    assert np.allclose(axis, [1.0, 0.0, 0.0])
    assert base[('station/WingA', 0)].kind == 'triangle_list'

    q = np.zeros(scene.system.dof)
    q[1] = 0.25
    moved = check_markers(marker_data(scene, q, scale=2.0), 'Core')
    assert sorted(k[1] for k in moved) == sorted(k[1] for k in base)
    for (ns, i), m in moved.items():
        ref = base[(ns.replace('deformed', 'station'), i)]
        assert m.kind == ref.kind
        assert np.allclose(m.points - ref.points, [0.0, 0.5, 0.0])
        if m.kind in ('cylinder', 'cube'):
            assert np.allclose(m.position - ref.position, [0.0, 0.5, 0.0])
    result = solve_modes(station, count=3)
    q = result.shapes[:, 0]
    check_markers(marker_data(scene, q, scene.auto_scale(q), primitives=False), 'Core')


def test_no_matplotlib_in_scene_core_or_command_parser():
    code = ('import sys\n'
            'import discus_ros.scene, discus_ros.core.modes, discus_ros.core.model\n'
            'import discus_ros.cli\n'
            'discus_ros.cli.build_parser()\n'
            'assert "matplotlib" not in sys.modules, "matplotlib imported"\n'
            'assert "rclpy" not in sys.modules, "rclpy imported"\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr


def test_documented_skylab_geometry_fits_the_packaged_model():
    """The geometry of docs/pictures.md loads with config/skylab.yaml and meets at the ports."""
    with open(os.path.join(ROOT, 'docs', 'pictures.md')) as handle:
        text = handle.read()
    start = text.index('```yaml\n# key: component name') + len('```yaml\n')
    geometry = yaml.safe_load(text[start:text.index('\n```\n', start)])
    data = load_yaml(os.path.join(ROOT, 'config', 'skylab.yaml'))
    names = [c['name'] for c in data['modules'] + data['appendages']]
    assert sorted(geometry) == sorted(names)
    for comp in data['modules'] + data['appendages']:
        comp['geometry'] = geometry[comp['name']]
    scene = Scene(model_from_dict(data, 'skylab.yaml'))
    for body in scene.bodies:
        assert np.all(np.isfinite(body.points)) and body.shape != 'stick'
    ows = np.vstack([b.points for b in scene.bodies if b.component == 'OWS'])
    csm = np.vstack([b.points for b in scene.bodies if b.component == 'CSM'])
    # The MDA ends at the CSM docking port (x = 12 m), where the CSM begins.
    assert np.isclose(ows[:, 0].max(), 12.0) and np.isclose(csm[:, 0].min(), 12.0)
    # OWS 6.6 m in diameter, about 14.7 m long plus the AM and MDA.
    assert np.isclose(ows[:, 1].max() - ows[:, 1].min(), 6.6)
