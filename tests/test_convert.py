"""The contract's CDR codecs against rclpy's own serialization."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Pose, PoseArray, Twist
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from swarm_msgs_py import convert, messages
from swarm_msgs_py.errors import MessageError


def _pose_array(stamp_ns: int, frame: str, xy: np.ndarray, yaw: np.ndarray | None) -> PoseArray:
    message = PoseArray()
    message.header.frame_id = frame
    message.header.stamp.sec, message.header.stamp.nanosec = convert.ns_to_stamp(stamp_ns)
    for index, (x, y) in enumerate(xy):
        pose = Pose()
        pose.position.x, pose.position.y = float(x), float(y)
        angle = 0.0 if yaw is None else float(yaw[index])
        pose.orientation.z, pose.orientation.w = math.sin(angle / 2), math.cos(angle / 2)
        message.poses.append(pose)
    return message


@pytest.mark.parametrize("frame", ["", "w", "ab", "abc", "robot_12/base_link"])
@pytest.mark.parametrize("count", [0, 1, 7])
def test_pose_array_round_trips_through_rclpy(frame: str, count: int) -> None:
    rng = np.random.default_rng(count)
    xy = rng.uniform(-3, 3, (count, 2))
    yaw = rng.uniform(-math.pi, math.pi, count)
    ours = convert.encode_pose_array(12_345_678_901, frame, xy, yaw)
    theirs = deserialize_message(ours, PoseArray)
    assert theirs.header.frame_id == frame
    assert (theirs.header.stamp.sec, theirs.header.stamp.nanosec) == (12, 345_678_901)
    np.testing.assert_allclose(
        np.array([(p.position.x, p.position.y) for p in theirs.poses]).reshape(-1, 2), xy)
    decoded = convert.decode_pose_array(serialize_message(
        _pose_array(12_345_678_901, frame, xy, yaw)))
    assert decoded.frame_id == frame and decoded.stamp_ns == 12_345_678_901
    np.testing.assert_allclose(decoded.xy, xy.reshape(-1, 2))
    np.testing.assert_allclose(np.cos(decoded.yaw - yaw), 1.0)


def test_transported_yaw_is_the_yaw_a_receiver_decodes_to_the_bit() -> None:
    yaw = np.random.default_rng(3).uniform(-math.pi, math.pi, 2000)
    decoded = convert.decode_pose_array(
        convert.encode_pose_array(0, "f", np.zeros((yaw.size, 2)), yaw)).yaw
    np.testing.assert_array_equal(convert.transported_yaw(yaw), decoded)
    # Not the identity: the reason the headless runner needs it.
    assert np.any(decoded != yaw)
    np.testing.assert_allclose(decoded, yaw, rtol=0, atol=1e-15)


def test_anonymous_points_have_identity_orientation() -> None:
    message = deserialize_message(convert.encode_pose_array(0, "f", np.array([[1.0, 2.0]])),
                                  PoseArray)
    q = message.poses[0].orientation
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)


def test_twist_and_clock_round_trip() -> None:
    twist = deserialize_message(convert.encode_twist(0.3, -1.25), Twist)
    assert (twist.linear.x, twist.angular.z) == (0.3, -1.25)
    assert (twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y) == (0, 0, 0, 0)
    message = Twist()
    message.linear.x, message.angular.z = -0.5, 2.0
    assert convert.decode_twist(serialize_message(message)) == (-0.5, 2.0)
    clock = deserialize_message(convert.encode_clock(3_000_000_007), Clock)
    assert (clock.clock.sec, clock.clock.nanosec) == (3, 7)


@pytest.mark.parametrize("data, problem", [
    (b"\x00\x01", "too short"),
    (b"\x01\x00\x00\x00" + bytes(40), "little-endian"),
    (convert.encode_pose_array(0, "f", np.ones((3, 2)))[:-9], "claims 3 poses"),
])
def test_malformed_pose_arrays_fail_with_one_line(data: bytes, problem: str) -> None:
    with pytest.raises(MessageError, match=problem) as error:
        convert.decode_pose_array(data, "/robot_0/detections")
    assert "\n" not in str(error.value) and "/robot_0/detections" in str(error.value)


def test_non_finite_values_are_rejected() -> None:
    with pytest.raises(MessageError, match="non-finite"):
        convert.decode_pose_array(convert.encode_pose_array(0, "f", np.array([[np.nan, 0.0]])))
    with pytest.raises(MessageError, match="non-finite"):
        convert.decode_twist(convert.encode_twist(float("inf"), 0.0))
    # The world takes them as they are and limits them itself (motion.limit_command).
    u, omega = convert.decode_twist(convert.encode_twist(float("inf"), float("nan")),
                                    check_finite=False)
    assert u == float("inf") and omega != omega


def test_stamps() -> None:
    assert convert.seconds_to_ns(0.1) * 3 == convert.seconds_to_ns(0.3)
    assert convert.stamp_to_ns(*convert.ns_to_stamp(987_654_321_123)) == 987_654_321_123
    with pytest.raises(ValueError):
        convert.ns_to_stamp(-1)


def test_swarm_markers_with_kept_labels_are_the_markers_built_afresh() -> None:
    """The world keeps the name labels from call to call: the message equals one built afresh
    (field by field: serialized bytes may differ in CDR's padding bytes), positions and stamps
    follow each call, and as robots come and go every label keeps a distinct id."""
    rng = np.random.default_rng(0)
    rings = [np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])]
    kept: dict = {}
    names = [f"robot_{i}" for i in range(5)]
    for stamp_ns in (100, 200):
        xy, yaw = rng.uniform(-3.0, 3.0, (5, 2)), rng.uniform(-3.0, 3.0, 5)
        fresh = messages.swarm_markers(stamp_ns, names, xy, yaw, 0.1, rings)
        reused = messages.swarm_markers(stamp_ns, names, xy, yaw, 0.1, rings, kept)
        assert reused == fresh
    # robot_1 leaves, robot_7 joins: its label is new, and no id is shared.
    names = ["robot_0", "robot_2", "robot_3", "robot_4", "robot_7"]
    xy = rng.uniform(-3.0, 3.0, (5, 2))
    reused = messages.swarm_markers(300, names, xy, np.zeros(5), 0.1, rings, kept)
    labels = [m for m in reused.markers if m.ns == "names"]
    assert [m.text for m in labels] == names
    assert len({m.id for m in labels}) == len(labels)
    assert [(m.pose.position.x, m.pose.position.y) for m in labels] == [tuple(p) for p in
                                                                       xy.tolist()]
    assert all(m.header.stamp.nanosec == 300 for m in labels)
