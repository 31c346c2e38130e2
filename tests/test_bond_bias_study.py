"""scripts/study/bond_bias.py: the robots' bond estimates paired with the true bonds."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts" / "study"))

from bond_bias import bond_pairs  # noqa: E402
from study_headless import study_scenario  # noqa: E402

from swarm_cli import headless  # noqa: E402
from swarm_world.core.sensing import to_body  # noqa: E402


def _true_body_frame(poses: np.ndarray, i: int) -> np.ndarray:
    """Every other robot in robot i's body frame (x forward, y left), metres."""
    return to_body(poses, i, np.delete(poses[:, :2], i, axis=0))


def test_the_body_frame_is_x_forward_y_left() -> None:
    poses = np.array([[1.0, 2.0, 0.5]])
    ahead = poses[0, :2] + [np.cos(0.5), np.sin(0.5)]
    left = poses[0, :2] + [-np.sin(0.5), np.cos(0.5)]
    np.testing.assert_allclose(to_body(poses, 0, np.array([ahead, left])), [[1, 0], [0, 1]],
                               atol=1e-12)


@pytest.mark.parametrize("scale", [1.0, 1.03])
def test_estimates_a_known_factor_long_come_out_that_factor_long(scale: float) -> None:
    state = headless.start(study_scenario("flat", 1, 16), {})
    for _ in range(30):
        state.advance()
    poses = state.poses
    expected = 0
    for i, name in enumerate(state.world.names):
        # Each robot "estimates" its true neighbours within 1.5 d_u, every one `scale` too far.
        truth = _true_body_frame(poses, i)
        ranges = np.hypot(*truth.T)
        near = truth[ranges < 1.5]
        estimate = SimpleNamespace(positions=near * scale)
        state.cores[name].neighbours.estimate = lambda estimate=estimate: estimate
        expected += int(np.sum((ranges > 0.85) & (ranges < 1.15)))
    true_lengths, estimated = bond_pairs(state)
    assert expected > 0 and true_lengths.size == expected
    assert np.all((true_lengths > 0.85) & (true_lengths < 1.15))
    np.testing.assert_allclose(estimated / true_lengths, scale, rtol=1e-12)


def test_an_estimate_far_from_every_robot_is_no_bond() -> None:
    state = headless.start(study_scenario("flat", 1, 16), {})
    state.advance()
    for name in state.world.names:
        nowhere = SimpleNamespace(positions=np.array([[0.0, 40.0]]))
        state.cores[name].neighbours.estimate = lambda nowhere=nowhere: nowhere
    true_lengths, estimated = bond_pairs(state)
    assert true_lengths.size == estimated.size == 0
