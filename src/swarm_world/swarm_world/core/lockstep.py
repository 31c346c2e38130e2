"""The lockstep barrier: when may the world take its next step?

In lockstep the world advances once every live robot has answered the current step (a command
on ``cmd_vel`` and a report on ``neighbours`` stamped with the step's time), or once a deadline
passes. A robot that missed a deadline becomes *suspect*: the world stops waiting for it (so a
dead robot costs one deadline, not one per step) but keeps sending it readings and taking its
answers; an answer to a current step clears the suspicion. A robot silent for ``failure_timeout``
seconds is reported failed. Times are wall-clock seconds from a monotonic clock; step stamps are
integer nanoseconds of sim time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class _Answer:
    command: bool = False
    report: bool = False


@dataclass
class StepBarrier:
    """Tracks who answered the open step.

    Attributes:
        deadline: wall seconds to wait for all answers to one step.
        failure_timeout: wall seconds of silence after which a suspect robot has failed.
    """

    deadline: float = 2.0
    failure_timeout: float = 5.0
    stamp_ns: int = -1
    opened_at: float = 0.0
    _answers: dict[str, _Answer] = field(default_factory=dict)
    _suspects: dict[str, float] = field(default_factory=dict)  # robot -> when it went silent
    _heard: dict[str, float] = field(default_factory=dict)  # robot -> last answer time
    # Robots of the open step that still owe an answer and are not suspects: complete() is
    # asked after every report, and scanning every robot each time was O(N^2) a step.
    _owed: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        if self.deadline <= 0 or self.failure_timeout <= 0:
            raise ValueError("deadline and failure_timeout must be > 0 s")
        self._step_deadline = self.deadline

    def open(self, stamp_ns: int, robots: list[str], now: float,
             deadline: float | None = None) -> None:
        """Start waiting for ``robots`` to answer the step stamped ``stamp_ns``.

        ``deadline`` overrides the usual one for this step (the first step waits longer: a
        robot's side of the connection may still be settling when the world's side is ready).
        """
        self.stamp_ns = stamp_ns
        self.opened_at = now
        self._step_deadline = self.deadline if deadline is None else deadline
        self._answers = {robot: _Answer() for robot in robots}
        self._owed = {robot for robot in robots if robot not in self._suspects}
        for robot in robots:
            self._heard.setdefault(robot, now)

    def forget(self, robot: str) -> None:
        """Stop tracking a robot (it failed or was removed)."""
        self._answers.pop(robot, None)
        self._suspects.pop(robot, None)
        self._heard.pop(robot, None)
        self._owed.discard(robot)

    def command(self, robot: str, now: float) -> bool:
        """A command arrived from ``robot``; False if it repeats one it sent for the open step
        (a robot answers a resent step again)."""
        self._heard[robot] = now
        answer = self._answers.get(robot)
        if answer is None:
            return True
        repeat = answer.command
        answer.command = True
        if answer.report:
            self._owed.discard(robot)
        return not repeat

    def report(self, robot: str, stamp_ns: int, now: float) -> bool:
        """A neighbours report arrived; True if it answers the open step (the first time)."""
        self._heard[robot] = now
        answer = self._answers.get(robot)
        if answer is None or stamp_ns != self.stamp_ns or answer.report:
            return False
        answer.report = True
        self._suspects.pop(robot, None)
        if answer.command:
            self._owed.discard(robot)
        else:
            self._owed.add(robot)  # a suspect no more: its command is waited for again
        return True

    def awaits(self, robot: str) -> bool:
        """True if ``robot`` is one the open step waits for (joined, not forgotten)."""
        return robot in self._answers

    def reported(self, robot: str) -> bool:
        """True if ``robot``'s report for the open step is in."""
        answer = self._answers.get(robot)
        return answer is not None and answer.report

    def answered(self, robot: str) -> bool:
        answer = self._answers.get(robot)
        return answer is not None and answer.command and answer.report

    def waiting_for(self) -> list[str]:
        """Robots the barrier still waits for (suspects are not waited for)."""
        return sorted(self._owed)

    def complete(self) -> bool:
        """Every robot of the open step answered (a command and a report) or is a suspect."""
        return not self._owed

    def expired(self, now: float) -> bool:
        return now - self.opened_at >= self._step_deadline

    def mark_late(self, now: float) -> list[str]:
        """At the deadline: the robots that did not answer become suspects; returns them."""
        late = self.waiting_for()
        for robot in late:
            self._suspects[robot] = self._heard.get(robot, now)
            self._owed.discard(robot)
        return late

    def failed(self, now: float) -> list[str]:
        """Suspects silent for longer than ``failure_timeout``."""
        return sorted(r for r in self._suspects
                      if now - self._heard.get(r, now) >= self.failure_timeout)

    @property
    def suspects(self) -> list[str]:
        return sorted(self._suspects)


class StepTiming:
    """Wall time of every step (from one integration to the next: the world's own work plus
    the wait for the robots) and of the world's own part of it (integrate, sense, encode,
    publish, record), for benchmarks (``scripts/swarm bench``); the first steps are left out
    (the first waits for every robot's first answer)."""

    WARM_UP = 5

    def __init__(self) -> None:
        self.walls: list[float] = []
        self.own: list[float] = []
        self._last: float | None = None
        self._first_timed = 0.0

    def step(self, began: float, ended: float) -> None:
        if self._last is not None:
            self.walls.append(began - self._last)
            if len(self.walls) == self.WARM_UP + 1:
                self._first_timed = self._last
        self._last = began
        self.own.append(ended - began)

    def summary(self) -> dict[str, float]:
        walls = np.asarray(self.walls[self.WARM_UP:])
        own = np.asarray(self.own[self.WARM_UP:])
        if walls.size < 2:
            return {}
        return {"steps_timed": int(walls.size),
                "step_wall_median_ms": round(1e3 * float(np.median(walls)), 3),
                "step_wall_p95_ms": round(1e3 * float(np.percentile(walls, 95)), 3),
                "step_wall_max_ms": round(1e3 * float(walls.max()), 3),
                "world_step_median_ms": round(1e3 * float(np.median(own)), 3),
                # The machine's monotonic clock (the same in every process), s: a benchmark
                # takes CPU figures of the processes over the stepping only.
                "timed_from_monotonic": round(self._first_timed, 3),
                "timed_to_monotonic": round(self._last, 3)}
