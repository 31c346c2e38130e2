"""``scripts/swarm replay BAG``: republish a recorded run with its original timing, like
``ros2 bag play``.

Every recorded topic (or those of ``--topics``) gets an rclpy publisher of its recorded type and
the QoS its recorded publisher offered (the bag's ``offered_qos_profiles``: reliable or best
effort, volatile or transient local, depth), and the recorded CDR bytes are published as they
are (``Publisher.publish`` takes ``bytes`` and hands them to ``publish_raw``): nothing is
deserialized, so a replay puts on the wire exactly what the world put there.

Timing. Messages go out in log-time order; a message logged ``Δ`` after the window's start is
published ``Δ / rate`` wall seconds after playback starts. The world logs by sim time, so at
``--rate 1`` one sim second takes one wall second. In lockstep every message of a step has the
same log time: they go out in one burst.

``/clock``. By default the recorded ``/clock`` is republished, one message per step, with the
step's sim time: it is exactly the time the other messages are stamped with, so a consumer with
``use_sim_time`` (RViz, ``ros2 topic echo`` of stamped data) sees the run as it was.
``--clock-hz HZ`` instead synthesizes ``/clock`` at HZ wall hertz from the playback position
(what ``ros2 bag play --clock HZ`` does), and drops the recorded one; that is also what happens
when the bag has no ``/clock``. ``--no-clock`` publishes none. A ``--loop`` jumps back in time
at every restart (RViz notices and resets, as with ``ros2 bag play --loop``).

Starting mid-bag. With ``--start S``, transient-local topics (roster, markers, events) first get
the messages recorded before S, at once, so that a late subscriber still learns the roster and
the borders, as it would have from the live world.

DDS. A replay is a swarm process like any other (``swarm_msgs_py.dds``: loopback only, a Fast
DDS discovery server). By default it starts its own: a replay folder
(``ros2_ws/runs/<time>-replay``, or ``--out``) gets the profiles, ``run.json`` (domain and
server port, as a run's), ``ros2_env.sh`` and ``pids.json``, and ``scripts/swarm topics
--run-dir <folder>`` or ``source <folder>/ros2_env.sh`` join it. ``--join RUN`` publishes into
the DDS of an existing run folder instead (its ``run.json``): only useful when that run's world
is gone, since the replay would otherwise publish beside the live world.
"""

from __future__ import annotations

import datetime
import json
import random
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from swarm_msgs_py import dds, names

if TYPE_CHECKING:
    import argparse

    from swarm_cli.bagread import RecordedTopic

LATE_WARNING_S = 1.0  # a replay this far behind its schedule says so on the status line
DRAIN_S = 5.0  # at the end, wall s to wait for reliable subscribers to acknowledge everything


@dataclass(frozen=True)
class ReplayOptions:
    """What ``scripts/swarm replay`` was asked to do.

    Attributes:
        bag: bag folder, its .mcap file, or a run folder holding ``bag/``.
        rate: playback speed factor (2 = twice as fast as recorded).
        loop: start over at the end, until stopped.
        start: start of the window, seconds of log time from the bag's first message.
        end: end of the window (exclusive), seconds from the bag's first message.
        topics: topics to replay (empty: all); /clock is added unless ``clock`` is "none".
        clock_hz: synthesize /clock at this many wall hertz instead of replaying the recorded
            one; None: the recorded one if the bag has it, else 10 Hz.
        no_clock: publish no /clock at all.
        delay: wall seconds between creating the publishers and the first message, so that
            subscribers can match (as ``ros2 bag play --delay``).
        join: a run folder whose DDS (``run.json``, ``dds/``) to publish into.
        domain_id: ROS_DOMAIN_ID of the replay's own DDS (default: random in 1..101).
        out: folder for the replay's own DDS profiles, logs and ``ros2_env.sh``.
        quiet: print only errors.
    """

    bag: Path
    rate: float = 1.0
    loop: bool = False
    start: float | None = None
    end: float | None = None
    topics: tuple[str, ...] = ()
    clock_hz: float | None = None
    no_clock: bool = False
    delay: float = 0.5
    join: Path | None = None
    domain_id: int | None = None
    out: Path | None = None
    quiet: bool = False


def find_bag(path: Path) -> Path:
    """The bag behind ``path``: a run folder's ``bag/``, a bag folder, or an .mcap file."""
    from swarm_cli import bagread

    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such bag or run folder")
    if path.is_dir() and (path / "bag").is_dir():
        path = path / "bag"
    bagread.mcap_path(path)  # raises if there is no .mcap
    return path


@dataclass(frozen=True)
class Plan:
    """What will be published: topics with types and QoS, the clock mode, the window (ns)."""

    topics: list[RecordedTopic]
    clock: str  # "recorded", "synthesized" or "none"
    clock_hz: float
    start_ns: int
    end_ns: int
    bag_start_ns: int
    bag_end_ns: int


