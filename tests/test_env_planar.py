import inspect
import pickle
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401  (registers the ids)
from agents import TrajectoryOperator
from mm_phri_env.envs import episode_info
from mm_phri_env.envs.planar import PlanarMMEnv
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    MMPhriError,
    NonFiniteInputError,
    UnknownNameError,
)
from mm_phri_env.rewards import components

ENV_ID = "mm_phri_env/PlanarMM-v0"
INFO_KEYS = {"manipulability", "gamma", "qdot", "ee_pose", "reward_progress", "reward_effort", "is_success"}


@pytest.mark.parametrize("sim_dt", [0.002, 0.005])
@pytest.mark.parametrize("task", ["paper-rectangle", "random-reach"])
def test_gymnasium_check_env_passes_without_warnings(sim_dt, task):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, sim_dt=sim_dt, task=task)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert not [str(w.message) for w in caught]
    assert env.unwrapped.frame_skip == round(0.01 / sim_dt)


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(ENV_ID)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, warn=True)
    assert not [str(w.message) for w in caught]


def _episode(seed, steps=200, task="random-reach", **kw):
    env = gym.make(ENV_ID, task=task, sensor_noise=1.0,
                   base_model={"kind": "lagged", "slip_std": 0.05}, **kw)
    obs, info = env.reset(seed=seed)
    info = episode_info(env, info)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        out.append(np.r_[obs, r])
        if term or trunc:
            break
    return np.concatenate(out)


def test_same_seed_same_episode():
    a, b, c = _episode(3), _episode(3), _episode(4)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_reward_terms_are_what_they_say():
    env = gym.make(ENV_ID, task="random-reach")
    env.reset(seed=2)
    a = np.array([0.5, -2.0, 0.25], dtype=np.float32)  # the effort uses the clipped action
    obs, r, term, trunc, info = env.step(a)
    c = components(info)
    dt = 0.01
    assert c["platform"] == pytest.approx(-1.0 * np.linalg.norm(info["qdot"][:2]) * dt)
    assert c["effort"] == pytest.approx(-0.01 * (0.25 + 1.0 + 0.0625) * dt)
    m_scale = env.unwrapped.robot.manipulability_scale
    assert c["manipulability"] == pytest.approx(0.1 * min(info["manipulability"] / m_scale, 1) * dt)
    assert c["completion"] == 0.0
    weighted = gym.make(ENV_ID, task="random-reach", reward_weights={"effort": 1.0, "platform": 0})
    weighted.reset(seed=2)
    _, _, _, _, info2 = weighted.step(a)
    assert info2["reward_effort"] == pytest.approx(100 * c["effort"])
    assert info2["reward_platform"] == 0.0


def test_completion_is_paid_once_on_success():
    env = gym.make(ENV_ID, base_model="ideal")
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    op = TrajectoryOperator()
    op.reset(info)
    total_progress = 0.0
    while True:
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        total_progress += info["reward_progress"]
        if term or trunc:
            break
    assert info["is_success"]
    assert info["reward_completion"] == 10.0
    assert total_progress == pytest.approx(10.0)  # the whole task is worth the progress weight


def test_reward_is_the_sum_of_components_and_info_keys():
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    assert INFO_KEYS <= info.keys()
    assert {"reference", "admittance", "wrench_scale", "control_dt"} <= info.keys()
    op = TrajectoryOperator()
    op.reset(info)
    for _ in range(300):
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        assert INFO_KEYS <= info.keys()
        comps = components(info)
        assert set(comps) == {"progress", "completion", "platform", "manipulability", "effort"}
        assert r == pytest.approx(sum(comps.values()), abs=1e-12)
        assert obs.shape == (26,) and obs.dtype == np.float32
    assert info["progress"] > 0


def test_bad_actions():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.raises(NonFiniteInputError, match="NaN or inf"):
        env.step(np.array([np.nan, 0, 0], dtype=np.float32))
    with pytest.raises(NonFiniteInputError):
        env.step(np.array([0, np.inf, 0], dtype=np.float32))
    with pytest.raises(InvalidShapeError, match=r"\(3,\)"):
        env.step(np.zeros(2, dtype=np.float32))


