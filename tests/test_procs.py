"""The orchestrator's process handling, with stub children: escalation, groups, clean-up."""

from __future__ import annotations

import json
import os
import signal
import time

from swarm_cli.procs import ProcessSet, clean, describe_exit, process_start_time

IGNORES_SIGINT = ("import signal, time\n"
                  "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
                  "while True: time.sleep(1)")
IGNORES_BOTH = ("import signal, time\n"
                "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
                "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
                "while True: time.sleep(1)")
WITH_GRANDCHILD = ("import subprocess, sys, time\n"
                   "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
                   "time.sleep(600)")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as stat:
        state = stat.read().rsplit(")", 1)[1].split()[0]
    return state != "Z"


def test_sigint_is_enough_for_a_polite_child(tmp_path) -> None:
    procs = ProcessSet(tmp_path)
    procs.start("polite", ["-c", "input()"], dict(os.environ))
    codes = procs.stop(grace=5.0)
    assert codes["polite"] is not None and codes["polite"] != -signal.SIGKILL


def test_escalation_to_sigterm_and_sigkill(tmp_path) -> None:
    procs = ProcessSet(tmp_path)
    procs.start("stubborn", ["-c", IGNORES_SIGINT], dict(os.environ))
    procs.start("deaf", ["-c", IGNORES_BOTH], dict(os.environ))
    time.sleep(0.5)  # let them install their handlers
    began = time.monotonic()
    codes = procs.stop(grace=1.0)
    assert codes["stubborn"] == -signal.SIGTERM
    assert codes["deaf"] == -signal.SIGKILL
    assert time.monotonic() - began < 5.0  # one shared deadline per stage, not one per child
    assert describe_exit(codes["deaf"]) == "killed by SIGKILL"


def test_the_whole_process_group_is_stopped(tmp_path) -> None:
    procs = ProcessSet(tmp_path)
    child = procs.start("parent", ["-c", WITH_GRANDCHILD], dict(os.environ))
    time.sleep(1.0)
    grandchildren = [int(p) for p in os.listdir("/proc") if p.isdigit() and int(p) != child.pid
                     and _pgid(int(p)) == child.pid]
    assert grandchildren
    procs.stop(grace=2.0)
    time.sleep(0.2)
    assert not any(_alive(pid) for pid in grandchildren)


def _pgid(pid: int) -> int | None:
    try:
        return os.getpgid(pid)
    except ProcessLookupError:
        return None


def test_pid_file_and_clean(tmp_path) -> None:
    procs = ProcessSet(tmp_path)
    child = procs.start("orphan", ["-c", IGNORES_BOTH], dict(os.environ))
    table = json.loads((tmp_path / "pids.json").read_text())
    assert table["orphan"]["pid"] == child.pid
    assert table["orphan"]["start_ticks"] == process_start_time(child.pid)
    # As if the orchestrator had crashed: a later `swarm clean` ends the group.
    assert clean(tmp_path) == ["orphan"]
    child.popen.wait(5)
    assert child.poll() == -signal.SIGKILL
    assert clean(tmp_path) == []


def test_forked_robot_children_are_their_own_sessions(tmp_path, monkeypatch) -> None:
    procs = ProcessSet(tmp_path)
    import swarm_cli.procs as module

    monkeypatch.setattr(module, "_ROBOT_PRELOAD", [])
    child = procs.start_robot("robot_0", ["--ros-args", "--not-an-option"],
                              dict(os.environ, SWARM_TEST="1"))
    child.wait(60)
    assert child.poll() is not None and child.poll() != 0  # bad arguments: it exits by itself
    assert child.log.exists()
    assert os.getpgid(os.getpid()) != child.pid
