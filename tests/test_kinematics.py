"""Unicycle integration, limits, walls and contacts."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon, box
from shapely.geometry.polygon import orient

from swarm_world.core.geometry import FreeSpace
from swarm_world.core.kinematics import clamp_commands, integrate, step_bodies
from swarm_world.core.pairs import PairList
from swarm_world.core.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "ros2_ws" / "scenarios"

ROOM = FreeSpace(orient(Polygon(box(-5, 0, 5, 5).exterior.coords,
                                [Point(2, 2).buffer(0.5).exterior.coords]), 1.0))


def test_straight_and_turning_motion() -> None:
    poses = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, np.pi / 2]])
    moved = integrate(poses, np.array([[0.5, 0.0], [0.5, 0.0]]), 1.0)
    np.testing.assert_allclose(moved[:, :2], [[0.5, 1.0], [0.0, 1.5]], atol=1e-12)
    # A full circle of radius u/omega comes back to the start.
    pose = np.array([[1.0, 1.0, 0.3]])
    for _ in range(100):
        pose = integrate(pose, np.array([[0.2, 2 * np.pi / 10.0]]), 0.1)
    np.testing.assert_allclose(pose, [[1.0, 1.0, 0.3]], atol=1e-9)


def test_commands_are_clamped() -> None:
    clamped = clamp_commands(np.array([[3.0, -9.0], [-3.0, 0.5]]), 0.5, 2.0)
    np.testing.assert_allclose(clamped, [[0.5, -2.0], [-0.5, 0.5]])


def _scattered(rng: np.random.Generator, count: int, apart: float) -> np.ndarray:
    """Up to ``count`` random poses in ROOM, discs inside it, each more than ``apart`` metres
    from those before it."""
    poses = np.column_stack((rng.uniform(-4.5, 4.5, count), rng.uniform(0.5, 4.5, count),
                             rng.uniform(-np.pi, np.pi, count)))
    poses = poses[ROOM.discs_fit(poses[:, :2], 0.1)]
    keep = [0]
    for i in range(1, len(poses)):
        if np.min(np.hypot(*(poses[keep, :2] - poses[i, :2]).T)) > apart:
            keep.append(i)
    return poses[keep]


def test_no_robot_ever_crosses_a_wall_or_an_obstacle() -> None:
    rng = np.random.default_rng(4)
    poses = _scattered(rng, 40, 0.5)  # apart, so that only walls can refuse moves
    for _ in range(300):
        commands = np.column_stack((np.full(len(poses), 0.5), rng.uniform(-0.3, 0.3, len(poses))))
        outcome = step_bodies(poses, commands, 0.1, ROOM, 0.1)
        poses = outcome.poses
        assert ROOM.discs_fit(poses[:, :2], 0.1).all()
    assert outcome.wall_blocked.any()  # they did drive into walls


def test_contacts_are_refused_and_counted() -> None:
    poses = np.array([[0.0, 2.0, 0.0], [0.6, 2.0, np.pi]])
    outcome = step_bodies(poses, np.array([[0.5, 0.0], [0.5, 0.0]]), 0.5, ROOM, 0.1)
    np.testing.assert_allclose(outcome.poses[:, :2], poses[:, :2])  # both stopped
    assert outcome.contact_pairs.tolist() == [[0, 1]]
    free = step_bodies(poses, np.array([[0.5, 0.0], [0.5, 0.0]]), 0.2, ROOM, 0.1)
    assert free.contact_pairs.size == 0
    assert free.poses[1, 0] - free.poses[0, 0] == pytest.approx(0.4)


def test_clamp_commands_follows_a_nan_row_as_zero_and_clamps_infinities():
    clamped = clamp_commands(np.array([[np.nan, 1.0], [np.inf, -np.inf], [0.1, 0.2]]), 0.5, 2.0)
    np.testing.assert_array_equal(clamped, [[0.0, 0.0], [0.5, -2.0], [0.1, 0.2]])


@pytest.mark.parametrize("radius", [0.125, 0.375, 2.5])  # exact in binary: "touching" is exact
def test_discs_fit_is_the_exact_test_including_discs_touching_a_wall(radius: float) -> None:
    # The band round the border only spares the exact distance where it is not needed.
    rng = np.random.default_rng(8)
    xy = np.vstack((rng.uniform(-5.5, 5.5, (3000, 2)) * [1.0, 0.5] + [0.0, 2.5],
                    [[0.0, radius], [-5.0 + radius, 2.5], [2.0, 2.5 + radius], [0.0, 5.0]]))
    exact = ROOM.contains(xy) & (ROOM.distance_to_border(xy) >= radius)
    np.testing.assert_array_equal(ROOM.discs_fit(xy, radius), exact)
    assert exact[-3] and not exact[-1]  # exactly touching the wall fits; on it does not
    near = ROOM.near_border(xy, radius)
    assert near[ROOM.distance_to_border(xy) < radius].all()  # a superset


def _scattered_over(name: str, rng: np.random.Generator, count: int
                    ) -> tuple[FreeSpace, np.ndarray]:
    """A shipped scenario's free space and ``count`` random points (metres) over its bounds
    grown by 1 m (inside, outside and on the border)."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    x0, y0, x1, y1 = scenario.free_space.bounds
    xy = rng.uniform([x0 - 1, y0 - 1], [x1 + 1, y1 + 1], (count, 2))
    return FreeSpace(scenario.free_space), xy


