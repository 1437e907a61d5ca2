"""What the simulated person is trying to do: a reference path, a target, progress and success."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.trajectories import Reference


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
        window = ref.pose[self._reached : min(self._reached + 200, last) + 1, :2]
        dist = np.linalg.norm(window - ee_pose[:2], axis=1)
        close = np.nonzero(dist < self.tolerance)[0]
        if close.size:
            self._reached = self._reached + int(close[-1])
        err = float(np.linalg.norm(ref.pose[k, :2] - ee_pose[:2]))
        final = float(np.linalg.norm(ref.pose[last, :2] - ee_pose[:2]))
        success = self._reached >= last and final < self.tolerance
        return TaskStatus(
            target=ref.pose[k].copy(),
            progress=self._reached / max(last, 1),
            success=bool(success),
            lost=err > self.lost_distance,
            error=err,
        )
