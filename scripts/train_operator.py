"""Train a learned simulated person with stable-baselines3, acting through a human limb.

    python scripts/train_operator.py --out runs/ppo-reach                     # the default run
    python scripts/train_operator.py --warm-start none --out runs/scratch     # PPO from scratch
    python scripts/train_operator.py --resolvers mpp,pg-exp1 --seeds 0,1,2 --out runs/x  # transfer
    python scripts/train_operator.py --env mm_phri_env/MobileUR10e-v0 --out runs/ur10e

The policy is the person: its action is the force it means, which goes through the limb
(``agents.limb``: the perception delay and the body of the scripted person, the same code:
voluntary ceiling, fatigue, motor noise and activation, tremor, the hard ceiling;
``config.json``'s ``acting_features`` lists which act). How the learning problem is posed
(docs/humans.md has the why and the measurements):

* the person decides 20 times a second (``--action-hold 5``: each action is held for five
  control steps); its observation adds its own intention (the reference's pose error, velocity
  and acceleration now) and its own force;
* the reward is the env's (progress, a completion bonus, platform motion, manipulability,
  effort) plus the limb's terms (``agents.limb.LimbReward``): the effort cost, a reward for
  staying on the path and potential-based shaping on the position error, so that getting lost
  never pays and finishing pays most;
* it trains on the native vector env (``--vector-envs 32`` people in one process), on a mix of
  random reaches and random paths with corners (``--task mix``), observations and rewards
  normalised (``VecNormalize``), PPO's policy linear in the normalised observation (the
  person's feedback and feed-forward gains; the value function has two hidden layers).

Two recipes set the defaults of the flags left unset (``RECIPES``): ``--warm-start clone`` (the
default) clones a spring-damper demonstrator into the policy, freezes the normaliser and
fine-tunes it with PPO (6–8 minutes here); ``--warm-start none`` learns from scratch
(2 M decisions, 20–35 minutes here).

Each run folder gets ``model.zip`` (with a warm start, the evaluated policy that did best in SB3's
``EvalCallback`` evaluations on their own seeds, by ``--select``: success first, then reward, by
default; every evaluated policy is kept in ``checkpoints/``; from scratch, the last one), ``final_model.zip``
(the last), ``normalizer.npz`` (the normaliser's statistics as plain arrays) and
``config.json`` (load them with ``agents.PolicyOperator.load(folder)``), ``warm_start.zip`` (the
cloned policy before any PPO update), ``evaluations.npz``, TensorBoard logs under ``tb/``, and
``heldout.json``: success, time, path error and effort through ``PolicyOperator`` on held-out
seeds (from 1_000_000 on, never seen in training), on the run's task and on those it should
carry over to (``--carry-over``), of ``model.zip`` and (``before_ppo``) of ``warm_start.zip``.
With ``--resolvers`` and ``--seeds`` each resolver and seed gets its own sub-folder.

A folder that already holds a run is refused: ``--resume`` trains it ``--steps`` further (with
its own saved configuration and normaliser; the last policy, ``final_model.zip``, goes on), and
``--overwrite`` replaces it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import mm_phri_env
from agents import HumanLimb, HumanModel, PolicyOperator, acting_features, load_population
from agents.learned import (
    ALGORITHMS,
    CONFIG_NAME,
    LEGACY_NORMALIZE_NAME,
    NORMALIZE_NAME,
    evaluate_rows,
    load_model,
    observation_version_of,
    restore_normalizer,
    save_normalizer,
    sees_resolver_state,
)
from mm_phri_env.envs.base import OBSERVATION_VERSION
from mm_phri_env.exceptions import InvalidParameterError
from mm_phri_env.kinematics.poses import linear_axes
from mm_phri_env.redundancy import resolver_names

#: Sub-folder of a run that keeps every evaluated policy (with a warm start), named by its step.
CHECKPOINTS = "checkpoints"
#: How model.zip is picked from SB3's evaluations: ``success`` (the highest success rate, then
#: the highest mean reward among those) or ``reward`` (the highest mean reward, SB3's own rule).
SELECTION_RULES = ("success", "reward")


#: Seeds of the held-out evaluation start here; training and EvalCallback seeds stay below.
HELDOUT_SEED = 1_000_000


#: The two recipes' defaults, (with the warm start, from scratch), of every flag left unset:
#: ``--warm-start clone`` fine-tunes a cloned demonstrator briefly; ``--warm-start none`` learns
#: from scratch. Both train on the native vector env, on the task mix, with the on-path reward
#: and shaping (docs/humans.md).
RECIPES: dict[str, tuple[Any, Any]] = {
    "task": ("mix", "mix"),
    "steps": (300_000, 2_000_000),
    "vector_envs": (32, 32),
    "warm_start_steps": (20_000, 0),
    "tracking_weight": (0.0, 0.0),
    "lost_penalty": (0.0, 0.0),
    "on_path_reward": (1.0, 1.0),
    "on_path_radius": (0.5, 0.5),
    "shaping_weight": (10.0, 10.0),
    "learning_rate": (1e-4, 3e-4),
    "n_steps": (128, 128),
    "batch_size": (1024, 1024),
    "log_std_init": (-1.5, -1.5),
    "eval_freq": (50_000, 100_000),
    "max_episode_steps": (4000, 4000),
}


def reward_terms(config: dict[str, Any]) -> dict[str, float]:
    """The limb's reward terms a run's config sets (older configs lack the newer terms)."""
    from dataclasses import fields

    from agents.limb import LimbReward

    return {f.name: config[f.name] for f in fields(LimbReward) if f.name in config}


def make_env(config: dict[str, Any], rank: int):
    """A factory of one training env: the mm-phri-env env, the human limb, SB3's Monitor."""
    from stable_baselines3.common.monitor import Monitor

    def _init() -> gym.Env:
        env = gym.make(f"mm_phri_env:{config['env_id']}", resolver=config["resolver"],
                       task=config["task"], max_episode_steps=config["max_episode_steps"],
                       **config["env_kwargs"])
        env = HumanLimb(env, HumanModel.from_dict(config["human"]),
                        action_hold=config.get("action_hold", 1),
                        observe_resolver_state=sees_resolver_state(config),
                        observation_version=observation_version_of(config),
                        **reward_terms(config))
        env.reset(seed=config["seed"] + 1000 * rank)
        return Monitor(env)

    return _init


