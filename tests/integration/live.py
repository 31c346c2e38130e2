"""A `scripts/swarm run` in the background, for tests that act on a live swarm."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from .conftest import REPO, SWARM


class LiveRun:
    """`scripts/swarm run ...` in its own process group; always reaped by :meth:`close`."""

    def __init__(self, run_dir: Path, *args: str) -> None:
        self.run_dir = run_dir
        self.process = subprocess.Popen(
            [sys.executable, str(SWARM), "run", "--run-dir", str(run_dir), *args],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            start_new_session=True)
        self.output = ""

    def wait_stepping(self, timeout: float = 180.0) -> None:
        """Until the world steps (all robots discovered)."""
        deadline = time.monotonic() + timeout
        log = self.run_dir / "logs" / "world.log"
        while not (log.exists() and "stepping" in log.read_text()):
            assert self.process.poll() is None, self.finish(0)
            assert time.monotonic() < deadline, "the swarm did not start stepping"
            time.sleep(0.2)

    def pids(self) -> dict[str, int]:
        table = json.loads((self.run_dir / "pids.json").read_text())
        return {name: int(entry["pid"]) for name, entry in table.items()}

    def info(self) -> dict:
        return json.loads((self.run_dir / "run.json").read_text())

    def finish(self, timeout: float = 120.0) -> str:
        """Wait for the orchestrator to exit; returns its output."""
        try:
            self.output, _ = self.process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.close()
            # A leftover may still hold the pipe; close() has ended what was recorded.
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.output, _ = self.process.communicate(timeout=30)
            raise AssertionError(f"scripts/swarm run did not exit within {timeout} s") from None
        return self.output

    def close(self) -> None:
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(30)
        # Whatever the orchestrator left (a test that SIGKILLed it): by recorded PID.
        from swarm_cli.procs import clean

        clean(self.run_dir, grace=2.0)


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def logs_with_tracebacks(run_dir: Path) -> list[str]:
    return [p.name for p in (run_dir / "logs").glob("*.log") if "Traceback" in p.read_text()]
