"""Gymnasium environments."""

from mm_phri_env.envs.base import MMPhriEnv
from mm_phri_env.envs.mobile_ur10e import MobileUR10eEnv
from mm_phri_env.envs.planar import PlanarMMEnv

__all__ = ["MMPhriEnv", "MobileUR10eEnv", "PlanarMMEnv"]
