"""Are the lattice's bonds long because the robots misjudge them, or because the law accepts it?

Runs a scenario headless and, at the given steps, pairs every bond the robots' filters hold
with the true bond: for each robot, each of its neighbour estimates (body frame) is matched to
the true neighbour nearest to it (within 0.3 d_u), and kept when that neighbour is 0.85 to
1.15 d_u away. Prints the mean and spread of the true and the estimated lengths and of the
estimate's error. Estimates as long as the truth mean the robots see their bonds as they are,
and a long mean bond is the law's choice, not the sensor's or the filter's.

    .venv/bin/python scripts/study/bond_bias.py --scenario flat --seed 1 --steps 300 700 1500
    .venv/bin/python scripts/study/bond_bias.py --steps 500 -r lattice.rest_cap=0.012
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import add_run_arguments, start_run  # noqa: E402

from swarm_cli import headless  # noqa: E402
from swarm_world.core.sensing import to_body  # noqa: E402


def bond_pairs(state: headless.HeadlessRun, match: float = 0.3,
               band: tuple[float, float] = (0.85, 1.15)) -> tuple[np.ndarray, np.ndarray]:
    """(true, estimated) lengths, in d_u, of every bond some robot's filter holds now."""
    du = state.scenario.spacing
    poses = state.poses
    true_lengths, estimated = [], []
    for i, name in enumerate(state.world.names):
        positions = state.cores[name].neighbours.estimate().positions
        if positions.shape[0] == 0:
            continue
        body = to_body(poses, i, np.delete(poses[:, :2], i, axis=0))
        for estimate in positions:
            gaps = np.hypot(*(body - estimate).T)
            nearest = int(np.argmin(gaps))
            length = float(np.hypot(*body[nearest])) / du
            if gaps[nearest] < match * du and band[0] < length < band[1]:
                true_lengths.append(length)
                estimated.append(float(np.hypot(*estimate)) / du)
    return np.array(true_lengths), np.array(estimated)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_arguments(parser)
    parser.add_argument("--steps", type=int, nargs="+", default=[300, 700],
                        help="report at these steps")
    args = parser.parse_args()
    state = start_run(args)
    for step in sorted(args.steps):
        while state.step < step:
            state.advance()
        true_lengths, estimated = bond_pairs(state)
        if not true_lengths.size:
            print(f"step {state.step}: no bond held")
            continue
        error = estimated - true_lengths
        print(f"step {state.step}: {true_lengths.size} bonds; true {true_lengths.mean():.4f} "
              f"± {true_lengths.std():.4f}, estimated {estimated.mean():.4f} ± "
              f"{estimated.std():.4f}, error {error.mean():+.4f} ± {error.std():.4f} d_u",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
