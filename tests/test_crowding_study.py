"""scripts/study/crowding.py: the pairs of robots nearer than a distance."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts" / "study"))

from crowding import close_pairs  # noqa: E402


def test_every_pair_nearer_than_the_distance_and_no_other() -> None:
    rng = np.random.default_rng(7)
    xy = rng.uniform(0.0, 6.0, size=(60, 2))
    found = close_pairs(xy, 0.7)
    gaps = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    expected = [(i, j) for i in range(60) for j in range(i + 1, 60) if gaps[i, j] < 0.7]
    assert expected and [(a, b) for a, b, _ in found] == expected
    np.testing.assert_allclose([g for _, _, g in found], [gaps[i, j] for i, j in expected])


def test_a_lattice_a_bond_apart_has_no_close_pair_until_a_robot_squeezes_in() -> None:
    row = np.column_stack((np.arange(5.0), np.zeros(5)))
    assert close_pairs(row, 0.7) == []
    squeezed = np.vstack((row, [[2.5, 0.0]]))  # between robots 2 and 3
    assert [(a, b) for a, b, _ in close_pairs(squeezed, 0.7)] == [(2, 5), (3, 5)]
    assert all(abs(gap - 0.5) < 1e-12 for _, _, gap in close_pairs(squeezed, 0.7))
