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


def final_title(scenario: Scenario, robots: int, final: dict) -> str:
    """The final picture's title; a metric a swarm of this size has not (none of one robot's
    neighbours, say, when every robot failed) reads as a dash."""
    def shown(key: str) -> str:
        value = final.get(key)
        return "—" if value is None else f"{value:.2f}"

    return (f"{scenario.name}: {robots} robots, t = {final['time']:.0f} s — "
            f"within ±5% {shown('within5')}, ±1% {shown('within1')}, "
            f"coordination {shown('coordination_mean')}, holes {final['holes']}")


def summarize(run_dir: Path, scenario: Scenario, extra: dict, bag: Path | None = None) -> dict:
    """Write summary.json and final.png of a run folder (from ``bag``, by default its
    ``bag/``); returns the summary."""
    bag = run_dir / "bag" if bag is None else bag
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
                                                 "bad_commands", "bad_command_robots",
                                                 "bag_dropped",
                                                 "steps_timed", "step_wall_median_ms",
                                                 "step_wall_p95_ms", "step_wall_max_ms",
                                                 "world_step_median_ms",
                                                 "timed_from_monotonic", "timed_to_monotonic")
                            if k in last}
        summary["metrics"]["contacts"] = int(float(last.get("contacts", 0)))
    frame = measured["final_frame"]
    plot_configuration(run_dir / "final.png", scenario, frame.xy,
                       final_title(scenario, len(frame.names), final))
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


# ---------------------------------------------------------------------------------------------
# `scripts/swarm analyze BAG`: metrics over time, the Fig. 6-8 picture, Fig. 9, an animation.

SERIES_FIELDS = ("t", "step", "robots", "within5", "within1", "nn_mean", "nn_std",
                 "coordination_mean", "holes", "components", "min_distance", "coverage")
MATCH_RADIUS = 0.4  # a chosen point within this many d_u of a true robot is that robot (fig9)


class Meter:
    """Progress of long work: one line rewritten in place on a terminal, else every 5 s."""

    def __init__(self, label: str, total: int, quiet: bool = False) -> None:
        import sys
        import time

        self.label, self.total, self.quiet = label, max(total, 1), quiet
        self.tty = sys.stdout.isatty()
        self._time = time.monotonic
        self._last = -math.inf

    def step(self, done: int) -> None:
        now = self._time()
        if self.quiet or (not self.tty and now - self._last < 5.0):
            return
        if self.tty and now - self._last < 0.2 and done < self.total:
            return
        self._last = now
        text = f"{self.label}: {done}/{self.total} ({done / self.total:4.0%})"
        print("\r\033[K" + text if self.tty else text, end="" if self.tty else "\n", flush=True)

    def done(self, text: str) -> None:
        if not self.quiet:
            print(("\r\033[K" if self.tty else "") + f"{self.label}: {text}", flush=True)


def _count_frames(bag: Path) -> int:
    from swarm_msgs_py import names

    return sum(t.count for t in bagread.recorded_topics(bag)
               if t.topic == names.GROUND_TRUTH_TOPIC)


def _count_reports(bag: Path) -> int:
    from swarm_msgs_py import names

    return sum(t.count for t in bagread.recorded_topics(bag)
               if t.topic.endswith("/" + names.NEIGHBOURS))


def metrics_over_time(bag: Path, scenario: Scenario, every: int, quiet: bool = False
                      ) -> list[dict]:
    """Every ``every``-th step's metrics (and the last step's), from ground truth.

    Times are sim seconds; distances are / d_u (see ``metrics.compute_metrics``).
    """
    total = _count_frames(bag)
    meter = Meter("metrics over time", total, quiet)
    rows: list[dict] = []
    last = None
    for index, frame in enumerate(bagread.frames(bag)):
        last = (index, frame)
        if index % every == 0:
            rows.append(_row(frame, scenario))
        meter.step(index + 1)
    if last is not None and last[0] % every != 0:
        rows.append(_row(last[1], scenario))
    meter.done(f"{len(rows)} rows from {total} steps")
    return rows


def _row(frame: bagread.Frame, scenario: Scenario) -> dict:
    m = metrics.compute_metrics(frame.xy, scenario.spacing, scenario.sensing.radius,
                                scenario.free_space, scenario.body.radius)
    t = frame.stamp_ns * 1e-9
    row = {"t": round(t, 3), "step": int(round(t / scenario.dt))}
    for key in SERIES_FIELDS[2:]:
        value = m[key]
        row[key] = round(value, 5) if isinstance(value, float) else value
    return row


