import os

os.environ.setdefault("MUJOCO_GL", "egl")

import importlib

import mujoco
import numpy as np
import pytest

from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    NonFiniteInputError,
    UnknownNameError,
)
from mm_phri_env.kinematics import planar_2p3r
from mm_phri_env.sim import (
    ASSETS_DIR,
    BaseModel,
    IdealBase,
    LaggedBase,
    PlanarPlant,
    make_base_model,
)

ROBOT = planar_2p3r()
SCENES = ["planar_scene.xml", "planar_2p3r.xml"]
TIMESTEPS = [0.002, 0.005]


def wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def random_configurations(rng, count):
    lo = np.array([-3.0, -3.0, -np.pi, -np.pi, -np.pi])
    return rng.uniform(lo, -lo, size=(count, 5))


@pytest.fixture
def plant():
    return PlanarPlant()


def test_every_all_name_exists():
    mod = importlib.import_module("mm_phri_env.sim")
    for name in mod.__all__:
        assert getattr(mod, name) is not None, name


# -- the MJCF model ---------------------------------------------------------------------------------


def test_joint_names_and_ordering_match_the_dh_model(plant):
    m = plant.model
    assert tuple(m.joint(i).name for i in range(m.njnt)) == ROBOT.joint_names
    assert plant.robot.joint_names == ROBOT.joint_names
    assert list(m.jnt_qposadr) == list(range(5)) and list(m.jnt_dofadr) == list(range(5))
    assert tuple(m.actuator(i).name for i in range(m.nu)) == tuple("act_" + j for j in ROBOT.joint_names)


def test_no_joint_limits_narrower_than_the_robot(plant):
    m = plant.model
    for i in range(m.njnt):
        if m.jnt_limited[i]:
            assert m.jnt_range[i, 0] <= ROBOT.q_lower[i] and m.jnt_range[i, 1] >= ROBOT.q_upper[i]


def test_robot_geoms_make_no_contacts(plant):
    m = plant.model
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != 0:
            assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0, m.geom(g).name


def test_fk_and_jacobian_match_planar_2p3r(plant):
    m, d = plant.model, plant.data
    ee = m.site("ee_site").id
    base = m.site("base_site").id
    for q in random_configurations(np.random.default_rng(0), 64):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        T = ROBOT.fk(q)
        np.testing.assert_allclose(d.site_xpos[ee], T[:3, 3], atol=1e-9)
        R = d.site_xmat[ee].reshape(3, 3)
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-9)
        phi = np.arctan2(R[1, 0], R[0, 0])
        assert abs(wrap(phi - np.arctan2(T[1, 0], T[0, 0]))) < 1e-9
        np.testing.assert_allclose(plant.ee_pose[:2], T[:2, 3], atol=1e-9)
        assert abs(wrap(plant.ee_pose[2] - phi)) < 1e-12
        np.testing.assert_allclose(d.site_xpos[base], [q[1], q[0], 0.0], atol=1e-12)
        np.testing.assert_allclose(plant.base_position, [q[1], q[0]], atol=1e-12)

        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, jacr, ee)
        J = np.vstack([jacp, jacr])  # (6, nv), dof order equals joint order here
        np.testing.assert_allclose(J[[0, 1, 5]], ROBOT.jacobian(q)[[0, 1, 5]], atol=1e-9)
        np.testing.assert_allclose(J, ROBOT.jacobian(q), atol=1e-9)


def test_home_keyframe_is_the_paper_start(plant):
    m, d = plant.model, plant.data
    key = m.key("home").id
    assert m.key_ctrl.shape[1] == m.nu and m.key_qpos.shape[1] == m.nq
    mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(plant.ee_pose, [1.0, 1.5, np.pi / 2], atol=1e-7)


@pytest.mark.parametrize("timestep", TIMESTEPS)
@pytest.mark.parametrize("scene", SCENES)
def test_one_second_of_random_commands_runs_clean(scene, timestep):
    plant = PlanarPlant(ASSETS_DIR / scene, sim_dt=timestep)
    rng = np.random.default_rng(1)
    plant.reset(plant.model.key_qpos[0], rng)
    dt_control = 0.01
    substeps = round(dt_control / timestep)
    hi = np.array([5.0, 5.0, 10.0, 10.0, 10.0])
    for _ in range(round(1.0 / dt_control)):
        plant.drive(rng.uniform(-hi, hi), dt_control)
        plant.step(substeps)
    assert plant.time == pytest.approx(1.0)
    assert plant.warnings_count == 0
    assert np.isfinite(plant.data.qpos).all() and np.isfinite(plant.data.qvel).all()
    assert np.isfinite(plant.data.qacc).all()


