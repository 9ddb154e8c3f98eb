"""
A GNC integrator's session with the nodes, all through the public command line and topics.

Start both nodes waiting for a manager (``autostart:=false``), list and drive
them with ``discus lifecycle``, drive the response, reconfigure while inactive,
clean up and configure again without a process restart, stop, start again.
"""

import os
import subprocess

from conftest import Collector, discus_command, EXAMPLE_MODEL, stop_process, wait_for
import numpy as np

NS = '/gnc'


def lifecycle(*args, timeout=60.0):
    """Run ``discus lifecycle ARGS``; return (exit status, output)."""
    done = subprocess.run(discus_command() + ['lifecycle', *args], capture_output=True,
                          text=True, timeout=timeout, env=dict(os.environ))
    return done.returncode, done.stdout + done.stderr


def test_integrator_session(ros, processes):
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger
    from discus_ros.ros.convert import wrench_message
    launch = processes.start('launch', '--ros-args', '-p', 'autostart:=false', '-p',
                             f'model_file:={EXAMPLE_MODEL}', '-p', 'publish_rate_hz:=20.0',
                             '-r', f'__ns:={NS}')
    server, response = f'{NS}/modal_server', f'{NS}/modal_response'
    probe = ros.node('integrator')
    state = Collector(probe, Float64MultiArray, f'{NS}/modal_state')
    wrench = probe.create_publisher(WrenchStamped, f'{NS}/wrench', 10)

    # Both nodes are up, unconfigured, and listed as managed nodes.
    assert wait_for(lambda: lifecycle('get', response) == (0, 'unconfigured\n'), 60.0,
                    interval=0.5), processes.output(launch)
    assert wait_for(lambda: lifecycle('get', server) == (0, 'unconfigured\n'), 60.0,
                    interval=0.5), processes.output(launch)
    # The graph of a new process fills within seconds: asked again if a node was not seen yet.
    listed = []
    assert wait_for(lambda: listed.append(lifecycle('nodes')) or (
        listed[-1][0] == 0 and {server, response} <= set(listed[-1][1].split())), 60.0,
        interval=0.5), listed
    code, out = lifecycle('list', response)
    assert code == 0 and out.split('\n')[:2] == ['configure -> configuring',
                                                 'shutdown -> shuttingdown'], out
    # A transition the state has not: refused, exit status 1, the state unchanged.
    code, out = lifecycle('set', response, 'activate')
    assert code == 1 and 'activate FAILED, now unconfigured' in out, out
    assert state.count() == 0

    # Bring both up; the modes are served, the response publishes and follows a wrench.
    for node in (server, response):
        code, out = lifecycle('set', node, 'configure', 'activate')
        assert code == 0 and out.strip().endswith('activate done, now active'), out
    answer = ros.call(probe.create_client(Trigger, f'{NS}/get_modes'), Trigger.Request(),
                      timeout=30.0)
    assert answer.success and '"model": "Example station"' in answer.message
    assert wait_for(lambda: state.count() >= 2, 20.0)
    width = len(state.last().data)
    assert wait_for(lambda: wrench.get_subscription_count() > 0, 20.0)

    def moved():
        wrench.publish(wrench_message([3000.0, 0, 0, 0, 0, 0], 'Core',
                                      probe.get_clock().now().to_msg()))
        return np.any(state.last().data)
    assert wait_for(moved, 20.0, interval=0.1)

    # Reconfigure while inactive: fewer modes, in service from the next activation.
    assert lifecycle('set', response, 'deactivate')[0] == 0
    params = probe.create_client(SetParameters, f'{response}/set_parameters')
    request = SetParameters.Request(
        parameters=[Parameter('max_modes', value=4).to_parameter_msg()])
    assert ros.call(params, request, timeout=30.0).results[0].successful
    assert lifecycle('set', response, 'activate')[0] == 0
    assert wait_for(lambda: len(state.last().data) < width, 20.0), width

    # Clean up and configure again, without a restart: at rest, the parameters kept.
    code, out = lifecycle('set', response, 'deactivate', 'cleanup', 'configure', 'activate')
    assert code == 0, out
    count = state.count()
    assert wait_for(lambda: state.count() > count + 1, 20.0)
    assert len(state.last().data) < width and not np.any(state.last().data)

    # Stop (SIGINT) and start again: autostart (the default) is active at once.
    assert stop_process(launch) == 0, processes.output(launch)
    again = processes.start('launch', '--ros-args', '-p', f'model_file:={EXAMPLE_MODEL}',
                            '-r', f'__ns:={NS}')
    assert wait_for(lambda: lifecycle('get', response) == (0, 'active\n'), 60.0,
                    interval=0.5), processes.output(again)
    assert stop_process(again) == 0, processes.output(again)


def test_lifecycle_command_errors():
    code, out = lifecycle('get', '/nobody_here', '--timeout', '1')
    assert code == 2 and '/nobody_here' in out and 'Traceback' not in out, out
    code, out = lifecycle('set', 'modal_response', 'explode')
    assert code == 2 and "unknown transition 'explode'" in out, out
    code, out = lifecycle('get')
    assert code == 2 and 'node name is required' in out, out
