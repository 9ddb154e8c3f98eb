"""
A FIFO or a device as an ``fe:`` file never hangs a node, at start or at run time.

Before, the FE cache hashed ``fe:`` files with a plain ``open()`` before the file checks:
a FIFO as an appendage's mass matrix hung both nodes at start (no line, no exit) and, set
at run time, wedged the node's loader thread for good ("loading ..." for ever,
``reload_model`` "still loading after 60 s"). Here each node is started on such a model
(one error line, exit status 2) and given one at run time (the load fails at once with the
file's reason, the old model stays in service, the loader then loads a good model).
Every wait is bounded; a FIFO left open for reading is released so nothing stays blocked.
"""

import os

from conftest import EXAMPLE_MODEL, wait_for
import pytest
from repo_paths import ROOT

BOOM = os.path.join(ROOT, 'docs', 'fe-example')
KINDS = ('FIFO', '/dev/zero', 'symlink to /dev/zero')


def fe_model(tmp_path, mass, name='station.yaml'):
    """Write a model whose appendage's fe: mass matrix is ``mass``; return its path."""
    path = tmp_path / name
    path.write_text(
        'name: fe station\nmodules:\n'
        '  - {name: hub, mass: 60.0, center_of_mass: [0, 0, 0], inertia: [9, 11, 13, 0, 0, 0]}\n'
        'appendages:\n  - name: boom\n    parent: hub\n    mount: {position: [0.5, 0, 0]}\n'
        f'    fe: {{format: matrices, mass: {mass}, '
        f'stiffness: {os.path.join(BOOM, "boom_K.mtx")}, '
        f'grids: {os.path.join(BOOM, "boom_grids.csv")}, boundary: 1, units: mm-kg-s, '
        'mode_count: 4}\n')
    return str(path)


def special(tmp_path, kind):
    """Return the path of a special file of ``kind`` (made in ``tmp_path``)."""
    if kind == '/dev/zero':
        return '/dev/zero'
    path = str(tmp_path / f'special_{len(os.listdir(tmp_path))}.mtx')
    if kind == 'FIFO':
        os.mkfifo(path)
    else:
        os.symlink('/dev/zero', path)
    return path


def release(path):
    """Open a FIFO for writing without blocking, so that a reader blocked on it returns."""
    try:
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
    except OSError:
        pass


@pytest.mark.parametrize('kind', KINDS)
@pytest.mark.parametrize('executable', ['response_node', 'modal_server'])
def test_special_fe_file_at_start_is_one_line_and_exit_2(processes, tmp_path, executable, kind):
    path = special(tmp_path, kind)
    proc = processes.start('run', executable, '--ros-args', '-p',
                           f'model_file:={fe_model(tmp_path, path)}')
    try:
        proc.wait(timeout=60.0)
    except Exception:  # noqa: B902 - a hang: release it and fail with the output
        release(path)
        pytest.fail(f'{executable} hung at start: {processes.output(proc)[-2000:]}')
    out = processes.output(proc)
    assert proc.returncode == 2, out
    errors = [line for line in out.splitlines() if 'error' in line]
    assert len(errors) == 1 and 'Traceback' not in out, out
    assert f"appendage 'boom', field 'fe': {path}: not a regular file" in errors[0], out


def _node(ros, executable):
    from rclpy.parameter import Parameter
    from discus_ros.nodes.modal_server import ModalServer
    from discus_ros.nodes.response_node import ResponseNode
    make = ModalServer if executable == 'modal_server' else ResponseNode
    return ros.add(make(context=ros.context, parameter_overrides=[
        Parameter('model_file', value=EXAMPLE_MODEL)]))


@pytest.mark.parametrize('executable', ['response_node', 'modal_server'])
def test_special_fe_file_at_run_time_never_wedges_the_loader(ros, tmp_path, executable):
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger
    node = _node(ros, executable)
    probe = ros.node('probe')
    good = fe_model(tmp_path, os.path.join(BOOM, 'boom_M.mtx'), 'good.yaml')
    failures = 0
    for kind in KINDS:
        path = special(tmp_path, kind)
        model = fe_model(tmp_path, path, f'bad_{failures}.yaml')
        result = node.set_parameters([Parameter('model_file', value=model)])[0]
        assert result.successful, result.reason           # the model file itself is regular
        failures += 1
        if not wait_for(lambda: node.loader.failures == failures, 30.0):
            release(path)
            pytest.fail(f'the loader is wedged on a {kind} fe: file')
        assert f'{path}: not a regular file' in node.loader.last_error
        assert node.loader.loading is None
        assert wait_for(lambda: node.get_parameter('model_file').value == EXAMPLE_MODEL, 10.0)
        assert node.loader.in_service[0] == EXAMPLE_MODEL
    if executable == 'modal_server':
        # reload_model re-reads on the same loader thread: answered, not "still loading".
        reload_model = probe.create_client(Trigger, 'reload_model')
        answer = ros.call(reload_model, Trigger.Request(), timeout=30.0)
        assert answer.success, answer.message
        assert ros.call(probe.create_client(Trigger, 'get_modes'), Trigger.Request()).success
    # The loader still loads: the good FE model comes into service.
    loads = node.loader.loads
    assert node.set_parameters([Parameter('model_file', value=good)])[0].successful
    assert wait_for(lambda: node.loader.loads > loads, 60.0), node.loader.last_error
    assert node.loader.in_service[0] == good
