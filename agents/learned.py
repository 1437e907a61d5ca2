"""A learned person: a stable-baselines3 policy acting through the same limb as in training."""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from agents.human import HumanModel
from agents.limb import LimbState
from mm_phri_env._validation import check_rng
from mm_phri_env.exceptions import InvalidParameterError

#: File names beside a saved model.
CONFIG_NAME = "config.json"
NORMALIZE_NAME = "vecnormalize.pkl"
ALGORITHMS = ("ppo", "sac")


class PolicyOperator:
    """A trained policy behind the ``Operator`` protocol, acting through a :class:`~agents.limb.LimbState`.

    Build it with :meth:`load`. Each step it forms the observation the policy was trained on
    (delayed env observation, intention, own force), normalises it with the training run's
    statistics when there are any, takes the policy's deterministic action and pushes it through
    the person's motor system.

    Args:
        model: A stable-baselines3 model.
        human: The person's limits the policy was trained with.
        obs_rms: Observation normaliser of the training run (SB3's ``VecNormalize``), or None.
        config: The training configuration, kept for reference.
    """

    def __init__(self, model: Any, human: HumanModel, obs_rms: Any = None,
                 config: dict[str, Any] | None = None) -> None:
        self.policy = model
        self.human = human
        self._normalizer = obs_rms
        self.config = dict(config or {})
        self._limb: LimbState | None = None

    @classmethod
    def load(cls, path: str | PathLike[str]) -> PolicyOperator:
        """Load ``model.zip`` with the ``config.json`` (and ``vecnormalize.pkl``) saved beside it.

        Args:
            path: The model file, or the run folder holding ``model.zip``.

        Raises:
            InvalidParameterError: if the file or its config is missing or names an unknown
                algorithm.
        """
        p = Path(path)
        if p.is_dir():
            p = p / "model.zip"
        if not p.is_file():
            raise InvalidParameterError(f"no saved model at {str(p)!r}")
        cfg_path = p.parent / CONFIG_NAME
        if not cfg_path.is_file():
            raise InvalidParameterError(f"{str(p)!r} has no {CONFIG_NAME} beside it")
        try:
            config = json.loads(cfg_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as err:
            raise InvalidParameterError(f"{str(cfg_path)!r} is not valid JSON: {err}") from err
        algo = config.get("algorithm") if isinstance(config, dict) else None
        if algo not in ALGORITHMS:
            raise InvalidParameterError(
                f"config names algorithm {algo!r}; valid: {', '.join(ALGORITHMS)}")
        if "human" not in config:
            raise InvalidParameterError(f"{str(cfg_path)!r} lacks the 'human' the policy was trained as")
        from stable_baselines3 import PPO, SAC

        algorithm: Any = {"ppo": PPO, "sac": SAC}[algo]
        model = algorithm.load(str(p), device="cpu")
        normalizer = None
        norm_path = p.parent / NORMALIZE_NAME
        if norm_path.is_file():
            import pickle

            with norm_path.open("rb") as fh:
                vec_normalize = pickle.load(fh)
            normalizer = vec_normalize
        return cls(model, HumanModel.from_dict(config["human"]), normalizer, config)

    def reset(self, info: dict[str, Any], rng: np.random.Generator | None = None) -> None:
        """Start the limb for a new episode (``rng`` draws the motor noise)."""
        self._limb = LimbState(self.human, info, check_rng("rng", rng))

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The env action for this step.

        Raises:
            InvalidParameterError: if called before :meth:`reset`.
        """
        if self._limb is None:
            raise InvalidParameterError("call reset(info) before act()")
        seen = self._limb.observe(obs, info)
        if self._normalizer is not None:
            seen = self._normalizer.normalize_obs(seen[None])[0]
        action, _ = self.policy.predict(seen, deterministic=True)
        env_action, _ = self._limb.act(np.asarray(action, dtype=np.float64))
        return env_action
