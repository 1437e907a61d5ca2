"""The plants: the protocol, MuJoCo and kinematic plants, MJCF models and platform base models."""

from mm_phri_env.sim.base_models import BaseModel, IdealBase, LaggedBase
from mm_phri_env.sim.base_registry import BASE_MODELS, make_base_model
from mm_phri_env.sim.kinematic_plant import KinematicPlant
from mm_phri_env.sim.mobile_ur10e_plant import MobileUR10ePlant
from mm_phri_env.sim.mujoco_plant import ASSETS_DIR, MujocoPlant, PlanarPlant
from mm_phri_env.sim.plant import Plant
from mm_phri_env.sim.swerve import SwerveBase

__all__ = [
    "ASSETS_DIR",
    "BASE_MODELS",
    "BaseModel",
    "IdealBase",
    "KinematicPlant",
    "LaggedBase",
    "MobileUR10ePlant",
    "MujocoPlant",
    "PlanarPlant",
    "Plant",
    "SwerveBase",
    "make_base_model",
]
