"""The paper's simulation runs, through ``env.step`` with the trajectory-following operator."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from agents.trajectory import TrajectoryOperator
from mm_phri_env.paper.logs import RunLog

#: The five simulations of the paper (Sec. 3.1): MPP, Experiments 1 and 2, Experiment 3 twice.
PAPER_METHODS = ("mpp", "pg-exp1", "pg-exp2", "pg-exp3-simple", "pg-exp3-dynamic")
ENV_ID = "mm_phri_env/PlanarMM-v0"


def run_method(
    method: str,
    seed: int = 0,
    snapshot_steps: tuple[int, ...] = (),
    env_kwargs: dict[str, Any] | None = None,
    position_gain: float = 2.0,
) -> tuple[RunLog, dict[int, np.ndarray]]:
    """One episode of ``paper-rectangle`` with resolver ``method``.

    Args:
        method: A resolver preset name.
        seed: Seed of ``env.reset``.
        snapshot_steps: Steps at which to render an RGB frame (needs MUJOCO_GL set headless).
        env_kwargs: Extra keyword arguments of the environment.
        position_gain: The operator's feedback gain [1/s].

    Returns:
        The :class:`RunLog` and a dict step → frame (empty unless ``snapshot_steps``).
    """
    kwargs = {"task": "paper-rectangle", **(env_kwargs or {})}
    if snapshot_steps:
        kwargs.setdefault("render_mode", "rgb_array")
    env = gym.make(ENV_ID, resolver=method, **kwargs)
    op = TrajectoryOperator(position_gain=position_gain)
    obs, info = env.reset(seed=seed)
    ref = info["reference"]
    op.reset(info)
    frames: dict[int, np.ndarray] = {}
    rows: dict[str, list] = {
        k: [] for k in ("t", "m", "gamma", "qdot", "q", "ee", "ref", "seg", "sec")}
    steps = ref["pose"].shape[0] - 1
    dt = info["dt"]
    for k in range(steps + 1):
        if k in snapshot_steps:
            frames[k] = np.asarray(env.render())
        if k == steps:
            break
        q_start = info["q"]  # the configuration the resolver solved at in this step
        obs, _, terminated, truncated, info = env.step(op.act(obs, info))
        j = min(k + 1, steps)
        rows["t"].append((k + 1) * dt)
        rows["m"].append(info["manipulability"])
        rows["gamma"].append(info["gamma"])
        rows["qdot"].append(info["qdot"])
        rows["q"].append(q_start)
        rows["ee"].append(info["ee_pose"])
        rows["ref"].append(ref["pose"][j])
        rows["seg"].append(ref["segment"][j])
        rows["sec"].append(info["secondary"])
        if terminated or truncated:
            break
    env.close()
    log = RunLog(
        method=method,
        t=np.asarray(rows["t"]),
        m=np.asarray(rows["m"]),
        gamma=np.asarray(rows["gamma"]),
        qdot=np.asarray(rows["qdot"]),
        q=np.asarray(rows["q"]),
        ee=np.asarray(rows["ee"]),
        reference=np.asarray(rows["ref"]),
        segment=np.asarray(rows["seg"], dtype=int),
        secondary=np.asarray(rows["sec"]),
    )
    return log, frames
