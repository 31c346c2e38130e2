"""What the curved scenario's targets allow: relaxed configurations of 120 robots in the bowl.

    .venv/bin/python scripts/study/curved_relax.py --layouts A B C --seeds 2-6 --fill 1

No robot law here: the robots' positions are moved downhill on an energy, with the metrics of
``swarm_world.core.metrics`` (the ones ``docs/results.md`` reports) taken of the result. A
search for what a law could aim at, not a law:

* **Start**: rows of robots that follow the arc of the bowl (radius 14 m), the first at
  sqrt(3)/2 d_u from it and each next one sqrt(3)/2 d_u further in, robots along each row a
  chord of d_u apart; a layout is the number of robots in each row (120 in all), a seed the
  jitter (0.05 d_u) added before relaxing.
* **Energy**: a Morse bond (1 - exp(-3 (r - d_u)))^2 between every two robots closer than
  1.6 d_u (lowest at d_u); a spring (c - sqrt(3)/2 d_u)^2 on every robot whose clearance c to
  the wall is below 1.3 d_u (the metric's wall row); a stiff push away from the wall below
  0.5 d_u; a weak pull toward the wall (0.02 per d_u, a gravity that keeps the swarm in the
  bowl). Gradient steps of 0.006, 15 000 of them with a random kick (0.015 d_u, fading to 0),
  then 8 000 without.
* **Fill** (``--fill N``): N tries, each up to four times moving the robot farthest from the
  wall into the largest hole (``metrics.find_holes``) and relaxing again (6 000 steps with a
  0.01 d_u kick, then 4 000).

Prints the metrics of every configuration; ``--save DIR`` keeps each as ``.npy`` (x, y in
metres) and a picture.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from study_headless import parse_seeds  # noqa: E402

from swarm_world.core import metrics  # noqa: E402
from swarm_world.core.scenario import load_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "ros2_ws" / "scenarios" / "curved.yaml"
# The bowl: the arc that opens curved.yaml's exterior, metres.
_ARC = yaml.safe_load(SCENARIO.read_text())["free_space"]["exterior"][0]["arc"]
RADIUS, CENTRE = float(_ARC["radius"]), np.array(_ARC["center"], dtype=float)
ROW = math.sqrt(3.0) / 2.0  # first-row clearance and row spacing, d_u (d_u = 1 m here)
LAYOUTS = {"A": [21, 19, 18, 17, 16, 15, 14], "B": [19, 18, 18, 17, 17, 16, 15],
           "C": [23, 21, 19, 17, 15, 13, 12]}


def clearance(xy: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 2) inside the bowl to its arc, metres."""
    return RADIUS - np.hypot(*(xy - CENTRE).T)


def arc_rows(counts: list[int]) -> np.ndarray:
    """Rows along the arc: row k at clearance (k + 1) sqrt(3)/2, robots a chord of 1 m apart,
    centred on the bowl's bottom."""
    points = []
    for k, count in enumerate(counts):
        radius = RADIUS - ROW * (k + 1)
        step = 2.0 * math.asin(0.5 / radius)
        for angle in (np.arange(count) - (count - 1) / 2.0) * step:
            points.append(CENTRE + radius * np.array([math.sin(angle), -math.cos(angle)]))
    return np.array(points)


def bond_gradient(xy: np.ndarray, stiffness: float = 3.0, reach: float = 1.6) -> np.ndarray:
    """Gradient (n, 2) of the Morse bonds between every two robots closer than ``reach``."""
    pairs = cKDTree(xy).query_pairs(reach, output_type="ndarray")
    delta = xy[pairs[:, 1]] - xy[pairs[:, 0]]
    length = np.hypot(*delta.T)
    decay = np.exp(-stiffness * (length - 1.0))
    force = (2.0 * stiffness * decay * (1.0 - decay))[:, None] * delta / length[:, None]
    grad = np.zeros_like(xy)
    np.add.at(grad, pairs[:, 0], -force)
    np.add.at(grad, pairs[:, 1], force)
    return grad


def wall_push(c: np.ndarray) -> np.ndarray:
    """Gradient (n,) of the wall terms along the clearance ``c`` (metres): the wall-row spring
    to sqrt(3)/2 d_u and the stiff push below 0.5 d_u."""
    return (np.where(c < metrics.WALL_ROW_DISTANCE, 2.0 * (c - ROW), 0.0)
            + np.where(c < 0.5, 10.0 * (c - 0.5), 0.0))


