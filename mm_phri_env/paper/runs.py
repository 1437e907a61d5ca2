"""The paper's simulation runs, through ``env.step`` with the trajectory-following operator."""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from agents.trajectory import TrajectoryOperator
from mm_phri_env.paper.logs import RunLog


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


def run_method(
    method: str,
    seed: int = 0,
    snapshot_steps: tuple[int, ...] = (),
    env_kwargs: dict[str, Any] | None = None,
    position_gain: float = 2.0,
) -> RunResult:
    """One episode of ``paper-rectangle`` with resolver ``method``.

    Args:
        method: A resolver preset name.
        seed: Seed of ``env.reset``.
        snapshot_steps: Steps at which to render an RGB frame (needs MUJOCO_GL set headless).
        env_kwargs: Extra keyword arguments of the environment.
        position_gain: The operator's feedback gain [1/s].

    Returns:
        The :class:`RunResult`: the log, the frames (step → RGB image, empty unless
        ``snapshot_steps``) and how the episode ended.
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
    outcome = {"steps": 0, "is_success": False, "unrecoverable": False, "truncated": False}
    for k in range(steps + 1):
        if k in snapshot_steps:
            frames[k] = np.asarray(env.render())
        if k == steps:
            break
        # row k describes step k at its start, time k·dt: the configuration and end-effector pose
        # the resolver saw, the reference sample due then, and what the step commanded
        q_start, ee_start = info["q"], info["ee_pose"]
        obs, _, terminated, truncated, info = env.step(op.act(obs, info))
        rows["t"].append(k * dt)
        rows["q"].append(q_start)
        rows["ee"].append(ee_start)
        rows["ref"].append(ref["pose"][k])
        rows["seg"].append(ref["segment"][k])
        rows["m"].append(info["manipulability"])
        rows["gamma"].append(info["gamma"])
        rows["qdot"].append(info["qdot"])
        rows["sec"].append(info["secondary"])
        outcome = {"steps": k + 1, "is_success": bool(info["is_success"]),
                   "unrecoverable": bool(info["unrecoverable"]), "truncated": bool(truncated)}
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
    return RunResult(log, frames, outcome)
