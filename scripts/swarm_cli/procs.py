"""Starting and stopping the swarm's processes, by PID and process group, never by name.

* The discovery server and the world are ordinary child processes
  (``subprocess.Popen([sys.executable, "-m", ...], start_new_session=True)``).
* Robots come from a fork server (``multiprocessing`` "forkserver" with rclpy, numpy, scipy and
  filterpy preloaded): a fresh interpreter that imports all that costs ~1.5 s of CPU, which for
  120 robots on 2 cores is a minute and a half before anything moves; a fork costs
  milliseconds, and the forked robots share those pages. Each robot is still its own process
  with its own rclpy context, its own session and process group, its own log, its own
  environment.
* Stopping follows ros2 launch: SIGINT to every group, one deadline, then SIGTERM, then SIGKILL
  (an rclpy process can hang in DDS teardown on a loaded machine). Every PID, with its start
  time, is written to ``pids.json`` in the run folder, so ``scripts/swarm clean`` can end the
  processes of a crashed orchestrator.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

_ROBOT_PRELOAD = ["rclpy", "rclpy.node", "rclpy.executors", "numpy", "scipy.optimize",
                  "filterpy.kalman", "geometry_msgs.msg", "swarm_msgs_py.convert",
                  "swarm_robot.robot_node", "swarm_robot.echo_node", "swarm_robot.packed"]


def process_start_time(pid: int) -> int | None:
    """The kernel's start time of ``pid`` (clock ticks since boot), to tell a PID reused."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[19])
    except (OSError, IndexError, ValueError):
        return None


def _robot_process(argv: list[str], env: dict[str, str], log_path: str, niceness: int,
                   gate: str, netns: str | None = None,
                   module: str = "swarm_robot.robot_node") -> None:
    """Body of a forked robot: own session, own log and environment, then the node's main().

    It waits for the file ``gate`` first: robots start their ROS side only once all are forked,
    so that a hundred starting robots do not starve the fork server of CPU. With ``netns`` it
    first enters that network namespace (a test host, ``swarm_cli.hosts``), before any socket.
    """
    if netns:
        from swarm_cli import hosts

        hosts.enter(netns)
    os.setsid()
    log = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(log, 1)
    os.dup2(log, 2)
    os.close(log)
    os.environ.clear()
    os.environ.update(env)
    if niceness:
        os.nice(niceness)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    waited = 0.0
    while gate and not os.path.exists(gate) and waited < 300.0:
        time.sleep(0.05)
        waited += 0.05
    import importlib

    sys.exit(importlib.import_module(module).main(argv))


@dataclass
class Child:
    """One process of the swarm."""

    name: str
    pid: int
    log: Path
    started: float
    start_ticks: int | None
    popen: subprocess.Popen | None = None
    process: multiprocessing.process.BaseProcess | None = None
    restarts: int = 0

    def poll(self) -> int | None:
        """Exit code (negative: killed by that signal), or None while running."""
        if self.popen is not None:
            return self.popen.poll()
        assert self.process is not None
        if self.process.is_alive():
            return None
        # A forked robot's exit code comes from the fork server; if that one is gone (killed
        # with our process group), multiprocessing reports 255 for a robot that may still run.
        if _alive(self.pid, self.start_ticks):
            return None
        return self.process.exitcode

    def send(self, sig: int) -> None:
        """Signal the child's whole process group."""
        if self.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.pid, sig)

    def wait(self, timeout: float) -> int | None:
        if self.popen is not None:
            try:
                return self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                return None
        assert self.process is not None
        self.process.join(timeout)
        deadline = time.monotonic() + timeout
        while self.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        return self.poll()


