"""
A compiled latency probe of the response node: ``latency_probe.c`` on rcl, built here.

Issue 16, point 5: a Python subscriber's own callback latency at 1 kHz (p99 2.4 ms on these
machines, ../shared/ros2-pip.md) is above the 2 ms target by itself, so the Python probe
of ``bench_ros`` cannot tell whether the node holds it for a compiled client. rclcpp is
not in the ROS 2 wheels, but rcl's C headers and libraries are: :func:`build` compiles
``latency_probe.c`` with the system C compiler against them, and :func:`c_latency` drives
it as ``ros_measure.bench_latency`` drives the Python probe (the node reset between
samples, here over its ``reset`` service; the wrench sent and the loads taken by the C
process). Asserts nothing; used by ``bench_ros.py --c-probe``.
"""

import os
import shutil
import subprocess
import sys
import sysconfig

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from ros_client import (first_child, percentiles, sleep_floor_result,  # noqa: E402, I100
                        start_sleep_floor, stop)
from ros_measure import start_response  # noqa: E402

#: The libraries the probe links (the rosidl C type support of its two message types).
LIBRARIES = ('rcl', 'rcutils', 'rmw', 'rosidl_runtime_c', 'std_msgs__rosidl_typesupport_c',
             'std_msgs__rosidl_generator_c', 'geometry_msgs__rosidl_typesupport_c',
             'geometry_msgs__rosidl_generator_c', 'm')


def build(directory):
    """
    Compile the probe into ``directory``; return (path, '') or (None, why it could not be).

    The wheels put each package's headers in ``$VIRTUAL_ENV/include/<package>`` and the
    libraries in ``$VIRTUAL_ENV/lib``, with their own dependencies in the
    ``site-packages/*.libs`` directories of this interpreter's LD_LIBRARY_PATH (set by
    the wheels' start-up hook); some of them need libpython's symbols, so it is linked too.
    """
    compiler = shutil.which('cc') or shutil.which('gcc')
    if compiler is None:
        return None, 'no C compiler (cc, gcc) on PATH'
    prefix = sys.prefix
    include = os.path.join(prefix, 'include')
    if not os.path.isdir(os.path.join(include, 'rcl')):
        return None, f'no rcl headers under {include}'
    exe = os.path.join(directory, 'latency_probe')
    libdir = sysconfig.get_config_var('LIBDIR')
    command = [compiler, '-O2', '-Wno-unused-result', '-o', exe,
               os.path.join(HERE, 'latency_probe.c')]
    command += [f'-I{os.path.join(include, d)}' for d in sorted(os.listdir(include))]
    command += ['-Wl,--no-as-needed', f'-L{libdir}', f'-lpython{sysconfig.get_python_version()}',
                f'-Wl,-rpath,{libdir}', f'-L{os.path.join(prefix, "lib")}']
    command += [f'-l{name}' for name in LIBRARIES]
    command += [f'-Wl,-rpath-link,{d}' for d in
                os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep) if d]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        return None, f'the probe did not build: {done.stderr.strip().splitlines()[-1:]}'
    return exe, ''


def c_latency(client, model, exe, samples_wanted, params=(), ns='/cprobe'):
    """
    Return (to the C process, to its middleware, floor, timeouts): (p50, p99, n) ms twice.

    Skylab-like ``model``, 1 kHz integration and output, ``params`` as for
    ``ros_measure.start_response`` (``load_array`` must be on: the probe reads
    ``interface_loads_array``); a bare sleep loop at 1 kHz runs alongside (``floor``:
    wake-ups, missed, worst ms). ``timeouts``: samples the probe gave up after 2 s (no
    load at rest, or none reflecting the wrench), counted and left out.
    """
    from std_srvs.srv import Trigger
    from discus_ros.core.model import load_model
    from discus_ros.core.response import ResponseModel
    child, primary = first_child(model)
    index = ResponseModel(load_model(model)).interface_names.index(child)
    proc = start_response(model, 1000.0, 1000.0, ns, params=params)
    probe = subprocess.Popen([exe, f'{ns}/interface_loads_array', f'{ns}/wrench', primary,
                              str(index)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True, bufsize=1)
    reset = client.node.create_client(Trigger, f'{ns}/reset')
    floor = None
    try:
        if probe.stdout.readline().strip() != 'ready':
            raise RuntimeError('the C probe did not start')
        client.spin_until(reset.service_is_ready, 60.0, 'the reset service')
        floor = start_sleep_floor(1000.0, 3600.0)
        own, middleware, timeouts = [], [], []
        for i in range(samples_wanted + 5):
            future = reset.call_async(Trigger.Request())
            client.spin_until(future.done, 10.0, 'reset')
            probe.stdin.write('go\n')
            line = probe.stdout.readline().split()
            if line[:1] == ['timeout']:
                timeouts.append(line[1])
                continue
            if len(line) != 2:
                raise RuntimeError('the C probe stopped')
            if i >= 5:
                own.append(float(line[0]) * 1e-3)
                middleware.append(float(line[1]) * 1e-3)
        result = sleep_floor_result(floor)
        floor = None
        if not own:
            raise RuntimeError(f'the C probe gave up every sample (states {timeouts[:5]})')
        return percentiles(own), percentiles(middleware), result, timeouts
    finally:
        if floor is not None:
            floor.kill()
        if probe.poll() is None:
            probe.stdin.write('quit\n')
            try:
                probe.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                probe.kill()
        stop(proc)
        client.node.destroy_client(reset)
