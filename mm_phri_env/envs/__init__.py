"""Gymnasium environments."""

from mm_phri_env.envs.base import MMPhriEnv
from mm_phri_env.envs.planar import PlanarMMEnv

__all__ = ["MMPhriEnv", "PlanarMMEnv"]
