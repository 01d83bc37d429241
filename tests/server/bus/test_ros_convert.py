"""Conversions to and from ROS 2 messages, and rejection of unusable content."""

import numpy as np
import pytest

from houston.core.transforms import make_T, rpy_to_R
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode, encode


def test_pose_round_trip():
    T = make_T(rpy_to_R(np.array([0.3, -0.2, 1.1])), np.array([0.01, 0.02, -0.03]))
    msg = decode(encode(rc.pose_stamped_msg(T, 1.0, "world")), "geometry_msgs/msg/PoseStamped")
    np.testing.assert_allclose(rc.T_from_pose(msg.pose), T, atol=1e-12)
    assert rc.stamp_s(msg.header) == pytest.approx(1.0)


def test_bad_poses_are_refused():
    msg = rc.pose_stamped_msg(np.eye(4), 0.0, "world")
    msg.pose.position.x = float("nan")
    with pytest.raises(rc.MessageContentError, match="not finite"):
        rc.T_from_pose(msg.pose)
    msg = rc.pose_stamped_msg(np.eye(4), 0.0, "world")
    msg.pose.orientation.w = 3.0
    with pytest.raises(rc.MessageContentError, match="unit quaternion"):
        rc.T_from_pose(msg.pose)


def test_images_round_trip_and_bad_images_are_refused():
    rgb = np.random.default_rng(0).integers(0, 255, (4, 5, 3), dtype=np.uint8)
    msg = decode(encode(rc.image_msg(rgb, 0.0, "cam")), "sensor_msgs/msg/Image")
    np.testing.assert_array_equal(rc.rgb_from_image(msg), rgb)
    depth = np.linspace(0.1, 1.0, 20, dtype=np.float32).reshape(4, 5)
    dmsg = decode(encode(rc.depth_image_msg(depth, 0.0, "cam")), "sensor_msgs/msg/Image")
    np.testing.assert_array_equal(rc.depth_from_image(dmsg), depth)
    msg.encoding = "mono16"
    with pytest.raises(rc.MessageContentError, match="encoding"):
        rc.rgb_from_image(msg)


def test_joint_state_count_is_checked():
    msg = rc.joint_state_msg(("a", "b"), np.array([1.0, 2.0]), 0.0)
    np.testing.assert_array_equal(rc.positions_from_joint_state(msg, 2), [1.0, 2.0])
    with pytest.raises(rc.MessageContentError, match="expected 6"):
        rc.positions_from_joint_state(msg, 6)


def test_stamps_split_into_seconds_and_nanoseconds():
    hdr = rc.header(7.999999999)
    assert (hdr.stamp.sec, hdr.stamp.nanosec) == (7, 999_999_999)
