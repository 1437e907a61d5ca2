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

from collections import deque
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from agents.body import BODY_FEATURES, Body
from mm_phri_env._validation import check_mapping
from mm_phri_env.exceptions import InvalidParameterError, check_nonnegative
from mm_phri_env.kinematics.poses import linear_axes, pose_error

if TYPE_CHECKING:
    from agents.human import HumanModel


def acting_features(model: HumanModel) -> list[str]:
    """The features of ``model`` that act on a learned person: its body's and the delay."""
    return [f for f in ("delay", *BODY_FEATURES) if getattr(model, f)]


def body_of(model: HumanModel, linear: np.ndarray, control_dt: float) -> Body:
    """A :class:`~agents.body.Body` of one person."""
    from agents.human import FEATURES, PARAMETERS

    p = {f: np.array([getattr(model, f)], dtype=np.float64) for f in PARAMETERS}
    on = {f: np.array([getattr(model, f)], dtype=bool) for f in FEATURES}
    return Body(p, on, linear, control_dt)


class LimbState:
    """The perception delay and the motor system of one person, for a policy that acts through them.

    Args:
        model: The person.
        info: The env's reset ``info`` (reference path, wrench scale, control period).
        rng: Generator of the motor noise.
    """

    def __init__(self, model: HumanModel, info: dict[str, Any], rng: np.random.Generator) -> None:
        check_mapping("info", info, ("reference", "wrench_scale", "control_dt"),
                      "pass the info returned by env.reset()")
        self.model = model
        self.scale = np.asarray(info["wrench_scale"], dtype=np.float64)
        self.control_dt = float(info["control_dt"])
        n = self.scale.shape[0]
        self.linear = linear_axes(n)
        self.cap = np.where(self.linear, model.max_force, model.max_torque)
        ref = info["reference"]
        self._ref_pose = np.asarray(ref["pose"], dtype=np.float64)
        self._ref_vel = np.asarray(ref["velocity"], dtype=np.float64)
        # the intended acceleration, for the feed-forward through the robot's mass
        self._ref_acc = (np.gradient(self._ref_vel, self.control_dt, axis=0)
                         if self._ref_vel.shape[0] > 1 else np.zeros_like(self._ref_vel))
        self._ref_acc[-1] = 0.0  # at rest at the end (the intention stays there)
        steps = round(model.reaction_delay / self.control_dt) if model.delay else 0
        self._seen: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=steps + 1)
        self.body = body_of(model, self.linear, self.control_dt)
        # the episode's tremor phase and wander first, then the body's stream
        dl = int(self.linear.sum())
        phase = rng.uniform(0.0, 2.0 * np.pi, (1, dl))
        wander = rng.standard_normal((1, 2, dl))
        self.body.reset_rows(np.array([0]), [rng], phase, wander)
        self._k = 0

    @staticmethod
    def extra_size(n_task: int) -> int:
        """How many entries the limb appends to the env's observation: 4 per task axis."""
        return 4 * n_task

    def observe(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The person's observation: the delayed env observation, then (in units of the limb).

        ``pose_error(reference now, perceived end effector) / 0.5 m``, ``reference velocity now``,
        ``reference acceleration now`` and ``own force / max_force`` (each n_task long).
        """
        check_mapping("info", info, ("ee_pose",), "pass the info returned by env.step()")
        ee = np.asarray(info["ee_pose"], dtype=np.float64)
        self._seen.append((np.asarray(obs, dtype=np.float32).copy(), ee))
        seen_obs, seen_ee = self._seen[0]
        k = min(self._k, self._ref_pose.shape[0] - 1)
        err = pose_error(self._ref_pose[k], seen_ee) / 0.5
        own = self.body.muscle_force[0] / self.cap
        return np.concatenate([seen_obs, err, self._ref_vel[k], self._ref_acc[k],
                               own]).astype(np.float32)

    def act(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Turn the policy's action (commanded force as a fraction of the caps) into the env's action.

        Returns:
            (env action in [-1, 1], the force the arm pushes with [N, N·m]).
        """
        a = np.clip(np.asarray(command, dtype=np.float64), -1.0, 1.0)
        out = self.body.push((a * self.cap)[None])[0].copy()
        self._k += 1
        return np.clip(out / self.scale, -1.0, 1.0).astype(np.float32), out


class HumanLimb(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Wrap an mm-phri-env environment so that a policy acts as a person with ``model``'s limits.

    The action is the commanded force as a fraction of ``max_force`` (torque: ``max_torque``) per
    axis, in [-1, 1]; the observation is the env's, delayed, plus 4·n_task entries (see
    :meth:`LimbState.observe`); the reward is the env's plus the effort cost (and the optional
    training terms below).

    Args:
        env: The environment (its reset info must carry the reference, wrench scale and period).
        model: The person (a :class:`~agents.human.HumanModel`): its body and delay act (see
            :func:`acting_features`), its intention, pacing and variability do not.
        effort_weight: Weight of the effort cost [1/s], ≥ 0.
        tracking_weight: Optional training term: −tracking_weight · ‖position error to the
            reference now‖ · control_dt [1/(m·s)], ≥ 0; 0 leaves the reward as the env's plus effort.
        lost_penalty: Optional training term subtracted when the episode ends unrecoverable, ≥ 0.
        action_hold: Control steps each action is held for, ≥ 1: the person decides every
            ``action_hold · control_dt`` seconds (5 at 100 Hz: 20 decisions a second) while its
            body and the robot go on at the control rate. A step of the wrapper is one decision;
            its reward sums the control steps', and it ends early where the episode does.

    Raises:
        InvalidParameterError: on a negative weight, a model that is not a HumanModel, or a hold
            that is not a positive integer.
    """

    def __init__(self, env: gym.Env, model: HumanModel | None = None, effort_weight: float = 0.1,
                 tracking_weight: float = 0.0, lost_penalty: float = 0.0,
                 action_hold: int = 1) -> None:
        from agents.human import HumanModel

        gym.utils.RecordConstructorArgs.__init__(
            self, model=model, effort_weight=effort_weight, tracking_weight=tracking_weight,
            lost_penalty=lost_penalty, action_hold=action_hold)
        gym.Wrapper.__init__(self, env)
        model = HumanModel() if model is None else model
        if not isinstance(model, HumanModel):
            raise InvalidParameterError(f"model must be a HumanModel, got {type(model).__name__}")
        self.model = model
        self.effort_weight = check_nonnegative("effort_weight", effort_weight)
        self.tracking_weight = check_nonnegative("tracking_weight", tracking_weight)
        self.lost_penalty = check_nonnegative("lost_penalty", lost_penalty)
        if isinstance(action_hold, bool) or not isinstance(action_hold, int | np.integer) \
                or action_hold < 1:
            raise InvalidParameterError(f"action_hold must be an integer >= 1, got {action_hold!r}")
        self.action_hold = int(action_hold)
        base = env.observation_space
        assert isinstance(base, gym.spaces.Box)
        n = env.action_space.shape[0]  # type: ignore[index]
        extra = LimbState.extra_size(n)
        self.observation_space = gym.spaces.Box(
            np.concatenate([base.low, np.full(extra, -100.0)]).astype(np.float32),
            np.concatenate([base.high, np.full(extra, 100.0)]).astype(np.float32), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._limb: LimbState | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the env and the limb (the motor noise is seeded from the env's generator)."""
        obs, info = self.env.reset(seed=seed, options=options)
        rng = np.random.default_rng(self.env.unwrapped.np_random.integers(2**63))
        self._limb = LimbState(self.model, info, rng)
        return self._limb.observe(obs, info), info

    def step(self, action: Any):
        """Push with the commanded force through the limb for ``action_hold`` control steps."""
        if self._limb is None:
            raise InvalidParameterError("call reset() before step()")
        total, effort_total = 0.0, 0.0
        for _ in range(self.action_hold):
            env_action, force = self._limb.act(action)
            obs, reward, terminated, truncated, info = self.env.step(env_action)
            dt = self._limb.control_dt
            lin = self._limb.linear
            effort = -self.effort_weight * float(np.sum((force / self._limb.cap) ** 2)) * dt
            reward = float(reward) + effort
            if self.tracking_weight:
                reward -= self.tracking_weight * float(np.linalg.norm(
                    pose_error(info["target"], info["ee_pose"])[lin])) * dt
            if self.lost_penalty and info.get("unrecoverable", False):
                reward -= self.lost_penalty
            total += reward
            effort_total += effort
            seen = self._limb.observe(obs, info)
            if terminated or truncated:
                break
        info["limb_force"] = force
        info["effort_cost"] = effort_total
        return seen, total, terminated, truncated, info