# -- the plant --------------------------------------------------------------------------------------


@pytest.mark.parametrize("timestep", TIMESTEPS)
def test_constant_arm_velocity_is_tracked(timestep):
    plant = PlanarPlant(sim_dt=timestep)
    plant.reset(np.zeros(5))  # straight arm: the largest inertia about arm_r1
    cmd = np.array([0.0, 0.0, 2.0, -1.5, 3.0])
    plant.drive(cmd, 0.05)
    plant.step(round(0.05 / timestep))
    np.testing.assert_allclose(plant.qdot[2:], cmd[2:], rtol=1e-2)
    # the platform servos hold still against the swinging arm's reaction (force / kv)
    np.testing.assert_allclose(plant.qdot[:2], 0.0, atol=1e-3)


@pytest.mark.parametrize("timestep", TIMESTEPS)
def test_constant_platform_velocity_is_tracked(timestep):
    plant = PlanarPlant(sim_dt=timestep)
    plant.reset(np.zeros(5))
    cmd = np.array([0.8, -0.6, 0.0, 0.0, 0.0])
    plant.drive(cmd, 0.05)
    plant.step(round(0.05 / timestep))
    np.testing.assert_allclose(plant.qdot[:2], cmd[:2], rtol=1e-2)


def test_derived_quantities_follow_the_state_after_a_step(plant):
    rng = np.random.default_rng(2)
    plant.reset(random_configurations(rng, 1)[0], rng)
    plant.drive(np.array([0.5, -0.3, 1.0, -0.7, 0.4]), 0.01)
    plant.step(5)
    q, qdot = plant.q, plant.qdot
    T = ROBOT.fk(q)
    np.testing.assert_allclose(plant.ee_pose[:2], T[:2, 3], atol=1e-9)
    np.testing.assert_allclose(plant.ee_velocity, ROBOT.task_jacobian(q) @ qdot, atol=1e-9)
    np.testing.assert_allclose(plant.base_position, [q[1], q[0]], atol=1e-12)


def test_reset_sets_the_state_and_clears_time_and_controls(plant):
    plant.drive(np.ones(5), 0.01)
    plant.step(3)
    q0 = np.array([0.5, -1.0, 0.2, -1.1, 0.4])
    plant.reset(q0)
    np.testing.assert_array_equal(plant.q, q0)
    np.testing.assert_array_equal(plant.qdot, np.zeros(5))
    np.testing.assert_array_equal(plant.data.ctrl, np.zeros(5))
    assert plant.time == 0.0 and plant.warnings_count == 0


def test_apply_routes_the_platform_through_the_base_model_and_clips():
    plant = PlanarPlant(base_model={"kind": "lagged", "time_constant": 0.2})
    plant.reset(np.zeros(5), np.random.default_rng(0))
    cmd = np.array([1.0, -2.0, 20.0, -0.5, 0.3])
    ctrl = plant.drive(cmd, 0.01)
    lag = -np.expm1(-0.01 / 0.2)
    np.testing.assert_allclose(ctrl, [lag, -2.0 * lag, 10.0, -0.5, 0.3], rtol=1e-14)
    np.testing.assert_array_equal(plant.data.ctrl, ctrl)


def test_timestep_override():
    assert PlanarPlant(sim_dt=0.005).sim_dt == 0.005
    assert PlanarPlant().sim_dt == 0.002


# -- base models ------------------------------------------------------------------------------------


def test_ideal_base_executes_exactly():
    base = IdealBase()
    base.reset(np.random.default_rng(0))
    cmd = np.array([0.3, -0.7])
    out = base.step(cmd, 0.01)
    np.testing.assert_array_equal(out, cmd)
    assert out is not cmd


@pytest.mark.parametrize("time_constant", [0.05, 0.3, 2.0])
def test_lagged_base_step_response(time_constant):
    base = LaggedBase(time_constant=time_constant)
    base.reset(np.random.default_rng(0))
    dt = 0.01
    cmd = np.array([1.0, -2.0])
    for k in range(1, 301):
        out = base.step(cmd, dt)
        np.testing.assert_allclose(out, cmd * (1.0 - np.exp(-k * dt / time_constant)), rtol=0, atol=1e-12)


