"""The robot's fast paths give bit for bit what the plain numpy they replace gives.

The robot step was made cheaper (issue 6) under one rule: for a fixed seed the trajectories do
not change. These check the replacements that redo numpy's arithmetic by hand, on many random
inputs, with exact equality; ``scripts/study_headless.py --save`` runs compared with
``np.array_equal`` check the whole step.
"""

from __future__ import annotations

import math

import numpy as np

from swarm_robot.core import lattice_law as law_module
from swarm_robot.core.planar import apex, apex_xy, apexes, rotation


def test_the_2x2_inverse_is_numpys_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    for theta, spacing in zip(rng.uniform(-math.pi, math.pi, 20000),
                              np.where(rng.uniform(size=20000) < 0.5, 1.0,
                                       rng.uniform(0.2, 5.0, 20000))):
        a1 = spacing * np.array([math.cos(theta), math.sin(theta)])
        basis = np.column_stack((a1, rotation(math.pi / 3.0) @ a1))  # as fit_lattice builds it
        assert np.array_equal(law_module._inverse_2x2(basis), np.linalg.inv(basis))
    for matrix in rng.normal(size=(5000, 2, 2)):
        assert np.array_equal(law_module._inverse_2x2(matrix), np.linalg.inv(matrix))


def test_both_circular_means_at_once_are_the_two_separate_ones() -> None:
    rng = np.random.default_rng(12)
    for count in list(range(1, 40)) * 50:
        values = rng.normal(size=(count + 1, 2))[1:] @ rng.normal(size=(2, 2)).T  # a view
        weights = rng.uniform(size=count)
        assert law_module._circular_means(values, weights) == [
            law_module._circular_mean(values[:, 0], weights),
            law_module._circular_mean(values[:, 1], weights)]


def test_apex_on_floats_is_apex() -> None:
    rng = np.random.default_rng(13)
    for _ in range(20000):
        a, b, side = rng.normal(size=2), 1.3 * rng.normal(size=2), rng.normal(size=2)
        expected = apex(a, b, side, 1.0)
        got = apex_xy(*a, *b, *side, 1.0)
        assert (got is None) if expected is None else got == tuple(expected.tolist())


def test_apexes_of_many_pairs_are_apex_on_each_side() -> None:
    rng = np.random.default_rng(15)
    a = rng.normal(size=(500, 2))
    b = a + rng.uniform(0.3, 1.9, size=(500, 1)) * np.column_stack(
        (np.cos(angle := rng.uniform(-np.pi, np.pi, 500)), np.sin(angle)))
    both = apexes(a, b, 1.0)
    left = np.column_stack((-(b - a)[:, 1], (b - a)[:, 0]))  # a point on the left of a->b
    midpoints = 0.5 * (a + b)
    for k in range(500):
        assert np.allclose(both[k], apex(a[k], b[k], midpoints[k] + left[k], 1.0), atol=1e-12)
        assert np.allclose(both[500 + k], apex(a[k], b[k], midpoints[k] - left[k], 1.0),
                           atol=1e-12)


def test_the_own_site_found_together_with_the_neighbours_is_the_same() -> None:
    rng = np.random.default_rng(14)
    for count in list(range(0, 30)) * 40:
        theta = rng.uniform(-math.pi, math.pi)
        a1 = np.array([math.cos(theta), math.sin(theta)])
        basis = np.column_stack((a1, rotation(math.pi / 3.0) @ a1))
        fit = law_module.LatticeFit(basis, np.linalg.inv(basis), rng.uniform(-0.5, 0.5, 2),
                                    1.0, None)
        points = rng.uniform(-2.5, 2.5, size=(count, 2))
        together = fit.nearest_index(np.vstack((np.zeros((1, 2)), points)))
        assert np.array_equal(together[0], fit.nearest_index(np.zeros((1, 2)))[0])
        if count:
            assert np.array_equal(together[1:], fit.nearest_index(points))
