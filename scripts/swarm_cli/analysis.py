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
                                                 "late_answers", "discovery_time", "contacts")
                            if k in last}
        summary["metrics"]["contacts"] = int(float(last.get("contacts", 0)))
    frame = measured["final_frame"]
    title = (f"{scenario.name}: {len(frame.names)} robots, t = {final['time']:.0f} s — "
             f"within ±5% {final['within5']:.2f}, ±1% {final['within1']:.2f}, "
             f"coordination {final['coordination_mean']:.2f}, holes {final['holes']}")
    plot_configuration(run_dir / "final.png", scenario, frame.xy, title)
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary
