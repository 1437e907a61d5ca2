"""The paper's Projected-Gradient resolver (eqs. 3–7)."""

from __future__ import annotations

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError, check_nonnegative, check_open_unit
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.redundancy import _kernels as K
from mm_phri_env.redundancy.activation import GAMMA_MIN, M_A, check_activation_params
from mm_phri_env.redundancy.base import KernelResolver

SECONDARY_MODES = {"simple": K.SECONDARY_SIMPLE, "dynamic": K.SECONDARY_DYNAMIC}


class ProjectedGradient(KernelResolver):
    """q̇ = J_w⁺ ẋ + (I − J_wm⁺ J) k₀ ∇m with manipulability-driven weights.

    The primary weights W = diag((1 − γ) I_np, γ I_nm) keep the platform still while the arm's
    manipulability m is high (γ small) and hand the motion to it as m falls towards m_a (γ → 1).
    The null-space term climbs the gradient of m; its oblique projector uses W_m:

    * ``secondary="simple"``: W_m = diag(1 on platform joints, ε on arm joints).
    * ``secondary="dynamic"``: W_m = γ I (the plain pseudoinverse, the platform joins the null-space
      motion) while γ < ``dynamic_threshold``, otherwise ``simple`` (Experiment 3).

    Args:
        robot: The kinematic model.
        beta: β of eq. 7, in (0, 1).
        tau: τ of eq. 7, > 0.
        m_a: Minimum allowable manipulability, ≥ 0.
        secondary: ``"simple"`` or ``"dynamic"``.
        secondary_gain: k₀ ≥ 0 scaling ∇m (0 switches the null-space term off).
        epsilon: Arm weight ε of the simple secondary weights, in (0, 1).
        dynamic_threshold: γ below which the dynamic weights apply, in (0, 1).
        gamma_min: γ is clamped into [γ_min, 1 − γ_min].
        limit_speed: Scale q̇ uniformly to respect ``robot.qdot_max``.
        rcond: Relative singular-value cut-off of the pseudoinverses.

    Raises:
        InvalidParameterError: on any parameter outside its range.
    """

    name = "pg"

    def __init__(
        self,
        robot: Robot,
        *,
        beta: float,
        tau: float,
        m_a: float = M_A,
        secondary: str = "simple",
        secondary_gain: float = 1.0,
        epsilon: float = 1e-3,
        dynamic_threshold: float = 0.4,
        gamma_min: float = GAMMA_MIN,
        limit_speed: bool = False,
        rcond: float = 1e-12,
    ) -> None:
        check_activation_params(beta, tau, m_a, gamma_min)
        if not isinstance(secondary, str) or secondary not in SECONDARY_MODES:
            raise InvalidParameterError(
                f"secondary must be one of {', '.join(SECONDARY_MODES)}, got {secondary!r}"
            )
        self.beta = float(beta)
        self.tau = float(tau)
        self.m_a = float(m_a)
        self.secondary = secondary
        self.secondary_gain = check_nonnegative("secondary_gain", secondary_gain)
        self.epsilon = check_open_unit("epsilon", epsilon)
        self.dynamic_threshold = check_open_unit("dynamic_threshold", dynamic_threshold)
        self.gamma_min = float(gamma_min)
        super().__init__(robot, limit_speed=limit_speed, rcond=rcond)

    def _configure(self, params: np.ndarray, opts: np.ndarray) -> None:
        opts[K.O_PG] = 1
        opts[K.O_SECONDARY] = SECONDARY_MODES[self.secondary]
        params[K.P_BETA] = self.beta
        params[K.P_LOG_BETA] = np.log(self.beta)
        params[K.P_TAU] = self.tau
        params[K.P_MA] = self.m_a
        params[K.P_GMIN] = self.gamma_min
        params[K.P_EPS] = self.epsilon
        params[K.P_K0] = self.secondary_gain
        params[K.P_DYN] = self.dynamic_threshold

    def __repr__(self) -> str:
        return (
            f"ProjectedGradient(robot={self.robot.name!r}, beta={self.beta}, tau={self.tau}, "
            f"m_a={self.m_a}, secondary={self.secondary!r}, k0={self.secondary_gain}, "
            f"epsilon={self.epsilon}, limit_speed={self.limit_speed})"
        )
