"""The envs under RL libraries other than stable-baselines3: torchrl and skrl (dev extras).

These stack each step's ``info`` into tensors, so they check what the envs promise: numeric info
values with one key set, Gymnasium's autoreset modes on the native vector env, and the vector
entry point's batch.
"""

import gymnasium as gym
import numpy as np
import pytest
import torch

import mm_phri_env  # noqa: F401

torchrl_envs = pytest.importorskip("torchrl.envs")
skrl_wrappers = pytest.importorskip("skrl.envs.wrappers.torch")

PLANAR, UR10E = "mm_phri_env/PlanarMM-v0", "mm_phri_env/MobileUR10e-v0"


@pytest.mark.parametrize("env_id", [PLANAR, UR10E])
def test_torchrl_gymenv_with_num_envs_rolls_out_the_batch_through_resets(env_id):
    # the workers are fresh processes: "module:id" makes each import the package that registers it
    env = torchrl_envs.GymEnv(f"mm_phri_env:{env_id}", num_envs=4, max_episode_steps=15)
    td = env.rollout(40, break_when_any_done=False)  # each row ends and restarts twice
    assert td.batch_size == torch.Size([4, 40])
    for key in ("observation", "reward", "manipulability", "reward_progress", "is_success"):
        assert ("next", key) in td.keys(True), key
    assert td["next", "truncated"].sum() == 4 * 2
    assert torch.isfinite(td["next", "observation"]).all()
    env.close()


@pytest.mark.parametrize(("env_id", "mode"), [(PLANAR, "same_step"), (UR10E, "disabled"),
                                             (UR10E, "same_step")])
def test_torchrl_gymwrapper_on_the_native_vector_env_runs_through_its_resets(env_id, mode):
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point",
                       max_episode_steps=20, autoreset_mode=mode)
    env = torchrl_envs.GymWrapper(vec)
    td = env.rollout(70, break_when_any_done=False)  # each row ends and is reset three times
    assert td.batch_size == torch.Size([3, 70])
    assert int(td["next", "truncated"].sum()) == 9
    # after each reset a row starts again at step 1
    assert torch.isfinite(td["next", "observation"]).all()
    env.close()


@pytest.mark.parametrize("make", [
    lambda: gym.make(PLANAR, max_episode_steps=30),
    lambda: gym.make_vec(UR10E, 3, vectorization_mode="vector_entry_point", max_episode_steps=30),
])
def test_skrl_wraps_the_single_and_the_native_vector_env(make):
    env = skrl_wrappers.wrap_env(make())
    obs, _ = env.reset()
    n = env.num_envs
    assert obs.shape == (n, env.observation_space.shape[-1])
    ended = 0
    for _ in range(30):
        obs, reward, term, trunc, _ = env.step(torch.full((n, env.action_space.shape[-1]), 0.1))
        assert reward.shape == (n, 1) and torch.isfinite(obs).all()
        ended += int((term | trunc).sum())
    assert ended >= n  # every row reached its step limit
    env.close()