def make_vector(config: dict[str, Any]) -> Any:
    """The training envs on the native vector env: ``vector_envs`` people in this process."""
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.sb3_vec import LimbVecEnv

    vec = gym.make_vec(config["env_id"], num_envs=config["vector_envs"],
                       vectorization_mode="vector_entry_point", resolver=config["resolver"],
                       task=config["task"], max_episode_steps=config["max_episode_steps"],
                       **config["env_kwargs"])
    limb = LimbVecEnv(vec, HumanModel.from_dict(config["human"]),
                      action_hold=config.get("action_hold", 1),
                      observe_resolver_state=sees_resolver_state(config),
                      observation_version=observation_version_of(config),
                      **reward_terms(config))
    limb.seed(config["seed"])
    return VecMonitor(limb)


def spring_damper_action(obs: np.ndarray, n_task: int, mass: np.ndarray, damping: np.ndarray,
                         stiffness: np.ndarray, cap: np.ndarray, delay: float = 0.0) -> np.ndarray:
    """The demonstrator of the warm start: a spring-damper person on the limb's observation.

    ``F = M·a_ref + C·v_ref + K·(e − v·delay)``: the feed-forward of the intended motion through
    the admittance's mass M and damping C, and a spring K on the pose error to the reference now
    as the person predicts it from what it saw ``delay`` seconds ago (the perceived end-effector
    velocity v of the delayed env observation; a forward model), as a fraction of the force caps.
    The limb's last 4·n_task entries are e / 0.5 m, v_ref, a_ref and the own force.
    """
    e = obs[..., -4 * n_task: -3 * n_task] * 0.5
    v_ref = obs[..., -3 * n_task: -2 * n_task]
    a_ref = obs[..., -2 * n_task: -n_task]
    start = 4 if n_task == 3 else 7  # the env observation's end-effector velocity follows its pose
    v_seen = obs[..., start: start + n_task]
    force = mass * a_ref + damping * v_ref + stiffness * (e - v_seen * delay)
    return np.clip(force / cap, -1.0, 1.0)


