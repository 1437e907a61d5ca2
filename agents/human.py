"""A scripted simulated person: intention, a spring-damper hand, delay, muscles, noise, tremor, fatigue.

:class:`HumanModel` holds every parameter of the person, each with its unit, default and where its
typical value comes from; :class:`ScriptedOperator` pushes the end effector the way that person
would. Each step it

1. perceives the end effector's pose and velocity as they were ``reaction_delay`` seconds ago;
2. updates its intention (:class:`~agents.intention.IntendedPath`: minimum-jerk reaches between
   the corners of the task's path at its preferred speed, re-planned when the end effector strays);
3. pushes with a spring-damper hand between the intended point and the perceived end effector,
   ``F = K · e + D · (v_intended − v)``, plus physiological tremor;
4. limits the force to what it can comfortably sustain, and to what its muscles still deliver
   (three-compartment fatigue);
5. passes the command through the muscles (:class:`~agents.limb.MotorSystem`: signal-dependent
   noise, then first-order activation dynamics).

Every feature has a switch; with all of them off the operator is a plain spring-damper follower
of the task's own reference, ``F = K (x_ref − x) + D (v_ref − ẋ)``.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from agents.fatigue import ThreeCompartmentFatigue
from agents.intention import IntendedPath, path_corners
from agents.limb import MotorSystem
from mm_phri_env._validation import check_mapping, check_rng
from mm_phri_env.exceptions import InvalidParameterError
from mm_phri_env.kinematics.poses import pose_error

#: Every HumanModel parameter: (unit, valid range as (low, high, low inclusive), typical-value source).
PARAMETERS: dict[str, tuple[str, tuple[float, float, bool], str]] = {
    "preferred_speed": ("m/s", (0.0, 2.0, False),
                        "assumed: comfortable hand-guiding of a robot, 0.2–0.6 m/s mean"),
    "settle_distance": ("m", (0.0, 1.0, False),
                        "assumed; keep it below the task's tolerance (5 cm) or corners are missed"),
    "replan_distance": ("m", (0.0, 10.0, False), "assumed"),
    "stiffness": ("N/m", (0.0, 5000.0, False),
                  "endpoint stiffness of the arm, a few hundred N/m (Mussa-Ivaldi et al. 1985; "
                  "Burdet et al. 2001)"),
    "damping": ("N·s/m", (0.0, 500.0, True),
                "endpoint damping, tens of N·s/m (Tsuji et al. 1995)"),
    "rotational_stiffness": ("N·m/rad", (0.0, 500.0, False), "assumed: wrist stiffness, a few N·m/rad"),
    "rotational_damping": ("N·m·s/rad", (0.0, 50.0, True), "assumed"),
    "max_force": ("N", (0.0, 1000.0, False),
                  "assumed: a force comfortably sustained while guiding, well below the "
                  "maximal pushes of ergonomic push-force tables"),
    "max_torque": ("N·m", (0.0, 100.0, False), "assumed"),
    "reaction_delay": ("s", (0.0, 1.0, True),
                       "voluntary feedback responses come 0.1–0.2 s after the stimulus"),
    "activation_time_constant": ("s", (0.0, 0.5, False),
                                 "muscle activation dynamics, tens of milliseconds (Zajac 1989)"),
    "noise_slope": ("-", (0.0, 1.0, True),
                    "signal-dependent motor noise: force SD grows linearly with force (Harris and "
                    "Wolpert 1998), a few per cent of it (Jones, Hamilton and Wolpert 2002)"),
    "noise_floor": ("N", (0.0, 50.0, True), "assumed: the noise left at zero force"),
    "tremor_frequency": ("Hz", (0.0, 30.0, False),
                         "physiological tremor 8–12 Hz in young adults, lower with age; "
                         "pathological (e.g. parkinsonian) tremor 4–6 Hz"),
    "tremor_amplitude": ("m", (0.0, 0.02, True),
                         "displacement of the intended point: physiological tens of micrometres, "
                         "pathological about a millimetre"),
    "max_voluntary_force": ("N", (0.0, 3000.0, False),
                            "assumed: a two-handed maximal push of a few hundred newtons"),
    "fatigue_rate": ("1/s", (0.0, 1.0, False),
                     "F of the three-compartment model, the order fitted for the shoulder by "
                     "Frey-Law, Looft and Heitsman (2012)"),
    "recovery_rate": ("1/s", (0.0, 1.0, True), "R of the same fit"),
    "recruitment_gain": ("1/s", (0.0, 100.0, False), "L_D = L_R = 10 (Xia and Frey-Law 2008)"),
}
#: The switches: each turns one feature of the person on or off.
FEATURES = ("intention", "delay", "activation", "noise", "tremor", "fatigue", "force_limit")


@dataclass(frozen=True)
class HumanModel:
    """A simulated person: every parameter with its unit and typical value (see :data:`PARAMETERS`).

    Attributes:
        preferred_speed: Mean speed of a reach [m/s] (peak 1.875× this). Default 0.4, assumed.
        settle_distance: Distance to a corner at which the next reach starts [m]. Default 0.03.
        replan_distance: Distance from the intended point that makes the person re-plan [m].
            Default 0.15, assumed.
        stiffness: Hand stiffness on linear axes [N/m]. Default 300.
        damping: Hand damping on linear axes [N·s/m]. Default 30.
        rotational_stiffness: Hand stiffness on angular axes [N·m/rad]. Default 5, assumed.
        rotational_damping: Hand damping on angular axes [N·m·s/rad]. Default 0.5, assumed.
        max_force: Largest force the person comfortably sustains [N]. Default 80, assumed.
        max_torque: Largest torque [N·m]. Default 8, assumed.
        reaction_delay: Feedback delay on what the person perceives [s]. Default 0.15.
        activation_time_constant: Muscle activation low-pass time constant [s]. Default 0.04.
        noise_slope: Motor noise SD per unit of force [-]. Default 0.02.
        noise_floor: Motor noise SD at zero force [N] (and N·m on torque axes, scaled by
            max_torque / max_force). Default 0.2.
        tremor_frequency: Tremor frequency [Hz]. Default 10 (physiological).
        tremor_amplitude: Tremor amplitude of the intended point [m]. Default 5e-5.
        max_voluntary_force: Maximal voluntary force, the fatigue model's 100 % [N]. Default 250.
        fatigue_rate: F [1/s]. Default 0.0182.
        recovery_rate: R [1/s]. Default 0.00168.
        recruitment_gain: L_D = L_R [1/s]. Default 10.
        intention, delay, activation, noise, tremor, fatigue, force_limit: The feature switches,
            all True by default.

    Raises:
        InvalidParameterError: on a value outside its range (the message gives the range and the
            unit), or a switch that is not a bool.
    """

    preferred_speed: float = 0.4
    settle_distance: float = 0.03
    replan_distance: float = 0.15
    stiffness: float = 300.0
    damping: float = 30.0
    rotational_stiffness: float = 5.0
    rotational_damping: float = 0.5
    max_force: float = 80.0
    max_torque: float = 8.0
    reaction_delay: float = 0.15
    activation_time_constant: float = 0.04
    noise_slope: float = 0.02
    noise_floor: float = 0.2
    tremor_frequency: float = 10.0
    tremor_amplitude: float = 5e-5
    max_voluntary_force: float = 250.0
    fatigue_rate: float = 0.0182
    recovery_rate: float = 0.00168
    recruitment_gain: float = 10.0
    intention: bool = True
    delay: bool = True
    activation: bool = True
    noise: bool = True
    tremor: bool = True
    fatigue: bool = True
    force_limit: bool = True
    profile: str = "default"

    def __post_init__(self) -> None:
        for name, (unit, (lo, hi, low_incl), _) in PARAMETERS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise InvalidParameterError(f"{name} must be a number [{unit}], got {value!r}")
            v = float(value)
            ok = (v >= lo if low_incl else v > lo) and v <= hi and math.isfinite(v)
            if not ok:
                bracket = "[" if low_incl else "("
                raise InvalidParameterError(
                    f"{name} must lie in {bracket}{lo:g}, {hi:g}] {unit}, got {value!r}")
            object.__setattr__(self, name, v)
        for name in FEATURES:
            if not isinstance(getattr(self, name), bool):
                raise InvalidParameterError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.max_force > self.max_voluntary_force:
            raise InvalidParameterError(
                f"max_force ({self.max_force} N) cannot exceed max_voluntary_force "
                f"({self.max_voluntary_force} N)")
        if not isinstance(self.profile, str):
            raise InvalidParameterError(f"profile must be a string, got {self.profile!r}")

    def without(self, *features: str) -> HumanModel:
        """A copy with the named features switched off (names from :data:`FEATURES`).

        Raises:
            InvalidParameterError: on an unknown feature name.
        """
        bad = [f for f in features if f not in FEATURES]
        if bad:
            raise InvalidParameterError(
                f"unknown feature(s) {', '.join(map(repr, bad))}; valid: {', '.join(FEATURES)}")
        changes: dict[str, Any] = dict.fromkeys(features, False)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The model as a plain dict (JSON-ready)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> HumanModel:
        """Rebuild a model from :meth:`to_dict` output.

        Raises:
            InvalidParameterError: on unknown keys or bad values.
        """
        valid = {f.name for f in fields(cls)}
        bad = sorted(set(data) - valid)
        if bad:
            raise InvalidParameterError(
                f"unknown HumanModel field(s) {', '.join(bad)}; valid: {', '.join(sorted(valid))}")
        return cls(**data)


class ScriptedOperator:
    """A simulated person described by a :class:`HumanModel`, behind the ``Operator`` protocol.

    Args:
        model: The person (default: :class:`HumanModel` defaults).

    Raises:
        InvalidParameterError: if ``model`` is not a HumanModel.
    """

    def __init__(self, model: HumanModel | None = None) -> None:
        model = HumanModel() if model is None else model
        if not isinstance(model, HumanModel):
            raise InvalidParameterError(f"model must be a HumanModel, got {type(model).__name__}")
        self.model = model
        self._ready = False

    def reset(self, info: dict[str, Any], rng: np.random.Generator | None = None) -> None:
        """Read the path, wrench scale and control period from the reset ``info``; draw the tremor phase.

        Raises:
            InvalidParameterError: if ``info`` lacks what the person needs.
        """
        check_mapping("info", info, ("reference", "wrench_scale", "control_dt", "ee_pose"),
                      "pass the info returned by env.reset()")
        m = self.model
        rng = check_rng("rng", rng)
        self._rng = rng
        ref = info["reference"]
        self._ref_pose = np.asarray(ref["pose"], dtype=np.float64)
        self._ref_vel = np.asarray(ref["velocity"], dtype=np.float64)
        self._dt = float(info["control_dt"])
        self._scale = np.asarray(info["wrench_scale"], dtype=np.float64)
        n = self._scale.shape[0]
        self._n = n
        self._planar = n == 3
        self._lin = np.array([True, True, False]) if self._planar else np.array([True] * 3 + [False] * 3)
        self._K = np.where(self._lin, m.stiffness, m.rotational_stiffness)
        self._D = np.where(self._lin, m.damping, m.rotational_damping)
        self._path = IntendedPath(path_corners(self._ref_pose, ref["segment"]), m.preferred_speed,
                                  settle_distance=m.settle_distance,
                                  replan_distance=m.replan_distance) if m.intention else None
        steps = round(m.reaction_delay / self._dt) if m.delay else 0
        self._seen: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=steps + 1)
        self._fatigue = ThreeCompartmentFatigue(m.fatigue_rate, m.recovery_rate,
                                                m.recruitment_gain) if m.fatigue else None
        self._motor = MotorSystem(m, self._lin, self._dt, rng)
        self._tremor_phase = rng.uniform(0.0, 2 * np.pi, size=int(self._lin.sum()))
        self._k = 0
        self.last_force = np.zeros(n)
        self.last_intended = self._ref_pose[0].copy()
        self._ready = True

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The normalised wrench for this step (see the module docstring for the steps).

        Raises:
            InvalidParameterError: if called before :meth:`reset`.
        """
        if not self._ready:
            raise InvalidParameterError("call reset(info) before act()")
        del obs
        m = self.model
        t = self._k * self._dt
        check_mapping("info", info, ("ee_pose",), "pass the info returned by env.step()")
        ee = np.asarray(info["ee_pose"], dtype=np.float64)
        vel = np.asarray(info.get("ee_velocity", np.zeros(self._n)), dtype=np.float64)
        self._seen.append((ee, vel))
        seen_pose, seen_vel = self._seen[0]  # the oldest kept: reaction_delay ago
        if self._path is not None:
            d = 2 if self._planar else 3
            self._path.update(t, seen_pose, float(np.linalg.norm(seen_vel[:d])))
            target, target_vel = self._path.intended(t)
        else:
            k = min(self._k + 1, self._ref_pose.shape[0] - 1)
            target, target_vel = self._ref_pose[k], self._ref_vel[k]
        force = self._K * pose_error(target, seen_pose) + self._D * (target_vel - seen_vel)
        if m.tremor and m.tremor_amplitude > 0.0:
            wave = np.sin(2 * np.pi * m.tremor_frequency * t + self._tremor_phase)
            force[self._lin] += m.stiffness * m.tremor_amplitude * wave
        if m.force_limit:
            force = _limit(force, self._lin, m.max_force, m.max_torque)
        if self._fatigue is not None:
            load = float(np.linalg.norm(force[self._lin])) / m.max_voluntary_force
            force = force * self._fatigue.step(load, self._dt)
        out = self._motor.step(force)
        self.last_force = out
        self.last_intended = target
        self._k += 1
        return np.clip(out / self._scale, -1.0, 1.0).astype(np.float32)

    @property
    def fatigue_capacity(self) -> float:
        """The fatigue model's residual capacity M_A + M_R (1 when fatigue is off)."""
        return 1.0 if self._fatigue is None else self._fatigue.capacity

    def __repr__(self) -> str:
        return f"ScriptedOperator(profile={self.model.profile!r})"


def _limit(force: np.ndarray, linear: np.ndarray, max_force: float, max_torque: float) -> np.ndarray:
    """Scale the force part to at most ``max_force`` and the torque part to ``max_torque``."""
    out = force.copy()
    for mask, cap in ((linear, max_force), (~linear, max_torque)):
        norm = float(np.linalg.norm(out[mask]))
        if norm > cap:
            out[mask] *= cap / norm
    return out
