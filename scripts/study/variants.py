"""Compare settings of a law over many seeds, as `scripts/swarm results` judges its spread.

    .venv/bin/python scripts/study/variants.py --scenarios flat --seeds 1-15 \
        --variant law --variant uu:lattice.unseen_unknown=true --folder /tmp/variants

Each variant is ``NAME[:PARAM=VALUE,PARAM=VALUE...]`` (``-r``'s settings of
``scripts/study_headless.py``; ``NAME`` alone is the law's defaults, listed as the law itself,
and only one variant may be that). Every scenario, variant
and seed runs headless to the world node's stop (the scenario's time limit, or converged by
``ros2_ws/params/world.yaml``'s rule): ``swarm_cli.spread``, one worker per core, each result
saved in ``--folder`` and reused if the same run is asked again, so a comparison can be widened
seed by seed. Prints, per scenario and variant, how many runs meet each target of issue 3
(the table of `docs/results.md`'s "Across seeds"), and writes it to ``--out`` if given.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm_cli import campaigns, headless, spread  # noqa: E402
from swarm_cli.run import resolve_scenario  # noqa: E402
from swarm_world.core.scenario import load_scenario  # noqa: E402


def parse_variant(text: str) -> tuple[str, tuple[tuple[str, object], ...]]:
    """'uu:lattice.unseen_unknown=true,lattice.migrate_cluster=3' as its name and its
    (parameter, value) pairs, values typed as ``-r`` types them."""
    name, _, settings = text.partition(":")
    if not re.fullmatch(r"\w+", name):
        raise ValueError(f"variant {text!r}: a name first (letters, digits, _), then :settings")
    try:
        items = filter(None, settings.split(","))
        return name, tuple(headless.parse_setting(item) for item in items)
    except ValueError as error:
        raise ValueError(f"variant {text!r}: {error}") from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["flat"])
    parser.add_argument("--seeds", default="1-5", help="e.g. 1-15 or 1,3,7")
    parser.add_argument("--variant", action="append", required=True,
                        help="NAME[:PARAM=VALUE,...]; NAME alone: the defaults")
    parser.add_argument("--law", default="lattice")
    parser.add_argument("--max-time", type=float, default=300.0,
                        help="sim s (default: what `scripts/swarm results` runs to); "
                        "0: each scenario's own limit")
    parser.add_argument("--folder", type=Path, required=True, help="results, one JSON per run")
    parser.add_argument("--out", type=Path, help="also write the table here (markdown)")
    parser.add_argument("--workers", type=int, default=0, help="0: one per core")
    args = parser.parse_args(argv)
    try:
        seeds = spread.parse_seeds(args.seeds)
        variants = [parse_variant(text) for text in args.variant]
    except ValueError as error:
        parser.error(str(error))
    names = [name for name, _ in variants]
    if len(set(names)) < len(names):
        parser.error(f"variant names must differ: {', '.join(names)}")
    if sum(not settings for _, settings in variants) > 1:
        parser.error("at most one variant without settings: they are all the defaults")
    runs = []
    for scenario in args.scenarios:
        limit = args.max_time or load_scenario(resolve_scenario(scenario)).max_time
        for name, settings in variants:
            # The defaults run under the plain file names, shared with a results folder's.
            label = name if settings else ""
            runs += [spread.SeedRun(scenario, args.law, seed, limit, variant=label,
                                    settings=settings) for seed in seeds]
    results = spread.spread(runs, args.folder, workers=args.workers)
    lines = campaigns.spread_table(campaigns.spread_groups(results))
    print("\n".join(lines))
    if args.out:
        args.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
