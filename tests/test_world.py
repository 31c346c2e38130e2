"""The world core: stepping, failures (kept bodies are still detected), spawns at the entry."""

from __future__ import annotations

import numpy as np

from swarm_world.core.scenario import Sensing, scenario_from_dict
from swarm_world.core.world import World

SCENARIO = scenario_from_dict({
    "robots": 5, "seed": 3,
    "free_space": {"exterior": {"rect": [-10, 0, 10, 10]}},
    "placement": {"region": {"rect": [-2, 0.3, 2, 3]}},
    "entry": {"rect": [5, 5, 7, 7]},
    "sensing": {"radius": 2.5, "range_noise": 0.0, "bearing_noise": 0.0}})


def test_names_poses_and_time() -> None:
    world = World(SCENARIO)
    assert world.names == [f"robot_{i}" for i in range(5)]
    assert world.poses().shape == (5, 3)
    world.set_command("robot_0", 0.5, 0.0)
    before = world.pose("robot_0")
    world.advance()
    assert world.step == 1 and world.stamp_ns == 100_000_000
    moved = np.hypot(*(world.pose("robot_0")[:2] - before[:2]))
    assert abs(moved - 0.05) < 1e-9 or world.contacts or world.wall_blocks


def test_same_seed_same_world() -> None:
    first, second = World(SCENARIO), World(SCENARIO)
    np.testing.assert_array_equal(first.poses(), second.poses())
    a, b = first.sense(), second.sense()
    for name in a:
        np.testing.assert_array_equal(a[name].detections, b[name].detections)


def test_a_failed_robot_kept_as_a_body_is_still_detected() -> None:
    poses = np.array([[0.0, 2.0, 0.0], [1.0, 2.0, 0.0], [5.0, 2.0, 0.0]])
    world = World(SCENARIO.with_overrides(robots=3), poses)
    world.remove("robot_1", keep_body=True)
    assert world.names == ["robot_0", "robot_2"]
    np.testing.assert_allclose(world.sense()["robot_0"].detections, [[1.0, 0.0]])
    world.remove("robot_2")
    assert world.static_xy().shape == (1, 2)


def test_spawned_robots_get_new_names_at_the_entry() -> None:
    world = World(SCENARIO)
    world.remove("robot_4")
    new = world.spawn(2)
    assert new == ["robot_5", "robot_6"]
    for name in new:
        x, y, _ = world.pose(name)
        assert 5 <= x <= 7 and 5 <= y <= 7
    assert len(world.names) == 6


def test_noise_changes_readings_but_not_the_truth() -> None:
    noisy = World(SCENARIO.with_overrides(sensing=Sensing(2.5, 0.1, 0.02)))
    exact = World(SCENARIO)
    np.testing.assert_array_equal(noisy.poses(), exact.poses())


def test_spawned_robots_appear_next_to_the_swarm() -> None:
    scenario = SCENARIO.with_overrides(entry=SCENARIO.free_space)
    world = World(scenario)
    for name in world.spawn(3):
        others = np.array([world.pose(n)[:2] for n in world.names if n != name])
        nearest = np.min(np.hypot(*(others - world.pose(name)[:2]).T))
        assert 0.5 <= nearest <= 2.0 + 1e-9


def test_nan_inf_and_huge_commands_never_make_a_nan_pose() -> None:
    world = World(SCENARIO)
    rng = np.random.default_rng(0)
    bad = [float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 1e9]
    limit = SCENARIO.body.max_speed
    for _ in range(200):
        for name in world.names:
            u, omega = rng.choice(bad), rng.choice(bad + [0.0, 0.3])
            u, omega, problem = world.screen_command(name, u, omega)
            assert problem
            assert abs(u) <= limit and abs(omega) <= SCENARIO.body.max_turn_rate
            world.set_command(name, u, omega)
        before = world.poses()
        world.advance()
        poses = world.poses()
        assert np.all(np.isfinite(poses))
        # never faster than the limit, whatever was asked
        assert np.all(np.hypot(*(poses[:, :2] - before[:, :2]).T) <= limit * 0.1 + 1e-9)
    assert world.bad_commands == {name: 200 for name in world.names}
    # and straight into set_command, unscreened: still no NaN
    world.set_command("robot_0", float("nan"), float("nan"))
    world.advance()
    assert np.all(np.isfinite(world.poses()))


def test_good_commands_are_not_counted() -> None:
    world = World(SCENARIO)
    assert world.screen_command("robot_0", 0.5, -2.0) == (0.5, -2.0, "")
    assert world.screen_command("robot_0", float("nan"), 0.1) == (0.0, 0.0, "NaN")
    assert world.screen_command("robot_0", float("inf"), 0.1) == (0.5, 0.1, "infinite")
    assert world.screen_command("robot_0", -1e6, 0.0) == (-0.5, 0.0, "beyond the limits")
    assert world.bad_commands == {"robot_0": 3}
