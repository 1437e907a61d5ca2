"""The paper's runs: one episode of a resolver, pushed through ``env.step`` by a given operator.

The library does not choose the operator: the caller passes one (the paper's runs use
``agents.TrajectoryOperator``, the ideal path follower), so any simulated person can be put through
the same runs.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol

import gymnasium as gym
import numpy as np

from mm_phri_env.episode_log import record_episode
from mm_phri_env.exceptions import InvalidParameterError
from mm_phri_env.paper.logs import RunLog


class _Operator(Protocol):  # the shape of agents.Operator, without importing agents
    def reset(self, info: dict[str, Any], rng: np.random.Generator | None = None) -> None: ...

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray: ...


class RunResult(NamedTuple):
    """One paper run.

    Attributes:
        log: The per-step log.
        frames: Step → rendered RGB frame (H, W, 3).
        outcome: ``steps``, ``is_success``, ``unrecoverable`` and ``truncated`` of the episode.
    """

    log: RunLog
    frames: dict[int, np.ndarray]
    outcome: dict[str, Any]


#: The five simulations of the paper (Sec. 3.1): MPP, Experiments 1 and 2, Experiment 3 twice.
PAPER_METHODS = ("mpp", "pg-exp1", "pg-exp2", "pg-exp3-simple", "pg-exp3-dynamic")
ENV_ID = "mm_phri_env/PlanarMM-v0"
#: The physical experiment's runs (Figure 8, C5 and C6): the physical preset against MPP.
PHYSICAL_METHODS = ("mpp", "pg-physical")
UR10E_ENV_ID = "mm_phri_env/MobileUR10e-v0"


def run_method(
    method: str,
    operator: _Operator,
    seed: int = 0,
    snapshot_steps: tuple[int, ...] = (),
    env_kwargs: dict[str, Any] | None = None,
    env_id: str = ENV_ID,
) -> RunResult:
    """One episode of ``env_id`` with resolver ``method``, pushed by ``operator``.

    The episode lasts until the task ends or the intended path's last sample is due. It is
    recorded as an :class:`~mm_phri_env.study.EpisodeLog`; the run log is the paper's view of it.

    Args:
        method: A resolver preset name.
        operator: The simulated person (``reset(info, rng)``, ``act(obs, info)``).
        seed: Seed of ``env.reset``; the operator gets a generator seeded with it too.
        snapshot_steps: Steps at which to render an RGB frame (needs MUJOCO_GL set headless).
        env_kwargs: Keyword arguments of the environment (default task: ``paper-rectangle`` on
            the planar env, ``edge-and-back`` on the UR10e).
        env_id: The environment to run.

    Returns:
        The :class:`RunResult`: the log, the frames (step → RGB image, empty unless
        ``snapshot_steps``) and how the episode ended.

    Raises:
        InvalidParameterError: if ``operator`` lacks ``reset`` or ``act``.
    """
    if not (callable(getattr(operator, "reset", None)) and callable(getattr(operator, "act", None))):
        raise InvalidParameterError(
            f"operator must have reset(info, rng) and act(obs, info), got {operator!r}")
    default_task = "paper-rectangle" if env_id == ENV_ID else "edge-and-back"
    kwargs = {"task": default_task, **(env_kwargs or {})}
    if snapshot_steps:
        kwargs.setdefault("render_mode", "rgb_array")
    env = gym.make(env_id, resolver=method, **kwargs)
    frames: dict[int, Any] = dict.fromkeys(snapshot_steps)
    episode = record_episode(env, operator, seed, meta={"resolver": method, "env_id": env_id},
                             frames=frames, stop_at_path_end=True)
    env.close()
    outcome = dict(episode.meta["outcome"])
    return RunResult(RunLog.from_episode(episode, method),
                     {k: v for k, v in frames.items() if v is not None}, outcome)
