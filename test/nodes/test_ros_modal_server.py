"""Tests of the modal_server node, in-process and as a ``discus run`` subprocess."""

import json
import threading

from conftest import EXAMPLE_MODEL, wait_for
import numpy as np
import yaml


def core_document(path, count=None):
    """Return the ``discus modes --json`` text computed directly by the core."""
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    return json.dumps(solve_modes(load_model(path), count=count).to_dict(), indent=2)


def renamed_model(tmp_path, name, stiffness_scale=1.0):
    """Write a copy of the example model, renamed, Lab interface scaled; return its path."""
    with open(EXAMPLE_MODEL) as f:
        data = yaml.safe_load(f)
    data['name'] = name
    itf = data['modules'][1]['interface']
    itf['stiffness'] = (stiffness_scale * np.array(itf['stiffness'], dtype=float)).tolist()
    path = tmp_path / f'{name.replace(" ", "_")}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def make_server(ros, **params):
    from rclpy.parameter import Parameter
    from discus_ros.nodes.modal_server import ModalServer
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(ModalServer(context=ros.context, parameter_overrides=overrides))


def trigger(ros, node, name):
    from std_srvs.srv import Trigger
    client = node.create_client(Trigger, name)
    return ros.call(client, Trigger.Request())


def latched(ros, node, topic):
    """Subscribe with the latched QoS and return the list receiving messages."""
    from std_msgs.msg import Float64MultiArray
    from discus_ros.ros.qos import LATCHED_QOS
    got = []
    node.create_subscription(Float64MultiArray, topic, got.append, LATCHED_QOS)
    return got


def test_get_modes_and_latched_topics_match_core(ros):
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.ros.convert import multiarray_to_array
    make_server(ros, model_file=EXAMPLE_MODEL)
    client = ros.node('client')
    answer = trigger(ros, client, 'get_modes')
    assert answer.success
    assert answer.message == core_document(EXAMPLE_MODEL)
    # Subscribers that join after the publication still get the latched messages.
    freqs = latched(ros, client, 'mode_frequencies')
    shapes = latched(ros, client, 'mode_shapes')
    assert wait_for(lambda: freqs and shapes, 10.0)
    result = solve_modes(load_model(EXAMPLE_MODEL))
    np.testing.assert_allclose(multiarray_to_array(freqs[-1]), result.frequencies_hz, rtol=1e-12)
    assert [d.label for d in shapes[-1].layout.dim] == ['mode', 'dof']
    np.testing.assert_allclose(multiarray_to_array(shapes[-1]), result.shapes.T, atol=1e-12)
    # Mass-normalised rows: phi_j^T M phi_j = 1 (independent of the layout bookkeeping).
    phi = multiarray_to_array(shapes[-1])
    gram = phi @ result.system.mass.toarray() @ phi.T
    np.testing.assert_allclose(gram, np.eye(len(phi)), atol=1e-8)


def test_parameters_validated_and_model_switched(ros, tmp_path):
    from rclpy.parameter import Parameter
    server = make_server(ros, model_file=EXAMPLE_MODEL)
    client = ros.node('client')
    freqs = latched(ros, client, 'mode_frequencies')
    assert wait_for(lambda: freqs, 10.0)
    res = server.set_parameters([Parameter('max_modes', value=-1)])[0]
    assert not res.successful and 'max_modes' in res.reason
    res = server.set_parameters([Parameter('max_modes', value=3)])[0]
    assert res.successful
    assert wait_for(lambda: len(freqs[-1].data) == 3, 10.0)
    assert trigger(ros, client, 'get_modes').message == core_document(EXAMPLE_MODEL, count=3)

    # A missing file is refused at once (its metadata); an invalid one is read on the loader's
    # thread: the old model stays in service, the parameter is restored, the reason logged.
    res = server.set_parameters([Parameter('model_file', value=str(tmp_path / 'no.yaml'))])[0]
    assert not res.successful and 'no.yaml: cannot read file' in res.reason
    bad = tmp_path / 'bad.yaml'
    bad.write_text('format_version: 1\nname: Bad\nmodules:\n  - name: Core\n    mass: -5.0\n')
    res = server.set_parameters([Parameter('model_file', value=str(bad))])[0]
    assert res.successful, res.reason
    assert wait_for(lambda: server.loader.failures == 1, 10.0)
    assert 'bad.yaml' in server.loader.last_error and '\n' not in server.loader.last_error
    assert wait_for(lambda: server.get_parameter('model_file').value == EXAMPLE_MODEL, 10.0)
    assert trigger(ros, client, 'get_modes').message == core_document(EXAMPLE_MODEL, count=3)

    other = renamed_model(tmp_path, 'Other station', stiffness_scale=2.0)
    res = server.set_parameters([Parameter('model_file', value=str(other))])[0]
    assert res.successful, res.reason
    assert wait_for(lambda: server.snapshot.model_file == str(other), 10.0)
    assert trigger(ros, client, 'get_modes').message == core_document(other, count=3)
    assert wait_for(lambda: server.loader.last_error == '', 10.0)    # set once installed


