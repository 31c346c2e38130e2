"""Start a swarm on a given configuration and watch whether the law keeps it.

    .venv/bin/python scripts/study/from_lattice.py --rows 5 --cols 6 --scale 1.0 --steps 600
    .venv/bin/python scripts/study/from_lattice.py --scenario obstacle --poses relaxed.npy

By default a flat-wall patch of a perfect (or scaled) lattice; ``--poses`` starts the
``--scenario`` instead on saved positions (x, y in metres, e.g. a ``curved_relax.py`` or
``obstacle_relax.py --save`` result), with random headings.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import _summary, metrics_of, robot_overrides, study_scenario  # noqa: E402

from swarm_cli import headless  # noqa: E402


def lattice_patch(rows: int, cols: int, scale: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) poses: a triangular patch on the wall y = 0, spacing ``scale`` m, random headings."""
    xy = [((i + 0.5 * (j % 2)) * scale, np.sqrt(3) / 2 * (1 + j * scale))
          for j in range(rows) for i in range(cols - (j % 2))]
    xy = np.array(xy)
    xy[:, 0] -= xy[:, 0].mean()
    return np.column_stack((xy, rng.uniform(-np.pi, np.pi, len(xy))))


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="flat")
    parser.add_argument("--poses", type=Path, help="start on these positions (.npy)")
    parser.add_argument("--rows", type=int, default=5)
    parser.add_argument("--cols", type=int, default=6)
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("-r", action="append", default=[])
    parser.add_argument("--save", type=Path, help="write the final poses here (.npy)")
    args = parser.parse_args()
    overrides = robot_overrides(args.r)
    rng = np.random.default_rng(args.seed)
    if args.poses:
        xy = np.load(args.poses)[:, :2]
        poses = np.column_stack((xy, rng.uniform(-np.pi, np.pi, len(xy))))
    else:
        poses = lattice_patch(args.rows, args.cols, args.scale, rng)
    scenario = study_scenario(args.scenario, args.seed, len(poses))
    state = headless.start(scenario, overrides, poses=poses)
    for _ in range(args.steps):
        state.advance()
        if state.step % args.every == 0:
            moving = np.mean([r.u != 0 or r.omega != 0 for r in state.last_results])
            print(f"step {state.step} {_summary(metrics_of(state))} moving={moving:.2f}",
                  flush=True)
    if args.save:
        np.save(args.save, state.poses)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
