"""Fig. 9 of the paper: how far each robot truly is from the two neighbours it chose.

``scripts/swarm fig9`` runs one scenario three times with the same seed: A without sensor noise,
B with 10% range noise and raw readings, C with the same noise and the Kalman filter. Each
robot reports the neighbours it chose (s1, s2) every step on ``/robot_<k>/neighbours``, in its
body frame; here each report is put into the world frame with the robot's true pose and matched
to the true robot nearest to it (a virtual border point, which no robot is near, stays the true
point it names). The figure plots the mean true distance to s1 and to s2 against the step.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from swarm_cli import bagread  # noqa: E402

RUNS = (("A", "no sensor error", {"noise": 0.0, "filtered": True}),
        ("B", "10% noise, raw readings", {"noise": 0.10, "filtered": False}),
        ("C", "10% noise, Kalman filtered", {"noise": 0.10, "filtered": True}))


def match_chosen(frame: bagread.Frame, index: int, body_xy: np.ndarray,
                 match_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A robot's chosen neighbours in the world frame, each snapped to the true robot nearest.

    Args:
        frame: ground truth of the report's step.
        index: the reporting robot's index in ``frame``.
        body_xy: (m, 2) chosen points in the robot's body frame, metres.
        match_radius: a point farther than this from every other robot (a virtual border
            point) stays where it is, metres.

    Returns:
        (m, 2) world points, metres, and (m,) indices into ``frame`` of the matched robots
        (-1 for a point left unmatched).
    """
    x, y = frame.xy[index]
    cos, sin = np.cos(frame.yaw[index]), np.sin(frame.yaw[index])
    world = np.column_stack((x + cos * body_xy[:, 0] - sin * body_xy[:, 1],
                             y + sin * body_xy[:, 0] + cos * body_xy[:, 1]))
    matched_index = np.full(world.shape[0], -1)
    if frame.xy.shape[0] < 2 or world.shape[0] == 0:
        return world, matched_index
    others = np.delete(np.arange(frame.xy.shape[0]), index)
    gap, nearest = cKDTree(frame.xy[others]).query(world)
    close = gap < match_radius
    matched_index[close] = others[nearest[close]]
    snapped = np.where(close[:, None], frame.xy[others[nearest]], world)
    return snapped, matched_index


def neighbour_distances(bag: Path, match_radius: float) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    """Per step: (step times s, mean true distance to s1, mean true distance to s2), metres."""
    truth = {frame.stamp_ns: frame for frame in bagread.frames(bag)}
    if not truth:
        raise ValueError(f"{bag}: no ground truth")
    robot_names = sorted({n for frame in truth.values() for n in frame.names})
    sums: dict[int, np.ndarray] = {}
    for robot, report in bagread.reports(bag, robot_names):
        frame = truth.get(report.stamp_ns)
        if frame is None or robot not in frame.names or report.xy.shape[0] == 0:
            continue
        index = frame.names.index(robot)
        x, y = frame.xy[index]
        matched, _ = match_chosen(frame, index, report.xy, match_radius)
        distances = np.hypot(matched[:, 0] - x, matched[:, 1] - y)
        entry = sums.setdefault(report.stamp_ns, np.zeros(4))
        entry[0] += distances[0]
        entry[1] += 1
        if distances.size > 1:
            entry[2] += distances[1]
            entry[3] += 1
    stamps = np.array(sorted(sums))
    table = np.array([sums[s] for s in stamps])
    with np.errstate(invalid="ignore", divide="ignore"):
        return stamps * 1e-9, table[:, 0] / table[:, 1], table[:, 2] / table[:, 3]


def plot(curves: dict[str, tuple[str, np.ndarray, np.ndarray, np.ndarray]], dt: float,
         spacing: float, title: str, path: Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(9, 8), sharex=True)
    styles = {"A": dict(color="k", lw=2.2), "B": dict(color="tab:red", lw=1.0, ls="--"),
              "C": dict(color="tab:blue", lw=1.3)}
    for key, (label, times, s1, s2) in curves.items():
        steps = times / dt
        style = styles.get(key, dict(color="tab:blue", lw=1.3))
        axes[0].plot(steps, s1 / spacing, label=f"{key}: {label}", **style)
        axes[1].plot(steps, s2 / spacing, label=f"{key}: {label}", **style)
    for ax, which in zip(axes, ("s1", "s2")):
        ax.axhline(1.0, color="0.6", lw=0.8)
        ax.set_ylabel(f"mean true distance to {which} [d_u]")
        ax.set_ylim(0.6, 1.6)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"(a) distance between r_i and r_s1 — {title}", fontsize=10)
    axes[1].set_title("(b) distance between r_i and r_s2", fontsize=10)
    axes[1].set_xlabel("step")
    axes[0].legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