def gradient(xy: np.ndarray, gravity: float = 0.02) -> np.ndarray:
    """The energy's gradient (n, 2) at ``xy`` (see the module docstring)."""
    grad = bond_gradient(xy)
    outward = (xy - CENTRE) / np.hypot(*(xy - CENTRE).T)[:, None]  # toward the wall
    grad += -outward * wall_push(clearance(xy))[:, None]
    grad += gravity * -outward
    return grad


def relax(xy: np.ndarray, steps: int, kick: float = 0.0,
          rng: np.random.Generator | None = None, rate: float = 0.006,
          energy_gradient=gradient) -> np.ndarray:
    """``steps`` gradient steps on ``energy_gradient`` (a function of the (n, 2) positions;
    the bowl's energy unless another is given), with a random kick of ``kick`` m fading to 0
    if given."""
    xy = xy.copy()
    for step in range(steps):
        xy -= rate * energy_gradient(xy)
        if kick:
            xy += rng.normal(0.0, kick * (1.0 - step / steps), xy.shape)
    return xy


def fill_holes(xy: np.ndarray, scenario, rng: np.random.Generator,
               energy_gradient=gradient, wall_clearance=clearance) -> np.ndarray:
    """Up to four times: the robot farthest from the wall (by ``wall_clearance``, metres) into
    the largest hole, relaxed (on ``energy_gradient``, as :func:`relax`)."""
    for _ in range(4):
        holes = metrics.find_holes(xy, scenario.spacing, scenario.free_space)  # largest first
        if not holes:
            break
        xy = xy.copy()
        xy[int(np.argmax(wall_clearance(xy)))] = (np.asarray(holes[0].centre)
                                                  + rng.normal(0.0, 0.1, 2))
        xy = relax(relax(xy, 6000, 0.01, rng, energy_gradient=energy_gradient), 4000,
                   energy_gradient=energy_gradient)
    return xy


def describe(tag: str, xy: np.ndarray, scenario) -> dict:
    m = metrics.compute_metrics(xy, scenario.spacing, scenario.sensing.radius,
                                scenario.free_space, scenario.body.radius)
    print(f"{tag}: within5={m['within5']:.3f} coordination={m['coordination_mean']:.2f} "
          f"holes={m['holes']} components={m['components']} min={m['min_distance']:.2f} "
          f"wall_row={m['wall_row_mean']:.3f} (ok {m['wall_row_share_ok']:.2f}) "
          f"outside={m['outside_free_space']}", flush=True)
    return m


def anneal_and_fill(tag: str, start: np.ndarray, scenario, rng: np.random.Generator,
                    fills: int, relaxer=relax, filler=fill_holes) -> dict[str, np.ndarray]:
    """Jitter ``start`` by 0.05 d_u, anneal and relax it, then ``fills`` hole-filling tries,
    describing each result; {tag: positions} of all of them. ``relaxer`` and ``filler``
    stand for :func:`relax` and :func:`fill_holes` on another scenario's energy."""
    xy = relaxer(start + rng.normal(0.0, 0.05, start.shape), 15000, 0.015, rng)
    results = {tag: relaxer(xy, 8000)}
    describe(tag, results[tag], scenario)
    for attempt in range(fills):
        filled = f"{tag} filled {attempt}"
        results[filled] = filler(results[tag], scenario, np.random.default_rng(100 + attempt))
        describe(filled, results[filled], scenario)
    return results


def save_results(folder: Path, scenario, results: dict[str, np.ndarray]) -> None:
    """Each result as ``<tag>.npy`` (x, y in metres) and a picture, in ``folder``."""
    from swarm_cli import analysis

    for tag, points in results.items():
        name = tag.replace(" ", "_")
        np.save(folder / f"{name}.npy", points)
        analysis.plot_configuration(folder / f"{name}.png", scenario, points, tag)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layouts", nargs="+", default=list(LAYOUTS), choices=list(LAYOUTS))
    parser.add_argument("--seeds", default="2-6", help="e.g. 2-6 or 2,5")
    parser.add_argument("--fill", type=int, default=0, help="hole-filling tries per result")
    parser.add_argument("--save", type=Path, help="folder for .npy and .png of each result")
    args = parser.parse_args()
    scenario = load_scenario(SCENARIO)
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
    for layout in args.layouts:
        start = arc_rows(LAYOUTS[layout])
        for seed in parse_seeds(args.seeds):
            results = anneal_and_fill(f"{layout} s{seed}", start, scenario,
                                      np.random.default_rng(seed), args.fill)
            if args.save:
                save_results(args.save, scenario, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
