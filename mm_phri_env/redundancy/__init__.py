"""Redundancy resolution: manipulability, activation, weighted pseudoinverses and resolvers."""

from mm_phri_env.redundancy.activation import (
    GAMMA_MIN,
    M_A,
    activation,
    primary_weights,
    secondary_weights,
)
from mm_phri_env.redundancy.base import Resolver, Solution
from mm_phri_env.redundancy.manipulability import manipulability, manipulability_gradient
from mm_phri_env.redundancy.presets import PRESETS, make_resolver, preset_names
from mm_phri_env.redundancy.projected_gradient import ProjectedGradient
from mm_phri_env.redundancy.pseudoinverse import Pseudoinverse, weighted_pinv

__all__ = [
    "GAMMA_MIN",
    "M_A",
    "PRESETS",
    "ProjectedGradient",
    "Pseudoinverse",
    "Resolver",
    "Solution",
    "activation",
    "make_resolver",
    "manipulability",
    "manipulability_gradient",
    "preset_names",
    "primary_weights",
    "secondary_weights",
    "weighted_pinv",
]
