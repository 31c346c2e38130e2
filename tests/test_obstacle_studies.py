"""scripts/study/obstacle_relax.py and carved_holes.py: the geometry they rest on."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import shapely

STUDY = Path(__file__).resolve().parents[1] / "scripts" / "study"
sys.path.insert(0, str(STUDY))

import obstacle_relax  # noqa: E402

from swarm_world.core.scenario import load_scenario  # noqa: E402


def test_the_clearances_are_the_distances_to_the_scenarios_own_borders() -> None:
    scenario = load_scenario(obstacle_relax.SCENARIO)
    rng = np.random.default_rng(3)
    points = rng.uniform([-6.0, 0.5], [6.0, 8.0], (200, 2))
    points = points[shapely.contains_xy(scenario.free_space, points[:, 0], points[:, 1])]
    bowl, disc, away_bowl, away_disc = obstacle_relax.clearances(points)
    # Within the bowl's span the free space's border is the arc or the disc, whichever is nearer.
    expected = shapely.distance(scenario.free_space.boundary, shapely.points(points))
    assert np.allclose(np.minimum(bowl, disc), expected, atol=2e-3)
    # One step along each "away" direction adds that step to the clearance.
    assert np.allclose(obstacle_relax.clearances(points + 0.01 * away_disc)[1], disc + 0.01)
    assert np.allclose(obstacle_relax.clearances(points + 0.01 * away_bowl)[0], bowl + 0.01,
                       atol=1e-5)


def test_the_starts_hold_the_scenarios_robots_clear_of_the_disc() -> None:
    carved = obstacle_relax.carved(100, 0.3, 0.5)
    assert carved.shape == (100, 2)
    assert obstacle_relax.clearances(carved)[1].min() >= 0.5
    ring = obstacle_relax.ring_start(100, 0.3)
    assert ring.shape == (100, 2)
    disc = obstacle_relax.clearances(ring[:12])[1]
    assert np.allclose(disc, math.sqrt(3.0) / 2.0)
    gaps = np.hypot(*(ring[:12] - np.roll(ring[:12], 1, axis=0)).T)
    assert np.allclose(gaps, 2.0 * (1.0 + math.sqrt(3.0) / 2.0) * math.sin(math.pi / 12.0))


def test_relaxing_lowers_the_energy_gradient() -> None:
    start = obstacle_relax.carved(100, 0.3, 0.5)
    start = start + np.random.default_rng(1).normal(0.0, 0.05, start.shape)
    before = np.abs(obstacle_relax.gradient(start)).mean()
    after = np.abs(obstacle_relax.gradient(obstacle_relax.relax(start, 300))).mean()
    assert after < 0.5 * before


def test_a_rigid_lattice_cut_round_the_disc_leaves_a_hole() -> None:
    result = subprocess.run(
        [sys.executable, str(STUDY / "carved_holes.py"), "--placements", "5",
         "--clearances", "0.5"], capture_output=True, text=True, check=True, timeout=120)
    line = result.stdout.strip()
    assert line.startswith("clearance 0.50 d_u: a hole by the disc in 1.00 of 5 placements")
