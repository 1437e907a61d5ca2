"""The person's arm between intention and wrench: muscles, noise, limits, and the perception delay.

:class:`MotorSystem` is what both kinds of simulated person push through: a commanded force gets
signal-dependent noise (SD = noise_floor + noise_slope·|F| per axis, Harris and Wolpert) and then
the first-order activation dynamics of the muscles (time constant ``activation_time_constant``).

:class:`HumanLimb` puts the same limits on a learned policy: it is a Gymnasium wrapper whose action
is the force the policy *commands* and whose observation is what the person *perceives*, so a
learned user cannot push in ways no person can:

* the observation is delayed by ``reaction_delay`` and extended with what the person knows without
  delay: its own intention (the reference's pose error and velocity now) and the force its arm is
  pushing with;
* the commanded force is limited to ``max_force``/``max_torque``, then passes the motor system;
* the reward adds an effort cost, ``−effort_weight · ‖F / max_force‖² · control_dt``.

:class:`LimbState` holds that bookkeeping, so a trained policy can act as an ``Operator`` outside the
wrapper (:class:`~agents.learned.PolicyOperator`) exactly as it did in training.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from mm_phri_env._validation import check_mapping
from mm_phri_env.exceptions import InvalidParameterError, check_nonnegative
from mm_phri_env.kinematics.poses import linear_axes, pose_error

if TYPE_CHECKING:
    from agents.human import HumanModel


class MotorSystem:
    """Signal-dependent noise, then first-order activation dynamics, on an (n,) force/torque.

    Args:
        model: The person (its noise and activation parameters and switches).
        linear: Which axes are forces (True) or torques (False); torques get a noise floor scaled
            by ``max_torque / max_force``.
        control_dt: Control period [s].
        rng: Generator of the noise.
    """

    def __init__(self, model: HumanModel, linear: np.ndarray, control_dt: float,
                 rng: np.random.Generator) -> None:
        self.model = model
        self._lin = np.asarray(linear, dtype=bool)
        self._rng = rng
        tau = model.activation_time_constant
        self._alpha = float(-np.expm1(-control_dt / tau)) if model.activation else 1.0
        ratio = model.max_torque / model.max_force
        self._floor = np.where(self._lin, model.noise_floor, model.noise_floor * ratio)
        self._state = np.zeros(self._lin.shape[0])

    def reset(self) -> None:
        """Relax the muscles (zero force)."""
        self._state[:] = 0.0

    @property
    def force(self) -> np.ndarray:
        """The force the arm pushes with now (n,), a copy."""
        return self._state.copy()

    def step(self, command: np.ndarray) -> np.ndarray:
        """One control period: noise on the command, then the activation low-pass; returns the force."""
        u = np.asarray(command, dtype=np.float64)
        z = self._rng.standard_normal(u.shape[0]) if self.model.noise else np.zeros(u.shape[0])
        self._state = motor_step(self._state, u, z, self._alpha, self._floor, self.model.noise_slope)
        return self._state.copy()


def motor_step(state: np.ndarray, command: np.ndarray, z: np.ndarray, alpha: np.ndarray | float,
               floor: np.ndarray, slope: np.ndarray | float) -> np.ndarray:
    """The muscles over one control period, for one person (n,) or rows of people (N, n).

    Signal-dependent noise, SD = ``floor + slope·|command|``, scaled by the standard normals
    ``z`` (zeros: no noise), then the first-order activation low-pass with coefficient ``alpha``
    (1: none). Returns the new state (the force the arm pushes with).
    """
    u = command + (floor + slope * np.abs(command)) * z
    return state + alpha * (u - state)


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
        steps = round(model.reaction_delay / self.control_dt) if model.delay else 0
        self._seen: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=steps + 1)
        self.motor = MotorSystem(model, self.linear, self.control_dt, rng)
        self._k = 0

    @staticmethod
    def extra_size(n_task: int) -> int:
        """How many entries the limb appends to the env's observation: 3 per task axis."""
        return 3 * n_task

    def observe(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The person's observation: the delayed env observation, then (in units of the limb).

        ``pose_error(reference now, perceived end effector) / 0.5 m``, ``reference velocity now``
        and ``own force / max_force`` (each n_task long).
        """
        check_mapping("info", info, ("ee_pose",), "pass the info returned by env.step()")
        ee = np.asarray(info["ee_pose"], dtype=np.float64)
        self._seen.append((np.asarray(obs, dtype=np.float32).copy(), ee))
        seen_obs, seen_ee = self._seen[0]
        k = min(self._k, self._ref_pose.shape[0] - 1)
        err = pose_error(self._ref_pose[k], seen_ee) / 0.5
        own = self.motor.force / self.cap
        return np.concatenate([seen_obs, err, self._ref_vel[k], own]).astype(np.float32)

    def act(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Turn the policy's action (commanded force as a fraction of the caps) into the env's action.

        Returns:
            (env action in [-1, 1], the force the arm pushes with [N, N·m]).
        """
        a = np.clip(np.asarray(command, dtype=np.float64), -1.0, 1.0)
        force = a * self.cap
        if self.model.force_limit:
            force = limit_rows(force[None], self.linear, np.array([self.model.max_force]),
                               np.array([self.model.max_torque]))[0]
        out = self.motor.step(force)
        self._k += 1
        return np.clip(out / self.scale, -1.0, 1.0).astype(np.float32), out


class HumanLimb(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Wrap an mm-phri-env environment so that a policy acts as a person with ``model``'s limits.

    The action is the commanded force as a fraction of ``max_force`` (torque: ``max_torque``) per
    axis, in [-1, 1]; the observation is the env's, delayed, plus 3·n_task entries (see
    :meth:`LimbState.observe`); the reward is the env's plus the effort cost (and the optional
    training terms below).

    Args:
        env: The environment (its reset info must carry the reference, wrench scale and period).
        model: The person's limits (a :class:`~agents.human.HumanModel`; tremor, fatigue and the
            intention model are the scripted person's and are not used here).
        effort_weight: Weight of the effort cost [1/s], ≥ 0.
        tracking_weight: Optional training term: −tracking_weight · ‖position error to the
            reference now‖ · control_dt [1/(m·s)], ≥ 0; 0 leaves the reward as the env's plus effort.
        lost_penalty: Optional training term subtracted when the episode ends unrecoverable, ≥ 0.

    Raises:
        InvalidParameterError: on a negative weight or a model that is not a HumanModel.
    """

    def __init__(self, env: gym.Env, model: HumanModel | None = None, effort_weight: float = 0.1,
                 tracking_weight: float = 0.0, lost_penalty: float = 0.0) -> None:
        from agents.human import HumanModel

        gym.utils.RecordConstructorArgs.__init__(
            self, model=model, effort_weight=effort_weight, tracking_weight=tracking_weight,
            lost_penalty=lost_penalty)
        gym.Wrapper.__init__(self, env)
        model = HumanModel() if model is None else model
        if not isinstance(model, HumanModel):
            raise InvalidParameterError(f"model must be a HumanModel, got {type(model).__name__}")
        self.model = model
        self.effort_weight = check_nonnegative("effort_weight", effort_weight)
        self.tracking_weight = check_nonnegative("tracking_weight", tracking_weight)
        self.lost_penalty = check_nonnegative("lost_penalty", lost_penalty)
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
        """Push with the commanded force through the limb."""
        if self._limb is None:
            raise InvalidParameterError("call reset() before step()")
        env_action, force = self._limb.act(action)
        obs, reward, terminated, truncated, info = self.env.step(env_action)
        dt = self._limb.control_dt
        lin = self._limb.linear
        effort = -self.effort_weight * float(np.sum((force / self._limb.cap) ** 2)) * dt
        info["limb_force"] = force
        info["effort_cost"] = effort
        reward = float(reward) + effort
        if self.tracking_weight:
            reward -= self.tracking_weight * float(np.linalg.norm(
                pose_error(info["target"], info["ee_pose"])[lin])) * dt
        if self.lost_penalty and info.get("unrecoverable", False):
            reward -= self.lost_penalty
        return self._limb.observe(obs, info), reward, terminated, truncated, info


def limit_rows(force: np.ndarray, linear: np.ndarray, max_force: np.ndarray,
               max_torque: np.ndarray) -> np.ndarray:
    """Scale each row's force part to at most ``max_force`` and its torque part to ``max_torque`` (N,)."""
    out = force.copy()
    for mask, cap in ((linear, max_force), (~linear, max_torque)):
        norm = np.sqrt(np.sum(out[:, mask] ** 2, axis=1))
        over = norm > cap
        if over.any():
            factor = np.where(over, cap / np.where(over, norm, 1.0), 1.0)
            out[:, mask] *= factor[:, None]
    return out
