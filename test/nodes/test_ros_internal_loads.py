"""
The ``internal_loads`` topic of response_node: a station whose part has a load recovery matrix.

A hub carrying pyYeti's outboard Craig-Bampton part with its MEF1 (408 CBAR element forces,
test/fe/test_fe_load_recovery.py checks them against pyYeti's CLA data recovery). On
simulated time at 200 Hz: the message's layout names every internal load, and its values are
those of an offline :class:`~discus_ros.core.response.ResponseSimulator` of the same model
stepped with the same wrench from rest, to round-off. A model without internal loads has no
such topic.
"""

from cla_harness import cla_file, hub_outboard
from conftest import wait_for
from node_harness import Recorder, Station
import numpy as np
import pytest

pyyeti = pytest.importorskip('pyyeti')
H = 0.005
WRENCH = [0.3, -0.5, 2.0, 0.05, 0.02, -0.04]


def test_internal_loads_are_published_with_the_loads(ros, tmp_path):
    from std_msgs.msg import Float64MultiArray
    from discus_ros.core.response import ResponseSimulator
    from discus_ros.ros.convert import internal_loads_from_message
    rows = cla_file('outboard.pch')
    path = hub_outboard(tmp_path, f'ltm: MEF1, ltm_rows: {rows}, ltm_element: CBAR')
    st = Station(ros, model_file=str(path), rate_hz=200.0, publish_rate_hz=200.0)
    model = st.node.model
    assert model.n_internal_rows == 408
    got = Recorder(st.probe, Float64MultiArray, 'internal_loads',
                   lambda msg: internal_loads_from_message(msg)[2])
    assert wait_for(lambda: st.node.count_publishers('internal_loads') == 1, 10.0)
    st.advance_to(1.0)
    st.send('hub', WRENCH)
    st.wait_accepted(1)
    steps = 8
    for k in range(1, steps + 1):
        st.advance_to(1.0 + k * H)
    last = 1000000000 + int(round(steps * H * 1e9))
    assert wait_for(lambda: got.stamps() and got.stamps()[-1] == last, 10.0)
    ref = ResponseSimulator(model)
    for k in range(1, steps + 1):
        ref.step(H, {'hub': WRENCH})
        stamp = 1000000000 + int(round(k * H * 1e9))
        names, values, ns = internal_loads_from_message(got.by_stamp[stamp])
        assert names == model.internal_load_names and ns == stamp
        want = ref.internal_load_array()
        assert np.abs(want).max() > 0
        np.testing.assert_allclose(values, want, rtol=0, atol=1e-10 * np.abs(want).max())


def test_a_model_without_internal_loads_has_no_topic(ros):
    st = Station(ros, rate_hz=200.0)
    assert st.node.model.n_internal_rows == 0
    st.advance_to(0.5)
    assert st.node.count_publishers('internal_loads') == 0
