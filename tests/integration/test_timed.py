"""Timed robots (``--robot-kind timed``, ``timed-echo``): each robot process reports where its
CPU went, and the timers change nothing the robots compute."""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarm_cli import bagread, robot_timing

pytestmark = pytest.mark.integration

ROBOTS = 4


def _run(swarm_cli, run_dir, domain_id, kind: str) -> list[bagread.Frame]:
    result = swarm_cli("run", "--robots", str(ROBOTS), "--seed", "5", "--max-time", "6",
                       "--no-stop", "--step-deadline", "30", "--run-dir", str(run_dir),
                       "--domain-id", str(domain_id), "--robot-kind", kind)
    assert result.returncode == 0, result.stdout[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["world"]["late_answers"] == "0"
    return list(bagread.frames(run_dir / "bag"))


def test_timed_robots_report_their_split_and_move_as_untimed_ones(tmp_path, domain_id,
                                                                  swarm_cli) -> None:
    plain = _run(swarm_cli, tmp_path / "plain", domain_id, "robot")
    timed = _run(swarm_cli, tmp_path / "timed", domain_id, "timed")
    assert len(plain) == len(timed) == 61  # the start and 60 steps
    np.testing.assert_array_equal(plain[-1].xy, timed[-1].xy)
    np.testing.assert_array_equal(plain[-1].yaw, timed[-1].yaw)
    split = robot_timing.summarize(tmp_path / "timed")
    assert split["robots"] == ROBOTS
    assert split["steps"] == 60 - robot_timing._SKIP
    assert 0 < split["core_ms"] < split["callbacks_ms"] <= split["main_ms"]
    assert split["main_ms"] <= split["process_ms"]
    assert split["read_ms"] > 0 and split["publish_ms"] > 0
    with pytest.raises(ValueError):
        robot_timing.summarize(tmp_path / "plain")  # an untimed run has no split


def test_timed_echo_robots_report_a_split_without_a_core(tmp_path, domain_id,
                                                         swarm_cli) -> None:
    _run(swarm_cli, tmp_path / "echo", domain_id, "timed-echo")
    split = robot_timing.summarize(tmp_path / "echo")
    assert split["robots"] == ROBOTS
    assert split["core_ms"] == 0 and split["read_ms"] == 0
    assert 0 < split["publish_ms"] <= split["callbacks_ms"] <= split["main_ms"]
