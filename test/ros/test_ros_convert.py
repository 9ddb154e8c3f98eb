"""ros_convert: message fields written and read back exactly (no ROS context needed)."""

from discus_ros.ros import cdr, convert as ros_convert
import numpy as np


def test_wrench_message_round_trip_and_refill_in_place():
    stamp = ros_convert.nanoseconds_stamp(1797169460468932802)
    msg = ros_convert.wrench_message([1.0, -2.0, 3.5, 4.0, 5.0, -6.25], 'ATM_SA_1', stamp)
    frame, w = ros_convert.wrench_from_message(msg)
    assert frame == 'ATM_SA_1'
    np.testing.assert_array_equal(w, [1.0, -2.0, 3.5, 4.0, 5.0, -6.25])
    later = ros_convert.nanoseconds_stamp(1797169460478932802)
    same = ros_convert.fill_wrench_message(msg, [0.5, 0.0, -1e-300, 7.0, 8.0, 9.0], later)
    assert same is msg and msg.header.frame_id == 'ATM_SA_1'
    assert ros_convert.stamp_nanoseconds(msg.header.stamp) == 1797169460478932802
    np.testing.assert_array_equal(ros_convert.wrench_from_message(msg)[1],
                                  [0.5, 0.0, -1e-300, 7.0, 8.0, 9.0])


