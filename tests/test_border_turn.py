"""The border filter's turn rate: how fast a border's direction turns as the robot moves along
it, from the robot's own odometry and the world's noisy border readings. It is what tells a
straight wall from a bowl or an obstacle (``LatticeParams.bend_turn``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon, box

from swarm_msgs_py.motion import arc_displacement
from swarm_robot.core.estimator import BorderTracker, EgoMotion, EstimatorParams, TurnRate
from swarm_world.core.geometry import FreeSpace
from swarm_world.core.sensing import NoiseModel, sense_border

PARAMS = EstimatorParams(range_noise=0.10, bearing_noise=0.02, sensing_radius=2.5,
                         turn_rates=True)
NOISE = NoiseModel(0.10, 0.02)


def _drive(free_space: FreeSpace, pose: np.ndarray, commands: list[tuple[float, float]],
           seed: int) -> float:
    """Drive one robot by (u m/s, omega rad/s) commands of 0.1 s, sensing the border as the
    world does; return the turn rate of the nearest border track at the end."""
    rng = np.random.default_rng(seed)
    tracker = BorderTracker(PARAMS)
    ego = EgoMotion()
    pose = np.array(pose, dtype=float)
    for u, omega in commands:
        feet, tangents = sense_border(pose[None, :], free_space, 2.5, NOISE, rng)[0]
        estimate = tracker.step(feet, tangents, ego)
        dx, dy, dtheta = (float(v) for v in arc_displacement(u, omega, 0.1))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose += (c * dx - s * dy, s * dx + c * dy, dtheta)
        ego = EgoMotion(dx, dy, dtheta)
    return float(estimate.turn_rates()[int(np.argmin(estimate.distances))])


def _oriented(polygon: Polygon) -> FreeSpace:
    return FreeSpace(shapely.geometry.polygon.orient(polygon, 1.0))


def _slide(speed: float = 0.2, steps: int = 80, turn: float = 0.0) -> list[tuple[float, float]]:
    # Along the wall, a little wiggle in heading as a real robot's; then standing still.
    return [(speed, turn + 0.3 * math.sin(k / 5.0)) for k in range(steps)] + [(0.0, 0.0)] * 50


def test_a_straight_wall_turns_not_at_all() -> None:
    room = _oriented(box(-20.0, 0.0, 20.0, 20.0))
    rates = [_drive(room, [-2.0, 0.9, 0.0], _slide(), seed) for seed in range(8)]
    assert all(abs(rate) < 0.01 for rate in rates), rates


def test_inside_a_bowl_the_border_turns_toward_the_free_space() -> None:
    radius, distance = 14.0, 0.9
    bowl = _oriented(Point(0.0, radius).buffer(radius, 256))
    # Start at the bottom, heading along the wall (+x), and follow the curve.
    commands = _slide(turn=0.2 / (radius - distance))
    rates = [_drive(bowl, [0.0, distance, 0.0], commands, seed) for seed in range(5)]
    # The slowest turn the readings allow: below the true 1/(R - d), and clear of 0.
    assert all(0.04 < rate < 1.0 / (radius - distance) for rate in rates), rates


def test_round_an_obstacle_the_border_turns_away() -> None:
    radius, distance = 1.0, 0.9
    room = box(-20.0, -20.0, 20.0, 20.0).difference(Point(0.0, 0.0).buffer(radius, 256))
    free_space = _oriented(room)
    # Below the disc, heading -x: the obstacle's ring runs clockwise, free space on its left.
    commands = _slide(speed=0.1, steps=30, turn=-0.1 / (radius + distance))
    rate = _drive(free_space, [0.0, -(radius + distance), math.pi], commands, seed=3)
    assert -1.0 / (radius + distance) < rate < -0.2


def test_a_robot_that_never_moved_along_the_border_cannot_tell() -> None:
    bowl = _oriented(Point(0.0, 14.0).buffer(14.0, 256))
    assert math.isnan(_drive(bowl, [0.0, 0.9, 0.0], [(0.0, 0.0)] * 30, seed=1))
    # Straight at the wall and back: next to no motion along it, nothing to tell by.
    commands = [(0.1, 0.0)] * 20 + [(-0.1, 0.0)] * 20
    assert _drive(bowl, [0.0, 1.5, -math.pi / 2], commands, seed=1) == 0.0


def test_the_turn_rate_is_the_least_squares_slope_and_unwraps() -> None:
    rng = np.random.default_rng(0)
    slides = np.linspace(0.0, 2.0, 200)
    directions = 0.05 * slides + math.pi - 0.02 + 0.001 * rng.standard_normal(200)
    turn = TurnRate(noise=0.02)
    for slide, direction in zip(slides, directions):
        turn.add(float(slide), math.remainder(float(direction), 2 * math.pi))  # crosses +-pi
    assert turn.rate() == pytest.approx(np.polyfit(slides, directions, 1)[0], abs=1e-9)
    error = 0.02 / math.sqrt(np.sum((slides - slides.mean()) ** 2))
    assert turn.error() == pytest.approx(error)
    assert turn.least() == pytest.approx(turn.rate() - 3 * error)


def test_the_border_filter_estimates_turns_only_for_a_law_that_reads_them() -> None:
    from swarm_robot.core.robot import RobotParams

    assert RobotParams(lattice={"bend_turn": 0.15}).estimator.turn_rates
    assert not RobotParams().estimator.turn_rates  # bends are off by default
    assert not RobotParams(law="paper", lattice={"bend_turn": 0.15}).estimator.turn_rates
    tracker = BorderTracker(EstimatorParams())
    estimate = tracker.step(np.array([[0.0, -0.9]]), np.array([0.0]), EgoMotion())
    assert estimate.turns is None and math.isnan(estimate.turn_rates()[0])
