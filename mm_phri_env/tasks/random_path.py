"""Random paths with corners, and a mix of tasks drawn per episode."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.base import Task
from mm_phri_env.tasks.edge_and_back import EDGE_ACCEL, EDGE_SPEED
from mm_phri_env.tasks.reach import planar_start
from mm_phri_env.tasks.trajectories import PAPER_ACCEL, PAPER_SPEED, Reference, waypoint_path


class RandomPathTask(Task):
    """Follow a random path of straight segments with corners, orientation held.

    Each episode draws ``min_segments``–``max_segments`` segments (uniformly) from the robot's
    start: planar robots start as in ``random-reach`` and take segments of 0.5–2.5 m at the
    paper's speed; spatial robots start at home and take segments of 0.3–1.0 m at the
    edge-and-back speed, each corner at a height in [0.8, 1.5] m. Each segment turns from the
    last by 45°–150° (either side, uniformly), the range of the paper's rectangle (90° corners,
    a 135° reversal). The path stops at every corner (a rest-to-rest trapezoid per segment).

    Args:
        min_segments: Fewest segments, ≥ 2 (at least one corner).
        max_segments: Most segments, ≥ min_segments.
        tolerance: Distance counting as "reached" [m].
        lost_distance: Distance from the path (near the point reached) that ends the episode [m]
            (default: 1.5 planar, 0.75 spatial, as the other tasks of each layout).

    Raises:
        InvalidParameterError: on a value outside its range.
    """

    name = "random-path"
    layouts = ("planar", "spatial")

    def __init__(self, min_segments: int = 2, max_segments: int = 5, tolerance: float = 0.05,
                 lost_distance: float | None = None) -> None:
        super().__init__(tolerance, 1.5 if lost_distance is None else lost_distance)
        self._lost_given = lost_distance is not None
        for label, v in (("min_segments", min_segments), ("max_segments", max_segments)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 2:
                raise InvalidParameterError(f"{label} must be an integer >= 2, got {v!r}")
        if max_segments < min_segments:
            raise InvalidParameterError(
                f"max_segments ({max_segments}) must be >= min_segments ({min_segments})")
        self.min_segments, self.max_segments = int(min_segments), int(max_segments)

    def _draw(self, robot: Robot, control_dt: float,
              rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        count = int(rng.integers(self.min_segments, self.max_segments + 1))
        turns = rng.uniform(np.radians(45.0), np.radians(150.0), count) * rng.choice([-1.0, 1.0], count)
        if robot.pose_layout == "planar":
            heading = np.pi / 2
            q0, start = planar_start(robot, heading, rng)
            lengths = rng.uniform(0.5, 2.5, count)
            direction = rng.uniform(-np.pi, np.pi)
            points = [start]
            for k in range(count):
                direction = direction + (turns[k] if k else 0.0)
                points.append(points[-1] + lengths[k] * np.array([np.cos(direction), np.sin(direction)]))
            self.speed, self.accel = PAPER_SPEED, PAPER_ACCEL
            ref = waypoint_path(points, control_dt, self.speed, self.accel, orientation=heading)
            return q0, ref
        if not self._lost_given:
            self.lost_distance = 0.75
        q0 = robot.home_q.copy()
        pose0 = robot.task_pose(q0)
        lengths = rng.uniform(0.3, 1.0, count)
        heights = rng.uniform(0.8, 1.5, count)
        direction = rng.uniform(-np.pi, np.pi)
        points = [pose0[:3]]
        for k in range(count):
            direction = direction + (turns[k] if k else 0.0)
            step = lengths[k] * np.array([np.cos(direction), np.sin(direction)])
            points.append(np.array([points[-1][0] + step[0], points[-1][1] + step[1], heights[k]]))
        self.speed, self.accel = EDGE_SPEED, EDGE_ACCEL
        ref = waypoint_path(points, control_dt, self.speed, self.accel, orientation=pose0[3:])
        return q0, ref


#: The default members of a task mix per pose layout: reaches and paths with corners.
DEFAULT_MIX = {"planar": ("random-reach", "random-path"), "spatial": ("random-reach-3d", "random-path")}


class TaskMix(Task):
    """A task drawn per episode from several (uniformly, from the episode's generator).

    For training a person that carries over: by default random reaches and random paths with
    corners (:data:`DEFAULT_MIX`: ``random-reach`` or ``random-reach-3d`` by the robot's layout,
    and ``random-path``). Tolerance and lost distance are each drawn task's own.

    Args:
        tasks: Names of registered tasks (at least one; see :func:`~mm_phri_env.tasks.make_task`),
            or None for the default of the robot's layout.

    Raises:
        UnknownNameError: on an unknown task name.
        InvalidParameterError: on no task, or tasks that share no pose layout.
    """

    name = "mix"

    def __init__(self, tasks: Sequence[str] | None = None) -> None:
        super().__init__()
        self.current: Task | None = None
        self._given = tasks is not None
        self.members: list[Task] = []
        if tasks is None:
            self.layouts = ("planar", "spatial")
            return
        self.members = self._build([tasks] if isinstance(tasks, str) else list(tasks))
        layouts = tuple(lay for lay in ("planar", "spatial")
                        if all(lay in m.layouts for m in self.members))
        if not layouts:
            raise InvalidParameterError(f"the tasks {list(tasks)} share no pose layout")
        self.layouts = layouts

    def _build(self, names: list[str]) -> list[Task]:
        from mm_phri_env.tasks import TASKS

        if not names:
            raise InvalidParameterError("a task mix needs at least one task")
        for n in names:
            if not isinstance(n, str) or n not in TASKS or n == self.name:
                raise UnknownNameError("task", n, [t for t in TASKS if t != self.name])
        return [TASKS[n]() for n in names]

    def check_robot(self, robot: Robot) -> None:
        """Refuse a robot every member does not support (the default members follow its layout)."""
        super().check_robot(robot)
        if not self._given:
            names = list(DEFAULT_MIX[robot.pose_layout])
            if [m.name for m in self.members] != names:
                self.members = self._build(names)
        for m in self.members:
            m.check_robot(robot)

    def _draw(self, robot: Robot, control_dt: float,
              rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        task = self.members[int(rng.integers(len(self.members)))]
        q0, ref = task._draw(robot, control_dt, rng)
        self.current = task
        self.tolerance, self.lost_distance = task.tolerance, task.lost_distance
        self.speed, self.accel = task.speed, task.accel
        return q0, ref
