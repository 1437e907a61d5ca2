"""Gymnasium environments."""

from mm_phri_env.envs.base import EPISODE_INFO_KEYS, MMPhriEnv, episode_info
from mm_phri_env.envs.mobile_ur10e import MobileUR10eEnv
from mm_phri_env.envs.planar import PlanarMMEnv

__all__ = ["EPISODE_INFO_KEYS", "MMPhriEnv", "MobileUR10eEnv", "PlanarMMEnv", "episode_info"]
