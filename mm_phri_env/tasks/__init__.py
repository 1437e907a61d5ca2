"""Tasks: reference paths and goals for the simulated operator."""

from __future__ import annotations

from typing import Any

from mm_phri_env.exceptions import UnknownNameError
from mm_phri_env.tasks.base import Task, TaskStatus
from mm_phri_env.tasks.path import PaperRectangleTask
from mm_phri_env.tasks.reach import RandomReachTask
from mm_phri_env.tasks.trajectories import (
    PAPER_WAYPOINTS,
    Reference,
    paper_rectangle,
    trapezoid,
    waypoint_path,
)

TASKS: dict[str, type[Task]] = {
    PaperRectangleTask.name: PaperRectangleTask,
    RandomReachTask.name: RandomReachTask,
}


def make_task(task: str | Task, **kwargs: Any) -> Task:
    """A task from its name (``paper-rectangle``, ``random-reach``) or an instance (returned as is).

    Raises:
        UnknownNameError: on an unknown name (the message lists the valid ones).
    """
    if isinstance(task, Task):
        return task
    if task not in TASKS:
        raise UnknownNameError("task", task, TASKS)
    return TASKS[task](**kwargs)


__all__ = [
    "PAPER_WAYPOINTS",
    "TASKS",
    "PaperRectangleTask",
    "RandomReachTask",
    "Reference",
    "Task",
    "TaskStatus",
    "make_task",
    "paper_rectangle",
    "trapezoid",
    "waypoint_path",
]
