"""``scripts/swarm topics``: the live topics of a swarm (or a replay), and an echo of one.

The venv has no ros2cli, so this is the part of ``ros2 topic list -t`` / ``info`` / ``hz`` /
``echo`` a user of this project needs, built on rclpy's graph API
(``get_topic_names_and_types``, ``count_publishers``, ``get_publishers_info_by_topic``).

It joins the swarm of a run folder (``run.json``: domain and discovery server port; the
folder's ``dds/super_client.xml``) as a Fast DDS SUPER_CLIENT, which sees the whole graph where
a plain CLIENT only learns about the endpoints it matches (``docs/dds.md``). Rates are measured
by subscribing (raw bytes, best effort, which matches any publisher) to every listed topic for
``--window`` wall seconds. ``--echo TOPIC`` subscribes with the QoS the topic's publishers offer
(reliable if all of them are, transient local if all of them are, as ``ros2 topic echo`` picks
it) and prints each message as YAML.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from swarm_msgs_py import dds

if TYPE_CHECKING:
    import argparse


def _config(run_dir: Path) -> tuple[dds.DdsConfig, dict[str, str]]:
    info_path = run_dir / "run.json"
    if not info_path.exists():
        raise ValueError(f"{run_dir} is not a run or replay folder (no run.json)")
    info = json.loads(info_path.read_text())
    config = dds.DdsConfig(int(info["domain_id"]), int(info["server_port"]),
                           (run_dir / "dds").resolve())
    if not config.profile("super_client").exists():
        raise ValueError(f"{run_dir}: no DDS profiles in {config.profile_dir}")
    env = {**dds.environment(config, "super_client"),
           "ROS_LOG_DIR": str(run_dir / "logs" / "ros")}
    return config, env


class _Probe:
    """A private rclpy context with one node that looks at the graph."""

    def __init__(self, env: dict[str, str]) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        os.environ.update(env)  # read when the context starts
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("swarm_topics", context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float, stop) -> None:
        deadline = time.monotonic() + seconds
        while not stop.is_set() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.1, max(0.0, deadline -
                                                             time.monotonic())))

    def topics(self, wait: float, stop) -> list[tuple[str, list[str]]]:
        """The graph's topics once it has stopped growing for a second (at most ``wait`` s)."""
        deadline = time.monotonic() + wait
        seen: list[tuple[str, list[str]]] = []
        stable_since = time.monotonic()
        while not stop.is_set() and time.monotonic() < deadline:
            self.spin_for(0.2, stop)
            now = self.node.get_topic_names_and_types()
            if now != seen:
                seen, stable_since = now, time.monotonic()
            elif seen and time.monotonic() - stable_since > 1.0:
                break
        return seen

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def _message_class(type_name: str):
    from swarm_msgs_py import introspect

    try:
        return introspect.message_class(type_name)
    except ValueError:
        return None


