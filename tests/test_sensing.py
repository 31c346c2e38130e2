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
