"""The native vector env: bit-identical to single envs through resets, Gymnasium semantics, SB3."""

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from mm_phri_env.control import ForceTorqueSensor
from mm_phri_env.envs import EPISODE_INFO_KEYS, episode_info
from mm_phri_env.envs.vector import MMPhriVectorEnv
from mm_phri_env.exceptions import MMPhriError, UnknownNameError
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.redundancy import make_resolver
from mm_phri_env.redundancy.base import Resolver
from mm_phri_env.sim.base_models import BaseModel
from mm_phri_env.tasks import RandomReachTask

CASES = [
    ("mm_phri_env/PlanarMM-v0", {"task": "random-reach", "sensor_noise": 1.0, "sensor_cutoff_hz": 20.0,
                                 "base_model": {"kind": "lagged", "slip_std": 0.05}}),
    ("mm_phri_env/MobileUR10e-v0", {"task": "random-reach-3d", "sensor_noise": 1.0,
                                    "sensor_cutoff_hz": 20.0}),
    # sub-envs on the reference path: the vector env steps them through their objects
    ("mm_phri_env/PlanarMM-v0", {"task": "random-reach", "sensor_noise": 1.0, "compiled": False,
                                 "base_model": {"kind": "lagged", "slip_std": 0.05}}),
    ("mm_phri_env/MobileUR10e-v0", {"task": "random-reach-3d", "sensor_noise": 1.0,
                                    "base_model": "swerve", "compiled": False}),
    # a task drawn per episode: each reset rebinds the drawn task's path and tolerances
    ("mm_phri_env/PlanarMM-v0", {"task": "mix"}),
    ("mm_phri_env/MobileUR10e-v0", {"task": "mix"}),
    # a resolver or a base model of a user's own: its stage in Python, the rest compiled
    ("mm_phri_env/PlanarMM-v0", {"task": "random-reach", "sensor_noise": 1.0, "resolver": "own",
                                 "base_model": {"kind": "lagged", "slip_std": 0.05}}),
    ("mm_phri_env/MobileUR10e-v0", {"task": "random-reach-3d", "base_model": "own"}),
    ("mm_phri_env/PlanarMM-v0", {"task": "own", "sensor_noise": 1.0}),
]


class _OwnResolver(Resolver):
    name = "own"

    def solve_rows(self, q, xdot):
        return make_resolver("pg-exp1", self.robot).solve_rows(q, xdot)


class _OwnBase(BaseModel):
    def step_unchecked(self, command, control_dt):
        return 0.5 * command


class _OwnTask(RandomReachTask):
    def step(self, ee_pose, ee_velocity=None):
        return super().step(ee_pose)


def _own(env_id, kwargs):
    kw = dict(kwargs)
    robot = planar_2p3r() if "Planar" in env_id else mobile_ur10e()
    if kw.get("resolver") == "own":
        kw["resolver"] = _OwnResolver(robot)
    if kw.get("base_model") == "own":
        kw["base_model"] = _OwnBase()
    if kw.get("task") == "own":
        kw["task"] = _OwnTask()
    return kw


def _vec(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_each_sub_env_is_bit_identical_to_a_single_env_through_resets(env_id, kwargs):
    n, horizon = 3, 40  # a short time limit, so every sub-env is reset several times
    kwargs = _own(env_id, kwargs)
    vec = _vec(env_id, n, max_episode_steps=horizon, **kwargs)
    assert isinstance(vec, MMPhriVectorEnv)
    singles = [gym.make(env_id, max_episode_steps=horizon, **kwargs) for _ in range(n)]
    obs, _ = vec.reset(seed=[7, 8, 7])
    assert (vec.engine is None) == (kwargs.get("compiled") is False)
    assert vec.python_stages == singles[0].unwrapped.python_stages
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=[7, 8, 7][i])[0])
    rng = np.random.default_rng(0)
    ended = np.zeros(n, dtype=bool)
    resets = 0
    for _ in range(130):
        actions = rng.uniform(-1, 1, (n, vec.single_action_space.shape[0])).astype(np.float32)
        obs, rew, term, trunc, info = vec.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:  # Gymnasium's next-step autoreset: this step only resets the sub-env
                expected = (env.reset()[0], 0.0, False, False)
                resets += 1
            else:
                o, r, te, tr, inf = env.step(actions[i])
                expected = (o, r, te, tr)
                np.testing.assert_array_equal(info["qdot"][i], inf["qdot"])
                assert info["reward_platform"][i] == inf["reward_platform"]
            np.testing.assert_array_equal(obs[i], expected[0])
            assert (rew[i], term[i], trunc[i]) == expected[1:]
        ended = term | trunc
    assert resets >= 2 * n


