"""The neighbour filter: it beats raw readings, follows ego-motion, sharpens when still."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from swarm_msgs_py.motion import arc_displacement
from swarm_robot.core.estimator import (
    BorderTracker,
    EgoMotion,
    EstimatorParams,
    NeighbourTracker,
)
from swarm_world.core.sensing import NoiseModel, sense_robots

PARAMS = EstimatorParams(range_noise=0.10, bearing_noise=0.02, sensing_radius=2.5)


def _errors(params: EstimatorParams, steps: int, seed: int) -> np.ndarray:
    """Distance error of the estimate of one static neighbour at (1, 0), per step."""
    rng = np.random.default_rng(seed)
    tracker = NeighbourTracker(params)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    errors = []
    for _ in range(steps):
        reading = sense_robots(poses, 2.5, NoiseModel(0.10, 0.02), rng)[0]
        estimate = tracker.step(reading, EgoMotion())
        errors.append(np.hypot(*(estimate.positions[0] - (1.0, 0.0))))
    return np.array(errors)


def test_the_filter_beats_raw_readings_on_a_static_neighbour() -> None:
    raw = np.concatenate([_errors(EstimatorParams(filtered=False), 300, s) for s in range(3)])
    filtered = np.concatenate([_errors(PARAMS, 300, s)[100:] for s in range(3)])
    assert np.sqrt(np.mean(filtered ** 2)) < 0.3 * np.sqrt(np.mean(raw ** 2))


def test_the_estimate_keeps_improving_while_the_neighbour_is_still() -> None:
    errors = np.mean([_errors(PARAMS, 600, s) for s in range(4)], axis=0)
    assert errors[300:].mean() < 0.7 * errors[5:25].mean()
    fixed = np.mean([_errors(EstimatorParams(adaptive=False), 600, s) for s in range(4)],
                    axis=0)
    assert errors[400:].mean() < 0.5 * fixed[400:].mean()


def test_ego_motion_keeps_a_static_neighbour_in_place() -> None:
    rng = np.random.default_rng(5)
    tracker = NeighbourTracker(PARAMS)
    robot = np.array([0.0, 0.0, 0.0])
    neighbour = np.array([1.5, 0.5, 0.0])
    ego = EgoMotion()
    for step in range(200):
        reading = sense_robots(np.vstack((robot, neighbour)), 2.5, NoiseModel(0.10, 0.02),
                               rng)[0]
        estimate = tracker.step(reading, ego)
        cos, sin = np.cos(robot[2]), np.sin(robot[2])
        truth = np.array([[cos, sin], [-sin, cos]]) @ (neighbour[:2] - robot[:2])
        if step > 50:
            assert np.hypot(*(estimate.positions[0] - truth)) < 0.12
        # Drive about while looking at the neighbour; the world would move the robot so.
        u, omega = 0.3 * np.sin(step / 20), 0.8 * np.cos(step / 15)
        dx, dy, dtheta = (float(v) for v in arc_displacement(u, omega, 0.1))
        ego = EgoMotion(dx, dy, dtheta)
        robot = robot + np.array([cos * dx - sin * dy, sin * dx + cos * dy, dtheta])
    assert len(tracker) == 1


def test_anonymous_shuffled_readings_keep_their_tracks() -> None:
    rng = np.random.default_rng(6)
    tracker = NeighbourTracker(PARAMS)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-0.5, 0.9, 0.0], [-0.5, -0.9, 0.0],
                      [1.5, 0.8, 0.0]])
    for _ in range(100):
        estimate = tracker.step(sense_robots(poses, 2.5, NoiseModel(0.10, 0.02), rng)[0],
                                EgoMotion())
    assert len(tracker) == 4
    truth = poses[1:, :2]
    for point in truth:
        # A hundred readings of sigma 10% of the range: well under half of one reading's sigma.
        assert np.min(np.hypot(*(estimate.positions - point).T)) < 0.05 * np.hypot(*point)
    assert estimate.hits.min() > 90  # nobody was dropped and restarted


def test_border_line_filter() -> None:
    tracker = BorderTracker(PARAMS)
    rng = np.random.default_rng(7)
    for _ in range(100):
        distance = 0.8 * (1 + 0.1 * rng.standard_normal())
        estimate = tracker.step(np.array([[0.0, -distance]]),
                                np.array([0.02 * rng.standard_normal()]), EgoMotion())
    assert estimate.distances[0] == pytest.approx(0.8, abs=0.03)
    np.testing.assert_allclose(estimate.feet[0], [0.0, -0.8], atol=0.04)


def test_the_motion_estimate_tells_a_still_neighbour_from_a_moving_one() -> None:
    """What the default law's growth reads as "still": the adaptive process noise of each
    track, falling toward its floor for a neighbour that stands, staying up for one that
    drifts 2 cm a step (a fluid robot's pace); None without an adaptive filter."""
    rng = np.random.default_rng(3)
    tracker = NeighbourTracker(PARAMS)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.2, 0.0]])
    for step in range(150):
        poses[2, 0] = 0.3 * np.sin(step / 8.0)  # up to ~3.7 cm a step, back and forth
        reading = sense_robots(poses, 2.5, NoiseModel(0.10, 0.02), rng)[0]
        estimate = tracker.step(reading, EgoMotion())
    standing = int(np.argmin(np.hypot(*(estimate.positions - (1.0, 0.0)).T)))
    moving = 1 - standing
    assert estimate.motion[standing] < 0.005 < estimate.motion[moving]
    reading = sense_robots(poses, 2.5, NoiseModel(0.10, 0.02), rng)[0]
    assert NeighbourTracker(EstimatorParams(filtered=False)).step(reading, EgoMotion()).motion \
        is None
    assert NeighbourTracker(EstimatorParams(adaptive=False)).step(reading, EgoMotion()).motion \
        is None


def test_a_pickled_tracker_goes_on_exactly_as_the_original() -> None:
    # The stacked filter keeps its matrices in buffers written through block views; a pickle
    # that copied views and buffers apart left the restored filter reading stale matrices.
    # Three neighbours while the robot drives about, pickled mid-way, then both trackers fed
    # the same readings and motions: their estimates must stay equal to the bit.
    rng = np.random.default_rng(9)
    others = np.array([[1.2, 0.3, 0.0], [-0.8, 1.0, 0.0], [0.4, -1.5, 0.0]])
    steps = []
    robot = np.zeros(3)
    for step in range(80):
        reading = sense_robots(np.vstack((robot, others)), 2.5, NoiseModel(0.10, 0.02), rng)[0]
        u, omega = 0.2 * np.sin(step / 7), 0.9 * np.cos(step / 5)
        dx, dy, dtheta = (float(v) for v in arc_displacement(u, omega, 0.1))
        steps.append((reading, EgoMotion(dx, dy, dtheta)))
        cos, sin = np.cos(robot[2]), np.sin(robot[2])
        robot = robot + np.array([cos * dx - sin * dy, sin * dx + cos * dy, dtheta])
    original = NeighbourTracker(PARAMS)
    for reading, ego in steps[:40]:
        original.step(reading, ego)
    restored = pickle.loads(pickle.dumps(original))
    for reading, ego in steps[40:]:
        a, b = original.step(reading, ego), restored.step(reading, ego)
        assert np.array_equal(a.positions, b.positions)
        assert np.array_equal(a.sigmas, b.sigmas) and np.array_equal(a.motion, b.motion)
