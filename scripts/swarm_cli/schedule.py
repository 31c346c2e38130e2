"""The fault schedule of a run: fail some robots, wait for repair, add new ones, wait again.

A small state machine fed with the world's status (``/diagnostics`` key/values) and driving two
actions given by the orchestrator: ``kill(count)`` and ``spawn(count)``. Times are sim seconds.

* fail once converged (within d_u +-5% at or above ``converged_share`` for ``settle`` s), or at
  ``fail_at``; as a fallback at half the run's time limit;
* replace once repaired (holes back to their count before the failure, for ``settle`` s, counted
  only once the world reports the failed robots gone), or at ``replace_at``; as a fallback 30% of
  the time limit after the failure;
* done once re-converged after the replacement (or with nothing left to do).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class FaultSchedule:
    """When to fail and to replace robots; call :meth:`update` with every status."""

    fail: int
    replace: int
    max_time: float
    kill: Callable[[int], None]
    spawn: Callable[[int], None]
    fail_at: float | None = None
    replace_at: float | None = None
    converged_share: float = 0.95
    settle: float = 10.0
    phase: str = "waiting"  # waiting, failed, replaced, done
    failed_at: float | None = None
    replaced_at: float | None = None
    holes_before: int | None = None
    alive_before: int | None = None
    removed: bool = False  # the world's robot count has dropped by ``fail`` since the failure
    _since: float | None = None
    log: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.fail < 0 or self.replace < 0:
            raise ValueError("fail and replace must be >= 0")
        if not self.fail and not self.replace:
            self.phase = "done"

    @property
    def active(self) -> bool:
        return self.phase != "done"

    def _held(self, condition: bool, now: float) -> bool:
        """``condition`` true for at least ``settle`` s of sim time."""
        if not condition:
            self._since = None
            return False
        if self._since is None:
            self._since = now
        return now - self._since >= self.settle

    def update(self, status: dict[str, str]) -> None:
        if status.get("phase") != "running" or not self.active:
            return
        now = float(status.get("sim_time", 0.0))
        within5 = float(status.get("within5", 0.0))
        holes = int(float(status.get("holes", 0)))
        alive = int(float(status.get("robots_alive", 0)))
        if self.phase == "waiting":
            converged = self._held(within5 >= self.converged_share, now)
            due = self.fail_at is not None and now >= self.fail_at
            if due or (self.fail_at is None and (converged or now >= 0.5 * self.max_time)):
                self.holes_before = holes
                self.alive_before = alive if "robots_alive" in status else None
                self.failed_at = now
                self._since = None
                self.phase = "failed"
                self.log.append(f"t = {now:.1f} s: failing {self.fail} robots "
                                f"(holes before: {holes})")
                if self.fail:
                    self.kill(self.fail)
        elif self.phase == "failed":
            assert self.failed_at is not None
            # Until the world has removed them, the doomed robots still fill their sites: the
            # holes they leave are not there yet, so "no more holes than before" means nothing.
            if not self.removed and (self.alive_before is None
                                     or alive <= self.alive_before - self.fail):
                self.removed = True
            repaired = self._held(self.removed and holes <= (self.holes_before or 0), now)
            due = self.replace_at is not None and now >= self.replace_at
            late = now >= self.failed_at + 0.3 * self.max_time
            if due or (self.replace_at is None and (repaired or late)):
                self.replaced_at = now
                self._since = None
                self.phase = "replaced"
                self.log.append(f"t = {now:.1f} s: {'repaired' if repaired else 'time'}; "
                                f"adding {self.replace} robots")
                if self.replace:
                    self.spawn(self.replace)
                else:
                    self.phase = "done"
        elif self.phase == "replaced":
            joined = int(float(status.get("robots_joined", 0)))
            settled = joined >= alive and holes <= (self.holes_before or 0) and \
                within5 >= self.converged_share
            if self._held(settled, now):
                self.phase = "done"
                self.log.append(f"t = {now:.1f} s: re-converged with {alive} robots")