def test_lagged_base_reset_brings_it_to_rest():
    base = LaggedBase(0.1)
    base.reset()
    base.step(np.ones(2), 0.05)
    base.reset()
    assert base.velocity is None
    np.testing.assert_allclose(base.step(np.ones(2), 0.05), 1 - np.exp(-0.5), atol=1e-15)


def _slip_samples(seed, slip_std, count=20000):
    base = LaggedBase(time_constant=1e-6, slip_std=slip_std)  # the lag settles in one step
    base.reset(np.random.default_rng(seed))
    cmd = np.array([1.0, -0.5])
    return np.array([base.step(cmd, 0.01) / cmd - 1.0 for _ in range(count)])


def test_slip_is_reproducible_by_seed():
    np.testing.assert_array_equal(_slip_samples(3, 0.05, 200), _slip_samples(3, 0.05, 200))
    assert not np.array_equal(_slip_samples(3, 0.05, 200), _slip_samples(4, 0.05, 200))


def test_slip_has_the_requested_std():
    rel = _slip_samples(5, 0.05)
    np.testing.assert_allclose(rel.std(axis=0), 0.05, rtol=0.05)
    np.testing.assert_allclose(rel.mean(axis=0), 0.0, atol=0.002)


def test_make_base_model_specs():
    assert isinstance(make_base_model(None), IdealBase)
    assert isinstance(make_base_model("ideal"), IdealBase)
    lagged = make_base_model("lagged")
    assert isinstance(lagged, LaggedBase) and lagged.time_constant == 0.3 and lagged.slip_std == 0.0
    custom = make_base_model({"kind": "lagged", "time_constant": 0.2, "slip_std": 0.05})
    assert (custom.time_constant, custom.slip_std) == (0.2, 0.05)
    assert make_base_model(custom) is custom
    assert isinstance(custom, BaseModel)


# -- error paths ------------------------------------------------------------------------------------


@pytest.mark.parametrize("time_constant", [0.0, -0.1, float("nan"), float("inf")])
def test_bad_time_constant_raises(time_constant):
    with pytest.raises(InvalidParameterError, match="time_constant"):
        LaggedBase(time_constant=time_constant)


def test_negative_slip_raises():
    with pytest.raises(InvalidParameterError, match="slip_std"):
        LaggedBase(slip_std=-0.01)


def test_bad_dt_raises():
    with pytest.raises(InvalidParameterError, match="control_dt"):
        LaggedBase().step(np.zeros(2), 0.0)


def test_unknown_base_kind_raises():
    with pytest.raises(UnknownNameError, match=r"base model 'skid'.*ideal, lagged"):
        make_base_model("skid")
    with pytest.raises(UnknownNameError):
        make_base_model({"kind": "skid"})


def test_bad_base_spec_raises():
    with pytest.raises(InvalidParameterError, match="kind"):
        make_base_model({"time_constant": 0.2})
    with pytest.raises(InvalidParameterError, match="bad arguments"):
        make_base_model({"kind": "ideal", "time_constant": 0.2})
    with pytest.raises(InvalidParameterError):
        make_base_model(3)


def test_lagged_base_rejects_a_command_of_another_size():
    base = LaggedBase()
    base.step(np.zeros(2), 0.01)
    with pytest.raises(InvalidShapeError):
        base.step(np.zeros(3), 0.01)


def test_plant_rejects_bad_commands(plant):
    with pytest.raises(InvalidShapeError):
        plant.drive(np.zeros(4), 0.01)
    with pytest.raises(NonFiniteInputError):
        plant.drive(np.array([0, 0, np.nan, 0, 0]), 0.01)
    with pytest.raises(InvalidParameterError, match="control_dt"):
        plant.drive(np.zeros(5), 0.0)
    with pytest.raises(InvalidShapeError):
        plant.reset(np.zeros(3))
    with pytest.raises(InvalidParameterError, match="n_substeps"):
        plant.step(0)


