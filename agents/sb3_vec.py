"""Train stable-baselines3 on the native vector environment.

SB3 has its own vector API (``VecEnv``): it resets a sub-env in the same step that ends its
episode and hands the last observation over in ``infos[i]["terminal_observation"]``, while a
Gymnasium 1.x vector env resets on the next step. :class:`SB3VectorEnv` bridges the two::

    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=64, vectorization_mode="vector_entry_point")
    model = PPO("MlpPolicy", VecMonitor(SB3VectorEnv(vec)))

Episode statistics come from SB3's ``VecMonitor`` as usual.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvObs, VecEnvStepReturn

from mm_phri_env.envs.base import check_observation_version
from mm_phri_env.envs.vector import MMPhriVectorEnv
from mm_phri_env.exceptions import check_instance


class _OverVectorEnv(VecEnv):
    """What both SB3 views of the native vector env share: seeding and the sub-envs' attributes."""

    vec: MMPhriVectorEnv
    _seeds: list[int | None]

    def close(self) -> None:
        """Close the vector env."""
        self.vec.close()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next reset: sub-env i gets ``seed + i``."""
        self._seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        return self._seeds

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """An attribute of each chosen sub-env."""
        return [getattr(self.vec.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of each chosen sub-env."""
        for i in self._get_indices(indices):
            setattr(self.vec.envs[i], attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of each chosen sub-env."""
        return [getattr(self.vec.envs[i], method_name)(*method_args, **method_kwargs)
                for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """Sub-envs are never wrapped."""
        return [False for _ in self._get_indices(indices)]


class SB3VectorEnv(_OverVectorEnv):
    """An SB3 ``VecEnv`` over a :class:`~mm_phri_env.envs.vector.MMPhriVectorEnv`.

    Args:
        vec: The vector env (``gym.make_vec(..., vectorization_mode="vector_entry_point")``).

    Raises:
        InvalidTypeError: if ``vec`` is not an mm-phri-env vector env.
    """

    def __init__(self, vec: Any) -> None:
        check_instance("vec", getattr(vec, "unwrapped", vec), MMPhriVectorEnv,
                       "an mm-phri-env vector env (gym.make_vec(..., "
                       "vectorization_mode='vector_entry_point'))")
        self.vec: MMPhriVectorEnv = vec.unwrapped
        super().__init__(self.vec.num_envs, self.vec.single_observation_space,
                         self.vec.single_action_space)
        self._actions: np.ndarray | None = None
        self._seeds: list[int | None] = [None] * self.num_envs

    def reset(self) -> VecEnvObs:
        """Reset every sub-env (with the seeds given to :meth:`seed`, once)."""
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        self._seeds = [None] * self.num_envs
        obs, _ = self.vec.reset(seed=seeds)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Remember the actions of the next :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step, then reset the sub-envs whose episode ended (SB3's same-step autoreset)."""
        assert self._actions is not None, "step_async first"
        obs, rewards, terminated, truncated, info = self.vec.step(self._actions)
        done = terminated | truncated
        infos: list[dict[str, Any]] = [
            {"is_success": bool(info["is_success"][i]),
             "TimeLimit.truncated": bool(truncated[i] and not terminated[i])}
            for i in range(self.num_envs)]
        if done.any():
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = obs[i].copy()
            reset_obs, _ = self.vec.reset(options={"reset_mask": done})
            obs = np.where(done[:, None], reset_obs, obs)
        return obs, rewards.astype(np.float32), done, infos



class LimbVecEnv(_OverVectorEnv):
    """N learned people on the native vector env, for SB3: each acts through its own limb.

    The vector twin of :class:`~agents.limb.HumanLimb` (SB3's ``VecEnv`` API, same-step
    autoreset): row i is a person with ``model``'s body and delay (one row of
    :class:`~agents.limb.LimbRows`, the code :class:`~agents.limb.HumanLimb` runs with one row)
    pushing on sub-env i, each action held for ``action_hold`` control steps. A sub-env whose
    episode ends inside a hold stands still for the rest of it (the vector env's ``active``
    mask), so row i steps, observes and is rewarded exactly as ``HumanLimb`` on a single env of
    the same seed would (tested).

    Args:
        vec: The vector env (``gym.make_vec(..., vectorization_mode="vector_entry_point")``).
        model, action_hold, observe_resolver_state, **reward_terms: As in
            :class:`~agents.limb.HumanLimb`.

    Raises:
        InvalidTypeError: if ``vec`` is not an mm-phri-env vector env.
        InvalidParameterError: on the limb's bad arguments (see :class:`~agents.limb.HumanLimb`).
    """

    def __init__(self, vec: Any, model: Any = None, action_hold: int = 1,
                 observe_resolver_state: bool = False, observation_version: int | None = None,
                 **reward_terms: float) -> None:
        from agents.limb import LimbReward, LimbRows, check_limb_args, limb_observation_space

        check_instance("vec", getattr(vec, "unwrapped", vec), MMPhriVectorEnv,
                       "an mm-phri-env vector env (gym.make_vec(..., "
                       "vectorization_mode='vector_entry_point'))")
        self.vec: MMPhriVectorEnv = vec.unwrapped
        self.model, self.action_hold = check_limb_args(model, action_hold, observe_resolver_state)
        self.observe_resolver_state = bool(observe_resolver_state)
        self.terms = LimbReward.of(reward_terms)
        n_task = self.vec.single_action_space.shape[0]
        import gymnasium as gym

        env_version = self.vec.envs[0].observation_version
        #: The observation version the person sees (None at construction: the env's).
        self.observation_version = check_observation_version(
            env_version if observation_version is None else observation_version)
        super().__init__(self.vec.num_envs,
                         limb_observation_space(self.vec.single_observation_space, n_task,
                                                self.observe_resolver_state,
                                                self.observation_version, env_version),
                         gym.spaces.Box(-1.0, 1.0, shape=(n_task,), dtype=np.float32))
        self.limb = LimbRows(self.model, self.num_envs, n_task, self.vec.envs[0].control_dt,
                             self.observe_resolver_state, self.observation_version)
        self._actions: np.ndarray | None = None
        self._seeds: list[int | None] = [None] * self.num_envs
        self._seen = np.zeros((self.num_envs, self.observation_space.shape[0]), dtype=np.float32)  # type: ignore[index]

    def _start(self, rows: np.ndarray, obs: np.ndarray, infos: dict[str, Any]) -> None:
        """Start the limbs of ``rows`` on their new episodes (the env was reset) and observe."""
        per_row = [{key: infos[key][i] for key in ("reference", "wrench_scale", "control_dt",
                                                   "observation_version", "target", "ee_pose")}
                   for i in rows]
        # each person's motor noise is seeded from its sub-env's generator, as HumanLimb does
        gens = [np.random.default_rng(self.vec.envs[i].np_random.integers(2**63)) for i in rows]
        self.limb.reset_rows(rows, per_row, gens)
        self._seen[rows] = self.limb.observe(obs[rows], infos["ee_pose"][rows], rows=rows)

    def reset(self) -> VecEnvObs:
        """Reset every sub-env (with the seeds given to :meth:`seed`, once) and every limb."""
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        self._seeds = [None] * self.num_envs
        obs, infos = self.vec.reset(seed=seeds)
        self._start(np.arange(self.num_envs), obs, infos)
        return self._seen.copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Remember the actions of the next :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """One decision of every person: ``action_hold`` control steps, then the ended rows reset."""
        assert self._actions is not None, "step_async first"
        N = self.num_envs
        total = np.zeros(N)
        active = np.ones(N, dtype=bool)
        terminated_any = np.zeros(N, dtype=bool)
        truncated_any = np.zeros(N, dtype=bool)
        success = np.zeros(N, dtype=bool)
        for _ in range(self.action_hold):
            env_action, force = self.limb.act(self._actions)
            obs, reward, terminated, truncated, info = self.vec.step(env_action, active=active)
            idx = np.flatnonzero(active)
            r, _ = self.limb.reward(self.terms, reward[idx], force[idx], info["target"][idx],
                                    info["ee_pose"][idx], info["unrecoverable"][idx],
                                    terminated[idx], rows=idx)
            total[idx] += r
            self._seen[idx] = self.limb.observe(obs[idx], info["ee_pose"][idx], rows=idx)
            ended = (terminated | truncated) & active
            terminated_any |= terminated & active
            truncated_any |= truncated & active
            success[ended] = info["is_success"][ended]
            active &= ~ended
            if not active.any():
                break
        done = ~active
        infos: list[dict[str, Any]] = [
            {"is_success": bool(success[i]),
             "TimeLimit.truncated": bool(truncated_any[i] and not terminated_any[i])}
            for i in range(N)]
        if done.any():
            rows = np.flatnonzero(done)
            for i in rows:
                infos[i]["terminal_observation"] = self._seen[i].copy()
            obs, reset_infos = self.vec.reset(options={"reset_mask": done})
            self._start(rows, obs, reset_infos)
        return self._seen.copy(), total.astype(np.float32), done, infos

