"""A path through points the user gives, from the robot's home pose."""

from __future__ import annotations

import numpy as np

from mm_phri_env._validation import as_real_array
from mm_phri_env.exceptions import InvalidParameterError
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.base import Task
from mm_phri_env.tasks.trajectories import PAPER_ACCEL, PAPER_SPEED, Reference, waypoint_path


class WaypointsTask(Task):
    """Follow straight trapezoidal segments from the home end effector through given points.

    Works on both layouts: planar points (W, 2) [m] with a held heading φ [rad], or spatial
    points (W, 3) [m] with a held unit quaternion (w, x, y, z). The episode starts at the robot's
    home pose; the first segment runs from the home end-effector position to the first point.

    Args:
        points: The positions to pass through, (W, 2) or (W, 3), W ≥ 1.
        orientation: The orientation held along the path (a heading planar, a quaternion
            spatial); None: the home end effector's.
        speed: Peak speed of each segment [m/s].
        accel: Acceleration of each segment [m/s²].
        tolerance: Distance counting as "reached" [m].
        lost_distance: Distance from the path (near the point reached) that ends the episode [m].

    Raises:
        InvalidParameterError: if the points are not a finite (W, 2) or (W, 3) array, or on a
            robot of the other layout at reset.
    """

    name = "waypoints"

    def __init__(self, points: object, orientation: object = None, speed: float = PAPER_SPEED,
                 accel: float = PAPER_ACCEL, tolerance: float = 0.05,
                 lost_distance: float = 1.5) -> None:
        super().__init__(tolerance, lost_distance, speed, accel)
        pts = as_real_array("points", points)
        if pts.ndim == 1:
            pts = pts[None]
        if pts.ndim != 2 or pts.shape[1] not in (2, 3) or pts.shape[0] < 1 or not np.isfinite(pts).all():
            raise InvalidParameterError(
                f"points must be a finite (W, 2) planar or (W, 3) spatial array, got {points!r}")
        self.points = pts
        self.layouts = ("planar",) if pts.shape[1] == 2 else ("spatial",)
        self.orientation = None if orientation is None else as_real_array("orientation", orientation)
        if self.orientation is not None:  # checked now, not at the first reset
            waypoint_path(np.zeros((2, pts.shape[1])), 0.01, orientation=self.orientation)

    def _draw(self, robot: Robot, control_dt: float,
              rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        del rng
        q0 = robot.home_q.copy()
        pose0 = robot.task_pose(q0)
        d = robot.n_position
        held = self.orientation if self.orientation is not None else (
            float(pose0[2]) if d == 2 else pose0[3:])
        ref = waypoint_path([pose0[:d], *self.points], control_dt, self.speed, self.accel, orientation=held)
        return q0, ref
