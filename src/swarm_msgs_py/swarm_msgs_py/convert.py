"""Conversions between swarm messages and numpy arrays, written once and tested once.

The per-step streams (detections, border, neighbours, ground truth, cmd_vel) are encoded and
decoded here straight from and to their CDR bytes, as rmw_fastrtps puts them on the wire and
rosbag2 stores them (XCDR1, little endian). That keeps the world's and the robots' step free of
per-pose Python message objects, and the world records exactly the bytes it publishes.
``tests/test_convert.py`` checks every codec against ``rclpy.serialization``.

Conventions (see ``docs/interfaces.md``):

* positions are metres in the message's frame; the planar heading (yaw) is radians, counter-
  clockwise about z, and travels as the quaternion (0, 0, sin(yaw/2), cos(yaw/2));
* time stamps are integer nanoseconds of sim time.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from swarm_msgs_py.errors import MessageError

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_POSE_FIELDS = 7  # position x y z, orientation x y z w
NANOSECONDS = 1_000_000_000


@dataclass(frozen=True)
class PoseArrayData:
    """A decoded ``geometry_msgs/PoseArray``.

    Attributes:
        stamp_ns: header stamp, nanoseconds.
        frame_id: header frame.
        positions: (n, 3) metres in ``frame_id``.
        quaternions: (n, 4) as (x, y, z, w).
    """

    stamp_ns: int
    frame_id: str
    positions: np.ndarray
    quaternions: np.ndarray

    @property
    def xy(self) -> np.ndarray:
        """(n, 2) planar positions, metres."""
        return self.positions[:, :2]

    @property
    def yaw(self) -> np.ndarray:
        """(n,) planar headings, radians, from the quaternions."""
        return quaternion_to_yaw(self.quaternions)


def stamp_to_ns(sec: int, nanosec: int) -> int:
    """``builtin_interfaces/Time`` fields to integer nanoseconds."""
    return int(sec) * NANOSECONDS + int(nanosec)


def ns_to_stamp(stamp_ns: int) -> tuple[int, int]:
    """Integer nanoseconds to ``(sec, nanosec)`` of ``builtin_interfaces/Time``."""
    if stamp_ns < 0:
        raise ValueError(f"time stamp must be >= 0 ns, got {stamp_ns}")
    return int(stamp_ns // NANOSECONDS), int(stamp_ns % NANOSECONDS)


def seconds_to_ns(seconds: float) -> int:
    """Seconds to integer nanoseconds, rounded to the nearest nanosecond."""
    return int(round(seconds * NANOSECONDS))


def yaw_to_quaternion(yaw: np.ndarray) -> np.ndarray:
    """(n,) yaw in radians to (n, 4) quaternions (x, y, z, w) about z."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    quaternions = np.zeros((half.size, 4))
    quaternions[:, 2] = np.sin(half)
    quaternions[:, 3] = np.cos(half)
    return quaternions


def quaternion_to_yaw(quaternions: np.ndarray) -> np.ndarray:
    """(n, 4) quaternions (x, y, z, w) to (n,) yaw about z, radians."""
    q = quaternions
    return np.arctan2(2.0 * (q[:, 3] * q[:, 2] + q[:, 0] * q[:, 1]),
                      1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2))


def transported_yaw(yaw: np.ndarray) -> np.ndarray:
    """(n,) yaw, radians, as a receiver decodes it from the quaternion it travels as.

    The round trip through sin and cos of the half angle and back through arctan2 is exact to
    an ulp or two, not always to the bit; the robots' law turns one ulp into another run within
    a few hundred steps, so whatever stands in for a message (the headless runner) passes its
    angles through this.
    """
    return quaternion_to_yaw(yaw_to_quaternion(yaw))


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def _encode_string(text: str, offset: int) -> tuple[bytes, int]:
    raw = text.encode("utf-8") + b"\x00"
    return struct.pack("<I", len(raw)) + raw, offset + 4 + len(raw)


def _encode_header(stamp_ns: int, frame_id: str) -> tuple[bytearray, int]:
    """Header at offset 0 of the CDR body; returns bytes and the body offset after it."""
    sec, nanosec = ns_to_stamp(stamp_ns)
    body = bytearray(struct.pack("<iI", sec, nanosec))
    raw, offset = _encode_string(frame_id, 8)
    body += raw
    return body, offset


