"""When a robot should take the world's silence for its death: a deadline that follows the pace.

A lockstep world is silent between steps for as long as a step takes: ~0.05 s for a few robots,
~0.2 s for 120 processes, several seconds for a packed swarm of 1 000. A fixed deadline short
enough to stop a robot soon after the world dies (0.8 s) would stop every robot of a slow swarm
on every step, and log it, which slows the swarm further. So the deadline is the configured one,
or a few times the longest recent gap between readings, whichever is longer. It at most
doubles per reading, so that one long silence (a cut link, restored) teaches it little.
"""

from __future__ import annotations


class SilenceDeadline:
    """The silence after which the world counts as gone, wall s, updated on every reading."""

    def __init__(self, floor: float, factor: float = 3.0, decay: float = 0.98) -> None:
        """
        Args:
            floor: the shortest deadline, s (the robot's ``watchdog_timeout``); > 0.
            factor: the deadline is at least this many times the longest recent gap.
            decay: per reading, the longest gap remembered shrinks by this factor, so that a
                slow spell is forgotten (at 0.98, ~80 steps of two readings each halve it).
        """
        if floor <= 0 or factor <= 0 or not 0 < decay <= 1:
            raise ValueError(f"need floor > 0, factor > 0, 0 < decay <= 1; got {floor}, "
                             f"{factor}, {decay}")
        self.floor = floor
        self.factor = factor
        self.decay = decay
        self._last: float | None = None  # monotonic s of the last reading
        self._longest_gap = 0.0  # s, decaying
        self.deadline = floor  # s

    def heard(self, now: float) -> float:
        """A reading arrived at ``now`` (monotonic s): the deadline from now on, s."""
        if self._last is not None:
            gap = min(now - self._last, 2.0 * self.deadline / self.factor)
            self._longest_gap = max(gap, self._longest_gap * self.decay)
        self._last = now
        self.deadline = max(self.floor, self.factor * self._longest_gap)
        return self.deadline

    def silence(self, now: float) -> float:
        """How long nothing has been heard at ``now`` (monotonic s), s; 0 before any reading."""
        return 0.0 if self._last is None else now - self._last

    def passed(self, now: float) -> bool:
        """Whether the silence at ``now`` (monotonic s) has reached the deadline."""
        return self._last is not None and self.silence(now) >= self.deadline
