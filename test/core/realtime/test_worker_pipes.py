"""
The re-synthesis worker when its caller goes away: it ends quietly, never with a traceback.

A node that fails its configure, or cleans up, closes the worker's pipes at any moment: before
the worker has sent its ready message, while it waits for a request, while it computes or sends
an answer. The worker used to print a ``BrokenPipeError`` traceback on the node's stderr. Each
moment is tried here on a worker process whose stderr is captured (the same command line
:class:`~discus_ros.core.realtime.resynthesis_worker.ModelWorker` starts), and through
ModelWorker itself in a separate interpreter (whose stderr the worker inherits).
"""

from multiprocessing.connection import Connection
import os
import subprocess
import sys
import time

import pytest
from repo_paths import ROOT


def start_worker():
    """Start the worker (``python -m ...resynthesis_worker``); return (process, send, receive)."""
    to_child, child_in = os.pipe()[::-1]
    child_out, from_child = os.pipe()[::-1]
    proc = subprocess.Popen(
        [sys.executable, '-m', 'discus_ros.core.realtime.resynthesis_worker', str(child_in),
         str(child_out), '0'],
        pass_fds=(child_in, child_out), stdin=subprocess.DEVNULL, stderr=subprocess.PIPE,
        cwd=ROOT)
    os.close(child_in)
    os.close(child_out)
    return proc, Connection(to_child, readable=False), Connection(from_child, writable=False)


def quiet_end(proc):
    """Wait for the worker; check it ended with status 0 and wrote nothing on stderr."""
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0 and err.decode() == '', err.decode()


def test_caller_gone_before_the_ready_message():
    proc, send, recv = start_worker()
    send.close()
    recv.close()
    quiet_end(proc)


def test_caller_gone_while_the_worker_waits():
    proc, send, recv = start_worker()
    assert recv.recv()[0] == 'ready'
    send.close()
    recv.close()
    quiet_end(proc)


@pytest.mark.parametrize('answer', ['result', 'error'])
def test_caller_gone_while_the_worker_answers(answer):
    proc, send, recv = start_worker()
    assert recv.recv()[0] == 'ready'
    # A request still running when the caller stops reading: its answer meets a closed pipe.
    send.send((time.sleep, (0.3,)) if answer == 'result' else (int, ('not a number',)))
    recv.close()                        # it computes, then finds no reader
    send.close()
    quiet_end(proc)


def test_model_worker_closed_at_once_prints_nothing():
    # A node whose configure fails right after starting its worker: start, then close.
    code = ('from discus_ros.core.realtime.resynthesis_worker import ModelWorker\n'
            'w = ModelWorker(start=True)\n'
            'w.close()\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0 and proc.stderr == '', proc.stderr
