"""Checks that incoming messages keep the contract, each failing with one readable line."""

from __future__ import annotations

import numpy as np

from swarm_msgs_py.convert import PoseArrayData, decode_pose_array
from swarm_msgs_py.errors import MessageError


def require_frame(data: PoseArrayData, expected: str, topic: str) -> PoseArrayData:
    """Return ``data`` if it is expressed in ``expected``; raise ``MessageError`` otherwise."""
    if data.frame_id != expected:
        raise MessageError(f"{topic}: frame_id must be {expected!r}, got {data.frame_id!r}")
    return data


def require_within(xy: np.ndarray, radius: float, topic: str, slack: float = 2.0) -> np.ndarray:
    """Reject points far outside a sensing radius (metres): a unit or frame mix-up upstream.

    Noise can push a reading somewhat past the radius, hence ``slack`` (a factor on it).
    """
    far = float(np.hypot(xy[:, 0], xy[:, 1]).max()) if xy.size else 0.0
    if far > slack * radius:
        raise MessageError(f"{topic}: a point at {far:.2f} m, beyond {slack} x the sensing "
                           f"radius {radius:.2f} m")
    return xy


def require_count(data: PoseArrayData, most: int, topic: str) -> PoseArrayData:
    """Reject a PoseArray with more than ``most`` poses."""
    if data.positions.shape[0] > most:
        raise MessageError(f"{topic}: {data.positions.shape[0]} poses, at most {most} expected")
    return data


def check_reading(data: bytes, frame: str, radius: float, most: int, topic: str
                  ) -> PoseArrayData:
    """Decode one reading a robot gets (``detections`` or ``border``) and check the contract.

    Args:
        data: the CDR bytes as received.
        frame: the robot's body frame, which every reading must be expressed in.
        radius: the sensing radius SB, metres (points far beyond it are a mix-up upstream).
        most: the most poses a reading may hold.
        topic: the topic, for the error line.

    Raises:
        MessageError: malformed bytes, NaN or infinite values, the wrong frame, too many poses,
            or points far beyond the sensing radius; one line naming the topic.
    """
    reading = decode_pose_array(data, topic)  # malformed bytes, NaN, inf
    require_frame(reading, frame, topic)
    require_count(reading, most, topic)
    require_within(reading.xy, radius, topic)
    return reading
