"""The observation's final target (version 2) and the old layout (version 1) beside it."""

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from agents import HumanLimb, HumanModel
from agents.learned import observation_version_of
from agents.limb import LimbRows, seen_columns
from mm_phri_env.envs import episode_info
from mm_phri_env.envs.base import goal_observation
from mm_phri_env.exceptions import InvalidParameterError

CASES = [("mm_phri_env/PlanarMM-v0", "random-reach", 26, 22),
         ("mm_phri_env/MobileUR10e-v0", "random-reach-3d", 44, 37)]


@pytest.mark.parametrize(("env_id", "task", "width", "old_width"), CASES)
def test_the_first_observation_shows_where_the_task_goes(env_id, task, width, old_width):
    env = gym.make(env_id, task=task)
    firsts = []
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        goal = goal_observation(env.unwrapped._planar,
                                episode_info(env, info)["reference"]["pose"][-1])
        assert obs.shape == (width,) and env.observation_space.contains(obs)
        np.testing.assert_allclose(obs[old_width:], goal, rtol=1e-6, atol=1e-6)
        firsts.append(obs)
        for _ in range(3):  # fixed for the episode
            step_obs = env.step(env.action_space.sample())[0]
            np.testing.assert_array_equal(step_obs[old_width:], obs[old_width:])
    # the moving reference starts at the end effector, so before the target the seeds' first
    # observations could agree; with it no two do
    for i in range(4):
        for j in range(i):
            assert not np.array_equal(firsts[i][old_width:], firsts[j][old_width:])


@pytest.mark.parametrize(("env_id", "task", "width", "old_width"), CASES)
def test_version_1_is_version_2_without_its_final_target(env_id, task, width, old_width):
    new, old = gym.make(env_id, task=task), gym.make(env_id, task=task, observation_version=1)
    assert old.observation_space.shape == (old_width,)
    np.testing.assert_array_equal(old.observation_space.low, new.observation_space.low[:old_width])
    a, b = new.reset(seed=7)[0], old.reset(seed=7)[0]
    np.testing.assert_array_equal(a[:old_width], b)
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.uniform(-0.3, 0.3, new.action_space.shape)
        np.testing.assert_array_equal(new.step(action)[0][:old_width], old.step(action)[0])
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", task=task,
                       observation_version=1)
    assert vec.single_observation_space.shape == (old_width,)
    assert vec.reset(seed=0)[0].shape == (2, old_width)


@pytest.mark.parametrize("bad", [0, 3, "2", 2.0, True, None])
def test_an_unknown_observation_version_is_refused_by_name(bad):
    with pytest.raises(InvalidParameterError, match="observation_version must be one of 1, 2"):
        gym.make("mm_phri_env/PlanarMM-v0", observation_version=bad)


def test_a_person_of_version_1_sees_a_version_2_env_as_its_own():
    # the columns: all but m, γ (and the target for version 1)
    np.testing.assert_array_equal(seen_columns(26, 3, False, 1, 2), np.arange(20))
    np.testing.assert_array_equal(seen_columns(26, 3, True, 1, 2), np.arange(22))
    np.testing.assert_array_equal(seen_columns(26, 3, False, 2, 2),
                                  np.r_[np.arange(20), np.arange(22, 26)])
    np.testing.assert_array_equal(seen_columns(22, 3, False, 1, 1), np.arange(20))
    with pytest.raises(InvalidParameterError, match="observation_version=2"):
        seen_columns(22, 3, False, 2, 1)
    # a limb of an old run on today's env observes exactly what it observed on the old env
    model = HumanModel()
    old = HumanLimb(gym.make("mm_phri_env/PlanarMM-v0", task="random-reach",
                             observation_version=1), model)
    now = HumanLimb(gym.make("mm_phri_env/PlanarMM-v0", task="random-reach"), model,
                    observation_version=1)
    fresh = HumanLimb(gym.make("mm_phri_env/PlanarMM-v0", task="random-reach"), model)
    assert now.observation_space == old.observation_space
    assert fresh.observation_space.shape[0] == old.observation_space.shape[0] + 4
    a, b = old.reset(seed=3)[0], now.reset(seed=3)[0]
    np.testing.assert_array_equal(a, b)
    for k in range(30):
        command = np.full(3, 0.2 * np.sin(k / 5.0), dtype=np.float32)
        np.testing.assert_array_equal(old.step(command)[0], now.step(command)[0])
    with pytest.raises(InvalidParameterError, match="version 2"):
        HumanLimb(gym.make("mm_phri_env/PlanarMM-v0", observation_version=1), model,
                  observation_version=2)
    # a run's config names its version; one that predates the key was trained on version 1
    assert observation_version_of({}) == 1 and observation_version_of({"observation_version": 2}) == 2
    assert LimbRows(model, 2, 3, 0.01, observation_version=1).observation_version == 1


def test_the_vector_limb_of_an_old_run_steps_a_version_1_and_a_version_2_env_alike():
    from agents.sb3_vec import LimbVecEnv

    seen = []
    for version in (1, 2):
        vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=2, vectorization_mode="vector_entry_point",
                           task="random-reach", observation_version=version)
        limb = LimbVecEnv(vec, HumanModel(), observation_version=1)
        limb.seed(5)
        obs = limb.reset()
        assert obs.shape == (2, 20 + 12) and limb.observation_space.shape == (32,)
        limb.step_async(np.full((2, 3), 0.2, dtype=np.float32))
        seen.append((obs, limb.step_wait()[0]))
    for a, b in zip(*seen, strict=True):
        np.testing.assert_array_equal(a, b)
