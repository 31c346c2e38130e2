"""``scripts/swarm run``: start a swarm, watch it, stop it, and leave a run folder.

A run folder (``ros2_ws/runs/<time>-<scenario>-<n>``) holds: ``bag/`` (rosbag2 MCAP),
``summary.json``, ``final.png``, ``params/`` (the exact ROS parameter files used), ``dds/``
(the Fast DDS profiles), ``ros2_env.sh`` (source it to inspect the live swarm with your own
``ros2``), ``logs/`` (one per process) and ``pids.json``.
"""

from __future__ import annotations

import atexit
import dataclasses
import datetime
import json
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from swarm_cli import analysis, faults, hosts, params_file
from swarm_cli.procs import ProcessSet, describe_exit
from swarm_cli.schedule import FaultSchedule
from swarm_cli.supervisor import Supervisor
from swarm_msgs_py import dds, names
from swarm_robot.core.robot import NODE_ONLY_PARAMETERS, RobotParams
from swarm_world.core.scenario import Scenario, ScenarioError, Sensing, load_scenario
from swarm_world.core.world import World

REPO = Path(__file__).resolve().parents[2]
WORKSPACE = REPO / "ros2_ws"
SCENARIOS = WORKSPACE / "scenarios"
PARAMS = WORKSPACE / "params"
RUNS = WORKSPACE / "runs"


class OptionError(ValueError):
    """A command-line option that cannot be used: one line, exit 2, nothing started."""


