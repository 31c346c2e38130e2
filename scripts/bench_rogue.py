"""What a rogue publisher flooding ``/robot_0/cmd_vel`` costs the world's step.

Example::

    .venv/bin/python scripts/bench_rogue.py --repeats 3      # writes docs/bench/rogue.json

Starts ``scripts/swarm run --robots 4 --no-stop`` (lockstep, its own ROS_DOMAIN_ID and discovery
server, DDS on loopback: ``swarm_msgs_py.dds``), waits until the world steps, then starts one
rogue process that alternates ``--repeats`` times: ``--quiet`` s doing nothing, then ``--flood``
s publishing NaN, infinite and huge commands on ``/robot_0/cmd_vel`` at ``--rate`` a second
(and, as ``tests/integration/test_rogue.py`` does, one malformed reading on
``/robot_1/detections`` every 25 commands; ``--commands-only`` leaves those out). The rogue
also listens to the world's ``/diagnostics`` (2 a second: ``step`` and the world's own
``wall_time``), so the step rate of a window is the world's steps over the world's seconds
between the first and the last status received in it (the first second of each window is left
out). At every window's edges this script reads ``/proc``: the world's CPU time, split into its
Python thread and its DDS threads, the robots', the rogue's, and the whole machine's (so that
what other work ran on the machine meanwhile is in the record too).

A flood window is compared with the quiet window just before it: ``slowdown`` = 1 - flooded
rate / quiet rate. On two cores the rogue itself takes CPU from the world and the robots (it
publishes in Python); ``world_cpu_ms_per_step`` is what the flood costs the world itself.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "scripts"))

from swarm_cli import bench  # noqa: E402
from swarm_msgs_py import dds  # noqa: E402

ROGUE = r"""
import json, math, sys, time
import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, Twist
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from swarm_msgs_py import convert, messages, names, qos

repeats, quiet, flood, rate, readings_too = (int(sys.argv[1]), float(sys.argv[2]),
                                             float(sys.argv[3]), float(sys.argv[4]),
                                             sys.argv[5] == "1")
rclpy.init()
node = Node("rogue", start_parameter_services=False)
commands = node.create_publisher(Twist, "/robot_0/cmd_vel", qos.LOCKSTEP_QOS)
readings = node.create_publisher(PoseArray, "/robot_1/detections", qos.LOCKSTEP_QOS)
statuses = []
def on_status(message):
    status = messages.parse_status(message)
    if status is not None and status.get("phase") == "running":
        statuses.append((time.monotonic(), int(status["step"]), float(status["wall_time"])))
node.create_subscription(DiagnosticArray, names.STATUS_TOPIC, on_status, qos.STATUS_QOS)
executor = SingleThreadedExecutor()
executor.add_node(node)
bad_twists = [convert.encode_twist(math.nan, 0.0), convert.encode_twist(math.inf, -math.inf),
              convert.encode_twist(1e300, 1e9), convert.encode_twist(0.1, math.nan)]
frame = "robot_1/base_link"
bad_readings = [convert.encode_pose_array(0, frame, np.array([[math.nan, 1.0]])),
                convert.encode_pose_array(0, "world", np.array([[1.0, 1.0]])),
                convert.encode_pose_array(0, frame, np.zeros((5000, 2))),
                convert.encode_pose_array(0, frame, np.array([[1e5, 0.0]]))]
deadline = time.monotonic() + 20
while ((commands.get_subscription_count() == 0 or not statuses)
       and time.monotonic() < deadline):
    executor.spin_once(timeout_sec=0.05)

