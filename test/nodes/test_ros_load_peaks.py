"""
``interface_load_peaks`` and ``reset_load_peaks``: the running peaks of a live run.

A docking of the Rescue_CSM at 0.03 m/s on Skylab in the response node on the wall clock,
from rest, against ``discus simulate --scenario`` of the same docking (the offline run
of a user, a subprocess) with the node's integration step as ``--dt``.

The bound. Both are exact zero-order-hold steps of the same step h from the same state
(rest, then the capture velocity carried over at a grid time): the node's grid and the
offline one coincide relative to the capture (the node swaps at a grid time, the offline
event is at a multiple of h), so they sample the same continuous response at the same
instants and the peaks differ by rounding only: the eigen-solutions of two builds of the
same configuration (a worker process and this one, 1e-13 relative here) and the products
of some hundreds of steps, well under 1e-9 of the peak (measured about 1e-13; the bound
keeps more than 10^3 between). A different step would not be rounding: sampling a
response A sin(w t) every h misses its maximum by up to A (1 - cos(w h / 2)), 160 N of the
14.6 kN capture peak at h = 5 ms (docs/ros.md, "Load peaks").

The node is idle in one case and stalled 0.3 s across the capture in the other (its lock
held from the test, as a loaded machine holds its thread): the outputs due meanwhile are
published late, none skipped (the default ``output_catch_up``), and the peaks are the same.
A 10 Hz output rate over a 1 kHz grid shows that the peaks do not come from the outputs.
"""

import json
import os
import subprocess
import threading
import time

from conftest import Collector, diagnostic_values, discus_command, wait_for
import numpy as np
import pytest
from repo_paths import SKYLAB

CAPTURE = [-0.03, 0.0, 0.0, 0.0, 0.0, 0.0]
WINDOW_NS = 1000000000          # the peaks compared: from the capture to 1 s after it
ROUNDING = 1e-9                 # of the largest peak (module docstring)


class WallStation:
    """An in-process response node on Skylab, on the system clock, and its probes."""

    def __init__(self, ros, **params):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from rclpy.parameter import Parameter
        from std_msgs.msg import Float64MultiArray
        from discus_ros.ros.qos import LATCHED_QOS
        from discus_ros.nodes.response_node import ResponseNode
        params.setdefault('model_file', SKYLAB)
        self.node = ros.add(ResponseNode(context=ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()]))
        self.ros = ros
        self.probe = ros.node('probe')
        self.peaks = Collector(self.probe, Float64MultiArray, 'interface_load_peaks',
                               LATCHED_QOS)
        self.loads = Collector(self.probe, WrenchStamped, 'interface_loads/Rescue_CSM', 1000)
        self.loads_sub = list(self.probe.subscriptions)[-1]
        self.diagnostics = Collector(self.probe, DiagnosticArray, '/diagnostics')
        self.dock_pub = self.probe.create_publisher(TwistStamped, 'dock', 10)
        assert wait_for(lambda: self.dock_pub.get_subscription_count() > 0, 10.0)
        assert wait_for(lambda: self.node.counters['outputs'] > 2, 30.0)

    def trigger(self, name):
        from std_srvs.srv import Trigger
        answer = self.ros.call(self.probe.create_client(Trigger, name), Trigger.Request())
        assert answer.success, answer.message
        return answer.message

    def peaks_through(self, start_ns, through_ns, timeout=30.0):
        """Return the first peaks message read back since ``start_ns`` up to ``through_ns``."""
        from discus_ros.ros.convert import load_peaks_from_message

        def found():
            for msg in self.peaks.received():
                got = load_peaks_from_message(msg)
                if got[3] == start_ns and got[4] >= through_ns:
                    return got
            return None
        got = wait_for(found, timeout)
        assert got, 'no interface_load_peaks message that recent'
        return got

    def status(self, name):
        """Return the latest /diagnostics value ``name`` of the node (None: none yet)."""
        for msg in reversed(self.diagnostics.received()):
            values = diagnostic_values(msg, 'modal_response')
            if values is not None:
                return values.get(name)
        return None


def offline_peaks(tmp_path, dt, capture_s, duration_s):
    """Return ``interface_load_peaks`` of ``discus simulate --scenario`` (a docking)."""
    scenario = tmp_path / 'dock.yaml'
    scenario.write_text(json.dumps({'format_version': 1, 'events': [
        {'time': capture_s, 'dock': 'Rescue_CSM', 'velocity': CAPTURE}]}))
    done = subprocess.run(discus_command() + [
        'simulate', SKYLAB, '--scenario', str(scenario), '--duration', repr(duration_s),
        '--dt', repr(dt), '--json'], capture_output=True, text=True, timeout=300,
        env=dict(os.environ))
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)['interface_load_peaks']


