"""Tasks: reference paths and goals for the simulated operator."""

from __future__ import annotations

from typing import Any

from mm_phri_env.exceptions import InvalidParameterError, InvalidTypeError, UnknownNameError
from mm_phri_env.tasks.base import Task, TaskStatus
from mm_phri_env.tasks.edge_and_back import EdgeAndBackTask
from mm_phri_env.tasks.path import PaperRectangleTask
from mm_phri_env.tasks.random_path import RandomPathTask, TaskMix
from mm_phri_env.tasks.reach import RandomReachTask
from mm_phri_env.tasks.reach_3d import RandomReach3DTask
from mm_phri_env.tasks.trajectories import (
    PAPER_WAYPOINTS,
    Reference,
    paper_rectangle,
    trapezoid,
    waypoint_path,
)
from mm_phri_env.tasks.waypoints import WaypointsTask

TASKS: dict[str, type[Task]] = {
    PaperRectangleTask.name: PaperRectangleTask,
    RandomReachTask.name: RandomReachTask,
    EdgeAndBackTask.name: EdgeAndBackTask,
    RandomReach3DTask.name: RandomReach3DTask,
    WaypointsTask.name: WaypointsTask,
    RandomPathTask.name: RandomPathTask,
    TaskMix.name: TaskMix,
}


def make_task(task: str | Task, **kwargs: Any) -> Task:
    """A task from its name or an instance (returned as is).

    Names: ``paper-rectangle``, ``random-reach`` (planar), ``edge-and-back``, ``random-reach-3d``
    (spatial), ``waypoints`` (either; needs ``points=``), ``random-path`` (either: random
    segments with corners), ``mix`` (either: a task drawn per episode from ``tasks=``, by
    default random-reach and random-path).

    Raises:
        UnknownNameError: on an unknown name (the message lists the valid ones).
        InvalidParameterError: on keyword arguments the task does not take, or bad values.
    """
    if isinstance(task, Task):
        return task
    if not isinstance(task, str) or task not in TASKS:
        raise UnknownNameError("task", task, TASKS)
    try:
        return TASKS[task](**kwargs)
    except InvalidTypeError:  # a value of the wrong kind, already named
        raise
    except TypeError as exc:  # unexpected or missing keyword arguments
        raise InvalidParameterError(f"bad arguments for task {task!r}: {exc}") from exc


__all__ = [
    "PAPER_WAYPOINTS",
    "TASKS",
    "EdgeAndBackTask",
    "PaperRectangleTask",
    "RandomPathTask",
    "RandomReach3DTask",
    "RandomReachTask",
    "Reference",
    "Task",
    "TaskMix",
    "TaskStatus",
    "WaypointsTask",
    "make_task",
    "paper_rectangle",
    "trapezoid",
    "waypoint_path",
]