def test_out_of_range_actions_are_clipped():
    results = []
    for a in ([1.0, -1.0, 1.0], [7.0, -3.0, 2.5]):
        env = gym.make(ENV_ID)
        env.reset(seed=0)
        for _ in range(20):
            obs, *_ , info = env.step(np.array(a, dtype=np.float32))
        results.append((obs, info["wrench"]))
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_allclose(results[1][1], [150.0, -150.0, 20.0])


@pytest.mark.slow
def test_ten_thousand_random_steps_are_finite_and_warning_free():
    env = gym.make(ENV_ID, task="random-reach", max_episode_steps=3000)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    resets = 0
    for _ in range(10_000):
        obs, r, term, trunc, info = env.step(rng.uniform(-1.2, 1.2, 3).astype(np.float32))
        assert np.isfinite(obs).all() and np.isfinite(r)
        assert np.isfinite(info["qdot"]).all()
        assert env.unwrapped.plant.warnings_count == 0
        if term or trunc:
            env.reset()
            resets += 1
    assert resets >= 1


@pytest.mark.parametrize("task", ["paper-rectangle", "random-reach"])
def test_start_at_the_singular_zero_configuration(task):
    env = gym.make(ENV_ID, start="zero", task=task)
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    assert info["manipulability"] < 1e-9
    np.testing.assert_allclose(info["q"], 0, atol=1e-12)
    ref = info["reference"]
    # the intended path starts where the end effector is, with an approach segment (index -1)
    np.testing.assert_allclose(ref["pose"][0, :2], [0.0, 3.0], atol=1e-9)
    assert ref["segment"][0] == -1 and ref["segment"][-1] >= 0
    op = TrajectoryOperator()
    op.reset(info)
    for k in range(600):
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        assert np.isfinite(obs).all() and np.isfinite(r)
        assert not info["unrecoverable"], (k, info["tracking_error"])
        if term:
            break
    assert info["manipulability"] > 0.1  # it left the singular configuration


def test_pickle_and_subproc_vec_env():
    env = gym.make(ENV_ID, task="random-reach")
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    o1, _ = clone.reset(seed=5)
    o2, _ = env.unwrapped.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "module:id" makes each worker import the package (and so register the id) itself
    vec = SubprocVecEnv([lambda: gym.make(f"mm_phri_env:{ENV_ID}", task="random-reach")
                         for _ in range(2)])
    try:
        vec.seed(0)
        obs = vec.reset()
        assert obs.shape == (2, 26)
        for _ in range(5):
            obs, rew, done, infos = vec.step(np.zeros((2, 3), dtype=np.float32))
        assert np.isfinite(obs).all() and len(infos) == 2
    finally:
        vec.close()


def test_headless_rendering_returns_a_nonblank_frame():
    env = gym.make(ENV_ID, render_mode="rgb_array", width=320, height=240)
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.array([0.5, 0.0, 0.0], dtype=np.float32))
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 10
    env.close()


def test_trajectory_operator_follows_the_paper_path():
    env = gym.make(ENV_ID, base_model="ideal")
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    op = TrajectoryOperator()
    op.reset(info)
    errs = []
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        errs.append(info["tracking_error"])
        done = term or trunc
    assert info["is_success"] and not info["unrecoverable"]
    assert max(errs) < 0.02


def test_documented_defaults_match_the_signature():
    doc = PlanarMMEnv.__doc__
    table = re.findall(r"^\s*\| (\w+) \| ``(.+?)`` \|", doc, flags=re.M)
    sig = inspect.signature(PlanarMMEnv.__init__).parameters
    assert {name for name, _ in table} == set(sig) - {"self"}
    for name, text in table:
        assert eval(text) == sig[name].default, name