def test_reset_mask_seeds_and_info_masks():
    vec = _vec("mm_phri_env/PlanarMM-v0", 4)
    a, _ = vec.reset(seed=3)
    b, _ = _vec("mm_phri_env/PlanarMM-v0", 4).reset(seed=[3, 4, 5, 6])
    np.testing.assert_array_equal(a, b)
    vec.step(np.zeros((4, 3), dtype=np.float32))
    mask = np.array([True, False, True, False])
    obs, info = vec.reset(seed=[3, None, 5, None], options={"reset_mask": mask})
    np.testing.assert_array_equal(obs[mask], a[mask])
    assert not np.array_equal(obs[~mask], a[~mask])  # the others kept their stepped state
    np.testing.assert_array_equal(info["_reference"], mask)
    assert info["reference"][0]["pose"].shape[1] == 3
    _, _, _, _, info = vec.step(np.zeros((4, 3), dtype=np.float32))
    assert info["q"].shape == (4, 5) and info["_q"].all()
    assert {"reward_progress", "_reward_progress"} <= set(info)


def test_bad_use_gets_named_errors():
    vec = _vec("mm_phri_env/PlanarMM-v0", 2)
    with pytest.raises(MMPhriError, match=r"call reset\(\) before step\(\)"):
        vec.step(np.zeros((2, 3), dtype=np.float32))
    vec.reset(seed=0)
    for bad in (np.zeros((3, 3)), np.full((2, 3), np.nan), "a", None):
        with pytest.raises(MMPhriError):
            vec.step(bad)
    for kwargs in ({"num_envs": 0}, {"num_envs": 2.5}, {"num_envs": True}):
        with pytest.raises(MMPhriError, match="num_envs"):
            gym.make_vec("mm_phri_env/PlanarMM-v0", vectorization_mode="vector_entry_point", **kwargs)
    with pytest.raises(MMPhriError, match="seed"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(MMPhriError, match="reset_mask"):
        vec.reset(options={"reset_mask": [1, 0]})


def test_sub_envs_made_from_one_set_of_instances_are_independent():
    from mm_phri_env.tasks import RandomReachTask

    vec = _vec("mm_phri_env/PlanarMM-v0", 3, task=RandomReachTask())
    vec.reset(seed=[1, 2, 3])
    tasks = [e.task for e in vec.unwrapped.envs]
    assert len({id(t) for t in tasks}) == 3
    assert len({tuple(t.target) for t in tasks}) == 3
    plants = [e.plant for e in vec.unwrapped.envs]
    assert len({id(p) for p in plants}) == 3 and len({id(p.data) for p in plants}) == 3


def test_ppo_trains_on_the_vector_env():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.sb3_vec import SB3VectorEnv

    vec = _vec("mm_phri_env/PlanarMM-v0", 8, max_episode_steps=50, task="random-reach")
    env = VecMonitor(SB3VectorEnv(vec))
    env.seed(0)
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    assert len(model.ep_info_buffer) >= 8  # episodes ended (time limit) and were reset in step
    obs = env.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (8, 3) and np.isfinite(action).all()


def test_one_sub_env_beyond_the_kernels_range_does_not_change_the_others():
    # sub-env 1's task velocity exceeds the kernel's range and takes the safe scale; sub-env 0's
    # ordinary one must still get exactly the single env's solve
    kwargs = {"task": "random-reach", "wrench_scale": np.full(3, 1e160)}
    vec = _vec("mm_phri_env/PlanarMM-v0", 2, **kwargs)
    single = gym.make("mm_phri_env/PlanarMM-v0", **kwargs)
    vec.reset(seed=[3, 4])
    single.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = np.stack([rng.uniform(-1, 1, 3) * 1e-157, rng.uniform(-1, 1, 3)])
        obs, rew, _, _, info = vec.step(a)
        o, r, _, _, inf = single.step(a[0])
        np.testing.assert_array_equal(info["qdot"][0], inf["qdot"])
        np.testing.assert_array_equal(obs[0], o)
        assert rew[0] == r


def test_the_sub_envs_sensor_and_admittance_never_go_stale():
    import copy

    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=3,
                       vectorization_mode="vector_entry_point", task="random-reach",
                       sensor_noise=0.5, sensor_cutoff_hz=20.0).unwrapped
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        _, _, _, _, info = vec.step(rng.uniform(-1, 1, (3, 3)))
    for i, e in enumerate(vec.envs):
        np.testing.assert_array_equal(e.admittance.velocity, info["xdot"][i])
        np.testing.assert_array_equal(e.sensor._state, info["sensed_wrench"][i])
    twin = copy.deepcopy(vec)  # a copy's sub-envs are bound to the copy's rows
    _, _, _, _, info2 = twin.step(np.ones((3, 3)) * 0.3)
    for i, e in enumerate(twin.envs):
        np.testing.assert_array_equal(e.admittance.velocity, info2["xdot"][i])
    np.testing.assert_array_equal(vec.envs[0].admittance.velocity, info["xdot"][0])  # untouched


