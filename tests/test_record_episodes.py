"""record_episodes: N episodes as the rows of one vector env, each bit for bit record_episode's."""

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401  (registers the envs)
from agents import ScriptedOperator, sample_population
from mm_phri_env.episode_log import record_episode, record_episodes
from mm_phri_env.exceptions import InvalidParameterError, InvalidTypeError


@pytest.mark.parametrize(("env_id", "task", "limit"), [
    ("mm_phri_env/PlanarMM-v0", "random-reach", 1500),
    ("mm_phri_env/MobileUR10e-v0", "random-reach-3d", 3000),
])
def test_rows_of_a_vector_env_log_the_single_envs_episodes_bit_for_bit(env_id, task, limit):
    people = sample_population(2, 3, "expert") + sample_population(2, 3, "impaired")
    seeds = [4, 0, 4, 9]
    vec = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point", task=task,
                       resolver="pg-exp1", max_episode_steps=limit)
    logs = record_episodes(vec, ScriptedOperator(people), seeds, [{"row": i} for i in range(4)])
    assert len({lg.n_steps for lg in logs}) > 1  # rows that end apart: the finished ones stand still
    for i, (person, seed, log) in enumerate(zip(people, seeds, logs, strict=True)):
        env = gym.make(env_id, task=task, resolver="pg-exp1", max_episode_steps=limit)
        ref = record_episode(env, ScriptedOperator(person), seed, meta={"row": i})
        assert log.meta == ref.meta
        for name in ref.arrays:
            np.testing.assert_array_equal(log.arrays[name], ref.arrays[name], err_msg=name)
        assert log.reward_components.keys() == ref.reward_components.keys()
        for name in ref.reward_components:
            np.testing.assert_array_equal(log.reward_components[name], ref.reward_components[name])
    # a cut at max_steps is the single recorder's cut too
    cut = record_episodes(vec, ScriptedOperator(people), seeds, max_steps=50)
    env = gym.make(env_id, task=task, resolver="pg-exp1", max_episode_steps=limit)
    ref = record_episode(env, ScriptedOperator(people[1]), seeds[1], max_steps=50)
    assert cut[1].meta == ref.meta and cut[1].n_steps == 50
    np.testing.assert_array_equal(cut[1].q, ref.q)


def test_record_episodes_refuses_what_is_not_one_per_row():
    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=2, vectorization_mode="vector_entry_point")
    people = ScriptedOperator(sample_population(2, 0, "novice"))
    with pytest.raises(InvalidTypeError, match="native vector env"):
        record_episodes(gym.make("mm_phri_env/PlanarMM-v0"), people, [0, 1])
    with pytest.raises(InvalidParameterError, match="list of 2 integers"):
        record_episodes(vec, people, [0])
    with pytest.raises(InvalidParameterError, match="seeds entry"):
        record_episodes(vec, people, [0, -1])
    with pytest.raises(InvalidParameterError, match="list of 2 dicts"):
        record_episodes(vec, people, [0, 1], metas=[{}])
    with pytest.raises(InvalidTypeError, match="on_done"):
        record_episodes(vec, people, [0, 1], on_done=3)
    with pytest.raises(InvalidTypeError, match="reset"):
        record_episodes(vec, object(), [0, 1])


class _Forwarding(gym.vector.VectorWrapper):
    """A wrapper that passes ``active`` on: iter_episodes then takes the env's public step."""

    def step(self, actions, active=None):
        return self.env.step(actions, active=active)


def test_the_lean_step_logs_what_the_public_step_logs():
    people = sample_population(2, 3, "expert") + sample_population(1, 3, "impaired")
    seeds = [4, 0, 9]

    def make():
        return gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=3, vectorization_mode="vector_entry_point",
                            task="random-reach", max_episode_steps=1500)

    lean = record_episodes(make(), ScriptedOperator(people), seeds)
    public = record_episodes(_Forwarding(make()), ScriptedOperator(people), seeds)
    assert len({lg.n_steps for lg in lean}) > 1  # rows that end apart
    for a, b in zip(lean, public, strict=True):
        assert a.meta == b.meta
        for name in a.arrays:
            np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
        for name in a.reward_components:
            np.testing.assert_array_equal(a.reward_components[name], b.reward_components[name])


def test_blocks_that_hold_only_the_running_rows_cut_every_log_whole(monkeypatch):
    import mm_phri_env.episode_log as episode_log

    monkeypatch.setattr(episode_log, "BLOCK", 7)  # rows end in many blocks, some mid-block
    people = sample_population(2, 3, "expert") + sample_population(2, 3, "impaired")
    seeds = [4, 0, 4, 9]
    widths = []
    zeros = np.zeros

    def spy(shape, *args, **kwargs):  # the store's blocks: (BLOCK, rows running, ...)
        if isinstance(shape, tuple) and len(shape) >= 2 and shape[0] == 7:
            widths.append(shape[1])
        return zeros(shape, *args, **kwargs)

    class Numpy:  # the recorder's own numpy, with the spy for its zeros (numpy stays as it is)
        def __getattr__(self, name):
            return spy if name == "zeros" else getattr(np, name)

    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=4, vectorization_mode="vector_entry_point",
                       task="random-reach", resolver="pg-exp1", max_episode_steps=1500)
    monkeypatch.setattr(episode_log, "np", Numpy())
    logs = record_episodes(vec, ScriptedOperator(people), seeds)
    monkeypatch.setattr(episode_log, "np", np)
    steps = sorted(lg.n_steps for lg in logs)
    assert len(set(steps)) == 4  # four rows that end apart
    assert widths[0] == 4 and widths[-1] == 1 and sorted(widths, reverse=True) == widths
    for person, seed, log in zip(people, seeds, logs, strict=True):
        env = gym.make("mm_phri_env/PlanarMM-v0", task="random-reach", resolver="pg-exp1",
                       max_episode_steps=1500)
        ref = record_episode(env, ScriptedOperator(person), seed)
        for name in ref.arrays:
            np.testing.assert_array_equal(log.arrays[name], ref.arrays[name], err_msg=name)
        for name in ref.reward_components:
            np.testing.assert_array_equal(log.reward_components[name], ref.reward_components[name])
