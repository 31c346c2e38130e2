"""Bad scenario files and flags: `scripts/swarm run` says what is wrong in one line, exits 2,
prints no traceback and starts nothing (not even a run folder)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SWARM = REPO / "scripts" / "swarm"
GOOD = {"robots": 4, "free_space": {"exterior": {"rect": [-5, 0, 5, 5]}},
        "placement": {"region": {"rect": [-5, 0.3, 5, 5]}}}


def _swarm_run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SWARM), "run", *args, "--run-dir",
                           str(tmp_path / "run")], cwd=REPO, capture_output=True, text=True,
                          timeout=120)


def _scenario(tmp_path: Path, content: dict | str, name: str = "bad.yaml") -> str:
    path = tmp_path / name
    path.write_text(content if isinstance(content, str) else yaml.safe_dump(content))
    return str(path)


@pytest.mark.parametrize("content, args, expected", [
    ({**GOOD, "robots": -3}, (), "scenario bad.yaml: robots: must be > 0, got -3"),
    ({**GOOD, "colour": "red"}, (), "scenario bad.yaml: colour: unknown key"),
    ({**GOOD, "spacing": 0}, (), "scenario bad.yaml: spacing: must be > 0, got 0"),
    ({**GOOD, "free_space": {"exterior": [[0, 0], [5, 5], [5, 0], [0, 5]]}}, (),
     "scenario bad.yaml: free_space.exterior: must be a simple polygon"),
    ({**GOOD, "time": {"dt": 0}}, (), "scenario bad.yaml: time.dt: must be > 0, got 0"),
    (GOOD, ("--robots", "500"), "scenario bad.yaml: robots: 500 robots do not fit"),
    ("robots: [1, 2\n", (), "scenario bad.yaml: line 2: not valid YAML or JSON"),
    (GOOD, ("--step-deadline", "-1"), "--step-deadline: must be in 0.01..600 s, got -1"),
    (GOOD, ("--domain-id", "500"), "--domain-id: must be in 0..101, got 500"),
    (GOOD, ("--robot-kind", "timed", "--robots-per-process", "2"),
     "--robot-kind timed: one robot per process only"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, content, args, expected) -> None:
    result = _swarm_run(tmp_path, "--scenario", _scenario(tmp_path, content), *args)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    assert not (tmp_path / "run").exists()  # nothing was started


def test_a_missing_scenario_file(tmp_path: Path) -> None:
    result = _swarm_run(tmp_path, "--scenario", str(tmp_path / "nowhere.yaml"))
    assert result.returncode == 2
    assert result.stderr.strip() == f"swarm run: scenario {tmp_path / 'nowhere.yaml'}: no such file"
    result = _swarm_run(tmp_path, "--scenario", "no_such_scenario")
    assert result.returncode == 2
    assert "no_such_scenario: no such file or shipped scenario" in result.stderr
    assert not (tmp_path / "run").exists()


def test_a_bad_params_file_is_one_line_and_nothing_starts(tmp_path: Path) -> None:
    params = tmp_path / "mine.yaml"
    params.write_text("/**:\n  ros__parameters:\n    lattice: {front_snp: 0.0}\n")
    result = _swarm_run(tmp_path, "--scenario", _scenario(tmp_path, GOOD),
                        "--params-file", str(params))
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"swarm run: robot parameters: --params-file {params}: "
                               "unknown parameter lattice.front_snp"), lines[0]
    assert not (tmp_path / "run").exists()