def test_wrench_from_cdr_reads_what_rclpy_serializes():
    # The reference: rclpy's own serializer (Fast DDS type support), for frame ids of every
    # length modulo 8 (the padding before the float64s) and awkward values.
    import math
    from rclpy.serialization import serialize_message
    import pytest
    values = [1.5, -0.0, 1e-300, -2.5e300, math.inf, 7.0]
    for frame in ['', 'a', 'ab', 'Core', 'docking', 'OWS_SA_1', 'ATM_SA_1/tip', 'M\u00fcnchen',
                  'x' * 100]:
        for stamp_ns in (0, 1797169460468932802, 2 ** 31 * 10 ** 9 - 1):
            stamp = ros_convert.nanoseconds_stamp(stamp_ns)
            msg = ros_convert.wrench_message(values, frame, stamp)
            data = serialize_message(msg)
            got = cdr.wrench_from_cdr(data)
            assert got[0] == frame and got[1] == tuple(values)
            assert got[2] == (msg.header.stamp.sec, msg.header.stamp.nanosec)
            assert math.copysign(1.0, got[1][1]) == -1.0          # -0.0 kept, bit for bit
    nan = serialize_message(ros_convert.wrench_message([math.nan] * 6, 'Core',
                                                       ros_convert.nanoseconds_stamp(5)))
    assert all(math.isnan(v) for v in cdr.wrench_from_cdr(nan)[1])
    # Another encapsulation (big-endian CDR here, written by hand) goes through rclpy.
    import struct
    big = (b'\x00\x00\x00\x00' + struct.pack('>iII', 7, 9, 5) + b'Core\x00' + b'\x00' * 7
           + struct.pack('>6d', 1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
    assert cdr.wrench_from_cdr(big) == ('Core', (1.0, 2.0, 3.0, 4.0, 5.0, 6.0), (7, 9))
    good = serialize_message(ros_convert.wrench_message(values, 'Core',
                                                        ros_convert.nanoseconds_stamp(5)))
    for bad in (good[:20], good[:-1], good[:12] + b'\xff\x00\x00\x00' + good[16:]):
        with pytest.raises(ValueError, match='not a WrenchStamped|bad frame_id'):
            cdr.wrench_from_cdr(bad)


def test_serialized_messages_read_back_as_the_messages_filled_alike():
    """
    ros_cdr.SerializedMessage rewritten in place reads back as the message filled alike.

    The reference: rclpy's own deserializer, and the float64 bytes of rclpy's serialization
    of that message (the alignment padding is whatever the serializer's buffer held, so
    whole byte strings are not compared).
    """
    import math
    from rclpy.serialization import deserialize_message, serialize_message
    import pytest
    from discus_ros.nodes.response_outputs import load_array_serialized
    from discus_ros.ros.cdr import SerializedMessage
    from geometry_msgs.msg import PoseArray, WrenchStamped
    from std_msgs.msg import Float64MultiArray
    rng = np.random.default_rng(7)
    zero = ros_convert.nanoseconds_stamp(0)
    stamps = (0, 1797169460468932802, 2 ** 31 * 10 ** 9 - 1)
    awkward = [-0.0, 1e-300, -2.5e300, math.inf, 7.0, 3.0]
    for frame in ['', 'a', 'Core', 'docking', 'OWS_SA_1', 'ATM_SA_1/tip', 'M\u00fcnchen']:
        raw = SerializedMessage(ros_convert.wrench_message([0.0] * 6, frame, zero), 6)
        for stamp_ns, values in zip(stamps, (rng.normal(size=6), awkward, rng.normal(size=6))):
            stamp = ros_convert.nanoseconds_stamp(stamp_ns)
            raw.stamp(stamp.sec, stamp.nanosec)
            raw.put(values)
            want = ros_convert.wrench_message(values, frame, stamp)
            assert deserialize_message(raw.data(), WrenchStamped) == want, frame
            assert raw.data()[-48:] == serialize_message(want)[-48:]     # -0.0 bit for bit
            assert raw.data()[:12] == serialize_message(want)[:12]       # the stamp
    for count in (1, 5, 24):
        p, q = rng.normal(size=(count, 3)), rng.normal(size=(count, 4))
        raw = SerializedMessage(ros_convert.pose_array_message(p * 0, q * 0, 'OWS/mean_axes',
                                                               zero), 7 * count)
        stamp = ros_convert.nanoseconds_stamp(stamps[1] + count)
        raw.stamp(stamp.sec, stamp.nanosec)
        raw.put(np.concatenate((p, q), axis=1))
        want = ros_convert.pose_array_message(p, q, 'OWS/mean_axes', stamp)
        assert deserialize_message(raw.data(), PoseArray) == want
    children = ['OWS', 'ATM', 'ATM_SA_1', 'Rescue_CSM']
    raw = load_array_serialized(children)
    loads = rng.normal(size=(4, 6))
    stamp = ros_convert.nanoseconds_stamp(stamps[2])
    raw.put((stamp.sec, stamp.nanosec))
    raw.put(loads, 2)
    want = ros_convert.fill_load_array_message(ros_convert.load_array_message(children, zero),
                                               loads, stamp)
    assert deserialize_message(raw.data(), Float64MultiArray) == want
    state = rng.normal(size=40)
    raw = SerializedMessage(ros_convert.state_message(state * 0), 40, stamped=False)
    raw.put(state)
    assert deserialize_message(raw.data(), Float64MultiArray) == ros_convert.state_message(state)
    with pytest.raises(ValueError, match='overrun'):
        raw.put(np.zeros(3), 38)
    with pytest.raises(ValueError, match='cannot end with'):
        SerializedMessage(ros_convert.state_message(state), 100, stamped=False)


def test_pose_array_fill_resizes_and_writes_every_pose():
    rng = np.random.default_rng(1)
    stamp = ros_convert.nanoseconds_stamp(5)
    msg = ros_convert.pose_array_message([], [], 'OWS', stamp)
    assert msg.poses == [] and msg.header.frame_id == 'OWS'
    for count in (22, 22, 3):
        p, q = rng.normal(size=(count, 3)), rng.normal(size=(count, 4))
        ros_convert.fill_pose_array_message(msg, p, q, stamp)
        got_p = [[x.position.x, x.position.y, x.position.z] for x in msg.poses]
        got_q = [[x.orientation.x, x.orientation.y, x.orientation.z, x.orientation.w]
                 for x in msg.poses]
        np.testing.assert_array_equal(got_p, p)
        np.testing.assert_array_equal(got_q, q)
    assert msg.header.frame_id == 'OWS'


def test_stamps_in_nanoseconds_are_exact():
    for ns in (0, 1, 999999999, 1000000000, 1797169460468932802):
        stamp = ros_convert.nanoseconds_stamp(ns)
        assert 0 <= stamp.nanosec < 1000000000
        assert ros_convert.stamp_nanoseconds(stamp) == ns


def test_load_array_layout_values_and_stamp_round_trip():
    children = ['Lab', 'WingA', 'Node/2']
    stamp = ros_convert.nanoseconds_stamp(1797169460468932802)
    msg = ros_convert.load_array_message(children, stamp)
    dims = msg.layout.dim
    assert [d.label for d in dims] == ['child:Lab,WingA,Node/2', 'wrench:fx,fy,fz,tx,ty,tz']
    assert [(d.size, d.stride) for d in dims] == [(3, 18), (6, 6)]
    assert msg.layout.data_offset == 2 and len(msg.data) == 20
    loads = np.arange(18.0).reshape(3, 6) * np.array([1.0, -1.0, 1e-300, 1e12, 0.5, 3.0])
    same = ros_convert.fill_load_array_message(msg, loads, stamp)
    assert same is msg
    names, got, ns = ros_convert.load_array_from_message(msg)
    assert names == children and ns == 1797169460468932802
    np.testing.assert_array_equal(got, loads)
    # A layout reader that honours data_offset sees the (3, 6) array of loads.
    np.testing.assert_array_equal(ros_convert.multiarray_to_array(msg)[0], loads[0])
    np.testing.assert_array_equal(np.asarray(msg.data[2:]).reshape(3, 6), loads)


def test_load_array_from_message_refuses_another_layout():
    import pytest
    with pytest.raises(ValueError, match='layout'):
        ros_convert.load_array_from_message(ros_convert.state_message(np.zeros(8)))
    msg = ros_convert.load_array_message(['A', 'B'], ros_convert.nanoseconds_stamp(0))
    msg.data = [0.0] * 8
    with pytest.raises(ValueError, match='sizes'):
        ros_convert.load_array_from_message(msg)
    empty = ros_convert.load_array_message([], ros_convert.nanoseconds_stamp(7))
    names, loads, ns = ros_convert.load_array_from_message(empty)
    assert names == [] and loads.shape == (0, 6) and ns == 7