@pytest.mark.parametrize("name", ["flat", "obstacle", "curved"])
def test_the_border_band_is_a_superset_on_the_shipped_scenarios(name: str) -> None:
    # The band is a GEOS buffer (chords for arcs, a simplified input): on the scenarios' walls,
    # arcs and obstacles, every point within the distance is in it, and discs_fit is exact.
    space, xy = _scattered_over(name, np.random.default_rng(10), 20_000)
    distance = space.distance_to_border(xy)
    for within in (0.1, 2.5):
        assert space.near_border(xy, within)[distance < within].all()
        exact = space.contains(xy) & (distance >= within)
        np.testing.assert_array_equal(space.discs_fit(xy, within), exact)


@pytest.mark.parametrize("name", ["flat", "obstacle", "curved"])
def test_the_grid_of_inside_cells_changes_no_answer(name: str) -> None:
    # Many points (the grid is used) at random and on the cells' edges and corners, where a
    # rounded cell index could put a point in its neighbour: the same booleans as testing
    # every point against the band and the clear region.
    rng = np.random.default_rng(11)
    space, xy = _scattered_over(name, rng, 3000)
    for within in (0.1, 2.5):
        space.near_border(xy, within)  # builds the cells
        cells = space._cells[within]
        edges = np.stack(np.meshgrid(
            cells.origin[0] + np.arange(cells.columns + 1) * cells.cell,
            cells.origin[1] + np.arange(cells.rows + 1) * cells.cell), -1).reshape(-1, 2)
        edges = edges[rng.choice(len(edges), 2000, replace=False)]
        points = np.vstack((xy, edges, np.nextafter(edges, -np.inf), np.nextafter(edges, np.inf)))
        band = space._band(within)
        np.testing.assert_array_equal(space.near_border(points, within),
                                      shapely.contains_xy(band, points[:, 0], points[:, 1]))
        distance = space.distance_to_border(points)
        np.testing.assert_array_equal(space.discs_fit(points, within),
                                      space.contains(points) & (distance >= within))


def test_the_pair_list_screen_gives_the_outcome_of_the_tree() -> None:
    # Crowded discs driven at full speed: contacts on most steps (the exact check runs),
    # none on others (the screen settles them), and static discs among them. Each step's
    # outcome with the sensing pair list as candidates equals the one without, and the
    # screen alone, without a tree, settles some of the steps.
    rng = np.random.default_rng(11)
    robots = _scattered(rng, 60, 0.25)
    robots, static = robots[:-3], robots[-3:, :2]
    pair_list = PairList()
    settled = 0
    for step in range(200):
        commands = np.column_stack((np.full(len(robots), 0.5 if step % 3 else 0.05),
                                    rng.uniform(-2.0, 2.0, len(robots))))
        for statics in (static, np.zeros((0, 2))):
            bodies = np.vstack((robots[:, :2], statics))
            pair_list.pairs(len(robots), bodies, 2.5)  # as sensing does, before the step
            screened = step_bodies(robots, commands, 0.1, ROOM, 0.1, statics,
                                   partial(pair_list.near, len(robots)))
            exact = step_bodies(robots, commands, 0.1, ROOM, 0.1, statics)
            np.testing.assert_array_equal(screened.poses, exact.poses)
            np.testing.assert_array_equal(screened.wall_blocked, exact.wall_blocked)
            np.testing.assert_array_equal(screened.contact_pairs, exact.contact_pairs)
            settled += screened.tree is None
        robots = exact.poses
    assert 0 < settled < 400
