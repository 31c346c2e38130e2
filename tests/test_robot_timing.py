"""The CPU accounting of timed robots (swarm_cli/robot_timing.py), without ROS."""

from __future__ import annotations

import json
import os
import time

import pytest

from swarm_cli import robot_timing


def _burn(seconds: float) -> None:
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_the_split_counts_only_the_steps_after_the_start_up_ones() -> None:
    account = robot_timing._Account()
    step = robot_timing._timed(lambda: _burn(0.01), account, "core", after=account.stepped)
    for _ in range(robot_timing._SKIP + 10):
        step()
    _burn(0.2)  # after the last step (a shutdown): not counted
    split = account.summary()
    assert split["steps"] == 10
    # Each counted step burnt 10 ms inside the core, and the whole step was that core.
    assert 9.9 <= split["core_ms"] <= 12.0
    assert split["core_ms"] <= split["main_ms"] + 0.05
    # The process's CPU comes from os.times, in clock ticks (10 ms on Linux): each end of the
    # count may be a tick short: 2 ticks over the counted steps.
    tick_ms = 1e3 / os.sysconf("SC_CLK_TCK")
    assert split["main_ms"] <= split["process_ms"] + 2 * tick_ms / split["steps"] + 0.05
    assert split["process_ms"] < 15.0  # the 200 ms (20 ms a step) after the last are left out


def test_no_split_before_the_start_up_steps_are_over() -> None:
    account = robot_timing._Account()
    for _ in range(robot_timing._SKIP):
        account.stepped()
    assert account.summary() is None


def test_summarize_averages_the_robots_lines_and_names_a_run_without_any(tmp_path) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    for index, core in enumerate((1.0, 3.0)):
        (logs / f"robot_{index}.log").write_text(
            "[INFO] robot up\n" + robot_timing._PREFIX
            + json.dumps({"steps": 100, "process_ms": core + 1.0, "core_ms": core}) + "\n")
    (logs / "world.log").write_text(robot_timing._PREFIX + '{"steps": 1, "core_ms": 99}\n')
    mean = robot_timing.summarize(tmp_path)
    assert mean == {"steps": 100, "process_ms": 3.0, "core_ms": 2.0, "robots": 2}
    with pytest.raises(ValueError, match="timed"):
        robot_timing.summarize(tmp_path / "nothing")