def _alive(pid: int, start_ticks: int | None) -> bool:
    """``pid`` is still the process we started (same start time) and not a zombie."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    fields = text.rsplit(")", 1)[1].split()
    return fields[0] not in ("Z", "X") and (start_ticks is None or int(fields[19]) == start_ticks)


def describe_exit(code: int | None) -> str:
    if code is None:
        return "running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit {code}"


@dataclass
class ProcessSet:
    """All processes of one run."""

    run_dir: Path
    children: dict[str, Child] = field(default_factory=dict)
    killed: set[str] = field(default_factory=set)  # failures injected on purpose
    _forkserver: multiprocessing.context.BaseContext | None = None

    def start(self, name: str, argv: list[str], env: dict[str, str],
              netns: str | None = None) -> Child:
        """A child process: ``python -m ...`` in its own session, output to logs/<name>.log;
        inside network namespace ``netns`` if given (``ip netns exec`` execs in place: the PID
        is the Python process's)."""
        log = self.run_dir / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        prefix = ["ip", "netns", "exec", netns] if netns else []
        with log.open("ab") as output:
            popen = subprocess.Popen([*prefix, sys.executable, *argv], env=env, stdout=output,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)
        child = Child(name, popen.pid, log, time.monotonic(), process_start_time(popen.pid),
                      popen=popen)
        self.children[name] = child
        self.save()
        return child

    def start_robot(self, name: str, argv: list[str], env: dict[str, str],
                    niceness: int = 0, netns: str | None = None,
                    module: str = "swarm_robot.robot_node") -> Child:
        """A robot forked from the fork server (started on first use), in network namespace
        ``netns`` if given; ``module``'s ``main`` runs it (an echo robot, or a process of
        several robots: ``swarm_robot.packed``)."""
        if self._forkserver is None:
            self._forkserver = multiprocessing.get_context("forkserver")
            self._forkserver.set_forkserver_preload(_ROBOT_PRELOAD)
        log = self.run_dir / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        process = self._forkserver.Process(target=_robot_process, name=name,
                                           args=(argv, env, str(log), niceness,
                                                 str(self.gate), netns, module))
        process.start()
        previous = self.children.get(name)
        child = Child(name, process.pid, log, time.monotonic(), process_start_time(process.pid),
                      process=process, restarts=previous.restarts + 1 if previous else 0)
        self.children[name] = child
        self.save()
        return child

    def __post_init__(self) -> None:
        self.open_gate()  # open unless a caller closes it around a batch of robots

    @property
    def gate(self) -> Path:
        return self.run_dir / "robots.go"

    def close_gate(self) -> None:
        """Robots forked from now on wait until :meth:`open_gate`."""
        self.gate.unlink(missing_ok=True)

    def open_gate(self) -> None:
        self.gate.touch()

    def save(self) -> None:
        table = {name: {"pid": c.pid, "start_ticks": c.start_ticks}
                 for name, c in self.children.items() if c.poll() is None}
        path = self.run_dir / "pids.json"
        path.write_text(json.dumps(table, indent=1))

    def stop(self, names: list[str] | None = None, grace: float = 5.0) -> dict[str, int | None]:
        """SIGINT, then SIGTERM, then SIGKILL, each group with one shared deadline."""
        targets = [self.children[n] for n in (names or list(self.children))
                   if n in self.children]
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, grace), (signal.SIGKILL, 5.0)):
            running = [c for c in targets if c.poll() is None]
            if not running:
                break
            for child in running:
                child.send(sig)
            deadline = time.monotonic() + wait
            for child in running:
                child.wait(max(0.0, deadline - time.monotonic()))
        codes = {c.name: c.poll() for c in targets}
        self.save()
        return codes

    def kill(self, name: str) -> None:
        """SIGKILL a child's group at once (an injected failure) and reap it."""
        child = self.children[name]
        child.send(signal.SIGKILL)
        child.wait(5.0)
        self.killed.add(name)
        self.save()


@dataclass(frozen=True)
class Cleaned:
    """What :func:`clean` did: the processes it ended, the /dev/shm files it removed."""

    ended: list[str]
    shm_removed: list[Path]


