"""``scripts/swarm bag ...``: look into a run's bag and repair one whose writer was killed.

``bag info RUN_OR_BAG`` prints whether the bag is finished, its time span and every topic's
type and message count (from the summary, or by reading a killed writer's file front to back).
``bag repair RUN_OR_BAG`` rebuilds an unfinished bag's MCAP summary and ``metadata.yaml``
(``swarm_world.bag_repair``). RUN_OR_BAG is a run folder, a bag folder or a .mcap file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _info(args: argparse.Namespace) -> int:
    from collections import Counter

    import yaml
    from mcap.reader import make_reader

    from swarm_world import bag_repair

    folder, mcap = bag_repair.locate(Path(args.bag))
    counts: Counter[str] = Counter()
    types: dict[str, str] = {}
    start, end = None, None
    finished = bag_repair.has_footer(mcap)
    problem = ""
    if finished:
        with mcap.open("rb") as stream:
            summary = make_reader(stream).get_summary()
        stats = summary.statistics
        for channel in summary.channels.values():
            types[channel.topic] = summary.schemas[channel.schema_id].name
            counts[channel.topic] += stats.channel_message_counts.get(channel.id, 0)
        if stats.message_count:
            start, end = stats.message_start_time, stats.message_end_time
    else:
        scan = bag_repair.Scan(mcap)
        schemas: dict[int, str] = {}
        channel_topics: dict[int, str] = {}
        for record in scan.records():
            kind = type(record).__name__
            if kind == "Schema":
                schemas[record.id] = record.name
            elif kind == "Channel":
                types[record.topic] = schemas.get(record.schema_id, "?")
                channel_topics[record.id] = record.topic
            elif kind == "Message" and record.channel_id in channel_topics:
                counts[channel_topics[record.channel_id]] += 1
                start = record.log_time if start is None else min(start, record.log_time)
                end = record.log_time if end is None else max(end, record.log_time)
        problem = scan.problem
    print(f"bag:      {folder}")
    print(f"file:     {mcap.name} ({mcap.stat().st_size / 1e6:.1f} MB), "
          + ("finished" if finished else f"UNFINISHED: {problem}; run `scripts/swarm bag "
                                          f"repair {args.bag}`"))
    if start is not None:
        print(f"time:     {start * 1e-9:.3f} .. {end * 1e-9:.3f} s ({(end - start) * 1e-9:.3f} s)")
    print(f"messages: {sum(counts.values())} on {len(types)} topics")
    try:
        info = yaml.safe_load((folder / "metadata.yaml").read_text())
        custom = info["rosbag2_bagfile_information"].get("custom_data") or {}
        if custom:
            print("custom:   " + ", ".join(f"{k}={v}" for k, v in sorted(custom.items())))
    except (OSError, KeyError, TypeError, yaml.YAMLError) as error:
        print(f"metadata.yaml: unreadable ({error})")
    if args.topics:
        width = max((len(t) for t in types), default=5)
        for topic in sorted(types):
            print(f"  {topic:<{width}}  {counts[topic]:>8}  {types[topic]}")
    return 0


def _repair(args: argparse.Namespace) -> int:
    from swarm_world import bag_repair

    report = bag_repair.repair(Path(args.bag))
    if report.action == "nothing":
        print(f"{report.mcap}: finished and consistent with metadata.yaml; nothing to repair "
              f"({report.messages} messages on {report.topics} topics)")
    elif report.action == "metadata":
        print(f"{report.mcap}: finished; metadata.yaml rebuilt from its summary "
              f"({report.messages} messages on {report.topics} topics)")
    else:
        print(f"{report.mcap}: rebuilt from its readable part ({report.problem}): "
              f"{report.messages} messages on {report.topics} topics"
              + (f", {report.orphans} messages without a channel record lost"
                 if report.orphans else ""))
        print(f"  the original file is kept as {report.kept}")
    return 0


def _guarded(handler):
    def run(args: argparse.Namespace) -> int:
        try:
            return handler(args)
        except (ValueError, OSError) as error:
            print(f"swarm bag {args.bag_command}: {error}", file=sys.stderr)
            return 2

    return run


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``bag info`` and ``bag repair`` to the ``scripts/swarm`` sub-commands."""
    bag = sub.add_parser("bag", help="inspect a run's bag, or repair one whose world was killed")
    verbs = bag.add_subparsers(dest="bag_command", required=True)
    info = verbs.add_parser("info", help="finished or not, time span, topics and counts")
    info.add_argument("bag", help="run folder, bag folder or .mcap file")
    info.add_argument("--topics", action="store_true", help="list every topic")
    info.set_defaults(handler=_guarded(_info))
    repair = verbs.add_parser("repair", help="rebuild an unfinished bag's summary and "
                                             "metadata.yaml from its readable chunks")
    repair.add_argument("bag", help="run folder, bag folder or .mcap file")
    repair.set_defaults(handler=_guarded(_repair))
