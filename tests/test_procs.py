"""The orchestrator's process handling, with stub children: escalation, groups, clean-up."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from swarm_cli.procs import ProcessSet, clean, describe_exit, process_start_time, remove_shm_files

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
    # As if the orchestrator had crashed: a later `swarm clean` ends the group (SIGINT and
    # SIGTERM first; this one ignores both).
    time.sleep(0.5)  # let it install its handlers
    assert clean(tmp_path, grace=0.5).ended == ["orphan"]
    child.popen.wait(5)
    assert child.poll() == -signal.SIGKILL
    assert clean(tmp_path).ended == []


def test_clean_asks_politely_first(tmp_path) -> None:
    procs = ProcessSet(tmp_path)
    child = procs.start("polite", ["-c", "import time; time.sleep(600)"], dict(os.environ))
    began = time.monotonic()
    assert clean(tmp_path, grace=5.0).ended == ["polite"]
    assert child.popen.wait(5) == -signal.SIGINT or child.popen.returncode == 1
    assert time.monotonic() - began < 4.0


# Holds a file in /dev/shm open and mapped, and flock-locks its "_el" companion, as a Fast DDS
# participant does with its segments; prints "ready" once it does.
HOLDS_SHM = ("import fcntl, mmap, os, sys, time\n"
             "name = sys.argv[1]\n"
             "fd = os.open(name, os.O_RDWR | os.O_CREAT, 0o600)\n"
             "os.ftruncate(fd, 4096)\n"
             "memory = mmap.mmap(fd, 4096)\n"
             "lock = open(name + '_el', 'ab')\n"
             "fcntl.flock(lock, fcntl.LOCK_EX)\n"
             "print('ready', flush=True)\n"
             "time.sleep(600)")


def test_clean_removes_the_shm_files_of_its_run_only(tmp_path) -> None:
    token = f"{os.getpid()}_{time.monotonic_ns()}"
    ours = Path(f"/dev/shm/fastrtps_swarmtest{token}a")
    theirs = Path(f"/dev/shm/fastrtps_swarmtest{token}b")
    stranger = None
    (tmp_path / "run").mkdir()
    procs = ProcessSet(tmp_path / "run")
    try:
        child = procs.start("robot_0", ["-c", HOLDS_SHM, str(ours)], dict(os.environ))
        # Another live program (not of this run) with its own segment.
        stranger = subprocess.Popen([sys.executable, "-c", HOLDS_SHM, str(theirs)],
                                    stdout=subprocess.PIPE, text=True, start_new_session=True)
        assert stranger.stdout.readline().strip() == "ready"
        deadline = time.monotonic() + 30
        while "ready" not in child.log.read_text():
            assert time.monotonic() < deadline
            time.sleep(0.05)
        cleaned = clean(tmp_path / "run", grace=2.0)
        assert cleaned.ended == ["robot_0"]
        assert sorted(cleaned.shm_removed) == sorted([ours, Path(f"{ours}_el")])
        assert not ours.exists() and not Path(f"{ours}_el").exists()
        assert theirs.exists() and Path(f"{theirs}_el").exists()  # still in use: left alone
        # Even named explicitly, files a live process holds are not removed.
        assert remove_shm_files({theirs, Path(f"{theirs}_el")}) == []
    finally:
        if stranger is not None:
            os.killpg(stranger.pid, signal.SIGKILL)
            stranger.wait(10)
        procs.stop(grace=1.0)
        for path in (ours, Path(f"{ours}_el"), theirs, Path(f"{theirs}_el")):
            path.unlink(missing_ok=True)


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
