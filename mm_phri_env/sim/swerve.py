"""A swerve-drive base: independently steered and driven wheels that must turn before they push.

The paper models the RB-Vogui as two prismatic joints and notes that the real base lags because its
wheels first have to turn to the new heading. :class:`SwerveBase` reproduces that mechanism at the
level of the wheel modules: the commanded platform velocity becomes a wanted heading and wheel
speed per module, the steering follows at a limited rate, the wheels at a limited acceleration,
and the platform moves with the velocity the modules actually deliver.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    NonFiniteInputError,
    check_nonnegative,
    check_positive,
)
from mm_phri_env.sim.base_models import SWERVE_KIND, BaseKernel, BaseModel

# The four modules of mobile_ur10e.xml (front-left, front-right, rear-left, rear-right), base frame [m].
DEFAULT_MODULE_POSITIONS = ((0.40, 0.25), (0.40, -0.25), (-0.40, 0.25), (-0.40, -0.25))

_PI = math.pi
_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


class SwerveBase(BaseModel):
    """Swerve drive: per-module steering-rate and wheel-acceleration limits, least-squares platform twist.

    The command is the platform joint velocity: ``(vx, vy)`` [m/s] in the world frame (n_p = 2, the
    base does not yaw, so the world frame is the base frame), or ``(vx, vy, ωz)`` with a yaw rate
    [rad/s] (n_p = 3). Each call advances the modules by one control period:

    1. Module i at ``r_i`` (base frame) is wanted to move the ground at ``u_i = v + ω × r_i``.
    2. Its wanted heading is ``atan2(u_i)`` or the opposite one with the wheel reversed, whichever
       is closer to the current steering angle (a change of at most 90°; at exactly 90° the wheel
       keeps its direction). A module whose wanted speed ``|u_i|`` is below ``speed_deadband``
       keeps its current heading.
    3. The steering angle moves towards the wanted heading by at most ``steering_rate ·
       control_dt``. Angles are not wrapped: a module may wind past ±π, as one with a slip ring
       does, and the plant can use the angle directly as a position-servo target.
    4. The wanted wheel speed is ``u_i · e(θ_wanted) / wheel_radius`` (±|u_i| / R), optionally
       scaled by ``cos(θ_wanted − θ)`` while the module is still turning (``slow_while_steering``),
       clipped to ±``wheel_speed_limit``; the wheel speed moves towards it by at most
       ``wheel_acceleration · control_dt``.
    5. Each module then delivers ``R · ω_wheel · (cos θ, sin θ)`` with its current, rate-limited
       steering angle θ: while a wheel is still turning it pushes in its old direction.
    6. The executed platform twist is the least-squares fit of ``(vx, vy, ω)`` to all module
       velocities (two equations per module); the call returns ``(vx, vy)`` for n_p = 2 and
       ``(vx, vy, ω)`` for n_p = 3.

    With n_p = 3 the model keeps the base heading ψ [rad] by integrating the executed yaw rate
    (ψ = 0 after :meth:`reset`, or set it with :attr:`heading`): the world-frame command is rotated
    into the base frame by −ψ and the executed velocity back by +ψ. The state is reported after the
    period (steering angles and wheel speeds at its end), and the model is deterministic.

    Args:
        module_positions: Module positions ``(N, 2)`` in the base frame [m], N ≥ 2, not all at one
            point. Default: the four modules of ``mobile_ur10e.xml``, (±0.40, ±0.25) m, on a chassis
            about the size of an RB-Vogui (1.0 × 0.65 m footprint; assumed, not a datasheet figure).
        wheel_radius: Wheel radius R [m], > 0. Default 0.1 (assumed; the MJCF wheels).
        steering_rate: Steering speed limit [rad/s], > 0. Default 2.0 (assumed), so a 90° change of
            heading takes about 0.79 s.
        wheel_acceleration: Wheel acceleration limit [rad/s²], > 0. Default 10.0 (assumed; 1 m/s² at
            the ground with the default radius).
        wheel_speed_limit: Wheel speed limit [rad/s], > 0. Default 20.0 (assumed; 2 m/s at the ground,
            above the 1 m/s platform limit of ``mobile_ur10e()``).
        speed_deadband: Wanted module ground speed [m/s], ≥ 0, below which a module keeps its
            steering angle instead of turning towards the direction of a near-zero vector. Default
            1e-3 (a numerical choice).
        slow_while_steering: Scale each wanted wheel speed by ``max(cos(steering error), 0)`` so that
            a module barely drives while it is far from its heading, as real drives do. Default False
            (the wheel keeps its speed while it turns).

    Raises:
        InvalidShapeError: if ``module_positions`` is not ``(N, 2)`` with N ≥ 2.
        NonFiniteInputError: if ``module_positions`` holds NaN or inf.
        InvalidParameterError: if a scalar is out of range, the modules all sit at one point, or
            ``slow_while_steering`` is not a bool.
    """

    def __init__(
        self,
        module_positions: object = DEFAULT_MODULE_POSITIONS,
        wheel_radius: float = 0.1,
        steering_rate: float = 2.0,
        wheel_acceleration: float = 10.0,
        wheel_speed_limit: float = 20.0,
        speed_deadband: float = 1e-3,
        slow_while_steering: bool = False,
    ) -> None:
        pos = np.array(module_positions, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2 or pos.shape[0] < 2:
            raise InvalidShapeError(f"module_positions must have shape (N, 2) with N >= 2, got {pos.shape}")
        if not np.isfinite(pos).all():
            raise NonFiniteInputError(f"module_positions contains NaN or inf: {pos!r}")
        # Rows (1, 0, -y_i) and (0, 1, x_i): the module velocities of a platform twist (vx, vy, ω).
        n = pos.shape[0]
        A = np.zeros((2 * n, 3))
        A[0::2, 0] = 1.0
        A[1::2, 1] = 1.0
        A[0::2, 2] = -pos[:, 1]
        A[1::2, 2] = pos[:, 0]
        if np.linalg.matrix_rank(A) < 3:
            raise InvalidParameterError(
                f"module_positions must not all coincide (the yaw rate would be unobservable), got {pos!r}"
            )
        if not isinstance(slow_while_steering, (bool, np.bool_)):
            raise InvalidParameterError(f"slow_while_steering must be a bool, got {slow_while_steering!r}")
        pos.setflags(write=False)
        self.module_positions: np.ndarray = pos
        self.wheel_radius = check_positive("wheel_radius", wheel_radius)
        self.steering_rate = check_positive("steering_rate", steering_rate)
        self.wheel_acceleration = check_positive("wheel_acceleration", wheel_acceleration)
        self.wheel_speed_limit = check_positive("wheel_speed_limit", wheel_speed_limit)
        self.speed_deadband = check_nonnegative("speed_deadband", speed_deadband)
        self.slow_while_steering = bool(slow_while_steering)
        # Least-squares fit of the twist to the module velocities. Per module a row of eight:
        # its position (x, y) and its two columns of the fit (how its x and y ground velocity
        # enter vx, vy and ω), the layout swerve_execute reads.
        pinv = np.linalg.pinv(A)
        rows = np.empty((n, 8))
        rows[:, 0:2] = pos
        rows[:, 2:5] = pinv[:, 0::2].T
        rows[:, 5:8] = pinv[:, 1::2].T
        rows.setflags(write=False)
        self._rows = rows
        # the state, updated in place by swerve_execute: steering angles, wheel speeds, heading
        self._steer = np.zeros(n)
        self._wheel = np.zeros(n)
        self._heading_cell = np.zeros(1)
        self._n_p: int | None = None

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Put every module at steering angle 0 and wheel speed 0, and the heading at 0 (no randomness)."""
        del rng
        self._steer[:] = 0.0
        self._wheel[:] = 0.0
        self._heading_cell[0] = 0.0
        self._n_p = None

    @property
    def n_modules(self) -> int:
        """Number of wheel modules."""
        return self.module_positions.shape[0]

    @property
    def steering_angles(self) -> np.ndarray:
        """Steering angles (N,) [rad] in the base frame, 0 = wheel rolling along base +x (a copy)."""
        return self._steer.copy()

    @property
    def wheel_speeds(self) -> np.ndarray:
        """Wheel speeds (N,) [rad/s], positive = rolling along the steering direction (a copy)."""
        return self._wheel.copy()

    @property
    def heading(self) -> float:
        """Base heading ψ [rad] used with n_p = 3 (integrated executed yaw rate); 0 after a reset."""
        return float(self._heading_cell[0])

    @heading.setter
    def heading(self, value: float) -> None:
        v = float(value)
        if not np.isfinite(v):
            raise InvalidParameterError(f"heading must be finite, got {value!r}")
        self._heading_cell[0] = v

    def step_unchecked(self, command: np.ndarray, control_dt: float) -> np.ndarray:
        """Advance the modules by ``control_dt`` [s] under ``command`` (n_p,); return the executed velocity.

        Raises:
            InvalidShapeError: if n_p is not 2 or 3, or changes between resets.
        """
        n_p = command.shape[0]
        self.check_command_size(n_p)
        out = np.empty(n_p)
        swerve_execute(command, control_dt, self._rows, self.steering_rate, self.wheel_acceleration,
                       self.wheel_radius, self.wheel_speed_limit, self.speed_deadband,
                       self.slow_while_steering, self._steer, self._wheel, self._heading_cell, out)
        return out

    def kernel_settings(self, control_dt: float, n_p: int) -> BaseKernel | None:
        """See :meth:`BaseModel.kernel_settings` (fixes the command length, as a step does)."""
        del control_dt
        if type(self).step_unchecked is not SwerveBase.step_unchecked:
            return None
        self.check_command_size(n_p)
        params = np.array([self.steering_rate, self.wheel_acceleration, self.wheel_radius,
                           self.wheel_speed_limit, self.speed_deadband,
                           float(self.slow_while_steering)])
        return BaseKernel(SWERVE_KIND, swerve_rows=np.ascontiguousarray(self._rows).copy(),
                          swerve_params=params)

    def kernel_state(self, n_p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The steering angles, wheel speeds and heading cell, updated in place by the step."""
        del n_p
        return np.zeros(0), self._steer, self._wheel, self._heading_cell

    def check_command_size(self, n_p: int) -> None:
        """Fix the command length until the next reset, as the first :meth:`step` does.

        Raises:
            InvalidShapeError: if ``n_p`` is not 2 or 3, or differs from the length in use.
        """
        if self._n_p != n_p:
            if n_p not in (2, 3):
                raise InvalidShapeError(
                    f"command must have shape (2,) or (3,) (vx, vy[, yaw rate]), got ({n_p},)")
            if self._n_p is not None:
                raise InvalidShapeError(
                    f"command must have shape ({self._n_p},) until the next reset, got ({n_p},)")
            self._n_p = n_p

    def __repr__(self) -> str:
        return (
            f"SwerveBase(n_modules={self.n_modules}, wheel_radius={self.wheel_radius}, "
            f"steering_rate={self.steering_rate}, wheel_acceleration={self.wheel_acceleration}, "
            f"wheel_speed_limit={self.wheel_speed_limit}, speed_deadband={self.speed_deadband}, "
            f"slow_while_steering={self.slow_while_steering})"
        )


@njit(cache=True, nogil=True)
def swerve_execute(command, control_dt, rows, steering_rate, wheel_acceleration, radius, limit,
                   deadband, slow, steer, wheel, heading, out):  # pragma: no cover - compiled
    """One control period of the swerve model (the steps of :class:`SwerveBase`), in place.

    ``command`` (n_p,), n_p = 2 or 3; ``rows`` (N, 8) per module (x, y, its fit column for the
    x ground velocity (3), for the y one (3)); ``steer``, ``wheel`` (N,) and ``heading`` (1,) are
    the state, updated in place; the executed platform velocity goes to ``out`` (n_p,). Shared by
    :meth:`SwerveBase.step_unchecked` and the environments' compiled step.
    """
    n_p = command.shape[0]
    vx = command[0]
    vy = command[1]
    psi = heading[0]
    if n_p == 3:
        w = command[2]
        cp, sp = math.cos(psi), math.sin(psi)
        vx, vy = cp * vx + sp * vy, cp * vy - sp * vx
    else:
        w = 0.0
    step = steering_rate * control_dt
    dw = wheel_acceleration * control_dt
    inv_radius = 1.0 / radius
    dead2 = deadband * deadband
    tx = 0.0
    ty = 0.0
    tw = 0.0
    for i in range(rows.shape[0]):
        px = rows[i, 0]
        py = rows[i, 1]
        # wanted ground velocity of the module and the closer of its two equivalent headings
        ux = vx - w * py
        uy = vy + w * px
        theta = steer[i]
        speed2 = ux * ux + uy * uy
        if speed2 > dead2:
            diff = (math.atan2(uy, ux) - theta + _PI) % _TWO_PI - _PI
            if diff > _HALF_PI:
                diff -= _PI
                wanted = -math.sqrt(speed2)
            elif diff < -_HALF_PI:
                diff += _PI
                wanted = -math.sqrt(speed2)
            else:
                wanted = math.sqrt(speed2)
        else:  # keep the heading; drive the (tiny) wanted velocity along it
            diff = 0.0
            wanted = ux * math.cos(theta) + uy * math.sin(theta)
        # rate-limited steering, then the wheel speed towards its wanted value
        turn = step if diff > step else (-step if diff < -step else diff)
        theta += turn
        steer[i] = theta
        wanted *= inv_radius
        if slow:
            c = math.cos(diff - turn)
            wanted *= c if c > 0.0 else 0.0
        wanted = limit if wanted > limit else (-limit if wanted < -limit else wanted)
        delta = wanted - wheel[i]
        omega = wheel[i] + (dw if delta > dw else (-dw if delta < -dw else delta))
        wheel[i] = omega
        # what the module delivers with its current heading, into the least-squares fit
        g = radius * omega
        mx = g * math.cos(theta)
        my = g * math.sin(theta)
        tx += rows[i, 2] * mx + rows[i, 5] * my
        ty += rows[i, 3] * mx + rows[i, 6] * my
        tw += rows[i, 4] * mx + rows[i, 7] * my
    if n_p == 2:
        out[0] = tx
        out[1] = ty
        return
    cp, sp = math.cos(psi), math.sin(psi)
    heading[0] = psi + tw * control_dt
    out[0] = cp * tx - sp * ty
    out[1] = sp * tx + cp * ty
    out[2] = tw
