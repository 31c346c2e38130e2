"""When, where and why robots anchor (rule 0, growth from the border), without ROS.

Runs a scenario headless and notes, for each robot, the step at which its law anchored it and
by which anchor (``LatticeLaw.anchored_by``: "border", "triangle" of two still neighbours, or
"nucleation" alone), with its true distance to the border then. Prints the counts by anchor,
and by distance band and anchor: a crystal grown from the border anchors band after band;
anchors far from the border early on are grains nucleating on their own.

    .venv/bin/python scripts/study/anchoring.py --scenario flat --robots 400 --steps 150
    .venv/bin/python scripts/study/anchoring.py --robots 400 -r lattice.still_motion=0.003
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import shapely

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import robot_overrides, study_scenario  # noqa: E402

from swarm_cli import headless  # noqa: E402

ANCHORS = ("border", "triangle", "nucleation")


def anchoring(state: headless.HeadlessRun, steps: int) -> list[tuple[int, str, float]]:
    """(step, anchor, distance to the border in d_u) of each robot anchored within ``steps``
    more steps of ``state``, in the order they anchored."""
    names = list(state.cores)
    boundary = state.scenario.free_space.boundary
    events: list[tuple[int, str, float]] = []
    seen: set[str] = set()
    for _ in range(steps):
        state.advance()
        fresh = [i for i, name in enumerate(names)
                 if name not in seen and getattr(state.cores[name].law, "anchored_by", None)]
        if not fresh:
            continue
        xy = state.poses[fresh, :2]
        distances = shapely.distance(shapely.points(xy), boundary) / state.scenario.spacing
        for index, distance in zip(fresh, distances):
            seen.add(names[index])
            events.append((state.step, state.cores[names[index]].law.anchored_by,
                           float(distance)))
    return events


def report(events: list[tuple[int, str, float]], robots: int, band: float) -> str:
    counts = Counter(anchor for _, anchor, _ in events)
    lines = [f"anchored {len(events)} of {robots}: "
             + ", ".join(f"{a} {counts.get(a, 0)}" for a in ANCHORS)]
    if not events:
        return lines[0]
    lines.append(f"{'from the border, d_u':>22} " + " ".join(f"{a:>16}" for a in ANCHORS))
    top = max(distance for _, _, distance in events)
    for low in np.arange(0.0, top, band):
        cells = []
        for anchor in ANCHORS:
            steps = [s for s, a, d in events if a == anchor and low <= d < low + band]
            cell = f"{len(steps)} from step {min(steps)}" if steps else "0"
            cells.append(f"{cell:>16}")
        lines.append(f"{f'{low:.0f}-{low + band:.0f}':>22} " + " ".join(cells))
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="flat")
    parser.add_argument("--robots", type=int, default=0, help="0: the scenario's count")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--band", type=float, default=2.0, help="distance band, d_u")
    parser.add_argument("-r", action="append", default=[], metavar="PARAM=VALUE",
                        help="RobotParams override, repeatable; lattice.<setting>=V")
    args = parser.parse_args()
    scenario = study_scenario(args.scenario, args.seed, args.robots)
    state = headless.start(scenario, robot_overrides(args.r))
    events = anchoring(state, args.steps)
    print(f"{args.scenario}, {scenario.robots} robots, seed {args.seed}, {args.steps} steps"
          f"{', ' + ' '.join(args.r) if args.r else ''}: robots anchored, by distance and anchor")
    print(report(events, scenario.robots, args.band))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