def window(phase, index, seconds):
    print(json.dumps({"edge": "begin", "phase": phase, "index": index}), flush=True)
    start = time.monotonic()
    first = len(statuses)
    sent = 0
    next_spin = start
    while (now := time.monotonic()) - start < seconds:
        if phase == "quiet":
            executor.spin_once(timeout_sec=0.05)
            continue
        if now >= next_spin:  # statuses, 50 times a second
            executor.spin_once(timeout_sec=0)
            next_spin = now + 0.02
        if sent > rate * (now - start):
            time.sleep(0.0005)
            continue
        commands.publish(bad_twists[sent % 4])
        if readings_too and sent % 25 == 0:
            readings.publish(bad_readings[(sent // 25) % 4])
        sent += 1
    end = time.monotonic()
    inside = [s for s in statuses[first:] if start + 1.0 <= s[0] <= end]
    result = {"edge": "end", "phase": phase, "index": index, "seconds": round(end - start, 2),
              "sent_per_s": round(sent / (end - start)), "statuses": len(inside)}
    if len(inside) >= 2 and inside[-1][2] > inside[0][2]:
        result["steps"] = inside[-1][1] - inside[0][1]
        result["steps_per_s"] = round(result["steps"] / (inside[-1][2] - inside[0][2]), 2)
    print(json.dumps(result), flush=True)

for index in range(repeats):
    window("quiet", index, quiet)
    window("flood", index, flood)
node.destroy_node()
rclpy.try_shutdown()
"""


def _seconds(stat: str) -> float:
    return bench.stat_cpu_ticks(stat) / bench.CLOCK_TICKS


def process_cpu(pid: int) -> float:
    """User + system CPU seconds of a process (all its threads); NaN once it is gone."""
    try:
        return _seconds(Path(f"/proc/{pid}/stat").read_text())
    except OSError:
        return float("nan")


def thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds per thread kind of a process: the Python thread ("python", the main
    thread), Fast DDS's threads ("dds": dds.udp.*, dds.ev.*, ...), the rest ("other")."""
    kinds = {"python": 0.0, "dds": 0.0, "other": 0.0}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            comm = (task / "comm").read_text().strip()
            seconds = _seconds((task / "stat").read_text())
        except OSError:
            continue
        kind = "python" if task.name == str(pid) else "dds" if comm.startswith("dds.") \
            else "other"
        kinds[kind] += seconds
    return kinds


def sample(world: int, robots: list[int], rogue: int) -> dict:
    return {"t": time.monotonic(), "world": process_cpu(world), "world_threads": thread_cpu(world),
            "robots": sum(process_cpu(p) for p in robots), "rogue": process_cpu(rogue),
            "machine": bench.machine_busy()[0] / bench.CLOCK_TICKS,
            "loadavg": Path("/proc/loadavg").read_text().split()[0]}


def window_figures(begin: dict, end: dict, result: dict) -> dict:
    seconds = end["t"] - begin["t"]
    steps = result.get("steps_per_s", 0.0) * seconds  # steps in the whole window, estimated
    ours = sum(end[k] - begin[k] for k in ("world", "robots", "rogue"))
    figures = {
        "phase": result["phase"], "index": result["index"],
        "steps_per_s": result.get("steps_per_s"), "sent_per_s": result["sent_per_s"],
        "world_cpu_share": round((end["world"] - begin["world"]) / seconds, 3),
        "world_cpu_ms_per_step": round(1e3 * (end["world"] - begin["world"]) / steps, 2)
        if steps else None,
        "robots_cpu_share": round((end["robots"] - begin["robots"]) / seconds, 3),
        "rogue_cpu_share": round((end["rogue"] - begin["rogue"]) / seconds, 3),
        # The rest of the machine's busy time: other work on the machine (cores, not %).
        "others_cpu_share": round((end["machine"] - begin["machine"] - ours) / seconds, 3),
        "loadavg_at_end": float(end["loadavg"]),
    }
    for kind in ("python", "dds", "other"):
        used = end["world_threads"][kind] - begin["world_threads"][kind]
        figures[f"world_{kind}_ms_per_step"] = round(1e3 * used / steps, 2) if steps else None
    return figures


def stop(process: subprocess.Popen, grace: float) -> None:
    """SIGINT to the process group, then SIGKILL after ``grace`` s (by process group id)."""
    if process.poll() is not None:
        return
    os.killpg(process.pid, signal.SIGINT)
    try:
        process.wait(grace)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(30)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quiet", type=float, default=10.0, help="s without flood per repeat")
    parser.add_argument("--flood", type=float, default=10.0, help="s of flood per repeat")
    parser.add_argument("--rate", type=float, default=5000.0, help="commands per second")
    parser.add_argument("--commands-only", action="store_true",
                        help="flood cmd_vel only (no malformed readings to robot_1)")
    parser.add_argument("--seed", type=int, default=9)
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "bench" / "rogue.json")
    parser.add_argument("--label", default="", help="a note stored with the result")
    parser.add_argument("--keep", action="store_true", help="keep the run folder (its bag, logs)")
    args = parser.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="bench-rogue-"))
    run_dir = work / "run"
    orchestrator = subprocess.Popen(
        [sys.executable, str(REPO / "scripts" / "swarm"), "run", "--run-dir", str(run_dir),
         "--robots", str(args.robots), "--no-stop", "--max-time", "100000", "--seed",
         str(args.seed)],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
        start_new_session=True)
    rogue = None
    windows = []
    started = datetime.now(UTC).isoformat(timespec="seconds")
    try:
        log = run_dir / "logs" / "world.log"
        deadline = time.monotonic() + 180
        while not (log.exists() and "stepping" in log.read_text()):
            if orchestrator.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"bench_rogue: the swarm did not start stepping ({run_dir})")
            time.sleep(0.2)
        time.sleep(3.0)  # past the first steps (the first waits for every robot's answer)
        pids = {name: int(entry["pid"]) for name, entry in
                json.loads((run_dir / "pids.json").read_text()).items()}
        world = pids["world"]
        robots = [pid for name, pid in pids.items() if name.startswith("robot_")]
        info = json.loads((run_dir / "run.json").read_text())
        config = dds.DdsConfig(info["domain_id"], info["server_port"], run_dir / "dds")
        rogue = subprocess.Popen(
            [sys.executable, "-c", ROGUE, str(args.repeats), str(args.quiet), str(args.flood),
             str(args.rate), "0" if args.commands_only else "1"],
            cwd=REPO, env={**dds.environment(config, "client"), "ROS_LOG_DIR": str(work / "ros")},
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            start_new_session=True)
        begin = None
        for line in rogue.stdout:
            try:
                edge = json.loads(line)
            except ValueError:
                print(line.rstrip(), file=sys.stderr)
                continue
            now = sample(world, robots, rogue.pid)
            if edge["edge"] == "begin":
                begin = now
                continue
            figures = window_figures(begin, now, edge)
            windows.append(figures)
            print(json.dumps(figures), flush=True)
        rogue.wait(30)
    finally:
        if rogue is not None and rogue.poll() is None:
            os.killpg(rogue.pid, signal.SIGKILL)
            rogue.wait(30)
        stop(orchestrator, 90)
        if args.keep:
            print(f"run folder kept: {run_dir}", file=sys.stderr)
        else:
            shutil.rmtree(work, ignore_errors=True)

    repeats = []
    for quiet, flood in zip(windows[0::2], windows[1::2]):
        if quiet["steps_per_s"] and flood["steps_per_s"] is not None:
            repeats.append({"steps_per_s_quiet": quiet["steps_per_s"],
                            "steps_per_s_flood": flood["steps_per_s"],
                            "slowdown": round(1 - flood["steps_per_s"] / quiet["steps_per_s"],
                                              3),
                            "world_cpu_ms_per_step_quiet": quiet["world_cpu_ms_per_step"],
                            "world_cpu_ms_per_step_flood": flood["world_cpu_ms_per_step"],
                            "others_cpu_share": max(quiet["others_cpu_share"],
                                                    flood["others_cpu_share"])})
    slowdowns = [r["slowdown"] for r in repeats]
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    result = {
        "command": "scripts/bench_rogue.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "started_utc": started, "commit": commit, "label": args.label,
        "cores": os.cpu_count(), "robots": args.robots, "rate": args.rate,
        "quiet_s": args.quiet, "flood_s": args.flood,
        "readings_flood": not args.commands_only,
        "slowdown_median": round(statistics.median(slowdowns), 3) if slowdowns else None,
        "slowdown_min": min(slowdowns, default=None), "slowdown_max": max(slowdowns, default=None),
        "repeats": repeats, "windows": windows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"slowdown median {result['slowdown_median']} (min {result['slowdown_min']}, "
          f"max {result['slowdown_max']}) over {len(repeats)} repeats: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
