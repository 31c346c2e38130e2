"""The spread behind a results row: one scenario and law from several seeds, headless.

A swarm of 100 robots is chaotic: a change of 1e-13 in one target sends a run elsewhere, and the
same law ends at 0.61 or 0.99 within d_u +- 5% on two seeds of one scenario. One ROS run per
scenario says little about a law; several seeds say how often it gets there.

Each seed runs headless (``swarm_cli.headless``: the world and the robot cores of the ROS run,
without ROS; ``tests/integration/test_packed.py`` checks that it is the ROS run to the
bit) and stops as the world node stops, at the scenario's time limit or once converged by
the world's own rule (``swarm_world.core.stopping``, with ``ros2_ws/params/world.yaml``'s
settings), checked and updated in the world node's order. Seeds run in worker processes, one per
core; each result is written to its own JSON file as soon as it is in, and a file already there
is kept, so an interrupted campaign loses only the seeds that were running.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
from dataclasses import dataclass
from pathlib import Path

from swarm_cli import headless
from swarm_cli.run import resolve_scenario, world_defaults
from swarm_world.core.scenario import load_scenario
from swarm_world.core.stopping import ConvergenceClock, StopRule, finish_reason


@dataclass(frozen=True)
class SeedRun:
    """One headless run of a spread: a scenario (name or path), a law and a seed; optionally a
    variant of the robots' parameters (``settings``: ("lattice.unseen_unknown", True) pairs,
    as ``-r`` takes them, named by ``variant``)."""

    scenario: str
    law: str
    seed: int
    max_time: float  # sim s
    robots: int = 0  # 0: the scenario's count
    variant: str = ""
    settings: tuple[tuple[str, object], ...] = ()

    @property
    def file_name(self) -> str:
        size = f"-n{self.robots}" if self.robots else ""
        variant = f"-{self.variant}" if self.variant else ""
        return f"{Path(self.scenario).stem}-{self.law}{variant}{size}-s{self.seed}.json"

    def robot_overrides(self) -> dict:
        """The robots' parameters this run sets: the law, and ``settings``."""
        return {"law": self.law, **headless.nested_overrides(self.settings)}

    @property
    def saved_settings(self) -> list[list]:
        """``settings`` as its JSON file holds them."""
        return [list(pair) for pair in self.settings]


def run_seed(run: SeedRun, world: dict | None = None) -> dict:
    """Run ``run`` headless to its stop; its final metrics (the world's, as ``summary.json``
    has them), the sim time and step, and why it stopped (``stopping.finish_reason``)."""
    world = world if world is not None else world_defaults()
    scenario = load_scenario(resolve_scenario(run.scenario)).with_overrides(
        seed=run.seed, max_time=run.max_time, **({"robots": run.robots} if run.robots else {}))
    state = headless.start(scenario, run.robot_overrides())
    clock = ConvergenceClock(StopRule.from_world(world, scenario.spacing))
    every = int(world["metrics_every"])

    def update() -> None:
        values = state.world.metrics()
        clock.update(state.time, values["within5"], values["holes"], state.poses[:, :2])

    update()  # the world's first metrics update is at step 0
    while True:
        state.advance()
        reason = finish_reason(clock, state.time, scenario.max_time, len(state.world.names),
                               world["stop_when_converged"])
        if reason:
            break
        if state.step % every == 0:
            update()
    return {"scenario": run.scenario, "law": run.law, "seed": run.seed,
            "max_time": run.max_time, "robots": run.robots, "variant": run.variant,
            "settings": run.saved_settings,
            "step": state.step, "time": state.time, "finish_reason": reason,
            "metrics": state.metrics()}


def _ignore_interrupt() -> None:
    # Ctrl-C reaches the whole process group: the parent alone handles it and ends the
    # workers, so that no worker prints a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_and_save(task: tuple[SeedRun, Path]) -> dict:
    run, path = task
    result = run_seed(run)
    temporary = path.with_suffix(".part")
    temporary.write_text(json.dumps(result, indent=1, default=float))
    temporary.replace(path)  # whole or absent: a file there is a finished seed
    return result


def spread(runs: list[SeedRun], folder: Path, workers: int = 0,
           progress: bool = True) -> list[dict]:
    """Every run of ``runs``, in that order, each from ``folder/<file_name>`` if it is there
    (and was run to the same time limit and settings), else run (``workers`` processes at
    once; 0: one per core) and saved there."""
    folder.mkdir(parents=True, exist_ok=True)
    results: dict[SeedRun, dict] = {}
    todo = []
    for run in runs:
        path = folder / run.file_name
        saved = json.loads(path.read_text()) if path.exists() else None
        if (saved is not None and saved.get("max_time") == run.max_time
                and saved.get("settings", []) == run.saved_settings):
            results[run] = saved
        else:
            todo.append((run, path))
    if todo:
        count = min(len(todo), workers or os.cpu_count() or 1)
        if progress:
            print(f"spread: {len(todo)} headless runs, {count} at a time, into {folder}",
                  flush=True)
        pool = multiprocessing.get_context("fork").Pool(count, initializer=_ignore_interrupt)
        try:
            for (run, _), result in zip(todo, pool.imap(_run_and_save, todo)):
                results[run] = result
                if progress:
                    m = result["metrics"]
                    print(f"  {run.file_name}: t = {result['time']:.0f} s "
                          f"({result['finish_reason']}), within ±5% {m['within5']:.2f}, "
                          f"holes {m['holes']}", flush=True)
            pool.close()
        except KeyboardInterrupt:
            pool.terminate()
            raise SystemExit(f"swarm: stopped; the finished seeds are in {folder}") from None
        finally:
            pool.join()
    return [results[run] for run in runs]


def parse_seeds(text: str) -> list[int]:
    """'1-5' or '1,3,7' (or both, '1-3,7') as a list of seeds; '' as none."""
    seeds: list[int] = []
    for part in filter(None, text.split(",")):
        low, _, high = part.partition("-")
        try:
            first, last = int(low), int(high or low)
        except ValueError:
            raise ValueError(f"seeds are like 1-5 or 1,3,7, not {text!r}") from None
        if last < first:
            raise ValueError(f"seeds {part!r}: the range runs backwards")
        seeds.extend(range(first, last + 1))
    return seeds