def stall(node, from_ns, seconds):
    """Hold the node's lock from ``from_ns`` (system clock) for ``seconds``, in a thread."""
    def hold():
        wait_for(lambda: time.time_ns() >= from_ns, 30.0, interval=0.001)
        with node.lock:                # what a loaded machine does to its thread
            end = time.monotonic() + seconds
            wait_for(lambda: time.monotonic() >= end, seconds + 1.0, interval=0.01)
    thread = threading.Thread(target=hold)
    thread.start()
    return thread


@pytest.mark.parametrize('rate_hz, publish_hz, stalled', [
    (200.0, 100.0, False), (200.0, 100.0, True), (1000.0, 10.0, False)],
    ids=['demo-rates-idle', 'demo-rates-stalled-at-the-capture', '10-Hz-outputs-on-1-kHz'])
def test_docking_peaks_equal_the_offline_run_on_the_same_grid(ros, tmp_path, rate_hz,
                                                              publish_hz, stalled):
    from discus_ros.ros.convert import nanoseconds_stamp, twist_message
    from std_msgs.msg import String
    st = WallStation(ros, rate_hz=rate_hz, publish_rate_hz=publish_hz)
    # A first docking and its undocking build both configurations' models (seconds on a
    # loaded machine; the node keeps them), so that the one measured is ready at once.
    undock = st.probe.create_publisher(String, 'undock', 10)
    assert wait_for(lambda: undock.get_subscription_count() > 0, 10.0)
    st.dock_pub.publish(twist_message(CAPTURE, 'Rescue_CSM', nanoseconds_stamp(0)))
    assert wait_for(lambda: st.status('configuration_changes') == '1', 120.0)
    undock.publish(String(data='Rescue_CSM'))
    assert wait_for(lambda: st.status('configuration_changes') == '2', 120.0)
    start = seconds_ns(st.trigger('reset'))             # at rest, the peaks from now
    # Stamped 2 s ahead: prepared (the models cached, the topic advertised) before it.
    due = time.time_ns() + 2000000000
    st.dock_pub.publish(twist_message(CAPTURE, 'Rescue_CSM', nanoseconds_stamp(due)))
    assert wait_for(lambda: st.node.response.change_due_ns is not None, 60.0)
    assert wait_for(lambda: st.loads_sub.get_publisher_count() > 0, 10.0)
    assert time.time_ns() < due         # matched before the capture: its first output counts
    holder = stall(st.node, due - 50000000, 0.3) if stalled else None
    assert wait_for(lambda: st.status('configuration_changes') == '3', 60.0)
    capture = seconds_ns(' at ' + st.status('last_change_time_s'))
    assert capture >= due
    peaks = st.peaks_through(start, capture + WINDOW_NS)
    if holder is not None:
        holder.join()
    children, values, times, _, through = peaks
    dt = 1.0 / rate_hz
    capture_s = 1.0                     # a multiple of dt: the offline event on its grid
    offline = offline_peaks(tmp_path, dt, capture_s, capture_s + (through - capture) * 1e-9)
    top = max(max(max(p['force']), max(p['torque'])) for p in offline.values())
    assert top > 1e4 and set(offline) <= set(children)
    for child, p in offline.items():
        row = children.index(child)
        magnitudes = np.concatenate([p['force'], p['torque']])
        np.testing.assert_allclose(np.abs(values[row, :6]), magnitudes, rtol=0,
                                   atol=ROUNDING * top, err_msg=child)
        big = magnitudes > 1e-6 * top       # a time means something where the peak is not 0
        node_after = (times[row, :6] - capture) * 1e-9
        np.testing.assert_allclose(node_after[big], (np.array(p['time_s']) - capture_s)[big],
                                   rtol=0, atol=1e-9, err_msg=child)
    # The capture peak itself, the vehicle's axial force, 0.025 s after capture at 5 ms.
    if rate_hz == 200.0:
        assert abs(values[children.index('Rescue_CSM'), 0] - 14616.4) < 0.1
    # Every output from the capture on was published (late, when the node was stalled), on
    # the grid; one skipped only where the node fell more than its catch-up (a second of
    # outputs) behind, and then counted (missed_outputs): a machine busy enough can do that,
    # the peaks above are exact all the same.
    period = int(round(1e9 / publish_hz))
    from discus_ros.ros.convert import stamp_nanoseconds
    stamps = sorted(stamp_nanoseconds(m.header.stamp) for m in st.loads.received())
    stamps = [t for t in stamps if capture <= t <= through]
    assert stamps and stamps[0] - capture < period
    gaps = np.diff(stamps)
    assert np.all(gaps % period == 0), 'an output off the grid'
    skipped = int(np.sum(gaps // period - 1))
    if skipped:
        assert wait_for(lambda: int(st.status('missed_outputs') or 0) >= skipped, 10.0), \
            f'{skipped} outputs skipped, not counted'
    if stalled:
        assert wait_for(lambda: int(st.status('late_outputs') or 0) > 0, 10.0)


def test_peaks_since_a_reset_are_those_of_every_output_when_every_step_is_one(ros):
    """
    Check the peaks since ``reset_load_peaks`` against every output published since.

    With an output at every step they are the largest values published on
    ``interface_loads/<child>`` since the reset, at the same stamps: the only state
    sampled and not published is the one just before the wrench acts (the loads on
    the other side of the jump of its direct part, the station at rest: zero), the
    wrench acting through the window. A subscriber joining late gets them; ``reset``
    (the station at rest) starts them again too.
    """
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import Float64MultiArray
    from discus_ros.ros.qos import LATCHED_QOS
    from discus_ros.ros.convert import (load_peaks_from_message, nanoseconds_stamp,
                                        stamp_nanoseconds, wrench_from_message, wrench_message)
    st = WallStation(ros, rate_hz=100.0, publish_rate_hz=100.0, wrench_timeout_s=10.0)
    children = list(st.node.model.interface_names)
    outputs = {c: Collector(st.probe, WrenchStamped, f'interface_loads/{c}', 1000)
               for c in children}
    pub = st.probe.create_publisher(WrenchStamped, 'wrench', 10)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    assert wait_for(lambda: all(o.count() for o in outputs.values()), 10.0)
    start = seconds_ns(st.trigger('reset_load_peaks'))
    # A push at the docking port, acting through the 2 s compared.
    pub.publish(wrench_message([-2000.0, 0, 0, 0, 0, 0], 'csm_docking_port',
                               nanoseconds_stamp(time.time_ns())))
    got_children, values, times, _, through = st.peaks_through(start, start + 2000000000)
    assert got_children == children

    def received_through(child):
        return any(stamp_nanoseconds(m.header.stamp) >= through
                   for m in outputs[child].received()[-200:])
    # The outputs up to `through` were published before these peaks, but their callbacks
    # here may come later (another subscription, a busy executor): wait for the last.
    assert wait_for(lambda: all(received_through(c) for c in children), 30.0)
    top = np.abs(values).max()
    assert top > 100.0
    for i, child in enumerate(children):
        published = [(stamp_nanoseconds(m.header.stamp), wrench_from_message(m)[1])
                     for m in outputs[child].received()]
        published = [(t, w) for t, w in published if start <= t <= through]
        stamps = {t for t, _ in published}
        gaps = [k for k in range((through - start) // 10000000 + 1)
                if start + k * 10000000 not in stamps]
        assert not gaps, (child, gaps[:3], len(gaps), st.node.counters)     # none missing
        rows = np.array([np.concatenate([w, [np.linalg.norm(w[:3]), np.linalg.norm(w[3:])]])
                         for _, w in published])
        best = np.abs(rows).argmax(axis=0)
        np.testing.assert_allclose(values[i], rows[best, range(8)], rtol=0, atol=1e-12 * top,
                                   err_msg=child)
        assert list(times[i]) == [published[k][0] for k in best], child
    # A subscriber joining now gets the latest peaks (transient local, depth 1).
    late = Collector(ros.node('late'), Float64MultiArray, 'interface_load_peaks', LATCHED_QOS)
    assert wait_for(lambda: late.count() > 0, 10.0)
    assert load_peaks_from_message(late.last())[3] == start
    # reset: the station at rest, the peaks from its time.
    again = seconds_ns(st.trigger('reset'))
    assert again > start and st.peaks_through(again, again)[3] == again
    assert st.node.response.peaks.start_ns == again


def seconds_ns(message):
    """Return the time of ``'... at 1797.000000005 s'`` (a reset's answer) as integer ns."""
    whole, frac = message.rsplit(' at ', 1)[1].split()[0].split('.')
    return int(whole) * 1000000000 + int(frac)
