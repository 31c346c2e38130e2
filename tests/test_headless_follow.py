"""`headless.follow`: a headless run checked against a recorded one, frame by frame."""

from __future__ import annotations

import numpy as np

from swarm_cli import bagread, headless
from swarm_cli.run import resolve_scenario
from swarm_msgs_py.convert import transported_yaw
from swarm_world.core.scenario import load_scenario

STEPS = 15


def _scenario(seed: int = 3):
    return load_scenario(resolve_scenario("flat")).with_overrides(robots=6, seed=seed)


def _recorded(seed: int = 3) -> list[bagread.Frame]:
    """Frames as a bag holds them (yaw decoded from a quaternion), from a headless run."""
    state = headless.start(_scenario(seed))
    frames = []
    for step in range(STEPS + 1):
        if step:
            state.advance()
        poses = state.poses
        frames.append(bagread.Frame(state.world.stamp_ns, list(state.world.names),
                                    poses[:, :2].copy(), transported_yaw(poses[:, 2])))
    return frames


def test_a_run_follows_its_own_recording_to_the_end() -> None:
    following = headless.follow(headless.start(_scenario()), _recorded())
    assert following == headless.Following(STEPS, None)


def test_the_first_pose_off_by_an_ulp_ends_the_comparison_there() -> None:
    frames = _recorded()
    off = frames[7].xy.copy()
    off[4, 1] = np.nextafter(off[4, 1], np.inf)
    frames[7] = bagread.Frame(frames[7].stamp_ns, frames[7].names, off, frames[7].yaw)
    following = headless.follow(headless.start(_scenario()), frames)
    assert following.steps == 6
    assert following.difference.startswith("step 7: 1 of 6 robots off")


def test_a_recording_of_another_seed_differs_at_the_start() -> None:
    following = headless.follow(headless.start(_scenario()), _recorded(seed=4))
    assert following.steps == 0 and "start differs" in following.difference
