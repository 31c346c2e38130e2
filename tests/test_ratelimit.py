"""Warnings at most once a second per key, with a count of what was held back."""

from __future__ import annotations

import pytest

from swarm_msgs_py.ratelimit import RateLimit


def test_one_event_per_period_and_key() -> None:
    limit = RateLimit(1.0)
    passed = [t for t in (i * 0.001 for i in range(5000)) if limit.allow("robot_0", t) is not None]
    assert len(passed) == 5  # 5 s of a 1 kHz flood: one warning a second
    assert limit.allow("robot_1", 4.999) == 0  # another robot is not held back by robot_0
    assert limit.allow("robot_0", 6.0) == 999  # what was held back since the last one


def test_period_must_be_positive() -> None:
    with pytest.raises(ValueError):
        RateLimit(0.0)
