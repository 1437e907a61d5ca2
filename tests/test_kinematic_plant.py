import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from agents import TrajectoryOperator
from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, NonFiniteInputError
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.sim import KinematicPlant, LaggedBase, Plant


@pytest.mark.parametrize("make", [planar_2p3r, mobile_ur10e])
def test_integration_is_exact_and_pose_velocity_follow_the_model(make):
    robot = make()
    plant = KinematicPlant(robot, sim_dt=0.002)
    assert isinstance(plant, Plant)
    q0 = robot.home_q.copy()
    plant.reset(q0)
    qd = np.linspace(-0.3, 0.4, robot.n)
    plant.drive(qd, 0.01)
    plant.step(5)
    np.testing.assert_allclose(plant.q, q0 + qd * 0.01, atol=1e-15)
    np.testing.assert_array_equal(plant.qdot, qd)
    np.testing.assert_allclose(plant.ee_pose, robot.task_pose(plant.q), atol=1e-15)
    np.testing.assert_allclose(plant.ee_velocity, robot.task_jacobian(plant.q) @ qd, atol=1e-14)
    assert plant.warnings_count == 0 and plant.mujoco_scene() is None
    np.testing.assert_allclose(plant.apply_wrench(np.ones(robot.n_task)), 1.0)


def test_the_platform_goes_through_the_base_model():
    robot = planar_2p3r()
    plant = KinematicPlant(robot, base_model=LaggedBase(0.3))
    plant.reset(robot.home_q)
    out = plant.drive(np.array([1.0, 0.0, 0.5, 0.0, 0.0]), 0.01)
    np.testing.assert_allclose(out[:2], [1 - np.exp(-0.01 / 0.3), 0.0], atol=1e-15)
    assert out[2] == 0.5


def test_bad_input_raises():
    plant = KinematicPlant(planar_2p3r())
    with pytest.raises(InvalidShapeError):
        plant.drive(np.zeros(4), 0.01)
    with pytest.raises(NonFiniteInputError):
        plant.drive(np.array([0, 0, np.inf, 0, 0]), 0.01)
    with pytest.raises(InvalidParameterError, match="control_dt"):
        plant.drive(np.zeros(5), -1.0)
    with pytest.raises(InvalidParameterError, match="n_substeps"):
        plant.step(0)
    with pytest.raises(InvalidParameterError, match="sim_dt"):
        KinematicPlant(planar_2p3r(), sim_dt=0.0)
    with pytest.raises(InvalidParameterError, match="Robot"):
        KinematicPlant("planar_2p3r")


def test_kinematic_env_runs_the_paper_path_through_the_one_data_path():
    env = gym.make("mm_phri_env/PlanarMM-v0", plant="kinematic", base_model="ideal", resolver="mpp")
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    op = TrajectoryOperator()
    op.reset(info)
    errs = []
    for _ in range(400):
        obs, r, term, trunc, info = env.step(op.act(obs, info))
        errs.append(info["tracking_error"])
    assert max(errs) < 0.01  # ideal kinematics: the feedback keeps the end effector on the path
    with pytest.raises(InvalidParameterError, match="MuJoCo scene"):
        gym.make("mm_phri_env/PlanarMM-v0", plant="kinematic", render_mode="rgb_array")
