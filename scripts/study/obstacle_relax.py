"""What the obstacle scenario's targets allow: relaxed configurations of 100 robots.

    .venv/bin/python scripts/study/obstacle_relax.py --starts carved ring --seeds 1-4 --fill 1
    .venv/bin/python scripts/study/obstacle_relax.py --from /tmp/law_s1.npy --seeds 1

No robot law here, as in ``curved_relax.py``: robots are moved downhill on an energy and the
metrics of ``docs/results.md`` are taken of the result. The energy is that script's (Morse
bonds lowest at d_u, a spring holding every robot nearer a border than the metric's wall row
at sqrt(3)/2 d_u from it, a stiff push below 0.5 d_u, a weak pull into the bowl), with the
disc of ``obstacle.yaml`` a border like the bowl's arc. Starts:

* ``carved``: rows along the bowl's arc (``curved_relax.py``'s start), cut to the points at
  least ``--clearance`` d_u from the disc, the 100 nearest the bowl's bottom; their offset
  along the rows is the seed's.
* ``ring``: 12 robots round the disc at sqrt(3)/2 d_u from it (a chord of 0.97 d_u), then the
  rows' points at least 0.8 d_u from the ring and 1.3 d_u from the disc.
* ``--from FILE``: poses (n, 2+) saved by ``study_headless.py --save``.

Each start is jittered by 0.05 d_u, annealed (15 000 gradient steps with a fading kick) and
relaxed; ``--fill`` then moves the robot farthest from the bowl into the largest hole and
relaxes again, up to four times per try.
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

import curved_relax  # noqa: E402
from study_headless import parse_seeds  # noqa: E402

from swarm_world.core.scenario import load_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "ros2_ws" / "scenarios" / "obstacle.yaml"
_FREE = yaml.safe_load(SCENARIO.read_text())["free_space"]
_ARC = _FREE["exterior"][0]["arc"]
BOWL_RADIUS, BOWL_CENTRE = float(_ARC["radius"]), np.array(_ARC["center"], dtype=float)
_DISC = _FREE["obstacles"][0]["circle"]
DISC_RADIUS, DISC_CENTRE = float(_DISC["radius"]), np.array(_DISC["center"], dtype=float)
ROW = math.sqrt(3.0) / 2.0  # first-row clearance, d_u (d_u = 1 m here)


def clearances(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Clearance (metres) of each point to the bowl and to the disc, and the unit directions
    (n, 2) away from each (into free space)."""
    to_bowl = xy - BOWL_CENTRE
    bowl_r = np.hypot(*to_bowl.T)
    to_disc = xy - DISC_CENTRE
    disc_r = np.maximum(np.hypot(*to_disc.T), 1e-9)
    return (BOWL_RADIUS - bowl_r, disc_r - DISC_RADIUS, -to_bowl / bowl_r[:, None],
            to_disc / disc_r[:, None])


def gradient(xy: np.ndarray, gravity: float = 0.02) -> np.ndarray:
    """The energy's gradient (n, 2) at ``xy`` (see the module docstring)."""
    grad = curved_relax.bond_gradient(xy)
    bowl, disc, away_bowl, away_disc = clearances(xy)
    grad += away_bowl * curved_relax.wall_push(bowl)[:, None]
    grad += away_disc * curved_relax.wall_push(disc)[:, None]
    grad += gravity * away_bowl
    return grad


def relax(xy: np.ndarray, steps: int, kick: float = 0.0,
          rng: np.random.Generator | None = None) -> np.ndarray:
    """``curved_relax.relax`` on this scenario's energy."""
    return curved_relax.relax(xy, steps, kick, rng, energy_gradient=gradient)


def arc_rows(shift: float, rows: int = 9, per_row: int = 41) -> np.ndarray:
    """Rows along the bowl's arc, as ``curved_relax.py`` starts: row k at clearance
    (k + 1) sqrt(3)/2, robots a chord of 1 m apart, alternate rows offset by half a chord,
    all shifted ``shift`` chords along the rows."""
    points = []
    for k in range(rows):
        radius = BOWL_RADIUS - ROW * (k + 1)
        step = 2.0 * math.asin(0.5 / radius)
        for n in np.arange(per_row) - (per_row - 1) / 2.0 + 0.5 * (k % 2) + shift:
            angle = n * step
            points.append(BOWL_CENTRE + radius * np.array([math.sin(angle), -math.cos(angle)]))
    return np.array(points)


def carved(count: int, shift: float, clearance: float) -> np.ndarray:
    """The ``count`` points of :func:`arc_rows` nearest the bowl's bottom that are at least
    ``clearance`` d_u from the disc."""
    sites = arc_rows(shift)
    sites = sites[clearances(sites)[1] >= clearance]
    return sites[np.argsort(np.hypot(*sites.T))[:count]]


def ring_start(count: int, shift: float) -> np.ndarray:
    """12 robots round the disc at sqrt(3)/2 d_u from it, then the points of
    :func:`arc_rows` at least 0.8 d_u from them and 1.3 d_u from the disc."""
    angles = np.arange(12) * (2.0 * math.pi / 12.0) + shift * math.pi / 6.0
    ring = DISC_CENTRE + (DISC_RADIUS + ROW) * np.column_stack((np.cos(angles), np.sin(angles)))
    sites = arc_rows(shift)
    sites = sites[(clearances(sites)[1] >= 1.3) & (cKDTree(ring).query(sites)[0] > 0.8)]
    return np.vstack((ring, sites[np.argsort(np.hypot(*sites.T))[:count - 12]]))


def fill_holes(xy: np.ndarray, scenario, rng: np.random.Generator) -> np.ndarray:
    """Up to four times: the robot farthest from the bowl into the largest hole, relaxed."""
    return curved_relax.fill_holes(xy, scenario, rng, energy_gradient=gradient,
                                   wall_clearance=lambda points: clearances(points)[0])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", nargs="*", default=["carved", "ring"],
                        choices=["carved", "ring"])
    parser.add_argument("--from", dest="start_file", type=Path,
                        help="saved poses to start from instead")
    parser.add_argument("--clearance", type=float, default=0.5,
                        help="carved start: sites at least this far from the disc, d_u")
    parser.add_argument("--seeds", default="1-4", help="e.g. 1-4 or 2,5")
    parser.add_argument("--fill", type=int, default=0, help="hole-filling tries per result")
    parser.add_argument("--save", type=Path, help="folder for .npy and .png of each result")
    args = parser.parse_args()
    scenario = load_scenario(SCENARIO)
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
    starts = ["file"] if args.start_file else args.starts
    for start_name in starts:
        for seed in parse_seeds(args.seeds):
            rng = np.random.default_rng(seed)
            shift = float(rng.uniform(0.0, 1.0))
            if start_name == "file":
                start = np.load(args.start_file)[:, :2]
            elif start_name == "carved":
                start = carved(scenario.robots, shift, args.clearance)
            else:
                start = ring_start(scenario.robots, shift)
            tag = f"{start_name} s{seed}"
            curved_relax.describe(f"{tag} start", start, scenario)
            results = curved_relax.anneal_and_fill(tag, start, scenario, rng, args.fill,
                                                   relax, fill_holes)
            if args.save:
                curved_relax.save_results(args.save, scenario, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
