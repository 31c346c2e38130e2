"""Benchmark the robot law in the lockstep headless simulator: one or more seeds, one line each.

Example::

    .venv/bin/python scripts/study_headless.py --scenario flat --robots 30 --seeds 1-5 \
        --steps 1500 --every 250 -r dead_band=0.01 --save /tmp/flat30

Each seed prints progress every ``--every`` steps and a final summary line; ``--json`` appends
one JSON object per seed (metrics at the end, first step at which within5 >= 0.95, motion in
the last ``--still-window`` steps) to a file. ``--save PREFIX`` writes the final poses of each
seed to ``PREFIX_s<seed>.npy``. Noise is the scenario's (10% range, 0.02 rad) unless
``--noise`` says otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parent))

from swarm_cli import headless  # noqa: E402
from swarm_cli.run import resolve_scenario  # noqa: E402
from swarm_cli.spread import parse_seeds  # noqa: E402
from swarm_world.core.scenario import Scenario, Sensing, load_scenario  # noqa: E402


def robot_overrides(items: list[str]) -> dict:
    """``-r PARAM=VALUE`` items as RobotParams overrides; ``-r lattice.move_gain=3`` sets a
    law's setting (the robot node's parameter of that name)."""
    return headless.nested_overrides(headless.parse_setting(item) for item in items)


def study_scenario(name: str, seed: int, robots: int = 0) -> Scenario:
    """A scenario by name or path (as `scripts/swarm run` takes it), with seed and robot count."""
    scenario = load_scenario(resolve_scenario(name))
    return scenario.with_overrides(seed=seed, **({"robots": robots} if robots else {}))


def add_run_arguments(parser: argparse.ArgumentParser, scenario: str = "flat") -> None:
    """The arguments of a study of one headless run: --scenario, --robots, --seed and -r."""
    parser.add_argument("--scenario", default=scenario, help="flat, curved, obstacle or a path")
    parser.add_argument("--robots", type=int, default=0, help="0: the scenario's count")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("-r", action="append", default=[], metavar="PARAM=VALUE",
                        help="RobotParams override; lattice.<setting>=V for a law setting")


def start_run(args: argparse.Namespace) -> headless.HeadlessRun:
    """The headless run that :func:`add_run_arguments`' arguments describe, at step 0."""
    return headless.start(study_scenario(args.scenario, args.seed, args.robots),
                          robot_overrides(args.r))


def bond_stats(xy: np.ndarray, spacing: float) -> tuple[float, float]:
    """Mean and standard deviation of every bond (pair within 1.15 d_u), in d_u.

    Unlike the nearest-neighbour distance, which is the smallest of several and so reads short
    under any scatter, this shows a true compression or stretch of the lattice.
    """
    pairs = cKDTree(xy).query_pairs(1.15 * spacing, output_type="ndarray")
    if not len(pairs):
        return float("nan"), float("nan")
    lengths = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T) / spacing
    return float(lengths.mean()), float(lengths.std())


def metrics_of(state: headless.HeadlessRun) -> dict:
    """The world's metrics plus the bond statistics."""
    m = state.metrics()
    m["bond_mean"], m["bond_std"] = bond_stats(state.poses[:, :2], state.scenario.spacing)
    return m


def _summary(m: dict) -> str:
    wall = m["wall_row_mean"]
    return (f"within5={m['within5']:.2f} within1={m['within1']:.2f} "
            f"bond={m['bond_mean']:.3f}±{m['bond_std']:.3f} "
            f"coord={m['coordination_mean']:.2f} "
            f"holes={m['holes']} comp={m['components']} "
            f"wall={'-' if wall is None else f'{wall:.3f}'} mind={m['min_distance']:.2f} "
            f"contacts={m['contacts']}")


def run_seed(args: argparse.Namespace, seed: int, overrides: dict) -> dict:
    """One run; returns the final metrics plus convergence and stillness figures."""
    scenario = study_scenario(args.scenario, seed, args.robots)
    if args.noise is not None:
        scenario = scenario.with_overrides(
            sensing=Sensing(scenario.sensing.radius, args.noise, args.bearing_noise))
    state = headless.start(scenario, overrides)
    began = time.perf_counter()
    first95 = None
    moving = np.zeros(scenario.robots)  # steps with a nonzero command, last window
    modes: Counter[str] = Counter()  # the law's modes over the last window
    for _ in range(args.steps):
        state.advance()
        if state.step > args.steps - args.still_window:
            moving += [r.u != 0.0 or r.omega != 0.0 for r in state.last_results]
            modes.update(r.mode for r in state.last_results)
        check = args.every and state.step % args.every == 0
        if check or (first95 is None and state.step % 50 == 0):
            m = metrics_of(state)
            if first95 is None and m["within5"] >= 0.95:
                first95 = state.step
            if check and not args.quiet:
                rate = state.step / (time.perf_counter() - began)
                print(f"  seed {seed} step {state.step:5d} {_summary(m)} ({rate:.1f} st/s)",
                      flush=True)
    m = metrics_of(state)
    m.update(seed=seed, steps=args.steps, first95=first95,
             moving_share=float(np.mean(moving > 0)),
             moving_steps=float(np.mean(moving)) / max(args.still_window, 1),
             min_distance_run=state.min_distance / scenario.spacing, modes=dict(modes),
             seconds=time.perf_counter() - began)
    if args.save:
        np.save(f"{args.save}_s{seed}.npy", state.poses)
    return m


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="flat", help="flat, curved or obstacle")
    parser.add_argument("--robots", type=int, default=0, help="0: the scenario's count")
    parser.add_argument("--seeds", default="1", help="e.g. 1-5 or 1,3")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--every", type=int, default=250, help="progress period, steps")
    parser.add_argument("--noise", type=float, default=None, help="range sigma fraction")
    parser.add_argument("--bearing-noise", type=float, default=0.02, help="radians")
    parser.add_argument("--still-window", type=int, default=200,
                        help="steps at the end over which motion is counted")
    parser.add_argument("-r", action="append", default=[], metavar="PARAM=VALUE",
                        help="RobotParams override, repeatable; lattice.<setting>=V for a "
                             "law setting")
    parser.add_argument("--save", default="", help="prefix for final poses (.npy)")
    parser.add_argument("--json", default="", help="append per-seed results to this file")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    overrides = robot_overrides(args.r)
    results = []
    for seed in parse_seeds(args.seeds):
        m = run_seed(args, seed, overrides)
        results.append(m)
        print(f"seed {seed}: {_summary(m)} first95={m['first95']} "
              f"moving={m['moving_share']:.2f}/{m['moving_steps']:.2f} "
              f"mind_run={m['min_distance_run']:.2f} ({m['seconds']:.0f} s) {m['modes']}",
              flush=True)
        if args.json:
            with open(args.json, "a") as out:
                out.write(json.dumps({"scenario": args.scenario, "overrides": overrides,
                                      **m}) + "\n")
    within5 = [m["within5"] for m in results]
    print(f"ALL {args.scenario} n={results[0]['robots']} within5 mean={np.mean(within5):.3f} "
          f"min={np.min(within5):.2f} >=0.95: {sum(w >= 0.95 for w in within5)}/{len(within5)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
