"""A headless run pickled mid-way goes on exactly as the uninterrupted one (the studies'
before/after comparisons restore pickled states)."""

from __future__ import annotations

import pickle

import numpy as np

from swarm_cli import headless
from swarm_cli.run import resolve_scenario
from swarm_world.core.scenario import load_scenario


def test_a_restored_run_follows_the_uninterrupted_one_to_the_bit() -> None:
    scenario = load_scenario(resolve_scenario("flat")).with_overrides(robots=12, seed=1)
    uninterrupted = headless.start(scenario)
    for _ in range(120):
        uninterrupted.advance()
    restored = headless.start(scenario)
    for _ in range(60):
        restored.advance()
    restored = pickle.loads(pickle.dumps(restored))
    for _ in range(60):
        restored.advance()
    assert restored.step == uninterrupted.step
    assert np.array_equal(restored.poses, uninterrupted.poses)
