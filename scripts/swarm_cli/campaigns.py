"""Commands that chain several runs: Fig. 9 and the results of docs/results.md.

Each run is its own `scripts/swarm run` process (a process loads its Fast DDS profiles once, so
runs never share one), in sequence, each with its own run folder.
"""

from __future__ import annotations

import datetime
import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from swarm_cli import fig9, spread
from swarm_cli.run import REPO, RUNS, resolve_scenario, world_defaults
from swarm_world.core.scenario import load_scenario

SWARM = REPO / "scripts" / "swarm"


def _run(args: list[str], run_dir: Path) -> dict:
    """One `scripts/swarm run`, its output passed through; returns its summary.

    Ctrl-C (or SIGTERM to this process) is passed to the run, which stops its swarm cleanly;
    then the whole campaign stops.
    """
    print(f"\n=== scripts/swarm run {' '.join(args)}", flush=True)
    child = subprocess.Popen([sys.executable, str(SWARM), "run", *args, "--run-dir",
                              str(run_dir)])
    stopped: list[int] = []

    def forward(signum: int, _frame: object) -> None:
        stopped.append(signum)
        if child.poll() is None:
            child.send_signal(signal.SIGINT)

    previous = {sig: signal.signal(sig, forward) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = child.wait()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    # A stopped run exits 0 (a requested stop is not an error), so the campaign tells an
    # interrupted run by the signal it forwarded, or by the run's own summary.
    if stopped:
        raise SystemExit(f"swarm: stopped; the interrupted run is in {run_dir}")
    summary_path = run_dir / "summary.json"
    if code != 0 or not summary_path.exists():
        raise SystemExit(f"swarm: the run in {run_dir} failed (exit {code})")
    summary = json.loads(summary_path.read_text())
    if summary.get("finish_reason") == "interrupted":
        raise SystemExit(f"swarm: the run in {run_dir} was interrupted; stopping")
    return summary


def figure9(scenario: str, robots: int | None, seed: int | None, max_time: float,
            out: Path | None) -> int:
    folder = out or RUNS / f"fig9-{datetime.datetime.now():%Y%m%d-%H%M%S}-{scenario}"
    folder.mkdir(parents=True, exist_ok=False)
    common = ["--scenario", scenario, "--max-time", str(max_time), "--no-stop"]
    if robots:
        common += ["--robots", str(robots)]
    if seed is not None:
        common += ["--seed", str(seed)]
    loaded = load_scenario(resolve_scenario(scenario))
    curves = {}
    for key, label, settings in fig9.RUNS:
        args = common + ["--noise", str(settings["noise"])]
        if not settings["filtered"]:
            args.append("--raw")
        _run(args, folder / key)
        curves[key] = (label, *fig9.neighbour_distances(folder / key / "bag",
                                                        0.4 * loaded.spacing))
    title = f"{scenario}, {robots or loaded.robots} robots"
    fig9.plot(curves, loaded.dt, loaded.spacing, title, folder / "fig9.png")
    final = {key: {"s1": round(float(c[2][-1]) / loaded.spacing, 4),
                   "s2": round(float(c[3][-1]) / loaded.spacing, 4)} for key, c in curves.items()}
    (folder / "fig9.json").write_text(json.dumps(final, indent=2))
    print(f"\nFig. 9: {folder / 'fig9.png'}\nfinal mean distances / d_u: {final}")
    return 0


def results(scenarios: list[str], laws: list[str], max_time: float, docs: Path,
            reuse: Path | None, spread_seeds: list[int] | None = None,
            spread_laws: list[str] | None = None) -> int:
    """Full-size runs of every scenario with every law; writes docs/results.md and its PNGs.

    ``spread_seeds``: each scenario also runs headless from these seeds with each law of
    ``spread_laws`` (``swarm_cli.spread``), into ``<folder>/spread``, and the page gives how
    many of them meet each target.
    """
    folder = reuse or RUNS / f"results-{datetime.datetime.now():%Y%m%d-%H%M%S}"
    folder.mkdir(parents=True, exist_ok=True)
    images = docs / "img"
    images.mkdir(parents=True, exist_ok=True)
    rows = []
    for scenario in scenarios:
        for law in laws:
            run_dir = folder / f"{scenario}-{law}"
            summary = None
            if (run_dir / "summary.json").exists():
                summary = json.loads((run_dir / "summary.json").read_text())
                if summary.get("finish_reason") == "interrupted":
                    summary = None  # summarised, but stopped half-way: not a result
            if summary is None:
                if run_dir.exists():
                    # An interrupted or failed run: keep it for inspection, run again.
                    aside = run_dir.with_name(f"{run_dir.name}-incomplete-"
                                              f"{datetime.datetime.now():%H%M%S}")
                    run_dir.rename(aside)
                    print(f"{run_dir} is incomplete; moved to {aside}", flush=True)
                summary = _run(["--scenario", scenario, "--law", law, "--max-time",
                                str(max_time)], run_dir)
            shutil.copy(run_dir / "final.png", images / f"{scenario}-{law}.png")
            rows.append((scenario, law, summary))
    runs = [spread.SeedRun(scenario, law, seed, max_time) for scenario in scenarios
            for law in (spread_laws or []) for seed in (spread_seeds or [])]
    seeds = spread.spread(runs, folder / "spread") if runs else []
    (docs / "results.md").write_text(_results_page(rows, folder, seeds))
    print(f"\n{docs / 'results.md'}")
    return 0


def _fmt(value, digits: int = 2) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


# Issue 3's targets for the default law at full size, as checks on a run's final metrics.
_TARGETS = (
    ("within ±5% ≥ 95%", lambda m: m["within5"] >= 0.95),
    ("coordination ≥ 5.0", lambda m: m["coordination_mean"] >= 5.0),
    ("no holes", lambda m: m["holes"] == 0),
    ("one component", lambda m: m["components"] == 1),
    ("no contacts", lambda m: m.get("contacts", 0) == 0),
    ("min distance ≥ 0.8 d_u", lambda m: m["min_distance"] >= 0.8),
    ("wall row 0.866 ± 0.05", lambda m: m["wall_row_mean"] is not None
     and abs(m["wall_row_mean"] - 0.866) <= 0.05),
)


def _stop_rule_text(world: dict) -> str:
    """The world's converged stop, in words, from its parameters (``world.yaml``'s)."""
    holes = world["converged_holes"]
    hole_text = ("" if holes < 0 else " with no hole" if holes == 0
                 else f" with at most {holes} holes")
    return (f"converged (within d_u ± 5% ≥ {world['converged_share']:.0%}{hole_text}, and "
            f"{world['still_share']:.0%} of the robots moving less than "
            f"{world['still_distance']:g} d_u between metric updates, every "
            f"{world['metrics_every']} steps; both for {world['settle_time']:g} s: "
            "`ros2_ws/params/world.yaml`)")


def _seed_list(seeds: list[int]) -> str:
    """1, 2, 3, 5 as '1–3, 5'."""
    parts, ordered = [], sorted(set(seeds))
    start = previous = ordered[0]
    for seed in ordered[1:] + [None]:
        if seed is not None and seed == previous + 1:
            previous = seed
            continue
        parts.append(f"{start}" if start == previous else f"{start}–{previous}")
        if seed is not None:
            start = previous = seed
    return ", ".join(parts)


def spread_groups(seeds: list[dict]) -> dict[tuple[str, str], list[dict]]:
    """Headless seed results (``spread.run_seed``'s) by scenario and law, the law named with
    its variant if the run has one ("lattice uu"), in the order first met."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for result in seeds:
        law = " ".join(filter(None, (result["law"], result.get("variant", ""))))
        groups.setdefault((result["scenario"], law), []).append(result)
    return groups


def spread_table(groups: dict[tuple[str, str], list[dict]]) -> list[str]:
    """Markdown lines: per scenario and law, how many runs meet each target of issue 3 and
    all of them; then each seed's within ±5% and holes at the end."""
    lines = [
        "| scenario | law | runs | within ±5%: mean (min–max) | stopped converged | "
        + " | ".join(name for name, _ in _TARGETS) + " | every target |",
        "|---|---|---|---|---|" + "---|" * len(_TARGETS) + "---|"]
    for (scenario, law), group in groups.items():
        metrics = [result["metrics"] for result in group]
        within = [m["within5"] for m in metrics]
        converged = sum(result["finish_reason"] == "converged" for result in group)
        every = sum(all(check(m) for _, check in _TARGETS) for m in metrics)
        lines.append(
            f"| {scenario} | {law} | {len(group)} | {sum(within) / len(within):.2f} "
            f"({min(within):.2f}–{max(within):.2f}) | {converged} | " + " | ".join(
                str(sum(bool(check(m)) for m in metrics)) for _, check in _TARGETS)
            + f" | {every} |")
    lines += ["", "Each seed: within ±5% / holes at the end, and the sim time if it stopped "
              "converged:", ""]
    for (scenario, law), group in groups.items():
        lines.append(f"* {scenario}, {law}: " + ", ".join(
            f"seed {r['seed']} {r['metrics']['within5']:.2f} / {r['metrics']['holes']}"
            + (f" (converged at {r['time']:.0f} s)" if r["finish_reason"] == "converged" else "")
            for r in group))
    return lines


def _spread_section(rows: list[tuple[str, str, dict]], seeds: list[dict]) -> list[str]:
    """The page's section on the headless seeds: per scenario and law, how many runs meet
    each target, and each seed's within ±5% and holes; and whether the scenario's own seed
    gave the ROS run's figures."""
    groups = spread_groups(seeds)
    seed_numbers = sorted({result["seed"] for result in seeds})
    lines = [
        "", "## Across seeds", "",
        "A swarm of 100 robots is chaotic (a change of 1e-13 in one robot's target sends a run "
        "elsewhere), so one run says little about a law. The same scenarios from seeds "
        f"{_seed_list(seed_numbers)}, each run headless: the world and robot code of the runs "
        "above without ROS, the same to the bit (`tests/integration/test_packed.py`), stopped by "
        "the same rule at the same time limit (`scripts/swarm_cli/spread.py`). Runs meeting each "
        "target of issue 3, of the runs made:", ""]
    lines += spread_table(groups)
    checks = []
    for scenario, law, summary in rows:
        own = load_scenario(resolve_scenario(scenario)).seed
        match = [r for r in groups.get((scenario, law), []) if r["seed"] == own]
        if match:
            ros, alone = summary["metrics"], match[0]["metrics"]
            same = all(ros[key] == alone[key] for key in ("within5", "holes", "min_distance")) \
                and abs(ros["time"] - alone["time"]) < 1e-6
            checks.append(f"{scenario} {law} seed {own}: "
                          + ("the same figures as the run above" if same else
                             f"**not the run above** (within ±5% {alone['within5']:.2f}, "
                             f"holes {alone['holes']}, t = {alone['time']:.0f} s)"))
    if checks:
        lines += ["", "The scenarios' own seeds, headless: " + "; ".join(checks) + "."]
    return lines


def _results_page(rows: list[tuple[str, str, dict]], folder: Path,
                  seeds: list[dict] | None = None) -> str:
    lines = [
        "# Results: the paper's law and the default law on the paper's scenarios",
        "",
        "Written by `scripts/swarm results` (do not edit by hand); the runs are in "
        f"`{folder.relative_to(REPO) if folder.is_relative_to(REPO) else folder}`.",
        "Separate robot processes, lockstep, 10% range noise (σ = 10% of the range, bearing σ = "
        "0.02 rad), Kalman filter on, the scenario's seed for both laws. Each run stops once "
        f"{_stop_rule_text(world_defaults())} or at its time limit.",
        "",
        "| scenario | law | robots | time s | within ±5% | within ±1% | nearest / d_u | "
        "coordination | holes | components | contacts | min distance end / run | wall row / d_u "
        "| wall row ±0.05 | steps/s | wall s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scenario, law, summary in rows:
        m = summary["metrics"]
        world = summary.get("world", {})
        lines.append(
            f"| {scenario} | {law} | {m['robots']} | {_fmt(m['time'], 0)} | "
            f"{_fmt(m['within5'])} | {_fmt(m['within1'])} | {_fmt(m['nn_mean'], 3)} ± "
            f"{_fmt(m['nn_std'], 3)} | {_fmt(m['coordination_mean'])} | {m['holes']} | "
            f"{m['components']} | {m.get('contacts', 0)} | {_fmt(m['min_distance'])} / "
            f"{_fmt(m['min_distance_run'])} | {_fmt(m['wall_row_mean'], 3)} | "
            f"{_fmt(m['wall_row_share_ok'])} | {world.get('steps_per_second', '—')} | "
            f"{_fmt(summary.get('wall_time'), 0)} |")
    lines += ["", "## Against the targets of the default law", "",
              "Each target of issue 3, checked on each run (✓ met, ✗ not met):", "",
              "| scenario | law | " + " | ".join(name for name, _ in _TARGETS) + " |",
              "|---|---|" + "---|" * len(_TARGETS)]
    for scenario, law, summary in rows:
        m = summary["metrics"]
        lines.append(f"| {scenario} | {law} | " + " | ".join(
            "✓" if check(m) else "✗" for _, check in _TARGETS) + " |")
    lines += ["", "Coordination histograms (robots with 0, 1, ... 8+ neighbours within 1.15 d_u):",
              ""]
    for scenario, law, summary in rows:
        lines.append(f"* {scenario}, {law}: {summary['metrics']['coordination_histogram']}")
    if seeds:
        lines += _spread_section(rows, seeds)
    lines += ["", "## Final configurations", ""]
    for scenario, law, _ in rows:
        lines.append(f"### {scenario}, {law} law\n\n"
                     f"![{scenario} {law}](img/{scenario}-{law}.png)\n")
    return "\n".join(lines) + "\n"
