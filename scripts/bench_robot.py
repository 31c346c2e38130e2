"""CPU per robot step, ROS-free: the headless simulator, only the robots' cores timed.

Example::

    .venv/bin/python scripts/bench_robot.py --robots 120 --steps 200 --repeat 3

Runs the scenario (default: ``flat``, seed 1, as ``scripts/swarm bench`` runs it) in the
headless lockstep simulator and times every ``RobotCore.step`` with ``time.process_time``
(CPU seconds of this process). The world's own work is not timed. Each repeat is a fresh run
of the same seed, so every repeat does exactly the same arithmetic; the spread between repeats
is the machine's, and the median is reported.

With ``--components`` each robot's parts are timed too (the neighbour filter, the border
filter, the law and, for the default law, its parts). Those timers wrap the functions, which
costs a few microseconds per call, so the total of that run is a little higher than without.
Times are printed in milliseconds of CPU per robot step.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from study_headless import robot_overrides, study_scenario  # noqa: E402

from swarm_cli import headless  # noqa: E402
from swarm_robot.core import estimator, lattice_law, robot  # noqa: E402

# The default law's parts, by the name ``LatticeLaw.decide`` looks them up under.
_LAW_FUNCTIONS = ("border_lines", "fit_lattice", "survey", "triangle_target")
_LAW_METHODS = ("_choose", "_settle")


def _timed(function, totals: dict[str, float], name: str):
    clock = time.process_time

    def wrapper(*args, **kwargs):
        began = clock()
        try:
            return function(*args, **kwargs)
        finally:
            totals[name] += clock() - began

    return wrapper


def _instrument(totals: dict[str, float]) -> list[tuple[object, str, object]]:
    """Wrap the parts in timers; returns what to restore."""
    patched = []

    def patch(owner: object, attribute: str, name: str) -> None:
        original = getattr(owner, attribute)
        patched.append((owner, attribute, original))
        setattr(owner, attribute, _timed(original, totals, name))

    patch(estimator.NeighbourTracker, "step", "neighbours")
    patch(estimator.NeighbourTracker, "_predict", "neighbours._predict")
    patch(estimator.NeighbourTracker, "_associate", "neighbours._associate")
    patch(estimator.NeighbourTracker, "_update", "neighbours._update")
    patch(estimator.BorderTracker, "step", "border")
    patch(robot.RobotCore, "_command", "command")
    for law in (lattice_law.LatticeLaw, robot.PaperLaw):
        patch(law, "decide", "law")
    for name in _LAW_FUNCTIONS:
        patch(lattice_law, name, f"law.{name}")
    for name in _LAW_METHODS:
        patch(lattice_law.LatticeLaw, name, f"law.{name}")
    return patched


def run_once(args: argparse.Namespace, overrides: dict, components: bool) -> dict:
    """One run of the scenario; CPU ms per robot step, in total and (optionally) by part."""
    scenario = study_scenario(args.scenario, args.seed, args.robots)
    state = headless.start(scenario, overrides)
    totals: dict[str, float] = defaultdict(float)
    patched = _instrument(totals) if components else []
    robot_steps = 0
    try:
        for core in state.cores.values():
            core.step = _timed(core.step, totals, "total")
        for _ in range(args.warmup):
            state.advance()
        totals.clear()
        for _ in range(args.steps):
            state.advance()
            robot_steps += len(state.cores)
    finally:
        for owner, attribute, original in reversed(patched):
            setattr(owner, attribute, original)
    return {name: 1e3 * seconds / robot_steps for name, seconds in totals.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="flat", help="flat, curved or obstacle")
    parser.add_argument("--robots", type=int, default=120, help="0: the scenario's count")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--warmup", type=int, default=0, help="untimed steps first")
    parser.add_argument("--steps", type=int, default=200, help="timed steps")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--components", action="store_true", help="time the parts too")
    parser.add_argument("-r", action="append", default=[], metavar="PARAM=VALUE",
                        help="RobotParams override, repeatable (e.g. law=paper)")
    parser.add_argument("--json", default="", help="append the result to this file")
    args = parser.parse_args()
    overrides = robot_overrides(args.r)
    with open("/proc/loadavg") as file:
        load_before = file.read().split()[:3]
    runs = [run_once(args, overrides, args.components) for _ in range(args.repeat)]
    with open("/proc/loadavg") as file:
        load_after = file.read().split()[:3]
    names = sorted({name for run in runs for name in run}, key=lambda n: (n != "total", n))
    medians = {name: statistics.median(run.get(name, 0.0) for run in runs) for name in names}
    print(f"{args.scenario} robots={args.robots} seed={args.seed} steps={args.warmup}+"
          f"{args.steps} repeat={args.repeat} {overrides or ''} load {' '.join(load_before)}"
          f" -> {' '.join(load_after)}")
    for name in names:
        values = " ".join(f"{run.get(name, 0.0):.3f}" for run in runs)
        print(f"  {name:28s} {medians[name]:7.3f} ms  ({values})")
    if args.json:
        with open(args.json, "a") as out:
            out.write(json.dumps({"scenario": args.scenario, "robots": args.robots,
                                  "steps": args.steps, "overrides": overrides,
                                  "load": [load_before, load_after], "median_ms": medians,
                                  "runs_ms": runs}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