def make_plan(bag: Path, options: ReplayOptions) -> Plan:
    """Check the options against the bag. Raises ``ValueError`` with one readable line."""
    from swarm_cli import bagread

    if not options.rate > 0:
        raise ValueError(f"--rate must be > 0, got {options.rate}")
    if options.clock_hz is not None and not options.clock_hz > 0:
        raise ValueError(f"--clock-hz must be > 0, got {options.clock_hz}")
    if options.delay < 0:
        raise ValueError(f"--delay must be >= 0 s, got {options.delay}")
    recorded = bagread.recorded_topics(bag)
    by_name = {t.topic: t for t in recorded}
    unknown = [t for t in options.topics if t not in by_name]
    if unknown:
        raise ValueError(f"{bag}: no topic {', '.join(unknown)} in this bag (it has "
                         f"{len(by_name)} topics; `scripts/swarm replay --list {bag}` shows "
                         "them)")
    has_clock = names.CLOCK_TOPIC in by_name
    if options.no_clock:
        clock = "none"
    elif options.clock_hz is not None or not has_clock:
        clock = "synthesized"
    else:
        clock = "recorded"
    wanted = set(options.topics) or set(by_name)
    wanted.discard(names.CLOCK_TOPIC)
    if clock == "recorded":
        wanted.add(names.CLOCK_TOPIC)
    selected = [t for t in recorded if t.topic in wanted]
    first, last = _bag_span(bag)
    start_ns = first + (_ns(options.start) if options.start is not None else 0)
    end_ns = first + _ns(options.end) if options.end is not None else last + 1
    if options.start is not None and options.start < 0:
        raise ValueError(f"--start must be >= 0 s, got {options.start}")
    if start_ns > last:
        raise ValueError(f"--start {options.start} s is past the bag's end "
                         f"({(last - first) * 1e-9:.1f} s)")
    if end_ns <= start_ns:
        raise ValueError(f"--end ({options.end} s) must come after --start "
                         f"({options.start or 0} s)")
    return Plan(selected, clock, options.clock_hz or 10.0, start_ns, end_ns, first, last)


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


def _bag_span(bag: Path) -> tuple[int, int]:
    from mcap.reader import make_reader

    from swarm_cli import bagread

    with bagread.mcap_path(bag).open("rb") as stream:
        summary = make_reader(stream).get_summary()
    stats = summary.statistics if summary is not None else None
    if stats is None or stats.message_count == 0:
        raise ValueError(f"{bag}: the bag holds no messages")
    return stats.message_start_time, stats.message_end_time


def list_topics(bag: Path) -> str:
    """The bag's topics, one a line: count, type, QoS, name (like ``ros2 bag info``)."""
    from swarm_cli import bagread

    rows = []
    for t in bagread.recorded_topics(bag):
        qos = f"{t.qos.get('reliability', '?')}/{t.qos.get('durability', '?')}/" \
              f"{t.qos.get('depth', '?')}"
        rows.append(f"{t.count:8d}  {t.type_name:38s} {qos:28s} {t.topic}")
    return "\n".join(rows)


class _Dds:
    """The DDS a replay publishes into: its own (with a discovery server) or a run's."""

    def __init__(self, options: ReplayOptions, bag: Path) -> None:
        from swarm_cli.procs import ProcessSet

        self.procs: ProcessSet | None = None
        if options.join is not None:
            run_dir = Path(options.join)
            info_path = run_dir / "run.json"
            if not info_path.exists():
                raise ValueError(f"--join {run_dir}: not a run folder (no run.json)")
            info = json.loads(info_path.read_text())
            pids = run_dir / "pids.json"
            if pids.exists() and "world" in json.loads(pids.read_text() or "{}"):
                print(f"swarm replay: warning: the world of {run_dir} is still running; the "
                      "replay publishes on the same topics beside it", file=sys.stderr)
            self.folder = run_dir
            self.config = dds.DdsConfig(int(info["domain_id"]), int(info["server_port"]),
                                        (run_dir / "dds").resolve())
            self.log_dir = run_dir / "logs" / "ros"
            return
        from swarm_cli.run import RUNS

        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
        self.folder = Path(options.out) if options.out else RUNS / f"{stamp}-replay"
        self.folder.mkdir(parents=True, exist_ok=True)
        domain = options.domain_id if options.domain_id is not None else random.randint(1, 101)
        self.config = dds.write_profiles(self.folder / "dds", domain)
        (self.folder / "ros2_env.sh").write_text(dds.shell_exports(self.config))
        self.log_dir = self.folder / "logs" / "ros"
        (self.folder / "run.json").write_text(json.dumps({
            "domain_id": domain, "server_port": self.config.server_port, "replay": str(bag)},
            indent=1))
        self.procs = ProcessSet(self.folder)
        self.procs.start("discovery", ["-m", "swarm_world.discovery_server"],
                         {**dds.environment(self.config, "server"),
                          "ROS_LOG_DIR": str(self.log_dir)})

    def client_env(self) -> dict[str, str]:
        return {**dds.environment(self.config, "client"), "ROS_LOG_DIR": str(self.log_dir)}

    def close(self) -> None:
        if self.procs is not None:
            self.procs.stop(grace=3.0)


