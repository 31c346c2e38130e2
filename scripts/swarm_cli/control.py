"""`scripts/swarm kill` and `scripts/swarm spawn`: act on a swarm that is already running.

Both join the running swarm's DDS (with its run folder's profiles), publish one request on the
world's topic (``/swarm/kill``, ``/swarm/spawn``) and print the events that answer it. The world
records the request and its effects in the bag; the run's orchestrator does the killing (a
SIGKILL of the robot's process) and starts the new processes.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from swarm_msgs_py import dds
from swarm_msgs_py.messages import SwarmEvent


def _connect(run_dir: Path):
    info_path = run_dir / "run.json"
    if not info_path.exists():
        raise SystemExit(f"swarm: {run_dir} is not a run folder (no run.json)")
    pids = run_dir / "pids.json"
    if not pids.exists() or not json.loads(pids.read_text()):
        raise SystemExit(f"swarm: the run in {run_dir} is not running")
    info = json.loads(info_path.read_text())
    config = dds.DdsConfig(info["domain_id"], info["server_port"], run_dir / "dds")
    env = {**dds.environment(config, "client"), "ROS_LOG_DIR": str(run_dir / "logs" / "ros")}
    from swarm_cli.supervisor import Supervisor

    return Supervisor(env)


def _request(run_dir: Path, publish: Callable, settled: Callable[[list[SwarmEvent]], bool],
             timeout: float = 30.0) -> int:
    supervisor = _connect(run_dir)
    try:
        deadline = time.monotonic() + 30.0
        publisher = publish(supervisor, dry=True)
        while publisher.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                print("swarm: the world of this run did not answer within 30 s")
                return 1
            supervisor.spin_once(0.1)
        time.sleep(0.5)  # let the world's reader match our writer too
        publish(supervisor, dry=False)
        seen: list[SwarmEvent] = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not settled(seen):
            supervisor.spin_once(0.2)
            for event in supervisor.take_events():
                if event.kind in ("kill_requested", "kill_rejected", "failed", "spawned",
                                  "spawn_rejected", "cut", "restored", "rejoined"):
                    seen.append(event)
                    print(f"t = {event.stamp_ns * 1e-9:8.1f} s  {event.robot or '-':>10}  "
                          f"{event.kind}  {event.details}")
        return 0 if settled(seen) else 1
    finally:
        supervisor.close()


def kill(run_dir: Path, robots: list[str]) -> int:
    def publish(supervisor, dry: bool):
        if not dry:
            supervisor.request_kill(robots)
        return supervisor.kill_pub

    def settled(events: list[SwarmEvent]) -> bool:
        done = {e.robot for e in events if e.kind in ("failed", "kill_rejected")}
        return set(robots) <= done

    return _request(run_dir, publish, settled)


def spawn(run_dir: Path, count: int) -> int:
    def publish(supervisor, dry: bool):
        if not dry:
            supervisor.request_spawn(count)
        return supervisor.spawn_pub

    def settled(events: list[SwarmEvent]) -> bool:
        return (sum(e.kind == "spawned" for e in events) >= count
                or any(e.kind == "spawn_rejected" for e in events))

    return _request(run_dir, publish, settled)



def set_host_link(run_dir: Path, host_text: str, up: bool) -> int:
    """`scripts/swarm cut HOST` / `restore HOST`: the link first, then the world is told (it
    records the event in the bag); prints the events that answer."""
    import sys

    from swarm_cli import hosts

    try:
        net = hosts.HostNet.load(run_dir)
        host = hosts.parse_host(host_text)
        reason = hosts.why_unavailable()
        if reason:
            raise hosts.HostsError(reason)
        if not 1 <= host < net.hosts:
            raise hosts.HostsError(f"no robot host h{host}: robot hosts are h1..h{net.hosts - 1}")
    except hosts.HostsError as error:
        print(f"swarm {'restore' if up else 'cut'}: {error}", file=sys.stderr)
        return 2
    state = json.loads((run_dir / "hosts.json").read_text())
    robots = sorted(r for r, h in state.get("robots", {}).items() if h == host)
    kind = "restored" if up else "cut"

    def publish(supervisor, dry: bool):
        if not dry:
            act = hosts.restore if up else hosts.cut
            print(act(run_dir, net, host, robots, supervisor.report_host_link))
        return supervisor.host_link_pub

    def settled(events: list[SwarmEvent]) -> bool:
        return set(robots) <= {e.robot for e in events if e.kind == kind}

    return _request(run_dir, publish, settled)
