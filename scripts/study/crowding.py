"""Who is squeezed, and what do they think they are doing? Headless, without ROS.

Runs a scenario headless and, at the given steps, lists every pair of robots nearer than
``--closer`` d_u (true positions), with, for each robot of the pair: its position (world,
metres), the rule that decided its last step, its target (body frame, metres), which anchor of
rule 0 anchored it, and how often each rule decided over its last ``--window`` steps. A pair
whose robots rest or keep to their triangles with small targets is a squeeze the law does not
see; one that is "forced" or "squeezed" for many steps is a robot that wants out and cannot.

    .venv/bin/python scripts/study/crowding.py --scenario obstacle --seed 3 --steps 1000 1100
    .venv/bin/python scripts/study/crowding.py --scenario curved --seed 2 --steps 1000 \
        -r lattice.occupied_radius=0.6
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter, deque
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import add_run_arguments, start_run  # noqa: E402

from swarm_world.core.pairs import pairs_within  # noqa: E402


def close_pairs(xy: np.ndarray, closer: float) -> list[tuple[int, int, float]]:
    """(i, j, gap) of every pair of positions (n, 2) nearer than ``closer``, i < j, in order;
    gaps in the units of ``xy``."""
    first, second = pairs_within(xy, xy, closer)  # both ways, sorted by the first
    once = first < second
    return [(int(a), int(b), float(np.hypot(*(xy[a] - xy[b]))))
            for a, b in zip(first[once], second[once])]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_arguments(parser, scenario="obstacle")
    parser.add_argument("--steps", type=int, nargs="+", default=[1000], help="report at these")
    parser.add_argument("--closer", type=float, default=0.7, help="pairs nearer than this, d_u")
    parser.add_argument("--window", type=int, default=50, help="steps of rule history")
    args = parser.parse_args()
    state = start_run(args)
    du = state.scenario.spacing
    history: list[deque] = [deque(maxlen=args.window) for _ in state.world.names]
    for step in sorted(args.steps):
        while state.step < step:
            state.advance()
            for rules, result in zip(history, state.last_results):
                rules.append(result.mode)
        xy = state.poses[:, :2]
        metrics = state.metrics()
        print(f"step {state.step}: within ±5% {metrics['within5']:.2f}, smallest distance "
              f"{metrics['min_distance'] or float('nan'):.2f} d_u; rules now "
              f"{dict(Counter(result.mode for result in state.last_results))}")
        for a, b, gap in close_pairs(xy, args.closer * du):
            print(f"  pair {a}-{b}: {gap / du:.2f} d_u")
            for k in (a, b):
                result = state.last_results[k]
                law = state.cores[state.world.names[k]].law
                target = None if result.target is None else np.round(result.target, 3).tolist()
                print(f"    robot {k} at {np.round(xy[k], 2).tolist()}: {result.mode}, target "
                      f"{target}, anchored by {getattr(law, 'anchored_by', None)}, last "
                      f"{len(history[k])} steps {dict(Counter(history[k]))}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
