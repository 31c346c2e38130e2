"""What recording costs the world's step: the world node's per-step work, headless, with no bag,
with the bag written inline on the step path (``BagWriter``, as before), and with the bag on a
writer thread (``BagRecorder``, what the world node does).

Example::

    nice -n 10 .venv/bin/python scripts/bench_bag.py --robots 100 --steps 150 --repeats 2

First the robots' answers for every step are computed once with the real robot cores (so every
mode replays the same run). Then, per mode, a fresh ``World`` does what ``world_node`` does on
the step path: encode and record ``/clock``, every robot's ``border`` and ``detections``, the
ground truth, markers every 10 steps and a status every 5; then it waits ``--idle`` s (in the
ROS system the world waits for the robots' answers: 0.25-0.4 s per step at 100 robots, see
docs/results.md; the writer thread works in that time); then it encodes and records every
robot's ``cmd_vel`` and ``neighbours``, sets the commands and integrates. The time of the
world's work (not the idle wait) is measured per step, as wall time (what the step takes,
waits for the interpreter lock included) and as the main thread's CPU time (its own work,
whatever else the machine runs); and the whole process's CPU time per step, the writer thread
and the close included. Modes alternate, ``--repeats`` times, so that a load change on
the machine falls on all of them. No ROS graph, no DDS.
"""

from __future__ import annotations

import argparse
import pickle
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from rclpy.serialization import serialize_message

sys.path.insert(0, str(Path(__file__).resolve().parent))

from swarm_cli import headless  # noqa: E402
from swarm_cli.run import resolve_scenario  # noqa: E402
from swarm_msgs_py import convert, messages, names  # noqa: E402
from swarm_world.bag import BagWriter  # noqa: E402
from swarm_world.core.scenario import load_scenario  # noqa: E402
from swarm_world.core.world import World  # noqa: E402
from swarm_world.recorder import BagRecorder  # noqa: E402

TYPES = {names.DETECTIONS: "geometry_msgs/msg/PoseArray",
         names.BORDER: "geometry_msgs/msg/PoseArray",
         names.CMD_VEL: "geometry_msgs/msg/Twist",
         names.NEIGHBOURS: "geometry_msgs/msg/PoseArray"}


def answers(scenario, steps: int) -> list[list[tuple[float, float, np.ndarray]]]:
    """Every robot's (u, omega, chosen neighbours) for every step, from the real cores."""
    state = headless.start(scenario)
    found = []
    for _ in range(steps):
        state.advance()
        found.append([(r.u, r.omega, np.array([p for p in (r.s1, r.s2) if p is not None])
                       .reshape(-1, 2)) for r in state.last_results])
    return found


