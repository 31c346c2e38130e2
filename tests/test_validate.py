"""What a robot accepts as a reading: malformed, NaN, wrong-frame, absurdly large or far
readings are refused with one line naming the topic."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from swarm_msgs_py import convert, validate
from swarm_msgs_py.errors import MessageError

FRAME = "robot_3/base_link"
TOPIC = "/robot_3/detections"


def _check(data: bytes) -> convert.PoseArrayData:
    return validate.check_reading(data, FRAME, 2.5, 2000, TOPIC)


def test_a_good_reading_passes() -> None:
    xy = np.array([[1.0, 0.5], [-2.0, 1.0]])
    reading = _check(convert.encode_pose_array(7, FRAME, xy))
    np.testing.assert_array_equal(reading.xy, xy)


def _nan_in_place() -> bytes:
    data = bytearray(convert.encode_pose_array(7, FRAME, np.array([[1.0, 0.5]])))
    struct.pack_into("<d", data, len(data) - 7 * 8 + 8, float("nan"))  # position.y
    return bytes(data)


@pytest.mark.parametrize("data, problem", [
    (convert.encode_pose_array(7, "world", np.array([[1.0, 0.5]])), "frame_id must be"),
    (convert.encode_pose_array(7, FRAME, np.array([[np.nan, 0.5]])), "non-finite"),
    (convert.encode_pose_array(7, FRAME, np.array([[np.inf, 0.5]])), "non-finite"),
    (_nan_in_place(), "non-finite"),
    (convert.encode_pose_array(7, FRAME, np.zeros((2001, 2))), "2001 poses, at most 2000"),
    (convert.encode_pose_array(7, FRAME, np.array([[1e6, 0.0]])), "beyond 2.0 x the sensing"),
    (convert.encode_pose_array(7, FRAME, np.zeros((3, 2)))[:-20], "claims 3 poses"),
    (b"\x00\x01\x00\x00" + struct.pack("<iIi", 0, 0, 1_000_000), "bad frame_id length"),
    (b"garbage", "little-endian CDR"),
])
def test_bad_readings_are_refused(data: bytes, problem: str) -> None:
    with pytest.raises(MessageError, match=problem) as error:
        _check(data)
    assert TOPIC in str(error.value) and "\n" not in str(error.value)
