"""The converged stop's bookkeeping (swarm_world.core.stopping), without ROS."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_world.core.stopping import ConvergenceClock, StopRule, finish_reason

RULE = StopRule(converged_share=0.95, converged_holes=0, settle_time=10.0, still_distance=0.05,
                still_share=0.95)


def grid(count: int = 20) -> np.ndarray:
    return np.column_stack((np.arange(count, dtype=float), np.zeros(count)))


def feed(clock: ConvergenceClock, times, within5, positions, holes=None) -> None:
    holes = [0] * len(times) if holes is None else holes
    for now, share, count, xy in zip(times, within5, holes, positions):
        clock.update(now, share, count, xy)


def test_converged_and_still_for_the_settle_time_is_settled_and_not_before() -> None:
    clock = ConvergenceClock(RULE)
    xy = grid()
    feed(clock, range(0, 11), [0.96] * 11, [xy] * 11)
    # Still is first judged at t = 1 (t = 0 has nothing to compare with).
    assert clock.converged_since == 0 and clock.still_since == 1
    assert not clock.settled(10.0)
    clock.update(11.0, 0.96, 0, xy)
    assert clock.settled(11.0)


def test_a_moment_below_the_share_starts_the_wait_again() -> None:
    clock = ConvergenceClock(RULE)
    xy = grid()
    feed(clock, range(0, 8), [0.96] * 8, [xy] * 8)
    clock.update(8.0, 0.90, 0, xy)
    assert clock.converged_since is None
    feed(clock, range(9, 20), [0.96] * 11, [xy] * 11)
    assert clock.converged_since == 9
    assert not clock.settled(18.0) and clock.settled(19.0)


def test_still_allows_the_share_of_robots_it_is_told_to() -> None:
    # One robot in 20 making a correction larger than the limit each second: with share 0.95
    # the swarm is still, with share 1.0 (the old test) it never is.
    xy = grid()
    moved = [xy.copy() for _ in range(15)]
    for k, snapshot in enumerate(moved):
        snapshot[k % 20, 1] = 0.1 * (k % 2)
    loose, strict = ConvergenceClock(RULE), ConvergenceClock(
        StopRule(0.95, 0, 10.0, 0.05, 1.0))
    feed(loose, range(15), [1.0] * 15, moved)
    feed(strict, range(15), [1.0] * 15, moved)
    assert loose.settled(14.0)
    assert strict.still_since is None and not strict.settled(14.0)


def test_moves_at_the_limit_are_not_still() -> None:
    clock = ConvergenceClock(StopRule(0.95, 0, 0.0, 0.05, 1.0))
    clock.update(0.0, 1.0, 0, grid(2))
    clock.update(1.0, 1.0, 0, grid(2) + [0.05, 0.0])  # "less than" the limit: not still
    assert clock.still_since is None and not clock.settled(1.0)
    clock.update(2.0, 1.0, 0, grid(2) + [0.09, 0.0])
    assert clock.still_since == 2.0 and clock.settled(2.0)


def test_a_change_in_the_robot_count_keeps_the_stillness_it_had() -> None:
    clock = ConvergenceClock(RULE)
    feed(clock, range(5), [1.0] * 5, [grid(20)] * 5)
    clock.update(5.0, 1.0, 0, grid(19))  # a robot failed: nothing to compare with
    assert clock.still_since == 1
    clock.update(6.0, 1.0, 0, grid(19) + [1.0, 0.0])  # all 19 moved a metre
    assert clock.still_since is None


@pytest.mark.parametrize("within5", [0.0, 0.94999])
def test_never_converged_never_settles(within5: float) -> None:
    clock = ConvergenceClock(RULE)
    feed(clock, range(100), [within5] * 100, [grid()] * 100)
    assert clock.still_since == 1 and not clock.settled(99.0)


def test_a_hole_is_not_converged_unless_holes_are_allowed() -> None:
    xy = grid()
    strict = ConvergenceClock(RULE)
    feed(strict, range(30), [1.0] * 30, [xy] * 30, holes=[1] * 30)
    assert strict.converged_since is None and not strict.settled(29.0)
    strict.update(30.0, 1.0, 0, xy)  # repaired: converged from now
    assert strict.converged_since == 30.0
    any_holes = ConvergenceClock(StopRule(0.95, -1, 10.0, 0.05, 0.95))
    feed(any_holes, range(30), [1.0] * 30, [xy] * 30, holes=[3] * 30)
    assert any_holes.settled(29.0)
    two = ConvergenceClock(StopRule(0.95, 2, 10.0, 0.05, 0.95))
    feed(two, range(3), [1.0] * 3, [xy] * 3, holes=[2, 2, 3])
    assert two.converged_since is None


def test_held_for_is_how_long_each_has_held_and_minus_one_when_it_does_not() -> None:
    clock = ConvergenceClock(RULE)
    feed(clock, range(0, 6), [0.5, 0.5, 0.96, 0.96, 0.96, 0.96], [grid()] * 6)
    assert clock.held_for(5.0) == (3.0, 4.0)
    clock.update(6.0, 0.5, 0, grid() + [1.0, 0.0])
    assert clock.held_for(6.0) == (-1.0, -1.0)


def test_the_rule_from_the_worlds_parameters_takes_still_distance_in_d_u() -> None:
    parameters = {"converged_share": 0.9, "converged_holes": 1, "settle_time": 5,
                  "still_distance": 0.05, "still_share": 0.8, "max_time": 300.0}
    assert StopRule.from_world(parameters, spacing=2.0) == StopRule(0.9, 1, 5.0, 0.1, 0.8)


def test_the_time_limit_comes_first_then_an_empty_world_then_converged() -> None:
    clock = ConvergenceClock(StopRule(0.95, 0, 1.0, 0.05, 0.95))
    for now in (0.0, 1.0, 2.0):
        clock.update(now, 1.0, 0, np.zeros((3, 2)))
    assert clock.settled(2.0)
    assert finish_reason(clock, 2.0, 2.0, 0, True) == "max_time"
    assert finish_reason(clock, 2.0, 300.0, 0, True) == "no robots left"
    assert finish_reason(clock, 2.0, 300.0, 3, True) == "converged"
    assert finish_reason(clock, 2.0, 300.0, 3, False) == ""
    assert finish_reason(ConvergenceClock(clock.rule), 2.0, 300.0, 3, True) == ""