def resolve_scenario(name_or_path: str) -> Path:
    """A scenario name (``flat``) or a path to a scenario YAML or JSON file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml", ".json") or path.exists() or "/" in name_or_path:
        return path
    candidate = SCENARIOS / f"{name_or_path}.yaml"
    if not candidate.exists():
        known = ", ".join(sorted(p.stem for p in SCENARIOS.glob("*.yaml")))
        raise ScenarioError(f"scenario {name_or_path}: no such file or shipped scenario "
                            f"(shipped: {known})")
    return candidate


@dataclass(frozen=True)
class RunOptions:
    """Everything `swarm run` was asked for."""

    scenario: str = "flat"
    robots: int | None = None
    seed: int | None = None
    max_time: float | None = None
    law: str = "lattice"
    filtered: bool = True
    noise: float | None = None
    lockstep: bool = True
    record_detections: bool = True
    stop_when_converged: bool = True
    run_dir: Path | None = None
    domain_id: int | None = None
    discovery_port: int | None = None
    step_deadline: float = 2.0
    robot_niceness: int = 5
    max_wall_time: float = 3600.0
    quiet: bool = False
    fail: int | None = None
    replace: int | None = None
    fail_at: float | None = None
    replace_at: float | None = None
    keep_bodies: bool | None = None
    hosts: int = 1
    cut_host: int | None = None
    cut_at: float | None = None
    restore_after: float | None = None
    robot_kind: str = "robot"  # "echo": trivial robots that only answer (scripts/swarm bench)
    robots_per_process: int = 1  # K robot nodes per process (packed mode)
    params_file: Path | None = None  # robot parameters over the defaults (swarm_cli.params_file)


def check_options(options: RunOptions) -> None:
    """Every flag that the scenario does not check, before anything is started."""
    if not 0.01 <= options.step_deadline <= 600.0:  # the world's parameter range
        raise OptionError(f"--step-deadline: must be in 0.01..600 s, got "
                          f"{options.step_deadline:g}")
    if not 0 < options.max_wall_time < float("inf"):
        raise OptionError(f"--max-wall-time: must be > 0 s, got {options.max_wall_time:g}")
    if options.domain_id is not None and not 0 <= options.domain_id <= 101:
        raise OptionError(f"--domain-id: must be in 0..101, got {options.domain_id}")
    if options.discovery_port is not None and not 1024 <= options.discovery_port <= 65535:
        raise OptionError(f"--discovery-port: must be in 1024..65535, got "
                          f"{options.discovery_port}")
    if options.noise is not None and not 0 <= options.noise < float("inf"):
        raise OptionError(f"--noise: must be >= 0, got {options.noise:g}")
    if options.seed is not None and options.seed < 0:
        raise OptionError(f"--seed: must be >= 0, got {options.seed}")
    if options.robot_kind.startswith("timed") and options.robots_per_process > 1:
        raise OptionError(f"--robot-kind {options.robot_kind}: one robot per process only "
                          f"(it accounts for a whole process's CPU)")
    if not -20 <= options.robot_niceness <= 19:
        raise OptionError(f"robot niceness must be in -20..19, got {options.robot_niceness}")


def load_run_scenario(options: RunOptions) -> tuple[Path, Scenario]:
    check_options(options)
    path = resolve_scenario(options.scenario)
    scenario = load_scenario(path)
    overrides: dict = {}
    if options.robots is not None:
        overrides["robots"] = options.robots
    if options.seed is not None:
        overrides["seed"] = options.seed
    if options.max_time is not None:
        overrides["max_time"] = options.max_time
    if options.noise is not None:
        overrides["sensing"] = Sensing(scenario.sensing.radius, options.noise,
                                       scenario.sensing.bearing_noise if options.noise else 0.0)
    asked = {k: getattr(options, k) for k in ("fail", "replace", "fail_at", "replace_at")
             if getattr(options, k) is not None}
    if options.keep_bodies is not None:
        asked["keep_bodies"] = options.keep_bodies
    if asked:
        overrides["faults"] = dataclasses.replace(scenario.faults, **asked)
    scenario = scenario.with_overrides(**overrides) if overrides else scenario
    # The world draws the initial spread exactly so (same seed): if it cannot, say it now
    # rather than from a world process among a hundred started robots.
    try:
        World(scenario)
    except ValueError as error:
        raise ScenarioError(f"scenario {path.name}: placement.region: {error}") from None
    return path, scenario


def robot_parameters(scenario: Scenario, options: RunOptions) -> dict:
    """The robot node's parameters: defaults file, then ``--params-file``, then what the
    scenario fixes and the flags (which the params file may not set)."""
    values = yaml.safe_load((PARAMS / "robot.yaml").read_text())["/**"]["ros__parameters"]
    if options.params_file is not None:
        values = params_file.merged(values, params_file.read_overrides(options.params_file,
                                                                       values))
    values.update(fixed_robot_parameters(scenario, options))
    # Fail here, with the field's own message, rather than in 100 robot processes.
    RobotParams(**{k: v for k, v in values.items() if k not in NODE_ONLY_PARAMETERS})
    return values


def fixed_robot_parameters(scenario: Scenario, options: RunOptions) -> dict:
    """The robot parameters the scenario and the flags set, over any file."""
    return dict(spacing=scenario.spacing, sensing_radius=scenario.sensing.radius,
                # The robot's filter needs a non-zero sensor model even when the world's is.
                range_noise=max(scenario.sensing.range_noise, 0.01),
                bearing_noise=max(scenario.sensing.bearing_noise, 0.002),
                max_speed=scenario.body.max_speed, max_turn_rate=scenario.body.max_turn_rate,
                law=options.law, filtered=options.filtered)


def world_defaults() -> dict:
    """The world node's parameters as `ros2_ws/params/world.yaml` sets them."""
    return yaml.safe_load((PARAMS / "world.yaml").read_text())["world"]["ros__parameters"]


def world_parameters(scenario_path: Path, scenario: Scenario, options: RunOptions,
                     bag: Path) -> dict:
    values = world_defaults()
    planned = scenario.faults.fail or scenario.faults.replace
    values.update(scenario_file=str(scenario_path.resolve()), robots=scenario.robots,
                  seed=scenario.seed, max_time=float(scenario.max_time),
                  # --noise: the world's sensor is the scenario's but for what the flag says.
                  range_noise=float(scenario.sensing.range_noise),
                  bearing_noise=float(scenario.sensing.bearing_noise),
                  lockstep=options.lockstep, bag_path=str(bag),
                  record_detections=options.record_detections,
                  # With failures planned, the fault schedule decides when the run is over.
                  stop_when_converged=options.stop_when_converged and not planned,
                  keep_failed_bodies=scenario.faults.keep_bodies,
                  step_deadline=float(options.step_deadline))
    return values


