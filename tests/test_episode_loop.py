"""A scripted group's episodes as one compiled loop: the step-by-step path's logs, bit for bit."""

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401  (registers the envs)
from agents import ScriptedOperator, sample_population
from agents import _episode_kernels as EK
from agents.episodes import loop_refusal
from mm_phri_env.episode_log import iter_episodes
from mm_phri_env.exceptions import InvalidTypeError, NonFiniteInputError


def _people():
    # experts and novices re-plan and move on, the elderly rest; one person follows the
    # reference (no intention) and one has no variability
    people = sample_population(2, 3, "expert") + sample_population(2, 5, "elderly")
    people += [sample_population(1, 7, "novice")[0].without("intention"),
               sample_population(1, 8, "impaired")[0].without("variability")]
    return people


def _vec(env_id, task, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", task=task,
                        resolver="pg-exp1", **kw).unwrapped


def _run(env_id, task, compiled, max_steps=None, limit=2500):
    people = _people()
    vec = _vec(env_id, task, len(people), max_episode_steps=limit)
    op = ScriptedOperator(people, keep_learning=True)
    ends = []
    logs = list(iter_episodes(vec, op, list(range(len(people))), max_steps=max_steps,
                              on_episode=lambda i, log: ends.append(i), compiled=compiled))
    return logs, ends, op, vec


def _spy():
    """The loop's kernel, counting its returns: (their events, the kernel, the spy)."""
    events: list[int] = []
    steps = EK.scripted_steps

    def spy(*args):
        event = steps(*args)
        events.append(int(event))
        return event

    return events, steps, spy


def _same(a, b):
    assert a.meta == b.meta
    assert a.arrays.keys() == b.arrays.keys()
    for name in b.arrays:
        np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
    assert a.reward_components.keys() == b.reward_components.keys()
    for name in b.reward_components:
        np.testing.assert_array_equal(a.reward_components[name], b.reward_components[name])


@pytest.mark.parametrize(("env_id", "task"), [("mm_phri_env/PlanarMM-v0", "random-reach"),
                                              ("mm_phri_env/MobileUR10e-v0", "random-reach-3d")])
def test_the_loop_logs_the_step_by_step_episodes_bit_for_bit(env_id, task, monkeypatch):
    events, steps, spy = _spy()
    monkeypatch.setattr(EK, "scripted_steps", spy)
    fast, fast_ends, op_fast, vec_fast = _run(env_id, task, True)
    monkeypatch.setattr(EK, "scripted_steps", steps)
    slow, slow_ends, op_slow, vec_slow = _run(env_id, task, False)
    # every kind of return came up: the planner's decisions, the body's draws, a new store block
    # (episodes of more than 1,024 steps), episodes' ends
    assert {EK.EV_PLAN, EK.EV_FILL, EK.EV_BLOCK, EK.EV_END} <= set(events)
    assert len({lg.n_steps for lg in slow}) > 2 and max(lg.n_steps for lg in slow) > 1024
    assert fast_ends == slow_ends  # the rows reach the caller in the order they end
    for a, b in zip(fast, slow, strict=True):
        _same(a, b)
    # the people and the env are left as the step-by-step path leaves them
    np.testing.assert_array_equal(op_fast.last_force, op_slow.last_force)
    np.testing.assert_array_equal(op_fast.planner.replans, op_slow.planner.replans)
    fr, sr = vec_fast.row_arrays(), vec_slow.row_arrays()
    for a, b in zip(fr, sr, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_cut_at_max_steps_is_the_step_by_step_cut():
    fast, _, _, _ = _run("mm_phri_env/PlanarMM-v0", "random-reach", True, max_steps=1100)
    slow, _, _, _ = _run("mm_phri_env/PlanarMM-v0", "random-reach", False, max_steps=1100)
    assert max(lg.n_steps for lg in fast) == 1100
    for a, b in zip(fast, slow, strict=True):
        _same(a, b)


def test_groups_the_loop_cannot_run_say_why_and_step_one_call_at_a_time():
    people = sample_population(2, 3, "expert")
    op = ScriptedOperator(people)
    noisy = _vec("mm_phri_env/PlanarMM-v0", "random-reach", 2, sensor_noise=0.5)
    noisy.reset(seed=0)
    assert "one compiled pass" in loop_refusal(op, noisy)
    plain = _vec("mm_phri_env/PlanarMM-v0", "random-reach", 2)
    plain.reset(seed=0)
    assert loop_refusal(op, plain) is None
    assert "unwrapped native vector env" in loop_refusal(op, gym.make("mm_phri_env/PlanarMM-v0"))
    assert "compiled=False" in loop_refusal(ScriptedOperator(people, compiled=False), plain)
    assert "3 rows" in loop_refusal(ScriptedOperator(sample_population(3, 3, "expert")), plain)
    drawn = _vec("mm_phri_env/PlanarMM-v0", "random-reach", 2, render_mode="rgb_array")
    drawn.reset(seed=0)
    assert "renders" in loop_refusal(op, drawn)
    # a noisy group runs step by step and gives the same logs with compiled on or off
    a = list(iter_episodes(noisy, ScriptedOperator(people), [0, 1], max_steps=300))
    b = list(iter_episodes(noisy, ScriptedOperator(people), [0, 1], max_steps=300, compiled=False))
    for x, y in zip(a, b, strict=True):
        _same(x, y)
    with pytest.raises(InvalidTypeError, match="compiled"):
        iter_episodes(plain, op, [0, 1], compiled="yes")


def test_a_non_finite_push_is_refused_as_the_step_refuses_it():
    people = sample_population(2, 3, "expert")
    for compiled in (True, False):
        vec = _vec("mm_phri_env/PlanarMM-v0", "random-reach", 2)
        op = ScriptedOperator(people)
        real = op.act

        def act(obs, info, real=real, op=op):
            out = real(obs, info)
            op._K[1] = np.nan  # the second person's hand goes wrong from the next step on
            return out

        op.act = act  # the step-by-step path calls act; the loop reads the same arrays
        with pytest.raises(NonFiniteInputError, match="actions contain NaN or inf"):
            iter_episodes(vec, op, [0, 1], compiled=compiled)


def test_sixty_four_rows_or_more_solve_in_a_batch_between_two_passes(monkeypatch):
    # 66 rows: the batched solve (in Python, between the passes) until three episodes have
    # ended, then the solve inside the one pass, as the vector env's own step chooses
    people = (sample_population(20, 3, "expert") + sample_population(20, 4, "novice")
              + sample_population(26, 5, "elderly"))
    events, steps, spy = _spy()
    def run(compiled):
        vec = _vec("mm_phri_env/PlanarMM-v0", "random-reach", len(people), max_episode_steps=900)
        op = ScriptedOperator(people, keep_learning=True)
        return list(iter_episodes(vec, op, list(range(len(people))), compiled=compiled))

    monkeypatch.setattr(EK, "scripted_steps", spy)
    fast = run(True)
    monkeypatch.setattr(EK, "scripted_steps", steps)
    slow = run(False)
    solves = events.count(EK.EV_SOLVE)
    assert 0 < solves < max(lg.n_steps for lg in slow) - 1
    for a, b in zip(fast, slow, strict=True):
        _same(a, b)
