"""Kinematic models: standard-DH chains and the paper's robots."""

from mm_phri_env.kinematics.chain import DHChain, DHJoint
from mm_phri_env.kinematics.robots import Robot, mobile_ur10e, planar_2p3r

__all__ = ["DHChain", "DHJoint", "Robot", "mobile_ur10e", "planar_2p3r"]
