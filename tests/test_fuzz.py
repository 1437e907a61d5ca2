"""Property-based fuzz of the public API: bad or extreme input gives a named error or a finite result.

Derandomised in CI (tests/conftest.py); ``HYPOTHESIS_PROFILE=explore`` draws fresh examples.
Every call either returns finite numbers or raises a subclass of ``MMPhriError``; no
AttributeError, numba error, raw numpy message or NaN gets through.
"""

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mm_phri_env  # noqa: F401
from agents import HumanModel, sample_population
from mm_phri_env.control import AdmittanceController, AdmittanceParams, ForceTorqueSensor
from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import MMPhriError
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.kinematics.poses import pose_error
from mm_phri_env.redundancy import make_resolver, manipulability, manipulability_gradient
from mm_phri_env.redundancy.activation import activation, primary_weights
from mm_phri_env.sim import make_base_model
from mm_phri_env.tasks import make_task

ROBOTS = {"planar": planar_2p3r(), "ur10e": mobile_ur10e()}
junk = st.one_of(
    st.none(), st.booleans(), st.text(max_size=5), st.complex_numbers(allow_nan=False, max_magnitude=10),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
    st.lists(st.floats(-1e3, 1e3), max_size=9),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
finite = st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False)
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _finite(x):
    arrays = x if isinstance(x, tuple) else (x,)
    for a in arrays:
        assert np.isfinite(np.asarray(a, dtype=np.float64)).all(), a


def _call(fn, *args, **kwargs):
    try:
        out = fn(*args, **kwargs)
    except MMPhriError:
        return None
    return out


@FUZZ
@given(junk, st.sampled_from(sorted(ROBOTS)))
def test_kinematics_take_any_q(q, robot):
    r = ROBOTS[robot]
    for fn in (r.fk, r.jacobian, r.task_pose, lambda v: manipulability(r, v),
               lambda v: manipulability_gradient(r, v)):
        out = _call(fn, q)
        if out is not None:
            _finite(out)


@FUZZ
@given(st.sampled_from(sorted(ROBOTS)), st.lists(finite, min_size=8, max_size=8),
       st.lists(finite, min_size=6, max_size=6), st.sampled_from(["mpp", "pg-exp1", "pg-physical"]))
def test_resolvers_are_finite_for_finite_input_with_speed_limits(robot, q, x, preset):
    r = ROBOTS[robot]
    res = make_resolver(preset, r, limit_speed=True)
    q = np.clip(np.array(q[: r.n]), -1e3, 1e3)  # joint positions wrap; xdot may be anything
    sol = _call(res.solve, q, np.array(x[: r.n_task]))
    if sol is not None:
        _finite((sol.qdot, sol.primary, sol.secondary))
        assert np.all(np.abs(sol.qdot) <= r.qdot_max * (1 + 1e-9))


@FUZZ
@given(junk, junk, junk)
def test_named_constructors_refuse_junk(a, b, c):
    for fn in (lambda: make_resolver(a, planar_2p3r()), lambda: make_resolver("mpp", a),
               lambda: make_resolver("pg-exp1", planar_2p3r(), beta=a),
               lambda: make_task(a), lambda: make_task("random-reach", min_radius=a),
               lambda: make_base_model(a), lambda: AdmittanceParams(mass=a, damping=b),
               lambda: activation(a, beta=0.3, tau=0.7), lambda: primary_weights(a, 2, 3),
               lambda: ForceTorqueSensor(3, 0.01, noise_std=a, bias=b, cutoff_hz=c),
               lambda: HumanModel(stiffness=a), lambda: sample_population(2, a, "novice"),
               lambda: sample_population(a, 0, "novice"), lambda: pose_error(a, b)):
        out = _call(fn)
        if isinstance(out, np.ndarray):
            _finite(out)