def clean(run_dir: Path, grace: float = 5.0) -> Cleaned:
    """End every still-running process listed in a run's pids.json.

    Each is ended by its recorded PID (checked against its recorded start time, so a PID the
    kernel has since given to someone else is left alone) and process group, as ``run`` would
    have: SIGINT (the world then closes its bag), SIGTERM, SIGKILL; the world first and the
    discovery server last. Then the Fast DDS shared-memory files those processes held are
    removed from /dev/shm, unless some other live process still holds them (see
    :func:`remove_shm_files`).
    """
    path = run_dir / "pids.json"
    if not path.exists():
        return Cleaned([], [])
    table = json.loads(path.read_text())
    live = {name: int(entry["pid"]) for name, entry in table.items()
            if _alive(int(entry["pid"]), entry.get("start_ticks"))}
    held = shm_files_of(list(live.values()))
    order = sorted(live, key=lambda n: (n != "world", n == "discovery", n))
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, grace), (signal.SIGKILL, grace)):
        running = [n for n in order if _alive(live[n], table[n].get("start_ticks"))]
        if not running:
            break
        for name in running:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(live[name], sig)
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline and any(
                _alive(live[n], table[n].get("start_ticks")) for n in running):
            time.sleep(0.1)
    path.write_text("{}")
    return Cleaned(sorted(live), remove_shm_files(held))


SHM = Path("/dev/shm")
# What Fast DDS leaves in /dev/shm: shared-memory transport segments and ports (with their
# "_el" lock files and "sem.*_mutex" semaphores) and data-sharing pools.
SHM_PATTERNS = ("fastrtps_*", "fast_datasharing_*", "sem.fastrtps_*", "sem.fast_datasharing_*")


def _is_fastdds_shm(path: Path) -> bool:
    return path.parent == SHM and any(path.match(p) for p in SHM_PATTERNS)


def _held_paths(pid: int) -> set[Path] | None:
    """Files under /dev/shm that ``pid`` has open or mapped; None if we may not look."""
    held: set[Path] = set()
    try:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            with contextlib.suppress(OSError):
                target = os.readlink(fd)
                if target.startswith("/dev/shm/"):
                    held.add(Path(target.removesuffix(" (deleted)")))
        for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
            fields = line.split(maxsplit=5)
            if len(fields) == 6 and fields[5].startswith("/dev/shm/"):
                held.add(Path(fields[5].removesuffix(" (deleted)")))
    except (PermissionError, ProcessLookupError, FileNotFoundError):
        return None if Path(f"/proc/{pid}").exists() else set()
    return held


def shm_files_of(pids: list[int]) -> set[Path]:
    """The Fast DDS files in /dev/shm that these processes hold (and their companions)."""
    found: set[Path] = set()
    for pid in pids:
        for path in _held_paths(pid) or ():
            if _is_fastdds_shm(path):
                found.add(path)
    companions = set()
    for path in found:
        companions |= set(_family(path))
    return found | {p for p in companions if p.exists()}


def _family(path: Path) -> tuple[Path, ...]:
    """A Fast DDS segment or port with its lock files ("_el", "_sl") and its mutex."""
    base = path.name.removeprefix("sem.").removesuffix("_mutex")
    base = base.removesuffix("_el").removesuffix("_sl")
    return (SHM / base, SHM / f"{base}_el", SHM / f"{base}_sl", SHM / f"sem.{base}_mutex")


def _locked(path: Path) -> bool:
    """Someone holds a flock on ``path`` (Fast DDS locks a segment's "_el"/"_sl" file for as
    long as its owner lives; its own `fastdds shm clean` tells zombies so)."""
    try:
        fd = os.open(path, os.O_RDONLY)  # never O_CREAT: asking must not leave a file behind
    except FileNotFoundError:
        return False
    except OSError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def remove_shm_files(candidates: set[Path]) -> list[Path]:
    """Remove those of ``candidates`` that no live process holds; returns the removed ones.

    Safe against other live ROS programs: a Fast DDS participant keeps its segments mapped and
    its "_el"/"_sl" lock files open and flock-locked for as long as it lives, so a file that any
    process we can inspect has open or mapped stays, and so does every file of a segment or
    port whose lock file someone (of any user) holds locked.
    """
    candidates = {p for p in candidates if _is_fastdds_shm(p) and p.exists()}
    if not candidates:
        return []
    in_use: set[Path] = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        in_use |= _held_paths(int(entry.name)) or set()  # None: not ours to look at
    removed = []
    for path in sorted(candidates - in_use):
        family = _family(path)
        if any(member in in_use for member in family) or any(
                _locked(member) for member in family if member.name.endswith(("_el", "_sl"))):
            continue
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
            removed.append(path)
    return removed