def encode_pose_array(
    stamp_ns: int, frame_id: str, xy: np.ndarray, yaw: np.ndarray | None = None
) -> bytes:
    """Serialize a planar ``geometry_msgs/PoseArray``.

    Args:
        stamp_ns: header stamp, nanoseconds.
        frame_id: header frame.
        xy: (n, 2) positions in metres; z is 0.
        yaw: (n,) headings in radians, or None for the identity orientation (anonymous points).

    Returns:
        The CDR bytes, ready for ``Publisher.publish`` and for a rosbag2 MCAP record.
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    count = xy.shape[0]
    body, offset = _encode_header(stamp_ns, frame_id)
    pad = _align(offset, 4) - offset
    body += b"\x00" * pad
    offset += pad
    body += struct.pack("<I", count)
    offset += 4
    if count:
        pad = _align(offset, 8) - offset
        body += b"\x00" * pad
        poses = np.zeros((count, _POSE_FIELDS))
        poses[:, :2] = xy
        if yaw is None:
            poses[:, 6] = 1.0
        else:
            poses[:, 3:7] = yaw_to_quaternion(np.asarray(yaw, dtype=float).reshape(count))
        body += poses.astype("<f8").tobytes()
    return _ENCAPSULATION_LE + bytes(body)


def _check_encapsulation(data: bytes, what: str) -> memoryview:
    if len(data) < 4:
        raise MessageError(f"{what}: {len(data)} bytes is too short for a CDR message")
    if bytes(data[:4]) != _ENCAPSULATION_LE:
        raise MessageError(f"{what}: expected little-endian CDR, got header {bytes(data[:4])!r}")
    return memoryview(data)[4:]


def _decode_header(body: memoryview, what: str) -> tuple[int, str, int]:
    if len(body) < 12:
        raise MessageError(f"{what}: truncated header")
    sec, nanosec, length = struct.unpack_from("<iIi", body, 0)
    end = 12 + length
    if length < 1 or end > len(body):
        raise MessageError(f"{what}: bad frame_id length {length}")
    frame_id = bytes(body[12:end - 1]).decode("utf-8", errors="replace")
    if sec < 0 or nanosec >= NANOSECONDS:
        raise MessageError(f"{what}: invalid stamp {sec}.{nanosec:09d}")
    return stamp_to_ns(sec, nanosec), frame_id, end


def decode_pose_array(data: bytes, what: str = "PoseArray") -> PoseArrayData:
    """Deserialize a ``geometry_msgs/PoseArray`` from CDR bytes.

    Raises:
        MessageError: the bytes are not a well-formed PoseArray or hold non-finite values.
    """
    body = _check_encapsulation(data, what)
    stamp_ns, frame_id, offset = _decode_header(body, what)
    offset = _align(offset, 4)
    if offset + 4 > len(body):
        raise MessageError(f"{what}: truncated before the pose count")
    (count,) = struct.unpack_from("<I", body, offset)
    offset += 4
    if count:
        offset = _align(offset, 8)
    need = offset + count * _POSE_FIELDS * 8
    if need > len(body):
        raise MessageError(f"{what}: claims {count} poses but holds {len(body) - offset} bytes")
    poses = np.frombuffer(body, dtype="<f8", count=count * _POSE_FIELDS, offset=offset)
    poses = poses.reshape(count, _POSE_FIELDS).astype(float)
    if not np.isfinite(poses).all():  # the method: np.all's Python wrapper cost more here
        raise MessageError(f"{what}: non-finite pose values")
    return PoseArrayData(stamp_ns, frame_id, poses[:, :3], poses[:, 3:])


def encode_twist(linear_x: float, angular_z: float) -> bytes:
    """Serialize a planar ``geometry_msgs/Twist``: linear.x in m/s, angular.z in rad/s."""
    return _ENCAPSULATION_LE + struct.pack("<6d", linear_x, 0.0, 0.0, 0.0, 0.0, angular_z)


def decode_twist(data: bytes, what: str = "Twist", check_finite: bool = True
                 ) -> tuple[float, float]:
    """Deserialize a ``geometry_msgs/Twist`` to ``(linear.x m/s, angular.z rad/s)``.

    Components a unicycle cannot follow (linear.y/z, angular.x/y) are ignored, as a
    differential-drive base ignores them. With ``check_finite`` False, NaN and infinite values
    of the two that count come back as they are (the world limits them with
    ``motion.limit_command``).

    Raises:
        MessageError: malformed bytes, or (with ``check_finite``) non-finite values.
    """
    body = _check_encapsulation(data, what)
    if len(body) < 48:
        raise MessageError(f"{what}: {len(body)} bytes is too short for a Twist")
    values = struct.unpack_from("<6d", body, 0)
    if check_finite and not all(math.isfinite(v) for v in values):
        raise MessageError(f"{what}: non-finite velocity {values}")
    return values[0], values[5]


def encode_clock(stamp_ns: int) -> bytes:
    """Serialize a ``rosgraph_msgs/Clock``."""
    sec, nanosec = ns_to_stamp(stamp_ns)
    return _ENCAPSULATION_LE + struct.pack("<iI", sec, nanosec)
