"""
``output_profile``: the lean output path chosen by the node itself for fast outputs.

On simulated time (the test's /clock), the example model. The reference for what is
published is the profile's definition (docs/ros.md, ``output_profile``): the lean profile
publishes ``interface_loads_array`` at every output and the per-child loads, the poses and
the state at every 10th (staggered by N // 3, as ``*_every`` 10 does), the full profile
what the parameters say.
"""

from conftest import Collector, diagnostic_values, wait_for
from node_harness import array_stamp, Recorder, Station
import pytest

H = 0.001                       # s, the grid and output period (1 kHz)


def header_stamp(msg):
    from discus_ros.ros.convert import stamp_nanoseconds
    return stamp_nanoseconds(msg.header.stamp)


def test_output_settings_lean_where_asked_or_fast_and_explicit_values_kept():
    from discus_ros.nodes.response_outputs import LEAN_BELOW_NS, output_settings
    base = {'output_profile': 'auto', 'load_array': False, 'loads_every': 1,
            'poses_every': 1, 'state_every': 1, 'output_catch_up': 0}
    values, profile, why = output_settings(base, 1000000)          # 1 kHz
    assert (profile, why) == ('lean', 'auto: 1000 Hz outputs')
    assert values == {**base, 'load_array': True, 'loads_every': 10, 'poses_every': 10,
                      'state_every': 10, 'output_catch_up': 10}
    # 500 Hz exactly is full (lean is for shorter periods), 501 Hz lean.
    assert output_settings(base, LEAN_BELOW_NS)[1:] == ('full', 'auto: 500 Hz outputs')
    assert output_settings(base, LEAN_BELOW_NS - 4000)[1] == 'lean'
    # A value set otherwise is kept: never (0), every 3rd, an explicit catch-up.
    explicit = {**base, 'loads_every': 0, 'poses_every': 3, 'output_catch_up': 5}
    values = output_settings(explicit, 1000000)[0]
    assert (values['loads_every'], values['poses_every'], values['state_every'],
            values['output_catch_up']) == (0, 3, 10, 5)
    # Asked for: full at 1 kHz keeps everything; lean at 100 Hz applies.
    assert output_settings({**base, 'output_profile': 'full'}, 1000000) == (
        base | {'output_profile': 'full'}, 'full', 'asked')
    assert output_settings({**base, 'output_profile': 'lean'}, 10000000)[1:] == (
        'lean', 'asked')


def published(st, count, array=True):
    """Advance /clock ``count`` output periods from 2 s on; return the records per topic."""
    from geometry_msgs.msg import PoseArray, WrenchStamped
    from std_msgs.msg import Float64MultiArray
    child = st.node.model.interface_names[0]
    got = {'array': Recorder(st.probe, Float64MultiArray, 'interface_loads_array', array_stamp),
           'load': Recorder(st.probe, WrenchStamped, f'interface_loads/{child}', header_stamp),
           'poses': Recorder(st.probe, PoseArray, 'module_poses', header_stamp)}
    states = []
    st.probe.create_subscription(Float64MultiArray, 'modal_state', states.append, 100)
    got['states'] = states
    start = st.node.counters['outputs']
    # Every subscription matched with its publisher before the first output counts.
    assert wait_for(lambda: all(s.get_publisher_count() > 0 for s in st.probe.subscriptions
                                if s.topic_name.split('/')[-1] in (
                                    child, 'module_poses', 'modal_state')
                                + (('interface_loads_array',) if array else ())), 10.0)
    for k in range(count):
        st.advance_to(2.0 + k * H)
    assert wait_for(lambda: st.node.counters['outputs'] == start + count, 10.0)
    return got, start


@pytest.mark.parametrize('profile', ['auto', 'full'])
def test_1_khz_outputs_with_the_defaults_take_the_lean_path_and_say_so(ros, profile):
    from diagnostic_msgs.msg import DiagnosticArray
    extra = {} if profile == 'auto' else {'output_profile': 'full'}
    st = Station(ros, rate_hz=1000.0, **extra)
    diagnostics = Collector(st.probe, DiagnosticArray, '/diagnostics')

    def reported():
        for msg in reversed(diagnostics.received()):
            values = diagnostic_values(msg, 'modal_response')
            if values is not None and 'output_profile' in values:
                return values['output_profile']
        return None
    want = 'lean (auto: 1000 Hz outputs)' if profile == 'auto' else 'full (asked)'
    assert wait_for(lambda: reported() == want, 10.0), reported()
    if profile == 'full':
        assert st.node.count_publishers('interface_loads_array') == 0
    else:
        assert wait_for(lambda: st.node.count_publishers('interface_loads_array') == 1, 10.0)
    count = 30
    got, start = published(st, count, array=profile == 'auto')
    outputs = range(start, start + count)       # the node's output counter of each

    def stamps_of(pick):
        return [2000000000 + k * 1000000 for k, n in enumerate(outputs) if pick(n)]

    # Each topic's messages arrive in order, the topics independently: each waited for.
    assert wait_for(lambda: got['load'].stamps()[-1:] == stamps_of(
        lambda n: profile == 'full' or n % 10 == 0)[-1:], 10.0)
    if profile == 'auto':
        assert wait_for(lambda: got['array'].stamps()[-count:] == stamps_of(lambda n: True),
                        10.0), got['array'].stamps()[-count:]
        assert [t for t in got['load'].stamps() if t >= 2000000000] == stamps_of(
            lambda n: n % 10 == 0)
        assert wait_for(lambda: [t for t in got['poses'].stamps() if t >= 2000000000]
                        == stamps_of(lambda n: n % 10 == 3), 10.0)
        assert wait_for(lambda: len(got['states']) >= len(stamps_of(lambda n: n % 10 == 6)),
                        10.0)
    else:
        assert [t for t in got['load'].stamps() if t >= 2000000000] == stamps_of(
            lambda n: True)
        assert wait_for(lambda: [t for t in got['poses'].stamps() if t >= 2000000000]
                        == stamps_of(lambda n: True), 10.0)
