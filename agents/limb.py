"""The person's body between a learned policy and the wrench, and the perception delay.

:class:`HumanLimb` puts a person's body on a learned policy: it is a Gymnasium wrapper whose
action is the force the policy *means* and whose observation is what the person *perceives*, so
a learned user cannot push in ways no person can. The force goes through
:class:`~agents.body.Body`, the same code the scripted person pushes through (voluntary ceiling,
3CC-r fatigue, signal-dependent noise and activation, tremor, the hard ceiling; each where the
person's feature is on), and

* the observation is delayed by ``reaction_delay`` (feature ``delay``) and extended with what the
  person knows without delay: its own intention (the reference's pose error, velocity and
  acceleration now) and the force its muscles push with;
* the reward adds an effort cost, ``−effort_weight · ‖F / max_force‖² · control_dt``.

The scripted person's mind (features ``intention``, ``pacing``, ``variability``) is the policy's
to replace and does not act here: :func:`acting_features` lists what does.

:class:`LimbState` holds that bookkeeping, so a trained policy can act as an ``Operator`` outside the
wrapper (:class:`~agents.learned.PolicyOperator`) exactly as it did in training.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from agents.body import BODY_FEATURES, Body
from mm_phri_env._validation import check_mapping
from mm_phri_env.envs import episode_info
from mm_phri_env.envs.base import (
    OBSERVATION_VERSION,
    RESOLVER_STATE_SIZE,
    check_observation_version,
    goal_size,
)
from mm_phri_env.exceptions import InvalidParameterError, check_nonnegative, check_positive
from mm_phri_env.kinematics import _pose_kernels
from mm_phri_env.kinematics.poses import linear_axes

if TYPE_CHECKING:
    from agents.human import HumanModel


def acting_features(model: HumanModel) -> list[str]:
    """The features of ``model`` that act on a learned person: its body's and the delay."""
    return [f for f in ("delay", *BODY_FEATURES) if getattr(model, f)]


def body_of(model: HumanModel, linear: np.ndarray, control_dt: float, n: int = 1) -> Body:
    """A :class:`~agents.body.Body` of ``n`` copies of one person."""
    from agents.human import FEATURES, PARAMETERS

    p = {f: np.full(n, getattr(model, f), dtype=np.float64) for f in PARAMETERS}
    on = {f: np.full(n, getattr(model, f), dtype=bool) for f in FEATURES}
    return Body(p, on, linear, control_dt)


@dataclass(frozen=True)
class LimbReward:
    """The terms a learned person's reward adds to the env's, each per control step.

    Attributes:
        effort_weight: ``−effort_weight · ‖F / caps‖² · control_dt`` [1/s], ≥ 0.
        tracking_weight: ``−tracking_weight · ‖position error to the reference now‖ · control_dt``
            [1/(m·s)], ≥ 0. A cost: with an early end (lost) it can pay to quit.
        lost_penalty: Subtracted when the episode ends unrecoverable, ≥ 0.
        on_path_reward: ``on_path_reward · max(1 − ‖position error‖ / on_path_radius, 0) ·
            control_dt`` [1/s], ≥ 0: staying on the path pays, so quitting never does; at most
            ``on_path_reward`` per second, below the task's completion bonus, so finishing pays
            more than lingering.
        on_path_radius: Where that reward falls to zero [m], > 0.
        shaping_weight: Potential-based shaping [1/m], ≥ 0: ``Φ = −shaping_weight · ‖position
            error‖`` (0 once the episode has terminated), and each step adds ``Φ_now − Φ_before``.
            Over an episode it sums to ``−Φ`` at the start, a constant, so it moves no optimum;
            what it gives is credit at once for a push that closes the error.
    """

    effort_weight: float = 0.1
    tracking_weight: float = 0.0
    lost_penalty: float = 0.0
    on_path_reward: float = 0.0
    on_path_radius: float = 0.25
    shaping_weight: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "on_path_radius":
                check_positive(f.name, self.on_path_radius)
            else:
                check_nonnegative(f.name, getattr(self, f.name))

    @classmethod
    def of(cls, terms: dict[str, Any]) -> LimbReward:
        """Build from keyword terms, naming the valid ones on an unknown key."""
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(terms) - set(valid))
        if unknown:
            raise InvalidParameterError(
                f"unknown limb reward term(s) {', '.join(unknown)}; valid: {', '.join(valid)}")
        return cls(**terms)

    @property
    def needs_error(self) -> bool:
        """Whether a term reads the position error."""
        return bool(self.tracking_weight or self.on_path_reward or self.shaping_weight)


