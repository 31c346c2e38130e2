"""The world node: a thin ROS adapter around :class:`swarm_world.core.world.World`.

Each step it publishes ``/clock``, then every live robot's ``border`` and ``detections`` (body
frame, noisy, anonymous), the ground truth and, now and then, markers and metrics. In lockstep
(the default) it waits for every robot's ``cmd_vel`` and ``neighbours`` report before it
integrates the step; a deadline bounds the wait. Everything it publishes or receives per step is
recorded, as published, into a rosbag2-style MCAP bag.

Run it as ``python -m swarm_world.world_node --ros-args -p scenario_file:=...`` (what
``scripts/swarm run`` does) or ``ros2 run swarm_world world`` in a colcon workspace. The DDS
environment must come from ``swarm_msgs_py.dds``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, Twist
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String, UInt32
from visualization_msgs.msg import Marker, MarkerArray

from swarm_msgs_py import convert, messages, names, polling, qos
from swarm_msgs_py.errors import MessageError
from swarm_msgs_py.ratelimit import RateLimit
from swarm_world.bag import QoSDescription
from swarm_world.core.lockstep import StepBarrier, StepTiming
from swarm_world.core.quiet import HostQuiet, cpu_counters
from swarm_world.core.scenario import Scenario, ScenarioError, lattice_capacity, load_scenario
from swarm_world.core.stopping import ConvergenceClock, StopRule, finish_reason
from swarm_world.core.world import World
from swarm_world.recorder import BagRecorder


@dataclass(frozen=True)
class WorldSettings:
    """The world node's parameters, validated (seconds are wall time unless they say sim)."""

    scenario_file: str
    robots: int
    seed: int
    max_time: float
    range_noise: float
    bearing_noise: float
    lockstep: bool
    step_deadline: float
    join_deadline: float
    resend_period: float
    failure_timeout: float
    realtime_factor: float
    bag_path: str
    record_detections: bool
    status_period: float
    markers_every: int
    metrics_every: int
    stop_when_converged: bool
    converged_share: float
    converged_holes: int
    settle_time: float
    still_distance: float
    still_share: float
    keep_failed_bodies: bool
    quiet_start_cores: float
    quiet_start_timeout: float

    def __post_init__(self) -> None:
        if not self.scenario_file:
            raise ValueError("parameter scenario_file is required (a scenario YAML path)")
        if self.step_deadline <= 0 or self.failure_timeout <= 0:
            raise ValueError("step_deadline and failure_timeout must be > 0 s")
        if self.realtime_factor <= 0:
            raise ValueError(f"realtime_factor must be > 0, got {self.realtime_factor}")
        for name in ("converged_share", "still_share"):
            if not 0 < getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in (0, 1], got {getattr(self, name)}")
        if self.converged_holes < -1:
            raise ValueError(f"converged_holes must be >= -1 (-1: any), got {self.converged_holes}")
        if not self.still_distance > 0:
            raise ValueError(f"still_distance must be > 0, got {self.still_distance}")
        if self.markers_every < 1 or self.metrics_every < 1:
            raise ValueError("markers_every and metrics_every must be >= 1 step")
        if self.quiet_start_cores < 0 or self.quiet_start_timeout < 0:
            raise ValueError("quiet_start_cores and quiet_start_timeout must be >= 0")
        for name in ("range_noise", "bearing_noise"):
            value = getattr(self, name)
            if value != -1.0 and value < 0:
                raise ValueError(f"{name} must be >= 0, or -1 for the scenario's, got {value}")


def scenario_of(settings: WorldSettings) -> Scenario:
    """The scenario file with what the parameters override (robot count, seed, time limit,
    sensor noise); ScenarioError for a bad file."""
    scenario = load_scenario(settings.scenario_file)
    overrides: dict = {}
    if settings.robots:
        overrides["robots"] = settings.robots
    if settings.seed >= 0:
        overrides["seed"] = settings.seed
    if settings.max_time > 0:
        overrides["max_time"] = settings.max_time
    noise = {name: value for name in ("range_noise", "bearing_noise")
             if (value := getattr(settings, name)) >= 0}
    if noise:
        overrides["sensing"] = dataclasses.replace(scenario.sensing, **noise)
    return scenario.with_overrides(**overrides) if overrides else scenario


# Wall s between refreshes of the unmatched links once stepping (WorldNode.unmatched_links).
_UNMATCHED_REFRESH = 5.0

