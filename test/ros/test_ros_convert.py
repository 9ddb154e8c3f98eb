"""ros_convert: message fields written and read back exactly (no ROS context needed)."""

from discus_ros import ros_convert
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
