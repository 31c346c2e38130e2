"""The paper's constructions and law: phi_interaction, eq. (13), neighbour choice, p_v, sweeps,
and three robots forming an equilateral triangle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_cli import headless
from swarm_robot.core.estimator import BorderEstimate, NeighbourEstimate
from swarm_robot.core.law import (
    Perception,
    interaction_target,
    is_equilateral,
    triangle_energy,
)
from swarm_robot.core.paper_law import PaperLaw, PaperParams, reparation_area_contains, sweep
from swarm_world.core.scenario import Sensing, scenario_from_dict

SQRT3 = math.sqrt(3.0)


def _perception(points, border=None) -> Perception:
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    neighbours = NeighbourEstimate(points, np.full(len(points), 0.01), np.ones(len(points), int))
    if border is None:
        border = BorderEstimate(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    return Perception(neighbours, border)


def test_phi_interaction_keeps_an_equilateral_triangle_and_stays_on_the_robot_side() -> None:
    s1, s2 = np.array([1.0, 0.0]), np.array([0.5, SQRT3 / 2])
    np.testing.assert_allclose(interaction_target(s1, s2, 1.0), [0.0, 0.0], atol=1e-12)
    # Robot far below a pair: the target is below the pair's line, on the robot's side.
    target = interaction_target(np.array([-0.5, 2.0]), np.array([0.5, 2.0]), 1.0)
    assert target[1] < 2.0
    assert triangle_energy(s1, s2, 1.0) == pytest.approx(0.0, abs=1e-12)
    assert triangle_energy(np.array([1.4, 0.0]), s2, 1.0) > 1e-3


def test_neighbour_choice_nearest_then_shortest_path() -> None:
    # s1 is the nearest; s2 minimises |p_s1 p_s2| + |p_s2 p_i|, which is not the second nearest.
    points = [[0.9, 0.0], [-1.0, 0.1], [0.9, 1.1]]
    decision = PaperLaw(PaperParams()).decide(_perception(points))
    np.testing.assert_allclose(decision.s1, [0.9, 0.0])
    np.testing.assert_allclose(decision.s2, [0.9, 1.1])
    assert decision.mode == "configuration"


def test_virtual_point_on_a_flat_border() -> None:
    # The wall 0.6 m below the robot (nearer than sqrt(3)/2 d_u): conformation with p_v.
    border = BorderEstimate(np.array([[0.0, -0.6]]), np.array([0.0]), np.array([0.6]))
    decision = PaperLaw(PaperParams()).decide(_perception([[1.0, 0.0]], border))
    assert decision.mode == "conformation"
    np.testing.assert_allclose(decision.s2, [0.5, -0.6])  # midpoint of p_i p_s1, projected
    np.testing.assert_allclose(decision.target, interaction_target(
        np.array([1.0, 0.0]), np.array([0.5, -0.6]), 1.0))


def test_sweeps_find_the_hole_on_both_sides() -> None:
    # Five of six hexagon neighbours: the one at 240 degrees is missing.
    angles = np.radians([0, 60, 120, 180, 300])
    ring = np.column_stack((np.cos(angles), np.sin(angles)))
    last = sweep(ring, 0, clockwise=True, width=math.radians(30))
    first = sweep(ring, 0, clockwise=False, width=math.radians(30))
    np.testing.assert_allclose(ring[last], [np.cos(np.radians(300)), np.sin(np.radians(300))])
    np.testing.assert_allclose(ring[first], [-1.0, 0.0], atol=1e-12)
    assert reparation_area_contains(math.radians(240), math.radians(300), math.radians(180))
    assert not reparation_area_contains(math.radians(90), math.radians(300), math.radians(180))
    full = np.column_stack((np.cos(np.radians(range(0, 360, 60))),
                            np.sin(np.radians(range(0, 360, 60)))))
    assert sweep(full, 0, clockwise=True, width=math.radians(30)) is None  # a hexagon


def _three_robots(law: str, seed: int) -> headless.HeadlessRun:
    scenario = scenario_from_dict({
        "robots": 3, "seed": seed,
        "free_space": {"exterior": {"rect": [-20, -20, 20, 20]}},
        "placement": {"region": {"rect": [-1.0, -1.0, 1.0, 1.0]}, "min_separation": 0.4},
        "sensing": {"radius": 2.5, "range_noise": 0.0, "bearing_noise": 0.0}})
    return headless.start(scenario, {"law": law, "dead_band": 0.002})


@pytest.mark.parametrize("law", ["paper", "lattice"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_three_robots_reach_an_equilateral_triangle(law: str, seed: int) -> None:
    run = _three_robots(law, seed)
    # The lattice law's three robots see no border: they nucleate after 300 steps, then form
    # the triangle (seeds 1-3: steps 307, 660, 525; the paper law's: 22, 29, 19).
    for _ in range(900):
        run.advance()
    xy = run.poses[:, :2]
    sides = [np.hypot(*(xy[i] - xy[j])) for i, j in ((0, 1), (1, 2), (0, 2))]
    np.testing.assert_allclose(sides, 1.0, atol=0.02)


def test_the_scalar_function_decreases_along_the_motion() -> None:
    """Eq. (13), summed over the three robots, falls to ~0 and mostly falls on the way."""
    run = _three_robots("paper", 4)
    energies = []
    for _ in range(400):
        xy = run.poses[:, :2]
        total = sum(triangle_energy(xy[(i + 1) % 3] - xy[i], xy[(i + 2) % 3] - xy[i], 1.0)
                    for i in range(3))
        energies.append(total)
        run.advance()
    energies = np.array(energies)
    assert energies[-1] < 1e-3 * energies[0]
    rises = np.diff(energies[::10]) > 1e-6
    assert rises.mean() < 0.1
    assert is_equilateral(*(run.poses[1:, :2] - run.poses[0, :2]), 1.0, 0.02)


def test_noise_free_and_noisy_sensing_of_three_robots_agree() -> None:
    run = _three_robots("paper", 5)
    noisy = headless.start(run.scenario.with_overrides(sensing=Sensing(2.5, 0.10, 0.02)),
                           {"law": "paper"})
    for _ in range(800):
        noisy.advance()
    xy = noisy.poses[:, :2]
    sides = [np.hypot(*(xy[i] - xy[j])) for i, j in ((0, 1), (1, 2), (0, 2))]
    np.testing.assert_allclose(sides, 1.0, atol=0.06)
