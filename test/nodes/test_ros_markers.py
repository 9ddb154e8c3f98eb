"""
RViz markers of the nodes: ``station_markers``, ``mode_markers``, ``deformation_markers``.

The frames and positions are checked against the model file read here with
yaml (the primary is the first module; a module frame sits at its interface
position in its parent frame), the generalised coordinates of the simulator
against the quasi-static response with inertia relief written from the
system matrices.
"""

import math

from conftest import Collector, EXAMPLE_MODEL, wait_for
from node_harness import Station
import numpy as np
import yaml


def model_data(path=EXAMPLE_MODEL):
    with open(path) as f:
        return yaml.safe_load(f)


def geometry_model(tmp_path):
    """Write the example model with a cylinder, a box and a panel; return its path."""
    data = model_data()
    mods = {m['name']: m for m in data['modules']}
    mods['Core']['geometry'] = {'type': 'cylinder', 'radius': 1.5, 'length': 4.0, 'axis': 'x',
                                'position': [1.0, 0.0, 0.0]}
    mods['Lab']['geometry'] = {'type': 'box', 'size': [3.0, 2.0, 2.0], 'position': [1.5, 0, 0],
                               'rpy': [0.0, 0.0, 0.3]}
    wing = next(a for a in data['appendages'] if a['name'] == 'WingA')
    wing['geometry'] = {'type': 'panel', 'outline': [[0, -1, 0], [10, -1, 0], [10, 1, 0],
                                                     [0, 1, 0]]}
    path = tmp_path / 'with_geometry.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def markers_by_key(msg):
    """Return (ns, id) -> Marker of the ADD markers of a MarkerArray."""
    from visualization_msgs.msg import Marker
    out = {}
    for m in msg.markers:
        if m.action == Marker.ADD:
            assert (m.ns, m.id) not in out, (m.ns, m.id)
            out[(m.ns, m.id)] = m
    return out


def points(marker):
    return np.array([[p.x, p.y, p.z] for p in marker.points]).reshape(-1, 3)


def check_valid(msg, frame, prefix):
    """Assert every marker of ``msg`` is well formed; return the ADD markers by key."""
    from visualization_msgs.msg import Marker
    kinds = {Marker.LINE_LIST, Marker.TRIANGLE_LIST, Marker.SPHERE_LIST, Marker.CYLINDER,
             Marker.CUBE}
    adds = markers_by_key(msg)
    assert adds
    for m in msg.markers:
        assert m.action in (Marker.ADD, Marker.DELETEALL)
    for (ns, _), m in adds.items():
        assert m.header.frame_id == frame
        assert ns.startswith(prefix + '/')
        assert m.type in kinds
        rgba = np.array([m.color.r, m.color.g, m.color.b, m.color.a])
        assert np.all((rgba >= 0.0) & (rgba <= 1.0)) and rgba[3] > 0.0, (ns, rgba)
        q = m.pose.orientation
        assert math.isclose(math.hypot(q.x, q.y, q.z, q.w), 1.0, abs_tol=1e-9), ns
        pts = points(m)
        assert np.all(np.isfinite(pts))
        assert m.scale.x > 0 and m.scale.y > 0 and m.scale.z > 0
        assert m.lifetime.sec == 0 and m.lifetime.nanosec == 0 and not m.frame_locked
        if m.type == Marker.LINE_LIST:
            assert len(pts) and len(pts) % 2 == 0
        elif m.type == Marker.TRIANGLE_LIST:
            assert len(pts) and len(pts) % 3 == 0
        elif m.type == Marker.SPHERE_LIST:
            assert len(pts)
        else:
            assert not len(pts)
    return adds


def make_server(ros, **params):
    from rclpy.parameter import Parameter
    from discus_ros.nodes.modal_server import ModalServer
    params.setdefault('model_file', EXAMPLE_MODEL)
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(ModalServer(context=ros.context, parameter_overrides=overrides))


