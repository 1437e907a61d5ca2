"""Behaviour cloning of an operator from recorded sessions, saved as a run a study takes (``--policy``).

The clone is a stable-baselines3 PPO policy (the project's learned-person format:
``model.zip`` and ``config.json``, loaded by :meth:`agents.PolicyOperator.load`) whose action
mean is fitted by least squares to what the participants did: for every recorded step, the
observation the learned person sees (:class:`agents.limb.LimbState`: the env's observation and
its limb entries) against the command that gives the recorded wrench. The limb of the clone is
transparent (no delay, activation, noise, tremor, fatigue or force limit: the recording already
holds the participant's own), so the command is the recorded action times the wrench scale over
the limb's caps, and the clone acting through its limb pushes what the participants pushed in
the same situation. Cloning is supervised: no episode is run while it fits.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError

#: The normaliser's clip and epsilon (VecNormalize's defaults).
CLIP_OBS, EPSILON = 10.0, 1e-8
#: The features a clone's limb leaves off (the recorded wrench already carries the person's).
TRANSPARENT = ("delay", "activation", "noise", "tremor", "fatigue", "force_limit")


def clone_person() -> Any:
    """The person a clone acts through: the median novice with a transparent limb."""
    from agents import sample_population

    return sample_population(1, 0, "novice")[0].without(*TRANSPARENT)


def cloning_pairs(dataset: Any, indices: list[int], make_env: Any, person: Any
                  ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """(seen observations (T, o), commands (T, n)) over the episodes, and the first's metadata.

    Each episode's actions are replayed through its env (the states are the recording's, bit for
    bit), and the limb sees each step as the learned person would.
    """
    from agents.limb import LimbState
    from mm_phri_env.envs.base import episode_info
    from mm_phri_env.guide.recording import episode_metadata

    xs, ys = [], []
    first: dict[str, Any] = {}
    for i in indices:
        meta = episode_metadata(dataset, i)
        first = first or meta
        env = make_env(meta)
        obs, info = env.reset(seed=int(meta["seed"]))
        limb = LimbState(person, episode_info(env, info), np.random.default_rng(0), False,
                         env.unwrapped.observation_version)
        for action in np.asarray(dataset[i].actions):
            xs.append(limb.observe(obs, info))
            ys.append(np.clip(np.asarray(action, dtype=np.float64) * limb.scale / limb.cap, -1.0, 1.0))
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
        env.close()
    if not xs:
        raise InvalidParameterError("no recorded steps to clone")
    return np.asarray(xs, dtype=np.float32), np.asarray(ys, dtype=np.float32), first


def behaviour_clone(dataset: Any, indices: list[int], make_env: Any, out: Any, epochs: int = 1000,
                    seed: int = 0, net: tuple[int, ...] = (64, 64)) -> Path:
    """Fit a clone of the recorded episodes ``indices`` and save it as a run in ``out``; its folder.

    Raises:
        InvalidParameterError: on no episodes, or episodes of different envs.
    """
    import torch
    from stable_baselines3 import PPO

    from agents.learned import NORMALIZE_NAME, ObservationNormalizer
    from agents.limb import HumanLimb
    from mm_phri_env.guide.recording import episode_metadata

    if not indices:
        raise InvalidParameterError("behaviour_clone needs at least one recorded episode")
    envs = {episode_metadata(dataset, i)["env_id"] for i in indices}
    if len(envs) != 1:
        raise InvalidParameterError(f"the episodes come from several envs ({sorted(envs)}); clone one")
    person = clone_person()
    x, y, meta = cloning_pairs(dataset, indices, make_env, person)
    env = HumanLimb(make_env(meta), person)
    model = PPO("MlpPolicy", env, seed=seed, device="cpu",
                policy_kwargs={"net_arch": {"pi": list(net), "vf": list(net)}})
    policy = model.policy
    torch.manual_seed(seed)
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    # the observation normalised as a trained run's is (normalizer.npz: VecNormalize's statistics)
    mean, var = x.astype(np.float64).mean(axis=0), x.astype(np.float64).var(axis=0)
    norm = ObservationNormalizer(mean, var, CLIP_OBS, EPSILON)
    xt, yt = torch.as_tensor(norm.normalize(x)), torch.as_tensor(y)
    losses = []
    for _ in range(epochs):  # full batches: a session is a few thousand steps
        dist: Any = policy.get_distribution(xt).distribution  # a diagonal Gaussian
        pred = dist.mean
        loss = torch.mean((pred - yt) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / "model.zip")
    np.savez(folder / NORMALIZE_NAME, obs_mean=mean, obs_var=var, obs_count=np.float64(len(x)),
             ret_mean=np.float64(0.0), ret_var=np.float64(1.0), ret_count=np.float64(1.0),
             clip_obs=np.float64(CLIP_OBS), clip_reward=np.float64(10.0),
             epsilon=np.float64(EPSILON), gamma=np.float64(0.99), norm_obs=np.bool_(True),
             norm_reward=np.bool_(False))
    config = {"algorithm": "ppo", "human": person.to_dict(), "env_id": meta["env_id"],
              "resolver": meta["resolver"], "task": meta["task"],
              "env_kwargs": meta.get("env_kwargs", {}), "observe_resolver_state": False,
              "observation_version": int(getattr(env.unwrapped, "observation_version", 2)),
              "action_hold": 1,
              "learning_rate": 1e-3, "trained_by": "behaviour cloning of recorded sessions",
              "episodes": [int(i) for i in indices], "steps": len(x),
              "loss_first": losses[0], "loss_last": losses[-1]}
    (folder / "config.json").write_text(json.dumps(config, indent=1), encoding="utf-8")
    env.close()
    return folder
