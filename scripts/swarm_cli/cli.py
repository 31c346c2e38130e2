"""The `scripts/swarm` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm_cli import bagtools, procs


def _run(args: argparse.Namespace) -> int:
    from swarm_cli.run import OptionError, options_from_args, run
    from swarm_world.core.scenario import ScenarioError

    try:
        return run(options_from_args(args))
    except (ScenarioError, OptionError) as error:
        # One line, no traceback, and nothing was started (everything is checked first).
        print(f"swarm run: {error}", file=sys.stderr)
        return 2


def _clean(args: argparse.Namespace) -> int:
    from swarm_cli.run import RUNS

    folders = [Path(p) for p in args.run_dirs] or sorted(p for p in RUNS.glob("*") if p.is_dir()
                                                          and not p.is_symlink())
    from swarm_cli import hosts

    for folder in folders:
        cleaned = procs.clean(folder)
        if cleaned.ended:
            print(f"{folder}: ended {len(cleaned.ended)} leftover process groups: "
                  f"{' '.join(cleaned.ended)}")
        if cleaned.shm_removed:
            print(f"{folder}: removed {len(cleaned.shm_removed)} Fast DDS files from /dev/shm: "
                  f"{' '.join(p.name for p in cleaned.shm_removed)}")
        removed = hosts.clean(folder)
        if removed:
            print(f"{folder}: removed leftover test hosts: {' '.join(removed)}")
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from swarm_cli import analysis

    return analysis.main(args)


def _latest(run_dir: str | None) -> Path:
    from swarm_cli.run import RUNS

    return Path(run_dir) if run_dir else (RUNS / "latest").resolve()


def _kill(args: argparse.Namespace) -> int:
    from swarm_cli import control

    return control.kill(_latest(args.run_dir), args.robots)


def _spawn(args: argparse.Namespace) -> int:
    from swarm_cli import control

    return control.spawn(_latest(args.run_dir), args.count)


def _link(args: argparse.Namespace) -> int:
    from swarm_cli import control

    return control.set_host_link(_latest(args.run_dir), args.host, args.command == "restore")


def _fig9(args: argparse.Namespace) -> int:
    from swarm_cli import campaigns

    return campaigns.figure9(args.scenario, args.robots, args.seed, args.max_time, args.out)


def _results(args: argparse.Namespace) -> int:
    from swarm_cli import campaigns
    from swarm_cli.run import REPO

    return campaigns.results(args.scenarios, args.laws, args.max_time, REPO / "docs",
                             args.reuse, args.spread, args.spread_laws)


def _seeds(text: str) -> list[int]:
    from swarm_cli.spread import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _replay(args: argparse.Namespace) -> int:
    from swarm_cli import replay

    return replay.main(args)


def _topics(args: argparse.Namespace) -> int:
    from swarm_cli import topics

    return topics.main(args)


def _bench(args: argparse.Namespace) -> int:
    from swarm_cli import bench

    return bench.bench(bench.options_from_args(args))


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="scripts/swarm", description=(
        "Run, watch, record and measure a swarm of ROS 2 robot processes that spreads into a "
        "triangle lattice (Lee & Chong)."))
    sub = top.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="start a swarm, run it to convergence, leave a run folder")
    run.add_argument("--scenario", default="flat",
                     help="scenario name in ros2_ws/scenarios or a YAML path (default: flat)")
    run.add_argument("--robots", type=int, help="number of robot processes (default: scenario)")
    run.add_argument("--seed", type=int, help="seed of placement and noise (default: scenario)")
    run.add_argument("--max-time", type=float, help="stop at this sim time, s")
    run.add_argument("--law", choices=["lattice", "paper"], default="lattice",
                     help="interaction law (default: lattice)")
    run.add_argument("--raw", dest="filtered", action="store_false", default=True,
                     help="no Kalman filter: robots use each step's raw readings")
    run.add_argument("--noise", type=float, help="range noise sigma, fraction (default: scenario)")
    run.add_argument("--realtime", dest="lockstep", action="store_false", default=True,
                     help="free-running at real time instead of lockstep")
    run.add_argument("--no-record-detections", dest="record_detections", action="store_false",
                     default=True, help="record only ground truth, commands, clock, events")
    run.add_argument("--no-stop", dest="stop_when_converged", action="store_false",
                     default=True, help="run to --max-time even once converged")
    run.add_argument("--run-dir", type=Path, help="run folder (default: ros2_ws/runs/<time>-...)")
    run.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: random in 1..101)")
    run.add_argument("--discovery-port", type=int, help="discovery server UDP port (default: free)")
    run.add_argument("--step-deadline", type=float, help="lockstep deadline per step, wall s")
    run.add_argument("--max-wall-time", type=float, help="give up after this many wall s")
    run.add_argument("--quiet", action="store_true", help="print only errors")
    run.add_argument("--fail", type=int, help="robots to kill (SIGKILL), interior ones")
    run.add_argument("--fail-at", type=float, help="sim time of the failure (default: converged)")
    run.add_argument("--replace", type=int, help="robots to add after the failure")
    run.add_argument("--replace-at", type=float,
                     help="sim time of the replacement (default: once repaired)")
    run.add_argument("--keep-bodies", action="store_true", default=None,
                     help="failed robots stay as static obstacles others still detect")
    run.add_argument("--hosts", type=int, help="spread the swarm over this many test hosts "
                     "(network namespaces; root only): world on h0, robots on h1..")
    run.add_argument("--cut-host", type=int, help="take this test host's link down mid-run")
    run.add_argument("--cut-at", type=float, help="sim time of the cut, s (default: 0)")
    run.add_argument("--restore-after", type=float,
                     help="bring the link back this many wall s after the cut (default: never)")
    run.add_argument("--robots-per-process", type=int, metavar="K",
                     help="K robot nodes in each robot process, one executor (default: 1)")
    run.add_argument("--params-file", type=Path, metavar="FILE",
                     help="robot parameters over ros2_ws/params/robot.yaml: a ROS 2 params "
                          "file (/**: ros__parameters: ...), e.g. lattice: {front_snap: 0.0}")
    run.add_argument("--robot-kind", choices=["robot", "echo", "timed", "timed-echo"],
                     help=argparse.SUPPRESS)
    run.set_defaults(handler=_run)

    kill = sub.add_parser("kill", help="kill robots of the running swarm (SIGKILL, no warning)")
    kill.add_argument("robots", nargs="+", help="robot names, e.g. robot_3")
    kill.add_argument("--run-dir", help="the run (default: ros2_ws/runs/latest)")
    kill.set_defaults(handler=_kill)

    spawn = sub.add_parser("spawn", help="add robots to the running swarm at its entry region")
    spawn.add_argument("count", type=int, help="how many")
    spawn.add_argument("--run-dir", help="the run (default: ros2_ws/runs/latest)")
    spawn.set_defaults(handler=_spawn)

    for verb, text in (("cut", "take a test host's link down (a run with --hosts)"),
                       ("restore", "bring a cut test host's link back up")):
        link = sub.add_parser(verb, help=text)
        link.add_argument("host", help="the host, h<k> or <k> (robot hosts are 1..K-1)")
        link.add_argument("--run-dir", help="the run (default: ros2_ws/runs/latest)")
        link.set_defaults(handler=_link)

    analyze = sub.add_parser("analyze", help="from a bag: summary.json, metrics over time, "
                                             "final and lattice PNGs, Fig. 9, an animation")
    analyze.add_argument("bag", help="run folder, bag folder or .mcap file")
    analyze.add_argument("--scenario", help="scenario YAML (default: from the run folder)")
    analyze.add_argument("--out", type=Path, help="output folder (default: the run folder)")
    analyze.add_argument("--every", type=int, default=10,
                         help="metrics of every N-th step (default: 10)")
    analyze.add_argument("--frames", type=int, default=120,
                         help="animation frames, evenly spaced over the run (default: 120)")
    analyze.add_argument("--fps", type=int, default=10, help="animation frames per second")
    analyze.add_argument("--no-animation", action="store_true", help="skip the GIF/MP4")
    analyze.add_argument("--quiet", action="store_true", help="print only errors")
    analyze.set_defaults(handler=_analyze)

    clean = sub.add_parser("clean", help="kill processes and remove test hosts a crashed run "
                                          "left behind (pids.json, hosts.json)")
    clean.add_argument("run_dirs", nargs="*", help="run folders (default: all)")
    clean.set_defaults(handler=_clean)
    figure = sub.add_parser("fig9", help="paper Fig. 9: true distance to s1 and s2, three runs "
                                          "(no noise, raw 10%% noise, filtered)")
    figure.add_argument("--scenario", default="curved")
    figure.add_argument("--robots", type=int)
    figure.add_argument("--seed", type=int)
    figure.add_argument("--max-time", type=float, default=150.0, help="sim s per run")
    figure.add_argument("--out", type=Path, help="folder of the three runs and the figure")
    figure.set_defaults(handler=_fig9)

    results = sub.add_parser("results", help="full-size runs of every scenario and law; "
                                             "writes docs/results.md")
    results.add_argument("--scenarios", nargs="+", default=["flat", "curved", "obstacle"])
    results.add_argument("--laws", nargs="+", default=["lattice", "paper"])
    results.add_argument("--max-time", type=float, default=300.0, help="sim s per run")
    results.add_argument("--reuse", type=Path, help="a results folder: keep its finished runs")
    results.add_argument("--spread", type=_seeds, default="1-5", metavar="SEEDS",
                         help="headless runs of each scenario from these seeds, e.g. 1-5 or "
                              "1,3,7 (default 1-5; '' for none)")
    results.add_argument("--spread-laws", nargs="+", default=["lattice"],
                         help="laws of the headless seeds (default: lattice)")
    results.set_defaults(handler=_results)

    bagtools.register(sub)
    from swarm_cli import replay, topics  # their options live with them

    replay.add_parser(sub).set_defaults(handler=_replay)
    topics.add_parser(sub).set_defaults(handler=_topics)
    from swarm_cli.bench import packed_case

    bench = sub.add_parser("bench", help="scale and speed: swarms of processes and their "
                                         "transport floor, packed swarms, the world's tick; "
                                         "writes docs/benchmarks.md and .json")
    bench.add_argument("--robots", type=int, nargs="*", help="N of robot processes "
                       "(default: 10 30 60 120; none: skip)")
    bench.add_argument("--packed", type=packed_case, nargs="*", metavar="N:K",
                       help="packed swarms: N robots, K per process (default: none)")
    bench.add_argument("--max-time", type=float, help="sim s per run (default: 20)")
    bench.add_argument("--scenario", help="scenario (default: flat)")
    bench.add_argument("--world-sizes", type=int, nargs="*",
                       help="robots of the ROS-free world tick (default: 100 1000 10000)")
    bench.add_argument("--world-steps", type=int, help="steps per world size (default: 20)")
    bench.add_argument("--no-floor", action="store_true", default=None,
                       help="skip the echo-robot (transport floor) runs")
    bench.add_argument("--out", type=Path, help="the page (default: docs/benchmarks.md)")
    bench.add_argument("--work", type=Path, help="folder of the runs (default: "
                       "ros2_ws/runs/bench-<time>)")
    bench.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID of every run "
                       "(default: random per run)")
    bench.add_argument("--step-deadline", type=float, help="lockstep deadline per step, wall "
                       "s (default: the run's, 2 s; a packed thousand needs more)")
    bench.set_defaults(handler=_bench)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "bench":
        args.argv = tuple(sys.argv[1:] if argv is None else argv)
    return int(args.handler(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
