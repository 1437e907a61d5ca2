"""The resolver interface and its result type.

A resolver maps a task velocity ẋ (from the admittance controller) to joint velocities q̇ of the
whole mobile manipulator. The family implemented here is

    q̇ = J_w⁺ ẋ + (I − J_wm⁺ J) k₀ ∇m                         (eq. 3)
    J_w⁺ = W^(-1/2) (J W^(-1/2))⁺                             (eq. 5)

with J the task rows of the Jacobian, W the primary weights (eq. 6) driven by the activation γ(m)
(eq. 7), W_m the secondary weights and ∇m the gradient of the arm's manipulability (eq. 4). MPP is
the member with W ∝ I and no secondary term. Optional joint-speed limiting multiplies q̇ by one
factor s ∈ (0, 1] so its direction is kept.

Resolvers never see MuJoCo: they work from the robot's DH model, as they would on a real robot.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from mm_phri_env._validation import as_real_array
from mm_phri_env.exceptions import (
    InvalidShapeError,
    InvalidTypeError,
    NonFiniteInputError,
    check_instance,
    check_positive,
)
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.redundancy import _kernels as K
from mm_phri_env.redundancy import _soa_kernels as _soa

#: The error for a task velocity whose joint velocities do not fit in a float.
UNFIT_MESSAGE = "the joint velocities for this xdot do not fit in a float; enable limit_speed"


class Solution(NamedTuple):
    """Result of :meth:`Resolver.solve`; arrays carry the leading batch axes of the input.

    Attributes:
        qdot: Joint velocities (..., n) [m/s] or [rad/s]; ``primary + secondary``.
        primary: The primary-task part J_w⁺ ẋ (..., n), after speed scaling.
        secondary: The null-space part (I − J_wm⁺ J) k₀ ∇m (..., n), after speed scaling.
        manipulability: The arm's Yoshikawa index m (...).
        gamma: The activation γ (...); 0.5 for MPP, whose weights are the γ = 0.5 case of eq. 6.
        scale: The joint-speed scale s ∈ (0, 1] (...); 1 when limiting is off or not needed.
    """

    qdot: np.ndarray
    primary: np.ndarray
    secondary: np.ndarray
    manipulability: np.ndarray | float
    gamma: np.ndarray | float
    scale: np.ndarray | float


class Resolver(ABC):
    """Base class of the redundancy resolvers (see the module docstring for the maths).

    Args:
        robot: The kinematic model.
        limit_speed: Scale q̇ uniformly so that no joint exceeds ``robot.qdot_max``.
        rcond: Singular values below ``rcond · σ_max`` count as zero in every pseudoinverse.

    Raises:
        InvalidParameterError: if ``rcond`` is not > 0.
    """

    name: str = "resolver"

    def __init__(self, robot: Robot, *, limit_speed: bool = False, rcond: float = 1e-12) -> None:
        check_instance("robot", robot, Robot, "a Robot (e.g. planar_2p3r())")
        if not isinstance(limit_speed, bool | np.bool_):
            raise InvalidTypeError(f"limit_speed must be True or False, got {limit_speed!r}")
        self.robot = robot
        self.limit_speed = bool(limit_speed)
        self.rcond = check_positive("rcond", rcond)
        ch = robot.chain
        self._static = (
            ch.dh,
            ch.prismatic,
            ch.base,
            ch.tool,
            robot.n_platform,
            np.asarray(robot.task_rows, dtype=np.int64),
            np.asarray(robot.manipulability_rows, dtype=np.int64),
        )
        self._qdot_max = np.ascontiguousarray(robot.qdot_max, dtype=np.float64)
        # batches of CHUNK or more take the structure-of-arrays kernel where the robot allows it;
        # it computes the per-sample kernel's operations in the same order (bit-identical, tested)
        self._soa = _soa.supports(robot.n_platform, ch.prismatic, self._static[6])
        self._params = np.zeros(K.N_PARAMS)
        self._opts = np.zeros(3, dtype=np.int64)
        self._refresh()

    @abstractmethod
    def _configure(self, params: np.ndarray, opts: np.ndarray) -> None:
        """Write this resolver's parameters into the kernel's parameter and option vectors."""

    def _refresh(self) -> None:
        self._params[:] = 0.0
        self._opts[:] = 0
        self._params[K.P_RCOND] = self.rcond
        self._opts[K.O_LIMIT] = int(self.limit_speed)
        self._configure(self._params, self._opts)

    def solve(self, q: object, xdot: object) -> Solution:
        """Joint velocities for the task velocity ``xdot`` at configuration ``q``.

        Args:
            q: Joint positions (..., n) [m] / [rad].
            xdot: Task velocity (..., n_task) in the robot's task rows, e.g. (vx, vy, ωz) for the
                planar robot [m/s] / [rad/s]. Leading axes broadcast against those of ``q``.

        Returns:
            The :class:`Solution`, batched like the inputs.

        Raises:
            InvalidShapeError: if the last axis of ``q`` is not n or that of ``xdot`` not n_task,
                or the leading axes do not broadcast.
            NonFiniteInputError: if either holds NaN or inf.
        """
        n = self.robot.n
        t = self.robot.n_task
        Q = as_real_array("q", q)
        X = as_real_array("xdot", xdot)
        if Q.ndim == 0 or Q.shape[-1] != n:
            raise InvalidShapeError(f"q must have shape (..., {n}), got shape {Q.shape}")
        if X.ndim == 0 or X.shape[-1] != t:
            raise InvalidShapeError(f"xdot must have shape (..., {t}), got shape {X.shape}")
        single = Q.ndim == 1 and X.ndim == 1
        if single:
            Qf = Q.reshape(1, n)
            Xf = X.reshape(1, t)
            lead: tuple[int, ...] = ()
        else:
            try:
                lead = np.broadcast_shapes(Q.shape[:-1], X.shape[:-1])
            except ValueError:
                raise InvalidShapeError(
                    f"leading axes of q {Q.shape} and xdot {X.shape} do not broadcast"
                ) from None
            Qf = np.ascontiguousarray(np.broadcast_to(Q, (*lead, n))).reshape(-1, n)
            Xf = np.ascontiguousarray(np.broadcast_to(X, (*lead, t))).reshape(-1, t)
        out = np.empty((Qf.shape[0], 3 * n + 3))
        kernel = _soa.solve_batch_soa if self._soa and Qf.shape[0] >= _soa.CHUNK else K.solve_batch
        bad = kernel(*self._static, Qf, Xf, self._params, self._opts, self._qdot_max, out)
        if bad == -2:  # rare: some |ẋ| beyond the kernel's range
            self._solve_huge(Qf, Xf, out)
        elif bad >= 0:
            raise NonFiniteInputError(
                f"q or xdot contains NaN or inf (sample {bad}: q={Qf[bad]!r}, xdot={Xf[bad]!r})"
            )
        if single:
            o = out[0]
            return Solution(o[:n], o[n : 2 * n], o[2 * n : 3 * n], o[3 * n], o[3 * n + 1],
                            o[3 * n + 2])
        out = out.reshape(*lead, 3 * n + 3)
        return Solution(
            out[..., :n], out[..., n : 2 * n], out[..., 2 * n : 3 * n],
            out[..., 3 * n], out[..., 3 * n + 1], out[..., 3 * n + 2],
        )

    def _solve_huge(self, Qf: np.ndarray, Xf: np.ndarray, out: np.ndarray) -> None:
        """Solve a batch in which some |ẋ| exceed the kernel's range (HUGE_XDOT).

        Those samples are solved at a safe scale (solve_scaled_batch), the others as usual, so
        every sample gets the result it would get alone.

        Raises:
            NonFiniteInputError: if a huge sample's joint velocities do not fit in a float.
        """
        huge = np.abs(Xf).max(axis=1) > K.HUGE_XDOT
        ok = ~huge
        if ok.any():
            part = np.empty((int(ok.sum()), out.shape[1]))
            count = part.shape[0]
            kernel = _soa.solve_batch_soa if self._soa and count >= _soa.CHUNK else K.solve_batch
            kernel(*self._static, Qf[ok], Xf[ok], self._params, self._opts, self._qdot_max, part)
            out[ok] = part
        part = np.empty((int(huge.sum()), out.shape[1]))
        if K.solve_scaled_batch(*self._static, Qf[huge], Xf[huge], self._params, self._opts,
                                self._qdot_max, part) == K.UNFIT:
            raise NonFiniteInputError(UNFIT_MESSAGE)
        out[huge] = part

    def __repr__(self) -> str:
        return f"{type(self).__name__}(robot={self.robot.name!r}, limit_speed={self.limit_speed})"
