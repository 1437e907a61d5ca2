"""A scripted simulated person, over rows of people: pacing, a spring-damper hand, delay, muscles, tremor.

:class:`HumanModel` holds every parameter of one person, each with its unit, default and where its
typical value comes from; :class:`ScriptedOperator` pushes the end effector the way one person
(or N people, one per row of a native vector env) would. Each control step, for every row, it

1. perceives the end effector's pose and velocity as they were ``reaction_delay`` seconds ago;
2. updates its intention (:class:`~agents.intention.ReachPlanner`: smooth reaches between the
   corners of the task's path; feature ``intention``), each timed by effort (feature ``pacing``:
   the planned peak force against the admittance it expects, at most ``comfortable_force``,
   with the preferred speed as an upper bound), re-planned smoothly from the intended motion's
   current state when the end effector falls behind;
3. pushes with a spring-damper hand, ``F = K · e + D · ė``, plus (feature ``pacing``) the
   feed-forward force of the intended motion through the admittance it expects,
   ``M ẍ_int + C ẋ_int``; with pacing the error e compares what it sees with what it intended
   when that happened (an internal forward model), so a robot that follows the plan needs no
   correction;
4. limits the voluntary force to what it can give (feature ``force_limit``), less a margin for
   its tremor and noise, and to what its muscles still deliver (feature ``fatigue``: the 3CC-r
   model, which also lowers the force it plans with, so a tired person slows down);
5. passes the command through the muscles (signal-dependent noise, feature ``noise``; the
   activation low-pass, feature ``activation``);
6. adds its tremor (feature ``tremor``): the hand's mass times the acceleration of a narrow-band
   oscillation whose frequency and amplitude wander, riding on the voluntary force;
7. clips the result to ``max_force``/``max_torque``: a ceiling is a ceiling, noise and tremor
   included.

Every episode each person draws its own trial-to-trial variation (feature ``variability``: its
pace, its reaction delay, where each reach ends) from its own random stream, seeded by the
person's ``seed`` and the episode. With every feature off the operator is a plain spring-damper
follower of the task's own reference, ``F = K (x_ref − x) + D (v_ref − ẋ)``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from agents import _kernels
from agents._kernels import COCONTRACTION, EASE, HELD, PACE, PAUSED, RELAXATION
from agents.body import Body
from agents.fatigue import ThreeCompartmentFatigue
from agents.intention import MAX_CORRECTIONS, OVERLAP, ReachPlanner, corner_rests
from mm_phri_env._validation import check_mapping
from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, InvalidTypeError
from mm_phri_env.kinematics._pose_kernels import pose_error_rows
from mm_phri_env.kinematics.poses import linear_axes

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
                         "displacement of the hand: physiological tens of micrometres (about 0.01 g "
                         "at 8–12 Hz, Elble 2003), pathological about a millimetre at a moderate "
                         "rating (Elble 2016)"),
    "max_voluntary_force": ("N", (0.0, 3000.0, False),
                            "assumed: a two-handed maximal push of a few hundred newtons"),
    "fatigue_rate": ("1/s", (0.0, 1.0, False),
                     "F of the three-compartment model, the order fitted for the shoulder by "
                     "Frey-Law, Looft and Heitsman (2012)"),
    "recovery_rate": ("1/s", (0.0, 1.0, True), "R of the same fit"),
    "recruitment_gain": ("1/s", (0.0, 100.0, False), "L_D = L_R = 10 (Xia and Frey-Law 2008)"),
    "comfortable_force": ("N", (0.0, 1000.0, False),
                          "the planned peak force of a reach: guiding forces between human partners "
                          "are 10–30 N (Sawers et al. 2017)"),
    "hand_mass": ("kg", (0.0, 10.0, False),
                  "mass of the hand and forearm that the tremor moves: about 2.2 % of body mass "
                  "(de Leva 1996), 1.5–1.8 kg"),
    "tremor_bandwidth": ("Hz", (0.0, 5.0, True),
                         "SD of the tremor frequency's wander: it varies by about 2.5 Hz within a "
                         "person (Elble 2003)"),
    "endpoint_sd": ("m", (0.0, 0.05, True),
                    "scatter of where a reach ends, a few millimetres for reaches of tens of "
                    "centimetres (van Beers, Haggard and Wolpert 2004)"),
    "pace_cv": ("-", (0.0, 0.5, True),
                "trial-to-trial coefficient of variation of the pace: assumed, a few per cent, as "
                "produced durations vary by 3–10 % (Wing and Kristofferson 1973)"),
    "delay_cv": ("-", (0.0, 0.5, True),
                 "trial-to-trial coefficient of variation of the reaction delay: assumed, about 10 %"),
    "rest_recovery": ("-", (1.0, 100.0, True),
                      "the 3CC-r rest multiplier r: 15 for ankle, knee and elbow (Looft, Herkert and "
                      "Frey-Law 2018), best for the shoulder too (Looft and Frey-Law 2020)"),
    "intrinsic_share": ("-", (0.0, 1.0, True),
                        "share of the endpoint stiffness and damping that acts without delay (the "
                        "muscles' own visco-elasticity and short-latency reflexes): assumed 0.5; "
                        "intrinsic stiffness is of the order of the reflex one (Kearney, Stein "
                        "and Parameswaran 1997, at the ankle); the rest comes with the voluntary "
                        "latency"),
    "cocontraction_gain": ("-", (0.0, 10.0, True),
                           "rise of the intrinsic damping at full co-contraction, as a multiple of "
                           "its relaxed value: joint impedance rises two- to threefold with "
                           "co-contraction (Gomi and Osu 1998; Milner and Cloutier 1993)"),
    "reflex_delay": ("s", (0.0, 0.1, True),
                     "latency of the long-latency reflex that sets co-contraction, 50–100 ms "
                     "(Pruszynski and Scott 2012)"),
    "oscillation_threshold": ("N", (0.0, 50.0, False),
                              "RMS of the felt force's 0.5–4 Hz band at which the person starts to "
                              "adapt: assumed 3 N, above a tremor's share of that band and below "
                              "the 5 N of the study's instability index"),
    "adaptation_time": ("s", (0.0, 5.0, False),
                        "how fast the adaptation rises: it grows by (felt / threshold − 1) per "
                        "adaptation_time while the felt oscillation passes the threshold, so at "
                        "twice the threshold it goes from none to full in 0.3 s (assumed), "
                        "within a cycle of the slowest oscillation; impedance adapts within a "
                        "movement, in proportion to the error above a threshold (Franklin et "
                        "al. 2008's V-shaped learning law)"),
    "relaxation_time": ("s", (0.0, 100.0, False),
                        "time constant of its decay while the felt oscillation is below the "
                        "threshold: assumed 10 s, as learned impedance persists over several "
                        "movements (Burdet et al. 2001) and is shed slowly for efficiency "
                        "(Franklin et al. 2008)"),
    "relaxed_share": ("-", (0.0, 1.0, True),
                      "the voluntary stiffness and damping at full adaptation, as a share of their "
                      "nominal values: assumed 0.3; endpoint stiffness follows grip force (Takagi "
                      "et al. 2020), so relaxing the grip lowers it"),
    "slowing": ("-", (0.0, 1.0, True),
                "how much slower the plan runs at full adaptation: assumed 0.5 (slower "
                "movements need less force and feedback: the speed–accuracy trade-off)"),
    "pause_ratio": ("-", (1.0, 100.0, False),
                    "the felt oscillation, as a multiple of the threshold, that makes the person "
                    "hold still until it falls below the threshold again: assumed 3"),
    "bearable_ratio": ("-", (1.0, 10.0, True),
                       "the force a person bears before easing off, as a multiple of its "
                       "comfortable force: assumed 1.5"),
    "submovement_length": ("m", (0.0, 100.0, False),
                           "the longest sub-movement of a reach: assumed 2 m, about three of a "
                           "person's steps; long movements are made of sub-movements (Doeringer "
                           "and Hogan 1998)"),
    "twitch_time": ("s", (0.0, 0.5, False),
                    "contraction time of the motor-unit twitch that shapes the motor noise: "
                    "30–90 ms across a pool (Fuglevand, Winter and Patla 1993); 0.06 s"),
    "age": ("years", (0.0, 120.0, True),
            "the person's age: assumed 35; it sets the elderly profile's tremor frequency when a "
            "population is drawn and nothing else"),
    "primary_bias": ("-", (-3.0, 3.0, True),
                     "mean error of a primary movement's extent, in SDs of it: assumed −0.5, as "
                     "primary movements tend to undershoot (Elliott et al. 2010)"),
    "primary_cv": ("s", (0.0, 1.0, True),
                   "SD of a primary movement's extent per unit of its mean speed: the scatter "
                   "grows in proportion to the mean speed (Meyer et al. 1988); assumed 0.05 s, "
                   "3 cm for a 0.3 m reach in 0.5 s"),
    "ease_time": ("s", (0.0, 5.0, False),
                  "time constant of easing off and of picking up the pace again: assumed 0.25 s, "
                  "the voluntary latency's order"),
}
#: The switches: each turns one feature of the person on or off.
FEATURES = ("intention", "delay", "activation", "noise", "tremor", "fatigue", "force_limit", "pacing",
            "variability", "grip", "cocontraction", "relax", "slow_down", "ease_off",
            "submovements")

#: The band of the felt force the person reads for oscillation [Hz] (assumed: it spans the coupled
#: oscillations of a light admittance, 0.8–3 Hz here, and stops short of a tremor, which the person
#: knows as its own), and the window of its mean square [s] (assumed: a cycle at 2 Hz).
FELT_BAND = (0.5, 4.0)
FELT_WINDOW = 0.5
#: The longest a person holds still while the robot shakes [s], and how long it then goes on
#: before it would hold still again [s] (both assumed).
MAX_PAUSE = 2.0
REFRACTORY = 2.0


#: Bounds of the per-episode factors (pace, delay) and of the per-reach pace factor.
_EPISODE_FACTOR = (0.7, 1.4)
_REACH_FACTOR = (0.85, 1.2)


@dataclass(frozen=True)
class HumanModel:
    """A simulated person: every parameter with its unit and typical value (see :data:`PARAMETERS`).

    Attributes:
        preferred_speed: Mean speed of a reach [m/s] (peak 1.875× this): an upper bound once the
            person paces by effort. Default 0.4, assumed.
        settle_distance: Distance to a corner at which the next reach starts [m]. Default 0.03.
        replan_distance: Distance between the end effector and the intended point that makes the
            person re-plan [m]. Default 0.15, assumed.
        stiffness: Hand stiffness on linear axes [N/m]. Default 300.
        damping: Hand damping on linear axes [N·s/m]. Default 30.
        rotational_stiffness: Hand stiffness on angular axes [N·m/rad]. Default 5, assumed.
        rotational_damping: Hand damping on angular axes [N·m·s/rad]. Default 0.5, assumed.
        max_force: The person's force ceiling [N]: the applied force never exceeds it. Default 80.
        max_torque: The torque ceiling [N·m]. Default 8, assumed.
        reaction_delay: Feedback delay on what the person perceives [s]. Default 0.15.
        activation_time_constant: Muscle activation low-pass time constant [s]. Default 0.04.
        noise_slope: Motor noise SD per unit of force [-]. Default 0.02.
        noise_floor: Motor noise SD at zero force [N] (and N·m on torque axes, scaled by
            max_torque / max_force). Default 0.2.
        tremor_frequency: Centre frequency of the tremor [Hz]. Default 10 (physiological).
        tremor_amplitude: Displacement amplitude of the hand's tremor [m]. Default 5e-5.
        max_voluntary_force: Maximal voluntary force, the fatigue model's 100 % [N]. Default 250.
        fatigue_rate: F [1/s]. Default 0.0182 (shoulder).
        recovery_rate: R [1/s]. Default 0.00168 (shoulder).
        recruitment_gain: L_D = L_R [1/s]. Default 10.
        comfortable_force: Planned peak force of a reach [N]. Default 30 (the top of the band).
        hand_mass: Mass the tremor accelerates [kg]. Default 1.5.
        tremor_bandwidth: SD of the tremor frequency's wander [Hz]. Default 0.6.
        endpoint_sd: SD of where a reach ends, per axis [m]. Default 0.004.
        pace_cv: Trial-to-trial CV of the pace [-]. Default 0.04.
        delay_cv: Trial-to-trial CV of the reaction delay [-]. Default 0.1.
        rest_recovery: The 3CC-r rest multiplier r [-]. Default 15.
        intrinsic_share: Share of the stiffness and damping that acts without delay [-]
            (feature ``grip``; the rest acts after ``reaction_delay``). Default 0.5.
        cocontraction_gain: Rise of the intrinsic damping at full co-contraction [-] (feature
            ``cocontraction``). Default 2.
        reflex_delay: Latency of co-contraction after the felt oscillation [s]. Default 0.06.
        oscillation_threshold: Felt oscillation (RMS of the felt force's 0.5–4 Hz band) at which
            the person starts to adapt [N]; above it the adaptation grows with the excess.
            Default 3.
        adaptation_time: How fast the adaptation rises [s]: by (felt / threshold − 1) per this
            time while the felt oscillation passes the threshold. Default 0.3.
        relaxation_time: Time constant of un-adapting while calm [s]. Default 10.
        relaxed_share: Voluntary stiffness and damping at full adaptation, as a share [-]
            (feature ``relax``). Default 0.3.
        slowing: Share by which the plan slows at full adaptation [-] (feature ``slow_down``,
            which also pauses the plan above ``pause_ratio`` × the threshold). Default 0.5.
        pause_ratio: Felt oscillation, in thresholds, that makes the person hold still [-].
            Default 3.
        bearable_ratio: Force borne before easing off, in comfortable forces [-] (feature
            ``ease_off``). Default 1.5.
        ease_time: Time constant of easing off and back [s]. Default 0.25.
        submovement_length: The longest sub-movement [m] (feature ``submovements``: a longer
            reach is split into overlapping sub-movements, the primary movement ends off the aim
            and corrective sub-movements follow while the hand rests outside
            ``settle_distance``). Default 2.
        age: Age [years]; the population draw sets the elderly tremor frequency from it.
            Default 35.
        twitch_time: Contraction time of the twitch that shapes the motor noise [s]. Default
            0.06.
        primary_bias: Mean error of a primary movement's extent, in SDs of it [-]. Default −0.5
            (an undershoot).
        primary_cv: SD of a primary movement's extent per unit of its mean speed [s]. Default
            0.05.
        seed: The person's own random seed (an integer ≥ 0; :func:`~agents.sample_population`
            draws one per person). Default 0.
        intention, delay, activation, noise, tremor, fatigue, force_limit, pacing, variability,
        grip, cocontraction, relax, slow_down, ease_off, submovements:
            The feature switches, all True by default.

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
    comfortable_force: float = 30.0
    hand_mass: float = 1.5
    tremor_bandwidth: float = 0.6
    endpoint_sd: float = 0.004
    pace_cv: float = 0.04
    delay_cv: float = 0.1
    rest_recovery: float = 15.0
    intrinsic_share: float = 0.5
    cocontraction_gain: float = 2.0
    reflex_delay: float = 0.06
    oscillation_threshold: float = 3.0
    adaptation_time: float = 0.3
    relaxation_time: float = 10.0
    relaxed_share: float = 0.3
    slowing: float = 0.5
    pause_ratio: float = 3.0
    bearable_ratio: float = 1.5
    ease_time: float = 0.25
    submovement_length: float = 2.0
    age: float = 35.0
    twitch_time: float = 0.06
    primary_bias: float = -0.5
    primary_cv: float = 0.05
    seed: int = 0
    intention: bool = True
    delay: bool = True
    activation: bool = True
    noise: bool = True
    tremor: bool = True
    fatigue: bool = True
    force_limit: bool = True
    pacing: bool = True
    variability: bool = True
    grip: bool = True
    cocontraction: bool = True
    relax: bool = True
    slow_down: bool = True
    ease_off: bool = True
    submovements: bool = True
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
        if (isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer)
                or not 0 <= int(self.seed) < 2**63):
            raise InvalidParameterError(f"seed must be an integer in [0, 2**63), got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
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
        """Rebuild a model from :meth:`to_dict` output (missing fields take their defaults).

        Raises:
            InvalidParameterError: on unknown keys or bad values.
        """
        valid = {f.name for f in fields(cls)}
        bad = sorted(set(data) - valid)
        if bad:
            raise InvalidParameterError(
                f"unknown HumanModel field(s) {', '.join(bad)}; valid: {', '.join(sorted(valid))}")
        return cls(**data)

    def tremor_force(self) -> float:
        """Amplitude of the tremor's force at the handle [N]: hand mass × (2π f)² × amplitude."""
        return self.hand_mass * (2.0 * math.pi * self.tremor_frequency) ** 2 * self.tremor_amplitude


class ActParts(NamedTuple):
    """:meth:`ScriptedOperator.kernel_parts`: the compiled act's arguments, grouped by where they go."""

    perceive: tuple[Any, ...]
    decide: tuple[Any, ...]
    target: tuple[Any, ...]
    hand: tuple[Any, ...]
    grip_body: tuple[Any, ...]
    work: tuple[np.ndarray, ...]  # x, v, a, to_corner, codes
    seen: tuple[np.ndarray, ...]  # the perceived pose, the time
    counter: np.ndarray  # each row's step counter (the reference's index)


class ScriptedOperator:
    """One simulated person, or N of them acting for a native vector env, behind the ``Operator`` protocol.

    With one :class:`HumanModel` the operator acts for a single env: ``reset(info, rng)`` with
    the env's reset info joined with its episode's (``envs.episode_info(env, info)``),
    ``act(obs, info)`` → an (n_task,) action. With a sequence of N models
    it acts for a vector env of N sub-envs: ``reset(infos, rngs)`` with the vector env's reset
    infos, ``act(obs, infos)`` → (N, n_task) actions; rows whose sub-env was reset by the vector
    env's autoreset (their infos carry a new ``reference``) start a new episode on their own. The
    single person is N = 1 of the same code, and row i of N behaves bit for bit as a single
    operator of model i would.

    Each step runs as two compiled kernels over the rows (:mod:`agents._kernels`); the numpy code
    of :meth:`_act_reference` is their reference, and the two agree bit for bit (tested).

    Args:
        models: The person (default: :class:`HumanModel` defaults) or a sequence of people.
        compiled: Act through the compiled kernels (True) or the numpy reference (False).
        keep_learning: Carry each row's learnt grip (its co-contraction and relaxation) from one
            episode into the next, as a person's learnt impedance carries from trial to trial
            (Burdet et al. 2001; Franklin et al. 2008): the rest between trials does not undo
            it, only calm movement does (``relaxation_time``). False (the default): every
            episode starts unadapted. A study's ``practice`` episodes use it.

    Raises:
        InvalidParameterError: if a model is not a HumanModel, or the sequence is empty.
    """

    def __init__(self, models: HumanModel | Sequence[HumanModel] | None = None,
                 compiled: bool = True, keep_learning: bool = False) -> None:
        if models is None:
            models = HumanModel()
        self._single = isinstance(models, HumanModel)
        people = [models] if isinstance(models, HumanModel) else list(models) \
            if isinstance(models, Sequence) and not isinstance(models, str) else None
        if not people or not all(isinstance(m, HumanModel) for m in people):
            raise InvalidParameterError(
                f"models must be a HumanModel or a non-empty sequence of them, got {models!r:.80}")
        self.models: tuple[HumanModel, ...] = tuple(people)
        self.n = len(people)
        self.compiled = bool(compiled)
        if not isinstance(keep_learning, bool | np.bool_):
            raise InvalidParameterError(f"keep_learning must be True or False, got {keep_learning!r:.80}")
        self.keep_learning = bool(keep_learning)
        self._ready = False
        self._reset_info: dict[str, Any] | None = None
        self._episodes = np.zeros(self.n, dtype=np.int64)
        col = {f: np.array([getattr(m, f) for m in people], dtype=np.float64) for f in PARAMETERS}
        self._p = col
        self._on = {f: np.array([getattr(m, f) for m in people], dtype=bool) for f in FEATURES}
        self._seeds = [m.seed for m in people]

    @property
    def model(self) -> HumanModel:
        """The person (of a single operator; the first row's of a batched one)."""
        return self.models[0]

    # -- reset ------------------------------------------------------------------------------------
    def reset(self, info: dict[str, Any],
              rng: np.random.Generator | Sequence[np.random.Generator] | None = None) -> None:
        """Start an episode for every row from the env's reset ``info``.

        Args:
            info: A single env's reset info joined with its episode's
                (``envs.episode_info(env, info)``; one person), or a vector env's batched
                reset info (next-step mode).
            rng: A generator (one person), a sequence of N generators, or None. Each person's
                stream is seeded by its ``seed`` and an episode key drawn from its generator;
                without one the key is the person's episode count, so an operator reset without
                a generator is deterministic and its episodes still differ.

        Raises:
            InvalidParameterError: if ``info`` lacks what the person needs.
        """
        self.reset_rows(np.arange(self.n), info, rng)

    def reset_rows(self, rows: Sequence[int] | np.ndarray, info: dict[str, Any],
                   rng: np.random.Generator | Sequence[np.random.Generator] | None = None) -> None:
        """Start new episodes for ``rows`` only (see :meth:`reset`); ``info`` is the env's (batched) info."""
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        if rows.size and (rows.min() < 0 or rows.max() >= self.n):
            raise InvalidParameterError(f"rows must lie in [0, {self.n}), got {rows!r}")
        gens = self._generators(rows, rng)
        per_row = [self._row_info(info, int(r)) for r in rows]
        for ri in per_row:
            check_mapping("info", ri, ("reference", "wrench_scale", "control_dt", "ee_pose"),
                          "pass envs.episode_info(env, info) of env.reset()'s info")
        first = per_row[0] if per_row else None
        if first is not None and not self._ready:
            self._allocate(first)
        self._reset_rows(rows, per_row, gens)
        self._reset_info = info  # the first act after a reset reads it again: not a new episode
        self._ready = True

    def end_rows(self, rows: Sequence[int] | np.ndarray) -> None:
        """Note that ``rows``' episodes have ended (:func:`~mm_phri_env.episode_log.iter_episodes` calls it).

        With ``keep_learning``, their next episode starts from the grip they had now, although
        the operator goes on acting on them while other rows run.
        """
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        if rows.size and (rows.min() < 0 or rows.max() >= self.n):
            raise InvalidParameterError(f"rows must lie in [0, {self.n}), got {rows!r}")
        if not self._ready:
            return
        self._learnt[rows] = self._grip[rows][:, [COCONTRACTION, RELAXATION]]
        self._ended[rows] = True

    def _generators(self, rows: np.ndarray, rng: Any) -> list[np.random.Generator]:
        if rng is None:
            keys = [int(self._episodes[r]) for r in rows]
        elif isinstance(rng, np.random.Generator):
            if rows.size > 1:
                raise InvalidTypeError(
                    f"rng must be a sequence of {rows.size} Generators (one per person) or None, got one")
            keys = [int(rng.integers(2**63))]
        elif isinstance(rng, Sequence) and len(rng) == rows.size and all(
                isinstance(g, np.random.Generator) for g in rng):
            keys = [int(g.integers(2**63)) for g in rng]
        else:
            raise InvalidTypeError(
                f"rng must be a numpy Generator, a sequence of {rows.size} of them, or None, "
                f"got {rng!r:.80}")
        self._episodes[rows] += 1
        return [np.random.default_rng([self._seeds[r], k]) for r, k in zip(rows, keys, strict=True)]

    def _row_info(self, info: dict[str, Any], r: int) -> dict[str, Any]:
        """Row ``r``'s view of a single env's info (one person) or a vector env's batched info."""
        if not isinstance(info, dict):
            raise InvalidParameterError(f"info must be the dict env.reset() returns, got {info!r:.80}")
        if self._single:
            return info
        out = {}
        for key, value in info.items():
            if key.startswith("_"):
                continue
            try:
                out[key] = value[r]
            except (TypeError, IndexError, KeyError):
                out[key] = value
        return out

    def _allocate(self, info: dict[str, Any]) -> None:
        """The row arrays, sized from the first reset info (task width, control period)."""
        N = self.n
        scale = np.asarray(info["wrench_scale"], dtype=np.float64).reshape(-1)
        k = scale.shape[0]
        if k not in (3, 6):
            raise InvalidShapeError(f"wrench_scale must have 3 or 6 entries, got {k}")
        self._k = k
        self._planar = k == 3
        self._L = 3 if self._planar else 7
        self._d = 2 if self._planar else 3
        self._dt = float(info["control_dt"])
        self._lin = linear_axes(k)
        self._dl = int(self._lin.sum())
        p, on = self._p, self._on
        lin = self._lin
        self._K = np.where(lin, p["stiffness"][:, None], p["rotational_stiffness"][:, None])
        self._D = np.where(lin, p["damping"][:, None], p["rotational_damping"][:, None])
        # the largest delay a person can draw (its delay × the largest episode factor) fits the rings
        self._ring = max(math.ceil(float(p["reaction_delay"].max()) * _EPISODE_FACTOR[1] / self._dt),
                         math.ceil(float(p["reflex_delay"].max()) / self._dt)) + 2
        S, L = self._ring, self._L
        self._seen_pose = np.zeros((N, S, L))
        self._seen_vel = np.zeros((N, S, k))
        self._int_pose = np.zeros((N, S, L))
        self._int_vel = np.zeros((N, S, k))
        self._w = np.zeros(N, dtype=np.int64)
        self._lag = np.zeros(N, dtype=np.int64)
        self._scale = np.ones((N, k))
        self._M = np.zeros((N, k))
        self._C = np.zeros((N, k))
        self._step = np.zeros(N, dtype=np.int64)
        self._force_plan = np.full(N, np.inf)
        self._orient = np.zeros((N, L))
        self._refs: list[tuple[np.ndarray, np.ndarray] | None] = [None] * N
        self.planner = ReachPlanner(N, "planar" if self._planar else "spatial")
        #: The muscles and hands of the rows (shared with the learned person's limb).
        self.body = Body(p, on, lin, self._dt, compiled=self.compiled)
        self._vcap_force = self.body.voluntary_force
        self._last_intended = np.zeros((N, L))
        # the compiled step's work arrays, and the rows that follow the reference
        d = self._d
        self._work = (np.zeros((N, L)), np.zeros((N, k)), np.zeros(N, dtype=np.int64), np.zeros(N),
                      np.zeros((N, d)), np.zeros((N, d)), np.zeros((N, d)), np.zeros(N),
                      np.zeros(N, dtype=np.int64))
        self._ref_rows = np.flatnonzero(~on["intention"])
        self._ref_now = (np.zeros((N, L)), np.zeros((N, k)))
        self._padded: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None  # references()
        # the grip: what the person feels (the felt force's band, its mean square, delayed in a
        # ring), how far it has adapted, and the pace of its plan
        self._share = np.where(on["grip"], p["intrinsic_share"], 0.0)
        dt = self._dt
        tau = 1.0 / (2.0 * np.pi * FELT_BAND[0])
        self._felt_coef = np.array([tau / (tau + dt), -math.expm1(-2.0 * np.pi * FELT_BAND[1] * dt),
                                    -math.expm1(-dt / FELT_WINDOW)])
        self._adapt_coef = np.stack([-np.expm1(-dt / p["adaptation_time"]),
                                     -np.expm1(-dt / p["relaxation_time"]),
                                     -np.expm1(-dt / p["ease_time"])])
        self._bearable = p["bearable_ratio"] * p["comfortable_force"]
        self._reflex_lag = np.where(on["delay"], np.round(p["reflex_delay"] / dt), 0).astype(np.int64)
        # the last corrective force felt, its high-pass, its band-pass, the last feed-forward
        self._felt = np.zeros((N, 4, k))
        self._osc = np.zeros((N, S + 1))  # the mean square, then the ring of the felt oscillation
        self._grip = np.zeros((N, HELD + 1))  # columns named in agents._kernels
        self._learnt = np.zeros((N, 2))  # co-contraction and relaxation as each row's episode ended
        self._ended = np.zeros(N, dtype=bool)
        self._clock = np.zeros(N)

    def _reset_rows(self, rows: np.ndarray, infos: list[dict[str, Any]],
                    gens: list[np.random.Generator]) -> None:
        p, on = self._p, self._on
        d, dl, k = self._d, self._dl, self._k
        corners, offsets, paces, rests, phases, wanders, errs = [], [], [], [], [], [], []
        vigour = np.ones(rows.size)
        for j, (r, info) in enumerate(zip(rows, infos, strict=True)):
            if float(info["control_dt"]) != self._dt:
                raise InvalidParameterError(
                    f"every row needs the same control_dt ({self._dt} s), got {info['control_dt']}")
            scale = np.asarray(info["wrench_scale"], dtype=np.float64).reshape(-1)
            if scale.shape != (k,):
                raise InvalidShapeError(f"wrench_scale must have {k} entries, got {scale.shape}")
            self._scale[r] = scale
            adm = info.get("admittance")
            if adm is not None:
                self._M[r] = np.asarray(adm.mass, dtype=np.float64)
                self._C[r] = np.asarray(adm.damping, dtype=np.float64)
            ref = info["reference"]
            pose = np.asarray(ref["pose"], dtype=np.float64)
            times = ref["t"] if "t" in ref else np.arange(pose.shape[0]) * self._dt
            c, rest = corner_rests(pose, ref["segment"], times)
            self._refs[r] = (pose, np.asarray(ref["velocity"], dtype=np.float64))
            self._padded = None
            g = gens[j]
            # the episode's own variation, drawn first from the person's stream
            z = g.standard_normal(2)
            phase = g.uniform(0.0, 2.0 * np.pi, dl)
            tz = g.standard_normal((2, dl))
            ends = g.standard_normal((c.shape[0], d))
            reach = g.standard_normal(c.shape[0])
            errs.append(g.standard_normal((c.shape[0], 1 + MAX_CORRECTIONS)))
            var = on["variability"][r]
            lo, hi = _EPISODE_FACTOR
            vigour[j] = np.clip(np.exp(p["pace_cv"][r] * z[0]), lo, hi) if var else 1.0
            jitter = np.clip(np.exp(p["delay_cv"][r] * z[1]), lo, hi) if var else 1.0
            delay = p["reaction_delay"][r] * jitter
            self._lag[r] = round(delay / self._dt) if on["delay"][r] else 0
            off = p["endpoint_sd"][r] * ends if var else np.zeros_like(ends)
            norm = np.sqrt(np.sum(off**2, axis=1, keepdims=True))
            cap = 0.5 * p["settle_distance"][r]
            off = np.where(norm > cap, off * cap / np.where(norm > 0, norm, 1.0), off)
            off[0] = 0.0
            pace = (np.clip(np.exp(0.5 * p["pace_cv"][r] * reach), *_REACH_FACTOR) if var
                    else np.ones(c.shape[0]))
            corners.append(c)
            offsets.append(off)
            paces.append(pace)
            rests.append(rest)
            phases.append(phase)
            wanders.append(tz)
            ee = np.asarray(info["ee_pose"], dtype=np.float64).reshape(-1)
            if ee.shape != (self._L,):
                raise InvalidShapeError(f"info['ee_pose'] must have {self._L} entries, got {ee.shape}")
            self._seen_pose[r] = ee
            self._seen_vel[r] = 0.0
            self._int_pose[r] = pose[0]
            self._int_vel[r] = 0.0
            self._orient[r] = c[1]
            self._last_intended[r] = pose[0]
        self._w[rows] = 0
        self._step[rows] = 0
        self._clock[rows] = 0.0
        self._felt[rows] = 0.0
        self._osc[rows] = 0.0
        # what the person learnt on its last trial: as it ended (end_rows), else as it stands
        learnt = np.where(self._ended[rows, None], self._learnt[rows],
                          self._grip[rows][:, [COCONTRACTION, RELAXATION]])
        self._ended[rows] = False
        self._grip[rows] = 0.0
        if self.keep_learning:
            self._grip[np.ix_(rows, np.array([COCONTRACTION, RELAXATION]))] = learnt
        self._grip[rows, EASE] = 1.0
        self._grip[rows, PACE] = 1.0
        self.body.reset_rows(rows, gens, np.array(phases).reshape(rows.size, dl),
                             np.array(wanders).reshape(rows.size, 2, dl))
        pacing = on["pacing"][rows]
        sub = on["submovements"][rows]
        # a person plans within what it can give: at most three quarters of its voluntary ceiling,
        # leaving the rest for the corrections of its feedback
        plan = np.minimum(p["comfortable_force"][rows], 0.75 * self._vcap_force[rows]) * vigour
        self._force_plan[rows] = np.where(pacing, plan, np.inf)
        lin = self._lin
        mass = np.array([self._M[r][lin][0] if self._M[r][lin][0] > 0 else 1.0 for r in rows])
        damp = np.array([self._C[r][lin][0] if self._C[r][lin][0] > 0 else 1.0 for r in rows])
        self.planner.reset_rows(rows, corners, offsets, paces, p["preferred_speed"][rows] * vigour,
                                self._force_plan[rows], mass, damp, p["settle_distance"][rows],
                                p["replan_distance"][rows], rests=rests,
                                submovements=(np.where(sub, p["submovement_length"][rows], np.inf),
                                              np.where(sub, p["primary_bias"][rows], 0.0),
                                              np.where(sub, p["primary_cv"][rows], 0.0), sub, errs))

    # -- act --------------------------------------------------------------------------------------
    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The normalised wrench for this step: (n_task,) for one person, (N, n_task) for N.

        Raises:
            InvalidParameterError: if called before :meth:`reset`, or ``info`` lacks the pose.
        """
        if not self._ready:
            raise InvalidParameterError("call reset(info) before act()")
        del obs
        check_mapping("info", info, ("ee_pose",), "pass the info returned by env.step()")
        if not self._single and "reference" in info and info is not self._reset_info:
            # the vector env reset these rows (autoreset): they start a new episode
            mask = np.asarray(info.get("_reference", np.ones(self.n, dtype=bool)), dtype=bool)
            self.reset_rows(np.flatnonzero(mask), info)
        N, k, L = self.n, self._k, self._L
        ee = np.ascontiguousarray(info["ee_pose"], dtype=np.float64).reshape(N, L)
        vel = info.get("ee_velocity")
        vel = np.zeros((N, k)) if vel is None else np.ascontiguousarray(
            vel, dtype=np.float64).reshape(N, k)
        action = self._act_compiled(ee, vel) if self.compiled else self._act_reference(ee, vel)
        return action[0] if self._single else action

    def kernel_parts(self) -> ActParts:
        """The compiled act's arguments as they are now, around those a caller passes each step.

        :func:`agents._kernels.perceive_plan_rows` takes ``(ee, vel, *perceive, x, v, a,
        to_corner, codes, *decide)`` and :func:`agents._kernels.hand_body_rows` ``(x, v, a,
        *target, ref_pose, ref_vel, *hand, action, last, ee, vel, felt_force, *grip_body)``,
        ``felt_force`` being the body's last force and ``last`` where its new one goes. The
        arrays are the person's own (the kernels update them in place); read the parts again
        after anything in Python (the planner's decisions, a reset) may have replaced one.
        """
        on, pl, body, p = self._on, self.planner, self.body, self._p
        seen_pose, seen_vel, back, t, x, v, a, to_corner, codes = self._work
        return ActParts(
            (self._seen_pose, self._seen_vel, self._w, self._lag, self._clock, self._dt,
             self._force_plan, body.fatigue._pools, on["fatigue"], pl.force, pl.corners, pl.k,
             pl.count, pl.rest, pl.t0, pl.T, pl.coef, pl.settle_distance, pl.settle_speed,
             pl.replan_distance, pl.last_replan, pl.min_duration, on["intention"], seen_pose,
             seen_vel, back, t),
            (pl.left, pl.corrections, pl.correcting, OVERLAP, MAX_CORRECTIONS),
            (pl.corners, pl.k, self._d, on["intention"]),
            (self._w, back, self._int_pose, self._int_vel, on["pacing"], seen_pose, seen_vel,
             self._K, self._D, self._M, self._C, self._last_intended, self._step, self._scale),
            (self._felt, self._osc, self._grip, self._clock, self._reflex_lag, self._felt_coef,
             self._adapt_coef, self._bearable, p["oscillation_threshold"], p["pause_ratio"],
             p["relaxed_share"], p["cocontraction_gain"], self._share, p["slowing"],
             on["cocontraction"], on["relax"], on["slow_down"], on["ease_off"], self._dt,
             MAX_PAUSE, REFRACTORY, *body.kernel_args()),
            (x, v, a, to_corner, codes), (seen_pose, t), self._step)

    def episode_loop(self, vec_env: Any, src: np.ndarray, col: np.ndarray,
                     start: dict[str, np.ndarray]) -> Any:
        """A compiled loop of this group's steps on ``vec_env`` for a recorder, or None.

        :func:`mm_phri_env.episode_log.iter_episodes` asks after its first step; the loop
        (:class:`agents.episodes.ScriptedLoop`, whose arguments these are) gives the logs the
        step-by-step path gives, bit for bit. None where :func:`agents.episodes.loop_refusal`
        gives a reason (the caller steps on one call at a time).
        """
        from agents.episodes import ScriptedLoop, loop_refusal

        if loop_refusal(self, vec_env) is not None:
            return None
        return ScriptedLoop(self, vec_env, src, col, start)

    def carry_out(self, parts: ActParts) -> None:
        """The planner's decisions of this step (``parts.work``'s codes), into its x, v, a in place."""
        x, v, a, to_corner, codes = parts.work
        seen_pose, t = parts.seen
        d = self._d
        x2, v2, a2 = self.planner.carry_out(codes == _kernels.MOVE_ON, codes == _kernels.REPLAN, t,
                                            seen_pose[:, :d], x, v, a, to_corner,
                                            codes == _kernels.NEXT_PIECE, codes == _kernels.CORRECT)
        x[...], v[...], a[...] = x2, v2, a2

    def follow_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """This step's reference pose and velocity for the rows without intention (the others' 0)."""
        ref_pose, ref_vel = self._ref_now
        _kernels.follow_reference_rows(*self.references(), self._step, ref_pose, ref_vel)
        return ref_pose, ref_vel

    def references(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The rows without intention and their references, padded: (R,), (R, T, L), (R, T, k), (R,).

        :meth:`follow_reference`'s data (row j of the references is row ``rows[j]``'s, its first
        ``lengths[j]`` steps), made once per reset.
        """
        if self._padded is not None:
            return self._padded
        rows = self._ref_rows
        refs = [self._refs[r] for r in rows.tolist()]
        T = max([ref[0].shape[0] for ref in refs if ref is not None], default=1)
        poses = np.zeros((rows.size, T, self._L))
        vels = np.zeros((rows.size, T, self._k))
        lengths = np.zeros(rows.size, dtype=np.int64)
        for j, ref in enumerate(refs):
            assert ref is not None, "reset() sets every row's reference"
            lengths[j] = ref[0].shape[0]
            poses[j, : lengths[j]] = ref[0]
            vels[j, : lengths[j]] = ref[1]
        self._padded = (rows, poses, vels, lengths)
        return self._padded

    def _act_compiled(self, ee: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """:meth:`act`'s step through the kernels: (N, n_task) float32 actions."""
        N, k = self.n, self._k
        parts = self.kernel_parts()
        x, v, a, to_corner, codes = parts.work
        _kernels.perceive_plan_rows(ee, vel, *parts.perceive, x, v, a, to_corner, codes,  # type: ignore[call-arg]
                                    *parts.decide)
        if codes.any():  # a row moves on, re-plans, starts a sub-movement (in numpy: rare)
            self.carry_out(parts)
        ref_pose, ref_vel = self.follow_reference()
        self.body.fill()
        action = np.empty((N, k), dtype=np.float32)
        last = np.empty((N, k))
        _kernels.hand_body_rows(x, v, a, *parts.target, ref_pose, ref_vel, *parts.hand, action,  # type: ignore[call-arg]
                                last, ee, vel, self.body.last_force, *parts.grip_body)
        self.body.last_force = last
        return action

    def _act_reference(self, ee: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """:meth:`act`'s step in numpy (the kernels' reference): (N, n_task) float32 actions."""
        N, k, d = self.n, self._k, self._d
        on = self._on
        ar = np.arange(N)
        # 1. perception: write this step into the rings, read the one reaction_delay ago
        S = self._ring
        w = (self._w + 1) % S
        self._w = w
        self._seen_pose[ar, w] = ee
        self._seen_vel[ar, w] = vel
        back = (w - self._lag) % S
        seen_pose, seen_vel = self._seen_pose[ar, back], self._seen_vel[ar, back]
        # 2. intention
        t = self._clock * self._dt
        self.planner.force = self._force_plan * np.maximum(self.fatigue_capacity_rows(), 0.05)
        x, v, a = self.planner.update(t, seen_pose, np.sqrt(np.sum(seen_vel[:, :d] ** 2, axis=1)),
                                      rows=on["intention"])
        self._orient_update()
        target = self._orient.copy()
        target[:, :d] = x
        rate = self._grip[:, PACE, None]  # the pace the plan runs at: its velocity and acceleration scale
        target_vel = np.zeros((N, k))
        target_vel[:, :d] = rate * v
        target_acc = np.zeros((N, k))
        target_acc[:, :d] = rate * rate * a
        for r in np.flatnonzero(~on["intention"]):
            ref = self._refs[r]
            assert ref is not None, "reset() sets every row's reference"
            ref_pose, ref_vel = ref
            i = min(int(self._step[r]) + 1, ref_pose.shape[0] - 1)
            target[r], target_vel[r], target_acc[r] = ref_pose[i], ref_vel[i], 0.0
        self._int_pose[ar, w] = target
        self._int_vel[ar, w] = target_vel
        # 3. the hand: feedback on the error (with pacing, of what it intended when it saw), and
        # the feed-forward of the intended motion through the admittance it expects
        pacing = on["pacing"][:, None]
        cmp_pose = np.where(pacing, self._int_pose[ar, back], target)
        cmp_vel = np.where(pacing, self._int_vel[ar, back], target_vel)
        err = np.empty((N, k))
        pose_error_rows(np.ascontiguousarray(cmp_pose), np.ascontiguousarray(seen_pose), err)
        err_now = np.empty((N, k))
        pose_error_rows(np.ascontiguousarray(target), np.ascontiguousarray(ee), err_now)
        relaxed, voluntary, intrinsic = self._grip_reference(back)
        force = (voluntary[:, None] * self._K) * err + (voluntary[:, None] * self._D) * (cmp_vel - seen_vel)
        force = force + (((self._share * relaxed)[:, None] * self._K) * err_now
                         + (intrinsic[:, None] * self._D) * (target_vel - vel))
        self._felt[:, 3] = np.where(pacing, self._M * target_acc + self._C * target_vel, 0.0)
        force = force + self._felt[:, 3]
        self._pace_reference(force)
        # 4.–7. the body: the voluntary ceiling, fatigue, the muscles, the tremor, the ceiling
        out = self.body.push(force)
        self._last_intended = target
        self._step += 1
        self._clock += self._grip[:, PACE]
        return np.clip(out / self._scale, -1.0, 1.0).astype(np.float32)

    def _grip_reference(self, back: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The grip's step (numpy reference): what the person feels, how far it adapts, its gains.

        The felt force (the one pushed with last step, less the feed-forward the person meant: it
        feels the surprise, as an efference copy predicts its own push) is band-passed (:data:`FELT_BAND`: a
        first-order high-pass, then a first-order low-pass), its mean square over the linear axes
        is averaged over :data:`FELT_WINDOW`, and its root goes into a ring. Co-contraction
        follows the felt oscillation of ``reflex_delay`` ago, relaxation that of
        ``reaction_delay`` ago. Each is learnt as Franklin et al. (2008) have impedance learnt:
        while the felt oscillation passes the threshold it grows in proportion to the excess
        (``felt / threshold − 1`` per ``adaptation_time``, up to 1), and while it is below it
        decays with ``relaxation_time``. So the person keeps adapting until what it feels is
        calm, rather than settling at an adaptation that needs the oscillation to last.
        Returns, per row, the grip's factor (relaxing lowers every stiffness and the voluntary
        damping), the factor of the voluntary part (the stiffness and damping that act after the
        delay) and the intrinsic damping's factor.
        """
        p, on, lin = self._p, self._on, self._lin
        N, S = self.n, self._ring
        ar = np.arange(N)
        a_hp, a_lp, a_ms = self._felt_coef
        felt = self.body.last_force - self._felt[:, 3]  # what it feels beyond what it meant to push
        self._felt[:, 1] = a_hp * (self._felt[:, 1] + felt - self._felt[:, 0])
        self._felt[:, 0] = felt
        self._felt[:, 2] = self._felt[:, 2] + a_lp * (self._felt[:, 1] - self._felt[:, 2])
        band = self._felt[:, 2]
        self._osc[:, 0] = self._osc[:, 0] + a_ms * (np.sum(band[:, lin] ** 2, axis=1) - self._osc[:, 0])
        self._osc[ar, 1 + self._w] = np.sqrt(self._osc[:, 0])
        thr = p["oscillation_threshold"]
        quick = self._osc[ar, 1 + (self._w - self._reflex_lag) % S]
        slow = self._osc[ar, 1 + back]
        up, down = self._adapt_coef[0], self._adapt_coef[1]
        g = self._grip
        for col, felt_now, feature in ((COCONTRACTION, quick, on["cocontraction"]),
                                       (RELAXATION, slow, on["relax"] | on["slow_down"])):
            excess = felt_now / thr - 1.0
            learnt = np.where(excess > 0.0, np.minimum(g[:, col] + up * excess, 1.0),
                              g[:, col] - down * g[:, col])
            g[:, col] = np.where(feature, learnt, 0.0)
        # it holds still while the felt oscillation is high, and goes on once it is low again or
        # it has held for MAX_PAUSE (holding does not always calm a shaking robot), and then does
        # not pause again for REFRACTORY
        was = g[:, PAUSED] > 0.0
        held = np.where(was, g[:, HELD] + self._dt, g[:, HELD])
        end_time = was & (held >= MAX_PAUSE)
        end_calm = was & (slow < thr) & ~end_time
        start = ~was & (held >= 0.0) & (slow > p["pause_ratio"] * thr)
        paused = np.where(was, np.where(end_time | end_calm, 0.0, 1.0), np.where(start, 1.0, 0.0))
        held = np.where(end_time, -REFRACTORY, np.where(
            end_calm | start, 0.0, np.where(~was & (held < 0.0), np.minimum(held + self._dt, 0.0), held)))
        g[:, PAUSED] = np.where(on["slow_down"], paused, 0.0)
        g[:, HELD] = np.where(on["slow_down"], held, 0.0)
        share = self._share
        relaxed = np.where(on["relax"], 1.0 - g[:, RELAXATION] * (1.0 - p["relaxed_share"]), 1.0)
        intrinsic = share * (1.0 + p["cocontraction_gain"] * g[:, COCONTRACTION])
        return relaxed, (1.0 - share) * relaxed, intrinsic

    def _pace_reference(self, meant: np.ndarray) -> None:
        """The plan's pace for the next step (numpy reference).

        It is slowed by the adaptation, held while paused, and eased off while the meant force
        passes what the person bears.
        """
        p, on, g = self._p, self._on, self._grip
        need = np.sqrt(np.sum(meant[:, self._lin] ** 2, axis=1))
        goal = np.where(need > self._bearable, self._bearable / np.where(need > 0.0, need, 1.0), 1.0)
        eased = g[:, EASE] + self._adapt_coef[2] * (goal - g[:, EASE])
        g[:, EASE] = np.where(on["ease_off"], eased, 1.0)
        slowed = np.where(on["slow_down"], 1.0 - p["slowing"] * g[:, RELAXATION], 1.0)
        goal = np.where(g[:, PAUSED] > 0.0, 0.0, slowed * g[:, EASE])
        g[:, PACE] = g[:, PACE] + self._adapt_coef[2] * (goal - g[:, PACE])  # the pace changes smoothly

    @property
    def grip_state(self) -> dict[str, np.ndarray | float]:
        """How each person's grip stands now.

        The felt oscillation [N], co-contraction and relaxation (0–1), ease (1: none), paused
        (0/1) and the plan's pace (1: as planned).
        """
        ar = np.arange(self.n)
        out = {"felt_oscillation": self._osc[ar, 1 + self._w],
               **{name: self._grip[:, j] for name, j in (
                   ("cocontraction", COCONTRACTION), ("relaxation", RELAXATION), ("ease", EASE),
                   ("paused", PAUSED), ("pace", PACE))}}
        return {k: (float(v[0]) if self._single else v.copy()) for k, v in out.items()}

    def _orient_update(self) -> None:
        """The orientation each row holds: the one of the corner its reach heads for."""
        pl = self.planner
        self._orient = pl.corners[np.arange(self.n), pl.k].copy()

    @property
    def last_force(self) -> np.ndarray:
        """The force the person applied in the last step [N, N·m]: (n_task,), or (N, n_task)."""
        f = self.body.last_force
        return f[0].copy() if self._single else f.copy()

    @property
    def last_intended(self) -> np.ndarray:
        """The pose the person intended in the last step: (layout,), or (N, layout)."""
        return self._last_intended[0].copy() if self._single else self._last_intended.copy()

    def fatigue_capacity_rows(self) -> np.ndarray:
        """The fatigue model's residual capacity M_A + M_R per row (1 where fatigue is off)."""
        return self.body.capacity()

    @property
    def fatigue(self) -> ThreeCompartmentFatigue:
        """The rows' fatigue model (of the body)."""
        return self.body.fatigue

    @property
    def fatigue_capacity(self) -> float | np.ndarray:
        """Residual capacity M_A + M_R (1 when fatigue is off): a float for one person, else (N,)."""
        cap = self.fatigue_capacity_rows()
        return float(cap[0]) if self._single else cap

    @property
    def replans(self) -> int | np.ndarray:
        """How many times each person re-planned in this episode."""
        r = self.planner.replans
        return int(r[0]) if self._single else r.copy()

    @property
    def corner_errors(self) -> list[float] | list[list[float]]:
        """Distances from the end effector to each corner when the person moved on [m]."""
        e = self.planner.corner_errors
        return e[0] if self._single else e

    def __repr__(self) -> str:
        if self._single:
            return f"ScriptedOperator(profile={self.model.profile!r})"
        return f"ScriptedOperator({self.n} people)"

