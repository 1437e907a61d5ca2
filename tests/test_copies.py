import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from mm_phri_env.tasks import RandomReachTask

CASES = [
    ("mm_phri_env/PlanarMM-v0", {"task": "random-reach", "sensor_noise": 1.0, "sensor_cutoff_hz": 20.0,
                                 "base_model": {"kind": "lagged", "slip_std": 0.05}}),
    ("mm_phri_env/MobileUR10e-v0", {"task": "random-reach-3d", "sensor_noise": 1.0,
                                    "sensor_cutoff_hz": 20.0}),
]


def _steps(env, actions):
    out = []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(np.r_[obs, r, info["qdot"]])
        if term or trunc:
            break
    return np.array(out)


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize("wrapped", [True, False])
def test_a_copy_mid_episode_continues_it_bitwise(env_id, kwargs, how, wrapped):
    env = gym.make(env_id, **kwargs)
    if not wrapped:
        env = env.unwrapped
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    n = env.action_space.shape[0]
    _steps(env, rng.uniform(-0.5, 0.5, (30, n)).astype(np.float32))
    clone = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    actions = rng.uniform(-0.5, 0.5, (60, n)).astype(np.float32)
    np.testing.assert_array_equal(_steps(clone, actions), _steps(env, actions))


def test_environments_from_one_set_of_instances_share_no_state():
    task = RandomReachTask()
    a = gym.make("mm_phri_env/PlanarMM-v0", task=task)
    b = gym.make("mm_phri_env/PlanarMM-v0", task=task)
    assert a.unwrapped.task is not b.unwrapped.task and a.unwrapped.task is not task
    a.reset(seed=1)
    b.reset(seed=2)
    assert not np.array_equal(a.unwrapped.task.target, b.unwrapped.task.target)
    sa, sb = a.unwrapped, b.unwrapped
    for name in ("sensor", "admittance", "plant"):
        assert getattr(sa, name) is not getattr(sb, name)
    assert sa.plant.base_model is not sb.plant.base_model


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_a_step_before_reset_raises_the_same_error_wrapped_or_not(env_id, kwargs):
    from mm_phri_env.exceptions import MMPhriError

    n = 3 if "Planar" in env_id else 6
    for env in (gym.make(env_id, **kwargs), gym.make(env_id, **kwargs).unwrapped):
        with pytest.raises(MMPhriError, match=r"call reset\(\) before step\(\)"):
            env.step(np.zeros(n, dtype=np.float32))


def test_a_shared_resolver_instance_is_stateless():
    from mm_phri_env.kinematics import planar_2p3r
    from mm_phri_env.redundancy import make_resolver

    robot = planar_2p3r()
    shared = make_resolver("pg-exp1", robot, limit_speed=True)
    a = gym.make("mm_phri_env/PlanarMM-v0", resolver=shared, task="random-reach")
    b = gym.make("mm_phri_env/PlanarMM-v0", resolver=shared, task="random-reach")
    c = gym.make("mm_phri_env/PlanarMM-v0", resolver=make_resolver("pg-exp1", robot, limit_speed=True),
                 task="random-reach")
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (80, 3)).astype(np.float32)
    for env in (a, b, c):
        env.reset(seed=3)
    # interleave a and b so that any state kept in the shared resolver would leak between them
    ra, rb = [], []
    for act in actions:
        ra.append(a.step(act)[0])
        rb.append(b.step(-act)[0])
    rc = [c.step(act)[0] for act in actions]
    np.testing.assert_array_equal(np.array(ra), np.array(rc))


@pytest.mark.parametrize("mode", ["sync", "async", "vector_entry_point"])
def test_vector_sub_envs_from_one_set_of_instances_are_independent(mode):
    from mm_phri_env.control import AdmittanceParams
    from mm_phri_env.kinematics import planar_2p3r
    from mm_phri_env.redundancy import make_resolver
    from mm_phri_env.sim import make_base_model

    kwargs = {"task": RandomReachTask(),
              "resolver": make_resolver("pg-exp1", planar_2p3r(), limit_speed=True),
              "base_model": make_base_model({"kind": "lagged", "slip_std": 0.05}),
              "admittance": AdmittanceParams.table3("planar"), "sensor_noise": 1.0}
    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=3, vectorization_mode=mode, **kwargs)
    single = [gym.make("mm_phri_env/PlanarMM-v0", **kwargs) for _ in range(3)]
    obs, _ = vec.reset(seed=[5, 6, 5])
    for i, env in enumerate(single):
        np.testing.assert_array_equal(env.reset(seed=[5, 6, 5][i])[0], obs[i])
    rng = np.random.default_rng(2)
    for _ in range(40):
        a = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        obs, *_ = vec.step(a)
        for i, env in enumerate(single):
            np.testing.assert_array_equal(env.step(a[i])[0], obs[i])
    vec.close()


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_vector_env_continues_bitwise_on_its_own_robots(compiled, how):
    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       sensor_noise=1.0, compiled=compiled)
    vec.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(5):
        vec.step(rng.uniform(-1, 1, (3, 3)).astype(np.float32))
    clone = copy.deepcopy(vec) if how == "deepcopy" else pickle.loads(pickle.dumps(vec))
    assert clone.unwrapped.envs[0].plant.data is not vec.unwrapped.envs[0].plant.data
    for _ in range(20):
        a = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        np.testing.assert_array_equal(clone.step(a)[0], vec.step(a)[0])


def test_a_task_pickled_before_its_counters_were_arrays_loads_with_them():
    from mm_phri_env.tasks import RandomReachTask

    task = RandomReachTask()
    state = {k: v for k, v in task.__dict__.items() if k not in ("_counts", "_speed_cell")}
    state.update(_step=12, _reached=7, _speed=0.25)  # the attributes an older version pickled
    old = RandomReachTask.__new__(RandomReachTask)
    old.__setstate__(state)
    assert (old._step, old._reached, old._speed) == (12, 7, 0.25)
    assert "_step" not in old.__dict__
    twin = pickle.loads(pickle.dumps(old))
    twin._step += 1
    assert (twin._step, old._step) == (13, 12)
