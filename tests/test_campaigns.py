"""A campaign stops when one of its runs is stopped, although a stopped run exits 0."""

from __future__ import annotations

import json
import os
import signal
import threading
from pathlib import Path

import pytest

from swarm_cli import campaigns

# Stands in for `scripts/swarm`: `run ... --run-dir D`, waits for SIGINT if asked (as a run
# does: it stops its swarm, writes an "interrupted" summary, exits 0), else finishes.
STUB = """import json, signal, sys, time
from pathlib import Path
run_dir = Path(sys.argv[sys.argv.index("--run-dir") + 1])
run_dir.mkdir(parents=True)
reason = "max_time"
if "--wait" in sys.argv:
    stopped = []
    signal.signal(signal.SIGINT, lambda *_: stopped.append(1))
    while not stopped:
        time.sleep(0.05)
    reason = "interrupted"
if "--interrupted" in sys.argv:
    reason = "interrupted"
(run_dir / "summary.json").write_text(json.dumps({"finish_reason": reason}))
"""


@pytest.fixture
def stub(tmp_path, monkeypatch) -> Path:
    path = tmp_path / "swarm_stub.py"
    path.write_text(STUB)
    monkeypatch.setattr(campaigns, "SWARM", path)
    return path


def test_a_finished_run_gives_its_summary(stub, tmp_path) -> None:
    assert campaigns._run([], tmp_path / "a") == {"finish_reason": "max_time"}


def test_ctrl_c_stops_the_campaign(stub, tmp_path) -> None:
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(SystemExit, match="stopped"):
        campaigns._run(["--wait"], tmp_path / "b")
    timer.join()
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["finish_reason"] == \
        "interrupted"


def test_a_run_stopped_from_elsewhere_stops_the_campaign(stub, tmp_path) -> None:
    with pytest.raises(SystemExit, match="interrupted"):
        campaigns._run(["--interrupted"], tmp_path / "c")


def test_the_results_page_states_the_stop_rule_the_world_is_given() -> None:
    world = {"converged_share": 0.95, "converged_holes": 0, "still_share": 0.9,
             "still_distance": 0.05, "metrics_every": 10, "settle_time": 10.0}
    text = campaigns._stop_rule_text(world)
    assert text.startswith("converged (within d_u ± 5% ≥ 95% with no hole, and 90% of the robots "
                           "moving less than 0.05 d_u between metric updates, every 10 steps; "
                           "both for 10 s")
    assert " with at most 2 holes," in campaigns._stop_rule_text({**world, "converged_holes": 2})
    assert "hole" not in campaigns._stop_rule_text({**world, "converged_holes": -1})
