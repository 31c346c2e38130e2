"""A recorded lockstep run against its headless twin, frame by frame.

The headless runner is meant to be the ROS run minus the transport, to the bit
(``tests/integration/test_packed.py`` checks it on 6 robots). This checks it on any recorded run,
e.g. a packed swarm of 1 000, so that a long study made headless stands for that run::

    scripts/swarm run --robots 1000 --robots-per-process 50 --seed 1 --max-time 10 --no-stop \\
        --step-deadline 60 --params-file ros2_ws/params/large_swarm.yaml --run-dir /tmp/p1000
    .venv/bin/python scripts/study/twin.py /tmp/p1000 --robots 1000 --seed 1 \\
        -r lattice.still_motion=0.002 -r lattice.nucleation_steps=3000

Give the run's scenario, robot count and seed, and as ``-r`` the settings its params file set.
It prints the first step at which the two differ, or that they never did; exit code 1 if they
differ. A run with late answers (a robot held still for a step) is expected to differ.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import robot_overrides, study_scenario  # noqa: E402

from swarm_cli import bagread, headless  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path, help="a run folder (holding bag/)")
    parser.add_argument("--scenario", default="flat", help="name or path, as the run had it")
    parser.add_argument("--robots", type=int, default=0, help="0: the scenario's count")
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("-r", action="append", default=[], metavar="PARAM=VALUE",
                        help="RobotParams override, as study_headless.py takes it")
    args = parser.parse_args()
    scenario = study_scenario(args.scenario, args.seed, args.robots)
    following = headless.follow(headless.start(scenario, robot_overrides(args.r)),
                                bagread.frames(args.run_dir / "bag"))
    if following.difference is not None:
        print(f"equal for {following.steps} steps, then {following.difference}")
        return 1
    print(f"equal for all {following.steps} steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