def check_limb_args(model: HumanModel | None, action_hold: int,
                    observe_resolver_state: bool = False) -> tuple[HumanModel, int]:
    """Check a limb's person, hold and ``observe_resolver_state`` (see :class:`HumanLimb`).

    Returns:
        (the person, the hold).
    """
    from agents.human import HumanModel

    if not isinstance(observe_resolver_state, bool | np.bool_):
        raise InvalidParameterError(
            f"observe_resolver_state must be True or False, got {observe_resolver_state!r}")
    model = HumanModel() if model is None else model
    if not isinstance(model, HumanModel):
        raise InvalidParameterError(f"model must be a HumanModel, got {type(model).__name__}")
    if isinstance(action_hold, bool) or not isinstance(action_hold, int | np.integer) \
            or action_hold < 1:
        raise InvalidParameterError(f"action_hold must be an integer >= 1, got {action_hold!r}")
    return model, int(action_hold)


def seen_columns(width: int, n_task: int, observe_resolver_state: bool = False,
                 version: int = OBSERVATION_VERSION,
                 env_version: int = OBSERVATION_VERSION) -> np.ndarray:
    """Which of an env observation's ``width`` entries a person sees, in order.

    All but the resolver's state (m and γ) unless ``observe_resolver_state``; the final target at
    the end only if the person's ``version`` has it (a person trained on version 1 sees an env of
    version 2 as version 1, so old runs act on the observation they were trained on).

    Raises:
        InvalidParameterError: on an unknown version, or a person's version the env's lacks.
    """
    version, env_version = check_observation_version(version), check_observation_version(env_version)
    if version > env_version:
        raise InvalidParameterError(
            f"a person trained on observation version {version} needs an env of that version or "
            f"later, got one of version {env_version} (make it with observation_version={version})")
    goal = goal_size(n_task) if env_version >= 2 else 0
    end = width - goal  # the resolver's state ends here
    keep = list(range(end if observe_resolver_state else end - RESOLVER_STATE_SIZE))
    if version >= 2:
        keep += range(end, width)
    return np.array(keep, dtype=np.int64)


def limb_observation_space(base: gym.spaces.Box, n_task: int,
                           observe_resolver_state: bool = False,
                           version: int = OBSERVATION_VERSION,
                           env_version: int = OBSERVATION_VERSION) -> gym.spaces.Box:
    """The person's observation space: the env's ``base`` as seen, then the limb's 4·n_task entries.

    What the person sees of ``base`` is :func:`seen_columns`'s.
    """
    extra = LimbRows.extra_size(n_task)
    cols = seen_columns(base.shape[0], n_task, observe_resolver_state, version, env_version)
    return gym.spaces.Box(np.concatenate([base.low[cols], np.full(extra, -100.0)]).astype(np.float32),
                          np.concatenate([base.high[cols], np.full(extra, 100.0)]).astype(np.float32),
                          dtype=np.float32)