def test_the_env_truncates_at_its_task_time_limit_in_seconds():
    assert gym.make(ENV_ID).spec.max_episode_steps is None  # no TimeLimit wrapper
    for dt in (0.01, 0.004):
        env = gym.make(ENV_ID, task="random-reach", control_dt=dt, sim_dt=0.002)
        _, info = env.reset(seed=0)
        info = episode_info(env, info)
        limit = info["time_limit"]
        assert 30.0 < limit < 1000.0
        assert env.unwrapped.time_limit_steps == pytest.approx(limit / dt, abs=1)
        env.unwrapped.time_limit_steps = 5  # cut short to see the truncation
        for _ in range(5):
            *_, term, trunc, _ = env.step(np.zeros(3, dtype=np.float32))
        assert trunc and not term


def test_render_fps_follows_the_control_rate_and_large_frames_work():
    env = gym.make(ENV_ID, control_dt=0.02, render_mode="rgb_array", width=1600, height=900)
    assert env.unwrapped.metadata["render_fps"] == 50
    env.reset(seed=0)
    assert env.render().shape == (900, 1600, 3)
    env.close()


def test_human_render_without_a_display_raises(monkeypatch):
    import sys

    monkeypatch.setattr(sys, "platform", "linux")  # the check is Linux's; run it everywhere
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = PlanarMMEnv(render_mode="human")
    with pytest.raises(MMPhriError, match="needs a display"):
        env.reset(seed=0)


def test_instances_as_arguments():
    from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
    from mm_phri_env.redundancy import make_resolver
    from mm_phri_env.sim import LaggedBase
    from mm_phri_env.tasks import RandomReachTask

    env = gym.make(ENV_ID, resolver=make_resolver("mpp", planar_2p3r()), task=RandomReachTask())
    env.reset(seed=0)
    env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(InvalidParameterError, match="resolver was built for"):
        gym.make(ENV_ID, resolver=make_resolver("pg-exp1", mobile_ur10e()))
    with pytest.raises(InvalidParameterError, match="task_kwargs"):
        gym.make(ENV_ID, task=RandomReachTask(), task_kwargs={"max_radius": 0.1})
    base = LaggedBase(0.2)
    e1, e2 = PlanarMMEnv(base_model=base), PlanarMMEnv(base_model=base)
    assert e1.plant.base_model is not e2.plant.base_model  # no shared lag state
    adm = gym.make(ENV_ID, admittance={"mass": [10, 10, 1], "damping": [60, 60, 8]})
    np.testing.assert_allclose(adm.unwrapped.admittance_params.mass, [10, 10, 1])


def test_bad_configuration_errors():
    with pytest.raises(UnknownNameError, match="pg-exp1"):
        gym.make(ENV_ID, resolver="pg-exp7")
    with pytest.raises(UnknownNameError, match="paper-rectangle"):
        gym.make(ENV_ID, task="maze")
    with pytest.raises(InvalidParameterError, match="multiple"):
        gym.make(ENV_ID, control_dt=0.0105)
    with pytest.raises(UnknownNameError, match="rgb_array"):
        PlanarMMEnv(render_mode="video")  # (gym.make would warn about the mode first)
    with pytest.raises(InvalidParameterError, match="reward weight"):
        gym.make(ENV_ID, reward_weights={"speed": 1.0})
    with pytest.raises(InvalidParameterError, match="wrench_scale"):
        gym.make(ENV_ID, wrench_scale=(1.0, -1.0, 1.0))
    with pytest.raises(InvalidParameterError, match="wrench_scale"):
        gym.make(ENV_ID, wrench_scale=(np.inf, 1.0, 1.0))
    with pytest.raises(InvalidParameterError, match="joint limits"):
        gym.make(ENV_ID, start=[0, 0, 10.0, 0, 0])
    with pytest.raises(UnknownNameError, match="top"):
        gym.make(ENV_ID, camera="nope")
    with pytest.raises(InvalidParameterError, match="tolerance"):
        gym.make(ENV_ID, task_kwargs={"tolerance": -1})
    with pytest.raises(InvalidParameterError, match="admittance"):
        gym.make(ENV_ID, admittance=[20, 20, 1])
    with pytest.raises(InvalidParameterError, match="mass"):
        gym.make(ENV_ID, admittance={"mass": [0, 1, 1], "damping": [1, 1, 1]})
