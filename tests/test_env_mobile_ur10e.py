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
from mm_phri_env.envs.mobile_ur10e import MobileUR10eEnv
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    MMPhriError,
    NonFiniteInputError,
    UnknownNameError,
)
from mm_phri_env.kinematics import mobile_ur10e
from mm_phri_env.rewards import components

ENV_ID = "mm_phri_env/MobileUR10e-v0"
INFO_KEYS = {"manipulability", "gamma", "qdot", "ee_pose", "reward_progress", "reward_effort", "is_success"}


@pytest.mark.parametrize("sim_dt", [0.002, 0.005])
@pytest.mark.parametrize("task", ["edge-and-back", "random-reach-3d"])
def test_gymnasium_check_env_passes_without_warnings(sim_dt, task):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, sim_dt=sim_dt, task=task)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert not [str(w.message) for w in caught]
    assert env.unwrapped.frame_skip == round(0.01 / sim_dt)
    assert env.observation_space.shape == (44,) and env.action_space.shape == (6,)


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(ENV_ID)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, warn=True)
    assert not [str(w.message) for w in caught]


def _episode(seed, steps=150, **kw):
    env = gym.make(ENV_ID, task="random-reach-3d", sensor_noise=1.0, sensor_cutoff_hz=20.0, **kw)
    obs, info = env.reset(seed=seed)
    info = episode_info(env, info)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 6).astype(np.float32))
        out.append(np.r_[obs, r])
        if term or trunc:
            break
    return np.concatenate(out)


def test_same_seed_same_episode():
    a, b, c = _episode(3), _episode(3), _episode(4)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_reward_is_the_sum_of_components_and_info_keys():
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    assert INFO_KEYS <= info.keys()
    assert {"reference", "admittance", "wrench_scale", "control_dt"} <= info.keys()
    assert info["reference"]["pose"].shape[1] == 7 and info["reference"]["velocity"].shape[1] == 6
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.5, 0.5, 6).astype(np.float32))
        assert INFO_KEYS <= info.keys()
        assert r == pytest.approx(sum(components(info).values()), abs=1e-12)
        m_scale = env.unwrapped.robot.manipulability_scale
        assert info["reward_manipulability"] == pytest.approx(
            0.1 * min(info["manipulability"] / m_scale, 1) * 0.01)


def test_the_wrench_is_applied_in_mujoco_and_read_back_through_the_ft_sensor():
    env = gym.make(ENV_ID, base_model="ideal", task="random-reach-3d")
    env.reset(seed=0)
    a = np.array([0.2, -0.1, 0.15, 0.05, -0.1, 0.08], dtype=np.float32)
    for _ in range(30):
        obs, r, term, trunc, info = env.step(a)
    applied = info["wrench"]
    # the reading of a step is of the wrench held over the previous one (here the same), tool
    # weight removed, tared; what is left is the tool's inertia at hand-guiding accelerations
    np.testing.assert_allclose(info["measured_wrench"], applied, atol=0.02 * np.abs(applied).max())
    env0 = gym.make(ENV_ID, base_model="ideal")
    env0.reset(seed=0)
    _, _, _, _, info0 = env0.step(np.zeros(6, dtype=np.float32))
    np.testing.assert_allclose(info0["measured_wrench"], 0.0, atol=1e-6)  # tared at rest


def test_bad_actions():
    env = gym.make(ENV_ID)
    with pytest.raises(MMPhriError, match="reset"):
        env.unwrapped.step(np.zeros(6))
    env.reset(seed=0)
    with pytest.raises(InvalidShapeError, match=r"\(6,\)"):
        env.step(np.zeros(3))
    with pytest.raises(NonFiniteInputError):
        env.step(np.array([0, 0, np.nan, 0, 0, 0]))


@pytest.mark.slow
def test_ten_thousand_random_steps_are_finite_and_warning_free():
    env = gym.make(ENV_ID, task="random-reach-3d", sensor_noise=2.0)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    resets = 0
    for _ in range(10_000):
        obs, r, term, trunc, info = env.step(rng.uniform(-1.2, 1.2, 6).astype(np.float32))
        assert np.isfinite(obs).all() and np.isfinite(r)
        assert np.isfinite(info["qdot"]).all()
        assert env.unwrapped.plant.warnings_count == 0
        if term or trunc:
            env.reset()
            resets += 1
    assert resets >= 1


def test_pickle_and_subproc_vec_env():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    o1, _ = clone.reset(seed=5)
    o2, _ = env.unwrapped.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    from stable_baselines3.common.vec_env import SubprocVecEnv

    vec = SubprocVecEnv([lambda: gym.make(f"mm_phri_env:{ENV_ID}") for _ in range(2)])
    try:
        vec.seed(0)
        obs = vec.reset()
        assert obs.shape == (2, 44)
        for _ in range(5):
            obs, rew, done, infos = vec.step(np.zeros((2, 6), dtype=np.float32))
        assert np.isfinite(obs).all() and len(infos) == 2
    finally:
        vec.close()


@pytest.mark.parametrize("camera", ["perspective", "top"])
def test_headless_rendering_returns_a_nonblank_frame(camera):
    env = gym.make(ENV_ID, render_mode="rgb_array", width=320, height=240, camera=camera)
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0], dtype=np.float32))
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 10
    env.close()