_PARAMETERS = (
    ("scenario_file", "", "scenario YAML file (ros2_ws/scenarios/*.yaml)", None),
    ("robots", 0, "robots at start; 0 takes the scenario's count", (0, 10_000)),
    ("seed", -1, "seed of placement and sensor noise; -1 takes the scenario's", (-1, 2**31 - 1)),
    ("max_time", 0.0, "stop at this sim time, s; 0 takes the scenario's", (0.0, 1e6)),
    ("range_noise", -1.0, "range noise sigma, a fraction of the range; -1 takes the scenario's",
     (-1.0, 10.0)),
    ("bearing_noise", -1.0, "bearing noise sigma, radians; -1 takes the scenario's",
     (-1.0, 10.0)),
    ("lockstep", True, "wait for every robot's answer before each step", None),
    ("step_deadline", 2.0, "longest wait for all answers to a step, wall s", (0.01, 600.0)),
    ("join_deadline", 30.0, "wait this long (wall s) for a robot's first answer",
     (0.1, 3600.0)),
    ("resend_period", 1.0, "send a step's readings again to a robot silent this long, wall s",
     (0.01, 600.0)),
    ("failure_timeout", 5.0, "a robot silent this long (wall s) after a deadline has failed",
     (0.1, 3600.0)),
    ("realtime_factor", 1.0, "free-running mode: sim seconds per wall second", (0.01, 100.0)),
    ("bag_path", "", "record into this (new) bag folder; empty: no recording", None),
    ("record_detections", True, "record every robot's detections, border and reports", None),
    ("status_period", 0.5, "period of /diagnostics, wall s", (0.05, 60.0)),
    ("markers_every", 10, "publish /swarm/markers every this many steps", (1, 100_000)),
    ("metrics_every", 10, "compute metrics every this many steps", (1, 100_000)),
    ("stop_when_converged", True, "finish once converged (see converged_share, settle_time)",
     None),
    ("converged_share", 0.95, "share of robots within d_u +-5% that counts as converged",
     (0.01, 1.0)),
    ("converged_holes", 0, "most holes a converged swarm may have; -1: any", (-1, 100_000)),
    ("settle_time", 10.0, "converged must hold, and robots be still, this long, sim s",
     (0.0, 1e5)),
    ("still_distance", 0.05, "a robot that moved less than this (in d_u) since the last "
     "metrics update is still", (1e-6, 10.0)),
    ("still_share", 0.95, "the swarm is still when this share of its robots is; 1: every robot",
     (0.01, 1.0)),
    ("keep_failed_bodies", False, "failed robots stay as static obstacles others detect", None),
    ("quiet_start_cores", 0.5, "the first step waits for the host's busy cores to fall below "
     "this (discovery traffic dying down); 0: do not wait", (0.0, 1024.0)),
    ("quiet_start_timeout", 30.0, "wait at most this long for a quiet host, wall s",
     (0.0, 3600.0)),
)

# Wall s between two reads of the host's CPU counters while the world waits to start.
_QUIET_SAMPLE_PERIOD = 0.25
_PROC_STAT = Path("/proc/stat")


def _host_cpu_counters() -> tuple[int, int] | None:
    """(busy, total) jiffies of the host, or None where there is no /proc/stat."""
    try:
        return cpu_counters(_PROC_STAT.read_text())
    except OSError:
        return None


def _descriptor(description: str, bounds: tuple | None, default: object) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=description)
    if bounds is not None and isinstance(default, bool) is False:
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=bounds[0], to_value=bounds[1])]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=bounds[0],
                                                                  to_value=bounds[1])]
    return descriptor


def _qos_description(profile) -> QoSDescription:
    return QoSDescription(
        reliability="reliable" if profile.reliability.name == "RELIABLE" else "best_effort",
        durability="transient_local" if profile.durability.name == "TRANSIENT_LOCAL"
        else "volatile",
        depth=profile.depth)


class _RobotLink:
    """The world's publishers and subscriptions for one robot."""

    def __init__(self, node: WorldNode, name: str) -> None:
        self.name = name
        self.frame = names.base_link_frame(name)
        # When the robot wrote the report that answered the open step (ns, the robot's clock):
        # its answer is the newest command it wrote no later.
        self.report_written_ns = 0
        self.topics = {t: names.robot_topic(name, t) for t in names.ROBOT_TOPICS}
        self.detections = node.create_publisher(PoseArray, self.topics[names.DETECTIONS],
                                                qos.LOCKSTEP_QOS,
                                                event_callbacks=qos.quiet_publisher_events())
        self.border = node.create_publisher(PoseArray, self.topics[names.BORDER],
                                            qos.LOCKSTEP_QOS,
                                            event_callbacks=qos.quiet_publisher_events())
        # Commands are taken, not delivered: once per step (when the robot's report answers
        # it, or at the step for a robot the step does not wait for), from a short history
        # that the executor never waits on, so that a flood of them costs DDS's reception and
        # never wakes the executor (swarm_msgs_py.polling).
        self.cmd_vel = node.create_subscription(
            Twist, self.topics[names.CMD_VEL], polling.never_called, qos.COMMAND_QOS, raw=True,
            event_callbacks=qos.quiet_subscription_events(), callback_group=node.polled)
        self.neighbours = node.create_subscription(
            PoseArray, self.topics[names.NEIGHBOURS],
            lambda data, info: node.on_report(self, data, int(info["source_timestamp"])),
            qos.LOCKSTEP_QOS, raw=True, event_callbacks=qos.quiet_subscription_events())

    def take_command(self) -> polling.Taken | None:
        """The oldest command received and not yet taken, with when it was written and
        received; None if there is none."""
        return polling.take(self.cmd_vel)

    def matched(self) -> bool:
        """Discovered both ways: our readers and writers are matched with the robot's."""
        return (self.detections.get_subscription_count() > 0
                and self.border.get_subscription_count() > 0
                and self.cmd_vel.get_publisher_count() > 0
                and self.neighbours.get_publisher_count() > 0)

    def destroy(self, node: Node) -> None:
        for publisher in (self.detections, self.border):
            node.destroy_publisher(publisher)
        for subscription in (self.cmd_vel, self.neighbours):
            node.destroy_subscription(subscription)


