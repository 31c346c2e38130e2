"""From a run's bag to its ``summary.json`` and its pictures; all metrics from ground truth.

The metrics are ``swarm_world.core.metrics`` (the same code the world uses live), applied to
the recorded ground truth: the final configuration, and the smallest pairwise distance over every
recorded step.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from swarm_cli import bagread  # noqa: E402
from swarm_world.core import metrics  # noqa: E402
from swarm_world.core.scenario import Scenario  # noqa: E402


def run_metrics(bag: Path, scenario: Scenario, series_every: int = 50) -> dict:
    """Final metrics, the run's smallest distance, and a coarse time series."""
    du = scenario.spacing
    smallest = math.inf
    closest_contact = 0
    series = []
    last = None
    for index, frame in enumerate(bagread.frames(bag)):
        last = frame
        if frame.xy.shape[0] >= 2:
            pairs = cKDTree(frame.xy).query_pairs(2.0 * scenario.body.radius)
            closest_contact += len(pairs)
            smallest = min(smallest, metrics.min_pairwise_distance(frame.xy))
        if index % series_every == 0:
            series.append({"t": round(frame.stamp_ns * 1e-9, 3), "robots": len(frame.names),
                           "within5": round(metrics.within_share(frame.xy, du, 0.05), 4),
                           "within1": round(metrics.within_share(frame.xy, du, 0.01), 4)})
    if last is None:
        raise ValueError(f"{bag}: no ground truth recorded")
    final = metrics.compute_metrics(last.xy, du, scenario.sensing.radius, scenario.free_space,
                                    scenario.body.radius)
    final["min_distance_run"] = smallest / du if math.isfinite(smallest) else None
    final["overlapping_pairs_run"] = closest_contact
    final["time"] = round(last.stamp_ns * 1e-9, 3)
    final["steps"] = int(round(last.stamp_ns * 1e-9 / scenario.dt))
    return {"final": final, "series": series, "final_frame": last}


def plot_configuration(path: Path, scenario: Scenario, xy: np.ndarray, title: str,
                       ax: plt.Axes | None = None) -> None:
    """The swarm over its free space: bonds within d_u +-5% green, shorter red, longer blue."""
    du = scenario.spacing
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(8, 6.5))
    for index, ring in enumerate(scenario.border_rings()):
        ax.fill(ring[:, 0], ring[:, 1], color="0.85" if index else "none", zorder=0)
        ax.plot(ring[:, 0], ring[:, 1], color="0.2", lw=1.5)
    tree = cKDTree(xy)
    for i, j in tree.query_pairs(1.15 * du):
        d = float(np.hypot(*(xy[i] - xy[j]))) / du
        color = "tab:green" if abs(d - 1) <= 0.05 else ("tab:red" if d < 1 else "tab:blue")
        ax.plot(*xy[[i, j]].T, color=color, lw=0.8, zorder=1)
    for x, y in xy:
        ax.add_patch(plt.Circle((x, y), scenario.body.radius, color="k", zorder=2))
    for hole in metrics.find_holes(xy, du, scenario.free_space):
        ax.add_patch(plt.Circle(hole.centre, hole.radius, fill=False, color="tab:orange",
                                lw=1.5, ls="--", zorder=3))
    if xy.size:
        margin = 2.0 * du
        ax.set_xlim(xy[:, 0].min() - margin, xy[:, 0].max() + margin)
        ax.set_ylim(min(xy[:, 1].min() - margin, scenario.free_space.bounds[1] - 0.5),
                    xy[:, 1].max() + margin)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if own:
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


def summarize(run_dir: Path, scenario: Scenario, extra: dict) -> dict:
    """Write summary.json and final.png of a run folder; returns the summary."""
    bag = run_dir / "bag"
    measured = run_metrics(bag, scenario)
    final = measured["final"]
    summary = {**extra, "metrics": final, "series": measured["series"],
               "events": [{"t": round(e.stamp_ns * 1e-9, 3), "robot": e.robot, "kind": e.kind,
                           **e.details} for e in bagread.events(bag)]}
    statuses = bagread.statuses(bag)
    if statuses:
        last = statuses[-1]
        summary["world"] = {k: last[k] for k in ("finish_reason", "steps_per_second",
                                                 "late_answers", "discovery_time", "contacts",
                                                 "steps_timed", "step_wall_median_ms",
                                                 "step_wall_p95_ms", "step_wall_max_ms",
                                                 "world_step_median_ms",
                                                 "timed_from_monotonic", "timed_to_monotonic")
                            if k in last}
        summary["metrics"]["contacts"] = int(float(last.get("contacts", 0)))
    frame = measured["final_frame"]
    title = (f"{scenario.name}: {len(frame.names)} robots, t = {final['time']:.0f} s — "
             f"within ±5% {final['within5']:.2f}, ±1% {final['within1']:.2f}, "
             f"coordination {final['coordination_mean']:.2f}, holes {final['holes']}")
    plot_configuration(run_dir / "final.png", scenario, frame.xy, title)
    figures = fault_figures(bag, scenario, run_dir)
    if figures is not None:
        summary["faults"] = {**summary.get("faults", {}), **figures}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


