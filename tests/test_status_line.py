"""The progress line of `scripts/swarm run`, from the world's /diagnostics values."""

from __future__ import annotations

from swarm_cli.run import status_line

RUNNING = {"phase": "running", "sim_time": "42.0", "step": "420", "steps_per_second": "5.0",
           "robots_alive": "100", "within5": "0.96", "coordination_mean": "5.01", "holes": "0"}


def test_a_running_swarm_not_converged_shows_no_settling_clock() -> None:
    line = status_line({**RUNNING, "within5": "0.5", "converged_for": "-1", "still_for": "3"},
                       100)
    assert "within d_u±5%:  50%" in line and "converged" not in line
    assert line.endswith("[running]")


def test_a_converged_swarm_shows_how_long_it_has_been_converged_and_still() -> None:
    line = status_line({**RUNNING, "converged_for": "7.0", "still_for": "2.0"}, 100)
    assert "converged 7 s, still 2 s  [running]" in line
    moving = status_line({**RUNNING, "converged_for": "7.0", "still_for": "-1.0"}, 100)
    assert "converged 7 s, moving  [running]" in moving


def test_a_world_without_the_clock_keys_still_gives_a_line() -> None:
    # An older world, or a status before the first metrics update.
    assert status_line(RUNNING, 100).endswith("holes 0  [running]")
