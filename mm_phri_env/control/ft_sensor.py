"""The force-torque signal path: the wrench the person applies, as the controller senses it.

``sensed = lowpass(wrench + bias + noise)`` with white Gaussian noise, a constant bias and a
first-order IIR low-pass filter ``y_k = y_{k-1} + α (u_k − y_{k-1})``, α = 1 − exp(−2π f_c dt),
like the simple IIR filter the paper puts after the UR10e's sensor.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mm_phri_env._validation import as_fixed, check_int, check_rng, refuse_renamed
from mm_phri_env.exceptions import InvalidParameterError, check_positive


def low_pass(state: np.ndarray, u: np.ndarray, alpha: float) -> np.ndarray:
    """One step of the filter, ``y + α (u − y)``, for one wrench (n,) or a batch (N, n)."""
    return state + alpha * (u - state)


@njit(cache=True, nogil=True)
def signal_kernel(measured, bias, noise, alpha, state, sensed):  # pragma: no cover - compiled
    """:meth:`ForceTorqueSensor.step_unchecked` compiled, for the env's compiled step.

    ``u = measured + bias (+ noise, when ``noise`` is not empty)``, then the filter's
    ``y ← y + α (u − y)`` into ``state`` (n,) and ``sensed`` (n,): the same arithmetic in the same
    order as the numpy stage, which stays as its reference (tested equal bit for bit).
    """
    for i in range(measured.shape[0]):
        u = measured[i] + bias[i]
        if noise.shape[0]:
            u = u + noise[i]
        y = state[i]
        y = y + alpha * (u - y)
        state[i] = y
        sensed[i] = y


def _check_seed(seed: object) -> int | None:
    """A generator seed: None or an integer >= 0 (named errors, not numpy's)."""
    return None if seed is None else check_int("seed", seed, 0)


class ForceTorqueSensor:
    """Noise, bias and a first-order low-pass filter on an (n,)-wrench.

    Args:
        n: Number of wrench components.
        control_dt: Sampling period (the control period) [s], > 0.
        noise_std: Standard deviation of the additive white noise per component [N], [N·m]; a
            scalar is broadcast; ≥ 0.
        bias: Constant offset per component [N], [N·m]; a scalar is broadcast.
        cutoff_hz: Cut-off of the low-pass filter [Hz], > 0; None disables the filter.
        seed: Seed of the noise generator (reseed with :meth:`reset`).

    Raises:
        InvalidParameterError: on a negative noise level or a non-positive cut-off or period.
    """

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        refuse_renamed(cls, {"sense": "step", "sense_unchecked": "step_unchecked"})

    def __init__(
        self,
        n: int,
        control_dt: float,
        noise_std: float | np.ndarray = 0.0,
        bias: float | np.ndarray = 0.0,
        cutoff_hz: float | None = None,
        seed: int | None = None,
    ) -> None:
        if int(n) < 1:
            raise InvalidParameterError(f"n must be >= 1, got {n!r}")
        self.n = int(n)
        self.control_dt = check_positive("control_dt", control_dt)
        self.noise_std = as_fixed("noise_std", noise_std, self.n)
        if np.any(self.noise_std < 0):
            raise InvalidParameterError(f"noise_std must be >= 0, got {self.noise_std}")
        self.bias = as_fixed("bias", bias, self.n)
        if cutoff_hz is None:
            self.alpha = 1.0
            self.cutoff_hz = None
        else:
            self.cutoff_hz = check_positive("cutoff_hz", cutoff_hz)
            self.alpha = float(1.0 - np.exp(-2.0 * np.pi * self.cutoff_hz * self.control_dt))
        self._rng = np.random.default_rng(_check_seed(seed))
        self._noisy = bool(np.any(self.noise_std > 0))
        self._state: np.ndarray | None = None

    def reset(self, seed: int | None = None, rng: np.random.Generator | None = None) -> None:
        """Forget the filter state; reseed (or adopt ``rng``) when given."""
        if rng is not None:
            self._rng = check_rng("rng", rng)
        elif seed is not None:
            self._rng = np.random.default_rng(_check_seed(seed))
        self._state = None

    def step(self, wrench: object) -> np.ndarray:
        """Sense one sample of ``wrench`` (n,); returns the filtered reading (n,).

        Raises:
            InvalidShapeError: on a wrong shape.
            NonFiniteInputError: on NaN or inf.
        """
        return self.step_unchecked(as_fixed("wrench", wrench, self.n, broadcast=False))

    def step_unchecked(self, wrench: np.ndarray) -> np.ndarray:
        """Like :meth:`step`, for a wrench the caller has already validated (no checks)."""
        u = wrench + self.bias
        if self._noisy:
            u = u + self.draw_noise()
        self._state = low_pass(self.kernel_state(), u, self.alpha)
        return self._state.copy()

    def kernel_state(self) -> np.ndarray:
        """The filter's state (t,), the array the compiled step updates in place.

        Made on first use after a reset: at rest before contact the filter has settled on the
        bias (the one place that says so; this sensor's own step starts from it too).
        """
        if self._state is None:
            self._state = self.bias.copy()
        return self._state

    @property
    def noisy(self) -> bool:
        """Whether any component has noise (a noiseless sensor draws nothing from its generator)."""
        return self._noisy

    def draw_noise(self) -> np.ndarray:
        """One sample of the additive noise (n,) [N], [N·m], from the sensor's generator."""
        return self.noise_std * self._rng.standard_normal(self.n)
