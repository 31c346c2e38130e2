"""When a run may stop as converged: the lattice reached and the swarm still, both for a while.

Converged is issue 3's first target and its holes target together: at least a share of the
robots within d_u +- 5%, and no more holes than allowed (none, by default). A swarm with a hole
has not finished what the paper promises, and stopping it would end the repair.

Pure bookkeeping over the world's metric updates (ROS-free): the world node feeds it every
metrics update and asks it before each step; ``scripts/study/stop_rule.py`` feeds it headless
runs to compare settings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_world.core.metrics import still_share


@dataclass(frozen=True)
class StopRule:
    """The converged stop's settings.

    Attributes:
        converged_share: the swarm is converged while at least this share of its robots is
            within d_u +- 5% (``metrics.within_share``) ...
        converged_holes: ... and it has at most this many holes (``metrics.find_holes``);
            negative: any number.
        settle_time: converged and still must both have held this long, sim seconds.
        still_distance: a robot that moved less than this between two updates is still,
            metres.
        still_share: the swarm is still when at least this share of its robots is.
    """

    converged_share: float
    converged_holes: int
    settle_time: float
    still_distance: float
    still_share: float

    @classmethod
    def from_world(cls, parameters: Mapping[str, Any], spacing: float) -> StopRule:
        """The rule the world node's parameters give (``world.yaml``'s names, its
        ``still_distance`` in d_u); ``spacing`` is d_u, metres."""
        return cls(float(parameters["converged_share"]), int(parameters["converged_holes"]),
                   float(parameters["settle_time"]),
                   float(parameters["still_distance"]) * spacing,
                   float(parameters["still_share"]))


def _held_since(since: float | None, holds: bool, now: float) -> float | None:
    """When a condition that holds now started to hold: ``since`` if it held already."""
    if not holds:
        return None
    return now if since is None else since


class ConvergenceClock:
    """Since when the swarm has been converged, and since when still.

    Attributes:
        converged_since: sim time, seconds, from which every update was converged; None when
            the last one was not.
        still_since: the same for still; a change in the number of robots (a failure, a
            spawn) gives no comparison and leaves it as it was.
    """

    def __init__(self, rule: StopRule) -> None:
        self.rule = rule
        self.converged_since: float | None = None
        self.still_since: float | None = None
        self._last_xy: np.ndarray | None = None

    def update(self, now: float, within5: float, holes: int, xy: np.ndarray) -> None:
        """One metrics update.

        Args:
            now: sim time, seconds.
            within5: share of robots within d_u +- 5% now.
            holes: number of holes now.
            xy: (n, 2) true robot positions now, metres, world frame, in a fixed order.
        """
        rule = self.rule
        converged = within5 >= rule.converged_share and (
            rule.converged_holes < 0 or holes <= rule.converged_holes)
        self.converged_since = _held_since(self.converged_since, converged, now)
        xy = np.array(xy, dtype=float).reshape(-1, 2)
        if self._last_xy is not None and self._last_xy.shape == xy.shape:
            still = still_share(self._last_xy, xy, rule.still_distance) >= rule.still_share
            self.still_since = _held_since(self.still_since, still, now)
        self._last_xy = xy

    def held_for(self, now: float) -> tuple[float, float]:
        """How long converged and still have each held at sim time ``now``, seconds; -1 for
        one that does not hold (what the world reports on ``/diagnostics``)."""
        return tuple(-1.0 if since is None else now - since
                     for since in (self.converged_since, self.still_since))

    def settled(self, now: float) -> bool:
        """Whether converged and still have both held for ``settle_time`` at sim time ``now``."""
        settle = self.rule.settle_time
        return (self.converged_since is not None and self.still_since is not None
                and now - self.converged_since >= settle and now - self.still_since >= settle)


def finish_reason(clock: ConvergenceClock, now: float, max_time: float, robots: int,
                  stop_when_converged: bool) -> str:
    """Why a run ends after the step that reached sim time ``now``, seconds: "max_time", "no
    robots left" or "converged" (if ``stop_when_converged``), in that order; "" if it goes on.
    Asked before the metrics update of that step, as the world node asks it."""
    if now >= max_time - 1e-9:
        return "max_time"
    if robots == 0:
        return "no robots left"
    if stop_when_converged and clock.settled(now):
        return "converged"
    return ""