class _DoublingSensor(ForceTorqueSensor):
    def step_unchecked(self, wrench):
        return 2.0 * super().step_unchecked(wrench)


def _steps_alike(vec, singles, rng, steps=30):
    """Step ``vec`` and its ``singles`` under the same random actions; every row as its single."""
    for _ in range(steps):
        a = rng.uniform(-1, 1, (len(singles), 3))
        obs, rew, *_, info = vec.step(a)
        for i, single in enumerate(singles):
            o, r, *_, inf = single.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rew[i] == r
            np.testing.assert_array_equal(info["sensed_wrench"][i], inf["sensed_wrench"])


def test_a_sensor_of_your_own_is_used_by_the_single_env_and_the_vector_env():
    env = gym.make("mm_phri_env/PlanarMM-v0", task="random-reach").unwrapped
    env.sensor = _DoublingSensor(3, env.control_dt)
    env.reset(seed=1)
    assert env.compiled and env.python_stages == ("ft_sensor",)  # its stage alone in Python
    _, _, _, _, info = env.step(np.array([0.5, 0.0, 0.0]))
    np.testing.assert_allclose(info["sensed_wrench"], 2.0 * info["measured_wrench"], rtol=1e-12)
    # in the vector env that sub-env takes its own step (its own engine); the others are unchanged
    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=2,
                       vectorization_mode="vector_entry_point", task="random-reach").unwrapped
    vec.envs[1].sensor = _DoublingSensor(3, env.control_dt)
    vec.reset(seed=0)
    assert vec.engine is None and vec.python_stages == ("ft_sensor",)
    plain = gym.make("mm_phri_env/PlanarMM-v0", task="random-reach").unwrapped
    singles = [plain, env]
    env.reset(seed=1)
    plain.reset(seed=0)
    rng = np.random.default_rng(4)
    _steps_alike(vec, singles, rng)
    # the sensor swapped back at a reset: one engine over the rows again
    vec.envs[1].sensor = ForceTorqueSensor(3, env.control_dt)
    vec.reset(seed=0)
    assert vec.engine is not None and vec.python_stages == ()
    vec.step(np.zeros((2, 3)))
    # every sub-env with the sensor of its own: one engine, that stage alone in Python, row by row
    for e in vec.envs:
        e.sensor = _DoublingSensor(3, env.control_dt)
    vec.reset(seed=0)
    assert vec.engine is not None and vec.python_stages == ("ft_sensor",)
    plain.sensor = _DoublingSensor(3, env.control_dt)
    env.reset(seed=1)
    plain.reset(seed=0)
    _steps_alike(vec, singles, rng)


def test_step_rows_is_step_without_the_info_and_refuses_pending_resets():
    from mm_phri_env.envs.vector import STEP_INFO_KEYS

    def make():
        vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=4, vectorization_mode="vector_entry_point",
                           task="random-reach", max_episode_steps=30)
        vec.reset(seed=[0, 1, 2, 3])
        return vec

    a, b = make(), make()
    rng = np.random.default_rng(0)
    active = np.array([True, False, True, True])
    for k in range(29):
        act = rng.uniform(-0.5, 0.5, (4, 3))
        mask = None if k < 10 else active
        o1, r1, te1, tr1, info = a.step(act, active=mask)
        o2, r2, te2, tr2, idx, values, comps = b.unwrapped.step_rows(act, active=mask)
        np.testing.assert_array_equal(idx, np.flatnonzero(mask) if mask is not None else np.arange(4))
        for x, y in ((o1, o2), (r1, r2), (te1, te2), (tr1, tr2)):
            np.testing.assert_array_equal(x, y)
        assert set(values) == set(STEP_INFO_KEYS)
        for key in STEP_INFO_KEYS:
            np.testing.assert_array_equal(info[key][idx], values[key], err_msg=key)
        for name, value in comps.items():
            np.testing.assert_array_equal(info["reward_" + name][idx], value)
    _, _, _, truncated, _, _, _ = b.unwrapped.step_rows(np.zeros((4, 3)))
    assert truncated.tolist() == [True, False, True, True]  # row 1 stood still for 19 steps
    with pytest.raises(MMPhriError, match=r"rows \[0, 2, 3\] have an autoreset pending"):
        b.unwrapped.step_rows(np.zeros((4, 3)))
    b.unwrapped.step_rows(np.zeros((4, 3)), active=np.array([False, True, False, False]))


