"""Headless seeds behind a results row: the world's stop, saved and reused results, the page."""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarm_cli import campaigns, headless, spread
from swarm_cli.run import resolve_scenario, world_defaults
from swarm_world.core.scenario import load_scenario


def small(seed: int = 4, max_time: float = 3.0) -> spread.SeedRun:
    return spread.SeedRun("flat", "lattice", seed, max_time, robots=12)


def test_a_seed_runs_to_the_time_limit_as_the_plain_headless_run() -> None:
    result = spread.run_seed(small())
    assert result["finish_reason"] == "max_time"
    assert result["step"] == 30 and result["time"] == pytest.approx(3.0)
    scenario = load_scenario(resolve_scenario("flat")).with_overrides(seed=4, robots=12)
    plain = headless.run(scenario, 30).metrics()
    assert result["metrics"] == plain


def test_a_seed_stops_when_the_worlds_rule_says_converged() -> None:
    # Everything counts as converged and still: the clock's still test needs two updates (steps
    # 0 and 10), and then the settle time (1 s, 10 steps) must pass, checked before the update
    # of step 20 as the world node checks it.
    world = {**world_defaults(), "converged_share": 0.0, "converged_holes": -1,
             "still_share": 0.0, "settle_time": 1.0, "metrics_every": 10}
    result = spread.run_seed(small(max_time=30.0), world)
    assert result["finish_reason"] == "converged"
    assert result["step"] == 20
    never = spread.run_seed(small(max_time=3.0), {**world, "stop_when_converged": False})
    assert never["finish_reason"] == "max_time"


def test_seeds_are_saved_and_reused(tmp_path) -> None:
    runs = [small(seed=1, max_time=1.0), small(seed=2, max_time=1.0)]
    first = spread.spread(runs, tmp_path, workers=2, progress=False)
    assert [r["seed"] for r in first] == [1, 2]
    assert first[0]["metrics"] != first[1]["metrics"]
    saved = tmp_path / runs[0].file_name
    assert json.loads(saved.read_text())["metrics"]["within5"] == first[0]["metrics"]["within5"]
    # A file already there is a finished seed: it is read, not run again.
    edited = {**first[0], "metrics": {**first[0]["metrics"], "within5": 0.123}}
    saved.write_text(json.dumps(edited))
    again = spread.spread(runs, tmp_path, workers=2, progress=False)
    assert again[0]["metrics"]["within5"] == 0.123
    assert again[1]["metrics"]["within5"] == first[1]["metrics"]["within5"]
    assert not list(tmp_path.glob("*.part"))
    # ... unless it was run to another time limit.
    longer = spread.spread([small(seed=1, max_time=2.0)], tmp_path, progress=False)
    assert longer[0]["step"] == 20 and longer[0]["metrics"]["within5"] != 0.123


@pytest.mark.parametrize("text, seeds", [("1-5", [1, 2, 3, 4, 5]), ("1,3,7", [1, 3, 7]),
                                         ("1-3,7", [1, 2, 3, 7]), ("", []), ("4", [4])])
def test_seed_lists(text: str, seeds: list[int]) -> None:
    assert spread.parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["5-3", "a", "1-b"])
def test_bad_seed_lists_are_refused(text: str) -> None:
    with pytest.raises(ValueError, match="seeds"):
        spread.parse_seeds(text)


def metrics(within5: float, holes: int, **changes) -> dict:
    values = {"within5": within5, "holes": holes, "coordination_mean": 5.1, "components": 1,
              "contacts": 0, "min_distance": 0.9, "wall_row_mean": 0.87, "time": 300.0}
    values.update(changes)
    return values


def seed_result(seed: int, within5: float, holes: int, reason: str = "max_time",
                **changes) -> dict:
    return {"scenario": "flat", "law": "lattice", "seed": seed, "finish_reason": reason,
            "time": 300.0 if reason == "max_time" else 120.0,
            "metrics": metrics(within5, holes, **changes)}