def fault_figures(bag: Path, scenario: Scenario, run_dir: Path) -> dict | None:
    """Before the failure, just after it, after repair and at the end; time to repair; Fig. 10.

    The failure is the first ``kill_requested`` event; "just after" is the first frame once the
    world has removed every killed robot (its ``failed`` events); "repaired" is the first frame
    from which the hole count stays at or below its value before the failure until the
    replacement (or the end); the replacement is the first ``spawned`` event.
    """
    from swarm_cli.faults import Snapshot, robots_near_neighbours

    events = bagread.events(bag)
    kills = [e for e in events if e.kind == "kill_requested"]
    if not kills:
        return None
    t_kill = kills[0].stamp_ns
    killed = {e.robot for e in kills}
    failed = [e for e in events if e.kind == "failed" and e.robot in killed]
    t_removed = max((e.stamp_ns for e in failed), default=t_kill)
    spawns = [e for e in events if e.kind == "spawned"]
    t_spawn = spawns[0].stamp_ns if spawns else None
    du, radius, free = scenario.spacing, scenario.sensing.radius, scenario.free_space
    before = after = at_spawn_before = at_spawn_after = last = None
    repair_track: list[tuple[int, int]] = []  # (stamp, holes) between removal and spawn
    for frame in bagread.frames(bag):
        last = frame
        if frame.stamp_ns < t_kill:
            before = frame
        elif after is None and frame.stamp_ns > t_removed:
            after = frame
        if t_spawn is not None and frame.stamp_ns < t_spawn:
            at_spawn_before = frame
        if t_spawn is not None and at_spawn_after is None and frame.stamp_ns > t_spawn:
            at_spawn_after = frame
        in_repair = frame.stamp_ns > t_removed and (t_spawn is None or frame.stamp_ns < t_spawn)
        if in_repair and frame.stamp_ns % (10 * int(round(scenario.dt * 1e9))) == 0:
            repair_track.append((frame.stamp_ns, len(metrics.find_holes(frame.xy, du, free))))
    if before is None or after is None or last is None:
        return None

    def snap(frame: bagread.Frame) -> Snapshot:
        return Snapshot.of(frame.stamp_ns * 1e-9, frame.xy, du, radius, free)

    s_before, s_after, s_end = snap(before), snap(after), snap(last)
    t_repaired = None
    for index, (stamp, _) in enumerate(repair_track):
        if all(h <= s_before.holes for _, h in repair_track[index:]):
            t_repaired = stamp
            break
    repaired_frame = at_spawn_before or last
    s_repair = snap(repaired_frame)
    figures: dict = {"failed_robots": sorted(killed), "failure_time": round(t_kill * 1e-9, 2)}
    for key, snapshot in (("before_failure", s_before), ("after_failure", s_after),
                          ("after_repair", s_repair), ("final", s_end)):
        figures[f"robots_{key}"] = snapshot.robots
        figures[f"holes_{key}"] = snapshot.holes
        figures[f"coverage_{key}"] = round(snapshot.coverage, 4)
        figures[f"within5_{key}"] = round(snapshot.within5, 4)
        figures[f"components_{key}"] = snapshot.components
    if t_repaired is not None:
        figures["time_to_repair_s"] = round((t_repaired - t_kill) * 1e-9, 2)
        figures["time_to_repair_steps"] = int(round((t_repaired - t_kill) * 1e-9 / scenario.dt))
    else:
        figures["time_to_repair_s"] = figures["time_to_repair_steps"] = None
    new = [e.robot for e in spawns]
    figures["spawned_robots"] = new
    figures["new_robots_within5"] = round(robots_near_neighbours(last.xy, last.names, new, du), 4)

    fig, axes = plt.subplots(2, 2, figsize=(12, 10))
    panels = [(after, f"(a) loss of {len(killed)} robots: {s_after.holes} holes"),
              (repaired_frame, f"(b) redeployment with {s_repair.robots} robots: "
                               f"{s_repair.holes} holes"),
              (at_spawn_after or last, f"(c) {len(new)} robots added"),
              (last, f"(d) redeployment with {s_end.robots} robots: {s_end.holes} holes")]
    for ax, (frame, title) in zip(axes.ravel(), panels):
        plot_configuration(Path(), scenario, frame.xy,
                           f"{title} (t = {frame.stamp_ns * 1e-9:.0f} s)", ax=ax)
        marked = [i for i, n in enumerate(frame.names) if n in new]
        if marked:
            ax.plot(frame.xy[marked, 0], frame.xy[marked, 1], "o", color="tab:orange", ms=9,
                    mfc="none", mew=2)
        if frame is after:
            dead = before.xy[[i for i, n in enumerate(before.names) if n in killed]]
            ax.plot(dead[:, 0], dead[:, 1], "x", color="tab:red", ms=10, mew=2)
    fig.tight_layout()
    fig.savefig(run_dir / "faults.png", dpi=100)
    plt.close(fig)
    return figures
