"""``scripts/swarm bench``: measured scale and speed, written to ``docs/benchmarks.md`` (+ JSON).

Three parts, from one invocation:

* **Swarms of processes.** For each N, a lockstep run of N real robot processes (``swarm run
  --robots N --max-time T --no-stop``), and the same N with trivial *echo* robots that answer
  each step with a zero Twist and an empty report (``swarm_robot.echo_node``): the transport
  floor, what DDS, rclpy and the world cost without any robot computing. From each run: time to
  discover every robot, the step's wall time (median, p95; from the world's own timing), the
  real-time factor (dt over the median step), and CPU and memory of every process over the
  stepping (sampled from ``/proc/<pid>/stat``, ``status`` and ``smaps_rollup``; the PIDs from the
  run folder's ``pids.json``), and how busy the rest of the machine was meanwhile (other users'
  processes share these cores: ``/proc/stat`` less our own processes).
* **Packed swarms** (``--packed N:K``): the same, with K robot nodes per process.
* **The world's tick without ROS** (``--world-sizes``): sensing (k-d tree neighbours, noise,
  border), integration with walls and contacts, and the encoding of every robot's messages, for
  100 to 10 000 robots on a jittered lattice (what a converged swarm looks like to the world).

The figures are the machine's, under whatever load it had: the page says both.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import platform
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
BEGIN = "<!-- bench:begin (written by scripts/swarm bench; edit outside these marks) -->"
END = "<!-- bench:end -->"


# ----------------------------------------------------------------------------------- sampling


def stat_cpu_ticks(stat: str) -> int:
    """utime + stime, clock ticks, from the text of a ``/proc/<pid>[/task/<tid>]/stat``."""
    fields = stat.rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])


def _cpu_ticks(pid: int) -> int | None:
    """utime + stime of a process, clock ticks."""
    try:
        return stat_cpu_ticks(Path(f"/proc/{pid}/stat").read_text())
    except (OSError, IndexError, ValueError):
        return None


def _memory_kib(pid: int) -> tuple[int, int] | None:
    """(RSS, PSS) of a process, KiB. PSS shares the pages forked robots have in common."""
    try:
        rss = int(re.search(r"VmRSS:\s+(\d+)", Path(f"/proc/{pid}/status").read_text())[1])
    except (OSError, TypeError):
        return None
    try:
        pss = int(re.search(r"Pss:\s+(\d+)", Path(f"/proc/{pid}/smaps_rollup").read_text())[1])
    except (OSError, TypeError):
        pss = rss
    return rss, pss


def machine_busy() -> tuple[int, int]:
    """(busy, total) clock ticks of all cores since boot, from /proc/stat."""
    values = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = values[3] + values[4]  # idle + iowait
    return sum(values) - idle, sum(values)


@dataclass
class Sample:
    at: float  # time.monotonic(), s (the same clock as the world's timing)
    cpu: dict[str, int]  # process name -> ticks
    machine: tuple[int, int]
    memory: dict[str, tuple[int, int]] = field(default_factory=dict)


class Sampler(threading.Thread):
    """Samples every process of a run folder (pids.json) and its orchestrator, once a second."""

    def __init__(self, run_dir: Path, orchestrator: int, period: float = 0.5,
                 memory_every: int = 10) -> None:
        super().__init__(daemon=True)
        self.run_dir = run_dir
        self.orchestrator = orchestrator
        self.period = period
        self.memory_every = memory_every
        self.samples: list[Sample] = []
        self.stop_event = threading.Event()

    def _pids(self) -> dict[str, int]:
        pids = {"orchestrator": self.orchestrator}
        try:
            table = json.loads((self.run_dir / "pids.json").read_text())
        except (OSError, ValueError):
            return pids
        pids.update({name: int(entry["pid"]) for name, entry in table.items()})
        return pids

    def run(self) -> None:
        count = 0
        remembered: set[str] = set()
        while not self.stop_event.wait(self.period if count else 0.2):
            pids = self._pids()
            cpu = {n: t for n, p in pids.items() if (t := _cpu_ticks(p)) is not None}
            sample = Sample(time.monotonic(), cpu, machine_busy())
            # Memory now and then, and whenever processes came or went (a short run).
            if count % self.memory_every == 0 or set(pids) != remembered:
                sample.memory = {n: m for n, p in pids.items() if (m := _memory_kib(p))}
                remembered = set(pids)
            self.samples.append(sample)
            count += 1

    def stop(self) -> None:
        self.stop_event.set()
        self.join(10.0)


def _role(name: str) -> str:
    return name if name in ("world", "discovery", "orchestrator") else "robots"


def resources(samples: list[Sample], start: float, end: float, robots: int) -> dict:
    """CPU (share of one core) and memory over [start, end], by role, per robot and in total."""
    window = [s for s in samples if start <= s.at <= end]
    if len(window) < 2:
        # A short run: the samples just around it (a little more than the stepping).
        before = [s for s in samples if s.at <= start]
        after = [s for s in samples if s.at >= end]
        window = before[-1:] + window + after[:1]
    if len(window) < 2:
        return {}
    first, last = window[0], window[-1]
    seconds = last.at - first.at
    cpu: dict[str, float] = {}
    for name, ticks in last.cpu.items():
        if name in first.cpu:
            role = _role(name)
            used = (ticks - first.cpu[name]) / CLOCK_TICKS / seconds
            cpu[role] = cpu.get(role, 0.0) + used
    ours = sum(cpu.values())
    busy = (last.machine[0] - first.machine[0]) / CLOCK_TICKS / seconds
    cores = os.cpu_count() or 1
    # The memory snapshot that saw the most processes (a short run may have none within its
    # stepping, or one taken before the robots were up), the nearest to the stepping.
    middle = 0.5 * (start + end)
    candidates = [s for s in samples if s.memory]
    memory: dict[str, list[float]] = {}
    if candidates:
        snapshot = max(candidates, key=lambda s: (len(s.memory), -abs(s.at - middle))).memory
        for name, (rss, pss) in snapshot.items():
            role = _role(name)
            entry = memory.setdefault(role, [0.0, 0.0])
            entry[0] += rss / 1024.0
            entry[1] += pss / 1024.0
    robot_cpu = cpu.get("robots", 0.0)
    robot_memory = memory.get("robots", [0.0, 0.0])
    return {
        "window_s": round(seconds, 1),
        "cpu_cores": {k: round(v, 3) for k, v in sorted(cpu.items())},
        "cpu_total_cores": round(ours, 3),
        "cpu_per_robot_cores": round(robot_cpu / robots, 4) if robots else None,
        "machine_busy_cores": round(busy, 3),
        "others_busy_cores": round(max(0.0, busy - ours), 3),
        "cores": cores,
        "rss_mib": {k: round(v[0], 1) for k, v in sorted(memory.items())},
        "pss_mib": {k: round(v[1], 1) for k, v in sorted(memory.items())},
        "rss_total_mib": round(sum(v[0] for v in memory.values()), 1),
        "pss_total_mib": round(sum(v[1] for v in memory.values()), 1),
        "rss_per_robot_mib": round(robot_memory[0] / robots, 2) if robots else None,
        "pss_per_robot_mib": round(robot_memory[1] / robots, 2) if robots else None,
    }


# ------------------------------------------------------------------------------- swarm runs


@dataclass(frozen=True)
class SwarmCase:
    robots: int
    kind: str  # robot | echo
    per_process: int = 1

    @property
    def label(self) -> str:
        packed = f"-k{self.per_process}" if self.per_process > 1 else ""
        return f"{self.kind}-{self.robots}{packed}"


def run_swarm(case: SwarmCase, work: Path, max_time: float, scenario: str,
              quiet: bool, domain_id: int | None = None,
              step_deadline: float | None = None) -> dict:
    """One ``scripts/swarm run`` of the case (its own process: Fast DDS reads its XML profile
    once per process, so runs cannot share one), sampled; the figures of its stepping."""
    from swarm_cli.run import REPO, RunOptions, load_run_scenario

    run_dir = work / case.label
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    argv = [sys.executable, str(REPO / "scripts" / "swarm"), "run", "--scenario", scenario,
            "--robots", str(case.robots), "--seed", "1", "--max-time", str(max_time),
            "--no-stop", "--run-dir", str(run_dir), "--robot-kind", case.kind,
            "--robots-per-process", str(case.per_process),
            "--max-wall-time", str(max(600.0, 40.0 * max_time + 3.0 * case.robots))]
    if quiet:
        argv.append("--quiet")
    if domain_id is not None:
        argv += ["--domain-id", str(domain_id)]
    if step_deadline is not None:
        argv += ["--step-deadline", str(step_deadline)]
    load_before = os.getloadavg()
    began = time.monotonic()
    orchestrator = subprocess.Popen(argv, start_new_session=True)
    sampler = Sampler(run_dir, orchestrator.pid)
    sampler.start()
    try:
        code = orchestrator.wait()
    except KeyboardInterrupt:
        # Ctrl-C reached us too, not the orchestrator (its own session): pass it on, by group.
        os.killpg(orchestrator.pid, signal.SIGINT)
        code = orchestrator.wait()
    finally:
        sampler.stop()
    result: dict = {"robots": case.robots, "kind": case.kind, "per_process": case.per_process,
                    "exit_code": code, "wall_s": round(time.monotonic() - began, 1),
                    "load_before": [round(v, 2) for v in load_before],
                    "run_dir": str(run_dir)}
    summary_path = run_dir / "summary.json"
    if not summary_path.exists():
        result["error"] = "the run left no summary.json"
        return result
    summary = json.loads(summary_path.read_text())
    world = {k: float(v) for k, v in summary.get("world", {}).items()
             if _is_number(v)}
    _, loaded = load_run_scenario(RunOptions(scenario=scenario, robots=case.robots))
    median = world.get("step_wall_median_ms")
    result.update({
        "discovery_s": summary.get("discovery_seconds"),
        "restarts": summary.get("restarts"),
        "late_answers": int(world.get("late_answers", 0)),
        "steps": summary.get("metrics", {}).get("steps"),
        "steps_timed": int(world.get("steps_timed", 0)),
        "step_median_ms": median,
        "step_p95_ms": world.get("step_wall_p95_ms"),
        "step_max_ms": world.get("step_wall_max_ms"),
        "world_step_median_ms": world.get("world_step_median_ms"),
        "realtime_factor": round(loaded.dt * 1000.0 / median, 3) if median else None,
        "unclean_exits": summary.get("unclean_exits"),
    })
    start, end = world.get("timed_from_monotonic"), world.get("timed_to_monotonic")
    if start and end:
        result["resources"] = resources(sampler.samples, start, end, case.robots)
    return result


def _is_number(value: object) -> bool:
    try:
        float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False
    return True


# ------------------------------------------------------------------------------ world tick


def lattice_poses(count: int, spacing: float, rng: np.random.Generator
                  ) -> tuple[np.ndarray, float, float]:
    """(count, 3) poses on a triangle lattice of ``spacing`` (5% jitter), its width and height."""
    columns = int(np.ceil(np.sqrt(count * 2.0 / np.sqrt(3.0))))
    rows = int(np.ceil(count / columns))
    row, column = np.divmod(np.arange(count), columns)
    xy = np.column_stack(((column + 0.5 * (row % 2)) * spacing,
                          0.5 * spacing + row * spacing * np.sqrt(3.0) / 2.0))
    xy += rng.normal(0.0, 0.05 * spacing, xy.shape)
    poses = np.column_stack((xy, rng.uniform(-np.pi, np.pi, count)))
    return poses, columns * spacing, rows * spacing * np.sqrt(3.0) / 2.0


def world_tick(count: int, steps: int, scenario_name: str = "flat") -> dict:
    """Median cost of one world tick at ``count`` robots, ms (wall and CPU), by part."""
    from shapely.geometry import box
    from shapely.geometry.polygon import orient

    from swarm_cli.run import resolve_scenario
    from swarm_msgs_py import convert, names
    from swarm_world.core.scenario import load_scenario
    from swarm_world.core.world import World

    base = load_scenario(resolve_scenario(scenario_name))
    rng = np.random.default_rng(0)
    poses, width, height = lattice_poses(count, base.spacing, rng)
    # A room just larger than the lattice: the wall at y = 0 under its first row, the others
    # one d_u or so away, so that border handling runs for the robots along all four walls.
    room = orient(box(-1.0, 0.0, width + 1.0, height + 1.0), 1.0)
    scenario = base.with_overrides(robots=count, free_space=room, placement=room, entry=room)
    world = World(scenario, poses)
    frames = {name: names.base_link_frame(name) for name in world.names}
    commands = rng.uniform([-0.05, -0.5], [0.05, 0.5], (count, 2))
    parts: dict[str, list[tuple[float, float]]] = {"sense": [], "integrate": [], "encode": []}

    def timed(part: str, action):
        wall, cpu = time.perf_counter(), time.process_time()
        value = action()
        parts[part].append((time.perf_counter() - wall, time.process_time() - cpu))
        return value

    pairs = 0
    for _ in range(steps):
        readings = timed("sense", world.sense)
        pairs += sum(len(r.detections) for r in readings.values())
        stamp = world.stamp_ns

        def encode(readings=readings, stamp=stamp):
            for name, reading in readings.items():
                convert.encode_pose_array(stamp, frames[name], reading.border_feet,
                                          reading.border_tangents)
                convert.encode_pose_array(stamp, frames[name], reading.detections)

        timed("encode", encode)
        for name, (u, omega) in zip(world.names, commands):
            world.set_command(name, u, omega)
        timed("integrate", world.advance)
    metrics_wall = time.perf_counter()
    world.metrics()
    metrics_wall = time.perf_counter() - metrics_wall
    result: dict = {"robots": count, "steps": steps,
                    "detections_per_robot": round(pairs / steps / count, 1),
                    "contacts": world.contacts, "wall_blocks": world.wall_blocks,
                    "metrics_ms": round(1e3 * metrics_wall, 1)}
    for part, times in parts.items():
        values = np.asarray(times)
        result[f"{part}_ms"] = round(1e3 * float(np.median(values[:, 0])), 2)
        result[f"{part}_cpu_ms"] = round(1e3 * float(np.median(values[:, 1])), 2)
    result["tick_ms"] = round(result["sense_ms"] + result["integrate_ms"], 2)
    result["tick_cpu_ms"] = round(result["sense_cpu_ms"] + result["integrate_cpu_ms"], 2)
    return result


# ----------------------------------------------------------------------------------- machine


def machine() -> dict:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    memory = re.search(r"MemTotal:\s+(\d+)", Path("/proc/meminfo").read_text())

    def version(package: str) -> str:
        try:
            return metadata.version(package)
        except metadata.PackageNotFoundError:
            return "?"

    return {"cpu": model or platform.processor(), "cores": os.cpu_count(),
            "memory_gib": round(int(memory[1]) / 1024 ** 2, 1) if memory else None,
            "kernel": platform.release(), "python": platform.python_version(),
            "rclpy": version("ros-jazzy-rclpy"), "numpy": np.__version__,
            "scipy": version("scipy"), "shapely": version("shapely"),
            "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
            "load_average": [round(v, 2) for v in os.getloadavg()]}


# ----------------------------------------------------------------------------------- report


def _fmt(value: object, digits: int = 1) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def render(report: dict) -> str:
    """The measured part of docs/benchmarks.md."""
    m = report["machine"]
    lines = [
        f"Measured {m['date_utc']} UTC by `scripts/swarm {' '.join(report['argv'])}` on: "
        f"{m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB, Linux {m['kernel']}, "
        f"Python {m['python']}, rclpy {m['rclpy']} (Fast DDS, loopback UDP, discovery "
        f"server), numpy {m['numpy']}, scipy {m['scipy']}, shapely {m['shapely']}. Load average "
        f"at the start {', '.join(map(str, m['load_average']))}; at the end "
        f"{', '.join(map(str, report['load_average_end']))}.", "",
    ]
    swarms = report.get("swarms", [])
    if swarms:
        lines += [
            f"### Robot processes (scenario `{report['scenario']}`, lockstep, "
            f"{report['max_time']:.0f} s of sim time = {report['steps']} steps per run)", "",
            "Step = the world's wall time from one integration to the next (its own work plus "
            "the wait for every robot's answer), first 5 steps left out. Floor = the same N with "
            "echo robots (a zero Twist and an empty report per step, no computation). RTF = dt / "
            "median step. CPU in cores (1.0 = one core busy) over the stepping; memory: RSS "
            "(PSS: forked robots share pages, so RSS counts them once per robot). *Others* = "
            "what the rest of the machine (other users) kept busy meanwhile, in cores.", "",
            "| N | per process | robots | discovery s | step median ms | p95 ms | world part ms "
            "| RTF | floor median ms | floor p95 ms | step / floor | CPU/robot | CPU total "
            "| RSS/robot MiB | PSS/robot MiB | RSS total MiB | others | late |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        real = [s for s in swarms if s["kind"] == "robot"]
        for entry in real:
            floor = next((s for s in swarms if s["kind"] == "echo"
                          and s["robots"] == entry["robots"]
                          and s["per_process"] == entry["per_process"]), None)
            ratio = None
            if floor and floor.get("step_median_ms") and entry.get("step_median_ms"):
                ratio = entry["step_median_ms"] / floor["step_median_ms"]
            res = entry.get("resources", {})
            lines.append("| " + " | ".join([
                str(entry["robots"]), str(entry["per_process"]), "real",
                _fmt(entry.get("discovery_s")), _fmt(entry.get("step_median_ms")),
                _fmt(entry.get("step_p95_ms")), _fmt(entry.get("world_step_median_ms")),
                _fmt(entry.get("realtime_factor"), 2),
                _fmt(floor.get("step_median_ms") if floor else None),
                _fmt(floor.get("step_p95_ms") if floor else None), _fmt(ratio, 2),
                _fmt(res.get("cpu_per_robot_cores"), 3), _fmt(res.get("cpu_total_cores"), 2),
                _fmt(res.get("rss_per_robot_mib")), _fmt(res.get("pss_per_robot_mib")),
                _fmt(res.get("rss_total_mib"), 0), _fmt(res.get("others_busy_cores"), 2),
                str(entry.get("late_answers", "—"))]) + " |")
        lines += ["", "The floor runs themselves:", "",
                  "| N | per process | discovery s | step median ms | p95 ms | world part ms | "
                  "RTF | CPU/robot | CPU total | RSS/robot MiB | others | late |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for entry in (s for s in swarms if s["kind"] == "echo"):
            res = entry.get("resources", {})
            lines.append("| " + " | ".join([
                str(entry["robots"]), str(entry["per_process"]), _fmt(entry.get("discovery_s")),
                _fmt(entry.get("step_median_ms")), _fmt(entry.get("step_p95_ms")),
                _fmt(entry.get("world_step_median_ms")),
                _fmt(entry.get("realtime_factor"), 2),
                _fmt(res.get("cpu_per_robot_cores"), 3), _fmt(res.get("cpu_total_cores"), 2),
                _fmt(res.get("rss_per_robot_mib")), _fmt(res.get("others_busy_cores"), 2),
                str(entry.get("late_answers", "—"))]) + " |")
        failed = [s for s in swarms if s.get("error") or s.get("exit_code")]
        for entry in failed:
            lines.append(f"\n{entry['kind']} N = {entry['robots']}: exit {entry.get('exit_code')}"
                         f" {entry.get('error', '')}")
        lines += ["", "CPU by process role over the stepping, cores:", ""]
        for entry in swarms:
            res = entry.get("resources", {})
            if res:
                roles = ", ".join(f"{k} {v:.2f}" for k, v in res["cpu_cores"].items())
                per = entry["per_process"]
                packed = f" (K = {per})" if per > 1 else ""
                lines.append(f"* {entry['kind']} N = {entry['robots']}{packed}: {roles}; "
                             f"machine busy {res['machine_busy_cores']:.2f} of {res['cores']}")
        lines.append("")
    ticks = report.get("world_ticks", [])
    if ticks:
        lines += [
            "### World tick without ROS (`World.sense` + `World.advance`, jittered lattice)", "",
            "Median over the steps, wall ms (CPU ms in brackets). Sense = neighbours within SB "
            "(k-d tree), noise, shuffle, border readings; integrate = unicycle arcs, walls, "
            "contacts, smallest distance. Encode = every robot's two CDR messages (the world "
            "node's next cost, also ROS-free). Metrics (every 10th step in the node) once.", "",
            "| robots | detections/robot | sense | integrate | tick | encode | metrics |",
            "|---|---|---|---|---|---|---|"]
        for t in ticks:
            lines.append(
                f"| {t['robots']} | {t['detections_per_robot']} | {t['sense_ms']} "
                f"({t['sense_cpu_ms']}) | {t['integrate_ms']} ({t['integrate_cpu_ms']}) | "
                f"**{t['tick_ms']}** ({t['tick_cpu_ms']}) | {t['encode_ms']} | "
                f"{t['metrics_ms']} |")
        lines.append("")
    return "\n".join(lines)


def write(report: dict, out: Path) -> tuple[Path, Path]:
    """The measured part into ``out`` (between the marks, keeping the rest), JSON beside it."""
    body = render(report)
    out.parent.mkdir(parents=True, exist_ok=True)
    old = out.read_text() if out.exists() else ""
    begin = old.find(BEGIN.split(" (", 1)[0])
    end = old.find(END, begin)
    if begin >= 0 and end >= 0:
        text = f"{old[:begin]}{BEGIN}\n{body}\n{END}{old[end + len(END):]}"
    else:
        text = f"# Benchmarks\n\n{BEGIN}\n{body}\n{END}\n"
    out.write_text(text)
    json_path = out.with_suffix(".json")
    json_path.write_text(json.dumps(report, indent=1, default=str))
    return out, json_path


# ------------------------------------------------------------------------------------- main


@dataclass(frozen=True)
class BenchOptions:
    robots: tuple[int, ...] = (10, 30, 60, 120)
    packed: tuple[tuple[int, int], ...] = ()
    max_time: float = 20.0
    scenario: str = "flat"
    world_sizes: tuple[int, ...] = (100, 1000, 10_000)
    world_steps: int = 20
    out: Path | None = None  # default: docs/benchmarks.md of the repository
    work: Path | None = None
    no_floor: bool = False
    quiet: bool = True
    domain_id: int | None = None
    step_deadline: float | None = None
    argv: tuple[str, ...] = ()


def bench(options: BenchOptions) -> int:
    from swarm_cli.run import REPO, RUNS

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    work = options.work or RUNS / f"bench-{stamp}"
    report: dict = {"argv": list(options.argv), "machine": machine(),
                    "scenario": options.scenario, "max_time": options.max_time,
                    "steps": int(round(options.max_time / 0.1)), "swarms": [],
                    "world_ticks": [], "work": str(work)}
    cases = [SwarmCase(n, kind) for n in options.robots
             for kind in (("robot",) if options.no_floor else ("robot", "echo"))]
    cases += [SwarmCase(n, kind, k) for n, k in options.packed
              for kind in (("robot",) if options.no_floor else ("robot", "echo"))]
    code = 0
    for case in cases:
        print(f"bench: {case.label}: {case.robots} {case.kind} robots"
              f"{f', {case.per_process} per process' if case.per_process > 1 else ''}",
              flush=True)
        entry = run_swarm(case, work, options.max_time, options.scenario, options.quiet,
                          options.domain_id, options.step_deadline)
        report["swarms"].append(entry)
        print(f"  discovery {entry.get('discovery_s')} s, step median "
              f"{entry.get('step_median_ms')} ms, p95 {entry.get('step_p95_ms')} ms, "
              f"late {entry.get('late_answers')}, exit {entry['exit_code']}", flush=True)
        if entry["exit_code"] == 130:
            code = 130
            break
        if entry["exit_code"] or entry.get("error"):
            code = 1
    if code != 130:
        for count in options.world_sizes:
            tick = world_tick(count, options.world_steps, options.scenario)
            report["world_ticks"].append(tick)
            print(f"bench: world tick at {count} robots: {tick['tick_ms']} ms "
                  f"(sense {tick['sense_ms']}, integrate {tick['integrate_ms']})", flush=True)
    report["load_average_end"] = [round(v, 2) for v in os.getloadavg()]
    page, data = write(report, options.out or REPO / "docs" / "benchmarks.md")
    print(f"bench: {page}\nbench: {data}")
    return code


def options_from_args(args) -> BenchOptions:
    fields = {f.name for f in dataclasses.fields(BenchOptions)}
    values = {k: v for k, v in vars(args).items() if k in fields and v is not None}
    for key in ("robots", "world_sizes"):
        if key in values:
            values[key] = tuple(values[key])
    if "packed" in values:
        values["packed"] = tuple(values["packed"])
    return BenchOptions(**values)


def packed_case(text: str) -> tuple[int, int]:
    """``N:K`` on the command line."""
    robots, _, per = text.partition(":")
    try:
        value = int(robots), int(per)
    except ValueError as error:
        raise ValueError(f"--packed takes N:K (robots:per process), got {text!r}") from error
    if value[0] < 1 or value[1] < 1:
        raise ValueError(f"--packed takes N:K with N, K >= 1, got {text!r}")
    return value
