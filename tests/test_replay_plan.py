"""What a replay will publish (topics, types, QoS, clock, window), recorded QoS, and the YAML
of `scripts/swarm topics --echo`; no ROS processes."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseArray
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from swarm_cli import replay
from swarm_msgs_py import convert, introspect, names, qos
from swarm_world.bag import BagWriter, QoSDescription


def _bag(folder: Path, clock: bool = True) -> Path:
    with BagWriter(folder) as bag:
        if clock:
            bag.add_topic(names.CLOCK_TOPIC, "rosgraph_msgs/msg/Clock",
                          QoSDescription("best_effort", "volatile", 1))
        bag.add_topic("/a", "geometry_msgs/msg/PoseArray")
        bag.add_topic("/latched", "diagnostic_msgs/msg/DiagnosticArray",
                      QoSDescription("reliable", "transient_local", 1))
        for k in range(5):
            stamp = 1_000_000_000 + k * 500_000_000
            if clock:
                bag.write(names.CLOCK_TOPIC, stamp, convert.encode_clock(stamp))
            bag.write("/a", stamp, convert.encode_pose_array(stamp, "world",
                                                             [[float(k), 0.0]], [0.0]))
    return folder


def test_plan_topics_qos_and_clock(tmp_path) -> None:
    bag = _bag(tmp_path / "bag")
    plan = replay.make_plan(bag, replay.ReplayOptions(bag))
    by_topic = {t.topic: t for t in plan.topics}
    assert set(by_topic) == {"/clock", "/a", "/latched"}  # even a topic without messages
    assert plan.clock == "recorded"
    assert by_topic["/a"].type_name == "geometry_msgs/msg/PoseArray"
    latched = qos.from_recorded(by_topic["/latched"].qos)
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert latched.reliability == ReliabilityPolicy.RELIABLE and latched.depth == 1
    clock = qos.from_recorded(by_topic["/clock"].qos)
    assert clock.reliability == ReliabilityPolicy.BEST_EFFORT
    # The window is relative to the bag's first message (1 s here).
    assert (plan.start_ns, plan.end_ns) == (1_000_000_000, 3_000_000_001)

    only = replay.make_plan(bag, replay.ReplayOptions(bag, topics=("/a",), start=0.5, end=1.5))
    assert {t.topic for t in only.topics} == {"/a", "/clock"}
    assert (only.start_ns, only.end_ns) == (1_500_000_000, 2_500_000_000)
    synth = replay.make_plan(bag, replay.ReplayOptions(bag, clock_hz=20.0))
    assert synth.clock == "synthesized" and "/clock" not in {t.topic for t in synth.topics}
    assert replay.make_plan(bag, replay.ReplayOptions(bag, no_clock=True)).clock == "none"


def test_a_bag_without_clock_gets_a_synthesized_one(tmp_path) -> None:
    bag = _bag(tmp_path / "bag", clock=False)
    plan = replay.make_plan(bag, replay.ReplayOptions(bag))
    assert plan.clock == "synthesized" and plan.clock_hz == 10.0


@pytest.mark.parametrize(("options", "message"), [
    ({"rate": 0.0}, "--rate must be > 0"),
    ({"topics": ("/nope",)}, "no topic /nope"),
    ({"start": 1.5, "end": 1.0}, "must come after --start"),
    ({"start": 10.0}, "past the bag's end"),
    ({"clock_hz": -1.0}, "--clock-hz must be > 0"),
])
def test_bad_options_are_one_readable_error(tmp_path, options, message) -> None:
    bag = _bag(tmp_path / "bag")
    with pytest.raises(ValueError, match=message):
        replay.make_plan(bag, replay.ReplayOptions(bag, **options))


def test_find_bag(tmp_path) -> None:
    bag = _bag(tmp_path / "run" / "bag")
    assert replay.find_bag(tmp_path / "run") == bag
    assert replay.find_bag(bag / "bag_0.mcap") == bag / "bag_0.mcap"
    with pytest.raises(ValueError, match="no such bag"):
        replay.find_bag(tmp_path / "missing")


def test_recorded_qos_accepts_names_and_old_enums() -> None:
    named = qos.from_recorded({"history": "keep_last", "depth": 5, "reliability": "best_effort",
                               "durability": "transient_local"})
    assert (named.depth, named.reliability, named.durability) == (
        5, ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.TRANSIENT_LOCAL)
    old = qos.from_recorded({"history": 1, "depth": 0, "reliability": 1, "durability": 2})
    assert (old.depth, old.reliability, old.durability) == (
        10, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    with pytest.raises(ValueError, match="unknown reliability"):
        qos.from_recorded({"reliability": "sometimes"})


def test_echo_yaml_reads_back_as_the_message() -> None:
    poses = PoseArray(poses=[Pose(), Pose()])
    poses.header.frame_id = "world"
    diagnostics = DiagnosticArray(status=[DiagnosticStatus(
        name="a: b", message="", values=[
            KeyValue(key="k", value="-1"), KeyValue(key="step", value="180"),
            KeyValue(key="it's", value="true"), KeyValue(key="x", value="a\nb")])])
    for message in (poses, diagnostics):
        assert yaml.safe_load(introspect.message_to_yaml(message)) == introspect.to_plain(message)
    assert introspect.message_class("geometry_msgs/msg/PoseArray") is PoseArray
    with pytest.raises(ValueError, match="not installed"):
        introspect.message_class("nope_msgs/msg/Nope")


class _FakeTime:
    """A wall clock that moves only when someone waits on the stop event."""

    def __init__(self) -> None:
        self.now = 0.0
        self.stopped = False

    def __call__(self) -> float:
        return self.now

    # the threading.Event interface wait_until uses
    def wait(self, seconds: float) -> bool:
        self.now += seconds
        return self.stopped

    def is_set(self) -> bool:
        return self.stopped


def test_synthesized_clock_ticks_at_its_rate_and_does_not_burst_after_a_stall() -> None:
    fake = _FakeTime()
    ticks: list[int] = []
    ticker = replay.ClockTicker(ticks.append, hz=8.0, rate=2.0, start_ns=5_000_000_000,
                                wall0=0.0)  # a period of 0.125 s: exact in floating point
    assert replay.wait_until(1.0, fake, ticker, now=fake)
    assert fake.now == 1.0
    # at 0, 0.125, ..., 1.0 s wall; sim time = start + 2 x wall: 5.0, 5.25, ..., 7.0 s
    assert ticks == [5_000_000_000 + k * 250_000_000 for k in range(9)]
    fake.now = 6.0  # a 5 s stall (a loaded machine): one tick now, not forty
    assert replay.wait_until(6.05, fake, ticker, now=fake)
    assert len(ticks) == 10 and ticks[-1] == 17_000_000_000
    fake.stopped = True
    assert not replay.wait_until(7.0, fake, None, now=fake)
