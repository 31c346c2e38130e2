"""Reading a swarm bag back: ground truth frames, rosters, events, status, reports.

Uses the ``mcap`` reader and the contract's CDR codecs (``swarm_msgs_py.convert``) for the
per-step streams; low-rate DiagnosticArrays go through ``rclpy.serialization``. A bag whose
writer was killed (no summary, no footer) is read front to back, in file order (which is time
order for what the world writes), up to its last complete chunk; ``scripts/swarm bag repair``
makes it a finished bag for other tools.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message

from swarm_msgs_py import convert, messages, names
from swarm_world import bag_repair


@dataclass(frozen=True)
class Frame:
    """Ground truth at one step: robot names and their poses (world frame)."""

    stamp_ns: int
    names: list[str]
    xy: np.ndarray  # (n, 2) metres
    yaw: np.ndarray  # (n,) radians


def mcap_path(bag: Path) -> Path:
    """The .mcap file of a bag folder (or the file itself)."""
    bag = Path(bag)
    if bag.is_file():
        return bag
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {bag}")
    return files[0]


def _messages(bag: Path, topics: list[str]) -> Iterator[tuple[str, int, bytes]]:
    path = mcap_path(bag)
    if not bag_repair.has_footer(path):
        wanted = set(topics)
        scan = bag_repair.Scan(path)
        for channel, message in scan.messages():
            if channel.topic in wanted:
                yield channel.topic, message.log_time, message.data
        return
    with path.open("rb") as stream:
        try:
            reader = make_reader(stream)
            found = reader.iter_messages(topics=topics, log_time_order=True)
            for _, channel, message in found:
                yield channel.topic, message.log_time, message.data
        except Exception as error:  # noqa: BLE001 - a damaged summary or chunk
            raise ValueError(f"{path} is damaged ({type(error).__name__}: {error}); "
                             "`scripts/swarm bag repair` rebuilds it from its readable part"
                             ) from error


def frames(bag: Path, every: int = 1) -> Iterator[Frame]:
    """Ground-truth frames in time order (every ``every``-th), each with its roster."""
    roster: list[str] = []
    count = 0
    for topic, _, data in _messages(bag, [names.ROSTER_TOPIC, names.GROUND_TRUTH_TOPIC]):
        if topic == names.ROSTER_TOPIC:
            roster = messages.parse_roster(deserialize_message(data, DiagnosticArray))
            continue
        if count % every == 0:
            truth = convert.decode_pose_array(data, topic)
            if len(roster) != truth.positions.shape[0]:
                raise ValueError(f"ground truth at {truth.stamp_ns} ns has "
                                 f"{truth.positions.shape[0]} poses for {len(roster)} names")
            yield Frame(truth.stamp_ns, list(roster), truth.xy.copy(), truth.yaw)
        count += 1


def last_frame(bag: Path) -> Frame | None:
    last = None
    for frame in frames(bag):
        last = frame
    return last


def events(bag: Path) -> list[messages.SwarmEvent]:
    found: list[messages.SwarmEvent] = []
    for _, _, data in _messages(bag, [names.EVENTS_TOPIC]):
        found.extend(messages.parse_events(deserialize_message(data, DiagnosticArray)))
    return found


def statuses(bag: Path) -> list[dict[str, str]]:
    found = []
    for _, _, data in _messages(bag, [names.STATUS_TOPIC]):
        status = messages.parse_status(deserialize_message(data, DiagnosticArray))
        if status is not None:
            found.append(status)
    return found


def reports(bag: Path, robot_names: list[str]) -> Iterator[tuple[str, convert.PoseArrayData]]:
    """Every robot's neighbours reports (the two neighbours it chose), in time order."""
    topics = {names.robot_topic(n, names.NEIGHBOURS): n for n in robot_names}
    for topic, _, data in _messages(bag, list(topics)):
        yield topics[topic], convert.decode_pose_array(data, topic)


@dataclass(frozen=True)
class RecordedTopic:
    """One topic of a bag: its name, message type and the QoS its publisher offered.

    Attributes:
        topic: fully qualified name.
        type_name: e.g. "geometry_msgs/msg/PoseArray".
        qos: the first recorded offered QoS profile, as the bag stores it (policy names or, in
            pre-Jazzy bags, integer enums); empty if the bag has none.
        count: messages of this topic in the bag.
    """

    topic: str
    type_name: str
    qos: dict
    count: int


def recorded_topics(bag: Path) -> list[RecordedTopic]:
    """The topics of a finished bag, from its MCAP summary (channels, schemas, statistics)."""
    import yaml

    path = mcap_path(bag)
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    if summary is None:
        raise ValueError(f"{path} has no MCAP summary (its writer did not finish)")
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    found = []
    for channel_id, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        if schema is None:
            raise ValueError(f"{path}: topic {channel.topic} has no schema")
        profiles = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "") or "[]")
        if isinstance(profiles, str):  # very old bags: a YAML string inside the string
            profiles = yaml.safe_load(profiles)
        found.append(RecordedTopic(channel.topic, schema.name,
                                   dict(profiles[0]) if profiles else {},
                                   int(counts.get(channel_id, 0))))
    return found


def raw_messages(bag: Path, topics: list[str], start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[tuple[str, int, bytes]]:
    """(topic, log time ns, CDR bytes) of ``topics``, in log-time order, in [start, end)."""
    path = mcap_path(bag)
    with path.open("rb") as stream:
        reader = make_reader(stream)
        for _, channel, message in reader.iter_messages(topics=topics, start_time=start_ns,
                                                        end_time=end_ns, log_time_order=True):
            yield channel.topic, message.log_time, message.data
