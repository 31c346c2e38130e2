"""The robot's silence deadline (core/watchdog.py): the floor for a fast world, a few steps for
a slow one, and little learned from one long silence."""

import pytest

from swarm_robot.core.watchdog import SilenceDeadline


def feed(deadline: SilenceDeadline, start: float, step: float, steps: int) -> float:
    """Two readings per step (border, detections), ``step`` s apart; the last deadline."""
    now, last = start, deadline.deadline
    for _ in range(steps):
        now += step
        deadline.heard(now)
        last = deadline.heard(now + 0.001)
    return last


def test_a_fast_world_keeps_the_configured_deadline():
    deadline = SilenceDeadline(0.8)
    assert feed(deadline, 0.0, 0.2, 100) == 0.8


def test_a_slow_world_raises_it_to_a_few_steps():
    deadline = SilenceDeadline(0.8)
    assert 20.0 < feed(deadline, 0.0, 7.0, 10) <= 21.0  # 3 x 7 s, less one reading's decay


def test_it_doubles_at_most_per_reading():
    deadline = SilenceDeadline(0.8)
    deadline.heard(0.0)
    assert deadline.heard(100.0) == pytest.approx(1.6)


def test_a_slow_spell_is_forgotten():
    deadline = SilenceDeadline(0.8)
    feed(deadline, 0.0, 2.0, 20)
    assert deadline.deadline > 5.0
    assert feed(deadline, 100.0, 0.05, 200) == 0.8


def test_one_long_silence_teaches_little():
    deadline = SilenceDeadline(0.8)
    feed(deadline, 0.0, 0.1, 50)
    deadline.heard(30.0)  # a cut link restored after 30 s
    assert deadline.deadline == pytest.approx(1.6)


@pytest.mark.parametrize("args", [(0.0,), (0.8, 0.0), (0.8, 3.0, 1.5), (0.8, 3.0, 0.0)])
def test_bad_settings_are_refused(args):
    with pytest.raises(ValueError):
        SilenceDeadline(*args)


def test_the_silence_passes_the_deadline_only_once_it_is_long_enough():
    deadline = SilenceDeadline(0.8)
    assert not deadline.passed(100.0)  # nothing heard yet: nothing to guard
    feed(deadline, 0.0, 2.0, 10)  # a slow world: deadline ~6 s
    last = 20.001
    assert deadline.silence(last + 0.8) == pytest.approx(0.8)
    assert not deadline.passed(last + 0.8)  # the timer's first tick: a slow step, not death
    assert deadline.passed(last + deadline.deadline)
