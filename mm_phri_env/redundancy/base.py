"""The resolver interface, its result type and the joint-speed stage that follows any resolver.

A resolver maps a task velocity ẋ (from the admittance controller) to joint velocities q̇ of the
whole mobile manipulator. :class:`Resolver` is the interface: a robot and one method,
:meth:`Resolver.solve_rows`, over rows of configurations and task velocities; :meth:`Resolver.solve`
checks and broadcasts its inputs, fills what a resolver leaves out and applies the joint-speed
stage (:func:`limit_speeds`, one factor s ∈ (0, 1] on q̇ so that its direction is kept).

The family this package implements (:class:`KernelResolver`, compiled) is

    q̇ = J_w⁺ ẋ + (I − J_wm⁺ J) k₀ ∇m                         (eq. 3)
    J_w⁺ = W^(-1/2) (J W^(-1/2))⁺                             (eq. 5)

with J the task rows of the Jacobian, W the primary weights (eq. 6) driven by the activation γ(m)
(eq. 7), W_m the secondary weights and ∇m the gradient of the arm's manipulability (eq. 4). MPP is
the member with W ∝ I and no secondary term.

Resolvers never see MuJoCo: they work from the robot's DH model, as they would on a real robot.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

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

#: What :meth:`Resolver.solve` reports as γ for a resolver without an activation: the weight of
#: W = 0.5·I, eq. 6 with both parts weighted alike (MPP's value).
NEUTRAL_GAMMA = 0.5


class Solution(NamedTuple):
    """Result of :meth:`Resolver.solve`; arrays carry the leading batch axes of the input.

    A resolver's :meth:`~Resolver.solve_rows` must give ``qdot``; the other fields are optional
    there (None) and :meth:`Resolver.solve` fills them: ``primary`` = ``qdot``, ``secondary`` = 0,
    ``manipulability`` from the robot's model, ``gamma`` = :data:`NEUTRAL_GAMMA`, ``scale`` = 1
    before the speed stage (a resolver that scales its task reports its own).

    Attributes:
        qdot: Joint velocities (..., n) [m/s] or [rad/s]; ``primary + secondary``.
        primary: The primary-task part (J_w⁺ ẋ for the PG family) (..., n), after speed scaling.
        secondary: The null-space part ((I − J_wm⁺ J) k₀ ∇m) (..., n), after speed scaling.
        manipulability: The arm's Yoshikawa index m (...).
        gamma: The activation γ (...); 0.5 for MPP, whose weights are the γ = 0.5 case of eq. 6,
            and for any resolver without an activation.
        scale: The share s ∈ [0, 1] of the task velocity delivered (...): the joint-speed stage's
            factor, times the task scale of a resolver that scales its task itself (SNS, the
            holistic QP's slack); 1 when nothing is scaled.
    """

    # None only in what a resolver's solve_rows returns: Resolver.solve fills every field, so
    # the type says what callers of solve get
    qdot: np.ndarray
    primary: np.ndarray = None  # type: ignore[assignment]
    secondary: np.ndarray = None  # type: ignore[assignment]
    manipulability: np.ndarray | float = None  # type: ignore[assignment]
    gamma: np.ndarray | float = None  # type: ignore[assignment]
    scale: np.ndarray | float = None  # type: ignore[assignment]


def limit_speeds(qdot: np.ndarray, primary: np.ndarray, secondary: np.ndarray,
                 qdot_max: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The joint-speed stage over rows: one factor s ∈ (0, 1] per row so no joint exceeds its limit.

    ``s = min(1, minₖ qdot_max[k] / |q̇ₖ|)``, taken joint by joint in the order the compiled
    family's kernel takes it, so the two agree to the bit (tested); the direction of q̇ is kept.

    Args:
        qdot: (N, n) joint velocities (not modified).
        primary: (N, n) their primary-task part.
        secondary: (N, n) their null-space part.
        qdot_max: (n,) joint-speed limits.

    Returns:
        (q̇, primary, secondary) scaled, and the scales (N,).
    """
    scale = np.ones(qdot.shape[0])
    for k in range(qdot.shape[1]):
        av = np.abs(qdot[:, k])
        over = av * scale > qdot_max[k]
        scale = np.where(over, qdot_max[k] / np.where(over, av, 1.0), scale)
    slow = scale < 1.0
    if not slow.any():
        return qdot, primary, secondary, scale
    f = np.where(slow, scale, 1.0)[:, None]
    return qdot * f, primary * f, secondary * f, scale


def _fit(value: object, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as float64 of ``shape`` (broadcast only when it has another shape)."""
    a = np.asarray(value, dtype=np.float64)
    return a if a.shape == shape else np.broadcast_to(a, shape)


class Resolver(ABC):
    """The interface of a redundancy resolver: a robot and :meth:`solve_rows`.

    Subclass it with :meth:`solve_rows` alone (see the README's damped-least-squares example);
    :meth:`solve` checks and broadcasts the inputs, fills the optional fields of the
    :class:`Solution`, refuses a non-finite result and applies the speed stage
    (:func:`limit_speeds`) when ``limit_speed`` is on. Register a factory with
    :func:`~mm_phri_env.redundancy.register_resolver` to name it in ``gym.make`` and a study.

    Args:
        robot: The kinematic model.
        limit_speed: Scale q̇ uniformly so that no joint exceeds ``robot.qdot_max``.

    Raises:
        InvalidTypeError: if ``robot`` is not a Robot or ``limit_speed`` not a bool.
    """

    name: str = "resolver"

    def __init__(self, robot: Robot, *, limit_speed: bool = False) -> None:
        check_instance("robot", robot, Robot, "a Robot (e.g. planar_2p3r())")
        if not isinstance(limit_speed, bool | np.bool_):
            raise InvalidTypeError(f"limit_speed must be True or False, got {limit_speed!r}")
        self.robot = robot
        self.limit_speed = bool(limit_speed)
        self._qdot_max = np.ascontiguousarray(robot.qdot_max, dtype=np.float64)

    @abstractmethod
    def solve_rows(self, q: np.ndarray, xdot: np.ndarray) -> Solution:
        """Joint velocities for N rows, before the speed stage.

        Args:
            q: (N, n) joint positions, finite, C-contiguous float64.
            xdot: (N, n_task) task velocities in the robot's task rows, finite.

        Returns:
            A :class:`Solution` of (N, n) and (N,) arrays; only ``qdot`` is required.
        """

    def solve_packed(self, q: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """The packed solutions of N checked rows (float64, C-contiguous), speed stage included.

        Returns:
            (N, 3n + 3) = [q̇ | primary | secondary | m, γ, s].

        Raises:
            NonFiniteInputError: on a NaN or inf in a row, or a non-finite q̇ from the resolver.
        """
        n = self.robot.n
        N = q.shape[0]
        if not (np.isfinite(q).all() and np.isfinite(xdot).all()):
            bad = np.flatnonzero(~(np.isfinite(q).all(axis=1) & np.isfinite(xdot).all(axis=1)))
            b = int(bad[0])
            raise NonFiniteInputError(
                f"q or xdot contains NaN or inf (sample {b}: q={q[b]!r}, xdot={xdot[b]!r})")
        sol = self.solve_rows(q, xdot)
        who = type(self).__name__
        if not isinstance(sol, Solution):
            raise InvalidTypeError(f"{who}.solve_rows must return a Solution, got {type(sol).__name__}")
        qdot = np.asarray(sol.qdot, dtype=np.float64)
        if qdot.shape != (N, n):
            raise InvalidShapeError(f"{who}.solve_rows gave qdot of shape {qdot.shape}, "
                                    f"expected {(N, n)}")
        if not np.isfinite(qdot).all():
            raise NonFiniteInputError(f"{who}.solve_rows gave a non-finite qdot")
        primary = qdot if sol.primary is None else _fit(sol.primary, (N, n))
        secondary = np.zeros((N, n)) if sol.secondary is None else _fit(sol.secondary, (N, n))
        if sol.manipulability is None:
            from mm_phri_env.redundancy.manipulability import manipulability

            m = np.asarray(manipulability(self.robot, q), dtype=np.float64).reshape(N)
        else:
            m = _fit(sol.manipulability, (N,))
        gamma = _fit(NEUTRAL_GAMMA if sol.gamma is None else sol.gamma, (N,))
        # a resolver that scales its task itself (SNS, the QP's slack) reports that scale; the
        # speed stage's factor multiplies it
        scale = np.ones(N) if sol.scale is None else _fit(sol.scale, (N,))
        if self.limit_speed:
            qdot, primary, secondary, stage = limit_speeds(qdot, primary, secondary,
                                                           self._qdot_max)
            scale = scale * stage
        out = np.empty((N, 3 * n + 3))
        out[:, :n] = qdot
        out[:, n: 2 * n] = primary
        out[:, 2 * n: 3 * n] = secondary
        out[:, 3 * n] = m
        out[:, 3 * n + 1] = gamma
        out[:, 3 * n + 2] = scale
        return out

    def solve(self, q: object, xdot: object) -> Solution:
        """Joint velocities for the task velocity ``xdot`` at configuration ``q``.

        Args:
            q: Joint positions (..., n) [m] / [rad].
            xdot: Task velocity (..., n_task) in the robot's task rows, e.g. (vx, vy, ωz) for the
                planar robot [m/s] / [rad/s]. Leading axes broadcast against those of ``q``.

        Returns:
            The :class:`Solution`, batched like the inputs, every field filled.

        Raises:
            InvalidShapeError: if the last axis of ``q`` is not n or that of ``xdot`` not n_task,
                or the leading axes do not broadcast.
            NonFiniteInputError: if either holds NaN or inf, or the resolver's q̇ would.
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
        out = self.solve_packed(Qf, Xf)
        if single:
            o = out[0]
            return Solution(o[:n], o[n : 2 * n], o[2 * n : 3 * n], o[3 * n], o[3 * n + 1],
                            o[3 * n + 2])
        out = out.reshape(*lead, 3 * n + 3)
        return Solution(
            out[..., :n], out[..., n : 2 * n], out[..., 2 * n : 3 * n],
            out[..., 3 * n], out[..., 3 * n + 1], out[..., 3 * n + 2],
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}(robot={self.robot.name!r}, limit_speed={self.limit_speed})"


class KernelResolver(Resolver):
    """The compiled family of eqs. 3–7 (PG and MPP): one kernel, configured by a parameter vector.

    :meth:`solve_rows` runs the kernel without the speed stage; :meth:`solve` runs it with the
    stage fused into the kernel (the same operations as :func:`limit_speeds`, to the bit, tested),
    which also keeps a task velocity too large for the plain solve finite by solving it at a safe
    scale. The env's compiled path calls the same kernel.

    Args:
        robot: The kinematic model.
        limit_speed: As in :class:`Resolver`.
        rcond: Singular values below ``rcond · σ_max`` count as zero in every pseudoinverse.

    Raises:
        InvalidParameterError: if ``rcond`` is not > 0.
    """

    def __init__(self, robot: Robot, *, limit_speed: bool = False, rcond: float = 1e-12) -> None:
        super().__init__(robot, limit_speed=limit_speed)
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
        # batches of CHUNK or more take the structure-of-arrays kernel where the robot allows it;
        # it computes the per-sample kernel's operations in the same order (bit-identical, tested)
        self._soa = _soa.supports(robot.n_platform, ch.prismatic, self._static[6])
        self._params = np.zeros(K.N_PARAMS)
        self._opts = np.zeros(3, dtype=np.int64)
        self._refresh()

    @abstractmethod
    def _configure(self, params: np.ndarray, opts: np.ndarray) -> None:
        """Write this member's parameters into the kernel's parameter and option vectors."""

    def _refresh(self) -> None:
        self._params[:] = 0.0
        self._opts[:] = 0
        self._params[K.P_RCOND] = self.rcond
        self._opts[K.O_LIMIT] = int(self.limit_speed)
        self._configure(self._params, self._opts)

    def solve_rows(self, q: np.ndarray, xdot: np.ndarray) -> Solution:
        """The family's solution of N rows without the speed stage (see :class:`Resolver`)."""
        n = self.robot.n
        Qf = np.ascontiguousarray(q, dtype=np.float64)
        Xf = np.ascontiguousarray(xdot, dtype=np.float64)
        opts = self._opts.copy()
        opts[K.O_LIMIT] = 0
        out = self._kernel_rows(Qf, Xf, opts)
        return Solution(out[:, :n], out[:, n: 2 * n], out[:, 2 * n: 3 * n], out[:, 3 * n],
                        out[:, 3 * n + 1], out[:, 3 * n + 2])

    def kernel_arrays(self) -> tuple[Any, ...]:
        """The compiled solve's arrays, as :func:`~mm_phri_env.redundancy._kernels.solve_batch` takes them.

        (dh, prismatic, base, tool, n_platform, task_rows, manipulability_rows, params, opts,
        qdot_max): the step engine solves each row with them in its own compiled pass. The
        arrays are this resolver's own; its settings update them in place.
        """
        return (*self._static, self._params, self._opts, self._qdot_max)

    def solve_packed(self, q: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """:meth:`solve` of float64 C-contiguous rows (K, n), (K, t), packed as one (K, 3n + 3) array.

        The columns are q̇ (n), primary (n), secondary (n), m, γ and the task scale: the
        compiled step's solution columns. The speed stage is fused into the kernel.
        """
        return self._kernel_rows(q, xdot, self._opts)

    def _kernel_rows(self, Qf: np.ndarray, Xf: np.ndarray, opts: np.ndarray) -> np.ndarray:
        out = np.empty((Qf.shape[0], 3 * self.robot.n + 3))
        kernel = _soa.solve_batch_soa if self._soa and Qf.shape[0] >= _soa.CHUNK else K.solve_batch
        bad = kernel(*self._static, Qf, Xf, self._params, opts, self._qdot_max, out)
        if bad == -2:  # rare: some |ẋ| beyond the kernel's range
            self._solve_huge(Qf, Xf, out, opts)
        elif bad >= 0:
            raise NonFiniteInputError(
                f"q or xdot contains NaN or inf (sample {bad}: q={Qf[bad]!r}, xdot={Xf[bad]!r})"
            )
        return out

    def _solve_huge(self, Qf: np.ndarray, Xf: np.ndarray, out: np.ndarray,
                    opts: np.ndarray) -> None:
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
            kernel(*self._static, Qf[ok], Xf[ok], self._params, opts, self._qdot_max, part)
            out[ok] = part
        part = np.empty((int(huge.sum()), out.shape[1]))
        if K.solve_scaled_batch(*self._static, Qf[huge], Xf[huge], self._params, opts,
                                self._qdot_max, part) == K.UNFIT:
            raise NonFiniteInputError(UNFIT_MESSAGE)
        out[huge] = part
