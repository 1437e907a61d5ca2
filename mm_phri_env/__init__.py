"""mm-phri-env: mobile-manipulator redundancy resolution for physical human-robot interaction."""

from mm_phri_env import control, exceptions, kinematics, redundancy, rewards, sim, tasks
from mm_phri_env.control import AdmittanceController, AdmittanceParams, ForceTorqueSensor
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.redundancy import make_resolver, manipulability, manipulability_gradient

__version__ = "0.1.0"

import gymnasium as _gym

#: Steps before TimeLimit truncates an episode of PlanarMM-v0 (50 s at the default 100 Hz).
PLANAR_MAX_EPISODE_STEPS = 5000
#: Steps before TimeLimit truncates an episode of MobileUR10e-v0 (30 s at the default 100 Hz).
UR10E_MAX_EPISODE_STEPS = 3000

if "mm_phri_env/PlanarMM-v0" not in _gym.registry:
    _gym.register(
        id="mm_phri_env/PlanarMM-v0",
        entry_point="mm_phri_env.envs.planar:PlanarMMEnv",
        vector_entry_point="mm_phri_env.envs.vector:make_planar_vector",
        max_episode_steps=PLANAR_MAX_EPISODE_STEPS,
        # the env refuses a step before reset itself, with the same error wrapped or not
        order_enforce=False,
    )
if "mm_phri_env/MobileUR10e-v0" not in _gym.registry:
    _gym.register(
        id="mm_phri_env/MobileUR10e-v0",
        entry_point="mm_phri_env.envs.mobile_ur10e:MobileUR10eEnv",
        vector_entry_point="mm_phri_env.envs.vector:make_mobile_ur10e_vector",
        max_episode_steps=UR10E_MAX_EPISODE_STEPS,
        order_enforce=False,
    )

__all__ = [
    "PLANAR_MAX_EPISODE_STEPS",
    "UR10E_MAX_EPISODE_STEPS",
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
