"""Muscle fatigue and recovery: the three-compartment model of Xia and Frey-Law (2008).

The motor units of the muscles that push are divided into fractions that are resting (M_R), active
(M_A) and fatigued (M_F), M_R + M_A + M_F = 1. A controller C(t) recruits resting units to meet the
target load TL (the wanted force as a fraction of the maximal voluntary force):

    dM_A/dt = C − F·M_A,   dM_F/dt = F·M_A − R·M_F,   dM_R/dt = −C + R·M_F,

    C = L_D·(TL − M_A)   if M_A < TL and M_R > TL − M_A
        L_D·M_R          if M_A < TL and M_R ≤ TL − M_A
        L_R·(TL − M_A)   if M_A ≥ TL

with F and R the fatigue and recovery rates and L_D = L_R the recruitment gains. The force the
person can deliver is capped by the residual capacity M_A + M_R (the units not fatigued): a fresh
person pushes as it means to, without any lag from the model; over a long push the fatigued pool
grows, the capacity falls below the wanted load and so does the force. At rest (TL = 0) the
fatigued units recover at rate R.
"""

from __future__ import annotations

import math

from mm_phri_env.exceptions import check_nonnegative, check_positive


class ThreeCompartmentFatigue:
    """The Xia–Frey-Law model, integrated with explicit Euler steps of the control period.

    Args:
        fatigue_rate: F [1/s], > 0.
        recovery_rate: R [1/s], ≥ 0.
        recruitment_gain: L_D = L_R [1/s], > 0.

    Raises:
        InvalidParameterError: on values outside their ranges.
    """

    def __init__(self, fatigue_rate: float, recovery_rate: float, recruitment_gain: float = 10.0) -> None:
        self.fatigue_rate = check_positive("fatigue_rate", fatigue_rate)
        self.recovery_rate = check_nonnegative("recovery_rate", recovery_rate)
        self.recruitment_gain = check_positive("recruitment_gain", recruitment_gain)
        self.reset()

    def reset(self) -> None:
        """Fully rested: every unit in the resting pool."""
        self.resting, self.active, self.fatigued = 1.0, 0.0, 0.0

    @property
    def capacity(self) -> float:
        """Residual capacity M_A + M_R: the largest load fraction the person could reach now."""
        return self.active + self.resting

    def step(self, target_load: float, control_dt: float) -> float:
        """Advance by ``control_dt`` [s] towards ``target_load`` (a fraction, clipped into [0, 1]).

        The load the muscles carry is the wanted one capped by the capacity at the start of the
        period; the pools are integrated with explicit Euler substeps short enough
        (recruitment_gain · h ≤ 0.5) to stay stable for any period.

        Returns:
            The delivered fraction of the wanted force, min(1, capacity / TL) (1 when TL = 0).
        """
        tl = min(max(float(target_load), 0.0), 1.0)
        capacity = self.capacity
        carried = min(tl, capacity)
        gain = self.recruitment_gain
        n = max(1, math.ceil(gain * control_dt / 0.5))
        h = control_dt / n
        for _ in range(n):
            ma, mr, mf = self.active, self.resting, self.fatigued
            if ma < carried:
                c = gain * (carried - ma) if mr > carried - ma else gain * mr
            else:
                c = gain * (carried - ma)
            fatigue = self.fatigue_rate * ma
            recovery = self.recovery_rate * mf
            ma = max(ma + h * (c - fatigue), 0.0)
            mf = max(mf + h * (fatigue - recovery), 0.0)
            self.active, self.fatigued = ma, mf
            self.resting = max(1.0 - ma - mf, 0.0)
        return 1.0 if tl <= 0.0 else min(1.0, capacity / tl)
