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

from mm_phri_env.envs.vector import MMPhriVectorEnv
from mm_phri_env.exceptions import check_instance


class SB3VectorEnv(VecEnv):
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
