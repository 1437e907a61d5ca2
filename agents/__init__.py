"""Simulated operators that push the robot's end effector."""

from agents.base import Operator
from agents.fatigue import ThreeCompartmentFatigue
from agents.human import FEATURES, HumanModel, ScriptedOperator
from agents.intention import IntendedPath, minimum_jerk
from agents.learned import PolicyOperator
from agents.limb import HumanLimb, acting_features
from agents.population import PROFILES, load_population, sample_population, save_population
from agents.trajectory import TrajectoryOperator

__all__ = [
    "FEATURES",
    "PROFILES",
    "HumanLimb",
    "HumanModel",
    "IntendedPath",
    "Operator",
    "PolicyOperator",
    "ScriptedOperator",
    "ThreeCompartmentFatigue",
    "TrajectoryOperator",
    "acting_features",
    "load_population",
    "minimum_jerk",
    "sample_population",
    "save_population",
]
