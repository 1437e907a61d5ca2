"""Reaching tasks: a target drawn inside or beyond the arm's reach."""

from __future__ import annotations

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError, check_positive
from mm_phri_env.kinematics.planar_ik import planar_arm_ik
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.base import Task
from mm_phri_env.tasks.trajectories import PAPER_ACCEL, PAPER_SPEED, Reference, waypoint_path


def planar_start(robot: Robot, heading: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A start configuration drawn around the paper's start, and its wrist position.

    The wrist lies 1.0–2.1 m from the arm's base (inside its [0.3, 2.3] m), in the quarter-turns
    either side of +y, elbow up or down at random; the platform is at the origin.
    """
    r0 = rng.uniform(1.0, 2.1)
    a0 = rng.uniform(np.pi / 4, 3 * np.pi / 4)
    start = np.array([r0 * np.cos(a0), r0 * np.sin(a0) + 0.7])
    q0 = planar_arm_ik(robot, start, heading, elbow="up" if rng.random() < 0.5 else "down")
    return q0, start


class RandomReachTask(Task):
    """Bring the end effector to a random target, heading held; the path is a straight trapezoid.

    Each episode starts with the platform at the origin and the arm at a pose drawn around the
    paper's start (wrist 1.0–2.1 m from the base, heading +y). The target
    lies at a distance from the platform's start drawn uniformly in ``[min_radius, max_radius]``;
    the defaults span targets well inside the arm's 3.0 m reach and up to 2 m beyond it.

    Args:
        min_radius: Smallest target distance from the platform start [m].
        max_radius: Largest target distance [m].
        speed: Peak speed of the intended path [m/s].
        accel: Its acceleration [m/s²].
        tolerance: Distance counting as "reached" [m].
        lost_distance: Distance from the path (near the point reached) that ends the episode [m].
    """

    name = "random-reach"
    layouts = ("planar",)

    def __init__(self, min_radius: float = 0.8, max_radius: float = 5.0,
                 speed: float = PAPER_SPEED, accel: float = PAPER_ACCEL,
                 tolerance: float = 0.05, lost_distance: float = 1.5) -> None:
        super().__init__(tolerance, lost_distance, speed, accel)
        self.min_radius = check_positive("min_radius", min_radius)
        self.max_radius = check_positive("max_radius", max_radius)
        if self.max_radius <= self.min_radius:
            raise InvalidParameterError(
                f"max_radius ({max_radius}) must exceed min_radius ({min_radius})")
        self.target: np.ndarray | None = None

    def _draw(self, robot: Robot, control_dt: float,
              rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        heading = np.pi / 2
        q0, start = planar_start(robot, heading, rng)
        r = rng.uniform(self.min_radius, self.max_radius)
        a = rng.uniform(-np.pi, np.pi)
        self.target = np.array([r * np.cos(a), r * np.sin(a)])
        ref = waypoint_path([start, self.target], control_dt, self.speed, self.accel, orientation=heading)
        return q0, ref