def _track(resolver, base_model, **kw):
    env = gym.make(ENV_ID, resolver=resolver, base_model=base_model, **kw)
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    op = TrajectoryOperator()
    op.reset(info)
    errs, platform = [], []
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        errs.append(info["tracking_error"])
        platform.append(np.linalg.norm(info["qdot"][:2]))
        done = term or trunc
    return info, np.array(errs), np.array(platform)


def test_ideal_base_tracks_edge_and_back_at_the_arms_accuracy():
    info, errs, _ = _track("pg-physical", "ideal")
    assert info["is_success"] and not info["unrecoverable"]
    assert errs.max() < 0.005  # millimetres: what the servoed arm and the operator's feedback give


def _square():
    robot = mobile_ur10e()
    p0 = robot.task_pose(robot.home_q)[:3]
    side = 0.25  # a square inside the arm's reach: the arm alone could trace it
    corners = np.array([[side, 0, 0], [side, side, 0], [0, side, 0], [0, 0, 0]])
    return p0 + corners


def test_with_the_swerve_base_mpp_tracks_worse_than_pg():
    # a square inside the arm's reach turns 90° at each corner: a swerve base must first steer
    # its wheels, so every platform motion that MPP asks for costs accuracy
    kw = {"task": "waypoints", "task_kwargs": {"points": _square(), "speed": 0.25, "accel": 0.5}}
    info_pg, err_pg, plat_pg = _track("pg-physical", "swerve", **kw)
    info_mpp, err_mpp, plat_mpp = _track("mpp", "swerve", **kw)
    assert info_pg["is_success"] and info_mpp["is_success"]
    # measured: mean 1.7 mm (max 3.6) with PG against 17.5 mm (max 58) with MPP; platform path
    # commanded 0.08 m against 0.83 m
    assert err_pg.mean() < 0.003 and err_pg.max() < 0.006
    assert err_mpp.mean() > 5 * err_pg.mean() and err_mpp.max() > 0.03
    assert plat_mpp.sum() > 5 * plat_pg.sum()
    # with the ideal base both track at the arm's accuracy: the difference is the base's lag
    _, err_mpp_ideal, _ = _track("mpp", "ideal", **kw)
    assert err_mpp_ideal.max() < 0.005


def test_documented_defaults_match_the_signature():
    doc = MobileUR10eEnv.__doc__
    table = re.findall(r"^\s*\| (\w+) \| ``(.+?)`` \|", doc, flags=re.M)
    sig = inspect.signature(MobileUR10eEnv.__init__).parameters
    assert {name for name, _ in table} == set(sig) - {"self"}
    for name, text in table:
        assert eval(text) == sig[name].default, name


def test_waypoints_task_and_home_start():
    pts = [[1.0, 0.2, 1.1], [1.0, -0.2, 1.0]]
    env = gym.make(ENV_ID, task="waypoints", task_kwargs={"points": pts}, base_model="ideal")
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    robot = mobile_ur10e()
    np.testing.assert_allclose(info["q"], robot.home_q, atol=1e-12)
    np.testing.assert_allclose(info["reference"]["pose"][-1, :3], pts[-1], atol=1e-12)
    op = TrajectoryOperator()
    op.reset(info)
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        done = term or trunc
    assert info["is_success"]


def test_kinematic_plant_runs_the_same_task():
    env = gym.make(ENV_ID, plant="kinematic", base_model="ideal")
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    op = TrajectoryOperator()
    op.reset(info)
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        done = term or trunc
    assert info["is_success"]


def test_bad_configuration_errors():
    with pytest.raises(InvalidParameterError, match="planar"):
        gym.make(ENV_ID, task="paper-rectangle")
    with pytest.raises(InvalidParameterError, match="points"):
        gym.make(ENV_ID, task="waypoints")
    with pytest.raises(UnknownNameError, match="perspective"):
        gym.make(ENV_ID, camera="side")
    with pytest.raises(UnknownNameError, match="kinematic, mujoco"):
        gym.make(ENV_ID, plant="bullet")
    with pytest.raises(InvalidParameterError, match="wrench_scale"):
        gym.make(ENV_ID, wrench_scale=(1.0, 2.0, 3.0))
    with pytest.raises(UnknownNameError, match="swerve"):
        gym.make(ENV_ID, base_model="tank")
    with pytest.raises(InvalidParameterError, match="spatial"):
        gym.make("mm_phri_env/PlanarMM-v0", task="edge-and-back")


def test_edge_and_back_repeats_with_rests_and_its_limit_counts_them():
    from mm_phri_env.exceptions import InvalidParameterError
    from mm_phri_env.tasks import make_task

    limits = {}
    for kw in ({}, {"repeats": 3}, {"repeats": 3, "rest": 10.0}):
        env = gym.make("mm_phri_env/MobileUR10e-v0", task="edge-and-back", task_kwargs=kw)
        _, info = env.reset(seed=0)
        info = episode_info(env, info)
        ref = info["reference"]
        limits[len(kw)] = (info["time_limit"], float(ref["t"][-1]))
        env.close()
    (one, _), (three, t3), (rested, t3r) = limits[0], limits[1], limits[2]
    assert t3r == pytest.approx(t3 + 20.0, abs=0.02)  # two rests between three pushes
    assert rested == pytest.approx(three + 20.0, abs=0.02) and three > 2.5 * (one - 10.0)
    for bad in (-1.0, float("nan"), "5", True):
        with pytest.raises(InvalidParameterError, match="rest must be"):
            make_task("edge-and-back", rest=bad)