def open_bag(mode: str, folder: Path, robots: list[str]):
    if mode == "off":
        return None
    bag = BagRecorder(folder) if mode == "thread" else BagWriter(folder)
    bag.add_topic(names.CLOCK_TOPIC, "rosgraph_msgs/msg/Clock")
    bag.add_topic(names.GROUND_TRUTH_TOPIC, "geometry_msgs/msg/PoseArray")
    bag.add_topic(names.MARKERS_TOPIC, "visualization_msgs/msg/MarkerArray")
    bag.add_topic(names.STATUS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray")
    for name in robots:
        for topic, type_name in TYPES.items():
            bag.add_topic(names.robot_topic(name, topic), type_name)
    return bag


def run(mode: str, scenario, replies, idle: float, folder: Path) -> dict:
    world = World(scenario)
    robots = list(world.names)
    frames = {n: names.base_link_frame(n) for n in robots}
    topics = {n: {t: names.robot_topic(n, t) for t in TYPES} for n in robots}
    process_began = time.process_time()
    bag = open_bag(mode, folder, robots)

    def record(topic: str, data: bytes, stamp: int) -> None:
        if bag is not None:
            bag.write(topic, stamp, data)

    step_times = []
    cpu_times = []
    for step, reply in enumerate(replies):
        began = time.perf_counter()
        cpu = time.thread_time()
        stamp = world.stamp_ns
        record(names.CLOCK_TOPIC, convert.encode_clock(stamp), stamp)
        for name, reading in world.sense().items():
            border = convert.encode_pose_array(stamp, frames[name], reading.border_feet,
                                               reading.border_tangents)
            detections = convert.encode_pose_array(stamp, frames[name], reading.detections)
            record(topics[name][names.BORDER], border, stamp)
            record(topics[name][names.DETECTIONS], detections, stamp)
        poses = world.poses()
        record(names.GROUND_TRUTH_TOPIC, convert.encode_pose_array(
            stamp, names.WORLD_FRAME, poses[:, :2], poses[:, 2]), stamp)
        if step % 10 == 0:
            record(names.MARKERS_TOPIC, serialize_message(messages.swarm_markers(
                stamp, robots, poses[:, :2], poses[:, 2], scenario.body.radius,
                scenario.border_rings())), stamp)
        if step % 5 == 0:
            record(names.STATUS_TOPIC, serialize_message(messages.status_message(
                stamp, {"phase": "running", "step": step})), stamp)
        first = time.perf_counter() - began
        first_cpu = time.thread_time() - cpu
        time.sleep(idle)  # the robots think
        began = time.perf_counter()
        cpu = time.thread_time()
        for name, (u, omega, chosen) in zip(robots, reply, strict=True):
            record(topics[name][names.CMD_VEL], convert.encode_twist(u, omega), stamp)
            record(topics[name][names.NEIGHBOURS],
                   convert.encode_pose_array(stamp, frames[name], chosen), stamp)
            world.set_command(name, u, omega)
        world.advance()
        step_times.append(first + time.perf_counter() - began)
        cpu_times.append(first_cpu + time.thread_time() - cpu)
    began = time.perf_counter()
    dropped = 0
    if bag is not None:
        bag.close()
        dropped = getattr(bag, "dropped", 0)
        size = bag.path.stat().st_size
    else:
        size = 0
    return {"step_ms": [1000 * t for t in step_times], "cpu_ms": [1000 * t for t in cpu_times],
            "close_s": time.perf_counter() - began,
            "process_cpu_ms": 1000 * (time.process_time() - process_began) / len(replies),
            "dropped": dropped, "bytes": size}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="flat")
    parser.add_argument("--robots", type=int, default=100)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--idle", type=float, default=0.1,
                        help="wall s per step the world waits for the robots (default 0.1)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--answers", type=Path,
                        help="keep the robots' answers in this pickle (reused if it exists)")
    args = parser.parse_args()
    scenario = load_scenario(resolve_scenario(args.scenario)).with_overrides(robots=args.robots)
    began = time.perf_counter()
    if args.answers and args.answers.exists():
        replies = pickle.loads(args.answers.read_bytes())[:args.steps]
    else:
        replies = answers(scenario, args.steps)
        if args.answers:
            args.answers.write_bytes(pickle.dumps(replies))
    if len(replies) < args.steps or len(replies[0]) != args.robots:
        raise SystemExit(f"bench_bag: {args.answers} holds another run; delete it")
    print(f"{args.robots} robots, {args.steps} steps: answers ready in "
          f"{time.perf_counter() - began:.0f} s; idle {args.idle} s per step", flush=True)
    results: dict[str, list[dict]] = {"off": [], "inline": [], "thread": []}
    with tempfile.TemporaryDirectory() as scratch:
        for repeat in range(args.repeats):
            for mode in results:
                result = run(mode, scenario, replies, args.idle,
                             Path(scratch) / f"{mode}{repeat}")
                results[mode].append(result)
                print(f"  {mode:6s} run {repeat + 1}: median step "
                      f"{statistics.median(result['step_ms']):.2f} ms wall, "
                      f"{statistics.median(result['cpu_ms']):.2f} ms CPU", flush=True)
    def median(mode: str, key: str) -> float:
        return statistics.median([t for r in results[mode] for t in r[key]])

    print(f"\nworld step work (sense, encode, record, integrate), {args.robots} robots, "
          f"{4 * args.robots + 4} messages per step, {args.repeats} x {args.steps} steps a mode:")
    print("mode    wall median ms  p95 ms  vs off   CPU median ms  vs off   process CPU ms  "
          "close s  dropped  MB")
    for mode, runs in results.items():
        wall = median(mode, "step_ms")
        cpu = median(mode, "cpu_ms")
        p95 = float(np.percentile([t for r in runs for t in r["step_ms"]], 95))
        wall_change = 100 * (wall / median("off", "step_ms") - 1)
        cpu_change = 100 * (cpu / median("off", "cpu_ms") - 1)
        print(f"{mode:7s} {wall:14.2f} {p95:7.2f} {wall_change:+6.1f}%"
              f" {cpu:14.2f} {cpu_change:+6.1f}%"
              f" {statistics.median(r['process_cpu_ms'] for r in runs):15.2f}"
              f" {max(r['close_s'] for r in runs):9.2f} {sum(r['dropped'] for r in runs):8d}"
              f" {runs[-1]['bytes'] / 1e6:5.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
