"""Where a robot process's CPU goes under ROS, from runs of ``--robot-kind timed``.

    scripts/swarm run --robots 120 --no-stop --max-time 20 --robot-kind timed-echo --run-dir A
    scripts/swarm run --robots 120 --no-stop --max-time 20 --robot-kind timed --run-dir B
    .venv/bin/python scripts/study/cpu_split.py A B

Prints, per run, the robots' mean CPU per step by part (milliseconds; what each part is:
``scripts/swarm_cli/robot_timing.py``) and the world's step median from ``summary.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm_cli import robot_timing  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders")
    args = parser.parse_args()
    for run in args.runs:
        try:
            split = robot_timing.summarize(run)
        except ValueError as error:
            print(error, file=sys.stderr)
            return 2
        world = json.loads((run / "summary.json").read_text()).get("world", {})
        executor = split["main_ms"] - split["callbacks_ms"]
        middleware = split["process_ms"] - split["main_ms"]
        print(f"{run}: {split['robots']} robots, {split['steps']:.0f} steps each; step median "
              f"{world.get('step_wall_median_ms', '?')} ms")
        print(f"  process {split['process_ms']:.3f} ms = main thread {split['main_ms']:.3f} "
              f"(callbacks {split['callbacks_ms']:.3f} + executor {executor:.3f}) + other "
              f"threads {middleware:.3f}")
        print("  in the callbacks: " + ", ".join(
            f"{part} {split[part + '_ms']:.3f}"
            for part in robot_timing.CALLBACK_PARTS))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
