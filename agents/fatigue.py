"""Muscle fatigue and recovery: the three-compartment model with rest recovery (3CC-r).

The motor units of the muscles that push are divided into fractions that are resting (M_R), active
(M_A) and fatigued (M_F), M_R + M_A + M_F = 1 (Xia and Frey-Law 2008). A controller C(t) recruits
resting units to meet the target load TL (the wanted force as a fraction of the maximal voluntary
force):

    dM_A/dt = C − F·M_A,   dM_F/dt = F·M_A − R_eff·M_F,   dM_R/dt = −C + R_eff·M_F,

    C = L_D·(TL − M_A)   if M_A < TL and M_R > TL − M_A
        L_D·M_R          if M_A < TL and M_R ≤ TL − M_A
        L_R·(TL − M_A)   if M_A ≥ TL

with F and R the fatigue and recovery rates and L_D = L_R the recruitment gains. Looft, Herkert
and Frey-Law (2018) added a rest multiplier: while the muscles rest, the fatigued units recover
r times faster, R_eff = r·R (blood flow returns; r = 15 fitted the ankle, knee and elbow, and
Looft and Frey-Law (2020) found r = 15 best for shoulder flexion); under load R_eff = R. Here a
load below :data:`REST_LOAD` counts as rest (assumed: the hand resting on the handle, holding a
few newtons, is not working).

The force the person can deliver is capped by the residual capacity M_A + M_R (the units not
fatigued): a fresh person pushes as it means to, without any lag from the model; over a long push
the fatigued pool grows, the capacity falls below the wanted load and so does the force.

The state is an array over people (one row per person); a single person is a model of size 1,
or ``size=None`` for plain floats.
"""

from __future__ import annotations

import math

import numpy as np

from mm_phri_env.exceptions import check_nonnegative, check_positive

#: A target load (fraction of the maximal voluntary force) below which the muscles count as resting.
REST_LOAD = 0.02


class ThreeCompartmentFatigue:
    """The 3CC-r model, integrated with explicit Euler steps of the control period.

    Args:
        fatigue_rate: F [1/s], > 0 (a number, or one per person).
        recovery_rate: R [1/s], ≥ 0.
        recruitment_gain: L_D = L_R [1/s], > 0.
        rest_recovery: The rest multiplier r, ≥ 1 (1: the original 3CC model).
        size: Number of people; None keeps scalars (``step`` then returns a float).

    Raises:
        InvalidParameterError: on values outside their ranges.
    """

    def __init__(self, fatigue_rate: float | np.ndarray, recovery_rate: float | np.ndarray,
                 recruitment_gain: float | np.ndarray = 10.0, rest_recovery: float | np.ndarray = 1.0,
                 size: int | None = None) -> None:
        self._scalar = size is None
        n = 1 if size is None else int(size)
        self.fatigue_rate = _per_row("fatigue_rate", fatigue_rate, n, check_positive)
        self.recovery_rate = _per_row("recovery_rate", recovery_rate, n, check_nonnegative)
        self.recruitment_gain = _per_row("recruitment_gain", recruitment_gain, n, check_positive)
        self.rest_recovery = _per_row("rest_recovery", rest_recovery, n, check_positive)
        self._pools = np.zeros((3, n))  # resting, active, fatigued
        self.reset()

    def reset(self, rows: np.ndarray | slice | None = None) -> None:
        """Fully rested (every unit in the resting pool), for every person or the given rows."""
        r = slice(None) if rows is None else rows
        self._pools[0, r] = 1.0
        self._pools[1, r] = 0.0
        self._pools[2, r] = 0.0

    def _out(self, a: np.ndarray) -> float | np.ndarray:
        return float(a[0]) if self._scalar else a.copy()

    @property
    def resting(self) -> float | np.ndarray:
        """M_R."""
        return self._out(self._pools[0])

    @property
    def active(self) -> float | np.ndarray:
        """M_A."""
        return self._out(self._pools[1])

    @property
    def fatigued(self) -> float | np.ndarray:
        """M_F."""
        return self._out(self._pools[2])

    @property
    def capacity(self) -> float | np.ndarray:
        """Residual capacity M_A + M_R: the largest load fraction the person could reach now."""
        return self._out(self._pools[1] + self._pools[0])

    def step(self, target_load: float | np.ndarray, control_dt: float) -> float | np.ndarray:
        """Advance by ``control_dt`` [s] towards ``target_load`` (fractions, clipped into [0, 1]).

        The load the muscles carry is the wanted one capped by the capacity at the start of the
        period; the pools are integrated with explicit Euler substeps short enough
        (recruitment_gain · h ≤ 0.5) to stay stable for any period.

        Returns:
            The delivered fraction of the wanted force, min(1, capacity / TL) (1 when TL = 0).
        """
        tl = np.minimum(np.maximum(np.asarray(target_load, dtype=np.float64).reshape(-1), 0.0), 1.0)
        mr, ma, mf = self._pools[0].copy(), self._pools[1].copy(), self._pools[2].copy()
        capacity = ma + mr
        carried = np.minimum(tl, capacity)
        gain = self.recruitment_gain
        recovery = np.where(tl < REST_LOAD, self.rest_recovery * self.recovery_rate,
                            self.recovery_rate)
        # each person's own number of substeps, so a person steps the same alone or in a crowd
        n = np.maximum(np.ceil(gain * control_dt / 0.5), 1.0)
        h = control_dt / n
        for i in range(int(n.max())):
            c = np.where(ma < carried, np.where(mr > carried - ma, gain * (carried - ma), gain * mr),
                         gain * (carried - ma))
            fat = self.fatigue_rate * ma
            rec = recovery * mf
            live = i < n
            ma_new = np.maximum(ma + h * (c - fat), 0.0)
            mf_new = np.maximum(mf + h * (fat - rec), 0.0)
            ma = np.where(live, ma_new, ma)
            mf = np.where(live, mf_new, mf)
            mr = np.where(live, np.maximum(1.0 - ma - mf, 0.0), mr)
        self._pools[0], self._pools[1], self._pools[2] = mr, ma, mf
        out = np.where(tl <= 0.0, 1.0, np.minimum(1.0, capacity / np.where(tl > 0.0, tl, 1.0)))
        return float(out[0]) if self._scalar else out


def endurance_time(target_load: float, fatigue_rate: float, recovery_rate: float) -> float:
    """The 3CC model's endurance time [s] of a sustained load (closed form; inf if sustainable).

    With M_A held at TL (recruitment is fast next to fatigue), M_F(t) = (TL·F/R)(1 − e^(−R t)),
    and the task fails when the capacity 1 − M_F falls to TL.
    """
    tl = float(target_load)
    if recovery_rate == 0.0:
        return (1.0 - tl) / (tl * fatigue_rate)
    x = (1.0 - tl) * recovery_rate / (tl * fatigue_rate)
    return math.inf if x >= 1.0 else -math.log(1.0 - x) / recovery_rate


def _per_row(name: str, value: float | np.ndarray, n: int, check) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        check(name, float(arr))
        return np.full(n, float(arr))
    arr = arr.reshape(-1)
    for v in arr:
        check(name, float(v))
    if arr.shape[0] != n:
        from mm_phri_env.exceptions import InvalidShapeError

        raise InvalidShapeError(f"{name} must be a number or {n} numbers, got {arr.shape[0]}")
    return arr.copy()