class LimbRows:
    """The perception delay, intention and body of N copies of one person, a row each.

    The one implementation of a learned person's limb: :class:`LimbState` is one row of it (for
    :class:`HumanLimb` and :class:`~agents.learned.PolicyOperator`) and
    :class:`~agents.sb3_vec.LimbVecEnv` steps N rows at once on the native vector env, so a row
    of the vector limb is, step for step, the single limb of the same seeds.

    Args:
        model: The person.
        n: Number of rows.
        n_task: Task-space dimension.
        control_dt: Control period [s].
        observe_resolver_state: Whether the person sees the env observation's last
            ``RESOLVER_STATE_SIZE`` entries, the resolver's manipulability m and weight γ. A
            person pushing on a robot perceives neither; a policy that sees them also learns
            statistics of one resolver (under MPP γ never varies, and its normalised value
            saturates under PG), so they are left out by default.
    """

    def __init__(self, model: HumanModel, n: int, n_task: int, control_dt: float,
                 observe_resolver_state: bool = False,
                 observation_version: int = OBSERVATION_VERSION) -> None:
        self.model = model
        self.observe_resolver_state = bool(observe_resolver_state)
        #: The observation version the person sees (its policy's); the env's comes with each
        #: reset info (``observation_version``, from ``envs.episode_info``).
        self.observation_version = check_observation_version(observation_version)
        self.env_observation_version = OBSERVATION_VERSION
        self._cols: np.ndarray | None = None  # seen_columns for an observation of _cols_width
        self._cols_width = 0
        self.n = int(n)
        self.control_dt = float(control_dt)
        self.linear = linear_axes(n_task)
        self.cap = np.where(self.linear, model.max_force, model.max_torque)
        self.n_task = int(n_task)
        steps = round(model.reaction_delay / self.control_dt) if model.delay else 0
        self._length = steps + 1  # what the person sees is the oldest of the last steps+1 steps
        self.body = body_of(model, self.linear, self.control_dt, self.n)
        self.scale = np.ones((self.n, n_task))
        self._ref_pose = np.zeros((self.n, 1, 3 if n_task == 3 else 7))  # each row's path, padded
        self._ref_va = np.zeros((self.n, 1, 2, n_task))  # its velocity and acceleration
        self._ref_len = np.ones(self.n, dtype=np.int64)
        self._k = np.zeros(self.n, dtype=np.int64)
        self._obs_buf: np.ndarray | None = None
        self._ee_buf: np.ndarray | None = None
        self._write = np.zeros(self.n, dtype=np.int64)
        self._count = np.zeros(self.n, dtype=np.int64)
        self._off = np.zeros(self.n)  # each row's last position error, for the shaping term

    @staticmethod
    def extra_size(n_task: int) -> int:
        """How many entries the limb appends to the env's observation: 4 per task axis."""
        return 4 * n_task

    def reset_rows(self, rows: np.ndarray, infos: list[dict[str, Any]],
                   gens: list[np.random.Generator]) -> None:
        """Start ``rows`` on a new episode each: its reset ``info`` and motor-noise generator."""
        rows = np.asarray(rows, dtype=np.int64)
        dl = int(self.linear.sum())
        phases, wanders = [], []
        for j, r in enumerate(rows):
            info = infos[j]
            check_mapping("info", info, ("reference", "wrench_scale", "control_dt"),
                          "pass envs.episode_info(env, info) of env.reset()'s info")
            version = check_observation_version(info.get("observation_version", OBSERVATION_VERSION))
            if version != self.env_observation_version:
                self.env_observation_version, self._cols = version, None
            self.scale[r] = np.asarray(info["wrench_scale"], dtype=np.float64)
            ref = info["reference"]
            pose = np.asarray(ref["pose"], dtype=np.float64)
            vel = np.asarray(ref["velocity"], dtype=np.float64)
            # the intended acceleration, for the feed-forward through the robot's mass
            acc = np.gradient(vel, self.control_dt, axis=0) if vel.shape[0] > 1 else np.zeros_like(vel)
            acc[-1] = 0.0  # at rest at the end (the intention stays there)
            T = pose.shape[0]
            if T > self._ref_pose.shape[1]:
                grown = np.zeros((self.n, T, self._ref_pose.shape[2]))
                grown[:, : self._ref_pose.shape[1]] = self._ref_pose
                self._ref_pose = grown
                grown_va = np.zeros((self.n, T, 2, self.n_task))
                grown_va[:, : self._ref_va.shape[1]] = self._ref_va
                self._ref_va = grown_va
            self._ref_pose[r, :T] = pose
            self._ref_va[r, :T, 0] = vel
            self._ref_va[r, :T, 1] = acc
            self._ref_len[r] = T
            self._k[r] = 0
            self._write[r] = 0
            self._count[r] = 0
            self._off[r] = (self._position_error(np.asarray(info["target"])[None],
                                                 np.asarray(info["ee_pose"])[None])[0]
                            if "target" in info and "ee_pose" in info else 0.0)
            # the episode's tremor phase and wander first, then the body's stream
            phases.append(gens[j].uniform(0.0, 2.0 * np.pi, (1, dl))[0])
            wanders.append(gens[j].standard_normal((1, 2, dl))[0])
        self.body.reset_rows(rows, gens, np.array(phases), np.array(wanders))

    def observe(self, obs: np.ndarray, ee: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """The observations of ``rows`` (default: all): the delayed env observation, then the limb's.

        The env observation as the person sees it (:func:`seen_columns`): without the resolver
        state (m, γ) unless ``observe_resolver_state``, and without the final target for a
        person of observation version 1.
        The limb's entries: ``pose_error(reference now, perceived end effector) / 0.5 m``,
        ``reference velocity now``,
        ``reference acceleration now`` and ``own force / max_force`` (each n_task long). ``obs``
        and ``ee`` are the env's observations and end-effector poses of those rows.
        """
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        obs = np.asarray(obs, dtype=np.float32)
        if self._cols is None or self._cols_width != obs.shape[1]:
            self._cols_width = obs.shape[1]
            self._cols = seen_columns(obs.shape[1], self.n_task, self.observe_resolver_state,
                                      self.observation_version, self.env_observation_version)
        obs = obs[:, self._cols]
        ee = np.asarray(ee, dtype=np.float64)
        L = self._length
        if self._obs_buf is None:
            self._obs_buf = np.zeros((self.n, L, obs.shape[1]), dtype=np.float32)
            self._ee_buf = np.zeros((self.n, L, ee.shape[1]))
        assert self._ee_buf is not None
        w = self._write[rows]
        self._obs_buf[rows, w] = obs
        self._ee_buf[rows, w] = ee
        self._write[rows] = (w + 1) % L
        self._count[rows] = np.minimum(self._count[rows] + 1, L)
        oldest = (self._write[rows] - self._count[rows]) % L
        seen_obs = self._obs_buf[rows, oldest]
        seen_ee = self._ee_buf[rows, oldest]
        k = np.minimum(self._k[rows], self._ref_len[rows] - 1)
        err = np.empty((rows.size, self.n_task))
        _pose_kernels.pose_error_rows(self._ref_pose[rows, k], seen_ee, err)
        va = self._ref_va[rows, k]
        own = self.body.muscle_force[rows] / self.cap
        return np.concatenate([seen_obs, err / 0.5, va[:, 0], va[:, 1], own],
                              axis=1).astype(np.float32)

    def act(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Turn every row's action (commanded force as a fraction of the caps) into env actions.

        Returns:
            (env actions in [-1, 1] (N, n_task), the forces the arms push with [N, N·m]).
        """
        a = np.clip(np.asarray(command, dtype=np.float64), -1.0, 1.0)
        out = self.body.push(a * self.cap).copy()
        self._k += 1
        return np.clip(out / self.scale, -1.0, 1.0).astype(np.float32), out

    def _position_error(self, target: np.ndarray, ee: np.ndarray) -> np.ndarray:
        """‖position error‖ from ``ee`` to ``target`` per row [m]."""
        err = np.empty((target.shape[0], self.n_task))
        _pose_kernels.pose_error_rows(np.ascontiguousarray(target, dtype=np.float64),
                                      np.ascontiguousarray(ee, dtype=np.float64), err)
        return np.sqrt(np.sum(err[:, self.linear] ** 2, axis=1))

    def reward(self, terms: LimbReward, env_reward: np.ndarray, force: np.ndarray,
               target: np.ndarray, ee: np.ndarray, unrecoverable: np.ndarray,
               terminated: np.ndarray, rows: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """The reward of one control step of ``rows`` (default: all) and its effort part.

        ``env_reward``, ``force`` (the limb's, N or N·m), ``target`` and ``ee`` (poses),
        ``unrecoverable`` and ``terminated`` are those rows' values of this step.
        """
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        dt = self.control_dt
        effort = -terms.effort_weight * np.sum((force / self.cap) ** 2, axis=1) * dt
        total = np.asarray(env_reward, dtype=np.float64) + effort
        if terms.needs_error:
            off = self._position_error(target, ee)
            if terms.tracking_weight:
                total = total - terms.tracking_weight * off * dt
            if terms.on_path_reward:
                total = total + terms.on_path_reward * np.maximum(
                    1.0 - off / terms.on_path_radius, 0.0) * dt
            if terms.shaping_weight:
                now = np.where(np.asarray(terminated, dtype=bool), 0.0, off)
                total = total - terms.shaping_weight * (now - self._off[rows])
                self._off[rows] = now
        if terms.lost_penalty:
            total = total - terms.lost_penalty * np.asarray(unrecoverable, dtype=np.float64)
        return total, effort


class LimbState:
    """The perception delay and the motor system of one person: one row of :class:`LimbRows`.

    So a trained policy can act as an ``Operator`` outside the wrapper
    (:class:`~agents.learned.PolicyOperator`) exactly as it did in training.

    Args:
        model: The person.
        info: The env's reset ``info`` (reference path, wrench scale, control period).
        rng: Generator of the motor noise.
        observe_resolver_state: As in :class:`LimbRows`.
        observation_version: The observation version the person sees, as in :class:`LimbRows`.
    """

    def __init__(self, model: HumanModel, info: dict[str, Any], rng: np.random.Generator,
                 observe_resolver_state: bool = False,
                 observation_version: int = OBSERVATION_VERSION) -> None:
        check_mapping("info", info, ("reference", "wrench_scale", "control_dt"),
                      "pass envs.episode_info(env, info) of env.reset()'s info")
        self.model = model
        n = np.asarray(info["wrench_scale"]).shape[0]
        self.rows = LimbRows(model, 1, n, float(info["control_dt"]), observe_resolver_state,
                             observation_version)
        self.rows.reset_rows(np.array([0]), [info], [rng])
        self.control_dt = self.rows.control_dt
        self.linear = self.rows.linear
        self.cap = self.rows.cap
        self.scale = self.rows.scale[0]
        self.body = self.rows.body

    extra_size = staticmethod(LimbRows.extra_size)

    def observe(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The person's observation (see :meth:`LimbRows.observe`)."""
        check_mapping("info", info, ("ee_pose",), "pass the info returned by env.step()")
        return self.rows.observe(np.asarray(obs)[None], np.asarray(info["ee_pose"])[None])[0]

    def act(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Turn the policy's action (commanded force as a fraction of the caps) into the env's action.

        Returns:
            (env action in [-1, 1], the force the arm pushes with [N, N·m]).
        """
        env_action, out = self.rows.act(np.asarray(command, dtype=np.float64)[None])
        return env_action[0], out[0]


class HumanLimb(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Wrap an mm-phri-env environment so that a policy acts as a person with ``model``'s limits.

    The action is the commanded force as a fraction of ``max_force`` (torque: ``max_torque``) per
    axis, in [-1, 1]; the observation is the env's, delayed, plus 4·n_task entries (see
    :meth:`LimbState.observe`); the reward is the env's plus the effort cost (and the optional
    training terms of :class:`LimbReward`).

    Args:
        env: The environment (its ``episode_info`` gives the reference, wrench scale and period).
        model: The person (a :class:`~agents.human.HumanModel`): its body and delay act (see
            :func:`acting_features`), its intention, pacing and variability do not.
        action_hold: Control steps each action is held for, ≥ 1: the person decides every
            ``action_hold · control_dt`` seconds (5 at 100 Hz: 20 decisions a second) while its
            body and the robot go on at the control rate. A step of the wrapper is one decision;
            its reward sums the control steps', and it ends early where the episode does.
        observe_resolver_state: Whether the person sees the resolver's m and γ (the env
            observation's last two entries); by default not, as no person can (see
            :class:`LimbRows`).
        observation_version: The observation version the person sees (:func:`seen_columns`);
            None: the env's.
        **reward_terms: The :class:`LimbReward` terms (``effort_weight`` 0.1 by default; the
            others, training terms, 0).

    Raises:
        InvalidParameterError: on a bad or unknown reward term, a model that is not a
            HumanModel, a hold that is not a positive integer, or an observation version the
            env does not have.
    """

    def __init__(self, env: gym.Env, model: HumanModel | None = None, action_hold: int = 1,
                 observe_resolver_state: bool = False, observation_version: int | None = None,
                 **reward_terms: float) -> None:
        recorded: dict[str, Any] = {"model": model, "action_hold": action_hold,
                                    "observe_resolver_state": observe_resolver_state,
                                    "observation_version": observation_version, **reward_terms}
        gym.utils.RecordConstructorArgs.__init__(self, **recorded)
        gym.Wrapper.__init__(self, env)
        self.model, self.action_hold = check_limb_args(model, action_hold, observe_resolver_state)
        self.observe_resolver_state = bool(observe_resolver_state)
        #: The reward's terms beyond the env's.
        self.terms = LimbReward.of(reward_terms)
        base = env.observation_space
        assert isinstance(base, gym.spaces.Box)
        n = env.action_space.shape[0]  # type: ignore[index]
        env_version = int(getattr(env.unwrapped, "observation_version", OBSERVATION_VERSION))
        #: The observation version the person sees.
        self.observation_version = check_observation_version(
            env_version if observation_version is None else observation_version)
        self.observation_space = limb_observation_space(base, n, self.observe_resolver_state,
                                                        self.observation_version, env_version)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._limb: LimbState | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the env and the limb (the motor noise is seeded from the env's generator)."""
        obs, info = self.env.reset(seed=seed, options=options)
        rng = np.random.default_rng(self.env.unwrapped.np_random.integers(2**63))
        self._limb = LimbState(self.model, episode_info(self.env, info), rng,
                               self.observe_resolver_state, self.observation_version)
        return self._limb.observe(obs, info), info

    def step(self, action: Any):
        """Push with the commanded force through the limb for ``action_hold`` control steps."""
        if self._limb is None:
            raise InvalidParameterError("call reset() before step()")
        total, effort_total = 0.0, 0.0
        rows = self._limb.rows
        for _ in range(self.action_hold):
            env_action, force = self._limb.act(action)
            obs, reward, terminated, truncated, info = self.env.step(env_action)
            r, effort = rows.reward(
                self.terms, np.array([reward], dtype=np.float64), force[None],
                np.asarray(info["target"])[None], np.asarray(info["ee_pose"])[None],
                np.array([info.get("unrecoverable", False)]), np.array([terminated]))
            total += float(r[0])
            effort_total += float(effort[0])
            seen = self._limb.observe(obs, info)
            if terminated or truncated:
                break
        info["limb_force"] = force
        info["effort_cost"] = effort_total
        return seen, total, terminated, truncated, info
