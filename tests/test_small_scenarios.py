"""Small versions (16 robots) of the three scenarios, both laws, in the ROS-free lockstep runner.

The headless runner runs the very cores the nodes run (world and robot), with the scenario's
noise (10% range, 0.02 rad bearing) and the filter on. 16 robots settle in ~1600 steps (the
default law grows its lattice from the wall; robots it has not reached wait as a fluid); what the
size allows us to assert: one connected component, nobody outside free space, no contacts over
the whole run, and for the default law no holes, no crowding at the end and the wall row at
√3/2 d_u. The full-size figures are in docs/results.md.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from functools import cache

import pytest

from swarm_cli import headless
from swarm_cli.run import resolve_scenario
from swarm_world.core.scenario import load_scenario

ROBOTS = 16
STEPS = 1600
# Every run the tests below read, the slowest first (obstacle, lattice law: ~55 s): two
# workers then finish them in about half the ~210 s they take one after another.
RUNS = [("obstacle", "lattice"), ("curved", "lattice"), ("obstacle", "paper"),
        ("flat", "lattice"), ("curved", "paper"), ("flat", "paper")]


def _run(scenario: str, law: str) -> dict:
    """The metrics of one small run at its end, contacts over the whole run included."""
    loaded = load_scenario(resolve_scenario(scenario)).with_overrides(robots=ROBOTS, seed=1)
    run = headless.start(loaded, {"law": law})
    for _ in range(STEPS):
        run.advance()
    metrics = run.metrics()
    metrics["contacts"] = run.contacts
    return metrics


@cache
def _finals() -> dict[tuple[str, str], dict]:
    """Every run of :data:`RUNS`, each in its own process (ROS-free, deterministic: the same
    numbers as in this process), as many at once as there are cores. Spawned, not forked:
    this process may hold rclpy's threads from other tests."""
    workers = min(len(RUNS), os.cpu_count() or 1)
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {run: pool.submit(_run, *run) for run in RUNS}
        return {run: future.result() for run, future in futures.items()}


def _final(scenario: str, law: str) -> dict:
    return _finals()[(scenario, law)]


@pytest.mark.parametrize("law", ["lattice", "paper"])
@pytest.mark.parametrize("scenario", ["flat", "curved", "obstacle"])
def test_the_swarm_stays_whole_inside_free_space_without_contacts(scenario: str,
                                                                  law: str) -> None:
    m = _final(scenario, law)
    assert m["robots"] == ROBOTS
    assert m["components"] == 1, m
    assert m["outside_free_space"] == 0, m
    assert m["contacts"] == 0, m
    # Everyone is in triangles of about d_u with its nearest neighbours.
    assert 0.8 <= m["nn_mean"] <= 1.05, m


@pytest.mark.parametrize("scenario", ["flat", "curved"])
def test_the_default_law_builds_a_lattice_on_the_wall(scenario: str) -> None:
    m = _final(scenario, "lattice")
    assert m["holes"] == 0, m
    assert m["min_distance"] >= 0.8, m  # no two robots crowding one site at the end
    assert abs(m["wall_row_mean"] - math.sqrt(3.0) / 2.0) <= 0.05, m
    assert m["within5"] >= 0.6, m


def test_the_default_law_leaves_no_hole_around_an_obstacle() -> None:
    m = _final("obstacle", "lattice")
    assert m["holes"] == 0, m
    assert abs(m["wall_row_mean"] - math.sqrt(3.0) / 2.0) <= 0.05, m


def test_the_default_law_beats_the_paper_s_on_flat_and_curved() -> None:
    for scenario in ("flat", "curved"):
        lattice, paper = _final(scenario, "lattice"), _final(scenario, "paper")
        assert lattice["within5"] > paper["within5"], (scenario, lattice, paper)
        assert lattice["coordination_mean"] > paper["coordination_mean"], (scenario, lattice,
                                                                           paper)