def test_a_recorded_video_of_a_whole_episode_shows_the_trace(tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(
        gym.make(PLANAR, render_mode="rgb_array", width=160, height=120, max_episode_steps=60),
        str(tmp_path), episode_trigger=lambda e: True)
    env.reset(seed=0)
    frames = []
    while True:
        *_, term, trunc, _ = env.step(np.array([0.6, 0.2, 0.0]))
        frames.append(env.unwrapped.render())
        if term or trunc:
            break
    env.close()
    assert list(tmp_path.glob("*.mp4"))
    # the trace (orange: red high, blue low) grows over the episode
    orange = [int(np.count_nonzero((f[..., 0] > 200) & (f[..., 2] < 80))) for f in frames]
    assert orange[-1] > orange[0] and orange[-1] > 20


def test_a_short_torchrl_ppo_run_goes_and_learns_something():
    """torchrl's PPO pieces on the native vector env: collect through resets, update the actor."""
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.collectors import Collector
    from torchrl.envs import DoubleToFloat, TransformedEnv
    from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE

    torch.manual_seed(0)
    vec = gym.make_vec(PLANAR, 4, vectorization_mode="vector_entry_point", max_episode_steps=50,
                       autoreset_mode="same_step")
    env = TransformedEnv(torchrl_envs.GymWrapper(vec), DoubleToFloat())
    n_obs, n_act = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    # torchrl's own key names ("loc", "scale") beside every info key: none collide
    net = nn.Sequential(nn.Linear(n_obs, 32), nn.Tanh(), nn.Linear(32, 2 * n_act),
                        NormalParamExtractor())
    actor = ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        spec=env.action_spec, in_keys=["loc", "scale"], distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0}, return_log_prob=True)
    critic = ValueOperator(nn.Sequential(nn.Linear(n_obs, 32), nn.Tanh(), nn.Linear(32, 1)),
                           in_keys=["observation"])
    loss, advantage = ClipPPOLoss(actor, critic), GAE(gamma=0.99, lmbda=0.95, value_network=critic)
    opt = torch.optim.Adam(loss.parameters(), 3e-4)
    before = [p.detach().clone() for p in actor.parameters()]
    ends = 0
    collector = Collector(env, actor, frames_per_batch=128, total_frames=384)
    for batch in collector:
        ends += int(batch["next", "done"].sum())
        with torch.no_grad():
            advantage(batch)
        out = loss(batch.reshape(-1))
        total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
        assert torch.isfinite(total)
        opt.zero_grad()
        total.backward()
        opt.step()
    collector.shutdown()
    assert ends >= 4  # every row reached its step limit and was reset
    assert any(not torch.equal(a, b) for a, b in zip(before, actor.parameters(), strict=True))


def test_a_short_skrl_ppo_run_goes_and_learns_something():
    from skrl.agents.torch.ppo import PPO, PPO_CFG
    from skrl.memories.torch import RandomMemory
    from skrl.models.torch import DeterministicMixin, GaussianMixin, Model
    from skrl.trainers.torch import SequentialTrainer
    from torch import nn

    class Policy(GaussianMixin, Model):
        def __init__(self, obs, act, device):
            Model.__init__(self, observation_space=obs, action_space=act, device=device)
            GaussianMixin.__init__(self, clip_actions=True)
            self.net = nn.Sequential(nn.Linear(obs.shape[0], 32), nn.Tanh(),
                                     nn.Linear(32, act.shape[0]))
            self.log_std = nn.Parameter(torch.full((act.shape[0],), -1.0))

        def compute(self, inputs, role=""):
            return self.net(inputs["observations"]), {"log_std": self.log_std}

    class Value(DeterministicMixin, Model):
        def __init__(self, obs, act, device):
            Model.__init__(self, observation_space=obs, action_space=act, device=device)
            DeterministicMixin.__init__(self)
            self.net = nn.Sequential(nn.Linear(obs.shape[0], 32), nn.Tanh(), nn.Linear(32, 1))

        def compute(self, inputs, role=""):
            return self.net(inputs["observations"]), {}

    torch.manual_seed(0)
    env = skrl_wrappers.wrap_env(gym.make_vec(UR10E, 4, vectorization_mode="vector_entry_point",
                                              max_episode_steps=40))
    obs, act = env.observation_space, env.action_space
    models = {"policy": Policy(obs, act, env.device), "value": Value(obs, act, env.device)}
    cfg = PPO_CFG(rollouts=32, learning_epochs=2, mini_batches=2)
    cfg.experiment.write_interval = 0
    cfg.experiment.checkpoint_interval = 0
    agent = PPO(models=models, memory=RandomMemory(memory_size=32, num_envs=env.num_envs,
                                                   device=env.device),
                observation_space=obs, action_space=act, device=env.device, cfg=cfg)
    before = [p.detach().clone() for p in models["policy"].parameters()]
    SequentialTrainer(cfg={"timesteps": 96, "headless": True, "disable_progressbar": True,
                           "close_environment_at_exit": False}, env=env, agents=agent).train()
    env.close()  # here, while the test's output is open (skrl logs the close)
    after = list(models["policy"].parameters())
    assert all(torch.isfinite(p).all() for p in after)
    assert any(not torch.equal(a, b) for a, b in zip(before, after, strict=True))