class _Player:
    """One rclpy node with a publisher per replayed topic (a private context, driven by us)."""

    def __init__(self, env: dict[str, str], plan: Plan) -> None:
        import os

        import rclpy
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        from swarm_msgs_py import introspect, qos

        os.environ.update(env)  # read when the context starts
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("swarm_replay", context=self.context, start_parameter_services=False)
        self.publishers = {}
        for topic in plan.topics:
            self.publishers[topic.topic] = self.node.create_publisher(
                introspect.message_class(topic.type_name), topic.topic,
                qos.from_recorded(topic.qos))
        self.clock = None
        if plan.clock == "synthesized":
            from rosgraph_msgs.msg import Clock

            self._clock_type = Clock
            self.clock = self.node.create_publisher(Clock, names.CLOCK_TOPIC, qos.CLOCK_QOS)

    def publish(self, topic: str, data: bytes) -> None:
        self.publishers[topic].publish(data)  # bytes: rclpy publishes them raw

    def publish_clock(self, stamp_ns: int) -> None:
        from swarm_msgs_py.messages import to_time

        self.clock.publish(self._clock_type(clock=to_time(max(0, stamp_ns))))

    def drain(self, seconds: float) -> bool:
        """Wait (one shared deadline, wall s) until every reliable subscriber has acknowledged
        what we published: a writer destroyed before that can take its last messages with it,
        as ``ros2 bag play --wait-for-all-acked`` knows. True if all were acknowledged."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + seconds
        acked = True
        for publisher in self.publishers.values():
            left = max(0.0, deadline - time.monotonic())
            acked = publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and acked
        return acked

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


class ClockTicker:
    """A synthesized /clock: every 1/hz wall seconds, the playback position.

    Args:
        publish: called with the sim time to publish, ns.
        hz: ticks per wall second.
        rate: playback speed factor (sim seconds per wall second).
        start_ns: sim time at ``wall0``, ns.
        wall0: wall (monotonic) time at which playback started, s.
    """

    def __init__(self, publish: Callable[[int], None], hz: float, rate: float, start_ns: int,
                 wall0: float) -> None:
        self.publish, self.period, self.rate = publish, 1.0 / hz, rate
        self.start_ns, self.wall0 = start_ns, wall0
        self.next = wall0

    def tick(self, now: float) -> None:
        self.publish(self.start_ns + int(round((now - self.wall0) * self.rate * 1e9)))
        self.next += self.period
        if self.next <= now:  # fell behind (a stall): tick on from now, no burst of old times
            self.next = now + self.period


def wait_until(target: float, stop: threading.Event, ticker: ClockTicker | None,
               now: Callable[[], float] = time.monotonic) -> bool:
    """Wait until wall (monotonic) time ``target``, s, ticking ``ticker`` on the way.

    Returns False if ``stop`` was set meanwhile.
    """
    while True:
        current = now()
        if ticker is not None and current >= ticker.next:
            ticker.tick(current)
            continue
        if current >= target:
            return not stop.is_set()
        wake = min(target, ticker.next) if ticker is not None else target
        if stop.wait(max(0.0, wake - current)):
            return False


def _status(position_ns: int, plan: Plan, cycle: int, count: int, lag: float) -> str:
    start = (plan.start_ns - plan.bag_start_ns) * 1e-9
    end = (min(plan.end_ns, plan.bag_end_ns) - plan.bag_start_ns) * 1e-9
    now = (position_ns - plan.bag_start_ns) * 1e-9
    share = (now - start) / (end - start) if end > start else 1.0
    late = f"  {lag:.1f} s behind" if lag > LATE_WARNING_S else ""
    loop = f"  loop {cycle + 1}" if cycle else ""
    return (f"replay t = {now:7.1f} s of [{start:.1f}, {end:.1f}] s  {min(share, 1):4.0%}  "
            f"{count} messages{loop}{late}")


def replay(options: ReplayOptions) -> int:
    """Play the bag; returns the exit code (0 when played through or stopped by Ctrl-C)."""
    from swarm_cli import bagread
    from swarm_cli.run import Progress, _Stop

    try:
        bag = find_bag(options.bag)
        plan = make_plan(bag, options)
    except (ValueError, FileNotFoundError) as err:
        print(f"swarm replay: {err}", file=sys.stderr)
        return 2
    progress = Progress(options.quiet)
    stop = _Stop()
    stop.install()
    connection = player = None
    count = 0
    position = plan.start_ns
    try:
        try:
            connection = _Dds(options, bag)
        except ValueError as err:
            print(f"swarm replay: {err}", file=sys.stderr)
            return 2
        config = connection.config
        progress.say(f"replaying {bag} ({len(plan.topics)} topics, clock {plan.clock}, rate "
                     f"{options.rate:g}) into ROS_DOMAIN_ID {config.domain_id}, discovery "
                     f"server 127.0.0.1:{config.server_port}")
        progress.say(f"  look in: scripts/swarm topics --run-dir {connection.folder}   or   "
                     f"source {connection.folder}/ros2_env.sh")
        player = _Player(connection.client_env(), plan)
        if stop.event.wait(options.delay):
            return 0
        latched = [t.topic for t in plan.topics if t.qos.get("durability") in
                   ("transient_local", 1)]
        cycle = 0
        next_status = 0.0
        while not stop.event.is_set():
            if plan.start_ns > plan.bag_start_ns and latched:
                for topic, _, data in bagread.raw_messages(bag, latched, None, plan.start_ns):
                    player.publish(topic, data)
            wall0 = time.monotonic()
            ticker = None
            if player.clock is not None:
                ticker = ClockTicker(player.publish_clock, plan.clock_hz, options.rate,
                                     plan.start_ns, wall0)
            for topic, log_ns, data in bagread.raw_messages(bag, [t.topic for t in plan.topics],
                                                            plan.start_ns, plan.end_ns):
                target = wall0 + (log_ns - plan.start_ns) * 1e-9 / options.rate
                if not wait_until(target, stop.event, ticker):
                    break
                player.publish(topic, data)
                count += 1
                position = log_ns
                if time.monotonic() >= next_status:  # a terminal line costs: 4 a second
                    progress.show(_status(position, plan, cycle, count,
                                          time.monotonic() - target))
                    next_status = time.monotonic() + 0.25
            if not options.loop or stop.event.is_set():
                break
            cycle += 1
        if stop.event.is_set():
            progress.say(f"stopped ({stop.signal_name}) at t = "
                         f"{(position - plan.bag_start_ns) * 1e-9:.1f} s after {count} messages")
        else:
            progress.say(_status(position, plan, cycle, count, 0.0) + "  [done]")
            if not player.drain(DRAIN_S):
                progress.say(f"some subscribers had not acknowledged the last messages within "
                             f"{DRAIN_S:.0f} s")
        return 0
    finally:
        if player is not None:
            closer = threading.Thread(target=player.close, daemon=True)
            closer.start()
            closer.join(10.0)
        if connection is not None:
            connection.close()


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``replay`` subcommand's options."""
    parser = sub.add_parser("replay", help="republish a bag with its timing and /clock, like "
                                           "`ros2 bag play`",
                            description=__doc__.split("\n\n")[0].replace("``", "`"))
    parser.add_argument("bag", type=Path, help="bag folder, .mcap file, or run folder")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor (default: 1)")
    parser.add_argument("--loop", action="store_true", help="start over at the end")
    parser.add_argument("--start", type=float, help="start at this many s into the bag")
    parser.add_argument("--end", type=float, help="stop at this many s into the bag")
    parser.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                        help="replay only these topics (and /clock)")
    parser.add_argument("--clock-hz", type=float,
                        help="synthesize /clock at this wall rate instead of the recorded one")
    parser.add_argument("--no-clock", action="store_true", help="publish no /clock")
    parser.add_argument("--delay", type=float, default=0.5,
                        help="wall s between start-up and the first message (default: 0.5)")
    parser.add_argument("--join", type=Path, metavar="RUN",
                        help="publish into this run folder's DDS instead of starting our own")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID of our own DDS")
    parser.add_argument("--out", type=Path,
                        help="folder for our own DDS profiles and logs "
                             "(default: ros2_ws/runs/<time>-replay)")
    parser.add_argument("--list", action="store_true", help="list the bag's topics and exit")
    parser.add_argument("--quiet", action="store_true", help="print only errors")
    return parser


def main(args: argparse.Namespace) -> int:
    """``scripts/swarm replay``."""
    if args.list:
        try:
            print(list_topics(find_bag(args.bag)))
        except (ValueError, FileNotFoundError) as err:
            print(f"swarm replay: {err}", file=sys.stderr)
            return 2
        return 0
    return replay(ReplayOptions(
        bag=args.bag, rate=args.rate, loop=args.loop, start=args.start, end=args.end,
        topics=tuple(args.topics), clock_hz=args.clock_hz, no_clock=args.no_clock,
        delay=args.delay, join=args.join, domain_id=args.domain_id, out=args.out,
        quiet=args.quiet))
