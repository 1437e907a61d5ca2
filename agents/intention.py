"""What the simulated person means to do: the task's path re-timed as minimum-jerk reaches.

People do not follow a path at the pace of a trapezoidal timing law; they make point-to-point
reaches whose speed profile is bell-shaped and whose path is straight, which is what the
minimum-jerk model of Flash and Hogan (1985) predicts:

    s(τ) = 10 τ³ − 15 τ⁴ + 6 τ⁵,   τ = t / T ∈ [0, 1],

a peak speed 1.875 times the mean. :class:`IntendedPath` takes the corners of the task's path (the
ends of its segments), plans one minimum-jerk reach per segment at the person's preferred mean
speed, waits at each corner until the end effector has settled there, and re-plans the current
reach from where the end effector really is when it strays too far from the reach's line.
"""

from __future__ import annotations

import math

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError, check_positive
from mm_phri_env.kinematics.poses import layout_of

#: Peak over mean speed of a minimum-jerk reach: s'(1/2) = 15/8.
PEAK_OVER_MEAN = 1.875


def minimum_jerk(tau: np.ndarray | float) -> tuple[np.ndarray | float, np.ndarray | float]:
    """Normalised minimum-jerk position and speed at normalised time ``tau`` (clipped into [0, 1]).

    Returns:
        (s, ds/dτ): the fraction of the distance covered and its rate per unit of τ.
    """
    t = np.clip(tau, 0.0, 1.0)
    s = t**3 * (10.0 - 15.0 * t + 6.0 * t**2)
    ds = 30.0 * t**2 * (1.0 - t) ** 2
    return s, ds


def path_corners(pose: np.ndarray, segment: np.ndarray) -> np.ndarray:
    """The corners of a sampled path: its first sample and the last sample of every segment.

    Args:
        pose: The path's samples (T, 3) planar or (T, 7) spatial.
        segment: Segment index of each sample (T,).

    Returns:
        (W, pose width) corner poses, W ≥ 2 (a path that never moves gives its start twice).
    """
    pose = np.asarray(pose, dtype=np.float64)
    seg = np.asarray(segment)
    ends = np.flatnonzero(np.diff(seg) != 0)  # the last sample of every segment but the last
    idx = np.concatenate([[0], ends + 1, [len(seg) - 1]])
    corners = pose[np.unique(idx)]
    if len(corners) < 2:
        corners = np.vstack([corners, corners])
    return corners


class IntendedPath:
    """The person's plan: minimum-jerk reaches between the corners of the task's path.

    Args:
        corners: Corner poses (W, 3) or (W, 7); positions are planned, the orientation of each
            reach is the one of the corner it heads for.
        preferred_speed: Mean speed of a reach [m/s], > 0.
        settle_distance: The person starts the next reach once the end effector is within this
            distance of the corner [m], > 0 ...
        settle_speed: ... and slower than this [m/s], > 0.
        replan_distance: When the end effector strays farther than this from the straight line
            of the current reach [m], the reach is re-planned from where it is; None never
            re-plans. (Lagging behind the intended point along the line is not straying: the
            person keeps pushing.)
        min_duration: Shortest reach [s], > 0 (a re-plan over a few millimetres is not instant).

    Raises:
        InvalidParameterError: on bad values or fewer than two corners.
    """

    def __init__(self, corners: np.ndarray, preferred_speed: float, settle_distance: float = 0.03,
                 settle_speed: float = 0.05, replan_distance: float | None = 0.15,
                 min_duration: float = 0.3) -> None:
        c = np.asarray(corners, dtype=np.float64)
        if c.ndim != 2 or c.shape[0] < 2 or not np.isfinite(c).all():
            raise InvalidParameterError(f"corners must be a finite (W >= 2, 3 or 7) array, got {c!r}")
        self.layout = layout_of(c)
        self._dim = 2 if self.layout == "planar" else 3
        self.corners = c
        self.preferred_speed = check_positive("preferred_speed", preferred_speed)
        self.settle_distance = check_positive("settle_distance", settle_distance)
        self.settle_speed = check_positive("settle_speed", settle_speed)
        self.replan_distance = None if replan_distance is None else check_positive(
            "replan_distance", replan_distance)
        self.min_duration = check_positive("min_duration", min_duration)
        self.replans = 0
        #: Distance from the end effector to each corner when the person moved on from it [m]:
        #: the person's endpoint accuracy.
        self.corner_errors: list[float] = []
        self._begin(1, c[0, : self._dim], 0.0)

    def _begin(self, k: int, start: np.ndarray, t: float) -> None:
        """Start the reach towards corner ``k`` from ``start`` at time ``t``."""
        self._k = k
        self._start = np.array(start, dtype=np.float64)
        self._t0 = t
        dist = float(np.linalg.norm(self.corners[k, : self._dim] - self._start))
        self._duration = max(dist / self.preferred_speed, self.min_duration)

    @property
    def segment(self) -> int:
        """Index of the corner the current reach heads for (1 .. W − 1)."""
        return self._k

    @property
    def finished(self) -> bool:
        """Whether the last reach is under way or done."""
        return self._k == len(self.corners) - 1

    def intended(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The intended pose and velocity at time ``t`` [s] on the current reach.

        Returns:
            (pose, velocity): the pose in the corners' layout and the velocity on the task rows
            (linear part from the reach, angular part zero: the orientation is held).
        """
        d = self._dim
        goal = self.corners[self._k]
        s, ds = minimum_jerk((t - self._t0) / self._duration)
        pose = goal.copy()
        pose[:d] = self._start + float(s) * (goal[:d] - self._start)
        n_vel = 3 if d == 2 else 6
        vel = np.zeros(n_vel)
        vel[:d] = float(ds) / self._duration * (goal[:d] - self._start)
        return pose, vel

    def update(self, t: float, ee_position: np.ndarray, ee_speed: float) -> None:
        """Advance the plan with the end effector (as perceived) at ``ee_position`` moving at ``ee_speed``.

        Moves on to the next reach when the current one is over and the end effector has settled
        at its corner; re-plans the current reach from the end effector when it strays.
        """
        d = self._dim
        p = np.asarray(ee_position, dtype=np.float64)[:d]
        goal = self.corners[self._k, :d]
        done = t - self._t0 >= self._duration
        if (done and not self.finished and math.dist(p, goal) < self.settle_distance
                and ee_speed < self.settle_speed):
            self.corner_errors.append(math.dist(p, goal))
            self._begin(self._k + 1, goal, t)
            return
        if self.replan_distance is not None and _off_line(p, self._start, goal) > self.replan_distance:
            self._begin(self._k, p, t)
            self.replans += 1


def _off_line(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from point ``p`` to the segment from ``a`` to ``b``."""
    ab = b - a
    length2 = float(ab @ ab)
    if length2 == 0.0:
        return math.dist(p, a)
    s = min(max(float((p - a) @ ab) / length2, 0.0), 1.0)
    return math.dist(p, a + s * ab)
