"""mm-phri-env: mobile-manipulator redundancy resolution for physical human-robot interaction."""

from mm_phri_env import control, exceptions, kinematics, redundancy, rewards, sim, tasks
from mm_phri_env.control import AdmittanceController, AdmittanceParams, ForceTorqueSensor
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.redundancy import make_resolver, manipulability, manipulability_gradient

__version__ = "0.2.0"

import gymnasium as _gym

# No TimeLimit wrapper: each env truncates its own episodes at the task's time limit
# (Task.time_limit: the path at a slow person's pace, with a margin), which depends on the path.

if "mm_phri_env/PlanarMM-v0" not in _gym.registry:
    _gym.register(
        id="mm_phri_env/PlanarMM-v0",
        entry_point="mm_phri_env.envs.planar:PlanarMMEnv",
        vector_entry_point="mm_phri_env.envs.vector:make_planar_vector",
        # the env refuses a step before reset itself, with the same error wrapped or not
        order_enforce=False,
    )
if "mm_phri_env/MobileUR10e-v0" not in _gym.registry:
    _gym.register(
        id="mm_phri_env/MobileUR10e-v0",
        entry_point="mm_phri_env.envs.mobile_ur10e:MobileUR10eEnv",
        vector_entry_point="mm_phri_env.envs.vector:make_mobile_ur10e_vector",
        order_enforce=False,
    )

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
    "rewards",
    "sim",
    "tasks",
]
