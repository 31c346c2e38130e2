"""Run a headless scenario to a step, then show how one robot's law sees the world.

    .venv/bin/python scripts/study/inspect_robot.py --robots 30 --seed 2 --steps 900 \
        --near 1.0 1.2 [-r dead_band=0.002]

Prints, for the robot nearest to ``--near`` (world metres): its mode, its site survey (own site,
score, occupants) and its candidate moves, from its own filtered estimate.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import robot_overrides, study_scenario  # noqa: E402

from swarm_cli import headless  # noqa: E402
from swarm_robot.core import lattice_law as law_module  # noqa: E402


def show(state: headless.HeadlessRun, near: tuple[float, float]) -> None:
    """Print how the robot nearest to ``near`` (world metres) sees its sites, and its choices."""
    from swarm_robot.core.estimator import BorderEstimate
    from swarm_robot.core.law import Perception
    poses = state.poses
    names = state.world.names
    i = int(np.argmin(np.hypot(*(poses[:, :2] - np.asarray(near)).T)))
    core = state.cores[names[i]]
    result = state.last_results[i]
    law = core.law
    print(f"robot {i} at {poses[i, :2].round(3)} yaw {poses[i, 2]:.2f} mode={result.mode} "
          f"target={None if result.target is None else result.target.round(3)} "
          f"claim={law._claim} resting={law._resting}")
    estimate = core.neighbours.estimate()
    # The border as the world sees it (noise-free) stands in for the robot's filter.
    reading = state.world.sense()[names[i]]
    border = BorderEstimate(reading.border_feet, reading.border_tangents,
                            np.hypot(*reading.border_feet.T))
    perception = Perception(estimate, border)
    borders = law_module.border_lines(perception, law.params)
    fit = law_module.fit_lattice(estimate.positions, borders, law.params)
    sites = law_module.survey(fit, estimate.positions, borders, law.params)
    avail = sites.available() & sites.visible
    print(f"  fit order={fit.order:.2f} aligned={fit.aligned is not None} "
          f"own={sites.own} score_own={sites.score[0]} available_own="
          f"{sites.available()[0]} slack_own={sites.slack[0]:.2f} "
          f"migration={law._migration(sites, avail, borders)}")
    for k in np.argsort(np.hypot(*sites.positions.T))[:19]:
        print(f"  site {k:2d} at {sites.positions[k].round(2)} occ={sites.occupant[k]} "
              f"slack={sites.slack[k]:.2f} border={sites.border[k]} vis={sites.visible[k]} "
              f"avail={avail[k]} score={sites.score[k]}")
    print(f"  sigmas mean {estimate.sigmas.mean():.4f}")


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="flat")
    parser.add_argument("--robots", type=int, default=0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--near", type=float, nargs=2, action="append", required=True)
    parser.add_argument("-r", action="append", default=[])
    args = parser.parse_args()
    scenario = study_scenario(args.scenario, args.seed, args.robots)
    overrides = robot_overrides(args.r)
    state = headless.start(scenario, overrides)
    for _ in range(args.steps):
        state.advance()
    for near in args.near:
        show(state, near)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
