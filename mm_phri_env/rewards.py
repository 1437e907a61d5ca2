"""Reward terms as pure functions; environments weight them and report each in ``info``.

Every function returns an unweighted term with a documented range; the environment multiplies it
by its weight and puts the product in ``info["reward_<name>"]`` (flat keys, as Gymnasium's MuJoCo
envs report ``reward_ctrl``), whose values sum to the reward; :func:`components` gathers them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from mm_phri_env._validation import as_real_array
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    InvalidTypeError,
    NonFiniteInputError,
    check_nonnegative,
    check_positive,
)

#: The reward terms, in the order they are summed (and of the weights).
REWARD_NAMES = ("progress", "completion", "platform", "manipulability", "effort")
#: Their keys in a step's ``info``: ``info["reward_progress"]`` and so on.
REWARD_KEYS = tuple(f"reward_{name}" for name in REWARD_NAMES)


def components(info: Mapping[str, Any]) -> dict[str, Any]:
    """The weighted reward terms of a step's ``info`` (single or batched), by name.

    Raises:
        InvalidParameterError: if ``info`` lacks a term (not a step's info of these envs).
    """
    missing = [k for k in REWARD_KEYS if k not in info]
    if missing:
        raise InvalidParameterError(
            f"info has no reward term {missing[0]!r}; a step's info holds {', '.join(REWARD_KEYS)}")
    return {name: info[key] for name, key in zip(REWARD_NAMES, REWARD_KEYS, strict=True)}


def progress(previous: float, current: float) -> float:
    """Task progress made this step: ``current − previous`` (both fractions in [0, 1]).

    Raises:
        InvalidParameterError: if a fraction is outside [0, 1].
    """
    for name, v in (("previous", previous), ("current", current)):
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
            raise InvalidTypeError(f"{name} progress must be a number in [0, 1], got {v!r}")
        if not 0.0 <= v <= 1.0:
            raise InvalidParameterError(f"{name} progress must lie in [0, 1], got {v}")
    return float(progress_unchecked(previous, current))


def completion(success: bool) -> float:
    """1 on the step the task is completed, else 0."""
    return 1.0 if success else 0.0


#: Platform speeds above this [m/s] are measured at a safe scale (their squares could overflow).
HUGE_SPEED = 1e150


def platform_motion(platform_velocity: np.ndarray, control_dt: float) -> float:
    """Minus the distance the platform was commanded to travel this step, ``−‖v_p‖·control_dt`` [m] (≤ 0)."""
    check_positive("control_dt", control_dt)
    v = _finite_vector("platform_velocity", platform_velocity)
    return float(platform_motion_unchecked(v, control_dt))


def manipulability_term(m: float, m_max: float, control_dt: float) -> float:
    """The arm's manipulability as a fraction of ``m_max``, times the period: in [0, control_dt] [s]."""
    check_positive("m_max", m_max)
    check_positive("control_dt", control_dt)
    check_nonnegative("m", m)
    return float(manipulability_term_unchecked(m, m_max, control_dt))


def effort(action: np.ndarray, control_dt: float) -> float:
    """Minus the squared normalised wrench times the period, ``−‖a‖²·control_dt`` (≤ 0): effort."""
    check_positive("control_dt", control_dt)
    action = _finite_vector("action", action)
    return float(effort_unchecked(action, control_dt))


# -- unchecked twins: the same formulas for validated input, one step (n,) or a batch (N, n) ------
# The reference path calls these; the step engine's finish stage (envs._step_kernels.finish_stage,
# row by row) does the same operations in the same order and is tested bitwise against
# them. Squares are summed with np.sum(v * v), not v @ v: BLAS's dot product rounds differently
# from a row sum in about one case in five.


def progress_unchecked(previous: Any, current: Any) -> Any:
    """Like :func:`progress` (no checks)."""
    return current - previous


def platform_motion_unchecked(platform_velocity: np.ndarray, control_dt: float) -> Any:
    """Like :func:`platform_motion` for finite velocities (..., n_p) (no checks).

    A speed above :data:`HUGE_SPEED` (possible only without speed limiting), whose square could
    overflow, is measured at a safe scale, ``max|v| · ‖v / max|v|‖``, so the term stays finite.
    """
    v = platform_velocity
    top = np.max(np.abs(v), axis=-1, initial=0.0)
    if not (top > HUGE_SPEED).any():
        return -np.sqrt(np.sum(v * v, axis=-1)) * control_dt
    huge = top > HUGE_SPEED
    unit = v / np.where(huge, top, 1.0)[..., None]
    norm = np.where(huge, top * np.sqrt(np.sum(unit * unit, axis=-1)),
                    np.sqrt(np.sum(np.where(huge[..., None], 0.0, v) ** 2, axis=-1)))
    return -norm * control_dt


def manipulability_term_unchecked(m: Any, m_max: float, control_dt: float) -> Any:
    """Like :func:`manipulability_term` for m ≥ 0 (scalar or (N,)) (no checks)."""
    return np.minimum(m / m_max, 1.0) * control_dt


def effort_unchecked(action: np.ndarray, control_dt: float) -> Any:
    """Like :func:`effort` for finite actions (..., n) (no checks)."""
    return -np.sum(action * action, axis=-1) * control_dt


def _finite_vector(name: str, value: object) -> np.ndarray:
    """A finite float64 vector (1-D), or a named error."""
    arr = as_real_array(name, value)
    if arr.ndim != 1:
        raise InvalidShapeError(f"{name} must be a vector, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(f"{name} contains NaN or inf: {arr!r}")
    return arr


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (all ≥ 0; penalties carry their sign in the term).

    Attributes:
        progress: Per unit of task progress (the whole task is worth this much).
        completion: Bonus on completing the task.
        platform: Per metre of commanded platform travel.
        manipulability: Per second spent at the maximal manipulability.
        effort: Per second of full-scale wrench in every axis, squared.
    """

    progress: float = 10.0
    completion: float = 10.0
    platform: float = 1.0
    manipulability: float = 0.1
    effort: float = 0.01

    def __post_init__(self) -> None:
        for f in fields(self):
            check_nonnegative(f"reward weight {f.name}", getattr(self, f.name))

    @classmethod
    def from_mapping(cls, weights: Mapping[str, float] | RewardWeights | None) -> RewardWeights:
        """Build from a dict of overrides (None: defaults).

        Raises:
            InvalidParameterError: on an unknown key or a negative weight.
        """
        if weights is None:
            return cls()
        if isinstance(weights, RewardWeights):
            return weights
        if not isinstance(weights, Mapping):
            raise InvalidParameterError(
                f"reward_weights must be a dict of weights, RewardWeights or None, got {weights!r}")
        valid = [f.name for f in fields(cls)]
        bad = sorted(set(weights) - set(valid))
        if bad:
            raise InvalidParameterError(
                f"unknown reward weight(s) {', '.join(bad)}; valid: {', '.join(valid)}")
        return cls(**weights)
