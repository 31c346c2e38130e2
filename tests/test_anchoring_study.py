"""scripts/study/anchoring.py: each robot's anchor, when and where, read from its law."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts" / "study"))

from anchoring import anchoring, report  # noqa: E402
from study_headless import study_scenario  # noqa: E402

from swarm_cli import headless  # noqa: E402


def test_every_anchored_robot_is_noted_once_with_its_anchor_and_place() -> None:
    scenario = study_scenario("flat", 1, 12)
    state = headless.start(scenario, {})
    events = anchoring(state, 40)
    anchored = [core.law.anchored_by for core in state.cores.values() if core.law.anchored_by]
    assert len(events) == len(anchored) > 0
    assert sorted(a for _, a, _ in events) == sorted(anchored)
    steps = [s for s, _, _ in events]
    assert steps == sorted(steps) and steps[0] >= 1 and steps[-1] <= 40
    # A border anchor is a border seen within front_snap (1.3 d_u): the true distance is near.
    assert all(d < 1.6 for _, a, d in events if a == "border")
    assert any(a == "border" for _, a, _ in events)  # the spread touches the wall
    text = report(events, 12, 2.0)
    assert text.splitlines()[0].startswith(f"anchored {len(events)} of 12: border ")
