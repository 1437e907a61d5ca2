"""How the mobile platform executes the velocity it is commanded.

The arm's joint servos track their commands closely, a wheeled base does not: its drives lag and its
wheels slip. A base model maps the commanded platform velocity of one control step to the velocity
the platform servos are then asked for. Like the noise processes of stable-baselines3, each model is
an object with ``reset`` and ``__call__``; the stochastic ones draw from the generator given at reset.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
from numba import njit

from mm_phri_env._validation import as_real_array, check_rng, refuse_renamed
from mm_phri_env.exceptions import (
    InvalidShapeError,
    NonFiniteInputError,
    check_nonnegative,
    check_positive,
)


@njit(cache=True, nogil=True)
def lag_kernel(command, alpha, slip_std, slip, velocity):  # pragma: no cover - compiled
    """:meth:`LaggedBase.step_unchecked` compiled, in place, for the env's compiled step.

    The lag ``v ← v + α (command − v)`` into ``velocity`` (n_p,), then the executed velocity
    (``v``, or ``v (1 + slip_std · slip)`` with the step's standard normal draws ``slip``) into
    ``command``: the same arithmetic as the numpy stage.
    """
    n = velocity.shape[0]
    for i in range(n):
        velocity[i] += alpha * (command[i] - velocity[i])
    if slip_std == 0.0:
        for i in range(n):
            command[i] = velocity[i]
    else:
        for i in range(n):
            command[i] = velocity[i] * (1.0 + slip_std * slip[i])


def _as_command(command: object) -> np.ndarray:
    cmd = as_real_array("command", command)
    if cmd.ndim != 1:
        raise InvalidShapeError(f"command must have shape (n_p,), got shape {cmd.shape}")
    if not np.isfinite(cmd).all():
        raise NonFiniteInputError(f"command contains NaN or inf: {cmd!r}")
    return cmd


class BaseKernel(NamedTuple):
    """A base model's settings as the compiled step takes them (:meth:`BaseModel.kernel_settings`).

    ``kind``: 0 ideal, 1 lagged (``lag_alpha``, ``slip_std``), 2 swerve (``swerve_rows`` (m, 8)
    and ``swerve_params``: steering rate, wheel acceleration, wheel radius, wheel speed limit,
    dead band, slow while steering); the fields a kind does not use are zeros.
    """

    kind: int
    lag_alpha: float = 0.0
    slip_std: float = 0.0
    swerve_rows: np.ndarray = np.zeros((0, 8))
    swerve_params: np.ndarray = np.zeros(6)


#: BaseKernel's kinds.
IDEAL_KIND, LAGGED_KIND, SWERVE_KIND = 0, 1, 2
_EMPTY = np.zeros(0)


class BaseModel(abc.ABC):
    """A platform execution model: commanded velocity (n_p,) in, executed velocity (n_p,) out.

    Like every component of the data path, a base model has a validated public method,
    :meth:`step`, and an unchecked twin, :meth:`step_unchecked`, that the environment calls
    once it has validated the command itself (the package's naming rule: ``name`` checks its
    input, ``name_unchecked`` trusts it). Subclasses implement :meth:`step_unchecked`.
    """

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        refuse_renamed(cls, {"execute": "step", "execute_unchecked": "step_unchecked"})

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Forget the internal state at the start of an episode.

        Args:
            rng: Generator for any randomness of the model; None gives a fresh unseeded one.
        """
        del rng  # deterministic and stateless unless a subclass says otherwise

    def step(self, command: object, control_dt: float) -> np.ndarray:
        """Execute one control period.

        Args:
            command: Commanded platform joint velocity (n_p,) [m/s] (or [rad/s] for a yaw joint).
            control_dt: Length of the control period [s], > 0.

        Returns:
            The executed platform joint velocity (n_p,), same units as ``command``.

        Raises:
            InvalidShapeError: if ``command`` is not 1-D (or changes length between resets).
            NonFiniteInputError: if ``command`` holds NaN or inf.
            InvalidParameterError: if ``control_dt`` is not > 0.
        """
        control_dt = check_positive("control_dt", control_dt)
        return self.step_unchecked(_as_command(command), control_dt)

    @abc.abstractmethod
    def step_unchecked(self, command: np.ndarray, control_dt: float) -> np.ndarray:
        """Like :meth:`step`, for a float64 (n_p,) command and a control_dt already checked."""

    def kernel_settings(self, control_dt: float, n_p: int) -> BaseKernel | None:
        """This model's settings for the compiled step, or None where its own step must run.

        None by default: a model of one's own runs its :meth:`step_unchecked` in Python between
        the compiled stages. The package's models return their :class:`BaseKernel` only when
        their class's own step is the one that would run (a subclass that overrides it gets None).
        """
        del control_dt, n_p
        return None

    def kernel_state(self, n_p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The arrays the compiled step updates in place: lag state, steering, wheel speeds, heading.

        Empty arrays where the model keeps none (only called where :meth:`kernel_settings` is not
        None).
        """
        del n_p
        return _EMPTY, _EMPTY, _EMPTY, _EMPTY

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class IdealBase(BaseModel):
    """A platform that executes its command exactly."""

    def step_unchecked(self, command: np.ndarray, control_dt: float) -> np.ndarray:
        """Return a copy of ``command`` (n_p,)."""
        del control_dt
        return command.copy()

    def kernel_settings(self, control_dt: float, n_p: int) -> BaseKernel | None:
        """See :meth:`BaseModel.kernel_settings`."""
        del control_dt, n_p
        own = type(self).step_unchecked is IdealBase.step_unchecked
        return BaseKernel(IDEAL_KIND) if own else None


class LaggedBase(BaseModel):
    """First-order lag per axis with optional multiplicative slip.

    The lag state follows ``T v̇ = cmd − v``, discretised exactly for a command held over the step:
    ``v ← v + (1 − exp(−control_dt/T)) (cmd − v)``. The executed velocity is the lag state scaled per axis by
    an independent slip factor, ``executed = v · (1 + slip_std · ε)`` with ε ~ N(0, 1) drawn afresh
    every call (meant for small values, say up to 0.2: a factor below 0 would reverse the motion).
    The slip acts on the output only; it does not feed back into the lag state (the drive
    lags, the ground contact slips). The lag state starts at rest after :meth:`reset`.

    Args:
        time_constant: Lag time constant T [s], > 0.
        slip_std: Standard deviation of the relative slip [-], ≥ 0; 0 disables the noise.

    Raises:
        InvalidParameterError: if ``time_constant`` is not > 0 or ``slip_std`` is negative.
    """

    def __init__(self, time_constant: float = 0.3, slip_std: float = 0.0) -> None:
        self.time_constant = check_positive("time_constant", time_constant)
        self.slip_std = check_nonnegative("slip_std", slip_std)
        self._velocity: np.ndarray | None = None
        self._rng = np.random.default_rng()
        self._alpha_dt, self._alpha = float("nan"), 0.0

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Bring the lag state to rest and adopt ``rng`` for the slip (None: a fresh unseeded one)."""
        self._velocity = None
        self._rng = check_rng("rng", rng)

    @property
    def velocity(self) -> np.ndarray | None:
        """The lag state (n_p,) [m/s] before slip; None until the first call after a reset."""
        return None if self._velocity is None else self._velocity.copy()

    def step_unchecked(self, command: np.ndarray, control_dt: float) -> np.ndarray:
        """Advance the lag by ``control_dt`` [s] towards ``command`` (n_p,); return the executed velocity.

        Raises:
            InvalidShapeError: if ``command`` changes length between resets.
        """
        cmd = command
        if self._velocity is None:
            self._velocity = np.zeros_like(cmd)
        elif self._velocity.shape != cmd.shape:
            raise InvalidShapeError(
                f"command must have shape {self._velocity.shape} until the next reset, got {cmd.shape}"
            )
        self._velocity += self.lag_factor(control_dt) * (cmd - self._velocity)
        if self.slip_std == 0.0:
            return self._velocity.copy()
        return self._velocity * (1.0 + self.slip_std * self._rng.standard_normal(cmd.shape))

    def lag_factor(self, control_dt: float) -> float:
        """The step's lag factor 1 − exp(−control_dt/T), cached for the (usually fixed) period."""
        if control_dt != self._alpha_dt:
            self._alpha_dt, self._alpha = control_dt, -np.expm1(-control_dt / self.time_constant)
        return self._alpha

    def kernel_settings(self, control_dt: float, n_p: int) -> BaseKernel | None:
        """See :meth:`BaseModel.kernel_settings`."""
        del n_p
        if type(self).step_unchecked is not LaggedBase.step_unchecked:
            return None
        return BaseKernel(LAGGED_KIND, float(self.lag_factor(control_dt)), float(self.slip_std))

    def kernel_state(self, n_p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The lag state (n_p,), made at rest here if no command has come since the reset.

        Raises:
            InvalidShapeError: if the lag state has another length (as :meth:`step` refuses it).
        """
        if self._velocity is None:
            self._velocity = np.zeros(n_p)
        elif self._velocity.shape != (n_p,):
            raise InvalidShapeError(
                f"command must have shape {self._velocity.shape} until the next reset, got ({n_p},)")
        return self._velocity, _EMPTY, _EMPTY, _EMPTY

    def draw_slip(self, n_p: int) -> np.ndarray:
        """The step's slip draws (n_p,) from this model's generator, as its own step draws them."""
        return self._rng.standard_normal(n_p)

    def __repr__(self) -> str:
        return f"LaggedBase(time_constant={self.time_constant}, slip_std={self.slip_std})"


BaseModelSpec = str | BaseModel | Mapping[str, object] | None
"""What :func:`~mm_phri_env.sim.base_registry.make_base_model` accepts."""