def warm_start(model: Any, venv: Any, config: dict[str, Any]) -> dict[str, float]:
    """Behaviour-clone the spring-damper demonstrator into the policy before reinforcement learning.

    Runs the demonstrator in the training envs for ``warm_start_steps`` steps (which also settles
    the observation normaliser), then fits the policy's mean action to the demonstrator's on the
    normalised observations (mean squared error, Adam), and the critic to the demonstrator's
    discounted returns, so that PPO's first advantages are not noise. Returns the fit's final loss and the
    demonstrator's success rate in those episodes.
    """
    import torch

    from mm_phri_env.control import AdmittanceParams

    n_task = venv.action_space.shape[0]
    human = HumanModel.from_dict(config["human"])
    linear = linear_axes(n_task)
    stiffness = np.where(linear, human.stiffness, 2 * human.rotational_stiffness)
    table3 = AdmittanceParams.table3(list(linear))
    mass, damping = table3.mass, table3.damping
    delay = human.reaction_delay if human.delay else 0.0
    cap = np.where(linear, human.max_force, human.max_torque)
    raw, acts, rews, dones_all, wins, ends = [], [], [], [], 0, 0
    rng = np.random.default_rng(config["seed"])
    venv.reset()
    for _ in range(max(config["warm_start_steps"] // venv.num_envs, 1)):
        o = venv.get_original_obs()
        a = spring_damper_action(o, n_task, mass, damping, stiffness, cap, delay).astype(np.float32)
        raw.append(o)
        acts.append(a)
        # the demonstrator acts with the policy's exploration noise (its labels stay clean), so
        # the clone also sees, and the normaliser also spans, the states a noisy policy visits
        pushed = np.clip(a + np.exp(config["log_std_init"]) * rng.standard_normal(a.shape), -1, 1)
        _, reward, dones, infos = venv.step(pushed.astype(np.float32))
        rews.append(reward)
        dones_all.append(dones)
        for d, info in zip(dones, infos, strict=True):
            if d:
                ends += 1
                wins += bool(info.get("is_success", False))
    # discounted returns of the (normalised) rewards, per env, for the critic
    rew, done = np.array(rews), np.array(dones_all)  # (T, n_envs)
    ret = np.zeros_like(rew)
    running = np.zeros(rew.shape[1])
    for t in range(len(rew) - 1, -1, -1):
        running = rew[t] + config["gamma"] * running * (1.0 - done[t])
        ret[t] = running
    # time-major (T, n_envs) flattened like the stacked observations
    obs = torch.as_tensor(venv.normalize_obs(np.concatenate(raw)), dtype=torch.float32)
    target = torch.as_tensor(np.concatenate(acts), dtype=torch.float32)
    returns = torch.as_tensor(ret.reshape(-1), dtype=torch.float32)
    policy = model.policy
    optimiser = torch.optim.Adam(policy.parameters(), lr=1e-3)
    loss = value_loss = torch.tensor(0.0)
    for _ in range(config["warm_start_epochs"]):
        for idx in np.array_split(rng.permutation(len(obs)), max(len(obs) // 256, 1)):
            mean = policy.get_distribution(obs[idx]).distribution.mean
            loss = torch.mean((mean - target[idx]) ** 2)
            # the critic learns the demonstrator's returns, so PPO's first advantages make sense
            value_loss = torch.mean((policy.predict_values(obs[idx]).flatten() - returns[idx]) ** 2)
            optimiser.zero_grad()
            (loss + 0.1 * value_loss).backward()
            optimiser.step()
    return {"bc_loss": float(loss.detach()), "value_loss": float(value_loss.detach()),
            "demonstrator_success": wins / max(ends, 1),
            "demonstrator_episodes": ends}


#: The tasks a run is also evaluated on, per robot layout: the paths it carries over to.
CARRY_OVER = {"planar": ("random-reach", "random-path", "paper-rectangle"),
              "spatial": ("random-reach-3d", "random-path", "edge-and-back")}
#: Held-out episodes of a task with a fixed path (only the person's noise varies).
FIXED_PATH_EPISODES = 5


def heldout_success(model: Path, config: dict[str, Any], episodes: int,
                    task: str | None = None) -> dict[str, Any]:
    """The saved policy ``model`` on held-out seeds of ``task`` (default: the run's).

    Through ``PolicyOperator.load`` and :func:`agents.learned.evaluate_rows` (episode i on seed
    ``HELDOUT_SEED + i``, exactly as the policy acts through the limb on that seed, batched on
    the vector env). Each episode runs to the task's own time limit (as in a study), or
    ``heldout_max_steps`` control steps where the config sets it. The summary has the means of
    time (over successes), RMS path error and effort (∫‖F‖dt of the limb's force, linear axes).
    """
    op = PolicyOperator.load(model)
    task = config["task"] if task is None else task
    kwargs = dict(config["env_kwargs"])
    if task != config["task"]:
        kwargs.pop("task_kwargs", None)
    episodes_ = evaluate_rows(op, config["env_id"], [HELDOUT_SEED + i for i in range(episodes)],
                              max_episode_steps=config.get("heldout_max_steps"),
                              resolver=config["resolver"], task=task, **kwargs)
    wins = [e for e in episodes_ if e["success"]]
    return {"model": model.name, "task": task, "episodes": episodes, "successes": len(wins),
            "success_rate": len(wins) / episodes,
            "mean_steps": float(np.mean([e["steps"] for e in episodes_])),
            "mean_time_s": float(np.mean([e["time_s"] for e in wins])) if wins else None,
            "path_error_rms_m": float(np.mean([e["path_error_rms_m"] for e in episodes_])),
            "effort_Ns": float(np.mean([e["effort_Ns"] for e in episodes_])),
            "first_seed": HELDOUT_SEED}


def carry_over(model: Path, config: dict[str, Any]) -> dict[str, Any]:
    """``model`` on held-out seeds of the run's task and of those it should carry over to.

    The run's own task is at the top level (unless it is a mix); under ``tasks`` are that task
    and each one the run should carry over to (``carry_over`` in the config, by default
    :data:`CARRY_OVER` of the robot's layout; fixed paths get :data:`FIXED_PATH_EPISODES`
    episodes).
    """
    n = config["heldout_episodes"]
    own = config["task"]
    tasks = [t for t in ([own] if own != "mix" else []) + list(config.get("carry_over", []))]
    results = {t: heldout_success(model, config, FIXED_PATH_EPISODES
                                  if t in ("paper-rectangle", "edge-and-back") else n, t)
               for t in dict.fromkeys(tasks)}
    result = dict(results[own]) if own in results else {"task": own}
    result["tasks"] = results
    return result


def parse_seeds(option: str) -> list[int]:
    """The seeds of ``--seeds`` (distinct non-negative integers)."""
    try:
        seeds = [int(v) for v in option.split(",")]
    except ValueError as err:
        raise InvalidParameterError(f"--seeds must be comma-separated integers, got {option!r}") from err
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise InvalidParameterError(f"--seeds must be distinct integers >= 0, got {option!r}")
    return seeds


def carry_over_tasks(option: str | None, env_id: str) -> list[str]:
    """The tasks of ``--carry-over`` (checked against the registry), or the layout's default."""
    from mm_phri_env.tasks import TASKS

    if option is None:
        env = gym.make(env_id)
        layout = env.unwrapped.robot.pose_layout
        env.close()
        return list(CARRY_OVER[layout])
    if option == "none":
        return []
    tasks = [t for t in option.split(",") if t]
    for t in tasks:
        if t not in TASKS or t in ("mix", "waypoints"):
            valid = [k for k in TASKS if k not in ("mix", "waypoints")]
            raise InvalidParameterError(f"unknown --carry-over task {t!r}; valid: {', '.join(valid)}")
    return tasks


#: What marks a folder as holding a run.
RUN_FILES = (CONFIG_NAME, "model.zip", "final_model.zip", "warm_start.zip", NORMALIZE_NAME,
             LEGACY_NORMALIZE_NAME)


def holds_run(folder: Path) -> bool:
    """Whether ``folder`` already holds (part of) a training run."""
    return any((folder / name).exists() for name in RUN_FILES)


def prepare_folder(out: Path, mode: str) -> None:
    """Check ``out`` for an earlier run before anything is written; ``mode``: new, resume, overwrite.

    Raises:
        InvalidParameterError: on a new run into a folder that holds one, or a resume of a folder
            that holds none.
    """
    if mode == "new" and holds_run(out):
        raise InvalidParameterError(
            f"{str(out)!r} already holds a training run; pass --resume to train it further or "
            f"--overwrite to replace it, or choose another --out")
    if mode == "resume" and not ((out / CONFIG_NAME).is_file() and (out / "final_model.zip").is_file()
                                 and (out / NORMALIZE_NAME).is_file()):
        raise InvalidParameterError(
            f"--resume needs a run in {str(out)!r} ({CONFIG_NAME}, final_model.zip and "
            f"{NORMALIZE_NAME}); there is none")
    if mode == "overwrite" and out.exists():
        for name in (*RUN_FILES, "best_model.zip", "evaluations.npz", "heldout.json"):
            (out / name).unlink(missing_ok=True)
        shutil.rmtree(out / "tb", ignore_errors=True)
        shutil.rmtree(out / CHECKPOINTS, ignore_errors=True)


def select_checkpoint(evaluations: Path, rule: str) -> dict[str, Any]:
    """The evaluation whose policy becomes model.zip under ``rule`` (see :data:`SELECTION_RULES`).

    Returns:
        ``rule``, ``timesteps`` (the checkpoint's name), its evaluation ``success`` and ``reward``.
    """
    if rule not in SELECTION_RULES:
        raise InvalidParameterError(f"selection must be one of {', '.join(SELECTION_RULES)}, "
                                    f"got {rule!r}")
    with np.load(evaluations) as e:
        steps = e["timesteps"]
        reward = e["results"].mean(axis=1)
        success = e["successes"].mean(axis=1)
    keys = [(success[i], reward[i]) if rule == "success" else (reward[i],) for i in range(len(steps))]
    best = max(range(len(steps)), key=lambda i: keys[i])  # the first of equals: the earliest
    return {"rule": rule, "timesteps": int(steps[best]), "success": float(success[best]),
            "reward": float(reward[best])}


def _save_evaluated(folder: Path) -> Any:
    """SB3's callback after each evaluation: keep the evaluated policy as ``folder/<step>.zip``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class SaveEvaluated(BaseCallback):
        def _on_step(self) -> bool:
            folder.mkdir(parents=True, exist_ok=True)
            self.model.save(folder / f"{self.num_timesteps}.zip")
            return True

    return SaveEvaluated()


def train_one(config: dict[str, Any], out: Path, progress_bar: bool,
              resume: bool = False) -> dict[str, Any]:
    """Train one operator as configured; save it with its config; return the held-out result.

    With ``resume`` the run in ``out`` goes on from its last policy and normaliser for
    ``config["steps"]`` more steps.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    # the networks are small and the envs are the cost: more torch threads only contend for the cores
    torch.set_num_threads(1)
    out.mkdir(parents=True, exist_ok=True)
    (out / CONFIG_NAME).write_text(json.dumps(config, indent=1) + "\n", encoding="utf-8")
    n = config["n_envs"]
    if config.get("vector_envs", 0):
        venv = make_vector(config)
        n = venv.num_envs
    else:
        factories = [make_env(config, r) for r in range(n)]
        venv = SubprocVecEnv(factories) if n > 1 else DummyVecEnv(factories)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=config["gamma"])
    eval_config = {**config, "seed": config["seed"] + 99_999}
    if config.get("vector_envs", 0):  # the same wrappers as training's, or SB3 cannot sync them
        eval_inner = make_vector({**eval_config, "vector_envs": min(4, config["vector_envs"])})
    else:
        eval_inner = DummyVecEnv([make_env(eval_config, 0)])
    eval_env = VecNormalize(eval_inner, norm_obs=True, norm_reward=False, training=False)
    # evaluated policies are kept only where the normaliser is frozen (after a warm start):
    # otherwise a checkpoint would sit beside statistics it was not trained with
    frozen = config["warm_start_steps"] > 0 and config["algorithm"] == "ppo"
    checkpoints = out / CHECKPOINTS
    callback = EvalCallback(eval_env, n_eval_episodes=config["eval_episodes"],
                            eval_freq=max(config["eval_freq"] // n, 1), log_path=str(out),
                            callback_after_eval=_save_evaluated(checkpoints) if frozen else None,
                            deterministic=True, verbose=0)
    algo = {"ppo": PPO, "sac": SAC}[config["algorithm"]]
    kwargs: dict[str, Any] = {"gamma": config["gamma"], "seed": config["seed"], "verbose": 0,
                              "tensorboard_log": str(out / "tb"), "device": "cpu"}
    kwargs["learning_rate"] = config["learning_rate"]
    if config["algorithm"] == "ppo":
        kwargs.update(n_steps=config["n_steps"], batch_size=config["batch_size"],
                      use_sde=config["use_sde"])
    policy_kwargs: dict[str, Any] = {}
    if config["algorithm"] == "ppo":
        # a linear policy on the normalised observation: the person's feedback and feed-forward
        # gains; the value function keeps a hidden layer
        policy_kwargs["net_arch"] = {"pi": config["policy_arch"], "vf": config["value_arch"]}
    elif config["value_arch"]:
        policy_kwargs["net_arch"] = config["value_arch"]
    if config["algorithm"] == "ppo":
        # start exploring with forces of about a third of the cap, not the whole range: a person
        # who pushes at random with 80 N never stays near the path long enough to learn from it
        policy_kwargs["log_std_init"] = config["log_std_init"]
    kwargs["policy_kwargs"] = policy_kwargs
    start = time.perf_counter()
    warm: dict[str, float] = {}
    if resume:
        restore_normalizer(venv, out / NORMALIZE_NAME)
        venv.training = not frozen
        model = load_model(out / "final_model.zip", config, env=venv)
        model.tensorboard_log = str(out / "tb")
    else:
        model = algo("MlpPolicy", venv, **kwargs)
        if config["warm_start_steps"] > 0 and config["algorithm"] == "ppo":
            warm = warm_start(model, venv, config)
            model.save(out / "warm_start.zip")  # the policy before any PPO update
            # the clone's gains are gains on the normalised observation: freeze the normaliser
            # from here on, or PPO's own exploration would rescale it and the policy with it
            venv.training = False
    model.learn(total_timesteps=config["steps"], callback=callback, progress_bar=progress_bar,
                reset_num_timesteps=not resume)
    wall = time.perf_counter() - start
    model.save(out / "final_model.zip")
    # model.zip, what PolicyOperator loads: with a frozen normaliser, the evaluated policy the
    # run's selection rule picks from SB3's evaluations (on their own seeds, not the held-out
    # ones); else the final policy
    evaluations = out / "evaluations.npz"  # none when no evaluation fell within the steps
    selected = select_checkpoint(evaluations, config.get("selection", "reward")) \
        if frozen and evaluations.is_file() else None
    if selected and not (checkpoints / f"{selected['timesteps']}.zip").is_file():
        selected = None  # an evaluation of a run from before checkpoints were kept
    source = checkpoints / f"{selected['timesteps']}.zip" if selected else out / "final_model.zip"
    shutil.copyfile(source, out / "model.zip")
    save_normalizer(venv, out / NORMALIZE_NAME)
    venv.close()
    eval_env.close()
    result = carry_over(out / "model.zip", config)
    result.update(train_steps=config["steps"], train_wall_s=wall, warm_start=warm,
                  selected=selected or {"rule": "final", "timesteps": int(model.num_timesteps)})
    if (out / "warm_start.zip").is_file():
        # the same seeds for the policy before any PPO update: what PPO added, or took away
        result["before_ppo"] = carry_over(out / "warm_start.zip", config)
    (out / "heldout.json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    return result


def main(argv: list[str] | None = None) -> None:
    """Parse arguments, train, report."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/operator"), help="run folder")
    parser.add_argument("--env", default="mm_phri_env/PlanarMM-v0", help="environment id")
    parser.add_argument("--task", default=None,
                        help="task name (default: mix, random reaches and random paths)")
    parser.add_argument("--resolver", default="pg-exp1", help="resolver preset")
    parser.add_argument("--resolvers", default=None,
                        help="comma-separated presets: train one operator per resolver")
    parser.add_argument("--algo", default="ppo", choices=ALGORITHMS)
    parser.add_argument("--steps", type=int, default=None,
                        help="PPO steps (decisions) after the warm start")
    parser.add_argument("--n-envs", type=int, default=2, help="parallel envs (processes)")
    parser.add_argument("--vector-envs", type=int, default=None,
                        help="train on the native vector env with this many people in one process "
                             "(0: --n-envs single envs)")
    parser.add_argument("--warm-start", default="clone", choices=("clone", "none"),
                        help="clone the spring-damper demonstrator before PPO, or learn from scratch "
                             "(each sets the defaults of the flags below it leaves unset: RECIPES)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seeds", default=None,
                        help="comma-separated training seeds: one run per seed (and resolver), "
                             "in seed<k> sub-folders")
    parser.add_argument("--effort-weight", type=float, default=0.1)
    parser.add_argument("--tracking-weight", type=float, default=None)
    parser.add_argument("--lost-penalty", type=float, default=None)
    parser.add_argument("--on-path-reward", type=float, default=None,
                        help="reward per second on the path (falls to 0 at --on-path-radius)")
    parser.add_argument("--on-path-radius", type=float, default=None, help="[m]")
    parser.add_argument("--shaping-weight", type=float, default=None,
                        help="potential-based shaping on the position error [1/m]")
    parser.add_argument("--max-episode-steps", type=int, default=None,
                        help="control steps a training episode may last (held-out evaluations "
                             "run to the task's own time limit)")
    parser.add_argument("--action-hold", type=int, default=5,
                        help="control steps each decision is held for (5: 20 decisions a second)")
    parser.add_argument("--observe-resolver-state", action="store_true",
                        help="let the person see the resolver's manipulability and weight γ (the "
                             "env observation's last two entries; by default hidden, as from a "
                             "real person: a policy that sees them learns one resolver's statistics)")
    parser.add_argument("--learning-rate", type=float, default=None)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--n-steps", type=int, default=None, help="PPO rollout length per env")
    parser.add_argument("--batch-size", type=int, default=None, help="PPO minibatch size")
    parser.add_argument("--log-std-init", type=float, default=None,
                        help="PPO's initial log standard deviation of the action")
    parser.add_argument("--warm-start-steps", type=int, default=None,
                        help="decisions of the spring-damper demonstrator cloned before PPO (0: none)")
    parser.add_argument("--sde", action="store_true",
                        help="PPO with state-dependent exploration (smooth exploratory pushes)")
    parser.add_argument("--eval-freq", type=int, default=None, help="decisions between evaluations")
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--select", default="success", choices=SELECTION_RULES,
                        help="which evaluated policy becomes model.zip (with a warm start): the "
                             "highest evaluation success, then reward; or the highest reward")
    parser.add_argument("--heldout-episodes", type=int, default=100)
    parser.add_argument("--heldout-max-steps", type=int, default=None,
                        help="cap the held-out episodes at this many control steps (default: "
                             "each task's own time limit)")
    parser.add_argument("--carry-over", default=None,
                        help="comma-separated tasks the run is also evaluated on, or 'none' "
                             "(default: random-reach, random-path and paper-rectangle on the planar "
                             "robot; random-reach-3d, random-path and edge-and-back on the UR10e)")
    parser.add_argument("--person", default=None,
                        help="a population JSON file (agents.save_population) whose first user is the "
                             "person's limb; default: HumanModel() defaults")
    parser.add_argument("--env-kwargs", default="{}",
                        help='JSON keyword arguments of the env, e.g. \'{"base_model": "ideal"}\'')
    parser.add_argument("--no-progress-bar", action="store_true")
    again = parser.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="train the run in --out --steps further (its own saved configuration)")
    again.add_argument("--overwrite", action="store_true", help="replace the run in --out")
    args = parser.parse_args(argv)
    for name, (clone, scratch) in RECIPES.items():
        if getattr(args, name) is None:
            value = clone if args.warm_start == "clone" else scratch
            setattr(args, name, value)
    mode = "resume" if args.resume else "overwrite" if args.overwrite else "new"
    resolvers = args.resolvers.split(",") if args.resolvers else [args.resolver]
    for r in resolvers:
        if r not in resolver_names():
            raise InvalidParameterError(f"unknown resolver {r!r}; valid: {', '.join(resolver_names())}")
    if args.steps < 1 or args.n_envs < 1:
        raise InvalidParameterError("--steps and --n-envs must be >= 1")
    if args.vector_envs < 0:
        raise InvalidParameterError(f"--vector-envs must be >= 0, got {args.vector_envs}")
    human = load_population(args.person)[0] if args.person else HumanModel()
    try:
        env_kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as err:
        raise InvalidParameterError(f"--env-kwargs is not JSON: {err}") from err
    if not isinstance(env_kwargs, dict):
        raise InvalidParameterError(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    carry_tasks = carry_over_tasks(args.carry_over, args.env)
    seeds = parse_seeds(args.seeds) if args.seeds is not None else [args.seed]
    # one folder per resolver and training seed: out/<resolver>/seed<k>, each level only where
    # there are several
    outs = {(r, k): args.out / (r if len(resolvers) > 1 else "") / (f"seed{k}" if len(seeds) > 1 else "")
            for r in resolvers for k in seeds}
    for out in outs.values():  # every folder is checked before any training starts
        prepare_folder(out, mode)
    results = {}
    for (resolver, seed), out in outs.items():
        label = resolver if len(seeds) == 1 else f"{resolver} seed {seed}"
        if mode == "resume":
            config = json.loads((out / CONFIG_NAME).read_text(encoding="utf-8"))
            config["trained_steps"] = int(config.get("trained_steps", config["steps"])) + args.steps
            config["steps"] = args.steps
            results[label] = train_one(config, out, not args.no_progress_bar, resume=True)
            _report(label, results[label], out)
            continue
        config = {
            "algorithm": args.algo, "env_id": args.env, "task": args.task, "resolver": resolver,
            "env_kwargs": env_kwargs, "human": human.to_dict(),
            "acting_features": acting_features(human), "steps": args.steps,
            "n_envs": args.n_envs, "seed": seed, "gamma": args.gamma, "n_steps": args.n_steps,
            "batch_size": args.batch_size, "policy_arch": [], "value_arch": [128, 128],
            "log_std_init": args.log_std_init,
            "learning_rate": args.learning_rate, "use_sde": bool(args.sde),
            "warm_start_steps": args.warm_start_steps if args.warm_start == "clone" else 0,
            "warm_start_epochs": 20, "vector_envs": args.vector_envs,
            "effort_weight": args.effort_weight, "tracking_weight": args.tracking_weight,
            "lost_penalty": args.lost_penalty, "max_episode_steps": args.max_episode_steps,
            "on_path_reward": args.on_path_reward, "on_path_radius": args.on_path_radius,
            "shaping_weight": args.shaping_weight,
            "action_hold": args.action_hold,
            "observe_resolver_state": bool(args.observe_resolver_state),
            "observation_version": OBSERVATION_VERSION,
            "eval_freq": args.eval_freq, "eval_episodes": args.eval_episodes,
            "selection": args.select,
            "heldout_episodes": args.heldout_episodes, "heldout_max_steps": args.heldout_max_steps,
            "carry_over": carry_tasks, "package_version": mm_phri_env.__version__,
        }
        config["trained_steps"] = args.steps
        results[label] = train_one(config, out, not args.no_progress_bar)
        _report(label, results[label], out)


def _report(resolver: str, r: dict[str, Any], out: Path) -> None:
    tasks = ", ".join(f"{t} {v['successes']}/{v['episodes']}" for t, v in r["tasks"].items())
    print(f"{resolver}: held-out success {tasks} after {r['train_steps']:,} steps in "
          f"{r['train_wall_s'] / 60:.1f} min -> {out}")


if __name__ == "__main__":
    main()
