"""Choosing who fails, and the fault schedule (pure; no processes)."""

from __future__ import annotations

import numpy as np
from shapely.geometry import box

from swarm_cli.faults import interior_robots, robots_near_neighbours
from swarm_cli.schedule import FaultSchedule

ROOM = box(-20, 0, 20, 20)


def _patch(rows: int = 7, columns: int = 9) -> np.ndarray:
    return np.array([(c + 0.5 * (r % 2), np.sqrt(3) / 2 * (r + 1)) for r in range(rows)
                     for c in range(columns)], dtype=float)


def test_interior_robots_are_deep_and_apart() -> None:
    xy = _patch()
    names = [f"robot_{i}" for i in range(len(xy))]
    chosen = interior_robots(xy, names, 3, 1.0, ROOM, np.random.default_rng(0))
    assert len(chosen) == 3
    picked = xy[[names.index(n) for n in chosen]]
    gaps = [np.hypot(*(picked[i] - picked[j])) for i in range(3) for j in range(i + 1, 3)]
    assert min(gaps) > 2.0
    # Each has a full ring of six neighbours: its removal leaves an enclosed hole.
    for point in picked:
        ring = np.sum(np.abs(np.hypot(*(xy - point).T) - 1.0) < 0.05)
        assert ring == 6
    assert interior_robots(xy, names, 3, 1.0, ROOM, np.random.default_rng(0)) == chosen


def test_a_small_swarm_still_loses_as_many_robots_as_asked() -> None:
    # 3 x 4 robots: no two robots are both deep and more than 2 d_u apart, yet 3 are asked.
    xy = _patch(3, 4)
    names = [f"robot_{i}" for i in range(len(xy))]
    chosen = interior_robots(xy, names, 3, 1.0, ROOM, np.random.default_rng(0))
    assert len(chosen) == 3 and len(set(chosen)) == 3
    assert len(interior_robots(xy, names, 20, 1.0, ROOM, np.random.default_rng(0))) == len(xy)


def test_new_robots_share() -> None:
    xy = np.vstack((_patch(3, 4), [[10.0, 10.0]]))
    names = [f"robot_{i}" for i in range(len(xy))]
    assert robots_near_neighbours(xy, names, ["robot_5"], 1.0) == 1.0
    assert robots_near_neighbours(xy, names, ["robot_5", names[-1]], 1.0) == 0.5


def test_schedule_fails_once_converged_then_replaces_once_repaired() -> None:
    calls: list[tuple[str, int]] = []
    schedule = FaultSchedule(5, 5, max_time=600.0, kill=lambda n: calls.append(("kill", n)),
                             spawn=lambda n: calls.append(("spawn", n)), settle=10.0)

    def status(t: float, within5: float, holes: int, joined: int = 100, alive: int = 100):
        schedule.update({"phase": "running", "sim_time": str(t), "within5": str(within5),
                         "holes": str(holes), "robots_joined": str(joined),
                         "robots_alive": str(alive)})

    for t in range(0, 50, 2):
        status(t, 0.5 if t < 30 else 0.97, 1)
    assert calls == [("kill", 5)] and schedule.failed_at == 40.0
    assert schedule.holes_before == 1
    for t in range(50, 80, 2):
        status(t, 0.9, 5 if t < 64 else 1, alive=95)
    assert calls[-1] == ("spawn", 5) and schedule.phase == "replaced"
    status(80, 0.97, 1, joined=95, alive=100)
    status(100, 0.97, 1, joined=95, alive=100)
    assert schedule.active  # the new robots have not all joined yet
    for t in range(102, 130, 2):
        status(t, 0.97, 1, joined=100, alive=100)
    assert not schedule.active


def test_schedule_waits_for_the_world_to_remove_the_failed_robots() -> None:
    """Holes cannot be repaired before they exist: a slow kill must not start the repair clock."""
    calls: list[tuple[str, int]] = []
    schedule = FaultSchedule(3, 3, max_time=400.0, kill=lambda n: calls.append(("kill", n)),
                             spawn=lambda n: calls.append(("spawn", n)), settle=10.0,
                             fail_at=10.0)

    def status(t: float, holes: int, alive: int) -> None:
        schedule.update({"phase": "running", "sim_time": str(t), "within5": "0.9",
                         "holes": str(holes), "robots_joined": str(alive),
                         "robots_alive": str(alive)})

    status(10.0, 0, 16)
    assert calls == [("kill", 3)]
    for t in range(11, 40):  # the doomed processes still answer: no hole, yet nothing to repair
        status(t, 0, 16)
    assert calls == [("kill", 3)] and not schedule.removed
    status(40, 2, 14)  # one still there
    assert not schedule.removed
    for t in range(41, 60):
        status(t, 2 if t < 45 else 0, 13)
    assert schedule.removed and calls == [("kill", 3), ("spawn", 3)]
    assert schedule.replaced_at == 55.0  # holes back to 0 at 45 s, held for 10 s


def test_schedule_at_fixed_times_and_without_faults() -> None:
    calls: list[str] = []
    schedule = FaultSchedule(2, 0, 100.0, kill=lambda n: calls.append("kill"),
                             spawn=lambda n: calls.append("spawn"), fail_at=20.0)
    schedule.update({"phase": "running", "sim_time": "19.9", "within5": "1", "holes": "0"})
    assert calls == []
    schedule.update({"phase": "running", "sim_time": "20.0", "within5": "0", "holes": "0"})
    assert calls == ["kill"]
    for t in range(20, 60):
        schedule.update({"phase": "running", "sim_time": str(t), "within5": "0", "holes": "0"})
    assert not schedule.active and calls == ["kill"]
    assert not FaultSchedule(0, 0, 100.0, kill=print, spawn=print).active
