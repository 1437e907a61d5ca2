"""MuJoCo's physics calls from compiled code equal the Python bindings' calls, bit for bit."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from mm_phri_env.sim import _mujoco_calls
from mm_phri_env.sim._mujoco_calls import physics_stage
from mm_phri_env.sim.mobile_ur10e_plant import MobileUR10ePlant
from mm_phri_env.sim.mujoco_plant import PlanarPlant


def test_the_library_the_bindings_load_is_found():
    assert _mujoco_calls.AVAILABLE


def _moving(plant_class, seed):
    plant = plant_class()
    rng = np.random.default_rng(seed)
    plant.reset(plant.robot.q0 if hasattr(plant.robot, "q0") else np.zeros(plant.n))
    plant.data.ctrl[:] = rng.uniform(-0.5, 0.5, plant.model.nu)
    return plant


@pytest.mark.parametrize("plant_class", [PlanarPlant, MobileUR10ePlant])
def test_physics_stage_is_the_plants_step_and_the_bindings_calls(plant_class):
    a, b = _moving(plant_class, 0), _moving(plant_class, 0)
    spatial = plant_class is MobileUR10ePlant
    site = int(a._ee_site)
    qa, va, qb, vb = np.zeros(4), np.zeros(6), np.zeros(4), np.zeros(6)
    for _ in range(20):
        physics_stage(a.model._address, a.data._address, 5, a._acc_stage, spatial, site,
                      a.data.site_xmat, qa, va)
        b.step_unchecked(5)
        if spatial:
            mujoco.mju_mat2Quat(qb, b.data.site_xmat[site])
        mujoco.mj_objectVelocity(b.model, b.data, mujoco.mjtObj.mjOBJ_SITE, site, vb, 0)
        for name in ("qpos", "qvel", "qacc", "site_xpos", "site_xmat", "sensordata", "time"):
            assert np.array_equal(getattr(a.data, name), getattr(b.data, name)), name
        assert np.array_equal(qa, qb) and np.array_equal(va, vb)
    assert np.abs(a.data.qvel).max() > 0  # it moved


@pytest.mark.parametrize("env_id", ["mm_phri_env/PlanarMM-v0", "mm_phri_env/MobileUR10e-v0"])
def test_envs_step_the_same_with_the_compiled_calls_or_the_bindings(env_id, monkeypatch):
    def run(vector):
        actions = np.random.default_rng(1).uniform(-0.6, 0.6, (40, 3 if "Planar" in env_id else 6))
        if vector:
            env = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
            env.reset(seed=[0, 1, 2])
            out = [env.step(np.tile(a, (3, 1)).astype(np.float32))[0] for a in actions]
            compiled = env.unwrapped.engine.compiled_physics
        else:
            env = gym.make(env_id)
            env.reset(seed=0)
            out = [env.step(a.astype(np.float32))[0] for a in actions]
            compiled = env.unwrapped.engine.compiled_physics
        env.close()
        return np.array(out), compiled

    for vector in (False, True):
        fast, on = run(vector)
        monkeypatch.setattr(_mujoco_calls, "AVAILABLE", False)
        slow, off = run(vector)
        monkeypatch.undo()
        assert on and not off
        assert np.array_equal(fast, slow)
