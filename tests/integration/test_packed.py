"""Packed mode: K robot nodes in one process make the same trajectories as K processes, and
as the headless runner.

In lockstep a robot's answer depends only on its own readings (the world's seeded draws) and its
own state (its own seed), so where the robots run must not matter: the ground truth of a packed
run, of a run of separate processes and of the ROS-free headless runner (what the studies and
the tuning use) must be the same, bit for bit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarm_cli import bagread, headless
from swarm_cli.run import resolve_scenario
from swarm_world.core.scenario import load_scenario

pytestmark = pytest.mark.integration

ROBOTS = 6


SEED = 5


def _run(swarm_cli, run_dir, domain_id, *extra: str) -> list[bagread.Frame]:
    # A generous deadline: a step that misses it would stop a robot for a step and make the
    # runs differ for a reason that has nothing to do with packing.
    result = swarm_cli("run", "--robots", str(ROBOTS), "--seed", str(SEED), "--max-time", "10",
                       "--no-stop", "--step-deadline", "30", "--run-dir", str(run_dir),
                       "--domain-id", str(domain_id), *extra)
    assert result.returncode == 0, result.stdout[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["world"]["late_answers"] == "0"
    assert summary["unclean_exits"] == {}
    return list(bagread.frames(run_dir / "bag"))


def test_packed_separate_and_headless_runs_make_the_same_trajectories(tmp_path, domain_id,
                                                                        swarm_cli) -> None:
    # Watchdogs that stop each robot a millisecond after its answer, before the world has
    # taken it: in lockstep they must change nothing (the world follows the answer, the newest
    # command written before the report, not the stop written after it).
    hasty = tmp_path / "hasty.yaml"
    hasty.write_text("/**:\n  ros__parameters:\n    watchdog_timeout: 0.001\n")
    separate = _run(swarm_cli, tmp_path / "separate", domain_id, "--params-file", str(hasty))
    assert "stopping" in (tmp_path / "separate" / "logs" / "robot_0.log").read_text()
    packed = _run(swarm_cli, tmp_path / "packed", domain_id, "--robots-per-process", "3")
    logs = sorted(p.name for p in (tmp_path / "packed" / "logs").glob("robot*.log"))
    assert logs == ["robots_0-2.log", "robots_3-5.log"]  # two processes of three robots
    assert len(separate) == len(packed) == 101  # the start and 100 steps
    for one, other in zip(separate, packed):
        assert one.stamp_ns == other.stamp_ns
        assert one.names == other.names
        np.testing.assert_array_equal(one.xy, other.xy)
        np.testing.assert_array_equal(one.yaw, other.yaw)
    moved = np.hypot(*(separate[-1].xy - separate[0].xy).T).max()
    assert moved > 0.05  # they did move: equal because deterministic, not because still
    # The headless runner: the same cores and world in one process, no messages.
    scenario = load_scenario(resolve_scenario("flat")).with_overrides(robots=ROBOTS, seed=SEED)
    following = headless.follow(headless.start(scenario), separate)
    assert following.difference is None
    assert following.steps == 100
