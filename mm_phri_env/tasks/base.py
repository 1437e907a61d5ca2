"""What the simulated person is trying to do: a reference path, a target, progress and success."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.trajectories import Reference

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

    Subclasses draw their path in :meth:`reset`; the base class tracks progress along it. Progress
    is the furthest reference sample the end effector has come within ``tolerance`` of (searching
    a short window ahead, so a path that crosses itself is followed in order), over the path length.
    """

    name: str = "task"

    def __init__(self, tolerance: float = 0.05, lost_distance: float = 1.5) -> None:
        self.tolerance = float(tolerance)
        self.lost_distance = float(lost_distance)
        self.reference: Reference | None = None
        self.start_q: np.ndarray | None = None
        self._reached = 0
        self._step = 0

    @abstractmethod
    def _draw(self, robot: Robot, dt: float, rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        """Return the default start configuration (n,) and the intended path for this episode."""

    def reset(self, robot: Robot, dt: float, rng: np.random.Generator) -> Reference:
        """Draw this episode's path; returns the :class:`Reference` the operator is told about."""
        self.start_q, self.reference = self._draw(robot, dt, rng)
        self._x = np.ascontiguousarray(self.reference.pose[:, 0])
        self._y = np.ascontiguousarray(self.reference.pose[:, 1])
        self._reached = 0
        self._step = 0
        return self.reference

    def update(self, ee_pose: np.ndarray) -> TaskStatus:
        """Advance one control step with the end effector at ``ee_pose`` (x, y, φ)."""
        ref = self.reference
        assert ref is not None, "reset() first"
        self._step += 1
        last = ref.pose.shape[0] - 1
        k = min(self._step, last)
        ex, ey = float(ee_pose[0]), float(ee_pose[1])
        a, b = self._reached, min(self._reached + _LOOK_AHEAD, last) + 1
        dx = self._x[a:b] - ex
        dy = self._y[a:b] - ey
        close = np.flatnonzero(dx * dx + dy * dy < self.tolerance**2)
        if close.size:
            self._reached = a + int(close[-1])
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