def test_plant_rejects_bad_construction(tmp_path):
    with pytest.raises(InvalidParameterError, match="sim_dt"):
        PlanarPlant(sim_dt=0.0)
    with pytest.raises(InvalidParameterError, match="does not exist"):
        PlanarPlant(tmp_path / "missing.xml")
    # a copy of the robot without its end-effector site
    xml = (ASSETS_DIR / "planar_2p3r.xml").read_text().replace('<site name="ee_site"', '<site name="tip"')
    (tmp_path / "materials.xml").write_text((ASSETS_DIR / "materials.xml").read_text())
    (tmp_path / "robot.xml").write_text(xml)
    with pytest.raises(UnknownNameError, match=r"site 'ee_site'.*tip"):
        PlanarPlant(tmp_path / "robot.xml")


# -- rendering --------------------------------------------------------------------------------------


def test_top_camera_renders_the_robot(plant, tmp_path):
    from mm_phri_env.rendering import load_before_gl

    plant.reset(plant.model.key_qpos[0])
    load_before_gl()  # a GL context of our own: as a user would (see load_before_gl)
    renderer = mujoco.Renderer(plant.model, 240, 320)  # headless: MUJOCO_GL=egl (conftest)
    with renderer:
        renderer.update_scene(plant.data, camera="top")
        image = renderer.render()
    assert image.shape == (240, 320, 3)
    assert image.std() > 5.0
    # the blue links stand out against the grey floor
    blue = (image[..., 2].astype(int) - image[..., 0].astype(int)) > 60
    assert blue.sum() > 100
    Image = pytest.importorskip("PIL.Image")
    Image.fromarray(image).save(tmp_path / "planar_scene.png")


def test_load_model_gives_fresh_copies_of_the_parsed_scene_and_follows_the_file(tmp_path):
    from mm_phri_env.sim.mujoco_plant import load_model

    scene = tmp_path / "scene.xml"
    scene.write_text('<mujoco><worldbody><body><joint/><geom size="0.1" mass="2"/></body>'
                     '</worldbody></mujoco>')
    a, b = load_model(scene), load_model(scene)
    fresh = mujoco.MjModel.from_xml_path(str(scene))
    for name in ("body_mass", "body_inertia", "geom_size", "dof_damping"):
        np.testing.assert_array_equal(getattr(a, name), getattr(fresh, name))
    a.body_mass[1] = 7.0
    a.opt.timestep = 0.001
    assert b.body_mass[1] == fresh.body_mass[1] and load_model(scene).body_mass[1] == fresh.body_mass[1]
    assert load_model(scene).opt.timestep == fresh.opt.timestep  # a copy's changes stay its own
    scene.write_text('<mujoco><worldbody><body><joint/><geom size="0.1" mass="5.5"/></body>'
                     '</worldbody></mujoco>')
    assert load_model(scene).body_mass[1] == pytest.approx(5.5)  # the file changed: parsed afresh


def test_planar_plants_share_a_model_and_go_on_bit_for_bit():
    from mm_phri_env.sim import MobileUR10ePlant

    a, b, twin = PlanarPlant(), PlanarPlant(), PlanarPlant()
    q0 = np.array([0.3, -0.2, 0.4, -1.1, 0.7])
    for p in (b, twin):
        p.reset(q0)
        p.drive(np.array([0.1, 0.0, 0.2, -0.3, 0.1]), 0.01)
        p.step(5)
    before = (b.q, b.qdot, b.ee_pose, b.ee_velocity, b.data)
    assert b.share_model(a) and b.model is a.model and b.data is not before[4]
    for x, y in zip((b.q, b.qdot, b.ee_pose, b.ee_velocity), before[:4], strict=True):
        np.testing.assert_array_equal(x, y)  # the state moved to the new data as it was
    rng = np.random.default_rng(0)
    for _ in range(30):  # and it steps as its unshared twin does
        cmd = rng.uniform(-0.5, 0.5, 5)
        for p in (b, twin):
            p.drive(cmd, 0.01)
            p.step(5)
        np.testing.assert_array_equal(b.q, twin.q)
        np.testing.assert_array_equal(b.ee_velocity, twin.ee_velocity)
    a.reset(np.zeros(5))  # sharing the model shares no state
    np.testing.assert_array_equal(b.q, twin.q)

    class OwnPlanar(PlanarPlant):
        """A subclass may write its model: it does not inherit the right to share one."""

    refused = [(PlanarPlant(sim_dt=0.005), a), (OwnPlanar(), OwnPlanar()),
               (PlanarPlant(scene_path=ASSETS_DIR / "planar_2p3r.xml"), a),
               (MobileUR10ePlant(), MobileUR10ePlant())]
    for p, other in refused:
        model = p.model
        assert p.share_model(other) is False and p.model is model
