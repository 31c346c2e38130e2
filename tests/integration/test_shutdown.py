"""Ctrl-C or SIGTERM to `scripts/swarm run` ends every process within 10 s, exit 0, bag
finalized, no traceback; a second Ctrl-C does not cut the cleanup short. A SIGKILLed
orchestrator's leftovers are ended by `scripts/swarm clean`, by the PIDs it recorded."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarm_cli import bagread
from swarm_cli.procs import shm_files_of

from .conftest import REPO, SWARM
from .live import LiveRun, alive, logs_with_tracebacks

pytestmark = pytest.mark.integration

ROBOTS = "4"


@pytest.mark.parametrize("sig, to_group", [(signal.SIGINT, False), (signal.SIGTERM, False),
                                           (signal.SIGTERM, True)])
def test_a_signal_stops_everything_cleanly(tmp_path, domain_id, sig, to_group) -> None:
    run = LiveRun(tmp_path / "run", "--robots", ROBOTS, "--no-stop", "--max-time", "600",
                  "--domain-id", str(domain_id), "--seed", "2")
    try:
        run.wait_stepping()
        time.sleep(2.0)
        pids = run.pids()
        assert set(pids) == {"world", "discovery", "robot_0", "robot_1", "robot_2", "robot_3"}
        sent = time.monotonic()
        if to_group:
            # As `kill -TERM -PGID` or a service manager does: the fork server dies with it,
            # and the robots it forked must still be seen running and be stopped.
            os.killpg(run.process.pid, sig)
        else:
            os.kill(run.process.pid, sig)  # the orchestrator only, as `kill PID` does
        if sig == signal.SIGINT:
            time.sleep(0.3)
            os.kill(run.process.pid, signal.SIGINT)  # impatient: a second Ctrl-C
        while any(alive(p) for p in pids.values()) and time.monotonic() - sent < 10.0:
            time.sleep(0.1)
        left = [n for n, p in pids.items() if alive(p)]
        ended_after = time.monotonic() - sent
        output = run.finish(120)
    finally:
        run.close()
    assert not left, f"still running 10 s after {sig.name}: {left}"
    assert run.process.returncode == 0, output[-3000:]
    assert "Traceback" not in output
    assert logs_with_tracebacks(run.run_dir) == []
    frame = bagread.last_frame(run.run_dir / "bag")  # finalized: it has its MCAP footer
    assert frame is not None and len(frame.names) == 4
    assert (run.run_dir / "summary.json").exists()
    print(f"{sig.name}: every process gone {ended_after:.1f} s after the signal")


def test_clean_ends_what_a_sigkilled_orchestrator_left(tmp_path, domain_id) -> None:
    run = LiveRun(tmp_path / "run", "--robots", ROBOTS, "--no-stop", "--max-time", "600",
                  "--domain-id", str(domain_id), "--seed", "3")
    try:
        run.wait_stepping()
        pids = run.pids()
        held = shm_files_of(list(pids.values()))  # none expected: shared memory is off
        os.kill(run.process.pid, signal.SIGKILL)  # the orchestrator alone, not its group
        run.process.wait(30)
        time.sleep(1.0)
        assert all(alive(p) for p in pids.values())  # its swarm lives on, orphaned
        clean = subprocess.run([sys.executable, str(SWARM), "clean", str(run.run_dir)],
                               cwd=REPO, capture_output=True, text=True, timeout=120)
        gone = not any(alive(p) for p in pids.values())
        # Nor anything of the orchestrator's own group (its fork server, resource tracker).
        deadline = time.monotonic() + 10
        while _group(run.process.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        group_left = _group(run.process.pid)
    finally:
        run.close()
    assert not group_left, group_left
    assert not [p for p in held if p.exists()]
    assert clean.returncode == 0, clean.stdout + clean.stderr
    assert "ended 6 leftover process groups" in clean.stdout, clean.stdout
    assert gone
    # Asked with SIGINT first, the world closed its bag.
    assert bagread.last_frame(run.run_dir / "bag") is not None
    assert logs_with_tracebacks(run.run_dir) == []


def _group(pgid: int) -> list[str]:
    """Live processes of a process group, as "pid cmdline"."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            if os.getpgid(int(entry)) == pgid and alive(int(entry)):
                command = Path(f"/proc/{entry}/cmdline").read_text()[:80]
                found.append(f"{entry} {command}")
        except (ProcessLookupError, OSError):
            continue
    return found
