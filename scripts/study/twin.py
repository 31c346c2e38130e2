"""A recorded lockstep run against its headless twin, frame by frame.

The headless runner is meant to be the ROS run minus the transport, to the bit
(``tests/integration/test_packed.py`` checks it on 6 robots). This checks it on any recorded run,
e.g. a packed swarm of 1 000, so that a long study made headless stands for that run::

    scripts/swarm run --robots 1000 --robots-per-process 50 --seed 1 --max-time 10 --no-stop \\
        --step-deadline 60 --params-file ros2_ws/params/large_swarm.yaml --run-dir /tmp/p1000
    .venv/bin/python scripts/study/twin.py /tmp/p1000

Everything the twin needs comes from the run folder: the scenario, robot count, seed and range
noise from ``summary.json``, the robot parameters the nodes ran with from ``params/robot.yaml``.
It prints the first step at which the two differ, or that they never did; exit code 1 if they
differ. A run with late answers (a robot held still for a step) is expected to differ.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm_cli import bagread, headless  # noqa: E402
from swarm_cli.run import RunOptions, load_run_scenario  # noqa: E402
from swarm_robot.core.robot import NODE_ONLY_PARAMETERS  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path, help="a run folder (summary.json, params/, bag/)")
    args = parser.parse_args()
    summary = json.loads((args.run_dir / "summary.json").read_text())
    _, scenario = load_run_scenario(RunOptions(
        scenario=summary["scenario_file"], robots=summary["robots"], seed=summary["seed"],
        noise=summary["range_noise"]))
    ran_with = yaml.safe_load((args.run_dir / "params" / "robot.yaml").read_text())
    robot = {name: value for name, value in ran_with["/**"]["ros__parameters"].items()
             if name not in NODE_ONLY_PARAMETERS}  # the seed is replaced per robot
    following = headless.follow(headless.start(scenario, robot),
                                bagread.frames(args.run_dir / "bag"))
    if following.difference is not None:
        print(f"equal for {following.steps} steps, then {following.difference}")
        return 1
    print(f"equal for all {following.steps} steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
