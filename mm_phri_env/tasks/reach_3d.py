"""Reaching in space: a target drawn around the platform, inside or beyond the arm's reach."""

from __future__ import annotations

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError, check_positive
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.base import Task
from mm_phri_env.tasks.edge_and_back import EDGE_ACCEL, EDGE_SPEED
from mm_phri_env.tasks.trajectories import Reference, waypoint_path


class RandomReach3DTask(Task):
    """Bring the end effector to a random point in space, orientation held; a straight trapezoid.

    Each episode starts at the robot's home pose. The target lies at a horizontal distance from the
    arm's base drawn uniformly in ``[min_radius, max_radius]``, at a uniformly drawn bearing, and at
    a height uniform in ``[min_height, max_height]``; the defaults span targets well inside the
    UR10e's 1.3 m reach and up to about 1 m beyond it, so some reaches need the platform.

    Args:
        min_radius: Smallest horizontal target distance from the arm's base [m].
        max_radius: Largest one [m].
        min_height: Lowest target height above the floor [m].
        max_height: Highest one [m].
        speed: Peak speed of the intended path [m/s].
        accel: Its acceleration [m/s²].
        tolerance: Distance counting as "reached" [m].
        lost_distance: Distance from the path (near the point reached) that ends the episode [m].

    Raises:
        InvalidParameterError: on a value outside its range or an empty interval.
    """

    name = "random-reach-3d"
    layouts = ("spatial",)

    def __init__(self, min_radius: float = 0.4, max_radius: float = 2.2, min_height: float = 0.8,
                 max_height: float = 1.5, speed: float = EDGE_SPEED, accel: float = EDGE_ACCEL,
                 tolerance: float = 0.05, lost_distance: float = 0.75) -> None:
        super().__init__(tolerance, lost_distance, speed, accel)
        self.min_radius = check_positive("min_radius", min_radius)
        self.max_radius = check_positive("max_radius", max_radius)
        self.min_height = check_positive("min_height", min_height)
        self.max_height = check_positive("max_height", max_height)
        if self.max_radius <= self.min_radius:
            raise InvalidParameterError(
                f"max_radius ({max_radius}) must exceed min_radius ({min_radius})")
        if self.max_height <= self.min_height:
            raise InvalidParameterError(
                f"max_height ({max_height}) must exceed min_height ({min_height})")
        self.target: np.ndarray | None = None

    def _draw(self, robot: Robot, control_dt: float,
              rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        q0 = robot.home_q.copy()
        pose0 = robot.task_pose(q0)
        base = robot.base_position(q0)
        r = rng.uniform(self.min_radius, self.max_radius)
        a = rng.uniform(-np.pi, np.pi)
        z = rng.uniform(self.min_height, self.max_height)
        self.target = np.array([base[0] + r * np.cos(a), base[1] + r * np.sin(a), z])
        ref = waypoint_path([pose0[:3], self.target], control_dt, self.speed, self.accel,
                            orientation=pose0[3:])
        return q0, ref
