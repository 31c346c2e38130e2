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


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (OSError, IndexError):
        return True


def _robot_process(argv: list[str], env: dict[str, str], log_path: str, niceness: int,
                   gate: str, module: str = "swarm_robot.robot_node") -> None:
    """Body of a forked robot: own session, own log and environment, then the node's main().

    It waits for the file ``gate`` first: robots start their ROS side only once all are forked,
    so that a hundred starting robots do not starve the fork server of CPU.
    """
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
        code = self.process.exitcode
        # 255 is also what multiprocessing reports when it lost the fork server (which reaps
        # the robots and reports their exits): then ask the kernel whether the robot lives.
        if code == 255 and process_start_time(self.pid) == self.start_ticks and \
                not _zombie(self.pid):
            return None
        return code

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
            time.sleep(0.05)  # the fork server is gone: wait on the kernel's word instead
        return self.poll()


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

    def start(self, name: str, argv: list[str], env: dict[str, str]) -> Child:
        """A child process: ``python -m ...`` in its own session, output to logs/<name>.log."""
        log = self.run_dir / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        with log.open("ab") as output:
            popen = subprocess.Popen([sys.executable, *argv], env=env, stdout=output,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)
        child = Child(name, popen.pid, log, time.monotonic(), process_start_time(popen.pid),
                      popen=popen)
        self.children[name] = child
        self.save()
        return child

    def start_robot(self, name: str, argv: list[str], env: dict[str, str],
                    niceness: int = 0, module: str = "swarm_robot.robot_node") -> Child:
        """A robot forked from the fork server (started on first use); ``module``'s ``main``
        runs it (an echo robot, or a process of several robots: ``swarm_robot.packed``)."""
        if self._forkserver is None:
            self._forkserver = multiprocessing.get_context("forkserver")
            self._forkserver.set_forkserver_preload(_ROBOT_PRELOAD)
        log = self.run_dir / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        process = self._forkserver.Process(target=_robot_process, name=name,
                                           args=(argv, env, str(log), niceness,
                                                 str(self.gate), module))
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


def clean(run_dir: Path) -> list[str]:
    """Kill every still-running process group listed in a run's pids.json; returns their names."""
    path = run_dir / "pids.json"
    if not path.exists():
        return []
    ended = []
    for name, entry in json.loads(path.read_text()).items():
        pid, ticks = int(entry["pid"]), entry.get("start_ticks")
        if process_start_time(pid) is None or process_start_time(pid) != ticks:
            continue  # gone, or the PID now belongs to someone else
        try:
            os.killpg(pid, signal.SIGKILL)
            ended.append(name)
        except (ProcessLookupError, PermissionError):
            pass
    path.write_text("{}")
    return ended
