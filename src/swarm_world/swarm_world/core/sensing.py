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
    """Range scaled by (1 + range_fraction * n1), bearing turned by bearing * n2.

    Without going through polar coordinates: the point scaled, then rotated by the bearing
    error (the same numbers as hypot/arctan2 and back, to rounding, at a third of the cost).
    """
    draws = rng.standard_normal((body_xy.shape[0], 2))
    scale = np.maximum(1.0 + noise.range_fraction * draws[:, 0], 0.0)
    turn = noise.bearing * draws[:, 1]
    cos, sin = np.cos(turn), np.sin(turn)
    x, y = body_xy[:, 0] * scale, body_xy[:, 1] * scale
    return np.column_stack((cos * x - sin * y, sin * x + cos * y))


def split_rows(array: np.ndarray, counts: np.ndarray) -> list[np.ndarray]:
    """``array`` cut into consecutive pieces of ``counts`` rows (views), like ``np.split`` at
    the cumulative counts, without its per-piece overhead (10 000 pieces a step)."""
    ends = np.cumsum(counts).tolist()
    starts = [0, *ends[:-1]]
    empty = array[:0]
    return [array[a:b] if b > a else empty for a, b in zip(starts, ends)]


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
    noisy = noisy[_shuffle_within(observer, rng.random(observer.size))]
    return split_rows(noisy, np.bincount(observer, minlength=count))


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
    # One integer key rather than np.lexsort((target, observer)): the same order, 3x faster.
    order = np.argsort(observer.astype(np.int64) * bodies.shape[0] + target)
    return observer[order].astype(np.intp), target[order].astype(np.intp)


def _shuffle_within(observer: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """The order of ``np.lexsort((keys, observer))`` (``observer`` sorted): by observer, then
    by key. A sort by key and then a stable sort by observer give it at a third of the cost."""
    by_key = np.argsort(keys)
    # numpy sorts 16-bit integers stably by radix, in linear time.
    rows = observer[by_key]
    rows = rows.astype(np.uint16) if observer.size and observer[-1] < 2**16 else rows
    return by_key[np.argsort(rows, kind="stable")]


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
    counts = np.bincount(robots, minlength=poses.shape[0])
    return list(zip(split_rows(noisy, counts), split_rows(tangents, counts)))
