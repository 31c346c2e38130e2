"""`swarm run --params-file`: the user's robot parameters reach every robot node."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from swarm_cli import bagread

pytestmark = pytest.mark.integration

ROBOTS = 5


def test_a_params_file_reaches_every_robot(tmp_path, domain_id, swarm_cli) -> None:
    params = tmp_path / "still.yaml"
    # A dead band of 1000 d_u: every target counts as reached, so no robot ever moves (left to
    # the defaults these robots move within a step: tests/integration/test_packed.py). Written
    # as an integer where the node declares a real: the run must hand the node a real, or the
    # robot processes would refuse the parameter and die.
    params.write_text("/**:\n  ros__parameters:\n    dead_band: 1000\n")
    run_dir = tmp_path / "run"
    result = swarm_cli("run", "--robots", str(ROBOTS), "--seed", "5", "--max-time", "3",
                       "--no-stop", "--step-deadline", "30", "--run-dir", str(run_dir),
                       "--domain-id", str(domain_id), "--params-file", str(params))
    assert result.returncode == 0, result.stdout[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["unclean_exits"] == {}
    assert summary["params_file"] == str(params)
    written = yaml.safe_load((run_dir / "params" / "robot.yaml").read_text())
    assert written["/**"]["ros__parameters"]["dead_band"] == 1000.0
    frames = list(bagread.frames(run_dir / "bag"))
    assert len(frames) == 31  # the start and 30 steps
    for frame in frames[1:]:
        np.testing.assert_array_equal(frame.xy, frames[0].xy)