@pytest.mark.parametrize("env_id", ["mm_phri_env/PlanarMM-v0", "mm_phri_env/MobileUR10e-v0"])
def test_the_solve_in_the_compiled_pass_is_the_batched_solve(env_id):
    def run(in_pass):
        vec = gym.make_vec(env_id, num_envs=5, vectorization_mode="vector_entry_point",
                           max_episode_steps=40)
        vec.reset(seed=[5, 6, 7, 8, 9])
        vec.step(np.zeros((5, vec.single_action_space.shape[0])))
        vec.unwrapped.engine.solve_in_pass = in_pass
        rng = np.random.default_rng(3)
        out = []
        for k in range(90):  # through the autoresets, and with rows standing still
            a = rng.uniform(-0.7, 0.7, (5, vec.single_action_space.shape[0]))
            active = None if k % 3 else np.array([True, False, True, True, False])
            obs, r, te, tr, info = vec.step(a, active=active)
            out.append((obs, r, te, tr, info.get("q"), info.get("ee_velocity")))
        vec.close()
        return out

    for one, three in zip(run(True), run(False), strict=True):
        for x, y in zip(one, three, strict=True):
            np.testing.assert_array_equal(x, y)


def test_planar_sub_envs_share_one_mujoco_model_where_nothing_writes_it():
    from mm_phri_env.envs import PlanarMMEnv

    vec = _vec("mm_phri_env/PlanarMM-v0", 3).unwrapped
    plants = [e.plant for e in vec.envs]
    assert vec.shares_model and len({id(p.model) for p in plants}) == 1
    assert len({id(p.data) for p in plants}) == 3
    assert vec.envs[2]._scene_renderer.model is plants[0].model  # it draws what it steps
    assert vec.envs[2]._scene_renderer.data is plants[2].data
    for env_id, kw in (("mm_phri_env/PlanarMM-v0", {"share_model": False}),
                       ("mm_phri_env/PlanarMM-v0", {"plant": "kinematic"}),
                       ("mm_phri_env/MobileUR10e-v0", {})):  # the UR10e poses its wheels in its model
        other = _vec(env_id, 3, **kw).unwrapped
        assert not other.shares_model
        if kw.get("plant") != "kinematic":
            assert len({id(e.plant.model) for e in other.envs}) == 3

    class OwnEnv(PlanarMMEnv):
        """An env class of one's own may write its model."""

    assert not MMPhriVectorEnv(OwnEnv, 2).shares_model
    with pytest.raises(MMPhriError, match="share_model must be True or False, got 'yes'"):
        _vec("mm_phri_env/PlanarMM-v0", 2, share_model="yes")


def test_the_sub_envs_task_counters_follow_the_vector_steps_and_stay_their_own_in_a_copy():
    import copy

    n = 3
    vec = _vec("mm_phri_env/PlanarMM-v0", n, task="random-reach")
    singles = [gym.make("mm_phri_env/PlanarMM-v0", task="random-reach") for _ in range(n)]
    vec.reset(seed=[3, 4, 5])
    for i, env in enumerate(singles):
        env.reset(seed=3 + i)
    rng = np.random.default_rng(1)
    for _ in range(60):
        a = rng.uniform(-0.6, 0.6, (n, 3))
        vec.step(a)
        for i, env in enumerate(singles):
            env.step(a[i])
    for sub, env in zip(vec.unwrapped.envs, singles, strict=True):
        mine, theirs = sub.task, env.unwrapped.task
        assert (mine._step, mine._reached) == (theirs._step, theirs._reached) and mine._step == 60
        assert mine._speed == theirs._speed > 0.0
        a, b = mine.status(sub.plant.ee_pose), theirs.status(env.unwrapped._ee)
        np.testing.assert_array_equal(a.target, b.target)
        assert (a.progress, a.success, a.lost, a.error, a.path_error) == (
            b.progress, b.success, b.lost, b.error, b.path_error)
    twin = copy.deepcopy(vec)
    twin.step(np.zeros((n, 3)))
    assert [e.task._step for e in twin.unwrapped.envs] == [61] * n
    assert [e.task._step for e in vec.unwrapped.envs] == [60] * n  # the copy's counters are its own


