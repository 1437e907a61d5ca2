"""The paper's physical experiment: push the end effector out past the arm's reach, then back."""

from __future__ import annotations

import numpy as np

from mm_phri_env._validation import as_real_array, check_int
from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, check_positive
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.base import Task
from mm_phri_env.tasks.trajectories import Reference, waypoint_path

#: Peak speed and acceleration of the push out and back [m/s], [m/s²] (assumed: a slow,
#: deliberate push, like the paper's videos).
EDGE_SPEED = 0.25
EDGE_ACCEL = 0.5


class EdgeAndBackTask(Task):
    """Drag the end effector straight out to the edge of the arm's workspace and back to the start.

    The paper's physical experiment (Sec. 4.2, Figure 8): the person pulls the UR10e's end effector
    towards the outer edge of its reachable workspace, so that the elbow stretches into its
    singularity and the platform must carry the motion, then pushes it back towards the base. The
    episode starts at the robot's home pose; the path runs from the home end-effector position
    ``distance`` metres along ``direction`` and back, ``repeats`` times, with the home orientation
    held and a rest of ``rest`` seconds at the start point between cycles (a repeated task in
    which fatigue builds during the pushes and recovers in the rests). With the defaults the outer
    point lies beyond what the stretched arm reaches from the platform's start.

    Args:
        distance: How far out the path goes [m], > 0.
        direction: World direction of the push (3,), normalised here; None: the horizontal
            direction from the arm's base to the home end effector.
        repeats: Number of out-and-back cycles, ≥ 1.
        rest: Time the path rests at the start point between cycles [s], ≥ 0.
        speed: Peak speed of each leg [m/s].
        accel: Acceleration of each leg [m/s²].
        tolerance: Distance counting as "reached" [m].
        lost_distance: Distance from the path (near the point reached) that ends the episode [m].

    Raises:
        InvalidParameterError: on a value outside its range or a zero direction.
    """

    name = "edge-and-back"
    layouts = ("spatial",)

    def __init__(self, distance: float = 0.9, direction: object = None, repeats: int = 1,
                 rest: float = 0.0, speed: float = EDGE_SPEED, accel: float = EDGE_ACCEL,
                 tolerance: float = 0.05, lost_distance: float = 0.75) -> None:
        super().__init__(tolerance, lost_distance, speed, accel)
        self.distance = check_positive("distance", distance)
        self.repeats = check_int("repeats", repeats, 1)
        if isinstance(rest, bool) or not isinstance(rest, int | float) or not 0 <= rest < 1e4:
            raise InvalidParameterError(f"rest must be a number of seconds in [0, 1e4), got {rest!r}")
        self.rest = float(rest)
        self.direction: np.ndarray | None = None
        if direction is not None:
            d = as_real_array("direction", direction)
            if d.shape != (3,) or not np.isfinite(d).all():
                raise InvalidShapeError(f"direction must be a finite (3,) vector, got {direction!r}")
            if np.linalg.norm(d) < 1e-9:
                raise InvalidParameterError("direction must not be the zero vector")
            self.direction = d / np.linalg.norm(d)

    def _draw(self, robot: Robot, control_dt: float,
              rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        del rng  # the push is fixed
        q0 = robot.home_q.copy()
        pose0 = robot.task_pose(q0)
        p0 = pose0[:3]
        if self.direction is None:
            out = p0 - robot.base_position(q0)
            out[2] = 0.0
            if np.linalg.norm(out) < 1e-9:
                raise InvalidParameterError(
                    "the home end effector is above the arm's base; give a direction")
            u = out / np.linalg.norm(out)
        else:
            u = self.direction
        p1 = p0 + self.distance * u
        points = [p0] + [p for _ in range(self.repeats) for p in (p1, p0)]
        dwell = [self.rest if 0 < i < len(points) - 1 and i % 2 == 0 else 0.0
                 for i in range(len(points))]
        ref = waypoint_path(points, control_dt, self.speed, self.accel, orientation=pose0[3:],
                            dwell=dwell)
        return q0, ref
