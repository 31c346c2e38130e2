"""Checks of a recorded bag shared by the bag tests: two independent readers, and metadata.yaml
against the .mcap it describes. (A plain module: tests/ is on sys.path under pytest.)"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def mcap_ros2_messages(path: Path) -> list:
    """(channel, decoded message) for every message, by mcap-ros2-support's own CDR decoder."""
    with Path(path).open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(channel, message) for _, channel, _, message
                in reader.iter_decoded_messages(log_time_order=True)]


def rosbags_counts(folder: Path) -> tuple[dict[str, int], Counter]:
    """rosbags' per-topic counts from metadata.yaml, and what it actually deserializes."""
    typestore = get_typestore(Stores.EMPTY)  # only what the bag itself describes
    decoded: Counter[str] = Counter()
    with Reader(folder) as reader:
        listed = {c.topic: c.msgcount for c in reader.connections}
        for connection in reader.connections:
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        for connection, _, raw in reader.messages():
            typestore.deserialize_cdr(raw, connection.msgtype)
            decoded[connection.topic] += 1
    return listed, decoded


def metadata(folder: Path) -> dict:
    return yaml.safe_load((Path(folder) / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]


def check_metadata_matches_mcap(folder: Path) -> dict:
    """Assert metadata.yaml says what the .mcap's summary and rosbag2 record say; returns it."""
    info = metadata(folder)
    (name,) = info["relative_file_paths"]
    with (Path(folder) / name).open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        # rosbag2 reads every "rosbag2" record in turn: the last (written at close) counts.
        record = [m for m in reader.iter_metadata() if m.name == "rosbag2"][-1]
        profile = reader.get_header().profile
    assert profile == "ros2"
    stats = summary.statistics
    assert len(summary.chunk_indexes) == stats.chunk_count > 0
    assert all(index.message_index_length > 0 for index in summary.chunk_indexes)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["message_count"] == stats.message_count
    assert info["starting_time"]["nanoseconds_since_epoch"] == stats.message_start_time
    assert info["duration"]["nanoseconds"] == stats.message_end_time - stats.message_start_time
    assert info["files"] == [{"path": name, "starting_time": info["starting_time"],
                              "duration": info["duration"], "message_count": stats.message_count}]
    channels = {c.topic: c for c in summary.channels.values()}
    assert len(info["topics_with_message_count"]) == len(channels)
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        channel = channels[meta["name"]]
        assert entry["message_count"] == stats.channel_message_counts.get(channel.id, 0)
        assert meta["type"] == summary.schemas[channel.schema_id].name
        assert summary.schemas[channel.schema_id].encoding == "ros2msg"
        assert channel.message_encoding == meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == channel.metadata["topic_type_hash"]
        assert meta["type_description_hash"].startswith("RIHS01_")
        assert meta["offered_qos_profiles"] == yaml.safe_load(
            channel.metadata["offered_qos_profiles"])
    stored = yaml.safe_load(record.metadata["serialized_metadata"])
    assert stored["message_count"] == info["message_count"]
    assert stored["custom_data"] == info["custom_data"]
    return info