class WorldNode(Node):
    """Steps the world, publishes what robots sense, records everything."""

    def __init__(self) -> None:
        super().__init__(names.WORLD_NODE,
                         parameter_overrides=[Parameter("use_sim_time", value=True)])
        self.settings = self._read_parameters()
        scenario = scenario_of(self.settings)
        self.scenario = scenario
        self.world = World(scenario)
        self.barrier = StepBarrier(self.settings.step_deadline, self.settings.failure_timeout)
        self._step_messages: dict[str, tuple] = {}  # robot -> (publisher, message) of this step
        # Robots whose report answered the open step before their command had arrived (the
        # two come from different writers): their command is taken as soon as it is there.
        self._owed: set[str] = set()
        self.commands_after_report = 0  # how often that happened, over the run
        self._step_opened_ns = 0  # time.time_ns() when the open step's readings went out
        self.polled = polling.PolledGroup()  # the cmd_vel subscriptions: never in the wait set
        self._resent_at = 0.0
        self._warnings = RateLimit(1.0)  # per robot: bad messages warned once a second
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.clock_pub = self.create_publisher(ClockMsg, names.CLOCK_TOPIC, qos.CLOCK_QOS)
        self.truth_pub = self.create_publisher(PoseArray, names.GROUND_TRUTH_TOPIC,
                                               qos.GROUND_TRUTH_QOS)
        self.roster_pub = self.create_publisher(DiagnosticArray, names.ROSTER_TOPIC,
                                                qos.LATCHED_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, names.MARKERS_TOPIC,
                                                 qos.LATCHED_QOS)
        self.events_pub = self.create_publisher(DiagnosticArray, names.EVENTS_TOPIC,
                                                qos.EVENTS_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, names.STATUS_TOPIC,
                                                qos.STATUS_QOS)
        self.create_subscription(String, names.KILL_TOPIC, self.on_kill_request,
                                 qos.REQUEST_QOS)
        self.create_subscription(UInt32, names.SPAWN_TOPIC, self.on_spawn_request,
                                 qos.REQUEST_QOS)
        self.create_subscription(String, names.HOST_LINK_TOPIC, self.on_host_link,
                                 qos.REQUEST_QOS)

        self.links: dict[str, _RobotLink] = {n: _RobotLink(self, n) for n in self.world.names}
        # Robots the barrier waits for: all at start, spawned ones once they are discovered.
        self.joined: set[str] = set()
        self.answered: set[str] = set()  # robots that answered at least one step
        self.doomed: set[str] = set()  # robots someone asked to kill
        self._bag_dropped = 0
        # Robots on a test host whose link is cut: silent, but not failed. None while cut, the
        # wall time of the restore after it (they must answer within failure_timeout of it).
        self.cut_off: dict[str, float | None] = {}
        self.bag = self._open_bag()
        self.phase = "discovery"
        self.finish_reason = ""
        self.started_wall = time.monotonic()
        self.discovered_at: float | None = None
        self.host = HostQuiet(os.cpu_count() or 1, self.settings.quiet_start_cores)
        self._host_sampled_at = -math.inf
        self.first_step_wall: float | None = None
        self.last_metrics: dict = {}
        settings = self.settings
        self.convergence = ConvergenceClock(StopRule.from_world(dataclasses.asdict(settings),
                                                                self.scenario.spacing))
        self.late_total = 0
        self.roster: list[str] = []
        self._rate_window: list[tuple[float, int]] = []
        self._unmatched: list[str] = []
        self._labels: dict[str, Marker] = {}  # the markers' name labels, by robot
        self._unmatched_at = -math.inf
        self.timing = StepTiming()

        self.create_timer(self.settings.status_period, self.publish_status, clock=self.steady)
        self.create_timer(0.02, self.tick, clock=self.steady)
        if not self.settings.lockstep:
            period = scenario.dt / self.settings.realtime_factor
            self.create_timer(period, self.free_running_step, clock=self.steady)
        self.get_logger().info(
            f"scenario {scenario.name}: {len(self.links)} robots, dt {scenario.dt} s, "
            f"{'lockstep' if self.settings.lockstep else 'free-running'}, "
            f"bag {self.settings.bag_path or 'off'}; waiting for the robots")

    # -- parameters, bag ------------------------------------------------------------------

    def _read_parameters(self) -> WorldSettings:
        values = {}
        for name, default, description, bounds in _PARAMETERS:
            self.declare_parameter(name, default, _descriptor(description, bounds, default))
            values[name] = self.get_parameter(name).value
        return WorldSettings(**values)

    def _open_bag(self) -> BagRecorder | None:
        if not self.settings.bag_path:
            return None
        # Written on its own thread: the step only queues bytes (docs/bags.md).
        bag = BagRecorder(Path(self.settings.bag_path))
        topics = [
            (names.CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", qos.CLOCK_QOS),
            (names.GROUND_TRUTH_TOPIC, "geometry_msgs/msg/PoseArray", qos.GROUND_TRUTH_QOS),
            (names.ROSTER_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", qos.LATCHED_QOS),
            (names.MARKERS_TOPIC, "visualization_msgs/msg/MarkerArray", qos.LATCHED_QOS),
            (names.EVENTS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", qos.EVENTS_QOS),
            (names.STATUS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", qos.STATUS_QOS),
        ]
        for topic, type_name, profile in topics:
            bag.add_topic(topic, type_name, _qos_description(profile))
        for name in self.links:
            self._add_robot_topics(bag, name)
        return bag

    def _add_robot_topics(self, bag: BagRecorder, name: str) -> None:
        types = {names.DETECTIONS: "geometry_msgs/msg/PoseArray",
                 names.BORDER: "geometry_msgs/msg/PoseArray",
                 names.CMD_VEL: "geometry_msgs/msg/Twist",
                 names.NEIGHBOURS: "geometry_msgs/msg/PoseArray"}
        for topic, type_name in types.items():
            if topic in (names.DETECTIONS, names.BORDER, names.NEIGHBOURS) and \
                    not self.settings.record_detections:
                continue
            bag.add_topic(names.robot_topic(name, topic), type_name,
                          _qos_description(qos.LOCKSTEP_QOS))

    def record(self, topic: str, data: bytes, stamp_ns: int | None = None) -> None:
        if self.bag is not None:
            self.bag.write(topic, self.world.stamp_ns if stamp_ns is None else stamp_ns, data)

    def publish_recorded(self, publisher: Publisher, topic: str, message: object,
                         stamp_ns: int | None = None) -> None:
        """Publish a message (or its serialized bytes) and record the same bytes on ``topic``.

        A message object is serialized once, here: handed to ``publish`` as an object, rclpy
        would serialize it a second time beside the bag's copy (86-115 ms for the markers of
        1 000 robots).
        """
        data = message if isinstance(message, bytes) else serialize_message(message)
        publisher.publish(data)
        self.record(topic, data, stamp_ns)

    def bag_dropped(self) -> int:
        """Messages the bag dropped so far (queue full); logged once per increase."""
        if self.bag is not None and self.bag.dropped > self._bag_dropped:
            self._bag_dropped = self.bag.dropped
            self.get_logger().warning(
                f"bag: {self._bag_dropped} messages dropped so far (writer queue full"
                f"{'' if self.bag.error is None else f'; writer failed: {self.bag.error}'})")
        return self._bag_dropped

    def close_bag(self) -> None:
        if self.bag is not None:
            bag, self.bag = self.bag, None
            try:
                bag.close()
            except (OSError, ValueError) as error:
                self.get_logger().error(f"bag {bag.folder} could not be finished: {error}; "
                                        f"`scripts/swarm bag repair` rebuilds it")
            self._bag_dropped = bag.dropped
            self.get_logger().info(f"bag closed: {bag.folder} ({bag.message_count} messages, "
                                   f"{bag.dropped} dropped)")

    # -- the step --------------------------------------------------------------------------

    def now_wall(self) -> float:
        return time.monotonic()

    def tick(self) -> None:
        """Fast wall-clock timer: discovery, deadlines, failures."""
        now = self.now_wall()
        if self.phase in ("discovery", "settling"):
            self.sample_host(now)
        if self.phase == "discovery":
            if all(link.matched() for link in self.links.values()):
                self.joined = set(self.links)
                self.discovered_at = now
                self.phase = "settling"
                self.get_logger().info(f"all {len(self.links)} robots discovered after "
                                       f"{now - self.started_wall:.1f} s")
            else:
                return
        if self.phase == "settling":
            self.start_when_quiet(now)
            return
        if self.phase != "running":
            return
        for name, link in self.links.items():
            if name not in self.joined and link.matched():
                self.joined.add(name)
                self.get_logger().info(f"{name} discovered; it joins the lockstep")
        if not self.settings.lockstep:
            return
        if self._owed:
            self.take_owed()
        if self.barrier.complete():
            self.end_step()
        elif self.barrier.expired(now):
            late = self.barrier.mark_late(now)
            self.late_total += len(late)
            self.get_logger().warning(
                f"step {self.world.step}: deadline {now - self.barrier.opened_at:.1f} s passed "
                f"without {', '.join(late)}")
            self.end_step()
        elif now - max(self.barrier.opened_at, self._resent_at) >= self.settings.resend_period:
            # Matching is not symmetric: a robot's reader may match the world's writer after
            # the step was published, or the world's reader the robot's after it answered. The
            # same readings again make it answer (again: it repeats, it does not step twice).
            self._resent_at = now
            for name in self.barrier.waiting_for():
                for publisher, message in self._step_messages.get(name, ()):
                    publisher.publish(message)
        for robot in self.barrier.failed(now):
            if robot in self.cut_off and robot not in self.doomed:
                restored_at = self.cut_off[robot]
                if restored_at is None or now - restored_at < self.settings.failure_timeout:
                    continue  # cut off, not dead: it stands still and may rejoin
                del self.cut_off[robot]
                self.fail_robot(robot, "silent after its link was restored")
                continue
            if robot in self.answered or robot in self.doomed:
                self.fail_robot(robot, "killed" if robot in self.doomed else "silent")
            # A robot that never answered has not failed: it never got going (its side of the
            # connection never settled). It stays, stopped and unwaited-for, and is reported as
            # unresponsive so that the orchestrator restarts its process.

    def sample_host(self, now: float) -> None:
        """Read the host's CPU counters, a few times a second, while the world waits."""
        if now - self._host_sampled_at < _QUIET_SAMPLE_PERIOD:
            return
        self._host_sampled_at = now
        counters = _host_cpu_counters()
        if counters is not None:
            self.host.sample(now, *counters)

    def start_when_quiet(self, now: float) -> None:
        """Take the first step once the host is quiet (``core/quiet.py`` says why), or at once
        if asked not to wait, or after ``quiet_start_timeout`` anyway."""
        waited = now - self.discovered_at
        busy = self.host.busy_cores()
        if self.settings.quiet_start_cores > 0 and busy is not None and not self.host.quiet():
            if waited < self.settings.quiet_start_timeout:
                return
            self.get_logger().warning(
                f"the host is still busy ({busy:.2f} cores) {waited:.1f} s after discovery; "
                f"stepping anyway")
        else:
            state = f"host at {busy:.2f} cores" if busy is not None else "host load unknown"
            self.get_logger().info(f"{state} {waited:.1f} s after discovery; stepping")
        self.phase = "running"
        self.begin_step()

    def begin_step(self) -> None:
        """Publish the current step's clock, readings and ground truth; open the barrier."""
        world = self.world
        stamp_ns = world.stamp_ns
        # Nothing received before this step's readings go out can answer them (a robot's
        # watchdog stop after a stall, an answer repeated for a resent step).
        self._step_opened_ns = time.time_ns()
        self._owed.clear()
        self.publish_recorded(self.clock_pub, names.CLOCK_TOPIC, convert.encode_clock(stamp_ns))
        readings = world.sense()
        self._step_messages = {}
        self._resent_at = 0.0
        for name, reading in readings.items():
            link = self.links[name]
            border = convert.encode_pose_array(stamp_ns, link.frame, reading.border_feet,
                                               reading.border_tangents)
            detections = convert.encode_pose_array(stamp_ns, link.frame, reading.detections)
            link.border.publish(border)
            link.detections.publish(detections)
            self._step_messages[name] = ((link.border, border), (link.detections, detections))
            if self.settings.record_detections:
                self.record(link.topics[names.BORDER], border)
                self.record(link.topics[names.DETECTIONS], detections)
        self.publish_truth()
        if world.step % self.settings.markers_every == 0:
            self.publish_markers()
        if world.step % self.settings.metrics_every == 0:
            self.update_metrics()
        waiting = [n for n in world.names if n in self.joined]
        first = any(n not in self.answered for n in waiting)
        self.barrier.open(stamp_ns, waiting, self.now_wall(),
                          self.settings.join_deadline if first else None)
        if self.first_step_wall is None:
            self.first_step_wall = self.now_wall()

    def end_step(self) -> None:
        """Integrate the step with the commands received, then start the next one."""
        began = self.now_wall()
        for name, link in self.links.items():
            if not self.barrier.awaits(name):  # not joined yet: whatever it sent last
                self._take_unawaited(link)
        for name in self.barrier.suspects:
            self.world.stop(name)  # no fresh command: a late robot stands still
        self.world.advance()
        self._rate_window.append((self.now_wall(), self.world.step))
        self._rate_window = self._rate_window[-50:]
        if self.should_finish():
            self.finish()
            return
        self.begin_step()
        self.timing.step(began, self.now_wall())

    def free_running_step(self) -> None:
        if self.phase != "running":
            return
        for link in self.links.values():
            self._take_unawaited(link)
        self.world.advance()
        if self.should_finish():
            self.finish()
            return
        self.begin_step()

    def _screen(self, link: _RobotLink, data: bytes) -> tuple[float, float, bytes] | None:
        """A taken command made safe: (u m/s, omega rad/s, the bytes to record: what is
        followed), or None if it could not be decoded (warned about)."""
        try:
            u, omega = convert.decode_twist(data, link.topics[names.CMD_VEL], check_finite=False)
        except MessageError as error:
            self._warn_once_a_second(link.name, str(error))
            return None
        u, omega, problem = self.world.screen_command(link.name, u, omega)
        if problem:
            # What the world follows, and records: zero for NaN, the limits for inf or huge.
            self._warn_once_a_second(
                link.name, f"{link.topics[names.CMD_VEL]}: {problem} command; following "
                f"u = {u:g} m/s, omega = {omega:g} rad/s "
                f"({self.world.bad_commands.get(link.name, 0)} bad commands so far)")
            data = convert.encode_twist(u, omega)
        return u, omega, data

    def _take_newest(self, link: _RobotLink, since_ns: int, written_by_ns: int | None = None
                     ) -> tuple[float, float, bytes] | None:
        """The newest command the world received from ``link``'s robot at or after
        ``since_ns`` (``time.time_ns()``) and has not taken yet, made safe; None if there is
        none. With ``written_by_ns`` (the robot's clock), the newest of those written no later,
        if there is one: the answer its report follows, not a watchdog stop written after it.
        Every command there is taken and gone: one is followed per robot and step at most."""
        kept: list[tuple[int, bytes]] = []  # (when written, the command) received since then
        # The history holds a few commands (a flood slips in more meanwhile): the loop is
        # bounded against a flood of them.
        for _ in range(8):
            taken = link.take_command()
            if taken is None:
                break
            if taken.received_ns >= since_ns:  # not from before the open step's readings
                kept.append((taken.source_ns, taken.message))
        if written_by_ns is not None:
            # Only a flood (a rogue writer on the topic) leaves none written before the report.
            kept = [c for c in kept if c[0] <= written_by_ns] or kept
        for _, data in reversed(kept):
            command = self._screen(link, data)
            if command is not None:
                return command
        return None

    def _take_unawaited(self, link: _RobotLink) -> None:
        """At the step: the newest command of a robot the step does not wait for (every robot
        when free-running, one not yet joined in lockstep); with none, it keeps its last."""
        command = self._take_newest(link, 0)
        if command is not None:
            self._follow(link, command)

    def _take_answer(self, link: _RobotLink) -> bool:
        """Take the command of a robot whose report answered the open step; True if it did.

        A Twist carries no stamp: in lockstep a command counts once the stamped report that
        follows it answers the open step. It must have been received after the step's
        readings went out, and written no later than the report (the robot writes its command,
        then its report), so that neither a stray one from before (a robot's watchdog stop
        after a stall) nor one from after (its watchdog stop while the world is slow to finish
        the step) can stand in for the step's answer. A report can overtake its command (they
        come from two writers); the robot then owes its command, which :meth:`take_owed` takes
        as soon as it is there; until then the step waits for it, up to the deadline, as for
        any answer.
        """
        self._owed.discard(link.name)
        if not self.barrier.reported(link.name) or self.barrier.answered(link.name):
            return False
        command = self._take_newest(link, self._step_opened_ns, link.report_written_ns)
        if command is None:
            self._owed.add(link.name)
            return False
        self._follow(link, command)  # a repeated answer is never taken
        return True

    def _follow(self, link: _RobotLink, command: tuple[float, float, bytes]) -> None:
        """The robot follows a taken, screened command from now on; it is recorded."""
        u, omega, data = command
        self.world.set_command(link.name, u, omega)
        self.barrier.command(link.name, self.now_wall())
        self.record(link.topics[names.CMD_VEL], data)

    def take_owed(self) -> bool:
        """Take the commands that reports overtook, if they are there now; True if any was."""
        took = False
        for name in list(self._owed):
            link = self.links.get(name)
            if link is None:
                self._owed.discard(name)
            elif self._take_answer(link):
                self.commands_after_report += 1
                took = True
        return took

    def _warn_once_a_second(self, robot: str, text: str) -> None:
        """A warning about one robot's messages, at most once a second per robot."""
        held = self._warnings.allow(robot, self.now_wall())
        if held is not None:
            self.get_logger().warning(text + (f" [{held} more like it held back]" if held
                                              else ""))

    def on_report(self, link: _RobotLink, data: bytes, written_ns: int) -> None:
        """A robot's report (``written_ns``: when the robot wrote it, its clock)."""
        try:
            report = convert.decode_pose_array(data, link.topics[names.NEIGHBOURS])
        except MessageError as error:
            self._warn_once_a_second(link.name, str(error))
            return
        # An overtaken command has had the time of this report to arrive.
        took = bool(self._owed) and self.take_owed()
        answers = self.barrier.report(link.name, report.stamp_ns, self.now_wall())
        if self.settings.record_detections and answers:
            # Only the answer that counted: not a repeat, not one that came after its step.
            self.record(link.topics[names.NEIGHBOURS], data, report.stamp_ns)
        if answers:
            self.answered.add(link.name)
            link.report_written_ns = written_ns
            if self.settings.lockstep:
                self._take_answer(link)
            if self.cut_off.get(link.name) is not None:
                del self.cut_off[link.name]
                self.emit([messages.SwarmEvent(self.world.stamp_ns, link.name, "rejoined",
                                               {"step": str(self.world.step)})])
        if ((answers or took) and self.settings.lockstep and self.phase == "running"
                and self.barrier.complete()):
            # Nothing else to wait for: step now rather than at the next tick. Only on an
            # answer: with every robot suspect (a cut host) a stale report must not step the
            # world, or the world outruns the robots' answers and they never rejoin.
            self.end_step()

    # -- ground truth, markers, metrics, status ------------------------------------------

    def publish_truth(self) -> None:
        world = self.world
        current = world.names
        if current != self.roster:
            self.roster = current
            self.publish_recorded(self.roster_pub, names.ROSTER_TOPIC,
                                  messages.roster_message(world.stamp_ns, current))
        poses = world.poses()
        truth = convert.encode_pose_array(world.stamp_ns, names.WORLD_FRAME, poses[:, :2],
                                          poses[:, 2])
        self.publish_recorded(self.truth_pub, names.GROUND_TRUTH_TOPIC, truth)

    def publish_markers(self) -> None:
        poses = self.world.poses()
        markers = messages.swarm_markers(self.world.stamp_ns, self.world.names, poses[:, :2],
                                         poses[:, 2], self.scenario.body.radius,
                                         self.scenario.border_rings(), self._labels)
        self.publish_recorded(self.markers_pub, names.MARKERS_TOPIC, markers)

    def update_metrics(self) -> None:
        values = self.world.metrics()
        self.last_metrics = values
        self.convergence.update(self.world.time, values["within5"], values["holes"],
                                self.world.poses()[:, :2])

    def should_finish(self) -> bool:
        world = self.world
        self.finish_reason = finish_reason(self.convergence, world.time, self.scenario.max_time,
                                           len(world.names), self.settings.stop_when_converged)
        return bool(self.finish_reason)

    def finish(self) -> None:
        self.update_metrics()
        self.phase = "finished"
        # The final state, as a last step that nobody answers.
        self.publish_recorded(self.clock_pub, names.CLOCK_TOPIC,
                              convert.encode_clock(self.world.stamp_ns))
        self.publish_truth()
        self.publish_markers()
        self.get_logger().info(
            f"finished ({self.finish_reason}) at t = {self.world.time:.1f} s, step "
            f"{self.world.step}: within5 {self.last_metrics.get('within5', 0):.2f}")
        # The bag first: "finished" tells the orchestrator it may stop us. The bag still gets
        # the final status (with the whole run's step timing), recorded but not yet published.
        self.unmatched_links(self.now_wall(), fresh=True)  # the last word on it is a fresh one
        self.publish_status(publish=False)
        self.close_bag()
        self.publish_status()

    def steps_per_second(self) -> float:
        window = self._rate_window
        if len(window) < 2 or window[-1][0] <= window[0][0]:
            return 0.0
        return (window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])

    def unmatched_links(self, now: float, fresh: bool = False) -> list[str]:
        """The robots whose links are not matched both ways. Four graph queries per link: at
        1 000 robots and a status every 0.5 s, 5% of the world's time (py-spy), so once it is
        stepping (when the orchestrator no longer reads it) the list is refreshed only every
        ``_UNMATCHED_REFRESH`` wall s; during discovery and settling, or when ``fresh``,
        always."""
        if (fresh or self.phase in ("discovery", "settling")
                or now - self._unmatched_at >= _UNMATCHED_REFRESH):
            self._unmatched = [n for n, link in self.links.items() if not link.matched()]
            self._unmatched_at = now
        return self._unmatched

    def publish_status(self, publish: bool = True) -> None:
        now = self.now_wall()
        missing = self.unmatched_links(now)
        values: dict[str, object] = {
            "phase": self.phase,
            "step": self.world.step,
            "sim_time": round(self.world.time, 3),
            "steps_per_second": round(self.steps_per_second(), 2),
            "robots_alive": len(self.world.names),
            "robots_joined": len(self.joined),
            "discovered": len(self.links) - len(missing),
            "missing": missing,
            "suspects": self.barrier.suspects,
            "unresponsive": [r for r in self.barrier.suspects if r not in self.answered],
            "late_answers": self.late_total,
            "bad_commands": sum(self.world.bad_commands.values()),
            "bad_command_robots": [f"{r}:{n}" for r, n in sorted(self.world.bad_commands.items())],
            "commands_after_report": self.commands_after_report,
            "wall_time": round(now - self.started_wall, 2),
            "discovery_time": round(self.discovered_at - self.started_wall, 2)
            if self.discovered_at is not None else -1.0,
            "finish_reason": self.finish_reason,
            "bag_dropped": self.bag_dropped(),
        }
        busy = self.host.busy_cores() if self.phase in ("discovery", "settling") else None
        if busy is not None:
            values["host_busy_cores"] = round(busy, 2)
        values.update(self.timing.summary())
        converged_for, still_for = self.convergence.held_for(self.world.time)
        values["converged_for"], values["still_for"] = round(converged_for, 1), round(still_for, 1)
        for key in ("within5", "within1", "coordination_mean", "holes", "components",
                    "contacts", "nn_mean", "min_distance"):
            if key in self.last_metrics and self.last_metrics[key] is not None:
                values[key] = self.last_metrics[key]
        status = messages.status_message(self.world.stamp_ns, values,
                                         "ok" if not self.barrier.suspects else "warn",
                                         self.finish_reason or self.phase)
        if publish:
            self.publish_recorded(self.status_pub, names.STATUS_TOPIC, status)
        else:
            self.record(names.STATUS_TOPIC, serialize_message(status))

    # -- failures, spawns ----------------------------------------------------------------

    def emit(self, events: list[messages.SwarmEvent]) -> None:
        if not events:
            return
        self.publish_recorded(self.events_pub, names.EVENTS_TOPIC,
                              messages.events_message(events), events[0].stamp_ns)

    def fail_robot(self, robot: str, reason: str) -> None:
        if robot not in self.world.names:
            return
        keep = self.settings.keep_failed_bodies
        pose = self.world.remove(robot, keep_body=keep)
        self.barrier.forget(robot)
        self._owed.discard(robot)
        self.cut_off.pop(robot, None)
        self.joined.discard(robot)
        link = self.links.pop(robot, None)
        if link is not None:
            link.destroy(self)
        self.get_logger().warning(f"{robot} failed ({reason}); its body is "
                                  f"{'kept as an obstacle' if keep else 'removed'}")
        self.emit([messages.SwarmEvent(self.world.stamp_ns, robot, "failed",
                                       {"reason": reason, "x": f"{pose[0]:.3f}",
                                        "y": f"{pose[1]:.3f}", "step": str(self.world.step),
                                        "body": "kept" if keep else "removed"})])

    def on_kill_request(self, message: String) -> None:
        robots = [r for r in message.data.split() if r]
        events = []
        for robot in robots:
            known = robot in self.world.names
            if known:
                self.doomed.add(robot)
            events.append(messages.SwarmEvent(self.world.stamp_ns, robot,
                                              "kill_requested" if known else "kill_rejected",
                                              {"reason": "request" if known else
                                               "no such live robot"}))
        self.emit(events)

    def on_host_link(self, message: String) -> None:
        """A test host's link went down or came back (``scripts/swarm cut/restore``).

        Its robots stay in the world, standing still while they are silent (a cut robot is not
        a dead one: its body is still there and its process still runs), and are not failed
        while the link is down; once it is back they rejoin by answering a step.
        """
        try:
            kind, host, robots = messages.parse_host_link(message.data)
        except MessageError as error:
            self.get_logger().warning(str(error))
            return
        now = self.now_wall()
        events = []
        for robot in robots:
            if robot not in self.world.names:
                continue
            if kind == "cut":
                self.cut_off[robot] = None
            elif robot in self.cut_off:
                self.cut_off[robot] = now
            events.append(messages.SwarmEvent(self.world.stamp_ns, robot, kind,
                                              {"host": host, "step": str(self.world.step)}))
        self.get_logger().warning(f"host {host} {kind}: {' '.join(robots) or 'no robots'}")
        self.emit(events)

    def on_spawn_request(self, message: UInt32) -> None:
        count = int(message.data)
        if count <= 0:
            return
        room = lattice_capacity(self.scenario.free_space, self.scenario.spacing) - \
            len(self.world.names)
        try:
            if count > room:  # a typo or a rogue request must not hang the world placing them
                raise ValueError(f"{count} more robots do not fit at d_u (room for {room})")
            new = self.world.spawn(count)
        except ValueError as error:
            self.get_logger().error(f"spawn of {count} robots refused: {error}")
            self.emit([messages.SwarmEvent(self.world.stamp_ns, "", "spawn_rejected",
                                           {"reason": str(error)})])
            return
        events = []
        for name in new:
            self.links[name] = _RobotLink(self, name)
            if self.bag is not None:
                self._add_robot_topics(self.bag, name)
            pose = self.world.pose(name)
            events.append(messages.SwarmEvent(self.world.stamp_ns, name, "spawned",
                                              {"x": f"{pose[0]:.3f}", "y": f"{pose[1]:.3f}",
                                               "theta": f"{pose[2]:.3f}",
                                               "step": str(self.world.step)}))
        self.emit(events)


def main(argv: list[str] | None = None) -> int:
    # Our own SIGINT/SIGTERM handling, not rclpy's: a signal only asks the loop to stop, so that
    # it can never land inside the bag's finish (a truncated MCAP, seen once when a Ctrl-C
    # raced the close), however many signals arrive.
    stop_requested: list[int] = []
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop_requested.append(signum))
    node = None
    code = 0
    try:
        node = WorldNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop_requested and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ScenarioError, ValueError, ParameterException) as error:
        # One readable line for a bad scenario or parameter; nothing to clean up yet.
        print(f"world: {' '.join(str(error).split())}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.close_bag()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
