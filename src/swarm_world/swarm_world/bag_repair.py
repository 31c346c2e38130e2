"""What a killed bag writer leaves, read back, and rebuilt into a finished rosbag2 bag.

A writer killed mid-run (SIGKILL, power loss of the process) leaves an MCAP file without its
summary and footer: every chunk written so far is whole, the open one is lost, and the last
bytes may be half a chunk. :func:`scan` reads such a file front to back and stops cleanly at
the first record it cannot read. :func:`repair` writes the readable records into a fresh file
(chunks, message indexes, statistics, summary, the ``rosbag2`` record) and a ``metadata.yaml``
that matches it; the original is kept beside it as ``<file>.before-repair``. ROS-free: mcap only.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.records import Channel, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from swarm_world.bag import (
    BagWriter,
    QoSDescription,
    TopicRecord,
    bag_metadata,
    write_metadata_yaml,
)

MAGIC = b"\x89MCAP0\r\n"
KEPT_SUFFIX = ".before-repair"


def locate(path: Path) -> tuple[Path, Path]:
    """The bag folder and its .mcap file, from a run folder, a bag folder or the .mcap itself.

    Raises:
        ValueError: no bag there, or a folder with more than one .mcap file.
    """
    path = Path(path)
    if path.is_file():
        return path.parent, path
    folder = path / "bag" if (path / "bag").is_dir() else path
    if not folder.is_dir():
        raise ValueError(f"{path}: no such bag, bag folder or run folder")
    files = sorted(folder.glob("*.mcap"))
    if len(files) != 1:
        raise ValueError(f"{folder}: expected one .mcap file, found {len(files)}")
    return folder, files[0]


def has_footer(path: Path) -> bool:
    """True if the file ends with the MCAP magic (its writer finished it)."""
    path = Path(path)
    size = path.stat().st_size
    if size < 2 * len(MAGIC):
        return False
    with path.open("rb") as stream:
        stream.seek(size - len(MAGIC))
        return stream.read() == MAGIC


class Scan:
    """A front-to-back read of an MCAP file that stops at the first unreadable record.

    Iterate :meth:`records`; afterwards ``complete`` says whether the footer was reached and
    ``problem`` why not (one line).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.complete = False
        self.problem = ""

    def records(self) -> Iterator[McapRecord]:
        with self.path.open("rb") as stream:
            iterator = StreamReader(stream, validate_crcs=True).records
            while True:
                try:
                    record = next(iterator)
                except StopIteration:
                    self.complete = True
                    return
                except Exception as error:  # noqa: BLE001 - any damage ends the readable part
                    name = type(error).__name__
                    self.problem = (f"no MCAP footer: the file ends after its last complete "
                                    f"record ({name})" if name == "EndOfFile" else
                                    f"unreadable record after the readable part ({name}: "
                                    f"{error})")
                    return
                yield record

    def messages(self) -> Iterator[tuple[Channel, Message]]:
        """Every readable message with its channel, in file order."""
        channels: dict[int, Channel] = {}
        for record in self.records():
            if isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message) and record.channel_id in channels:
                yield channels[record.channel_id], record


@dataclass
class RepairReport:
    """What :func:`repair` did."""

    folder: Path
    mcap: Path
    action: str  # "rebuilt", "metadata", "nothing"
    messages: int
    topics: int
    problem: str = ""  # why the file needed rebuilding
    kept: Path | None = None  # the original file, moved aside
    orphans: int = 0  # messages whose channel record was lost (not recoverable)
    counts: dict[str, int] = field(default_factory=dict)


def _qos(channel: Channel) -> QoSDescription:
    try:
        profile = yaml.safe_load(channel.metadata.get("offered_qos_profiles", ""))[0]
        return QoSDescription(reliability=profile["reliability"],
                              durability=profile["durability"], depth=int(profile["depth"]))
    except (TypeError, KeyError, IndexError, ValueError, yaml.YAMLError):
        return QoSDescription()  # not what we write: rosbag2's default offer


def _custom_data(records: list[dict[str, str]], folder: Path) -> dict[str, str]:
    """custom_data from the bag's rosbag2 records, then the provisional metadata.yaml."""
    custom: dict[str, str] = {}
    texts = [r.get("serialized_metadata", "") for r in records]
    with contextlib.suppress(OSError, TypeError, KeyError, yaml.YAMLError):
        texts.append(yaml.safe_load((folder / "metadata.yaml").read_text())
                     ["rosbag2_bagfile_information"])
    for text in texts:
        try:
            info = yaml.safe_load(text) if isinstance(text, str) else text
            custom.update({str(k): str(v) for k, v in (info.get("custom_data") or {}).items()})
        except (AttributeError, yaml.YAMLError):
            continue
    return custom


