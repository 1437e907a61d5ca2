"""The activation γ(m) (eq. 7) and the weight matrices built from it (eq. 6 and the secondary task)."""

from __future__ import annotations

import numpy as np

from mm_phri_env._validation import as_real_array
from mm_phri_env.exceptions import (
    InvalidParameterError,
    check_nonnegative,
    check_open_unit,
    check_positive,
)

#: Default clamp of γ into [γ_min, 1 − γ_min], keeping W positive definite at and beyond m_a.
GAMMA_MIN = 1e-6
#: Minimum allowable manipulability of the paper [same unit as m].
M_A = 1e-5


def check_activation_params(beta: float, tau: float, m_a: float, gamma_min: float) -> None:
    """Validate the activation parameters.

    Raises:
        InvalidParameterError: if β ∉ (0, 1), τ ≤ 0, m_a < 0 or γ_min ∉ (0, 0.5).
    """
    check_open_unit("beta", beta)
    check_positive("tau", tau)
    check_nonnegative("m_a", m_a)
    if not 0.0 < float(gamma_min) < 0.5:
        raise InvalidParameterError(f"gamma_min must lie in (0, 0.5), got {gamma_min!r}")


def activation(
    m: object, beta: float, tau: float, m_a: float = M_A, gamma_min: float = GAMMA_MIN
) -> np.ndarray:
    """γ = β^((m − m_a)/τ), clamped into [γ_min, 1 − γ_min].

    High manipulability gives γ → 0 (arm cheap, platform expensive); m → m_a gives γ → 1. For
    m < m_a eq. 7 would exceed 1 and make the platform weight 1 − γ negative; the clamp prevents it.

    Args:
        m: Manipulability, any shape (≥ 0).
        beta: Base of the exponential, in (0, 1).
        tau: Scale of m, > 0.
        m_a: Minimum allowable manipulability, ≥ 0.
        gamma_min: Clamp margin, in (0, 0.5).

    Returns:
        γ with the shape of ``m``.

    Raises:
        InvalidParameterError: on a parameter outside its range.
    """
    check_activation_params(beta, tau, m_a, gamma_min)
    m_arr = as_real_array("m", m)
    if not np.isfinite(m_arr).all() or np.any(m_arr < 0):
        raise InvalidParameterError(f"m must be finite and >= 0, got {m!r}")
    gamma = np.power(beta, (m_arr - m_a) / tau)
    return np.clip(gamma, gamma_min, 1.0 - gamma_min)


def primary_weights(gamma: object, n_platform: int, n_arm: int) -> np.ndarray:
    """Diagonal of W = diag((1 − γ) I_np, γ I_nm) (eq. 6), shape (..., n_platform + n_arm).

    A larger weight makes that joint more expensive, i.e. used less.

    Raises:
        InvalidParameterError: if γ is not finite or outside [0, 1] (eq. 7 gives γ ∈ [0, 1]; the
            weights would turn negative), or a count is not a non-negative integer.
    """
    g = as_real_array("gamma", gamma)
    if not np.isfinite(g).all() or np.any(g < 0.0) or np.any(g > 1.0):
        raise InvalidParameterError(f"gamma must lie in [0, 1], got {gamma!r}")
    for name, count in (("n_platform", n_platform), ("n_arm", n_arm)):
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
            raise InvalidParameterError(f"{name} must be an integer >= 0, got {count!r}")
    g = g[..., None]
    return np.concatenate(
        [np.broadcast_to(1.0 - g, (*g.shape[:-1], n_platform)),
         np.broadcast_to(g, (*g.shape[:-1], n_arm))],
        axis=-1,
    )


def secondary_weights(
    gamma: object,
    n_platform: int,
    n_arm: int,
    secondary: str = "simple",
    epsilon: float = 1e-3,
    dynamic_threshold: float = 0.4,
) -> np.ndarray:
    """Diagonal of the secondary-task weights W_m, shape (..., n_platform + n_arm).

    ``simple``: 1 for platform joints and ε for arm joints, so the arm carries the null-space motion.
    ``dynamic`` (Experiment 3): every joint gets γ while γ < ``dynamic_threshold`` (the platform joins
    the null-space motion), otherwise ``simple``.

    Raises:
        InvalidParameterError: on an unknown mode or ε ∉ (0, 1).
    """
    check_open_unit("epsilon", epsilon)
    g = np.asarray(gamma, dtype=np.float64)[..., None]
    simple = np.concatenate([np.ones(n_platform), np.full(n_arm, epsilon)])
    if secondary == "simple":
        return np.broadcast_to(simple, (*g.shape[:-1], n_platform + n_arm)).copy()
    if secondary == "dynamic":
        return np.where(g < dynamic_threshold, np.broadcast_to(g, (*g.shape[:-1], simple.size)),
                        simple)
    raise InvalidParameterError(
        f"secondary must be one of 'simple', 'dynamic', got {secondary!r}"
    )
