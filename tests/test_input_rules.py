"""Bad input is refused where it enters, with a named error: the examples the hardening issue lists."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mm_phri_env.control import AdmittanceController, AdmittanceParams
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    InvalidTypeError,
    MMPhriError,
    UnknownNameError,
    check_positive,
)
from mm_phri_env.kinematics import planar_2p3r
from mm_phri_env.redundancy import make_resolver, manipulability_gradient
from mm_phri_env.redundancy.activation import primary_weights


def test_the_wrong_kind_of_object_gets_a_named_error():
    robot = planar_2p3r()
    with pytest.raises(InvalidTypeError, match=r"robot must be a Robot.*'planar_2p3r'"):
        make_resolver("mpp", "planar_2p3r")
    with pytest.raises(InvalidTypeError, match="rcond must be a real number, got None"):
        manipulability_gradient(robot, np.zeros(5), rcond=None)
    with pytest.raises(UnknownNameError, match="valid choices: dls, holistic-qp, mpp"):
        make_resolver(["mpp"], robot)
    with pytest.raises(InvalidTypeError, match="limit_speed must be True or False"):
        make_resolver("mpp", robot, limit_speed="yes")
    for bad in ("1.0", 1 + 2j, None, True):
        with pytest.raises(InvalidTypeError, match="x must be a real number"):
            check_positive("x", bad)
    assert issubclass(InvalidTypeError, TypeError) and issubclass(InvalidTypeError, MMPhriError)


@pytest.mark.parametrize(("make", "error", "message"), [
    (lambda: make_resolver("pg-exp1", planar_2p3r(), secondary=["simple"]), InvalidParameterError,
     "secondary must be one of simple, dynamic"),
    (lambda: _sensor(seed=-1), InvalidParameterError, "seed must be an integer >= 0"),
    (lambda: _sensor(seed="a"), InvalidTypeError, "seed must be an integer"),
    (lambda: _sensor(seed=1.5), InvalidTypeError, "seed must be an integer"),
    (lambda: planar_2p3r(manipulability_rows=[[0]]), InvalidTypeError,
     "manipulability_rows must be one of"),
    (lambda: planar_2p3r(platform_speed="fast"), InvalidTypeError, "platform_speed must be a real"),
    (lambda: planar_2p3r(arm_speed=-1.0), InvalidParameterError, "arm_speed"),
    (lambda: _ur10e(yaw="yes"), InvalidTypeError, "yaw must be True or False"),
    (lambda: _ur10e(yaw_speed=float("nan")), InvalidParameterError, "yaw_speed"),
    (lambda: _task("edge-and-back", repeats="a"), InvalidTypeError, "repeats must be an integer"),
    (lambda: _task("edge-and-back", repeats=float("nan")), InvalidTypeError, "repeats"),
])
def test_helpers_outside_the_env_refuse_junk_with_named_errors(make, error, message):
    with pytest.raises(error, match=message):
        make()


def _sensor(**kw):
    from mm_phri_env.control import ForceTorqueSensor

    return ForceTorqueSensor(3, 0.01, **kw)


def _ur10e(**kw):
    from mm_phri_env.kinematics import mobile_ur10e

    return mobile_ur10e(**kw)


def _task(name, **kw):
    from mm_phri_env.tasks import make_task

    return make_task(name, **kw)


def test_values_outside_their_domain_are_refused():
    with pytest.raises(InvalidParameterError, match=r"gamma must lie in \[0, 1\]"):
        primary_weights(2.0, 2, 3)
    with pytest.raises(InvalidParameterError, match=r"mass must lie in \[0.001, 100000\]"):
        AdmittanceParams(mass=[1e-50], damping=[1.0])


@given(st.floats(1e-3, 1e5), st.floats(1e-3, 1e6), st.floats(0.0, 1e7), st.floats(1e-4, 1.0),
       st.floats(-1e6, 1e6))
def test_every_valid_admittance_stays_finite(mass, damping, stiffness, dt, force):
    adm = AdmittanceController(AdmittanceParams([mass], [damping], [stiffness]), dt)
    for _ in range(3):
        v = adm.step([force])
    assert np.isfinite(v).all() and np.isfinite(adm.position).all()


@pytest.mark.parametrize("limit", [True, False])
def test_a_huge_task_velocity_near_a_singularity_gives_finite_joint_velocities(limit):
    from mm_phri_env.kinematics import mobile_ur10e

    robot = mobile_ur10e()
    q = robot.home_q.copy()
    q[4] = 1e-6  # the elbow almost straight: near the elbow singularity
    res = make_resolver("pg-physical", robot, limit_speed=limit)
    xdot = np.array([1e300, 0, 0, 0, 0, 0])
    sol = res.solve(q, xdot)
    assert np.isfinite(sol.qdot).all() and np.isfinite(sol.primary).all()
    small = res.solve(q, xdot / 1e300)
    if limit:
        assert np.all(np.abs(sol.qdot) <= robot.qdot_max * (1 + 1e-12))
        # the direction of the primary part is that of the ordinary solve
        a = sol.primary / np.linalg.norm(sol.primary)
        b = small.primary / np.linalg.norm(small.primary)
        np.testing.assert_allclose(a, b, atol=1e-9)
    else:
        np.testing.assert_allclose(sol.primary, small.primary * 1e300, rtol=1e-9)
    batch = res.solve(np.tile(q, (3, 1)), np.array([xdot, xdot / 1e300, -xdot]))
    assert np.isfinite(batch.qdot).all()


def test_a_subclass_written_for_a_retired_method_name_is_refused_at_definition():
    from mm_phri_env.control import ForceTorqueSensor
    from mm_phri_env.sim.base_models import BaseModel
    from mm_phri_env.tasks import RandomReachTask

    with pytest.raises(InvalidTypeError, match=r"OldBase defines execute_unchecked\(\), which is now"):
        class OldBase(BaseModel):
            def execute_unchecked(self, command, control_dt):
                return command
    with pytest.raises(InvalidTypeError, match=r"update\(\), which is now called step"):
        class OldTask(RandomReachTask):
            def update(self, ee_pose, ee_velocity=None):
                return super().step(ee_pose, ee_velocity)
    with pytest.raises(InvalidTypeError, match=r"sense_unchecked\(\), which is now called step_unchecked"):
        class OldSensor(ForceTorqueSensor):
            def sense_unchecked(self, wrench):
                return wrench

    class NewBase(BaseModel):  # the current name is accepted
        def step_unchecked(self, command, control_dt):
            return command

    assert NewBase().step([0.1, 0.2], 0.01).tolist() == [0.1, 0.2]


def test_the_constructors_and_helpers_named_in_the_engine_issue_refuse_bad_input_by_name():
    import gymnasium as gym

    import mm_phri_env  # noqa: F401
    from mm_phri_env.kinematics.chain import DHJoint
    from mm_phri_env.kinematics.planar_ik import planar_arm_ik
    from mm_phri_env.redundancy.pseudoinverse import weighted_pinv

    robot = planar_2p3r()
    with pytest.raises(InvalidTypeError, match="orientation must be a real number, got 'abc'"):
        gym.make("mm_phri_env/PlanarMM-v0", task_kwargs={"orientation": "abc"})
    with pytest.raises(InvalidParameterError, match="orientation must be finite"):
        gym.make("mm_phri_env/PlanarMM-v0", task_kwargs={"orientation": float("nan")})
    with pytest.raises(InvalidTypeError, match="rcond must be a real number"):
        weighted_pinv(np.eye(3, 5), np.ones(5), rcond="abc")
    with pytest.raises(InvalidParameterError, match="rcond must be a finite number >= 0"):
        weighted_pinv(np.eye(3, 5), np.ones(5), rcond=-1.0)
    with pytest.raises(InvalidTypeError, match="J must be an array of real numbers"):
        weighted_pinv([["a", "b"]], np.ones(2))
    with pytest.raises(InvalidShapeError, match=r"position must have shape \(2,\), got shape \(3,\)"):
        planar_arm_ik(robot, [0.5, 0.2, 0.1], 1.0)
    with pytest.raises(InvalidTypeError, match="phi must be a real number"):
        planar_arm_ik(robot, [0.5, 0.2], "up")
    with pytest.raises(InvalidParameterError, match="needs the planar_2p3r robot"):
        planar_arm_ik("planar", [0.5, 0.2], 1.0)
    with pytest.raises(InvalidTypeError, match="DH a must be a real number, got 'abc'"):
        DHJoint("revolute", a="abc")
    with pytest.raises(InvalidParameterError, match="DH d must be finite"):
        DHJoint("prismatic", d=float("inf"))
    # the good inputs still work
    q = planar_arm_ik(robot, [1.0, 1.5], np.pi / 2)
    assert np.isfinite(q).all() and weighted_pinv(np.eye(3, 5), np.ones(5)).shape == (5, 3)