def test_the_page_counts_the_seeds_that_meet_each_target() -> None:
    seeds = [seed_result(1, 0.93, 1), seed_result(2, 0.99, 0, "converged"),
             seed_result(3, 0.97, 0, min_distance=0.5)]
    own = load_scenario(resolve_scenario("flat")).seed
    assert own == 1  # the row below is the ROS run of flat's own seed
    rows = [("flat", "lattice", {"metrics": metrics(0.93, 1)})]
    lines = campaigns._spread_section(rows, seeds)
    row = next(line for line in lines if line.startswith("| flat | lattice |"))
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    assert cells[2] == "3"
    assert cells[3] == f"{np.mean([0.93, 0.99, 0.97]):.2f} (0.93–0.99)"
    assert cells[4] == "1"  # stopped converged
    targets = dict(zip([name for name, _ in campaigns._TARGETS], cells[5:-1]))
    assert targets["within ±5% ≥ 95%"] == "2"
    assert targets["no holes"] == "2"
    assert targets["min distance ≥ 0.8 d_u"] == "2"
    assert cells[-1] == "1"  # only seed 2 meets them all
    text = "\n".join(lines)
    assert "seeds 1–3" in text
    assert "seed 2 0.99 / 0 (converged at 120 s)" in text
    assert "flat lattice seed 1: the same figures as the run above" in text
    # A headless seed that does not give the ROS run's figures is said so.
    rows = [("flat", "lattice", {"metrics": metrics(0.95, 0)})]
    assert "**not the run above**" in "\n".join(campaigns._spread_section(rows, seeds))


def test_seed_lists_are_written_as_ranges() -> None:
    assert campaigns._seed_list([1, 2, 3, 5, 7, 8]) == "1–3, 5, 7–8"
    assert campaigns._seed_list([4]) == "4"


def test_a_variant_sets_the_robots_parameters_and_is_saved_apart(tmp_path) -> None:
    # Growth off changes what every robot does from step 1: the run must differ from the
    # defaults', under its own file name, and a saved run with other settings is not reused.
    plain = small(seed=1, max_time=1.0)
    rigid = spread.SeedRun("flat", "lattice", 1, 1.0, robots=12, variant="rigid",
                           settings=(("lattice.growth", False),))
    assert rigid.robot_overrides() == {"law": "lattice", "lattice": {"growth": False}}
    assert rigid.file_name == "flat-lattice-rigid-n12-s1.json" != plain.file_name
    results = spread.spread([plain, rigid], tmp_path, workers=2, progress=False)
    assert results[0]["metrics"] != results[1]["metrics"]
    assert results[1]["variant"] == "rigid"
    scenario = load_scenario(resolve_scenario("flat")).with_overrides(seed=1, robots=12)
    alone = headless.run(scenario, 10, {"law": "lattice", "lattice": {"growth": False}})
    assert results[1]["metrics"] == alone.metrics()
    other = spread.SeedRun("flat", "lattice", 1, 1.0, robots=12, variant="rigid",
                           settings=(("lattice.growth", True),))
    rerun = spread.spread([other], tmp_path, progress=False)[0]
    assert rerun["settings"] == [["lattice.growth", True]]
    assert rerun["metrics"] == results[0]["metrics"]


def test_variants_are_counted_apart() -> None:
    seeds = [seed_result(1, 0.93, 1), seed_result(1, 0.99, 0) | {"variant": "uu"},
             seed_result(2, 0.97, 0) | {"variant": "uu"}]
    groups = campaigns.spread_groups(seeds)
    assert list(groups) == [("flat", "lattice"), ("flat", "lattice uu")]
    rows = [line for line in campaigns.spread_table(groups) if line.startswith("| flat |")]
    assert [row.split("|")[3].strip() for row in rows] == ["1", "2"]
    assert rows[1].rstrip("| ").endswith("2")  # both uu seeds meet every target
