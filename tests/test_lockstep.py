"""The lockstep barrier and the step timing."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_world.core.lockstep import StepBarrier, StepTiming


def test_waits_for_command_and_report_of_every_robot() -> None:
    barrier = StepBarrier(deadline=1.0, failure_timeout=3.0)
    barrier.open(100, ["robot_0", "robot_1"], now=0.0)
    barrier.command("robot_0", 0.1)
    assert barrier.report("robot_0", 100, 0.1)
    assert not barrier.complete() and barrier.waiting_for() == ["robot_1"]
    assert not barrier.report("robot_1", 99, 0.2)  # a stale report answers nothing
    barrier.command("robot_1", 0.2)
    assert barrier.report("robot_1", 100, 0.2)
    assert barrier.complete()


def test_a_silent_robot_costs_one_deadline_then_fails() -> None:
    barrier = StepBarrier(deadline=1.0, failure_timeout=3.0)
    barrier.open(0, ["robot_0", "robot_1"], now=0.0)
    barrier.command("robot_0", 0.1)
    barrier.report("robot_0", 0, 0.1)
    assert not barrier.expired(0.5) and barrier.expired(1.0)
    assert barrier.mark_late(1.0) == ["robot_1"]
    barrier.open(1, ["robot_0", "robot_1"], now=1.0)
    barrier.command("robot_0", 1.1)
    barrier.report("robot_0", 1, 1.1)
    assert barrier.complete()  # the suspect is no longer waited for
    assert barrier.failed(2.0) == [] and barrier.failed(3.5) == ["robot_1"]


def test_a_late_robot_that_answers_again_is_waited_for_again() -> None:
    barrier = StepBarrier(deadline=1.0, failure_timeout=3.0)
    barrier.open(0, ["robot_0"], now=0.0)
    barrier.mark_late(1.0)
    barrier.open(1, ["robot_0"], now=1.0)
    barrier.command("robot_0", 1.2)
    assert barrier.report("robot_0", 1, 1.2)
    assert barrier.suspects == []
    barrier.open(2, ["robot_0"], now=1.3)
    assert barrier.waiting_for() == ["robot_0"]


def test_a_repeated_answer_counts_once() -> None:
    """A robot answers a resent step again; the world must not take (or record) it twice."""
    barrier = StepBarrier(deadline=1.0, failure_timeout=3.0)
    barrier.open(5, ["robot_0", "robot_1"], now=0.0)
    assert barrier.command("robot_0", 0.1)
    assert barrier.report("robot_0", 5, 0.1)
    assert not barrier.command("robot_0", 1.1)
    assert not barrier.report("robot_0", 5, 1.1)
    assert barrier.waiting_for() == ["robot_1"]
    barrier.open(6, ["robot_0", "robot_1"], now=2.0)
    assert barrier.command("robot_0", 2.1)  # a new step: a new answer


def test_awaits_and_reported_follow_the_open_step():
    barrier = StepBarrier(deadline=1.0, failure_timeout=5.0)
    barrier.open(100, ["robot_0"], 0.0)
    assert barrier.awaits("robot_0") and not barrier.awaits("robot_9")
    assert not barrier.reported("robot_0")
    assert not barrier.report("robot_0", 99, 0.1)  # an older step's report does not count
    assert not barrier.reported("robot_0")
    assert barrier.report("robot_0", 100, 0.2)
    assert barrier.reported("robot_0") and not barrier.answered("robot_0")
    barrier.command("robot_0", 0.3)
    assert barrier.answered("robot_0")
    barrier.forget("robot_0")
    assert not barrier.awaits("robot_0")


@pytest.mark.parametrize("seed", range(5))
def test_complete_is_every_robot_answered_or_suspect_whatever_the_order_of_events(seed):
    """complete() keeps a count of the robots still owed; checked against its definition (all
    of the open step's robots answered both ways, or suspect) after every event of random
    steps: commands and reports (some stale, some repeated) in any order, deadlines that make
    suspects, suspects answering again, robots forgotten."""
    rng = np.random.default_rng(seed)
    robots = [f"robot_{i}" for i in range(6)]
    barrier = StepBarrier(deadline=1.0, failure_timeout=100.0)
    answered: dict[str, set[str]] = {}

    def defined() -> bool:
        suspects = set(barrier.suspects)
        return all(answered[r] == {"command", "report"} or r in suspects for r in answered)

    for stamp in range(1, 61):
        now = float(stamp)
        waiting = [r for r in robots if rng.random() < 0.9]
        barrier.open(stamp, waiting, now)
        answered = {r: set() for r in waiting}
        assert barrier.complete() == defined()
        for _ in range(int(rng.integers(0, 16))):
            robot = robots[int(rng.integers(len(robots)))]
            event = rng.random()
            if event < 0.4:
                barrier.command(robot, now)
                if robot in answered:
                    answered[robot].add("command")
            elif event < 0.8:
                stale = rng.random() < 0.2
                if barrier.report(robot, stamp - 1 if stale else stamp, now):
                    answered[robot].add("report")
            elif event < 0.9:
                barrier.mark_late(now)
            else:
                barrier.forget(robot)
                answered.pop(robot, None)
            assert barrier.complete() == defined()
            assert barrier.waiting_for() == sorted(
                r for r in answered
                if answered[r] != {"command", "report"} and r not in barrier.suspects)


def test_step_timing_leaves_out_the_warm_up_and_times_integration_to_integration() -> None:
    timing = StepTiming()
    assert timing.summary() == {}
    began = 0.0
    # Five warm-up steps of 1 s, then steps of 0.1 s, each with 0.02 s of the world's own work.
    for gap in [1.0] * (StepTiming.WARM_UP + 1) + [0.1] * 10:
        began += gap
        timing.step(began, began + 0.02)
    summary = timing.summary()
    assert summary["steps_timed"] == 10
    assert summary["step_wall_median_ms"] == pytest.approx(100.0)
    assert summary["step_wall_max_ms"] == pytest.approx(100.0)
    assert summary["world_step_median_ms"] == pytest.approx(20.0)
    assert summary["timed_to_monotonic"] == pytest.approx(began)
    assert summary["timed_from_monotonic"] == pytest.approx(began - 10 * 0.1, abs=1e-3)