@pytest.mark.parametrize("swap", ["task", "base_model"])
def test_a_component_swapped_for_one_of_its_class_between_episodes_is_the_one_stepped(swap):
    from mm_phri_env.sim.base_models import LaggedBase

    def fresh():
        return RandomReachTask() if swap == "task" else LaggedBase(time_constant=0.3)

    kw = {"task": "random-reach", "base_model": {"kind": "lagged", "time_constant": 0.1}}
    n, horizon = 2, 25
    vec = _vec("mm_phri_env/PlanarMM-v0", n, max_episode_steps=horizon, **kw)
    singles = [gym.make("mm_phri_env/PlanarMM-v0", max_episode_steps=horizon, **kw) for _ in range(n)]
    vec.reset(seed=[1, 2])
    for i, env in enumerate(singles):
        env.reset(seed=1 + i)
    rng = np.random.default_rng(2)
    ended = np.zeros(n, dtype=bool)
    swapped = 0
    for k in range(3 * horizon):
        if ended[0] and swapped < 2:  # between episodes: before sub-env 0's autoreset
            swapped += 1
            for sub in (vec.unwrapped.envs[0], singles[0].unwrapped):
                if swap == "task":
                    sub.task = fresh()
                else:
                    sub.plant.base_model = fresh()
        a = rng.uniform(-0.6, 0.6, (n, 3))
        obs, rew, term, trunc, _ = vec.step(a)
        for i, env in enumerate(singles):
            o = env.reset()[0] if ended[i] else env.step(a[i])[0]
            np.testing.assert_array_equal(obs[i], o, err_msg=f"step {k}, sub-env {i}")
        ended = term | trunc
    assert swapped == 2
    mine, theirs = vec.unwrapped.envs[0].task, singles[0].unwrapped.task
    assert (mine._step, mine._reached) == (theirs._step, theirs._reached)


def test_the_native_vector_env_draws_the_same_trace_and_frame_as_the_single_env(monkeypatch):
    """Each stepped row extends its sub-env's drawn trace as the single env's step does, and
    a sub-env's frame is the single env's frame after the same seed and actions."""
    monkeypatch.setenv("MUJOCO_GL", "egl")
    for env_id, task in (("mm_phri_env/PlanarMM-v0", "random-reach"),
                         ("mm_phri_env/MobileUR10e-v0", "random-reach-3d")):
        vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                           render_mode="rgb_array", task=task, width=160, height=120)
        single = gym.make(env_id, render_mode="rgb_array", task=task, width=160,
                          height=120).unwrapped
        vec.reset(seed=[3, 4])
        single.reset(seed=3)
        t = single.robot.n_task
        rng = np.random.default_rng(0)
        for _ in range(200):
            a = rng.normal(scale=5.0, size=(2, t))
            _, _, term, trunc, _ = vec.step(a)
            single.step(a[0])
            assert not (term.any() or trunc.any())
        mine = np.array(vec.unwrapped.envs[0]._trace)
        assert len(mine) == len(single._trace) == 201
        np.testing.assert_array_equal(mine, np.array(single._trace))
        frames = vec.render()
        frame = single.render()
        assert len(frames) == 2 and frames[0].shape == frame.shape == (120, 160, 3)
        np.testing.assert_array_equal(frames[0], frame)
        # the overlays are drawn: the frame differs from the scene without them
        bare = single._scene_renderer.render(None, np.zeros((0, 3)))
        assert np.count_nonzero(np.any(bare != frame, axis=2)) > 50
        vec.close()
        single.close()


