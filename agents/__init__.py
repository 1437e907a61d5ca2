"""Simulated operators that push the robot's end effector."""

from agents.base import Operator
from agents.trajectory import TrajectoryOperator

__all__ = ["Operator", "TrajectoryOperator"]