def _write_params(path: Path, node: str, values: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump({node: {"ros__parameters": values}}, sort_keys=True))
    return path


# Each asks for a clean stop: Ctrl-C, `kill`, a closed terminal.
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class _Stop:
    """Set by SIGINT/SIGTERM/SIGHUP; the main loop's finally does the stopping."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal_name = ""

    def install(self) -> None:
        for sig in _STOP_SIGNALS:
            signal.signal(sig, self._handler)

    def _handler(self, signum: int, _frame: object) -> None:
        if self.event.is_set():
            return  # a second Ctrl-C while shutting down: already on it
        self.signal_name = signal.Signals(signum).name
        self.event.set()


class Progress:
    """One status line, rewritten in place on a terminal, printed now and then otherwise."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.tty = sys.stdout.isatty()
        self._last = 0.0

    def show(self, text: str, force: bool = False) -> None:
        if self.quiet:
            return
        now = time.monotonic()
        if self.tty:
            sys.stdout.write("\r\033[K" + text)
            sys.stdout.flush()
        elif force or now - self._last >= 10.0:
            print(text, flush=True)
            self._last = now

    def say(self, text: str) -> None:
        if self.quiet:
            return
        if self.tty:
            sys.stdout.write("\r\033[K")
        print(text, flush=True)


def status_line(status: dict[str, str], expected: int) -> str:
    phase = status.get("phase", "starting")
    if phase == "discovery" or not status:
        return (f"discovering: {status.get('discovered', 0)}/{expected} robots matched, "
                f"{status.get('wall_time', '0')} s")
    if phase == "settling":
        return (f"discovered {status.get('discovered', 0)}/{expected} robots; waiting for "
                f"discovery traffic to die down (host at {status.get('host_busy_cores', '?')}"
                f" busy cores), {status.get('wall_time', '0')} s")
    within5 = float(status.get("within5", 0.0))
    line = (f"t = {float(status.get('sim_time', 0)):7.1f} s  step {status.get('step', 0):>6}  "
            f"{float(status.get('steps_per_second', 0)):5.1f} steps/s  robots "
            f"{status.get('robots_alive', '?')}  within d_u±5%: {within5:4.0%}  coordination "
            f"{float(status.get('coordination_mean', 0)):.2f}  holes {status.get('holes', '?')}")
    # Once converged, how long it has held and how long the swarm has been still: the run
    # stops as converged when both reach the world's settle_time.
    converged_for = float(status.get("converged_for", -1.0))
    if converged_for >= 0:
        still_for = float(status.get("still_for", -1.0))
        line += (f"  converged {converged_for:.0f} s, "
                 + (f"still {still_for:.0f} s" if still_for >= 0 else "moving"))
    return line + f"  [{phase}]"


def _act_on(event, procs: ProcessSet, launch, progress: Progress) -> None:
    """The orchestrator's part of an event: kill a robot's process, or start a new one."""
    if event.kind == "kill_requested" and event.robot in procs.children:
        procs.kill(event.robot)  # a real fault: no warning, no clean-up
    elif event.kind == "spawned":
        launch(event.robot)
        progress.say(f"{event.robot} spawned at ({event.details.get('x')}, "
                     f"{event.details.get('y')}); its process started")
    elif event.kind in ("failed", "kill_rejected", "spawn_rejected", "rejoined"):
        why = event.details.get("reason") or f"step {event.details.get('step', '?')}"
        progress.say(f"t = {event.stamp_ns * 1e-9:.1f} s: {event.robot or 'spawn'} {event.kind}"
                     f" ({why})")


