"""Helpers for the tests that start real ROS processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SWARM = REPO / "scripts" / "swarm"


@pytest.fixture(scope="module")
def swarm_cli():
    """Run `scripts/swarm ...` as a user would, in its own process group; always reaped."""
    started: list[subprocess.Popen] = []

    def run(*args: str, timeout: float = 900.0) -> subprocess.CompletedProcess:
        process = subprocess.Popen([sys.executable, str(SWARM), *args], cwd=REPO,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                   start_new_session=True)
        started.append(process)
        try:
            output, _ = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGINT)
            output, _ = process.communicate(timeout=60)
            pytest.fail(f"scripts/swarm {' '.join(args)} did not finish in {timeout} s:\n"
                        f"{output[-3000:]}")
        return subprocess.CompletedProcess(process.args, process.returncode, output, "")

    yield run
    for process in started:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)


def run_child_report(code: str, env: dict[str, str], timeout: float) -> dict:
    """Run ``python -c code`` in its own process group (always reaped, by group) and return
    the JSON report its last stdout line holds; the child must exit 0."""
    process = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        output, errors = process.communicate(timeout=timeout)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)
    assert process.returncode == 0, errors
    return json.loads(output.strip().splitlines()[-1])
