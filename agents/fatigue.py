"""Muscle fatigue and recovery: the three-compartment model of Xia and Frey-Law (2008).

The motor units of the muscles that push are divided into fractions that are resting (M_R), active
(M_A) and fatigued (M_F), M_R + M_A + M_F = 1. A controller C(t) recruits resting units to meet the
target load TL (the wanted force as a fraction of the maximal voluntary force):

    dM_A/dt = C − F·M_A,   dM_F/dt = F·M_A − R·M_F,   dM_R/dt = −C + R·M_F,

    C = L_D·(TL − M_A)   if M_A < TL and M_R > TL − M_A
        L_D·M_R          if M_A < TL and M_R ≤ TL − M_A
        L_R·(TL − M_A)   if M_A ≥ TL

with F and R the fatigue and recovery rates and L_D = L_R the recruitment gains. The force the
person can deliver is the active fraction: while M_A keeps up with TL they push as they mean to;
once the resting pool is spent M_A falls below TL and so does their force. At rest (TL = 0) the
fatigued units recover at rate R.
"""

from __future__ import annotations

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

        Returns:
            The delivered fraction of the wanted force, min(1, M_A / TL) (1 when TL = 0).
        """
        tl = min(max(float(target_load), 0.0), 1.0)
        ma, mr, mf = self.active, self.resting, self.fatigued
        gain = self.recruitment_gain
        if ma < tl:
            c = gain * (tl - ma) if mr > tl - ma else gain * mr
        else:
            c = gain * (tl - ma)
        dt = control_dt
        fatigue = self.fatigue_rate * ma
        recovery = self.recovery_rate * mf
        # explicit Euler; the flows are clipped so that no pool goes negative
        c = min(c, mr / dt) if c > 0 else max(c, -ma / dt)
        ma = ma + dt * (c - fatigue)
        mf = mf + dt * (fatigue - recovery)
        mr = max(1.0 - ma - mf, 0.0)
        self.active, self.fatigued, self.resting = max(ma, 0.0), max(mf, 0.0), mr
        return 1.0 if tl <= 0.0 else min(1.0, self.active / tl)
