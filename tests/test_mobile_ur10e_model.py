"""The MJCF model of the UR10e on its swerve-drive base, checked with plain mujoco."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from mm_phri_env.kinematics import mobile_ur10e
from mm_phri_env.redundancy import manipulability
from mm_phri_env.sim.mobile_ur10e_plant import pose_wheels
from mm_phri_env.sim.swerve import DEFAULT_MODULE_POSITIONS, SwerveBase

ASSETS = Path(__file__).resolve().parents[1] / "mm_phri_env" / "sim" / "assets"
SCENE = ASSETS / "mobile_ur10e_scene.xml"

ROBOT_JOINTS = (
    "platform_x",
    "platform_y",
    "shoulder_pan",
    "shoulder_lift",
    "elbow",
    "wrist_1",
    "wrist_2",
    "wrist_3",
)
MODULES = ("fl", "fr", "rl", "rr")
TOOL_MASS = 1.0
TOOL_COM = np.array([0.0, 0.0, 0.0935])  # in the ft_site frame


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(SCENE))


@pytest.fixture
def data(model):
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    mujoco.mj_forward(model, d)
    return d


def robot_qpos_addresses(model):
    return np.array([model.joint(name).qposadr[0] for name in ROBOT_JOINTS])


def test_names_order_and_types(model):
    # The eight robot joints come first in qpos and qvel, in the order of mobile_ur10e().
    assert mobile_ur10e().joint_names == ROBOT_JOINTS
    np.testing.assert_array_equal(robot_qpos_addresses(model), np.arange(8))
    np.testing.assert_array_equal([model.joint(n).dofadr[0] for n in ROBOT_JOINTS], np.arange(8))
    assert model.jnt_type[model.joint("platform_x").id] == mujoco.mjtJoint.mjJNT_SLIDE
    np.testing.assert_array_equal(model.joint("platform_x").axis, [1, 0, 0])
    np.testing.assert_array_equal(model.joint("platform_y").axis, [0, 1, 0])
    for name in ROBOT_JOINTS[2:]:
        assert model.jnt_type[model.joint(name).id] == mujoco.mjtJoint.mjJNT_HINGE
    # The drawn swerve modules have no joints (the plant poses them through body_quat).
    assert model.njnt == 8
    for m in MODULES:
        for body in (f"module_{m}", f"wheel_{m}"):
            assert model.body(body).jntnum[0] == 0
    # Actuators: the eight robot servos, nothing else.
    names = [model.actuator(i).name for i in range(model.nu)]
    assert names == [f"act_{j}" for j in ROBOT_JOINTS]
    for i, name in enumerate(names):
        assert model.joint(model.actuator_trnid[i, 0]).name == name.removeprefix("act_")
    for name in ("ee_site", "base_site", "ft_site", "handle_site"):
        assert model.site(name).id >= 0
    assert model.sensor("ft_force").type == mujoco.mjtSensor.mjSENS_FORCE
    assert model.sensor("ft_torque").type == mujoco.mjtSensor.mjSENS_TORQUE
    tool = model.body("tool").id
    for sensor in ("ft_force", "ft_torque"):
        assert model.site_bodyid[model.sensor(sensor).objid] == tool
    for camera in ("perspective", "top"):
        assert model.camera(camera).id >= 0


def test_model_settings(model):
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert not model.jnt_limited.any()  # the controller enforces the joint limits
    # Nothing in the robot can collide; only the floor has contype/conaffinity set.
    robot_geoms = model.geom_bodyid > 0
    assert not model.geom_contype[robot_geoms].any() and not model.geom_conaffinity[robot_geoms].any()
    # The servos' ctrlranges are a little above the speed limits of mobile_ur10e().
    ctrl_hi = model.actuator_ctrlrange[:8, 1]
    qdot_max = mobile_ur10e().qdot_max
    assert np.all(ctrl_hi > qdot_max) and np.all(ctrl_hi < 1.7 * qdot_max)
    np.testing.assert_allclose(model.actuator_ctrlrange[:8, 0], -ctrl_hi)
    # Published UR10e link masses; about 250 kg of chassis including the wheel modules.
    masses = [
        model.body(b).mass[0]
        for b in (
            "shoulder_link",
            "upper_arm_link",
            "forearm_link",
            "wrist_1_link",
            "wrist_2_link",
            "wrist_3_link",
        )
    ]
    np.testing.assert_allclose(masses, [7.369, 13.051, 3.989, 2.1, 1.98, 0.615])
    assert model.body("tool").mass[0] == pytest.approx(TOOL_MASS)
    np.testing.assert_allclose(model.body("tool").ipos, TOOL_COM)
    chassis = (
        model.body_subtreemass[model.body("carriage").id]
        - model.body_subtreemass[model.body("shoulder_link").id]
    )
    assert chassis == pytest.approx(250.0)
    # The tool is welded to the flange (no joint) as a child of the wrist-3 link.
    tool = model.body("tool").id
    assert model.body_jntnum[tool] == 0
    assert model.body_parentid[tool] == model.body("wrist_3_link").id
    assert np.all(model.body_gravcomp[1:] == 1.0)


def test_ee_site_matches_the_dh_chain(model):
    robot = mobile_ur10e()
    d = mujoco.MjData(model)
    adr = robot_qpos_addresses(model)
    ee, ft = model.site("ee_site").id, model.site("ft_site").id
    rng = np.random.default_rng(2024)
    for _ in range(25):
        q = np.r_[rng.uniform(-3.0, 3.0, 2), rng.uniform(-np.pi, np.pi, 6)]
        d.qpos[:] = 0.0
        d.qpos[adr] = q
        mujoco.mj_kinematics(model, d)
        T = robot.fk(q)
        for site in (ee, ft):
            np.testing.assert_allclose(d.site_xpos[site], T[:3, 3], rtol=0, atol=1e-9)
            np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), T[:3, :3], rtol=0, atol=1e-9)
        # base_site: the UR10e base frame on the mount plate, 0.75 m up, world orientation.
        np.testing.assert_allclose(d.site("base_site").xpos, [q[0], q[1], 0.75], atol=1e-12)
        np.testing.assert_allclose(d.site("base_site").xmat.reshape(3, 3), np.eye(3), atol=1e-12)
        # handle_site: the centre of the grip, 0.16 m out along the flange z axis.
        np.testing.assert_allclose(d.site("handle_site").xpos, T[:3, 3] + 0.16 * T[:3, 2], atol=1e-9)


def test_home_keyframe(model, data):
    robot = mobile_ur10e()
    q = data.qpos[robot_qpos_addresses(model)]
    np.testing.assert_array_equal(q[:2], 0.0)
    np.testing.assert_array_equal(data.qpos[8:], 0.0)
    np.testing.assert_array_equal(data.ctrl, 0.0)
    m = manipulability(robot, q)
    assert m >= 0.6 * 0.36
    # The end effector is in front of the robot at a working height, tool pointing down.
    T = robot.fk(q)
    shoulder = np.array([0.0, 0.0, 0.75 + 0.1807])
    reach = np.linalg.norm(T[:3, 3] - shoulder)
    assert 0.6 <= reach <= 0.9
    assert T[0, 3] > 0.5 and abs(T[1, 3]) < 0.05 and 1.0 <= T[2, 3] <= 1.3
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-6)
    # Pushing the end effector out along +x (orientation held) stretches the elbow towards 0 ...
    J = robot.jacobian(q)[:, 2:]
    qdot = np.linalg.solve(J, [1.0, 0, 0, 0, 0, 0])
    elbow = 2
    assert np.sign(qdot[elbow]) == -np.sign(q[2 + elbow])
    # ... all the way to the elbow singularity.
    qa = q.copy()
    for _ in range(2000):
        qa[2:] += 1e-3 * np.linalg.solve(robot.jacobian(qa)[:, 2:], [1.0, 0, 0, 0, 0, 0])
        if manipulability(robot, qa) < 0.02:
            break
    assert abs(qa[2 + elbow]) < 0.1
    assert abs(abs(qa[2 + 4]) - np.pi / 2) < 0.1  # the wrist stays far from its singularity


def test_gravity_compensation_holds_the_arm(model, data):
    home = data.qpos.copy()
    for _ in range(500):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos, home, atol=1e-9)


def test_velocity_servos_track_a_step_within_10_ms(model, data):
    # The arm held out horizontally: the largest inertias the shoulder servos see.
    data.qpos[:8] = [0.0, 0.0, 0.0, np.pi, 0.0, 0.0, np.pi / 2, 0.0]
    target = np.array([1.0, -1.0, 2.0, -2.0, 2.0, 3.0, -3.0, 3.0])
    data.ctrl[:8] = target
    for _ in range(5):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qvel[:8], target, rtol=0.01)


def random_wrench(rng):
    f = rng.normal(size=3)
    t = rng.normal(size=3)
    return np.r_[f * rng.uniform(0, 150) / np.linalg.norm(f), t * rng.uniform(0, 20) / np.linalg.norm(t)]


def test_no_warnings_and_no_contacts_under_random_commands(model, data):
    rng = np.random.default_rng(5)
    limited = model.actuator_ctrllimited.astype(bool)
    lo = np.where(limited, model.actuator_ctrlrange[:, 0], -np.pi)  # steering targets: +-pi
    hi = np.where(limited, model.actuator_ctrlrange[:, 1], np.pi)
    tool = model.body("tool").id
    per = round(0.1 / model.opt.timestep)
    for k in range(round(10.0 / model.opt.timestep)):
        if k % per == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
            data.xfrc_applied[tool] = random_wrench(rng)
            data.qfrc_applied[:] = 0.0
            wrench = random_wrench(rng)  # and one through the joints, as mj_applyFT gives
            mujoco.mj_applyFT(
                model, data, wrench[:3], wrench[3:], data.site("ft_site").xpos.copy(), tool, data.qfrc_applied
            )
        mujoco.mj_step(model, data)
        assert data.ncon == 0
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.sensordata).all()
    assert data.time == pytest.approx(10.0)


def expected_ft(model, data, force, torque):
    """The reading of ft_force / ft_torque for a world wrench at ft_site on a tool at rest (header)."""
    site = model.site("ft_site").id
    R = data.site_xmat[site].reshape(3, 3)
    mg = TOOL_MASS * model.opt.gravity
    return -R.T @ (force + mg), -R.T @ (torque + np.cross(R @ TOOL_COM, mg))


def apply_at_ft_site(model, data, force, torque):
    """Put a world wrench acting at ft_site into xfrc_applied of the tool (which acts at its CoM)."""
    tool = model.body("tool").id
    arm = data.site("ft_site").xpos - data.xipos[tool]
    data.xfrc_applied[tool] = np.r_[force, torque + np.cross(arm, force)]


@pytest.mark.parametrize("seed", range(4))
def test_ft_sensor_relation_with_the_tool_at_rest(seed):
    # Enormous armature: the wrench cannot accelerate the arm, so the tool stays at rest.
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    model.dof_armature[:] = 1e12
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    data.qpos[:8] = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, 6)]
    force, torque = rng.uniform(-150, 150, 3), rng.uniform(-20, 20, 3)
    mujoco.mj_kinematics(model, data)
    apply_at_ft_site(model, data, force, torque)
    mujoco.mj_forward(model, data)
    f_exp, t_exp = expected_ft(model, data, force, torque)
    np.testing.assert_allclose(data.sensor("ft_force").data, f_exp, atol=1e-6)
    np.testing.assert_allclose(data.sensor("ft_torque").data, t_exp, atol=1e-6)
    # Inverting the relation recovers the applied wrench.
    R = data.site("ft_site").xmat.reshape(3, 3)
    mg = TOOL_MASS * model.opt.gravity
    np.testing.assert_allclose(-R @ data.sensor("ft_force").data - mg, force, atol=1e-6)
    np.testing.assert_allclose(
        -R @ data.sensor("ft_torque").data - np.cross(R @ TOOL_COM, mg), torque, atol=1e-6
    )
    # With no wrench the sensor still reads the tool's weight: gravcomp does not hide it.
    data.xfrc_applied[:] = 0.0
    mujoco.mj_forward(model, data)
    f0, t0 = expected_ft(model, data, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(data.sensor("ft_force").data, f0, atol=1e-6)
    np.testing.assert_allclose(data.sensor("ft_torque").data, t0, atol=1e-6)
    assert np.linalg.norm(f0) == pytest.approx(TOOL_MASS * 9.81)
    # A wrench given through the joints (mj_applyFT into qfrc_applied) is invisible to the sensor.
    mujoco.mj_applyFT(
        model, data, force, torque, data.site("ft_site").xpos.copy(), model.body("tool").id, data.qfrc_applied
    )
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.sensor("ft_force").data, f0, atol=1e-6)
    np.testing.assert_allclose(data.sensor("ft_torque").data, t0, atol=1e-6)


def test_ft_sensor_relation_under_the_servos(model, data):
    # The real model: the servos hold the arm against a constant wrench; once the tool has stopped
    # accelerating the reading follows the same relation.
    force, torque = np.array([40.0, -60.0, 30.0]), np.array([3.0, -5.0, 2.0])
    joint_path = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, joint_path, model.key("home").id)
    for _ in range(500):
        mujoco.mj_forward(model, data)
        apply_at_ft_site(model, data, force, torque)
        mujoco.mj_step(model, data)
        mujoco.mj_forward(model, joint_path)
        joint_path.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(
            model,
            joint_path,
            force,
            torque,
            joint_path.site("ft_site").xpos.copy(),
            model.body("tool").id,
            joint_path.qfrc_applied,
        )
        mujoco.mj_step(model, joint_path)
    mujoco.mj_forward(model, data)
    apply_at_ft_site(model, data, force, torque)
    mujoco.mj_forward(model, data)
    f_exp, t_exp = expected_ft(model, data, force, torque)
    np.testing.assert_allclose(data.sensor("ft_force").data, f_exp, atol=0.01)  # [N]
    np.testing.assert_allclose(data.sensor("ft_torque").data, t_exp, atol=0.01)  # [N m]
    # The same wrench through the joints moves the arm the same way.
    np.testing.assert_allclose(joint_path.qpos, data.qpos, atol=1e-9)


def _pose(model, rng):
    """Random drawn steering and spin angles, written as the plant writes them."""
    module_bodies = np.array([model.body(f"module_{m}").id for m in MODULES])
    wheel_bodies = np.array([model.body(f"wheel_{m}").id for m in MODULES])
    pose = np.r_[rng.uniform(-np.pi, np.pi, 4), np.zeros(4)]
    spin = rng.uniform(-np.pi, np.pi, 4)
    pose_wheels(model.body_quat, module_bodies, wheel_bodies, pose, spin, 1.0)
    return pose


def test_wheel_modules_match_the_swerve_base(data):
    model = mujoco.MjModel.from_xml_path(str(SCENE))  # posed below: not the shared fixture
    data = mujoco.MjData(model)
    swerve = SwerveBase()
    positions = np.array([model.body(f"module_{m}").pos[:2] for m in MODULES])
    np.testing.assert_allclose(positions, DEFAULT_MODULE_POSITIONS)
    np.testing.assert_allclose(positions, swerve.module_positions)
    for m in MODULES:
        assert model.geom(f"tyre_{m}").size[0] == pytest.approx(swerve.wheel_radius)
    rng = np.random.default_rng(1)
    for _ in range(5):
        pose = _pose(model, rng)
        mujoco.mj_kinematics(model, data)
        for i, m in enumerate(MODULES):
            # the module turns about the vertical by its steering angle ...
            R = data.body(f"module_{m}").xmat.reshape(3, 3)
            np.testing.assert_allclose(R[:, 0], [np.cos(pose[i]), np.sin(pose[i]), 0], atol=1e-12)
            np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=1e-12)
            # ... the wheel about its axle (horizontal, across the heading) by its spin
            W = data.body(f"wheel_{m}").xmat.reshape(3, 3)
            np.testing.assert_allclose(W[:, 1], R[:, 1], atol=1e-12)
            assert np.arctan2(W[0, 2] * R[0, 0] + W[1, 2] * R[1, 0], W[2, 2]) == pytest.approx(
                np.angle(np.exp(1j * pose[4 + i])), abs=1e-9)
            # and its tyre touches the floor whatever the steering and spin
            assert data.geom(f"tyre_{m}").xpos[2] == pytest.approx(swerve.wheel_radius, abs=1e-12)


def test_drawn_wheels_change_no_dynamics():
    """Two models, one with the wheels posed at random: the same servo commands, the same motion."""
    straight = mujoco.MjModel.from_xml_path(str(SCENE))
    posed = mujoco.MjModel.from_xml_path(str(SCENE))
    _pose(posed, np.random.default_rng(3))
    runs = []
    for model in (straight, posed):
        d = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
        d.ctrl[:] = [0.4, -0.3, 0.2, -0.1, 0.3, 0.2, -0.2, 0.5]
        d.xfrc_applied[model.body("tool").id] = [5.0, -3.0, 2.0, 0.1, 0.0, -0.2]
        for _ in range(250):
            mujoco.mj_step(model, d)
            assert d.ncon == 0
        runs.append((d.qpos.copy(), d.qvel.copy(), d.sensordata.copy()))
        assert [w.number for w in d.warning] == [0] * len(d.warning)
    for a, b in zip(*runs, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)


def test_renders_from_both_cameras(model, data):
    # MUJOCO_GL=egl (tests/conftest.py) gives a headless context everywhere, CI included
    with mujoco.Renderer(model, 120, 160) as renderer:
        for camera in ("perspective", "top"):
            renderer.update_scene(data, camera=camera)
            image = renderer.render()
            assert image.shape == (120, 160, 3) and image.std() > 5


@pytest.mark.parametrize("base", ["swerve", None])
def test_the_plant_poses_the_drawn_wheels_from_the_base_model(base):
    from mm_phri_env.sim import MobileUR10ePlant

    spec = {"kind": "swerve"} if base else None
    plant = MobileUR10ePlant(base_model=spec)
    plant.reset(plant.model.key_qpos[0].copy(), np.random.default_rng(0))
    np.testing.assert_array_equal(plant.steering_angles, 0.0)
    dt, spin = 0.01, np.zeros(4)
    command = np.r_[0.3, 0.4, np.zeros(6)]
    for _ in range(40):
        executed = plant.drive(command, dt)
        if base:
            speeds = plant.base_model.wheel_speeds
            np.testing.assert_array_equal(plant.steering_angles, plant.base_model.steering_angles)
        else:  # pointed along the executed velocity, rolling at the ground speed
            heading = np.arctan2(executed[1], executed[0])
            np.testing.assert_allclose(np.cos(plant.steering_angles - heading), 1.0, atol=1e-12)
            speeds = np.full(4, np.hypot(executed[0], executed[1]) / 0.1)
        spin += speeds * dt
        np.testing.assert_allclose(plant.spin_angles, spin, rtol=1e-12)
        plant.step(5)
    for i, m in enumerate(MODULES):  # the model's bodies show them
        R = plant.data.body(f"module_{m}").xmat.reshape(3, 3)
        a = plant.steering_angles[i]
        np.testing.assert_allclose(R[:2, 0], [np.cos(a), np.sin(a)], atol=1e-12)
    plant.reset(plant.model.key_qpos[0].copy())  # straight again
    np.testing.assert_array_equal(plant.steering_angles, 0.0)
    np.testing.assert_array_equal(plant.spin_angles, 0.0)
    np.testing.assert_allclose(plant.data.body("module_fl").xmat, np.eye(3).ravel(), atol=1e-15)