@FUZZ
@given(junk, st.floats(-1e12, 1e12))
def test_controllers_refuse_junk_and_stay_finite(w, f):
    adm = AdmittanceController(AdmittanceParams.table3("planar"), 0.01)
    for fn in (adm.step, adm.wrench_for, ForceTorqueSensor(3, 0.01, cutoff_hz=5.0).step):
        out = _call(fn, w)
        if out is not None:
            _finite(out)
    _finite(adm.step([f, -f, f]))
    base = make_base_model("swerve")
    out = _call(base.step, w, 0.01)
    if out is not None:
        _finite(out)


ENV_KWARGS = ["resolver", "task", "wrench_scale", "sensor_noise", "sensor_bias", "sensor_cutoff_hz",
              "base_model", "reward_weights", "start", "control_dt", "sim_dt", "plant", "render_mode",
              "width", "height", "camera", "admittance", "task_kwargs", "resolver_kwargs"]


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(ENV_KWARGS), junk)
def test_env_constructors_refuse_junk(key, value):
    from mm_phri_env.envs import PlanarMMEnv

    try:  # the class itself: gym.make reads render_mode before the env sees it
        env = PlanarMMEnv(**{key: value})
    except MMPhriError:
        return
    env.reset(seed=0)
    obs, r, *_ = env.step(np.zeros(3, dtype=np.float32))
    _finite((obs, r))


@settings(max_examples=40, deadline=None)
@given(junk)
def test_env_steps_refuse_junk_actions(action):
    env = gym.make("mm_phri_env/PlanarMM-v0")
    env.reset(seed=0)
    try:
        obs, r, *_ = env.step(action)
    except MMPhriError:
        return
    _finite((obs, r))


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_resolvers_at_exact_singularities_are_finite(robot):
    r = ROBOTS[robot]
    res = make_resolver("pg-exp1", r, limit_speed=False)
    for q in (np.zeros(r.n), np.r_[np.zeros(r.n_platform), np.full(r.n_arm, np.pi)]):
        for scale in (0.0, 1e-300, 1.0, 1e100, 1e200):
            sol = res.solve(q, np.full(r.n_task, scale))
            _finite((sol.qdot, sol.manipulability, sol.gamma))


@FUZZ
@given(junk, junk)
def test_rewards_operators_tasks_and_metrics_refuse_junk(a, b):
    from agents import HumanLimb, ScriptedOperator, TrajectoryOperator
    from mm_phri_env import rewards as R
    from mm_phri_env.metrics import spectral_arc_length
    from mm_phri_env.study.config import StudyConfig
    from mm_phri_env.tasks import waypoint_path

    calls = (
        lambda: R.progress(a, b), lambda: R.platform_motion(a, 0.01), lambda: R.effort(a, 0.01),
        lambda: R.manipulability_term(a, 2.0, 0.01), lambda: R.RewardWeights.from_mapping(a),
        lambda: ScriptedOperator(a), lambda: TrajectoryOperator(position_gain=a),
        lambda: HumanLimb(gym.make("mm_phri_env/PlanarMM-v0"), effort_weight=a),
        lambda: spectral_arc_length(a, 0.01), lambda: waypoint_path(a, 0.01),
        lambda: make_task("random-reach-3d", max_height=a), lambda: make_task("waypoints", points=a),
        lambda: StudyConfig.from_mapping({"users": a}), lambda: StudyConfig.from_mapping({"seeds": a}),
    )
    for fn in calls:
        out = _call(fn)
        if isinstance(out, float | np.ndarray):
            _finite(out)


_NOWHERE = __import__("pathlib").Path(__import__("tempfile").gettempdir()) / "mm-phri-fuzz-never-written"
PLANT_ENVS = {"planar": ("mm_phri_env/PlanarMM-v0", 3), "ur10e": ("mm_phri_env/MobileUR10e-v0", 6)}
_plants: dict = {}


def _plant(robot):
    if robot not in _plants:
        env = gym.make(PLANT_ENVS[robot][0]).unwrapped
        env.reset(seed=0)
        _plants[robot] = env.plant
    return _plants[robot]


