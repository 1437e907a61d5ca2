"""The virtual spring-damper between a participant's cursor and the end effector's handle.

A participant drags a handle at the end effector; the drag is a wrench on the robot through a
spring-damper from the cursor to the handle, as MuJoCo's viewer perturbs a body with a spring
from the mouse:

    F = K (x_cursor − x_handle) + D (v_cursor − v_handle),   |F| ≤ F_max,

on the linear axes (no torque: the cursor has no orientation). The defaults are a human hand's
order of magnitude: K = 300 N/m (an arm's endpoint stiffness is a few hundred N/m, Mussa-Ivaldi
et al. 1985; Burdet et al. 2001), D = 30 N·s/m (tens of N·s/m, Tsuji et al. 1995) and
F_max = 45 N (the person model's bearable force: 1.5 × the 30 N at the top of the guiding forces
between human partners, Sawers et al. 2017). The env's action is the wrench over its
``wrench_scale``, clipped to [-1, 1], which :meth:`VirtualSpring.action` returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, check_finite_number

#: The spring's defaults (see the module docstring): N/m, N·s/m, N.
STIFFNESS = 300.0
DAMPING = 30.0
MAX_FORCE = 45.0
#: The cursor velocity's low-pass [Hz]: a pointer samples at 60–125 Hz, so its difference per
#: control step is noisy; 10 Hz keeps a hand's motions (below about 5 Hz) and drops the rest.
CURSOR_CUTOFF_HZ = 10.0


@dataclass(frozen=True)
class VirtualSpring:
    """A spring-damper from the cursor to the handle (see the module docstring).

    Raises:
        InvalidParameterError: on a negative or non-finite setting, or a zero ``max_force``.
    """

    stiffness: float = STIFFNESS
    damping: float = DAMPING
    max_force: float = MAX_FORCE

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping", "max_force"):
            value = check_finite_number(name, getattr(self, name))
            if value < 0.0 or (name == "max_force" and value == 0.0):
                raise InvalidParameterError(
                    f"{name} must be {'> 0' if name == 'max_force' else '>= 0'} "
                    f"({'N' if name == 'max_force' else 'N/m' if name == 'stiffness' else 'N·s/m'}), "
                    f"got {value!r}")
            object.__setattr__(self, name, value)

    def force(self, cursor: np.ndarray, cursor_vel: np.ndarray, handle: np.ndarray,
              handle_vel: np.ndarray) -> np.ndarray:
        """The force on the handle [N], (d,) for d linear axes, its norm clipped to ``max_force``.

        Raises:
            InvalidShapeError: on arguments of unequal sizes.
        """
        c, cv = np.asarray(cursor, dtype=np.float64), np.asarray(cursor_vel, dtype=np.float64)
        h, hv = np.asarray(handle, dtype=np.float64), np.asarray(handle_vel, dtype=np.float64)
        if not c.shape == cv.shape == h.shape == hv.shape or c.ndim != 1:
            raise InvalidShapeError(
                f"cursor, cursor_vel, handle and handle_vel must be vectors of one size, got "
                f"{c.shape}, {cv.shape}, {h.shape}, {hv.shape}")
        f = self.stiffness * (c - h) + self.damping * (cv - hv)
        norm = math.sqrt(float(f @ f))
        if norm > self.max_force:
            f = f * (self.max_force / norm)
        return f

    def action(self, force: np.ndarray, wrench_scale: np.ndarray) -> np.ndarray:
        """The env's normalised action for ``force`` on its first linear axes (float32, clipped)."""
        scale = np.asarray(wrench_scale, dtype=np.float64)
        wrench = np.zeros(scale.shape[0])
        f = np.asarray(force, dtype=np.float64)
        wrench[: f.shape[0]] = f
        return np.clip(wrench / scale, -1.0, 1.0).astype(np.float32)


class CursorFilter:
    """The cursor's velocity, its difference per control step low-passed (first order)."""

    def __init__(self, size: int, dt: float, cutoff_hz: float = CURSOR_CUTOFF_HZ) -> None:
        self.dt = dt
        self.alpha = -math.expm1(-2.0 * math.pi * cutoff_hz * dt)
        self.last: np.ndarray | None = None
        self.velocity = np.zeros(size)

    def update(self, cursor: np.ndarray | None) -> np.ndarray:
        """This step's cursor velocity (zero while the cursor is up: ``cursor`` None)."""
        if cursor is None:
            self.last = None
            self.velocity[:] = 0.0
            return self.velocity
        c = np.asarray(cursor, dtype=np.float64)
        raw = np.zeros_like(c) if self.last is None else (c - self.last) / self.dt
        self.velocity = self.velocity + self.alpha * (raw - self.velocity)
        self.last = c.copy()
        return self.velocity
