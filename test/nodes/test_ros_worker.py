"""
The response node's re-synthesis worker process (``resynthesis_process``, the default).

In-process node on Skylab and simulated time (node_harness's SimStation).
A worker killed between changes is replaced and the docking is applied; a re-synthesis
that fails in the worker (here: beyond a timeout, the worker stopped) is one line in
``last_change_error``, the station stays as it is and the next docking works; with
``resynthesis_process`` false no worker runs and the docking is built on the thread.
"""

import os
import signal

from conftest import Collector, diagnostic_values, wait_for
from node_harness import CAPTURE, SimStation


def docked(st):
    return 'Rescue_CSM' in st.node.response.live.configuration.docked


def diagnostics(st):
    """Return a function giving the latest /diagnostics values of the node (None: none yet)."""
    from diagnostic_msgs.msg import DiagnosticArray
    diag = Collector(st.probe, DiagnosticArray, '/diagnostics')

    def latest():
        for msg in reversed(diag.received()):
            values = diagnostic_values(msg, 'modal_response')
            if values is not None:
                return values
        return None
    return latest


def test_killed_worker_is_replaced_and_the_docking_applied(ros):
    st = SimStation(ros)
    builder = st.node.response.live.cache.builder
    assert not builder.local and wait_for(lambda: builder.pid is not None, 10.0)
    pid = builder.pid
    os.kill(pid, signal.SIGKILL)
    assert wait_for(lambda: builder.pid is None, 10.0)
    st.advance_to(1.0)
    st.dock('Rescue_CSM', CAPTURE)
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    st.advance_to(1.0 + 0.005)
    st.settled()
    assert docked(st) and 'Rescue_CSM' in st.node.model.interface_names
    assert builder.restarts == 1 and builder.pid not in (None, pid)
    latest = diagnostics(st)
    assert wait_for(lambda: (latest() or {}).get('configuration_changes') == '1', 10.0)
    assert latest()['resynthesis_worker'] == f'process {builder.pid}'
    assert latest()['resynthesis_worker_restarts'] == '1'


def test_failed_resynthesis_is_one_line_and_the_next_docking_works(ros):
    st = SimStation(ros)
    builder = st.node.response.live.cache.builder
    builder.timeout_s = 1e-6               # no build answers that fast: the worker is stopped
    st.advance_to(1.0)
    latest = diagnostics(st)
    st.dock('Rescue_CSM', CAPTURE)
    assert wait_for(lambda: (latest() or {}).get('failed_changes') == '1', 60.0)
    error = latest()['last_change_error']
    assert error.startswith('re-synthesis worker: no answer within') and '\n' not in error
    assert not docked(st) and st.node.response.live.pending is None
    st.advance_to(1.005)                   # the station integrates on
    builder.timeout_s = None
    st.dock('Rescue_CSM', CAPTURE)
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    st.advance_to(1.010)
    st.settled()
    assert docked(st) and builder.restarts == 1


def test_resynthesis_on_the_thread_when_asked(ros):
    st = SimStation(ros, resynthesis_process=False)
    builder = st.node.response.live.cache.builder
    # A worker would have been started by configure, in the node's constructor: none is.
    assert builder.local and builder.pid is None
    st.advance_to(1.0)
    st.dock('Rescue_CSM', CAPTURE)
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    st.advance_to(1.005)
    st.settled()
    assert docked(st) and builder.pid is None
    latest = diagnostics(st)
    assert wait_for(lambda: (latest() or {}).get('resynthesis_worker') == 'thread', 10.0)
