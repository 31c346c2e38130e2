"""When would a run stop as converged, for each of several stillness settings? Headless.

Runs a scenario headless (the ROS run, to the bit) and feeds the world's own converged-stop
bookkeeping (``swarm_world.core.stopping``) every ``metrics_every`` steps, as the world does,
one clock per setting; the defaults are the world's (``ros2_ws/params/world.yaml``). Prints,
for each setting, the sim time at which the run would have stopped and the metrics then; the
run goes on until every setting has stopped or ``--steps`` is reached.

    .venv/bin/python scripts/study/stop_rule.py --scenario flat --seed 1
    .venv/bin/python scripts/study/stop_rule.py --seed 3 --settings 0.01:1.0 0.05:0.95 \
        --converged-holes -1
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import add_run_arguments, start_run  # noqa: E402

from swarm_cli.run import world_defaults  # noqa: E402
from swarm_world.core.stopping import ConvergenceClock, StopRule  # noqa: E402


def parse_setting(text: str) -> tuple[float, float]:
    """'DISTANCE:SHARE' (d_u, share of robots) as two floats."""
    try:
        distance, share = (float(part) for part in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a setting is DISTANCE:SHARE, e.g. 0.05:0.95, "
                                         f"not {text!r}") from None
    return distance, share


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_arguments(parser)
    parser.add_argument("--steps", type=int, default=3000, help="at most this many steps")
    parser.add_argument("--settings", nargs="+", type=parse_setting,
                        default=[(0.01, 1.0), (0.03, 0.95), (0.05, 0.95), (0.1, 0.95)],
                        metavar="DISTANCE:SHARE",
                        help="still_distance (d_u) and still_share of each clock")
    world = world_defaults()
    parser.add_argument("--converged-share", type=float, default=world["converged_share"])
    parser.add_argument("--converged-holes", type=int, default=world["converged_holes"],
                        help="-1: any")
    parser.add_argument("--settle-time", type=float, default=world["settle_time"], help="sim s")
    parser.add_argument("--every", type=int, default=world["metrics_every"],
                        help="steps between updates")
    args = parser.parse_args()
    state = start_run(args)
    du = state.scenario.spacing
    clocks = {setting: ConvergenceClock(StopRule(args.converged_share, args.converged_holes,
                                                 args.settle_time, setting[0] * du, setting[1]))
              for setting in args.settings}
    waiting = dict(clocks)
    while state.step < args.steps and waiting:
        for _ in range(args.every):
            state.advance()
        now = state.time
        metrics = state.metrics()
        xy = state.poses[:, :2]
        for setting, clock in list(waiting.items()):
            clock.update(now, metrics["within5"], metrics["holes"], xy)
            if clock.settled(now):
                del waiting[setting]
                print(f"{args.scenario} seed {args.seed}, still {setting[0]} d_u for "
                      f"{setting[1]:.2f}: stops at t = {now:.1f} s (step {state.step}); within "
                      f"±5% {metrics['within5']:.2f}, holes {metrics['holes']}, smallest "
                      f"distance {metrics['min_distance']:.2f} d_u, coordination "
                      f"{metrics['coordination_mean']:.2f}", flush=True)
        if state.step % 500 < args.every:
            print(f"  t = {now:.0f} s: within ±5% {metrics['within5']:.2f}, holes "
                  f"{metrics['holes']}", flush=True)
    for setting in waiting:
        print(f"{args.scenario} seed {args.seed}, still {setting[0]} d_u for {setting[1]:.2f}: "
              f"no stop by step {state.step}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