def write_series(rows: list[dict], out: Path) -> tuple[Path, Path]:
    """``metrics.csv`` and ``metrics.json`` (a list of rows) in ``out``."""
    import csv

    csv_path, json_path = out / "metrics.csv", out / "metrics.json"
    with csv_path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=SERIES_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    json_path.write_text(json.dumps({"fields": {
        "t": "sim time, s", "step": "step index", "robots": "live robots",
        "within5": "share of robots whose two nearest neighbours are within d_u +-5%",
        "within1": "the same within +-1%", "nn_mean": "mean nearest-neighbour distance / d_u",
        "nn_std": "its standard deviation / d_u", "coordination_mean":
        "mean number of robots within 1.15 d_u", "holes": "holes (metrics.find_holes)",
        "components": "connected components within the sensing radius",
        "min_distance": "smallest pairwise distance / d_u",
        "coverage": "share of the free space the lattice covers"}, "rows": rows}, indent=1))
    return csv_path, json_path


def chosen_at(bag: Path, stamps: set[int], robot_names: list[str], quiet: bool = True
              ) -> dict[int, dict[str, np.ndarray]]:
    """The neighbours each robot chose (body frame, metres) at the given step stamps (ns)."""
    found: dict[int, dict[str, np.ndarray]] = {s: {} for s in stamps}
    meter = Meter("reading neighbour reports", _count_reports(bag), quiet)
    for index, (robot, report) in enumerate(bagread.reports(bag, robot_names)):
        if report.stamp_ns in found:
            found[report.stamp_ns][robot] = report.xy.copy()
        meter.step(index + 1)
    meter.done(f"{sum(len(v) for v in found.values())} reports at {len(stamps)} steps")
    return found


def last_answered(bag: Path, robot_names: list[str], quiet: bool = True
                  ) -> tuple[int, dict[str, np.ndarray]]:
    """The newest step with the most robots' neighbour reports: (stamp ns, robot -> body xy)."""
    recent: dict[int, dict[str, np.ndarray]] = {}
    meter = Meter("last neighbour reports", _count_reports(bag), quiet)
    for index, (robot, report) in enumerate(bagread.reports(bag, robot_names)):
        recent.setdefault(report.stamp_ns, {})[robot] = report.xy.copy()
        if len(recent) > 3:
            del recent[min(recent)]
        meter.step(index + 1)
    meter.done("found")
    if not recent:
        return -1, {}
    most = max(len(v) for v in recent.values())
    stamp = max(s for s, v in recent.items() if len(v) == most)
    return stamp, recent[stamp]


