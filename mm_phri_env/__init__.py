"""mm-phri-env: mobile-manipulator redundancy resolution for physical human-robot interaction."""

from mm_phri_env import control, exceptions, kinematics, redundancy, tasks
from mm_phri_env.control import AdmittanceController, AdmittanceParams, ForceTorqueSensor
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.redundancy import make_resolver, manipulability, manipulability_gradient

__version__ = "0.1.0"

__all__ = [
    "AdmittanceController",
    "AdmittanceParams",
    "ForceTorqueSensor",
    "control",
    "exceptions",
    "kinematics",
    "make_resolver",
    "manipulability",
    "manipulability_gradient",
    "mobile_ur10e",
    "planar_2p3r",
    "redundancy",
    "tasks",
]
