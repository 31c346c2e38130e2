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
        theta = frame.yaw[index]
        cos, sin = np.cos(theta), np.sin(theta)
        world = np.column_stack((x + cos * report.xy[:, 0] - sin * report.xy[:, 1],
                                 y + sin * report.xy[:, 0] + cos * report.xy[:, 1]))
        others = np.delete(frame.xy, index, axis=0)
        if others.shape[0]:
            gap, nearest = cKDTree(others).query(world)
            matched = np.where((gap < match_radius)[:, None], others[nearest], world)
        else:
            matched = world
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
        axes[0].plot(steps, s1 / spacing, label=f"{key}: {label}", **styles[key])
        axes[1].plot(steps, s2 / spacing, label=f"{key}: {label}", **styles[key])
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