def _close_within(supervisor: Supervisor, seconds: float, progress: Progress) -> None:
    """Close our own ROS node, but never hang the orchestrator on a stuck DDS teardown."""
    closer = threading.Thread(target=supervisor.close, daemon=True)
    closer.start()
    closer.join(seconds)
    if closer.is_alive():
        progress.say(f"our own ROS node did not shut down within {seconds:.0f} s; leaving it")


def run(options: RunOptions) -> int:
    """The whole run; returns the process exit code (0 on a finished or requested stop)."""
    held: list = []  # the domain reservation, held until everything has stopped
    try:
        return _run(options, held)
    finally:
        for guard in held:
            guard.close()
        for sig in _STOP_SIGNALS:
            signal.signal(sig, signal.SIG_DFL)


def _run(options: RunOptions, held: list) -> int:
    scenario_path, scenario = load_run_scenario(options)
    problem = _hosts_problem(options)
    if problem:
        raise OptionError(problem)
    try:
        robot_values = robot_parameters(scenario, options)
    except ValueError as error:
        raise OptionError(f"robot parameters: {error}") from None
    if options.domain_id is not None:
        domain = options.domain_id  # the caller's choice (and reservation, as tests make)
    else:
        # Our own domain, held for the run's lifetime, so that two swarms never share one.
        reserved = dds.reserve_domain()
        if reserved is None:
            raise OptionError("no free ROS_DOMAIN_ID in 1..101 (every one is held by another "
                              "swarm or test run); pass --domain-id")
        domain, guard = reserved
        held.append(guard)
    if options.robots_per_process < 1:
        raise OptionError(f"--robots-per-process: must be >= 1, got {options.robots_per_process}")
    if options.robots_per_process > 1 and (scenario.faults.fail or scenario.faults.replace):
        # A failure is a dead process; in a packed process it would take K robots with it.
        raise OptionError("failures and replacements need one process per robot "
                          "(--robots-per-process 1)")
    if options.robots_per_process > 1 and options.hosts > 1:
        raise OptionError("--robots-per-process and --hosts do not mix: a packed process "
                          "runs on one host")
    started = time.monotonic()
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = options.run_dir or RUNS / f"{stamp}-{scenario.name}-{scenario.robots}"
    run_dir.mkdir(parents=True, exist_ok=False)
    latest = RUNS / "latest"
    if run_dir.parent == RUNS:
        latest.unlink(missing_ok=True)
        latest.symlink_to(run_dir.name)
    progress = Progress(options.quiet)
    stop = _Stop()
    stop.install()

    try:
        layout = hosts.Layout.create(run_dir, options.hosts, domain, options.discovery_port)
    except hosts.HostsError as error:
        print(f"swarm run: {error}", file=sys.stderr)
        return 2
    atexit.register(layout.remove)  # also if anything below fails before the finally
    config = layout.operator
    (run_dir / "ros2_env.sh").write_text(dds.shell_exports(config))
    robot_params = _write_params(run_dir / "params" / "robot.yaml", "/**", robot_values)
    world_params = _write_params(run_dir / "params" / "world.yaml", "world",
                                 world_parameters(scenario_path, scenario, options,
                                                  run_dir / "bag"))
    log_env = {"ROS_LOG_DIR": str(run_dir / "logs" / "ros"), "PYTHONUNBUFFERED": "1"}
    client_env = {**dds.environment(config, "client"), **log_env}  # the orchestrator's node
    procs = ProcessSet(run_dir)
    supervisor = None
    code = 0
    restarts = 0
    robot_names = [names.robot_name(i) for i in range(scenario.robots)]
    shown = run_dir.relative_to(REPO) if run_dir.is_relative_to(REPO) else run_dir
    progress.say(f"run folder {shown}  (ROS_DOMAIN_ID {domain}, {layout.describe()})")
    progress.say(f"{scenario.name}: {scenario.robots} robots, law {options.law}, "
                 f"range noise {scenario.sensing.range_noise:.0%}, "
                 f"{'filtered' if options.filtered else 'raw readings'}")
    final_status: dict[str, str] = {}
    discovery_seconds = None
    schedule: FaultSchedule | None = None
    cuts: hosts.CutSchedule | None = None
    placed: dict[str, int] = {}  # robot -> test host
    (run_dir / "run.json").write_text(json.dumps({
        "domain_id": domain, "server_port": config.server_port, "scenario": scenario.name,
        "scenario_file": str(scenario_path.resolve()), "robots": scenario.robots}, indent=1))
    try:
        procs.start("discovery", ["-m", "swarm_world.discovery_server"],
                    layout.env(0, "server", log_env), netns=layout.netns(0))
        procs.start("world", ["-m", "swarm_world.world_node", "--ros-args", "--params-file",
                              str(world_params)], layout.env(0, "client", log_env),
                    netns=layout.netns(0))
        plan = scenario.faults
        supervisor = Supervisor(client_env, watch_truth=bool(plan.fail))
        rng = np.random.default_rng(scenario.seed + 7)

        def kill_interior(count: int) -> None:
            if supervisor.truth is None:
                raise RuntimeError("no ground truth received yet: cannot choose who fails")
            robot_list, xy = supervisor.truth
            chosen = faults.interior_robots(xy, robot_list, count, scenario.spacing,
                                            scenario.free_space, rng)
            progress.say(f"failing {', '.join(chosen)} (SIGKILL)")
            supervisor.request_kill(chosen)

        schedule = FaultSchedule(plan.fail, plan.replace, scenario.max_time, kill_interior,
                                 supervisor.request_spawn, plan.fail_at, plan.replace_at)

        def robot_argv(name: str, index: int) -> list[str]:
            return ["--ros-args", "-r", f"__ns:={names.robot_namespace(name)}",
                    "--params-file", str(robot_params),
                    "-p", f"seed:={scenario.seed * 100_003 + index}"]

        module = ROBOT_MODULES[options.robot_kind]
        process_of = robot_hosts(robot_names, options.robots_per_process)

        def launch(name: str) -> None:
            """One robot process, on its host."""
            host = layout.robot_host(name)
            procs.start_robot(name, robot_argv(name, names.robot_index(name)),
                              layout.env(host, "client", log_env), options.robot_niceness,
                              netns=layout.netns(host), module=module)
            if layout.net is not None:
                placed[name] = host
                hosts.update_state(run_dir, robots=placed)

        def start_process(process: str) -> None:
            """A robot's own process, or (packed mode) one process of several robots."""
            hosted = [n for n, p in process_of.items() if p == process]
            if hosted == [process]:
                launch(process)
                return
            argv = ["--kind", options.robot_kind]
            for name in hosted:
                argv += ["--robot", f"{name}:{scenario.seed * 100_003 + names.robot_index(name)}"]
            procs.start_robot(process, [*argv, "--ros-args", "--params-file", str(robot_params)],
                              client_env, options.robot_niceness, module="swarm_robot.packed")

        if layout.net is not None and options.cut_host is not None:
            cuts = hosts.CutSchedule(
                run_dir, layout.net, options.cut_host, options.cut_at or 0.0,
                options.restore_after,
                lambda host: [n for n, h in placed.items() if h == host
                              and n not in procs.killed], supervisor.report_host_link)
        procs.close_gate()
        for process in dict.fromkeys(process_of.values()):
            start_process(process)
        procs.open_gate()
        launched = time.monotonic()
        progress.say(f"started {len(robot_names)} robots in "
                     f"{len(set(process_of.values()))} processes in {launched - started:.1f} s; "
                     f"waiting for discovery")
        # Restart a robot only when discovery has stalled without it: while others are still
        # being found, a restart only adds to the traffic.
        # Discovery of N participants through one server takes about N/2 s on 2 cores
        # (docs/dds.md), and the count may sit still for long stretches of it.
        stall_limit = 20.0
        discovery_stall_limit = max(stall_limit, 0.8 * len(robot_names))
        discovered_count, progress_at = -1, time.monotonic()
        while not stop.event.is_set():
            supervisor.spin_once(0.1)
            status = supervisor.status
            for event in supervisor.take_events():
                _act_on(event, procs, launch, progress)
            if cuts is not None:
                for line in cuts.update(status, time.monotonic()):
                    progress.say(line)
            if schedule.active:
                before = len(schedule.log)
                schedule.update(status)
                for line in schedule.log[before:]:
                    progress.say(line)
                if not schedule.active:
                    final_status = dict(status, finish_reason="faults done")
                    break
            world_exit = procs.children["world"].poll()
            if world_exit is not None:
                if status.get("phase") != "finished":
                    progress.say(f"the world stopped ({describe_exit(world_exit)}); see "
                                 f"{procs.children['world'].log}")
                    code = 1
                break
            phase = status.get("phase", "discovery")
            now = time.monotonic()
            if int(status.get("discovered", 0)) != discovered_count:
                discovered_count, progress_at = int(status.get("discovered", 0)), now
            stuck = []
            if phase == "discovery" and now - progress_at > discovery_stall_limit:
                # A few at a time: restarting every missing robot at once restarts discovery.
                missing = [m for m in status.get("missing", "").split() if m]
                stuck = missing[:max(1, len(robot_names) // 10)]
                progress_at = now
            elif phase == "running":
                stuck = [m for m in status.get("unresponsive", "").split() if m
                         and now - procs.children[process_of.get(m, m)].started > stall_limit]
            # A robot's process: in packed mode, one restart for all the robots it holds.
            for name in dict.fromkeys(process_of.get(m, m) for m in stuck):
                if name in procs.killed:
                    continue  # it is dead on purpose
                child = procs.children[name]
                if child.restarts >= 3 and child.poll() is None:
                    continue
                progress.say(f"{name}: {'not discovered' if phase == 'discovery' else 'no answer'}"
                             f" after {now - child.started:.0f} s ({describe_exit(child.poll())})"
                             f"; restarting it")
                procs.stop([name], grace=2.0)
                if name in process_of.values():
                    start_process(name)
                else:  # spawned during the run: always a process of its own
                    launch(name)
                restarts += 1
            if phase != "discovery" and discovery_seconds is None:
                discovery_seconds = time.monotonic() - launched
                progress.say(f"all {len(robot_names)} robots discovered "
                             f"{discovery_seconds:.1f} s after launch")
            progress.show(status_line(status, len(robot_names)))
            if phase == "finished":
                final_status = dict(status)
                break
            if time.monotonic() - started > options.max_wall_time:
                progress.say(f"wall-time limit {options.max_wall_time:.0f} s reached")
                final_status = dict(status, finish_reason="wall-time limit")
                break
        if stop.event.is_set():
            progress.say(f"{stop.signal_name}: stopping the swarm")
    finally:
        # The world first, so that it closes its bag while the robots still answer; the
        # discovery server last, so that nobody's DDS teardown waits for a server that is gone.
        exits = procs.stop(["world"], grace=10.0)
        robots = [n for n in procs.children if n not in ("world", "discovery")]
        exits.update(procs.stop(robots, grace=10.0))
        if supervisor is not None:
            _close_within(supervisor, 10.0, progress)
        exits.update(procs.stop(["discovery"], grace=5.0))
        removed = layout.remove()
        if removed:
            progress.say(f"removed test hosts: {' '.join(removed)}")
        # Signals stay caught (and ignored: we are already stopping) until run() returns, so a
        # second Ctrl-C cannot cut the summary short either.
    wall = time.monotonic() - started
    unclean = {n: describe_exit(c) for n, c in exits.items()
               if c not in (0, None) and n not in procs.killed}
    extra = {"scenario": scenario.name, "scenario_file": str(scenario_path), "robots":
             scenario.robots, "seed": scenario.seed, "law": options.law,
             "filtered": options.filtered, "range_noise": scenario.sensing.range_noise,
             "lockstep": options.lockstep, "domain_id": domain, "wall_time": round(wall, 1),
             "discovery_seconds": round(discovery_seconds, 1) if discovery_seconds else None,
             "restarts": restarts, "robot_kind": options.robot_kind,
             "robots_per_process": options.robots_per_process,
             "params_file": str(options.params_file) if options.params_file else None,
             "finish_reason": final_status.get("finish_reason", "interrupted"),
             "unclean_exits": unclean,
             "faults": {"fail": scenario.faults.fail, "replace": scenario.faults.replace,
                        "keep_bodies": scenario.faults.keep_bodies,
                        "schedule": schedule.log if schedule is not None else []}}
    if layout.net is not None:
        extra["hosts"] = {**layout.net.record(), "robots": placed,
                          "cuts": cuts.log if cuts is not None else []}
    if not (run_dir / "bag" / "metadata.yaml").exists():
        progress.say("no bag was recorded; nothing to summarise")
        return code or 1
    try:
        summary = analysis.summarize(run_dir, scenario, extra)
    except ValueError as error:
        progress.say(f"could not summarise the run: {error}")
        return code or 1
    m = summary["metrics"]
    steps_per_second = summary.get("world", {}).get("steps_per_second", "?")
    progress.say(
        f"finished: {summary['finish_reason']} at t = {m['time']:.1f} s ({m['steps']} steps), "
        f"wall {wall:.0f} s, {steps_per_second} steps/s\n"
        f"  within d_u±5%: {m['within5']:.1%}   ±1%: {m['within1']:.1%}   "
        f"nearest {m['nn_mean']:.3f}±{m['nn_std']:.3f} d_u   coordination "
        f"{m['coordination_mean']:.2f}   holes {m['holes']}   components {m['components']}\n"
        f"  smallest distance over the run {m['min_distance_run']:.2f} d_u, contacts "
        f"{m.get('contacts', 0)}, outside free space {m['outside_free_space']}\n"
        f"  {run_dir / 'summary.json'}\n  {run_dir / 'final.png'}\n  {run_dir / 'bag'}")
    if unclean:
        progress.say(f"  processes that needed more than SIGINT: {json.dumps(unclean)}")
    # A requested stop (Ctrl-C, SIGTERM) that went cleanly is a success: exit 0. The summary
    # says "interrupted"; a campaign (campaigns.py) notices the signal itself and stops.
    return code


def _hosts_problem(options: RunOptions) -> str | None:
    """Why ``--hosts/--cut-*`` cannot be done as asked, in one line, or None."""
    if options.hosts < 1:
        return f"--hosts must be >= 1, got {options.hosts}"
    if options.hosts == 1:
        if options.cut_host is not None:
            return "--cut-host needs test hosts (--hosts 2 or more)"
        return None
    if options.cut_host is not None and not 1 <= options.cut_host < options.hosts:
        return f"--cut-host {options.cut_host}: robot hosts are 1..{options.hosts - 1}"
    if options.cut_host is None and (options.cut_at is not None
                                     or options.restore_after is not None):
        return "--cut-at/--restore-after need --cut-host"
    reason = hosts.why_unavailable()
    return f"--hosts {options.hosts}: {reason}" if reason else None


ROBOT_MODULES = {"robot": "swarm_robot.robot_node", "echo": "swarm_robot.echo_node",
                 # The same two with their CPU accounted for by part (swarm_cli/robot_timing.py).
                 "timed": "swarm_cli.robot_timing", "timed-echo": "swarm_cli.echo_timing"}


def robot_hosts(robot_names: list[str], per_process: int) -> dict[str, str]:
    """Robot -> the name of the process that runs it: itself alone, or ``robots_<a>-<b>``
    for ``per_process`` robots together (packed mode)."""
    if per_process <= 1:
        return {name: name for name in robot_names}
    hosts = {}
    for start in range(0, len(robot_names), per_process):
        group = robot_names[start:start + per_process]
        host = (group[0] if len(group) == 1 else
                f"robots_{names.robot_index(group[0])}-{names.robot_index(group[-1])}")
        hosts.update({name: host for name in group})
    return hosts


def options_from_args(args) -> RunOptions:
    fields = {f.name for f in dataclasses.fields(RunOptions)}
    return RunOptions(**{k: v for k, v in vars(args).items() if k in fields and v is not None})
