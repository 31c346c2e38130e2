"""Warnings at most once a period per key (per robot, per topic), counting what was held back.

rclpy's ``throttle_duration_sec`` throttles one call site for every robot at once: a flood from
one robot would hide the first fault of another. This keys the limit.
"""

from __future__ import annotations


class RateLimit:
    """Lets one event per ``period`` seconds through for each key.

    Attributes:
        period: seconds between two events let through for one key.
    """

    def __init__(self, period: float = 1.0) -> None:
        if period <= 0:
            raise ValueError(f"period must be > 0 s, got {period}")
        self.period = period
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def allow(self, key: str, now: float) -> int | None:
        """None if an event of ``key`` at ``now`` (seconds) is to be held back; otherwise how
        many were held back since the last one let through."""
        last = self._last.get(key)
        if last is not None and now - last < self.period:
            self._held[key] = self._held.get(key, 0) + 1
            return None
        self._last[key] = now
        return self._held.pop(key, 0)
