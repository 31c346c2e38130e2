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
from scipy.spatial import cKDTree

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
    count = poses.shape[0]
    if count == 0:
        return []
    bodies = np.vstack((poses[:, :2], static_xy))
    observer, target = pairs_within(poses[:, :2], bodies, radius)
    # Everything at once (the per-robot loop cost ~20 ms a step at 100 robots): each pair in
    # the observer's body frame, noise for the pairs in range, then a shuffle within each
    # observer's readings (random keys, sorted per observer) so order leaks no identity.
    gap_x = bodies[target, 0] - poses[observer, 0]
    gap_y = bodies[target, 1] - poses[observer, 1]
    cos, sin = np.cos(poses[observer, 2]), np.sin(poses[observer, 2])
    body_xy = np.column_stack((cos * gap_x + sin * gap_y, -sin * gap_x + cos * gap_y))
    noisy = _noisy_polar(body_xy, noise, rng)
    noisy = noisy[np.lexsort((rng.random(observer.size), observer))]
    return np.split(noisy, np.cumsum(np.bincount(observer, minlength=count))[:-1])


def pairs_within(observers: np.ndarray, bodies: np.ndarray, radius: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Every (observer, target) pair closer than ``radius`` metres, observer != target.

    ``observers`` (n, 2) are the first n rows of ``bodies`` (m, 2). Pairs come sorted by
    observer, then target (the order of ``np.nonzero`` over the all-pairs matrix), and "closer"
    is decided on ``hypot`` of the world-frame gap, exactly as the all-pairs version did, so
    the noise draws that follow are the same. A k-d tree finds the candidates: O(n log n)
    instead of the n x m distance matrix (800 MB at 10 000 robots).
    """
    count = observers.shape[0]
    if count == 0 or bodies.shape[0] < 2:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty
    # The tree's own distance may differ from hypot in the last bit: ask a hair further, then
    # decide with hypot.
    found = cKDTree(bodies).query_pairs(radius * (1.0 + 1e-9), output_type="ndarray")
    first, second = found[:, 0], found[:, 1]  # first < second
    # Both directions, where the observer is a live robot (not a static body).
    forward = first < count
    backward = second < count
    observer = np.concatenate((first[forward], second[backward]))
    target = np.concatenate((second[forward], first[backward]))
    gap = bodies[target] - observers[observer]
    close = np.hypot(gap[:, 0], gap[:, 1]) < radius
    observer, target = observer[close], target[close]
    order = np.lexsort((target, observer))
    return observer[order].astype(np.intp), target[order].astype(np.intp)


def sense_border(poses: np.ndarray, free_space: FreeSpace, radius: float, noise: NoiseModel,
                 rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Border readings of every robot: ((m_i, 2) nearest points, (m_i,) directions), body frame.

    One reading per ring closer than SB, ordered by ring (wall first). The direction is the
    border's tangent, oriented so that free space is on its left, in radians in the body frame.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    near = free_space.nearest_border(poses[:, :2], within=radius)
    if poses.shape[0] == 0:
        return []
    # Per reading, vectorised; a stable sort by robot keeps each robot's rings in ring order.
    order = np.argsort(near.robot, kind="stable")
    robots = np.asarray(near.robot, dtype=int)[order]
    points = np.asarray(near.points, dtype=float).reshape(-1, 2)[order]
    relative = points - poses[robots, :2]
    cos, sin = np.cos(poses[robots, 2]), np.sin(poses[robots, 2])
    body_xy = np.column_stack((cos * relative[:, 0] + sin * relative[:, 1],
                               -sin * relative[:, 0] + cos * relative[:, 1]))
    noisy = _noisy_polar(body_xy, noise, rng)
    tangents = wrap_angle(np.asarray(near.tangents)[order] - poses[robots, 2]
                          + noise.bearing * rng.standard_normal(robots.size))
    splits = np.cumsum(np.bincount(robots, minlength=poses.shape[0]))[:-1]
    return list(zip(np.split(noisy, splits), np.split(tangents, splits)))