def triangles(frame: bagread.Frame, chosen: dict[str, np.ndarray], match_radius: float
              ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Each robot's triangle (itself, s1, s2) in the world frame, and its lines to s1/s2.

    Chosen points are snapped to the nearest true robot (``fig9.match_chosen``); a virtual
    border point stays where the robot put it.

    Returns:
        (triangles: (3, 2) world points, metres, for robots that chose two; segments: (2, 2)
        robot-to-chosen-point lines for every chosen point).
    """
    from swarm_cli.fig9 import match_chosen

    tris, segments = [], []
    for robot, body in chosen.items():
        if robot not in frame.names or body.shape[0] == 0:
            continue
        index = frame.names.index(robot)
        world, _ = match_chosen(frame, index, body, match_radius)
        own = frame.xy[index]
        segments += [np.vstack((own, p)) for p in world[:2]]
        if world.shape[0] >= 2:
            tris.append(np.vstack((own, world[0], world[1])))
    return tris, segments


def _draw_borders(ax: plt.Axes, scenario: Scenario) -> None:
    for index, ring in enumerate(scenario.border_rings()):
        ax.fill(ring[:, 0], ring[:, 1], color="0.8" if index else "none", zorder=0)
        ax.plot(ring[:, 0], ring[:, 1], color="0.15", lw=1.6, zorder=1)


def _frame_limits(ax: plt.Axes, scenario: Scenario, points: np.ndarray) -> None:
    minx, miny, maxx, maxy = scenario.free_space.bounds
    if points.size:
        margin = 2.0 * scenario.spacing
        minx = max(minx, points[:, 0].min() - margin) if np.isfinite(minx) else minx
        maxx = min(maxx, points[:, 0].max() + margin) if np.isfinite(maxx) else maxx
        miny = max(miny - 0.5, min(miny, points[:, 1].min()) - 0.5)
        maxy = min(maxy, points[:, 1].max() + margin)
    ax.set_xlim(minx - 0.5, maxx + 0.5)
    ax.set_ylim(miny, maxy + 0.5)
    ax.set_aspect("equal")


def plot_lattice(path: Path, scenario: Scenario, frame: bagread.Frame,
                 initial: bagread.Frame | None, chosen: dict[str, np.ndarray],
                 title: str) -> None:
    """Paper Fig. 6-8 style: borders, initial positions faded, robots, chosen triangles.

    The triangles are drawn from what each robot chose (``/robot_k/neighbours``) snapped to the
    true robots; without recorded neighbours the picture shows the robots alone.
    """
    fig, ax = plt.subplots(figsize=(8, 6.5))
    _draw_borders(ax, scenario)
    radius = scenario.body.radius
    if initial is not None:
        for x, y in initial.xy:
            ax.add_patch(plt.Circle((x, y), radius, color="tab:blue", alpha=0.18, lw=0,
                                    zorder=2))
    from matplotlib.collections import LineCollection, PolyCollection

    tris, segments = triangles(frame, chosen, MATCH_RADIUS * scenario.spacing)
    if tris:
        ax.add_collection(PolyCollection(tris, facecolors="tab:green", alpha=0.12,
                                         edgecolors="none", zorder=3))
    if segments:
        ax.add_collection(LineCollection(segments, colors="tab:green", lw=0.9, zorder=4))
    for x, y in frame.xy:
        ax.add_patch(plt.Circle((x, y), radius, color="k", zorder=5))
    points = frame.xy if initial is None else np.vstack((frame.xy, initial.xy))
    _frame_limits(ax, scenario, points)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def animate(bag: Path, scenario: Scenario, out: Path, frames: int, fps: int,
            quiet: bool = False) -> list[Path]:
    """``run.gif`` (and ``run.mp4`` where ffmpeg is on PATH): robots and chosen triangles.

    ``frames`` evenly spaced steps (and the last one) are drawn; each holds 1/fps s.
    """
    import shutil

    from matplotlib import animation
    from matplotlib.collections import LineCollection, PolyCollection

    total = _count_frames(bag)
    if total == 0:
        return []
    every = max(1, math.ceil(total / max(frames, 1)))
    picked = [f for i, f in enumerate(bagread.frames(bag)) if i % every == 0 or i == total - 1]
    robot_names = sorted({n for f in picked for n in f.names})
    chosen = chosen_at(bag, {f.stamp_ns for f in picked}, robot_names, quiet)
    fig, ax = plt.subplots(figsize=(7, 5.6))
    _draw_borders(ax, scenario)
    _frame_limits(ax, scenario, np.vstack([f.xy for f in picked if f.xy.size] or
                                          [np.zeros((0, 2))]))
    polys = ax.add_collection(PolyCollection([], facecolors="tab:green", alpha=0.12,
                                             edgecolors="none", zorder=3))
    lines = ax.add_collection(LineCollection([], colors="tab:green", lw=0.8, zorder=4))
    size = (2 * scenario.body.radius * 72 * fig.dpi / 100) ** 2  # rough marker size
    dots = ax.scatter([], [], s=max(size, 12), color="k", zorder=5)
    label = ax.set_title("", fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    meter = Meter("animation", len(picked), quiet)

    def draw(i: int):
        frame = picked[i]
        tris, segments = triangles(frame, chosen.get(frame.stamp_ns, {}),
                                   MATCH_RADIUS * scenario.spacing)
        polys.set_verts(tris)
        lines.set_segments(segments)
        dots.set_offsets(frame.xy if frame.xy.size else np.zeros((0, 2)))
        label.set_text(f"{scenario.name}: t = {frame.stamp_ns * 1e-9:6.1f} s, "
                       f"{len(frame.names)} robots")
        meter.step(i + 1)
        return polys, lines, dots, label

    movie = animation.FuncAnimation(fig, draw, frames=len(picked), blit=False)
    written = [out / "run.gif"]
    movie.save(written[0], writer=animation.PillowWriter(fps=fps), dpi=80)
    if shutil.which("ffmpeg"):
        written.append(out / "run.mp4")
        meter = Meter("animation (mp4)", len(picked), quiet)
        movie.save(written[1], writer=animation.FFMpegWriter(fps=fps), dpi=100)
    plt.close(fig)
    meter.done(f"{len(picked)} frames -> {', '.join(p.name for p in written)}"
               + ("" if len(written) > 1 else " (no ffmpeg on PATH: no MP4)"))
    return written


def has_reports(bag: Path) -> bool:
    """Whether the bag recorded the robots' chosen neighbours (not --no-record-detections)."""
    from swarm_msgs_py import names

    return any(t.topic.endswith("/" + names.NEIGHBOURS) and t.count > 0
               for t in bagread.recorded_topics(bag))


def locate(path: Path) -> tuple[Path, Path | None]:
    """(bag, run folder or None) behind a run folder, a bag folder or an .mcap file."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such bag or run folder")
    if path.is_dir() and (path / "bag").is_dir():
        return path / "bag", path
    bag = path if path.is_dir() else path.parent
    bagread.mcap_path(path)  # raises FileNotFoundError without an .mcap
    run = bag.parent
    is_run = (run / "run.json").exists() or (run / "summary.json").exists()
    return (path, run) if is_run else (path, None)


def _run_info(run_dir: Path | None) -> dict:
    info: dict = {}
    for name in ("run.json", "summary.json"):
        if run_dir is not None and (run_dir / name).exists():
            info.update(json.loads((run_dir / name).read_text()))
    return info


def analyze(path: Path, out: Path | None = None, scenario_file: str | None = None,
            every: int = 10, frames: int = 120, fps: int = 10, animation: bool = True,
            quiet: bool = False) -> dict[str, Path]:
    """Everything ``scripts/swarm analyze`` writes; returns {what: file}.

    Raises:
        ValueError: no bag, no scenario to measure against, or a bag without ground truth.
    """
    from swarm_cli import fig9
    from swarm_world.core.scenario import load_scenario

    if every < 1 or frames < 1 or fps < 1:
        raise ValueError(f"--every, --frames and --fps must be >= 1, got {every}, {frames}, "
                         f"{fps}")
    bag, run_dir = locate(path)
    info = _run_info(run_dir)
    scenario_file = scenario_file or info.get("scenario_file")
    if not scenario_file:
        raise ValueError(f"{path}: no run.json or summary.json next to the bag to take the "
                         "scenario from; pass --scenario")
    if not Path(scenario_file).exists():
        from swarm_cli.run import resolve_scenario

        scenario_file = str(resolve_scenario(scenario_file))
    scenario = load_scenario(scenario_file)
    if info.get("robots"):
        scenario = scenario.with_overrides(robots=info["robots"])
    out = Path(out) if out else (run_dir or bag.parent / f"{bag.name}-analysis")
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}

    previous = {}  # what the run wrote that a bag cannot tell (law, seed, timings ...): kept
    if run_dir is not None and (run_dir / "summary.json").exists():
        previous = json.loads((run_dir / "summary.json").read_text())
    keep = {k: v for k, v in previous.items() if k not in ("metrics", "series", "events",
                                                           "world")}
    keep.setdefault("scenario_file", str(scenario_file))
    say = (lambda text: None) if quiet else (lambda text: print(text, flush=True))
    say(f"summary: final metrics and the run's smallest distance from {bag}")
    summarize(out, scenario, keep, bag)
    written["summary"], written["final"] = out / "summary.json", out / "final.png"
    if (out / "faults.png").exists():
        written["faults"] = out / "faults.png"

    rows = metrics_over_time(bag, scenario, every, quiet)
    written["metrics_csv"], written["metrics_json"] = write_series(rows, out)

    first = next(bagread.frames(bag), None)
    last = bagread.last_frame(bag)
    if last is None:
        raise ValueError(f"{bag}: no ground truth recorded")
    reports = has_reports(bag)
    chosen: dict[str, np.ndarray] = {}
    if reports:  # the last step every robot answered (the world may stop before the answers)
        stamp, chosen = last_answered(bag, last.names, quiet)
        last = next((f for f in bagread.frames(bag) if f.stamp_ns == stamp), last)
    final = rows[-1]
    title = (f"{scenario.name}: {len(last.names)} robots, t = {last.stamp_ns * 1e-9:.1f} s — "
             f"chosen neighbours (green), initial positions (faded)"
             + ("" if reports else " — no neighbours recorded: no triangles"))
    plot_lattice(out / "lattice.png", scenario, last, first, chosen, title)
    written["lattice"] = out / "lattice.png"

    if reports:
        say(f"fig9: true distance to the chosen neighbours, {_count_reports(bag)} reports")
        times, s1, s2 = fig9.neighbour_distances(bag, MATCH_RADIUS * scenario.spacing)
        if times.size:
            fig9.plot({"run": ("this run", times, s1, s2)}, scenario.dt, scenario.spacing,
                      f"{scenario.name}, {final['robots']} robots", out / "fig9.png")
            written["fig9"] = out / "fig9.png"
    else:
        say("fig9: the bag has no /robot_k/neighbours (recorded with --no-record-detections): "
            "no Fig. 9")
    if animation:
        for movie in animate(bag, scenario, out, frames, fps, quiet):
            written[movie.suffix.lstrip(".")] = movie
    return written


def main(args) -> int:
    """``scripts/swarm analyze``."""
    import sys

    try:
        written = analyze(args.bag, args.out, args.scenario, args.every, args.frames, args.fps,
                          not args.no_animation, args.quiet)
    except (ValueError, FileNotFoundError) as err:
        print(f"swarm analyze: {err}", file=sys.stderr)
        return 2
    if not args.quiet:
        for what, path in written.items():
            print(f"  {what:13s} {path}")
    return 0