@FUZZ
@given(junk, st.sampled_from(sorted(PLANT_ENVS)))
def test_plant_methods_refuse_junk(value, robot):
    p = _plant(robot)
    n = p.robot.n
    for fn in (lambda: p.apply_wrench(value), lambda: p.drive(value, 0.01),
               lambda: p.drive(np.zeros(n), value), lambda: p.step(value),
               lambda: p.reset(value), lambda: p.reset(np.zeros(n), value)):
        out = _call(fn)
        if isinstance(out, np.ndarray):
            _finite(out)
    _finite((p.q, p.qdot, p.ee_pose))


@FUZZ
@given(junk)
def test_operators_refuse_junk_info_and_rng(value):
    from agents import ScriptedOperator, TrajectoryOperator

    env = gym.make("mm_phri_env/PlanarMM-v0")
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    for op in (ScriptedOperator(), TrajectoryOperator()):
        _call(op.reset, value)
        _call(op.reset, info, value)
        op.reset(info, np.random.default_rng(0))
        out = _call(op.act, obs, value)
        if out is not None:
            _finite(out)


@FUZZ
@given(junk, junk)
def test_metrics_and_study_api_refuse_junk(a, b):
    from mm_phri_env import metrics as M
    from mm_phri_env.study import EpisodeLog, record_episode
    from mm_phri_env.study.config import StudyConfig
    from mm_phri_env.study.runner import jobs, numeric, read_rows, run_job, run_study
    from mm_phri_env.study.summary import box_plots, mean_ci, paired, summary_markdown

    fns = [lambda f=f: f(a) for f in (M.success, M.completion_time, M.tracking_error, M.timing_error,
                                      M.platform_path_length, M.platform_share, M.effort, M.rms_jerk,
                                      M.peak_joint_speeds, M.smoothness, M.episode_metrics)]
    fns += [lambda: M.spectral_arc_length(np.ones(20), 0.01, padding=a),
            lambda: M.spectral_arc_length(np.ones(20), 0.01, amplitude_threshold=a),
            lambda: run_study(a, _NOWHERE), lambda: jobs(a, "x"), lambda: run_job(a),
            lambda: run_study(StudyConfig(), _NOWHERE, backend=a),
            lambda: run_study(StudyConfig(), _NOWHERE, workers=a if a not in (1, 2) else 0),
            lambda: numeric(a, "x"), lambda: numeric([{"x": "1"}], a), lambda: read_rows(a),
            lambda: mean_ci(a), lambda: paired(a, b), lambda: summary_markdown(a),
            lambda: box_plots(a, _NOWHERE / "b.png"), lambda: EpisodeLog.load(a),
            lambda: StudyConfig.from_toml(a), lambda: StudyConfig.from_mapping(a),
            lambda: record_episode(a, None, 0)]
    for fn in fns:
        out = _call(fn)
        if isinstance(out, float | np.ndarray):
            _finite(out)


@pytest.mark.parametrize("robot", sorted(PLANT_ENVS))
@pytest.mark.parametrize("kw", [{}, {"sensor_noise": 1e30, "sensor_cutoff_hz": 1e-3},
                                {"wrench_scale": 1e30}, {"sensor_bias": -1e300},
                                {"base_model": {"kind": "lagged", "slip_std": 1e3}}])
def test_extreme_but_valid_settings_keep_the_env_finite(robot, kw):
    env_id, n = PLANT_ENVS[robot]
    try:
        env = gym.make(env_id, **kw)
    except MMPhriError:
        return  # refused at the door with a named error: also within the rule
    env.reset(seed=0)
    signs = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])[:n]
    for k in range(40):
        obs, r, term, trunc, info = env.step((signs * (-1) ** (k // 7)).astype(np.float32))
        _finite((obs, r, info["qdot"], info["ee_pose"]))
        if term or trunc:
            env.reset(seed=k)