def test_reload_bad_file_keeps_old_model(ros, tmp_path):
    path = renamed_model(tmp_path, 'Reloaded')
    make_server(ros, model_file=str(path))
    client = ros.node('client')
    good = core_document(path)
    path.write_text('format_version: 1\nname: [unclosed\n')
    answer = trigger(ros, client, 'reload_model')
    assert not answer.success
    assert str(path.name) in answer.message and '\n' not in answer.message
    assert trigger(ros, client, 'get_modes').message == good
    # A fixed file is picked up by the next reload.
    renamed_model(tmp_path, 'Reloaded', stiffness_scale=0.5)
    answer = trigger(ros, client, 'reload_model')
    assert answer.success, answer.message
    assert trigger(ros, client, 'get_modes').message == core_document(path)
    assert trigger(ros, client, 'get_modes').message != good


def test_reload_under_concurrent_calls_serves_whole_models(ros, tmp_path):
    from std_srvs.srv import Trigger
    path = tmp_path / 'flip.yaml'
    a_path = renamed_model(tmp_path, 'Model A', stiffness_scale=1.0)
    b_path = renamed_model(tmp_path, 'Model B', stiffness_scale=3.0)
    docs = {core_document(a_path), core_document(b_path)}
    path.write_text(a_path.read_text())
    make_server(ros, model_file=str(path))
    answers, errors = [], []
    stop = threading.Event()

    def hammer(index):
        node = ros.node(f'hammer{index}')
        client = node.create_client(Trigger, 'get_modes')
        try:
            while not stop.is_set():
                answers.append(ros.call(client, Trigger.Request()).message)
        except AssertionError as exc:
            errors.append(exc)

    threads = [threading.Thread(target=hammer, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    reloader = ros.node('reloader')
    try:
        for i in range(8):
            path.write_text((b_path if i % 2 == 0 else a_path).read_text())
            assert trigger(ros, reloader, 'reload_model').success
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=20.0)
    assert not errors
    assert len(answers) > 10
    assert set(answers) <= docs
    assert len(set(answers)) == 2


def test_discus_run_subprocess(ros, processes, tmp_path):
    path = renamed_model(tmp_path, 'Subprocess station')
    proc = processes.start('run', 'modal_server', '--ros-args', '-p', f'model_file:={path}',
                           '-r', '__ns:=/skylab')
    client = ros.node('client')
    answer = trigger(ros, client, '/skylab/get_modes')
    assert answer.success
    assert answer.message == core_document(path)
    from conftest import stop_process
    assert stop_process(proc) == 0, processes.output(proc)


def test_bad_start_exits_with_one_line(processes, tmp_path):
    bad = tmp_path / 'broken.yaml'
    bad.write_text('format_version: 1\nname: Broken\nmodules: {}\n')
    for args, needle in [(['-p', f'model_file:={bad}'], 'broken.yaml'),
                         (['-p', 'max_modes:=-2'], 'max_modes')]:
        proc = processes.start('run', 'modal_server', '--ros-args', *args)
        proc.wait(timeout=60.0)
        out = processes.output(proc)
        assert proc.returncode == 2, out
        assert needle in out and 'Traceback' not in out
