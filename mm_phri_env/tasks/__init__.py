"""Tasks: reference paths and goals for the simulated operator."""

from mm_phri_env.tasks.trajectories import (
    PAPER_WAYPOINTS,
    Reference,
    paper_rectangle,
    trapezoid,
    waypoint_path,
)

__all__ = ["PAPER_WAYPOINTS", "Reference", "paper_rectangle", "trapezoid", "waypoint_path"]
