"""The sensor model: range limit, body frame, anonymity, noise, border readings."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import box
from shapely.geometry.polygon import orient

from swarm_world.core.geometry import FreeSpace
from swarm_world.core.sensing import NoiseModel, sense_border, sense_robots

EXACT = NoiseModel(0.0, 0.0)


def test_detections_are_relative_in_the_body_frame_and_range_limited() -> None:
    poses = np.array([[0.0, 0.0, np.pi / 2], [0.0, 1.0, 0.0], [3.0, 0.0, 0.0]])
    seen = sense_robots(poses, 2.5, EXACT, np.random.default_rng(0))
    # Robot 0 faces +y: robot 1, straight ahead at 1 m, is at x = 1 in its body frame.
    np.testing.assert_allclose(seen[0], [[1.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(seen[1], [[0.0, -1.0]], atol=1e-12)
    assert seen[2].shape == (0, 2)


def test_order_does_not_leak_identity() -> None:
    rng = np.random.default_rng(1)
    poses = np.column_stack((np.arange(8) * 0.3, np.zeros(8), np.zeros(8)))
    orders = {tuple(np.argsort(sense_robots(poses, 5.0, EXACT, rng)[0][:, 0]))
              for _ in range(20)}
    assert len(orders) > 10  # the true order (by index) is not kept


def test_range_noise_is_ten_percent_of_the_range() -> None:
    rng = np.random.default_rng(2)
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    ranges = [np.hypot(*sense_robots(poses, 5.0, NoiseModel(0.10, 0.0), rng)[0][0])
              for _ in range(4000)]
    assert np.mean(ranges) == pytest.approx(2.0, abs=0.01)
    assert np.std(ranges) == pytest.approx(0.2, rel=0.05)


def test_border_readings_give_the_nearest_point_and_the_direction() -> None:
    room = FreeSpace(orient(box(-10, 0, 10, 10), 1.0))
    poses = np.array([[1.0, 0.8, np.pi / 2], [0.0, 5.0, 0.0]])
    readings = sense_border(poses, room, 2.5, EXACT, np.random.default_rng(0))
    feet, tangents = readings[0]
    # Facing +y, the wall below is behind: at x = -0.8 in the body frame.
    np.testing.assert_allclose(feet, [[-0.8, 0.0]], atol=1e-9)
    # Along the wall, free space (ahead of the robot) lies on the left: world +x, body -y.
    assert np.cos(tangents[0] - (-np.pi / 2)) == pytest.approx(1.0)
    assert readings[1][0].shape == (0, 2)  # 5 m from every wall


def _all_pairs_reference(poses, radius, noise, rng, static_xy):
    """The former all-pairs implementation, kept here as the reference of the k-d tree one."""
    bodies = np.vstack((poses[:, :2], static_xy))
    gaps = bodies[None, :, :] - poses[:, None, :2]
    seen = np.hypot(gaps[..., 0], gaps[..., 1]) < radius
    seen[np.arange(poses.shape[0]), np.arange(poses.shape[0])] = False
    cos, sin = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    body_x = cos * gaps[..., 0] + sin * gaps[..., 1]
    body_y = -sin * gaps[..., 0] + cos * gaps[..., 1]
    observer, target = np.nonzero(seen)
    xy = np.column_stack((body_x[observer, target], body_y[observer, target]))
    rng_range, bearing = np.hypot(xy[:, 0], xy[:, 1]), np.arctan2(xy[:, 1], xy[:, 0])
    draws = rng.standard_normal((xy.shape[0], 2))
    measured = np.maximum(rng_range * (1.0 + noise.range_fraction * draws[:, 0]), 0.0)
    angle = bearing + noise.bearing * draws[:, 1]
    noisy = np.column_stack((measured * np.cos(angle), measured * np.sin(angle)))
    noisy = noisy[np.lexsort((rng.random(observer.size), observer))]
    return np.split(noisy, np.cumsum(np.bincount(observer, minlength=poses.shape[0]))[:-1])


@pytest.mark.parametrize("count", [1, 2, 30, 400])
def test_the_spatial_index_gives_what_all_pairs_gave(count: int) -> None:
    layout = np.random.default_rng(count)
    side = np.sqrt(count) * 1.1
    poses = np.column_stack((layout.uniform(0, side, (count, 2)),
                             layout.uniform(-np.pi, np.pi, count)))
    # A pair exactly at the radius (not seen: strictly closer only) and static bodies.
    poses = np.vstack((poses, [[-5.0, -5.0, 0.3], [-5.0, -2.5, 1.0]]))
    static_xy = np.vstack((layout.uniform(0, side, (5, 2)), [[-5.0, -3.0]]))
    noise = NoiseModel(0.10, 0.02)
    fast = sense_robots(poses, 2.5, noise, np.random.default_rng(7), static_xy)
    slow = _all_pairs_reference(poses, 2.5, noise, np.random.default_rng(7), static_xy)
    assert len(fast) == len(slow) == poses.shape[0]
    for mine, theirs in zip(fast, slow):
        assert mine.shape == theirs.shape
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)
    assert fast[-2].shape == (1, 2)  # the static body at 2 m, not the robot at 2.5 m
