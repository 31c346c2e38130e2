"""The neighbour filter's kept buffers give bit for bit what the plain joint filter gives.

``NeighbourTracker`` keeps one filterpy ``KalmanFilter`` per stacked size with its F, P, Q, B
and R as buffers that are rewritten in place, hands B as the stacked 2 x 2 identities with u
the offset itself, and takes H as the identity when every track is read (issue 6). The plain
version below builds every matrix afresh each step, as the paper writes the filter (np.kron
for F, a diagonal Q, the identity B with the offset tiled, H from zeros): the same
trajectories must come out, exactly, on a moving crowd where tracks start, end and go unread.
"""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.linalg import block_diag

from swarm_msgs_py.motion import arc_displacement
from swarm_robot.core import estimator
from swarm_robot.core.estimator import EgoMotion, EstimatorParams, NeighbourTracker
from swarm_world.core.sensing import NoiseModel, sense_robots


class _PlainTracker:
    """The joint filter with every matrix built afresh: the reference."""

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self.x, self.P = np.zeros((0, 2)), np.zeros((0, 2, 2))
        self.q, self.nis = np.zeros(0), np.zeros(0)
        self.misses, self.hits = np.zeros(0, dtype=int), np.zeros(0, dtype=int)

    def step(self, detections: np.ndarray, ego: EgoMotion):
        params, n = self.params, len(self.x)
        unmatched_tracks, unmatched = np.arange(n), np.arange(len(detections))
        if n:
            F_one, offset = ego.transform()
            ego_sigma = (0.1 * ego.translation
                         + 0.02 * abs(ego.dtheta) * np.hypot(self.x[:, 0], self.x[:, 1]))
            q = self.q if params.adaptive else np.full(n, params.process_noise_max)
            kf = KalmanFilter(dim_x=2 * n, dim_z=2)
            kf.x = self.x.reshape(-1, 1).copy()
            kf.P = block_diag(*self.P)
            kf.predict(u=np.tile(offset, n).reshape(-1, 1), B=np.eye(2 * n),
                       F=np.kron(np.eye(n), F_one),
                       Q=np.diag(np.repeat(q * q + ego_sigma * ego_sigma, 2)))
            x = kf.x.reshape(-1, 2)
            expected = estimator.measurement_covariances(x, params)
            blocks = np.array([kf.P[2 * i:2 * i + 2, 2 * i:2 * i + 2] for i in range(n)])
            tracks = readings = np.zeros(0, dtype=int)
            if len(detections):
                tracks, readings = estimator.NeighbourTracker._associate(
                    None, x, blocks, detections, expected)
            if tracks.size:
                H = np.zeros((2 * tracks.size, 2 * n))
                for row, track in enumerate(tracks):
                    H[2 * row:2 * row + 2, 2 * track:2 * track + 2] = np.eye(2)
                kf.dim_z = H.shape[0]
                kf.update(detections[readings].reshape(-1, 1), R=block_diag(*expected[tracks]),
                          H=H)
                self.misses[tracks] = 0
                self.hits[tracks] += 1
                if params.adaptive:
                    y = kf.y.reshape(-1, 2)
                    SI = np.array([kf.SI[2 * i:2 * i + 2, 2 * i:2 * i + 2]
                                   for i in range(tracks.size)])
                    nis = np.einsum("ki,kij,kj->k", y, SI, y)
                    self.nis[tracks] = 0.85 * self.nis[tracks] + 0.15 * nis
                    grow, shrink = self.nis[tracks] > 3.0, self.nis[tracks] < 2.2
                    q = self.q[tracks]
                    q = np.where(grow, np.minimum(params.process_noise_max, q * 1.5), q)
                    q = np.where(shrink, np.maximum(params.process_noise_min, q * 0.93), q)
                    self.q[tracks] = q
            unmatched_tracks = np.setdiff1d(np.arange(n), tracks)
            unmatched = np.setdiff1d(np.arange(len(detections)), readings)
            self.x = kf.x.reshape(-1, 2)
            self.P = np.array([kf.P[2 * i:2 * i + 2, 2 * i:2 * i + 2] for i in range(n)])
        self.misses[unmatched_tracks] += 1
        keep = (self.misses <= params.miss_limit) & (
            np.hypot(self.x[:, 0], self.x[:, 1]) < params.sensing_radius * 1.1)
        self.x, self.P, self.q = self.x[keep], self.P[keep].reshape(-1, 2, 2), self.q[keep]
        self.nis, self.misses, self.hits = self.nis[keep], self.misses[keep], self.hits[keep]
        new = detections[unmatched]
        self.x = np.vstack((self.x, new))
        self.P = np.concatenate((self.P, estimator.measurement_covariances(new, params)))
        self.q = np.concatenate((self.q, np.full(len(new), params.process_noise_max)))
        self.nis = np.concatenate((self.nis, np.full(len(new), 2.0)))
        self.misses = np.concatenate((self.misses, np.zeros(len(new), dtype=int)))
        self.hits = np.concatenate((self.hits, np.ones(len(new), dtype=int)))
        return self.x, np.sqrt(0.5 * (self.P[:, 0, 0] + self.P[:, 1, 1])), self.hits


@pytest.mark.parametrize("adaptive", [True, False])
def test_the_kept_buffers_give_what_fresh_matrices_give(adaptive: bool) -> None:
    rng = np.random.default_rng(21)
    params = EstimatorParams(adaptive=adaptive)
    fast, plain = NeighbourTracker(params), _PlainTracker(params)
    # A crowd drifting through the observer's view: tracks start, end, go unread for a step
    # (some readings are dropped) and the stacked size changes often.
    crowd = np.column_stack((rng.uniform(-4, 4, (40, 2)), np.zeros(40)))
    robot = np.zeros(3)
    ego = EgoMotion()
    sizes = set()
    partial = 0
    for step in range(400):
        poses = np.vstack((robot, crowd))
        detections = sense_robots(poses, 2.5, NoiseModel(0.10, 0.02), rng)[0]
        if step % 7 == 3 and len(detections) > 2:
            detections = detections[1:]  # one neighbour goes unread
        estimate = fast.step(detections, ego)
        positions, sigmas, hits = plain.step(detections, ego)
        assert np.array_equal(estimate.positions, positions), step
        assert np.array_equal(estimate.sigmas, sigmas), step
        assert np.array_equal(estimate.hits, hits), step
        sizes.add(len(fast))
        partial += len(detections) < len(fast)
        still = step % 50 < 20  # the crowd stands still a while, then moves on
        crowd[:, :2] += (0.0 if still else 0.03) * rng.standard_normal((40, 2))
        u, omega = 0.3 * np.sin(step / 25), 0.6 * np.cos(step / 17)
        dx, dy, dtheta = (float(v) for v in arc_displacement(u, omega, 0.1))
        ego = EgoMotion(dx, dy, dtheta)
        cos, sin = np.cos(robot[2]), np.sin(robot[2])
        robot = robot + np.array([cos * dx - sin * dy, sin * dx + cos * dy, dtheta])
    assert len(sizes) > 3 and partial > 20  # the cases above did happen
