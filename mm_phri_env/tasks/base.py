"""What the simulated person is trying to do: a reference path, a target, progress and success."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError, check_positive
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.trajectories import PAPER_ACCEL, PAPER_SPEED, Reference, waypoint_path

#: How many reference samples ahead of the furthest one reached the progress search looks.
_LOOK_AHEAD = 100


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap an angle (or array) into [-π, π) [rad]."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class TaskStatus(NamedTuple):
    """The task's view of one step.

    Attributes:
        target: The pose the person is heading for now (3,) [m, m, rad].
        progress: Fraction of the task completed so far, in [0, 1].
        success: Whether the task is complete.
        lost: Whether the end effector is so far off the task that the episode cannot recover.
        error: Distance from the end effector to the current reference point [m].
    """

    target: np.ndarray
    progress: float
    success: bool
    lost: bool
    error: float


class Task(ABC):
    """A task on the planar robot: a start configuration and an intended path to follow.

    Subclasses draw their path in :meth:`_draw`; the base class tracks progress along it. Progress
    is the furthest reference sample the end effector has come within ``tolerance`` of (searching
    a short window ahead, so a path that crosses itself is followed in order), over the path length.

    Args:
        tolerance: Distance counting as "reached" [m], > 0.
        lost_distance: Distance from the current reference sample that makes the episode
            unrecoverable [m], > tolerance.
        speed: Peak speed of the intended path's segments [m/s], > 0.
        accel: Their acceleration [m/s²], > 0.

    Raises:
        InvalidParameterError: on a value outside its range.
    """

    name: str = "task"

    def __init__(self, tolerance: float = 0.05, lost_distance: float = 1.5,
                 speed: float = PAPER_SPEED, accel: float = PAPER_ACCEL) -> None:
        self.tolerance = check_positive("tolerance", tolerance)
        self.lost_distance = check_positive("lost_distance", lost_distance)
        if self.lost_distance <= self.tolerance:
            raise InvalidParameterError(
                f"lost_distance ({lost_distance}) must exceed tolerance ({tolerance})")
        self.speed = check_positive("speed", speed)
        self.accel = check_positive("accel", accel)
        self.reference: Reference | None = None
        self.start_q: np.ndarray | None = None
        self._reached = 0
        self._step = 0

    @abstractmethod
    def _draw(self, robot: Robot, dt: float, rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        """Return the default start configuration (n,) and the intended path for this episode."""

    def reset(self, robot: Robot, dt: float, rng: np.random.Generator) -> Reference:
        """Draw this episode's path; returns the :class:`Reference` the operator is told about."""
        self.start_q, ref = self._draw(robot, dt, rng)
        self._set_reference(ref)
        return ref

    def start_from(self, ee_pose: np.ndarray, dt: float) -> Reference:
        """Begin the path at ``ee_pose`` (x, y, φ) instead of the task's own start.

        When the end effector starts farther than ``tolerance`` from the path's first point (the
        env was given another start configuration), an approach segment from it to that point is
        put in front, with segment index −1 so the path's own segments keep their numbers.

        Returns:
            The (possibly extended) reference.
        """
        ref = self.reference
        assert ref is not None, "reset() first"
        if math.hypot(ref.pose[0, 0] - ee_pose[0], ref.pose[0, 1] - ee_pose[1]) <= self.tolerance:
            return ref
        heading = float(ref.pose[0, 2])
        approach = waypoint_path([ee_pose[:2], ref.pose[0, :2]], dt, self.speed, self.accel,
                                 orientation=heading)
        k = approach.pose.shape[0] - 1  # its last sample is the path's first
        joined = Reference(
            t=np.concatenate([approach.t[:k], ref.t + approach.t[k]]),
            pose=np.vstack([approach.pose[:k], ref.pose]),
            velocity=np.vstack([approach.velocity[:k], ref.velocity]),
            segment=np.concatenate([np.full(k, -1), ref.segment]),
        )
        self._set_reference(joined)
        return joined

    def _set_reference(self, ref: Reference) -> None:
        self.reference = ref
        self._x = np.ascontiguousarray(ref.pose[:, 0])
        self._y = np.ascontiguousarray(ref.pose[:, 1])
        self._reached = 0
        self._step = 0

    def status(self, ee_pose: np.ndarray) -> TaskStatus:
        """The task's view of the current step, without advancing it."""
        ref = self.reference
        assert ref is not None, "reset() first"
        last = ref.pose.shape[0] - 1
        k = min(self._step, last)
        ex, ey = float(ee_pose[0]), float(ee_pose[1])
        err = math.hypot(self._x[k] - ex, self._y[k] - ey)
        final = math.hypot(self._x[last] - ex, self._y[last] - ey)
        success = self._reached >= last and final < self.tolerance
        return TaskStatus(
            target=ref.pose[k].copy(),
            progress=self._reached / max(last, 1),
            success=bool(success),
            lost=err > self.lost_distance,
            error=err,
        )

    def update(self, ee_pose: np.ndarray) -> TaskStatus:
        """Advance one control step with the end effector at ``ee_pose`` (x, y, φ)."""
        assert self.reference is not None, "reset() first"
        self._step += 1
        last = self.reference.pose.shape[0] - 1
        ex, ey = float(ee_pose[0]), float(ee_pose[1])
        a, b = self._reached, min(self._reached + _LOOK_AHEAD, last) + 1
        dx = self._x[a:b] - ex
        dy = self._y[a:b] - ey
        close = np.flatnonzero(dx * dx + dy * dy < self.tolerance**2)
        if close.size:
            self._reached = a + int(close[-1])
        return self.status(ee_pose)
