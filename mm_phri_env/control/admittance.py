"""The admittance controller of eq. 2, discretised exactly.

Per task axis, ``F = M ẍ + C ẋ + K x`` with diagonal M, C, K turns the sensed wrench into an
end-effector velocity. With the wrench held constant over a control period (zero-order hold) the
state ``s = (x, ẋ)`` evolves as ``s_{k+1} = Φ s_k + Γ F_k`` with ``Φ = exp(A dt)`` and
``Γ = ∫_0^dt exp(A τ) dτ · B``, which is exact for any time step: the discrete system is stable
whenever the continuous one is (M, C > 0, K ≥ 0), however coarse dt is.

Table 3 of the paper lists the damping as "1/120 N/s" and "1/17 N.m/s". We read it as damping
C = 120 N·s/m and 17 N·m·s/rad (time constants M/C of 0.17 s and 0.07 s, the feel of a hand-guided
tool); the literal reciprocals would leave the end effector gliding for minutes after a push.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from mm_phri_env._validation import as_fixed, as_real_array, as_vectors
from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError, check_positive

#: Table 3 of the paper: linear and rotational virtual mass [kg], [kg·m²] and damping (as read in
#: the module docstring) [N·s/m], [N·m·s/rad].
TABLE3_MASS = (20.0, 1.176)
TABLE3_DAMPING = (120.0, 17.0)

#: Valid ranges of the virtual dynamics per axis: mass [kg] or [kg·m²], damping [N·s/m] or
#: [N·m·s/rad], stiffness [N/m] or [N·m/rad]. Outside them a controller is no hand-guidable
#: admittance, and the discretisation's exponentials would over- or underflow.
MASS_RANGE = (1e-3, 1e5)
DAMPING_RANGE = (1e-3, 1e6)
STIFFNESS_RANGE = (0.0, 1e7)

#: Which task axes are linear, for the two task layouts of the package.
AXES = {"planar": (True, True, False), "spatial": (True, True, True, False, False, False)}


@dataclass(frozen=True)
class AdmittanceParams:
    """Diagonal virtual mass, damping and (optional) stiffness per task axis.

    Attributes:
        mass: (n_t,) virtual mass [kg] or inertia [kg·m²], every entry in [1e-3, 1e5].
        damping: (n_t,) damping [N·s/m] or [N·m·s/rad], every entry in [1e-3, 1e6].
        stiffness: (n_t,) stiffness [N/m] or [N·m/rad], every entry in [0, 1e7] (zeros: no spring,
            as in the paper).
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray | None = None

    def __post_init__(self) -> None:
        mass = np.atleast_1d(as_real_array("mass", self.mass))
        n = mass.shape[0]
        damping = as_fixed("damping", self.damping, n)
        stiffness = as_fixed("stiffness", 0.0 if self.stiffness is None else self.stiffness, n)
        mass = as_fixed("mass", mass, n)
        if mass.ndim != 1 or n == 0:
            raise InvalidParameterError(f"mass must be a non-empty vector, got {self.mass!r}")
        for label, arr, (lo, hi) in (("mass", mass, MASS_RANGE), ("damping", damping, DAMPING_RANGE),
                                     ("stiffness", stiffness, STIFFNESS_RANGE)):
            if not np.all((arr >= lo) & (arr <= hi)):
                raise InvalidParameterError(
                    f"{label} must lie in [{lo:g}, {hi:g}] on every axis (a physically meaningful "
                    f"virtual {label}), got {arr}")
        for name, arr in (("mass", mass), ("damping", damping), ("stiffness", stiffness)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n(self) -> int:
        """Number of task axes."""
        return int(self.mass.shape[0])

    @classmethod
    def table3(cls, axes: str | Sequence[bool] = "planar") -> AdmittanceParams:
        """The paper's Table 3 values for a task layout.

        Args:
            axes: ``"planar"`` (x, y, φ), ``"spatial"`` (x, y, z, rx, ry, rz), or a sequence of
                booleans, True for each linear axis.

        Raises:
            UnknownNameError: on an unknown layout name.
        """
        if isinstance(axes, str):
            if axes not in AXES:
                raise UnknownNameError("axes layout", axes, AXES)
            linear = AXES[axes]
        else:
            linear = tuple(bool(a) for a in axes)
        mass = np.array([TABLE3_MASS[0] if lin else TABLE3_MASS[1] for lin in linear])
        damping = np.array([TABLE3_DAMPING[0] if lin else TABLE3_DAMPING[1] for lin in linear])
        return cls(mass=mass, damping=damping)

    @property
    def time_constants(self) -> np.ndarray:
        """M / C per axis [s]: the velocity's first-order time constant when K = 0."""
        return self.mass / self.damping


Coefficients = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def advance(coefficients: Coefficients, position: np.ndarray, velocity: np.ndarray,
            wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One exact zero-order-hold step of the admittance, for one state (n,) or a batch (N, n).

    ``coefficients`` = (φ00, φ01, Γ0, φ10, φ11, Γ1) per axis (:attr:`AdmittanceController.coefficients`):
    ``x' = φ00 x + φ01 v + Γ0 F`` and ``v' = φ10 x + φ11 v + Γ1 F``. Returns (x', v').
    """
    p00, p01, g0, p10, p11, g1 = coefficients
    return (p00 * position + p01 * velocity + g0 * wrench,
            p10 * position + p11 * velocity + g1 * wrench)


@njit(cache=True, nogil=True)
def advance_kernel(coefficients, position, velocity, wrench, xdot):  # pragma: no cover - compiled
    """:func:`advance` compiled, in place, for one state (n,): the env's compiled step.

    ``coefficients`` (6, n) are the six of :attr:`AdmittanceController.coefficients` stacked;
    the new velocity goes into ``velocity`` and ``xdot``. The same arithmetic as :func:`advance`.
    """
    for i in range(position.shape[0]):
        x = position[i]
        v = velocity[i]
        f = wrench[i]
        position[i] = coefficients[0, i] * x + coefficients[1, i] * v + coefficients[2, i] * f
        v = coefficients[3, i] * x + coefficients[4, i] * v + coefficients[5, i] * f
        velocity[i] = v
        xdot[i] = v


def wrench_for(coefficients: Coefficients, position: np.ndarray, velocity: np.ndarray,
               velocity_next: np.ndarray) -> np.ndarray:
    """The constant wrench that takes :func:`advance` from (x, v) to ``velocity_next``.

    For one state (n,) or a batch (N, n): ``F = (v' − φ10 x − φ11 v) / Γ1``.
    """
    _, _, _, p10, p11, g1 = coefficients
    return (velocity_next - p10 * position - p11 * velocity) / g1


class AdmittanceController:
    """Exact zero-order-hold discretisation of ``F = M ẍ + C ẋ + K x`` per task axis.

    Args:
        params: Mass, damping and stiffness per axis.
        control_dt: Control period [s], > 0.

    Raises:
        InvalidParameterError: if ``params`` is not AdmittanceParams or ``control_dt`` is not > 0.
    """

    def __init__(self, params: AdmittanceParams, control_dt: float) -> None:
        if not isinstance(params, AdmittanceParams):
            raise InvalidParameterError(
                f"params must be AdmittanceParams, got {type(params).__name__}")
        self.params = params
        self.control_dt = check_positive("control_dt", control_dt)
        n = params.n
        # per axis: d/dt (x, v) = [[0, 1], [-K/M, -C/M]] (x, v) + [0, 1/M] F
        self._phi = np.empty((n, 2, 2))
        self._gamma = np.empty((n, 2))
        stiffness = params.stiffness
        assert stiffness is not None  # __post_init__ fills it
        for i in range(n):
            m, c, k = params.mass[i], params.damping[i], stiffness[i]
            aug = np.zeros((3, 3))
            aug[0, 1] = 1.0
            aug[1, 0] = -k / m
            aug[1, 1] = -c / m
            aug[1, 2] = 1.0 / m
            e = scipy.linalg.expm(aug * self.control_dt)
            self._phi[i] = e[:2, :2]
            self._gamma[i] = e[:2, 2]
        # the per-axis coefficients as contiguous vectors for the step (see advance)
        self.coefficients = (self._phi[:, 0, 0].copy(), self._phi[:, 0, 1].copy(),
                             self._gamma[:, 0].copy(), self._phi[:, 1, 0].copy(),
                             self._phi[:, 1, 1].copy(), self._gamma[:, 1].copy())
        self.position = np.zeros(n)
        self.velocity = np.zeros(n)

    @property
    def n(self) -> int:
        """Number of task axes."""
        return self.params.n

    def reset(self, velocity: object | None = None, position: object | None = None) -> None:
        """Set the state (zeros by default).

        Raises:
            InvalidShapeError: on a wrong shape.
            NonFiniteInputError: on NaN or inf.
        """
        self.velocity = np.zeros(self.n) if velocity is None else as_fixed(
            "velocity", velocity, self.n, broadcast=False).copy()
        self.position = np.zeros(self.n) if position is None else as_fixed(
            "position", position, self.n, broadcast=False).copy()

    def kernel_settings(self) -> np.ndarray:
        """The six coefficients stacked (6, n), as :func:`advance_kernel` takes them."""
        return np.ascontiguousarray(np.array(self.coefficients, dtype=np.float64))

    def kernel_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The position and velocity (n,) the compiled step updates in place."""
        return self.position, self.velocity

    def step(self, wrench: object) -> np.ndarray:
        """Advance one control period under ``wrench`` held constant; return the new velocity.

        Args:
            wrench: (n_t,) force/torque on the task axes [N], [N·m].

        Returns:
            The task velocity (n_t,) [m/s], [rad/s] (a copy).

        Raises:
            InvalidShapeError: if ``wrench`` is not (n_t,).
            NonFiniteInputError: if it holds NaN or inf.
        """
        f = as_vectors("wrench", wrench, self.n)
        if f.ndim != 1:
            raise InvalidParameterError(f"wrench must be one (n_t,) vector, got shape {f.shape}")
        return self.step_unchecked(f)

    def step_unchecked(self, wrench: np.ndarray) -> np.ndarray:
        """Like :meth:`step`, for a wrench the caller has already validated (no checks)."""
        self.position, self.velocity = advance(self.coefficients, self.position, self.velocity, wrench)
        return self.velocity.copy()

    def wrench_for(self, velocity_next: object) -> np.ndarray:
        """The constant wrench that brings the velocity to ``velocity_next`` in one period.

        This inverts :meth:`step` from the current state; simulated operators use it to follow a
        reference velocity through the same admittance a person would push against.

        Raises:
            InvalidShapeError: on a wrong shape.
            NonFiniteInputError: on NaN or inf.
        """
        vn = as_fixed("velocity_next", velocity_next, self.n, broadcast=False)
        return wrench_for(self.coefficients, self.position, self.velocity, vn)
