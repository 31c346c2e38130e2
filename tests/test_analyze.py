"""`scripts/swarm analyze BAG` on a small synthetic bag: what it writes, and that the pictures
show something (no ROS processes: the bag is written with swarm_world.bag)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from rclpy.serialization import serialize_message

from swarm_cli import analysis
from swarm_msgs_py import convert, messages, names
from swarm_world.bag import BagWriter, QoSDescription

REPO = Path(__file__).resolve().parents[1]
FLAT = REPO / "ros2_ws" / "scenarios" / "flat.yaml"
STEPS = 30
DT_NS = 100_000_000
ROBOTS = ["robot_0", "robot_1", "robot_2"]
# An equilateral triangle of side 1 m (d_u of flat.yaml) above the wall y = 0, reached from a
# spread-out start by moving linearly.
FINAL = np.array([[0.0, 1.0], [1.0, 1.0], [0.5, 1.0 + np.sqrt(3) / 2]])
START = np.array([[-1.0, 2.0], [2.0, 1.5], [0.5, 3.5]])


def _positions(step: int) -> np.ndarray:
    share = min(step / (STEPS - 10), 1.0)
    return START + share * (FINAL - START)


def write_run(folder: Path, neighbours: bool = True, gone_from: int | None = None) -> Path:
    """A run folder with run.json and bag/: roster, ground truth, clock and (optionally) every
    robot's chosen neighbours (body frame = world axes, yaw 0) for STEPS steps; from step
    ``gone_from`` on, the ground truth holds no robot (all failed)."""
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({"scenario_file": str(FLAT),
                                                 "robots": len(ROBOTS)}))
    with BagWriter(folder / "bag") as bag:
        bag.add_topic(names.CLOCK_TOPIC, "rosgraph_msgs/msg/Clock")
        bag.add_topic(names.ROSTER_TOPIC, "diagnostic_msgs/msg/DiagnosticArray",
                      QoSDescription("reliable", "transient_local", 1))
        bag.add_topic(names.GROUND_TRUTH_TOPIC, "geometry_msgs/msg/PoseArray")
        for robot in ROBOTS:
            bag.add_topic(names.robot_topic(robot, names.NEIGHBOURS),
                          "geometry_msgs/msg/PoseArray")
        bag.write(names.ROSTER_TOPIC, 0, serialize_message(messages.roster_message(0, ROBOTS)))
        for step in range(STEPS):
            stamp = step * DT_NS
            xy = _positions(step) if gone_from is None or step < gone_from else np.zeros((0, 2))
            if step == gone_from:
                bag.write(names.ROSTER_TOPIC, stamp,
                          serialize_message(messages.roster_message(stamp, [])))
            bag.write(names.CLOCK_TOPIC, stamp, convert.encode_clock(stamp))
            bag.write(names.GROUND_TRUTH_TOPIC, stamp,
                      convert.encode_pose_array(stamp, names.WORLD_FRAME, xy, np.zeros(3)))
            if not neighbours or len(xy) < len(ROBOTS):
                continue
            for index, robot in enumerate(ROBOTS):
                others = np.delete(xy, index, axis=0) - xy[index]
                bag.write(names.robot_topic(robot, names.NEIGHBOURS), stamp,
                          convert.encode_pose_array(stamp, names.base_link_frame(robot),
                                                    others, np.zeros(2)))
    return folder


def _not_blank(path: Path, size: tuple[int, int]) -> np.ndarray:
    image = Image.open(path)
    assert image.size == size, f"{path.name}: {image.size} instead of {size}"
    pixels = np.asarray(image.convert("RGB"), dtype=float)
    assert pixels.std() > 10, f"{path.name} is blank"
    return pixels


def test_analyze_writes_every_output(tmp_path) -> None:
    run = write_run(tmp_path / "run")
    (run / "summary.json").write_text(json.dumps({"law": "paper", "metrics": {"within5": -1}}))
    written = analysis.analyze(run / "bag", frames=10, fps=5, quiet=True)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["law"] == "paper"  # what only the run knew is kept; the metrics are new
    assert summary["metrics"]["within5"] == 1.0 and summary["metrics"]["robots"] == 3
    assert {"summary", "final", "metrics_csv", "metrics_json", "lattice", "fig9",
            "gif"} <= set(written)
    assert all(p.parent == run for p in written.values())  # a bag in a run folder: into it

    rows = list(csv.DictReader((run / "metrics.csv").open()))
    assert [int(r["step"]) for r in rows] == [0, 10, 20, 29]  # every 10th step and the last
    assert float(rows[-1]["within5"]) == 1.0 and float(rows[0]["within5"]) < 1.0
    assert json.loads((run / "metrics.json").read_text())["rows"][-1]["step"] == 29

    _not_blank(run / "final.png", (880, 715))
    lattice = _not_blank(run / "lattice.png", (880, 715))
    green = (lattice[..., 1] > lattice[..., 0] + 40) & (lattice[..., 1] > lattice[..., 2] + 40)
    assert green.sum() > 200, "no chosen-neighbour triangle drawn"
    _not_blank(run / "fig9.png", (990, 880))
    gif = Image.open(run / "run.gif")
    assert gif.size == (560, 448)
    assert gif.n_frames == 11  # every 3rd of 30 steps (0, 3, ..., 27) and the last (29)
    assert not (run / "run.mp4").exists() or written.get("mp4")


def test_without_neighbours_there_is_no_fig9_but_a_lattice(tmp_path) -> None:
    run = write_run(tmp_path / "run", neighbours=False)
    out = tmp_path / "elsewhere"
    written = analysis.analyze(run / "bag" / "bag_0.mcap", out=out, animation=False,
                               quiet=True)
    assert "fig9" not in written and not (out / "fig9.png").exists()
    pixels = _not_blank(out / "lattice.png", (880, 715))
    green = (pixels[..., 1] > pixels[..., 0] + 40) & (pixels[..., 1] > pixels[..., 2] + 40)
    assert green.sum() == 0


def test_a_bare_bag_needs_a_scenario(tmp_path) -> None:
    run = write_run(tmp_path / "run", neighbours=False)
    (run / "run.json").unlink()
    with pytest.raises(ValueError, match="pass --scenario"):
        analysis.analyze(run / "bag", quiet=True)
    with pytest.raises(ValueError, match="no such bag"):
        analysis.analyze(tmp_path / "nothing", quiet=True)


def test_cli_errors_are_one_line_and_exit_2(tmp_path, capsys) -> None:
    from swarm_cli import cli

    assert cli.main(["analyze", str(tmp_path / "nothing")]) == 2
    assert cli.main(["replay", str(tmp_path / "nothing")]) == 2
    assert cli.main(["topics", "--run-dir", str(tmp_path)]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 3 and all(line.startswith("swarm ") for line in errors), errors


def test_a_run_whose_robots_all_failed_still_gets_its_summary(tmp_path) -> None:
    """Every robot removed before the end (a stalled host: all declared failed) left the
    bench with a traceback in place of the run's summary."""
    from swarm_world.core.scenario import load_scenario

    run = write_run(tmp_path / "run", gone_from=20)
    summary = analysis.summarize(run, load_scenario(FLAT), {"law": "lattice"})
    assert summary["metrics"]["robots"] == 0 and summary["metrics"]["coordination_mean"] is None
    assert json.loads((run / "summary.json").read_text())["law"] == "lattice"
    assert (run / "final.png").stat().st_size > 0
