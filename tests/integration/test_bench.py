"""`scripts/swarm bench` end to end on a tiny swarm: it runs and writes its page and its JSON.

The figures are benchmark output, not assertions: only that they are there."""

from __future__ import annotations

import json

import pytest

pytestmark = pytest.mark.integration


def test_bench_runs_end_to_end_and_writes_its_files(tmp_path, domain_id, swarm_cli) -> None:
    page = tmp_path / "benchmarks.md"
    page.write_text("# Benchmarks\n\nnotes above\n\n<!-- bench:begin (x) -->\nold\n"
                    "<!-- bench:end -->\n\nnotes below\n")
    result = swarm_cli("bench", "--robots", "4", "--max-time", "5", "--world-sizes", "30",
                       "--world-steps", "3", "--out", str(page), "--work", str(tmp_path / "runs"),
                       "--domain-id", str(domain_id))
    assert result.returncode == 0, result.stdout[-3000:]
    text = page.read_text()
    assert "notes above" in text and "notes below" in text and "\nold\n" not in text
    assert "| 4 | 1 | real |" in text
    report = json.loads(page.with_suffix(".json").read_text())
    assert report["machine"]["cores"] >= 1
    kinds = {entry["kind"]: entry for entry in report["swarms"]}
    assert set(kinds) == {"robot", "echo"}
    for entry in kinds.values():
        assert entry["exit_code"] == 0
        assert entry["robots"] == 4
        assert entry["step_median_ms"] > 0
        assert entry["discovery_s"] is not None
        assert entry["resources"]["cpu_total_cores"] > 0
        assert entry["resources"]["rss_per_robot_mib"] > 0
    assert report["world_ticks"][0]["robots"] == 30
    assert report["world_ticks"][0]["tick_ms"] > 0