def _summary_metadata(mcap: Path) -> dict:
    """metadata.yaml's content computed from a finished file's summary."""
    with mcap.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise ValueError(f"{mcap}: finished but without summary statistics")
        records = [m.metadata for m in reader.iter_metadata() if m.name == "rosbag2"]
    stats = summary.statistics
    topics = [TopicRecord(c.topic, summary.schemas[c.schema_id].name, _qos(c),
                          c.metadata.get("topic_type_hash", ""), c.id,
                          stats.channel_message_counts.get(c.id, 0))
              for c in summary.channels.values()]
    count = stats.message_count
    start = stats.message_start_time if count else 2**63 - 1
    return bag_metadata(mcap.name, topics, start, stats.message_end_time if count else 0, count,
                        _custom_data(records, mcap.parent))


def _metadata_agrees(folder: Path, expected: dict) -> bool:
    try:
        info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        counts = {t["topic_metadata"]["name"]: t["message_count"]
                  for t in info["topics_with_message_count"]}
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return False
    wanted = {t["topic_metadata"]["name"]: t["message_count"]
              for t in expected["topics_with_message_count"]}
    return (counts == wanted and info.get("message_count") == expected["message_count"]
            and info.get("starting_time") == expected["starting_time"]
            and info.get("duration") == expected["duration"]
            and info.get("relative_file_paths") == expected["relative_file_paths"])


def repair(path: Path) -> RepairReport:
    """Make the bag at ``path`` (run folder, bag folder or .mcap) a finished, consistent bag.

    A finished file whose metadata.yaml disagrees with its summary gets a new metadata.yaml. An
    unfinished one is rewritten: every message of every complete chunk, every channel and
    schema seen, with its recorded QoS, type hash and definition, into a new file with indexes,
    statistics and summary; the original is moved to ``<file>.before-repair``.

    Raises:
        ValueError: no bag at ``path``, nothing readable in it, or an earlier repair's
            ``.before-repair`` file is still there.
    """
    folder, mcap = locate(path)
    if has_footer(mcap):
        try:
            expected = _summary_metadata(mcap)
        except Exception:  # noqa: BLE001 - a damaged summary: rebuild the whole file
            expected = None
        if expected is not None:
            counts = {t["topic_metadata"]["name"]: t["message_count"]
                      for t in expected["topics_with_message_count"]}
            report = RepairReport(folder, mcap, "nothing", expected["message_count"],
                                  len(counts), counts=counts)
            if not _metadata_agrees(folder, expected):
                write_metadata_yaml(folder, expected)
                report.action = "metadata"
            return report
    kept = mcap.with_name(mcap.name + KEPT_SUFFIX)
    if kept.exists():
        raise ValueError(f"{kept} is still there from an earlier repair; move it away first")
    staging = folder.parent / f".{folder.name}.repair"
    shutil.rmtree(staging, ignore_errors=True)
    scan = Scan(mcap)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    records: list[dict[str, str]] = []
    orphans = 0
    writer = BagWriter(staging / folder.name, file_name=mcap.name)
    try:

        def add(channel: Channel) -> bool:
            schema = schemas.get(channel.schema_id)
            if schema is None:
                return False
            writer.add_topic(channel.topic, schema.name, _qos(channel),
                             definition=schema.data.decode("utf-8"),
                             type_hash=channel.metadata.get("topic_type_hash", ""))
            return True

        added: set[int] = set()
        for record in scan.records():
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Metadata) and record.name == "rosbag2":
                records.append(record.metadata)
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None or (record.channel_id not in added and not add(channel)):
                    orphans += 1
                    continue
                added.add(record.channel_id)
                writer.write(channel.topic, record.log_time, record.data, record.publish_time)
        for channel_id, channel in channels.items():
            if channel_id not in added:
                add(channel)  # a topic without messages is still a topic of the bag
        writer.custom_data.update(_custom_data(records, folder))
        writer.custom_data["repaired"] = scan.problem or "summary unreadable"
        topics = writer.topics
    finally:
        writer.close()
    if writer.message_count == 0 and not topics:
        shutil.rmtree(staging, ignore_errors=True)
        raise ValueError(f"{mcap}: nothing readable to repair ({scan.problem or 'empty'})")
    os.replace(mcap, kept)
    os.replace(writer.path, mcap)
    os.replace(writer.folder / "metadata.yaml", folder / "metadata.yaml")
    shutil.rmtree(staging, ignore_errors=True)
    return RepairReport(folder, mcap, "rebuilt", writer.message_count, len(topics),
                        scan.problem, kept, orphans, {t.name: t.count for t in topics})