def test_station_markers_latched_valid_and_placed(ros, tmp_path):
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import Marker, MarkerArray
    from discus_ros.ros.qos import LATCHED_QOS
    path = geometry_model(tmp_path)
    data = model_data(path)
    primary = data['modules'][0]['name']
    server = make_server(ros, model_file=str(path))
    client = ros.node('late_subscriber')
    # The subscriber joins after the publication and still gets the station.
    got = Collector(client, MarkerArray, 'station_markers', LATCHED_QOS)
    assert wait_for(got.last, 10.0), 'no latched station_markers'
    msg = got.last()
    assert msg.markers[0].action == Marker.DELETEALL
    adds = check_valid(msg, primary, 'station')
    types = {m.type for m in adds.values()}
    assert {Marker.CYLINDER, Marker.CUBE, Marker.TRIANGLE_LIST, Marker.LINE_LIST,
            Marker.SPHERE_LIST} <= types
    names = [m['name'] for m in data['modules']] + [a['name'] for a in data['appendages']]
    assert {ns for ns, _ in adds} == {f'station/{n}' for n in names} | {'station/frames'}
    # The Core cylinder: centre at its position, axis (pose z) along the module's x.
    cyl = adds[('station/Core', 0)]
    assert cyl.type == Marker.CYLINDER
    np.testing.assert_allclose([cyl.pose.position.x, cyl.pose.position.y, cyl.pose.position.z],
                               [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose([cyl.scale.x, cyl.scale.y, cyl.scale.z], [3.0, 3.0, 4.0])
    o = cyl.pose.orientation
    x, y, z, w = o.x, o.y, o.z, o.w
    z_axis = [2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)]
    np.testing.assert_allclose(np.abs(z_axis), [1.0, 0.0, 0.0], atol=1e-12)
    # The frame spheres hold every module origin, placed from the file's interface positions.
    spheres = points(adds[('station/frames', 0)])
    lab = next(m for m in data['modules'] if m['name'] == 'Lab')
    assert lab['parent'] == primary
    for origin in ([0.0, 0.0, 0.0], lab['interface']['position']):
        assert np.min(np.linalg.norm(spheres - np.array(origin, dtype=float), axis=1)) < 1e-9
    # A reload republishes it (still latched for the next late joiner).
    res = server.set_parameters([Parameter('model_file', value=EXAMPLE_MODEL)])[0]
    assert res.successful, res.reason
    later = Collector(ros.node('later_subscriber'), MarkerArray, 'station_markers',
                      LATCHED_QOS)
    assert wait_for(lambda: later.last() and not any(
        m.type == Marker.CYLINDER for m in later.last().markers), 10.0)
    check_valid(later.last(), primary, 'station')


def test_animated_mode_moves_where_the_mode_moves(ros):
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import Marker, MarkerArray
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.ros.marker_publishers import ANIMATION_QOS
    from discus_ros.ros.qos import LATCHED_QOS
    from discus_ros.scene import Scene
    scale = 50.0
    server = make_server(ros, animation_rate_hz=50.0, animation_period_s=0.5,
                         animation_scale=scale)
    client = ros.node('viewer')
    station = Collector(client, MarkerArray, 'station_markers', LATCHED_QOS)
    anim = Collector(client, MarkerArray, 'mode_markers', ANIMATION_QOS)
    assert wait_for(station.last, 10.0)
    assert anim.count() == 0                   # animate_mode 0: nothing animated
    result = solve_modes(load_model(EXAMPLE_MODEL))
    primary = model_data()['modules'][0]['name']
    res = server.set_parameters([Parameter('animate_mode', value=1)])[0]
    assert res.successful, res.reason
    # 25 phases a cycle (50 Hz x 0.5 s): past the first cycle the stored frames are sent.
    assert wait_for(lambda: anim.count() >= 60, 30.0), 'no animation'
    # Each phase is stored once it has been drawn (a loaded machine may skip one on a lap).
    assert wait_for(lambda: server.animation.cached_phases == 25, 30.0), \
        server.animation.cached_phases
    rest = markers_by_key(station.last())
    # Expected displacement of every frame origin per unit of the mode (scene of the core).
    scene = Scene(result.system)
    u = scene.frame_displacements(result.shapes[:, 0])
    names = list(scene.frames)
    moving = [n for n in names if np.linalg.norm(u[n]) > 1e-6 * max(
        np.linalg.norm(v) for v in u.values())]
    assert 'WingA/tip' in moving
    amplitudes = []
    for msg in anim.received():
        adds = check_valid(msg, primary, 'mode')
        spheres = points(adds[('mode/frames', 0)])
        base = points(rest[('station/frames', 0)])
        assert spheres.shape == base.shape == (len(names), 3)
        d = spheres - base
        # The deformed station is the undeformed one plus scale * sin(phase) * the mode.
        tip = names.index('WingA/tip')
        s = float(d[tip] @ u['WingA/tip']) / (scale * float(u['WingA/tip'] @ u['WingA/tip']))
        assert -1.0 - 1e-9 <= s <= 1.0 + 1e-9
        expected = np.array([scale * s * u[n] for n in names])
        np.testing.assert_allclose(d, expected, atol=1e-9 * scale)
        amplitudes.append(s)
        # The wing's outline moves with the mode; the undeformed set stays as it was.
        wing = points(adds[('mode/WingA', 0)]) - points(rest[('station/WingA', 0)])
        if abs(s) > 0.5:
            assert np.max(np.linalg.norm(wing, axis=1)) > 0.1
    # Over a few periods the phase sweeps both signs.
    assert max(amplitudes) > 0.5 and min(amplitudes) < -0.5
    # Out-of-range and invalid modes are rejected with a reason; the animation goes on.
    for bad in (result.count + 1, -1):
        res = server.set_parameters([Parameter('animate_mode', value=bad)])[0]
        assert not res.successful and 'animate_mode' in res.reason, res.reason
    assert 'out of range' in server.set_parameters(
        [Parameter('animate_mode', value=result.count + 1)])[0].reason
    assert server.get_parameter('animate_mode').value == 1
    # A model with fewer modes than the animated one is not put in service (it is loaded in
    # the background: the parameter is restored and the reason is the loader's last error).
    res = server.set_parameters([Parameter('animate_mode', value=5)])[0]
    assert res.successful
    res = server.set_parameters([Parameter('max_modes', value=3)])[0]
    assert res.successful, res.reason
    assert wait_for(lambda: 'animate_mode 5' in server.loader.last_error, 10.0)
    assert wait_for(lambda: server.get_parameter('max_modes').value == 0, 10.0)
    assert server.snapshot.result.count == result.count
    for name, value in (('animation_rate_hz', 0.0), ('animation_period_s', -1.0),
                        ('animation_scale', math.inf)):
        res = server.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and name in res.reason
    # Switched off: a DELETEALL clears the display, then nothing more.
    res = server.set_parameters([Parameter('animate_mode', value=0)])[0]
    assert res.successful

    def cleared():
        last = anim.last()
        return last is not None and [m.action for m in last.markers] == [Marker.DELETEALL]
    assert wait_for(cleared, 10.0)


def test_bad_animate_mode_at_start_is_one_error(ros):
    import pytest
    from discus_ros.core.errors import DiscusError
    with pytest.raises(DiscusError, match='animate_mode 99: out of range'):
        make_server(ros, animate_mode=99)


def test_coordinates_are_quasi_static_response_with_inertia_relief():
    """Under a constant wrench, once damped, K q = f - M Phi_r Phi_r^T f (inertia relief)."""
    from discus_ros.core.model import load_model
    from discus_ros.core.response import ResponseModel, ResponseSimulator
    station = load_model(EXAMPLE_MODEL)
    model = ResponseModel(station, damping_ratio=0.7, residual_correction=False)
    sim = ResponseSimulator(model)
    wrench = {'WingA/tip': [0.0, 0.0, 40.0, 0.0, 0.0, 0.0], 'Lab': [0, 200.0, 0, 0, 0, 30.0]}
    sim.step(200.0, wrench)
    q = sim.coordinates()
    system = model.system
    f = model.generalised_force(wrench)
    mass = system.mass.toarray()
    rigid = model.modes.rigid_body_shapes
    relieved = f - mass @ rigid @ (rigid.T @ f)
    np.testing.assert_allclose(system.stiffness.toarray() @ q, relieved,
                               atol=1e-6 * np.abs(f).max())
    assert np.abs(q).max() > 1e-6
    # Drift included: the rigid-body part is the modal superposition of all retained modes.
    x = sim.modal_state
    n0, k = model.rigid_body_modes, model.mode_count
    eta = np.concatenate([x[:n0], x[2 * n0:2 * n0 + k]])
    full = np.hstack([rigid, model.modes.shapes]) @ eta
    np.testing.assert_allclose(sim.coordinates(drift=True), full, rtol=1e-12,
                               atol=1e-12 * np.abs(full).max())
    assert np.abs(full - q).max() > 1.0       # the drift is large after 200 s


def test_deformation_markers_follow_the_response(ros):
    from visualization_msgs.msg import MarkerArray
    scale = 1000.0
    st = Station(ros, rate_hz=50.0, marker_rate_hz=50.0, deformation_scale=scale,
                 damping_ratio=0.3)
    got = Collector(st.probe, MarkerArray, 'deformation_markers', 10)
    assert wait_for(lambda: got.count() >= 2, 10.0), 'no deformation_markers'
    primary = model_data()['modules'][0]['name']
    rest = check_valid(got.last(), primary, 'deformed')
    st.advance_to(1.0)
    st.send('WingA/tip', [0.0, 0.0, 200.0, 0.0, 0.0, 0.0])
    st.wait_accepted(1)
    for i in range(1, 11):
        st.advance_to(1.0 + 0.1 * i)
    assert np.any(st.node.response.simulator.coordinates())
    n0 = got.count()
    assert wait_for(lambda: got.count() > n0 + 2, 10.0)
    moved = check_valid(got.last(), primary, 'deformed')
    assert set(moved) == set(rest)
    tip_rest = points(rest[('deformed/WingA', 0)])
    tip_now = points(moved[('deformed/WingA', 0)])
    # The wing (along +y) pushed along +z at its tip bends: its tip rises above its root.
    dz = tip_now[:, 2] - tip_rest[:, 2]
    tip, root = np.argmax(tip_rest[:, 1]), np.argmin(tip_rest[:, 1])
    assert dz[tip] - dz[root] > 0.1, dz
    # Off: no more markers.
    from rclpy.parameter import Parameter
    res = st.node.set_parameters([Parameter('marker_rate_hz', value=0.0)])[0]
    assert res.successful
    for name, value in (('marker_rate_hz', -1.0), ('deformation_scale', math.nan)):
        res = st.node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and name in res.reason


def test_rviz_config_matches_topics_and_primary_frame():
    import os
    from conftest import ROOT
    with open(os.path.join(ROOT, 'config', 'discus.rviz')) as f:
        config = yaml.safe_load(f)
    manager = config['Visualization Manager']
    skylab = model_data(os.path.join(ROOT, 'config', 'skylab.yaml'))
    assert manager['Global Options']['Fixed Frame'] == skylab['modules'][0]['name']
    topics = {d['Topic']['Value']: d['Topic'] for d in manager['Displays']
              if d['Class'] == 'rviz_default_plugins/MarkerArray'}
    assert set(topics) == {'/station_markers', '/mode_markers', '/deformation_markers'}
    assert topics['/station_markers']['Durability Policy'] == 'Transient Local'
    assert all(t['Reliability Policy'] == 'Reliable' for t in topics.values())


def test_deformation_markers_on_the_wall_clock(ros):
    """Without sim time the integration thread draws them in the slack after its ticks."""
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import MarkerArray
    from discus_ros.nodes.response_node import ResponseNode
    node = ros.add(ResponseNode(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL), Parameter('rate_hz', value=50.0),
        Parameter('marker_rate_hz', value=20.0), Parameter('marker_surfaces', value=True)]))
    got = Collector(ros.node('viewer'), MarkerArray, 'deformation_markers', 10)
    assert wait_for(lambda: got.count() >= 5, 10.0), 'no deformation_markers'
    check_valid(got.last(), model_data()['modules'][0]['name'], 'deformed')
    res = node.set_parameters([Parameter('marker_rate_hz', value=0.0)])[0]
    assert res.successful
    n = got.count()
    assert wait_for(lambda: node.counters['ticks'] > 20, 10.0)
    assert got.count() <= n + 1              # at most one already under way
