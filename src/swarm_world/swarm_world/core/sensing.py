"""The sensor model: what each robot perceives of the others and of the border.

Every robot sees the others within its sensing radius SB, in its own body frame (x forward,
y left, metres), as anonymous points in random order, with range noise proportional to the range
(the paper's sonar: sigma = 10% of the range) and Gaussian bearing noise. It also sees, for each
border ring (the wall, each obstacle) closer than SB, the nearest point of that ring and the
border's direction there, with the same noise on the point and the bearing noise on the
direction. All draws come from the one generator passed in, in a fixed order, so a seed fixes
the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_world.core.geometry import FreeSpace
from swarm_world.core.kinematics import wrap_angle


@dataclass(frozen=True)
class NoiseModel:
    """Sensor noise.

    Attributes:
        range_fraction: range standard deviation as a fraction of the true range.
        bearing: bearing standard deviation, radians.
    """

    range_fraction: float = 0.10
    bearing: float = 0.02


def to_body(poses: np.ndarray, index: int, world_xy: np.ndarray) -> np.ndarray:
    """World points (m, 2) into the body frame of robot ``index`` (poses (n, 3))."""
    x, y, theta = poses[index]
    cos, sin = np.cos(theta), np.sin(theta)
    relative = np.asarray(world_xy, dtype=float).reshape(-1, 2) - (x, y)
    return np.column_stack((cos * relative[:, 0] + sin * relative[:, 1],
                            -sin * relative[:, 0] + cos * relative[:, 1]))


def _noisy_polar(body_xy: np.ndarray, noise: NoiseModel, rng: np.random.Generator) -> np.ndarray:
    rng_range = np.hypot(body_xy[:, 0], body_xy[:, 1])
    bearing = np.arctan2(body_xy[:, 1], body_xy[:, 0])
    draws = rng.standard_normal((body_xy.shape[0], 2))
    measured_range = np.maximum(rng_range * (1.0 + noise.range_fraction * draws[:, 0]), 0.0)
    measured_bearing = bearing + noise.bearing * draws[:, 1]
    return np.column_stack((measured_range * np.cos(measured_bearing),
                            measured_range * np.sin(measured_bearing)))


def sense_robots(poses: np.ndarray, radius: float, noise: NoiseModel,
                 rng: np.random.Generator, static_xy: np.ndarray | None = None
                 ) -> list[np.ndarray]:
    """Detections of every robot, each (k_i, 2) in its own body frame, shuffled.

    Args:
        poses: (n, 3) true poses of the live robots, world frame.
        radius: sensing radius SB, metres (compared with the true distance).
        noise: sensor noise.
        rng: the world's generator.
        static_xy: (m, 2) other detectable bodies (dead robots kept as obstacles), world frame.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    static_xy = np.zeros((0, 2)) if static_xy is None else np.asarray(static_xy).reshape(-1, 2)
    bodies = np.vstack((poses[:, :2], static_xy))
    gaps = bodies[None, :, :] - poses[:, None, :2]
    distance = np.hypot(gaps[..., 0], gaps[..., 1])
    seen = distance < radius
    seen[np.arange(poses.shape[0]), np.arange(poses.shape[0])] = False
    detections = []
    for index in range(poses.shape[0]):
        body_xy = to_body(poses, index, bodies[seen[index]])
        noisy = _noisy_polar(body_xy, noise, rng)
        detections.append(noisy[rng.permutation(noisy.shape[0])])
    return detections


def sense_border(poses: np.ndarray, free_space: FreeSpace, radius: float, noise: NoiseModel,
                 rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Border readings of every robot: ((m_i, 2) nearest points, (m_i,) directions), body frame.

    One reading per ring closer than SB, ordered by ring (wall first). The direction is the
    border's tangent, oriented so that free space is on its left, in radians in the body frame.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    near = free_space.nearest_border(poses[:, :2], within=radius)
    readings = []
    for index in range(poses.shape[0]):
        rows = near.robot == index
        body_xy = to_body(poses, index, near.points[rows])
        noisy = _noisy_polar(body_xy, noise, rng)
        tangents = wrap_angle(near.tangents[rows] - poses[index, 2]
                              + noise.bearing * rng.standard_normal(int(rows.sum())))
        readings.append((noisy, tangents))
    return readings
