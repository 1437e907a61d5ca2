"""Redundancy resolution: manipulability, activation, weighted pseudoinverses and resolvers."""

from mm_phri_env.redundancy.activation import (
    GAMMA_MIN,
    M_A,
    activation,
    primary_weights,
    secondary_weights,
)
from mm_phri_env.redundancy.base import KernelResolver, Resolver, Solution, limit_speeds
from mm_phri_env.redundancy.manipulability import manipulability, manipulability_gradient
from mm_phri_env.redundancy.presets import (
    PRESETS,
    make_resolver,
    preset_names,
    register_resolver,
    resolver_names,
    unregister_resolver,
)
from mm_phri_env.redundancy.projected_gradient import ProjectedGradient
from mm_phri_env.redundancy.pseudoinverse import Pseudoinverse, weighted_pinv

__all__ = [
    "GAMMA_MIN",
    "M_A",
    "PRESETS",
    "KernelResolver",
    "ProjectedGradient",
    "Pseudoinverse",
    "Resolver",
    "Solution",
    "activation",
    "limit_speeds",
    "make_resolver",
    "manipulability",
    "manipulability_gradient",
    "preset_names",
    "primary_weights",
    "register_resolver",
    "resolver_names",
    "secondary_weights",
    "unregister_resolver",
    "weighted_pinv",
]
