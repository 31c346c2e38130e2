"""Fail robots in a settled swarm and watch the holes close, without ROS (a fast loop for the
repair rules; the measured figures come from ``scripts/swarm run --fail``).

Starts from the ground truth of a recorded run just before its failure (``--bag``, with the
failed robots from its summary), or from any step of it (``--at``), lets the fresh filters
settle, removes the robots, and prints holes, within +-5% and where the holes are.

    .venv/bin/python scripts/study/faults_headless.py --run ros2_ws/runs/faults-curved
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import inspect_robot  # noqa: E402
from study_headless import _summary, metrics_of, robot_overrides  # noqa: E402

from swarm_cli import bagread, headless  # noqa: E402
from swarm_world.core import metrics  # noqa: E402
from swarm_world.core.scenario import load_scenario  # noqa: E402


def frame_at(bag: Path, seconds: float) -> bagread.Frame:
    """The last ground-truth frame at or before ``seconds`` of sim time."""
    chosen = None
    for frame in bagread.frames(bag, every=10):
        if frame.stamp_ns * 1e-9 > seconds:
            break
        chosen = frame
    if chosen is None:
        raise SystemExit(f"{bag}: no frame before t = {seconds} s")
    return chosen


def holes_text(state: headless.HeadlessRun) -> str:
    xy = state.poses[:, :2]
    found = metrics.find_holes(xy, state.scenario.spacing, state.scenario.free_space)
    return " ".join(f"({h.centre[0]:.1f},{h.centre[1]:.1f} r{h.radius:.2f})" for h in found)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--run", type=Path, required=True, help="run folder of a --fail run")
    parser.add_argument("--at", type=float, default=None, help="start time, s (default: failure)")
    parser.add_argument("--settle", type=int, default=300, help="steps before the failure")
    parser.add_argument("--repair", type=int, default=900, help="steps after it")
    parser.add_argument("--replace", type=int, default=0, help="robots added after the repair")
    parser.add_argument("--after", type=int, default=600, help="steps after the addition")
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--fail", nargs="*", default=None, help="robot names (default: the run's)")
    parser.add_argument("-r", action="append", default=[])
    parser.add_argument("--inspect", type=float, nargs=2, action="append", default=[],
                        help="after the repair, show how the robot nearest X Y sees its sites")
    parser.add_argument("--plot", type=Path, default=None, help="PNG after the repair")
    parser.add_argument("--save", type=Path, default=None, help="poses after the repair (.npy)")
    args = parser.parse_args()
    summary = json.loads((args.run / "summary.json").read_text())
    run_info = json.loads((args.run / "run.json").read_text())
    faults = summary["faults"]
    failed = args.fail if args.fail is not None else faults["failed_robots"]
    start_time = args.at if args.at is not None else faults["failure_time"] - 0.5
    frame = frame_at(args.run / "bag", start_time)
    scenario = load_scenario(Path(run_info["scenario_file"]))
    poses = np.column_stack((frame.xy, frame.yaw))
    state = headless.start(scenario, robot_overrides(args.r), poses=poses)
    # The world names robots by index; map the recorded names onto them.
    by_name = dict(zip(frame.names, state.world.names))
    print(f"start t={frame.stamp_ns * 1e-9:.1f}s robots={len(frame.names)} "
          f"{_summary(metrics_of(state))}", flush=True)

    def steps(count: int, label: str) -> None:
        for _ in range(count):
            state.advance()
            if state.step % args.every == 0:
                print(f"{label} step {state.step} {_summary(metrics_of(state))} "
                      f"holes@ {holes_text(state)}", flush=True)

    steps(args.settle, "settle")
    for name in failed:
        state.world.remove(by_name[name])
        del state.cores[by_name[name]]
    print(f"failed {failed}: {_summary(metrics_of(state))} holes@ {holes_text(state)}", flush=True)
    steps(args.repair, "repair")
    for near in args.inspect:
        inspect_robot.show(state, near)
    if args.plot:
        from swarm_cli import analysis
        analysis.plot_configuration(args.plot, scenario, state.poses[:, :2],
                                    f"after repair, step {state.step}")
    if args.save:
        np.save(args.save, state.poses)
    if args.replace:
        new = state.world.spawn(args.replace)
        params = headless.robot_params_for(scenario, **robot_overrides(args.r))
        for index, name in enumerate(new):
            state.cores[name] = headless.RobotCore(dataclasses.replace(
                params, seed=headless.robot_seed(scenario, 1000 + index)))
        steps(args.after, "added")
        xy = state.poses[:, :2]
        nearest = metrics.nearest_distances(xy)
        rows = [state.world.names.index(n) for n in new]
        ok = np.all(np.abs(nearest[rows] / scenario.spacing - 1) <= 0.05, axis=1)
        print(f"new robots within5: {ok.mean():.2f} ({nearest[rows].round(3).tolist()})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
