"""The robot's estimate of its neighbours and of the border: Kalman filters in the body frame.

Each detected neighbour gets its own 2-D Kalman filter (filterpy) over its position in the
robot's body frame (x forward, y left, metres), as in the paper's eqs. (2)-(8): identity
transition and measurement, process noise W = w I, measurement noise M. Three things the paper
leaves open are settled here (``docs/algorithm.md``, "Estimator"):

* **Ego-motion.** The body frame moves with the robot. Before each update every estimate is
  carried into the new frame by the robot's own last command (the exact unicycle arc), so a
  still neighbour stays still in the filter while the robot drives.
* **Association.** Detections are anonymous and shuffled; they are matched to tracks by a
  gated minimum-cost assignment on the Mahalanobis distance. Unmatched detections start
  tracks; a track not seen for ``miss_limit`` steps, or carried out of the sensing range, ends.
* **Adaptive process noise** ("an estimator that gets better the longer the swarm is still").
  W is not fixed: each track keeps an average of its normalised innovation squared (NIS, mean 2
  for a consistent 2-D filter). Large NIS means the neighbour moved more than W allows and W
  grows (up to the most a neighbour can move in a step); small NIS lets W shrink toward a
  floor, and the filter averages ever more readings of a neighbour that has stopped.

The measurement covariance follows the sensor: range sigma proportional to the range, bearing
sigma fixed, rotated to the bearing. It is taken at the *predicted* position, not at the reading:
with noise proportional to the range, a reading that happens to be short would otherwise claim a
smaller variance, earn more weight, and bias every estimate short (by ~2% at 10% noise,
measured).

The border is tracked per ring reading as a line (distance to the robot and direction),
carried through ego-motion the same way and filtered by a 2-state Kalman filter.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment

from swarm_robot.core.planar import rotation, wrap

_GATE_CHI2 = 13.8  # chi-square, 2 dof, 99.9%: a reading this unlikely is someone else
_EGO_TRANSLATION_ERROR = 0.1  # sigma of the own translation, fraction of the commanded one
_EGO_TURN_ERROR = 0.02  # sigma of the own rotation, fraction of the commanded one
_BORDER_Q_DISTANCE = 0.002  # metres per step: border distance process noise of a still robot
_BORDER_Q_ANGLE = 0.002  # radians per step: the same for the border's direction
_FAR = 1e6
_EYE2 = np.eye(2)  # F and B of the border filter's predict, which only reads them
_EYE2.flags.writeable = False


@dataclass(frozen=True)
class EstimatorParams:
    """Settings of the neighbour and border filters.

    Attributes:
        range_noise: range sigma as a fraction of the range (the sensor's spec).
        bearing_noise: bearing sigma, radians.
        sensing_radius: SB, metres; tracks carried beyond it (plus a margin) are dropped.
        process_noise_max: largest per-step sigma of a neighbour's motion, metres.
        process_noise_min: smallest per-step sigma, metres: how still the filter may believe a
            still neighbour is.
        adaptive: adapt the process noise to the innovations (else it stays at the maximum).
        filtered: False gives raw readings (each step's detections, no memory): the paper's
            "non-filtered" curve of Fig. 9.
        miss_limit: steps a track survives without a matching detection.
        turn_rates: estimate how fast each border turns (``BorderEstimate.turns``); off, the
            border filter spends nothing on it and ``turns`` is None.
    """

    range_noise: float = 0.10
    bearing_noise: float = 0.02
    sensing_radius: float = 2.5
    process_noise_max: float = 0.05
    process_noise_min: float = 0.002
    adaptive: bool = True
    filtered: bool = True
    miss_limit: int = 3
    turn_rates: bool = False

    def __post_init__(self) -> None:
        if self.range_noise < 0 or self.bearing_noise < 0:
            raise ValueError("sensor noise must be >= 0")
        if self.sensing_radius <= 0:
            raise ValueError(f"sensing_radius must be > 0, got {self.sensing_radius}")
        if not 0 < self.process_noise_min <= self.process_noise_max:
            raise ValueError("need 0 < process_noise_min <= process_noise_max, got "
                             f"{self.process_noise_min}, {self.process_noise_max}")
        if self.miss_limit < 0:
            raise ValueError(f"miss_limit must be >= 0, got {self.miss_limit}")


@dataclass(frozen=True)
class EgoMotion:
    """The robot's own motion since the last step, in the previous body frame.

    Attributes:
        dx, dy: translation, metres.
        dtheta: rotation, radians.
    """

    dx: float = 0.0
    dy: float = 0.0
    dtheta: float = 0.0

    @property
    def translation(self) -> float:
        return math.hypot(self.dx, self.dy)

    def transform(self) -> tuple[np.ndarray, np.ndarray]:
        """(F, offset) such that a static point p of the old frame is F @ p + offset now.

        Computed once per motion (the law and the neighbour filter both ask); callers only
        read the two arrays.
        """
        return self._transform

    @functools.cached_property
    def _transform(self) -> tuple[np.ndarray, np.ndarray]:
        F = rotation(-self.dtheta)
        return F, -F @ np.array([self.dx, self.dy])


def measurement_covariances(readings: np.ndarray, params: EstimatorParams) -> np.ndarray:
    """(k, 2, 2) covariances of readings at body-frame positions (k, 2), metres."""
    readings = np.asarray(readings, dtype=float).reshape(-1, 2)
    distance = np.maximum(np.hypot(readings[:, 0], readings[:, 1]), 0.05)
    radial = (params.range_noise * distance) ** 2 + 1e-6
    tangential = (params.bearing_noise * distance) ** 2 + 1e-6
    bearing = np.arctan2(readings[:, 1], readings[:, 0])
    cos, sin = np.cos(bearing), np.sin(bearing)
    # R diag(radial, tangential) R^T with R the rotation to the bearing.
    covariances = np.empty((readings.shape[0], 2, 2))
    covariances[:, 0, 0] = radial * cos * cos + tangential * sin * sin
    covariances[:, 1, 1] = radial * sin * sin + tangential * cos * cos
    covariances[:, 0, 1] = covariances[:, 1, 0] = (radial - tangential) * cos * sin
    return covariances


@dataclass(frozen=True)
class NeighbourEstimate:
    """Filtered neighbours, body frame.

    Attributes:
        positions: (m, 2) metres.
        sigmas: (m,) one-sigma position uncertainty, metres (sqrt of half the trace of P).
        hits: (m,) how many readings each estimate has absorbed.
        motion: (m,) the filter's current sigma of each neighbour's own motion per step
            (its adaptive process noise W), metres; None when nothing estimates it (raw
            readings, or a fixed W).
    """

    positions: np.ndarray
    sigmas: np.ndarray
    hits: np.ndarray
    motion: np.ndarray | None = None


def _block_view(matrix: np.ndarray) -> np.ndarray:
    """A writable (k, 2, 2) view of the diagonal 2 x 2 blocks of a C-contiguous (2k, 2k) matrix.

    Element (2i + a, 2i + b) sits at flat offset i (4k + 2) + a 2k + b. Writing the blocks
    through this view leaves everything off the blocks as it was (zero, in the buffers of
    :class:`_Stacked`).
    """
    count = matrix.shape[0] // 2
    item = matrix.itemsize
    return np.lib.stride_tricks.as_strided(
        matrix, shape=(count, 2, 2), strides=((4 * count + 2) * item, 2 * count * item, item))


def _diagonal_blocks(matrix: np.ndarray) -> np.ndarray:
    """The (k, 2, 2) diagonal blocks of a (2k, 2k) matrix: a read-only view, no copy."""
    count = matrix.shape[0] // 2
    return matrix.reshape(count, 2, count, 2).diagonal(axis1=0, axis2=2).transpose(2, 0, 1)


class _Stacked:
    """The joint filter of one stacked size (``count`` neighbours) and the matrices it reads.

    filterpy's predict and update replace the filter's x and P (never write into them) and
    only read F, B, Q, R and H, so these are buffers kept from step to step: zero off the
    diagonal blocks for good, the blocks rewritten in place each step (one assignment through
    a block view instead of building a 2n x 2n matrix). Handing them to the filter as its
    attributes rather than as arguments skips filterpy's ``isscalar`` checks of Q and R.
    """

    __slots__ = ("kf", "P", "P_blocks", "F_blocks", "Q_pairs", "eye", "pairs", "R")

    def __init__(self, count: int) -> None:
        size = 2 * count
        kf = self.kf = KalmanFilter(dim_x=size, dim_z=2)
        kf.F, kf.Q, self.P = np.zeros((size, size)), np.zeros((size, size)), np.zeros((size, size))
        # The own motion's offset is the same for every neighbour: B stacks one 2 x 2 identity
        # per neighbour and u is the offset itself (B u has exactly the entries of the offset
        # tiled, as the 2n x 2n identity times the tiled offset had).
        kf.B = np.tile(np.eye(2), (count, 1))
        self.P_blocks, self.F_blocks = _block_view(self.P), _block_view(kf.F)
        # The diagonal of Q as (n, 2): entry (i, a) is Q[2i + a, 2i + a].
        item = kf.Q.itemsize
        self.Q_pairs = np.lib.stride_tricks.as_strided(
            kf.Q, shape=(count, 2), strides=((4 * count + 2) * item, (size + 1) * item))
        self.eye = np.eye(size)  # H's rows are its rows
        self.pairs = np.arange(size).reshape(count, 2)  # track i's two state indices
        # R of the update by its number of matched tracks m: (2m x 2m buffer, its block view).
        self.R: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def __reduce__(self):
        # The block views share memory with the buffers; a pickle would copy each on its own,
        # and writing the views would then no longer reach the filter (a restored run drifted
        # from the uninterrupted one from its first step). Every buffer is rewritten before it
        # is read each step, so a fresh one of the same size is the same filter.
        return _Stacked, (self.pairs.shape[0],)

    def measurement_noise(self, matched: int) -> tuple[np.ndarray, np.ndarray]:
        buffers = self.R.get(matched)
        if buffers is None:
            R = np.zeros((2 * matched, 2 * matched))
            buffers = self.R[matched] = (R, _block_view(R))
        return buffers


class NeighbourTracker:
    """The paper's filter: one Kalman filter whose state stacks every neighbour's position.

    Eq. (2) writes the state as p_i = [p_i,1 ... p_i,n]: the positions of all other robots seen
    by robot i, with identity transition and measurement matrices. This class keeps exactly that
    (filterpy's ``KalmanFilter`` over the stacked state of the neighbours now tracked, one kept
    per stacked size with its matrices, :class:`_Stacked`) and, between steps, each neighbour's
    mean, covariance and process noise. Because F, Q, H and R are block-diagonal, the
    neighbours' estimates stay independent; stacking them lets one filter step serve them all.
    """

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self._x = np.zeros((0, 2))
        self._P = np.zeros((0, 2, 2))
        self._q = np.zeros(0)
        self._nis = np.zeros(0)
        self._misses = np.zeros(0, dtype=int)
        self._hits = np.zeros(0, dtype=int)
        # One KalmanFilter per stacked size, reused: predict and update replace its x and P
        # (never write into them) and everything else they read (the identity _I, the inverse)
        # depends on the size only, so a fresh filter each step computed the same numbers and
        # its __init__ (six 2n x 2n allocations) was a seventh of the neighbour filter's cost.
        self._stacked: dict[int, _Stacked] = {}

    def __len__(self) -> int:
        return int(self._x.shape[0])

    def step(self, detections: np.ndarray, ego: EgoMotion) -> NeighbourEstimate:
        """Absorb one step's detections (k, 2), after moving by ``ego``; return the estimates."""
        detections = np.asarray(detections, dtype=float).reshape(-1, 2)
        params = self.params
        if not params.filtered:
            covariances = measurement_covariances(detections, params)
            sigmas = np.sqrt(0.5 * np.trace(covariances, axis1=1, axis2=2))
            return NeighbourEstimate(detections.copy(), sigmas, np.ones(len(detections), int))
        new = np.arange(len(detections))  # the detections that start tracks
        if len(self):
            stacked = self._predict(ego)
            kf = stacked.kf
            predicted = kf.x.reshape(-1, 2)
            expected = measurement_covariances(predicted, params)
            tracks, readings = self._associate(predicted, _diagonal_blocks(kf.P), detections,
                                               expected)
            # A track read this step has missed none; every other has missed one more.
            self._misses += 1
            if tracks.size:
                self._update(stacked, tracks, readings, detections, expected)
                if readings.size == len(detections):  # the common step: every one read
                    new = new[:0]
                else:
                    unread = np.ones(len(detections), dtype=bool)
                    unread[readings] = False
                    new = new[unread]
            self._x = kf.x.reshape(-1, 2)
            self._P = _diagonal_blocks(kf.P)
        keep = (self._misses <= params.miss_limit) & (
            np.hypot(self._x[:, 0], self._x[:, 1]) < params.sensing_radius * 1.1)
        if not keep.all():  # most steps end no track: then the six copies are not needed
            self._x, self._P, self._q = self._x[keep], self._P[keep], self._q[keep]
            self._nis, self._misses = self._nis[keep], self._misses[keep]
            self._hits = self._hits[keep]
        if new.size:
            self._x = np.vstack((self._x, detections[new]))
            # A new estimate starts with its reading's own covariance (the only time R is taken
            # at the reading rather than at a prediction: there is none yet).
            self._P = np.concatenate((self._P, measurement_covariances(detections[new], params)))
            self._q = np.concatenate((self._q, np.full(new.size, params.process_noise_max)))
            self._nis = np.concatenate((self._nis, np.full(new.size, 2.0)))
            self._misses = np.concatenate((self._misses, np.zeros(new.size, dtype=int)))
            self._hits = np.concatenate((self._hits, np.ones(new.size, dtype=int)))
        return self.estimate()

    def estimate(self) -> NeighbourEstimate:
        """The current estimates (neighbours seen in the last ``miss_limit`` steps)."""
        sigmas = np.sqrt(0.5 * (self._P[:, 0, 0] + self._P[:, 1, 1]))
        motion = self._q.copy() if self.params.adaptive else None
        return NeighbourEstimate(self._x.copy(), sigmas, self._hits.copy(), motion)

    def _predict(self, ego: EgoMotion) -> _Stacked:
        """Eqs. (2)-(3), carried into the new body frame by the robot's own motion; returns
        the stacked filter of this size, predicted (its ``kf``), for the update."""
        count = len(self)
        F_one, offset = ego.transform()
        # Own-motion uncertainty: the command may not be what happened (a blocked move). A turn
        # misjudged by a small fraction displaces each neighbour in proportion to its range; a
        # fixed term instead would blur the whole neighbourhood every time the robot turns in
        # place to make a centimetre's correction.
        ranges = np.hypot(self._x[:, 0], self._x[:, 1])
        ego_sigma = (_EGO_TRANSLATION_ERROR * ego.translation
                     + _EGO_TURN_ERROR * abs(ego.dtheta) * ranges)
        q = self._q if self.params.adaptive else np.full(count, self.params.process_noise_max)
        stacked = self._stacked.get(count)
        if stacked is None:
            stacked = self._stacked[count] = _Stacked(count)
        # F = kron(I, F_one), P = the blocks, Q = diag(repeat(q^2 + ego_sigma^2, 2)): the same
        # matrices as built afresh before, written into the kept buffers.
        stacked.F_blocks[...] = F_one
        stacked.P_blocks[...] = self._P
        stacked.Q_pairs[...] = (q * q + ego_sigma * ego_sigma)[:, None]
        kf = stacked.kf
        kf.x = self._x.reshape(-1, 1)  # predict reads x and replaces it: no copy needed
        kf.P = stacked.P  # predict replaces P too, so each step hands it the buffer again
        kf.predict(u=offset.reshape(2, 1))
        return stacked

    def _associate(self, x: np.ndarray, P: np.ndarray, detections: np.ndarray,
                   expected: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gated minimum-cost matching of the predicted tracks (means (n, 2), covariances
        (n, 2, 2)) to the detections; ``expected`` are the tracks' measurement covariances.

        Returns the matched tracks and their detections (rows, in track order; the tracks
        ascending).
        """
        if not len(detections):
            none = np.zeros(0, dtype=int)
            return none, none
        # Mahalanobis distance of every (track, detection) pair, 2x2 inverses in closed form.
        S = (P + expected)[:, None, :, :]
        innovation = detections[None, :, :] - x[:, None, :]
        a, b, c, d = S[..., 0, 0], S[..., 0, 1], S[..., 1, 0], S[..., 1, 1]
        u, v = innovation[..., 0], innovation[..., 1]
        d2 = (d * u * u - (b + c) * u * v + a * v * v) / (a * d - b * c)
        cost = np.where(d2 < _GATE_CHI2, d2, _FAR)
        rows, columns = linear_sum_assignment(cost)
        gated = cost[rows, columns] < _FAR
        return rows[gated], columns[gated]

    def _update(self, stacked: _Stacked, tracks: np.ndarray, readings: np.ndarray,
                detections: np.ndarray, expected: np.ndarray) -> None:
        """Eqs. (4)-(8) for the matched neighbours (track ``tracks[i]`` read as detection
        ``readings[i]``; the tracks ascending), then the adaptation of their W."""
        matched = tracks.size
        kf = stacked.kf
        kf.R, R_blocks = stacked.measurement_noise(matched)
        if matched == len(self):
            # Every track read (the common step): the tracks are all of them, in order (they
            # come ascending and distinct), H is the identity and R takes every block.
            tracks = slice(None)
            H = stacked.eye
            R_blocks[...] = expected
        else:
            # Row pair (2i, 2i + 1) of H picks track tracks[i]'s state pair: a 2 x 2 identity
            # block, i.e. those two rows of the identity.
            H = stacked.eye[stacked.pairs[tracks].reshape(-1)]
            R_blocks[...] = expected[tracks]
        kf.dim_z = 2 * matched
        kf.update(detections[readings].reshape(-1, 1), H=H)
        self._misses[tracks] = 0
        self._hits[tracks] += 1
        if not self.params.adaptive:
            return
        # filterpy keeps this update's innovation y and the inverse of its covariance, SI.
        y = kf.y.reshape(-1, 2)
        SI = _diagonal_blocks(kf.SI)
        nis = np.einsum("ki,kij,kj->k", y, SI, y)
        nis = self._nis[tracks] = 0.85 * self._nis[tracks] + 0.15 * nis
        grow = nis > 3.0
        shrink = nis < 2.2
        q = self._q[tracks]
        q = np.where(grow, np.minimum(self.params.process_noise_max, q * 1.5), q)
        q = np.where(shrink, np.maximum(self.params.process_noise_min, q * 0.93), q)
        self._q[tracks] = q


@dataclass(frozen=True)
class BorderEstimate:
    """The border as seen from the robot, body frame.

    Attributes:
        feet: (m, 2) nearest border point of each ring seen, metres.
        tangents: (m,) border direction at that point, radians, free space on its left.
        distances: (m,) distance from the robot to that point, metres.
        turns: (m,) how fast the border's direction turns as the robot moves along it,
            radians per metre of the robot's own motion along the tangent (+ where the border
            bends toward the free space, as a bowl does; - round an obstacle; 0 for a straight
            wall): the slowest turn its readings allow (:meth:`TurnRate.least`), so 0 until
            it has moved along that border far enough to tell, NaN before it moved at all.
            None when not estimated (``EstimatorParams.turn_rates`` off, raw readings).
    """

    feet: np.ndarray
    tangents: np.ndarray
    distances: np.ndarray
    turns: np.ndarray | None = None

    def turn_rates(self) -> np.ndarray:
        """``turns``, all NaN when not estimated."""
        return self.turns if self.turns is not None else np.full(self.distances.size, np.nan)

    def __len__(self) -> int:
        return int(self.distances.size)

    def nearest(self) -> int | None:
        """Index of the nearest border reading, or None if no border is seen."""
        return int(np.argmin(self.distances)) if self.distances.size else None


class TurnRate:
    """Least-squares slope of a border's direction against the robot's motion along it.

    Each reading is a sample (slide, direction): the robot's own motion along the border since
    some start (metres) and the border's direction read then, in the frame the robot had at
    that start (radians; unwrapped here). :meth:`move` keeps that odometry (``heading``,
    ``slide``) and :meth:`read` adds a reading taken in the current body frame. Every reading
    counts, so a robot that moved once and then stood still keeps averaging the noise of the
    two places down. The slope is dtheta/ds in radians per metre of the robot's motion: for a
    robot at distance d from a circle of radius R, 1/(R - d) inside it (a bowl) and -1/(R + d)
    outside it (an obstacle).
    """

    __slots__ = ("noise", "heading", "slide", "_count", "_mean_s", "_mean_t", "_sxx", "_sxy",
                 "_last")

    def __init__(self, noise: float) -> None:
        self.noise = noise  # sigma of one direction reading, radians
        # The robot's own rotation (radians) and motion along the border (metres) since the
        # start: its odometry, all a robot has to tell a straight wall from a bend.
        self.heading = 0.0
        self.slide = 0.0
        self._count = 0
        self._mean_s = self._mean_t = self._sxx = self._sxy = 0.0
        self._last = 0.0

    def move(self, along: float, dtheta: float) -> None:
        """The robot moved ``along`` metres along the border and turned ``dtheta`` radians."""
        self.slide += along
        self.heading += dtheta

    def read(self, direction: float) -> None:
        """A reading of the border's direction, radians in the current body frame."""
        self.add(self.slide, direction + self.heading)

    def add(self, slide: float, direction: float) -> None:
        """One reading: slide in metres, direction in radians."""
        if self._count:
            direction = self._last + wrap(direction - self._last)
        self._last = direction
        # Welford's running moments: thousands of readings at nearly one slide.
        self._count += 1
        ds = slide - self._mean_s
        self._mean_s += ds / self._count
        self._mean_t += (direction - self._mean_t) / self._count
        self._sxx += ds * (slide - self._mean_s)
        self._sxy += ds * (direction - self._mean_t)

    def error(self) -> float:
        """Standard error of the slope, radians per metre (inf before the robot moved)."""
        return self.noise / math.sqrt(self._sxx) if self._sxx > 0.0 else math.inf

    def rate(self) -> float:
        """The slope, radians per metre; NaN before the robot moved along the border."""
        return self._sxy / self._sxx if self._sxx > 0.0 else math.nan

    def least(self, sigmas: float = 3.0, spread: float = 0.01) -> float:
        """The slope shrunk toward 0 by ``sigmas`` standard errors (0 where that crosses 0):
        the slowest turn the readings allow. 0 while the slides' sum of squared deviations is
        below ``spread`` (m^2; 0.01 is two readings 14 cm apart, or ten spread over 30 cm), NaN
        before the robot moved along the border.

        A robot tests this every step, so a 2-sigma bound would be crossed by noise alone
        now and then (two readings a few millimetres apart already give a slope); 3 sigmas
        and that spread kept a straight wall straight (no bend in 2500 steps of ``flat``). An
        obstacle of radius d_u then shows after some 20 cm of motion along it, a bowl of
        radius 14 d_u after a metre or two.
        """
        if not self._sxx > 0.0:
            return math.nan
        if self._sxx < spread:
            return 0.0
        rate = self.rate()
        return math.copysign(max(abs(rate) - sigmas * self.error(), 0.0), rate)


class _BorderTrack:
    __slots__ = ("kf", "misses", "turn")

    def __init__(self, distance: float, tangent: float, R: np.ndarray,
                 turn: TurnRate | None) -> None:
        kf = KalmanFilter(dim_x=2, dim_z=2)
        kf.x = np.array([[distance], [tangent]])
        kf.P = R.copy()
        kf.H = np.eye(2)
        self.kf = kf
        self.misses = 0
        self.turn = turn  # None unless turn rates are asked for

    def foot(self) -> np.ndarray:
        distance, tangent = self.kf.x[0, 0], self.kf.x[1, 0]
        # Free space is left of the tangent, so the border lies to its right.
        return distance * np.array([math.sin(tangent), -math.cos(tangent)])


class BorderTracker:
    """One line filter per border reading (wall or obstacle), carried by ego-motion."""

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self._tracks: list[_BorderTrack] = []

    def step(self, feet: np.ndarray, tangents: np.ndarray, ego: EgoMotion) -> BorderEstimate:
        """Absorb this step's border readings: (m, 2) nearest points and (m,) directions."""
        feet = np.asarray(feet, dtype=float).reshape(-1, 2)
        tangents = np.asarray(tangents, dtype=float).reshape(-1)
        params = self.params
        if not params.filtered:
            return BorderEstimate(feet.copy(), tangents.copy(), np.hypot(feet[:, 0], feet[:, 1]))
        if not self._tracks and not feet.shape[0]:  # most robots: no border in view
            return BorderEstimate(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
        translation = np.array([ego.dx, ego.dy])
        for track in self._tracks:
            distance, tangent = track.kf.x[0, 0], track.kf.x[1, 0]
            cos, sin = math.cos(tangent), math.sin(tangent)
            inward = np.array([-sin, cos])
            # Moving along the inward normal takes the robot away from the border.
            moved = float(inward @ translation)
            # The border does not move: only the robot's own motion blurs it. The small floor
            # lets a still robot average the wall down to millimetres, as for a still neighbour.
            # Q handed as the filter's own (filterpy then skips its isscalar check); the same
            # diagonal matrix np.diag built.
            track.kf.Q = np.array([[(_BORDER_Q_DISTANCE + 0.2 * ego.translation) ** 2, 0.0],
                                   [0.0, (_BORDER_Q_ANGLE + 0.3 * ego.translation) ** 2]])
            track.kf.predict(u=np.array([[moved], [-ego.dtheta]]), B=_EYE2, F=_EYE2)
            if track.turn is not None:
                track.turn.move(cos * ego.dx + sin * ego.dy, ego.dtheta)
        unmatched = list(range(len(self._tracks)))
        for foot, tangent in zip(feet, tangents):
            distance = math.hypot(foot[0], foot[1])
            R = np.array([[(params.range_noise * max(distance, 0.05)) ** 2 + 1e-6, 0.0],
                          [0.0, params.bearing_noise ** 2 + 1e-6]])
            best, best_gap = None, 0.5 * params.sensing_radius
            for index in unmatched:
                gap = float(np.hypot(*(self._tracks[index].foot() - foot)))
                if gap < best_gap:
                    best, best_gap = index, gap
            if best is None:
                turn = TurnRate(params.bearing_noise) if params.turn_rates else None
                self._tracks.append(_BorderTrack(distance, tangent, R, turn))
                continue
            unmatched.remove(best)
            track = self._tracks[best]
            # As for neighbours, the range noise is the sensor's at the predicted distance: at
            # the reading's own, short readings would weigh more and bias the wall near.
            R[0, 0] = (params.range_noise * max(track.kf.x[0, 0], 0.05)) ** 2 + 1e-6
            # Compare angles on the same branch before the linear update.
            predicted = track.kf.x[1, 0]
            z = np.array([[distance], [predicted + wrap(tangent - predicted)]])
            track.kf.R = R  # as the filter's own: filterpy skips its isscalar check
            track.kf.update(z)
            if track.turn is not None:
                # The raw reading, not the filter's estimate: the filter assumes a straight
                # border and would lag behind a bend by as much as it smooths.
                track.turn.read(tangent)
            track.kf.x[1, 0] = wrap(track.kf.x[1, 0])
            track.misses = 0
        for index in unmatched:
            self._tracks[index].misses += 1
        self._tracks = [t for t in self._tracks
                        if t.misses <= params.miss_limit and t.kf.x[0, 0] < params.sensing_radius]
        if not self._tracks:
            return BorderEstimate(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
        return BorderEstimate(np.array([t.foot() for t in self._tracks]),
                              np.array([t.kf.x[1, 0] for t in self._tracks]),
                              np.array([max(t.kf.x[0, 0], 0.0) for t in self._tracks]),
                              np.array([t.turn.least() for t in self._tracks])
                              if params.turn_rates else None)