@pytest.mark.parametrize("mode", ["same_step", "disabled", "next_step"])
def test_the_three_autoreset_modes_follow_gymnasiums_vector_envs(mode):
    """next_step resets on the step after the end, same_step on the ending step (with
    final_obs and final_info), disabled never (reset_mask does)."""
    from gymnasium.vector import AutoresetMode

    env_id = "mm_phri_env/PlanarMM-v0"
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                       max_episode_steps=5, autoreset_mode=mode).unwrapped
    assert vec.autoreset_mode is AutoresetMode(
        {"same_step": "SameStep", "disabled": "Disabled", "next_step": "NextStep"}[mode])
    assert vec.metadata["autoreset_mode"] is vec.autoreset_mode
    singles = [gym.make(env_id).unwrapped for _ in range(2)]
    obs, info = vec.reset(seed=[1, 2])
    for i, e in enumerate(singles):
        np.testing.assert_array_equal(obs[i], e.reset(seed=1 + i)[0])
    a = np.full((2, 3), 0.2)
    for _ in range(4):
        obs, _, term, trunc, info = vec.step(a)
        assert not (term.any() or trunc.any())
        for e in singles:
            e.step(a[0])
    obs, _, term, trunc, info = vec.step(a)  # the fifth step: both truncated
    last = np.array([e.step(a[0])[0] for e in singles])
    assert trunc.all()
    if mode == "same_step":
        np.testing.assert_array_equal(info["final_obs"], last)
        assert info["_final_obs"].all() and info["final_info"]["_step"].all()
        assert (info["final_info"]["step"] == 5).all() and (info["step"] == 0).all()
        assert "reference" not in info  # the reset rows carry the keys every step has
        # the ended step's control values are kept as keys but masked out for the new episode
        assert not info["_wrench"].any() and (info["wrench"] == 0).all()
        assert info["final_info"]["_wrench"].all() and (info["final_info"]["wrench"] != 0).any()
        assert not np.array_equal(obs, last)  # the first observation of the new episodes
        vec.step(a)  # the rows were reset: stepping on is allowed
        from mm_phri_env.episode_log import iter_episodes
        from mm_phri_env.exceptions import InvalidParameterError

        class Still:  # an operator that never pushes (iter_episodes refuses before it acts)
            def reset(self, infos, rngs):
                self.rows = len(rngs)

            def act(self, obs, infos):
                return np.zeros((2, 3))

        with pytest.raises(InvalidParameterError, match="autoreset_mode 'next_step'"):
            iter_episodes(vec, Still(), [0, 1])
    elif mode == "disabled":
        np.testing.assert_array_equal(obs, last)
        with pytest.raises(MMPhriError, match="reset_mask"):
            vec.step(a)
        vec.reset(options={"reset_mask": np.array([True, True])})
        vec.step(a)
    else:
        np.testing.assert_array_equal(obs, last)
        _, r, term, trunc, _ = vec.step(a)  # the reset step
        assert (r == 0).all() and not (term.any() or trunc.any())
    with pytest.raises(UnknownNameError, match="same_step"):
        gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                     autoreset_mode="sometimes")
    vec.close()


@pytest.mark.parametrize("env_id", ["mm_phri_env/PlanarMM-v0", "mm_phri_env/MobileUR10e-v0"])
def test_every_step_info_value_is_numeric_with_the_same_keys(env_id):
    """What RL libraries that stack infos into tensors need: numpy values, one key set."""
    env = gym.make(env_id).unwrapped
    reset_info = env.reset(seed=0)[1]
    keys: set[str] = set()
    for k in range(3):
        info = env.step(np.full(env.robot.n_task, 0.1 * k))[4]
        keys = keys or set(info)
        assert set(info) == keys and "python_stages" not in info
        for key, value in info.items():
            assert isinstance(value, np.ndarray | np.number | np.bool_), (key, type(value))
    assert info["is_success"].dtype == np.bool_ and info["step"] == 3
    # the reset's info too: the episode's path and settings are on the env, not in it
    assert set(reset_info) == keys and reset_info["step"] == 0
    assert all(isinstance(v, np.ndarray | np.number) for v in reset_info.values())
    assert set(env.episode_info) == set(EPISODE_INFO_KEYS)
    merged = episode_info(gym.wrappers.RecordEpisodeStatistics(env), reset_info)
    assert merged["reference"] is env.episode_info["reference"] and set(merged) >= keys
    for mode in ("vector_entry_point", "sync"):  # the native one and Gymnasium's own
        vec = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode)
        vec.reset(seed=0)
        vinfo = vec.step(np.zeros((2, env.robot.n_task)))[4]
        assert {k for k in vinfo if not k.startswith("_")} == keys
        for key, value in vinfo.items():  # typed arrays (np.bool_ flags would batch as objects)
            assert isinstance(value, np.ndarray) and value.dtype != object, (mode, key)
        assert vinfo["is_success"].dtype == vinfo["unrecoverable"].dtype == np.bool_
        vec.close()