def list_topics(probe: _Probe, wait: float, window: float, stop, show_hidden: bool) -> str:
    """A table: topic, type, publishers, subscribers, measured rate (Hz) over ``window`` s."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    found = [(t, types) for t, types in probe.topics(wait, stop)
             if show_hidden or t not in ("/rosout", "/parameter_events")]
    arrivals: dict[str, list[float]] = {t: [] for t, _ in found}
    if window > 0:
        best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        for topic, types in found:
            cls = _message_class(types[0]) if types else None
            if cls is None:
                continue
            probe.node.create_subscription(
                cls, topic, lambda _data, t=topic: arrivals[t].append(time.monotonic()),
                best_effort, raw=True)
        probe.spin_for(window, stop)
    rows = [("topic", "type", "pubs", "subs", "rate")]
    for topic, types in found:
        stamps = arrivals[topic]
        if window <= 0:
            rate = "-"
        elif len(stamps) >= 2 and stamps[-1] > stamps[0]:
            rate = f"{(len(stamps) - 1) / (stamps[-1] - stamps[0]):.1f} Hz"
        else:
            rate = f"{len(stamps)} msg"
        publishers = probe.node.count_publishers(topic)
        subscribers = probe.node.count_subscribers(topic) - (1 if window > 0 else 0)
        rows.append((topic, ",".join(types), str(publishers), str(max(subscribers, 0)), rate))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    return "\n".join(f"{r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}  {r[2]:>{widths[2]}}  "
                     f"{r[3]:>{widths[3]}}  {r[4]:>{widths[4]}}" for r in rows)


def echo_qos(publishers: list) -> object:
    """The QoS to echo with: reliable / transient local only if every publisher offers it."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    reliable = bool(publishers) and all(
        p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = bool(publishers) and all(
        p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    depth = max([p.qos_profile.depth for p in publishers] + [10])
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def echo(probe: _Probe, topic: str, wait: float, count: int | None, stop) -> int:
    """Print ``count`` messages of ``topic`` (None: until stopped). 2 if it has no publisher."""
    from swarm_msgs_py import introspect

    deadline = time.monotonic() + wait
    publishers: list = []
    while not stop.is_set() and time.monotonic() < deadline:
        probe.spin_for(0.2, stop)
        publishers = probe.node.get_publishers_info_by_topic(topic)
        if publishers:
            break
    if stop.is_set():
        return 0
    if not publishers:
        known = sorted(t for t, _ in probe.node.get_topic_names_and_types())
        print(f"swarm topics: no publisher of {topic} within {wait:.0f} s (topics seen: "
              f"{', '.join(known[:8]) or 'none'}{' ...' if len(known) > 8 else ''})",
              file=sys.stderr)
        return 2
    cls = _message_class(publishers[0].topic_type)
    if cls is None:
        print(f"swarm topics: {topic} has type {publishers[0].topic_type}, which is not "
              "installed here", file=sys.stderr)
        return 2
    printed = 0

    def show(message) -> None:
        nonlocal printed
        if count is not None and printed >= count:
            return
        print(introspect.message_to_yaml(message), "---", sep="\n", flush=True)
        printed += 1

    probe.node.create_subscription(cls, topic, show, echo_qos(publishers))
    while not stop.is_set() and (count is None or printed < count):
        probe.spin_for(0.2, stop)
    return 0


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``topics`` subcommand's options."""
    parser = sub.add_parser("topics", help="list the live topics (types, publishers, rates) "
                                           "or echo one; no ros2cli needed",
                            description=__doc__.split("\n\n")[0].replace("``", "`"))
    parser.add_argument("--run-dir", type=Path,
                        help="run or replay folder (default: ros2_ws/runs/latest)")
    parser.add_argument("--echo", metavar="TOPIC", help="print this topic's messages as YAML")
    parser.add_argument("--once", action="store_true", help="with --echo: one message")
    parser.add_argument("--count", type=int, help="with --echo: this many messages")
    parser.add_argument("--window", type=float, default=3.0,
                        help="wall s to measure rates over; 0: no rates (default: 3)")
    parser.add_argument("--wait", type=float, default=10.0,
                        help="wall s to wait for the graph / a publisher (default: 10)")
    parser.add_argument("--all", action="store_true",
                        help="also /rosout and /parameter_events")
    return parser


def main(args: argparse.Namespace) -> int:
    """``scripts/swarm topics``."""
    from swarm_cli.run import RUNS, _Stop

    run_dir = args.run_dir or (RUNS / "latest").resolve()
    count = 1 if args.once else args.count
    if count is not None and count < 1:
        print(f"swarm topics: --count must be >= 1, got {count}", file=sys.stderr)
        return 2
    try:
        _, env = _config(Path(run_dir))
    except ValueError as err:
        print(f"swarm topics: {err}", file=sys.stderr)
        return 2
    stop = _Stop()
    stop.install()
    probe = _Probe(env)
    try:
        if args.echo:
            return echo(probe, args.echo, args.wait, count, stop.event)
        if args.window > 0 and sys.stderr.isatty():
            print(f"looking at the graph, then measuring rates for {args.window:g} s ...",
                  file=sys.stderr, flush=True)
        table = list_topics(probe, args.wait, args.window, stop.event, args.all)
        if not stop.event.is_set():
            print(table, flush=True)
        return 0
    except BrokenPipeError:  # `scripts/swarm topics | head`: the reader has gone, so have we
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        probe.close()
