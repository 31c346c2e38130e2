"""scripts/study/stop_rule.py: its settings and a short headless run end to end."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts" / "study"))

from stop_rule import parse_setting  # noqa: E402


def test_a_setting_is_distance_and_share() -> None:
    assert parse_setting("0.05:0.95") == (0.05, 0.95)
    with pytest.raises(argparse.ArgumentTypeError, match="DISTANCE:SHARE"):
        parse_setting("0.05")


def test_a_small_swarm_stops_under_a_loose_setting_and_not_under_an_impossible_one() -> None:
    # Ten robots on the flat wall are within ±5%, with no hole, before step 600 (the first
    # clock stops at step 470 on seed 1). No robot can move less than 0 d_u, so the second
    # clock never stops; a metre a second for half the robots is still at once, so the first
    # stops once converged for 2 s.
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "study" / "stop_rule.py"), "--scenario", "flat",
         "--robots", "10", "--seed", "1", "--steps", "600", "--settle-time", "2",
         "--settings", "1.0:0.5", "0.000001:1.0"],
        capture_output=True, text=True, timeout=300, check=True).stdout
    assert "still 1.0 d_u for 0.50: stops at t = " in out
    assert "still 1e-06 d_u for 1.00: no stop by step 600" in out
