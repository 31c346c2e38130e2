"""Run one headless scenario and draw snapshots: bonds green within d_u +- 5%, red short, blue long.

    .venv/bin/python scripts/study/frames.py --scenario flat --robots 30 --seed 2 \
        --steps 600 --every 100 --out /tmp/frames.png [-r dead_band=0.005]

Also usable on saved poses: ``--poses a.npy b.npy`` draws those instead of running, and on a
recorded run: ``--bag RUN/bag --times 5 20 80 300`` draws its ground truth at those sim times (s)
(the scenario from ``--scenario``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib
import numpy as np
from scipy.spatial import cKDTree

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import robot_overrides, study_scenario  # noqa: E402

from swarm_cli import bagread, headless  # noqa: E402


def draw(ax, xy: np.ndarray, scenario, title: str, modes: list[str] | None = None) -> None:
    """Bonds coloured by length, robots as dots (red: not in the 'triangles' mode)."""
    for ring in scenario.border_rings():
        ax.plot(ring[:, 0], ring[:, 1], "k-", lw=1)
    for i, j in cKDTree(xy).query_pairs(1.15 * scenario.spacing):
        d = np.linalg.norm(xy[i] - xy[j]) / scenario.spacing
        colour = "g" if abs(d - 1) <= 0.05 else ("r" if d < 0.95 else "b")
        ax.plot(*xy[[i, j]].T, colour, lw=1)
    colours = ["k" if not modes or m == "triangles" else "m" for m in (modes or [""] * len(xy))]
    ax.scatter(xy[:, 0], xy[:, 1], c=colours, s=10, zorder=3)
    ax.set_xlim(xy[:, 0].min() - 1, xy[:, 0].max() + 1)
    ax.set_ylim(xy[:, 1].min() - 1, xy[:, 1].max() + 1)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="flat")
    parser.add_argument("--robots", type=int, default=0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--cols", type=int, default=3)
    parser.add_argument("-r", action="append", default=[])
    parser.add_argument("--poses", nargs="*", default=[])
    parser.add_argument("--bag", type=Path, help="a recorded run's bag folder")
    parser.add_argument("--times", type=float, nargs="*", default=[], help="sim s, with --bag")
    parser.add_argument("--out", default="/tmp/frames.png")
    parser.add_argument("--panel-width", type=float, default=5.0,
                        help="inches per panel (a swarm of 1 000 needs ~12 to be read)")
    args = parser.parse_args()
    scenario = study_scenario(args.scenario, args.seed, args.robots)
    frames = []
    if args.poses:
        frames = [(np.load(p)[:, :2], Path(p).stem, None) for p in args.poses]
    elif args.bag:
        wanted = sorted(args.times)
        for frame in bagread.frames(args.bag):
            seconds = frame.stamp_ns * 1e-9
            # The first frame at or after each wanted time.
            while wanted and seconds >= wanted[0] - 1e-6:
                wanted.pop(0)
                frames.append((frame.xy, f"t = {seconds:.0f} s", None))
            if not wanted:
                break
    else:
        overrides = robot_overrides(args.r)
        state = headless.start(scenario, overrides)
        frames.append((state.poses[:, :2].copy(), "step 0", None))
        for _ in range(args.steps):
            state.advance()
            if state.step % args.every == 0:
                m = state.metrics()
                frames.append((state.poses[:, :2].copy(),
                               f"step {state.step} w5={m['within5']:.2f} holes={m['holes']}",
                               [r.mode for r in state.last_results]))
    rows = (len(frames) + args.cols - 1) // args.cols
    width = args.panel_width
    fig, axes = plt.subplots(rows, args.cols, figsize=(width * args.cols, 0.72 * width * rows),
                             squeeze=False)
    for ax in axes.flat[len(frames):]:
        ax.axis("off")
    for ax, (xy, title, modes) in zip(axes.flat, frames):
        draw(ax, xy, scenario, title, modes)
    fig.tight_layout()
    fig.savefig(args.out, dpi=70)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
