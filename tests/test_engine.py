"""The step engine: bitwise the reference path's episodes, on one row and many, and taken only when it may."""

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from agents.trajectory import TrajectoryOperator
from mm_phri_env.control import AdmittanceController, ForceTorqueSensor
from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import InvalidParameterError, NonFiniteInputError
from mm_phri_env.redundancy import make_resolver
from mm_phri_env.redundancy.base import Resolver
from mm_phri_env.rewards import REWARD_KEYS
from mm_phri_env.sim.base_models import BaseModel
from mm_phri_env.tasks import RandomReachTask
from mm_phri_env.tasks.reach_3d import RandomReach3DTask

PLANAR, UR10E = "mm_phri_env/PlanarMM-v0", "mm_phri_env/MobileUR10e-v0"
NOISY = {"sensor_noise": 2.0, "sensor_bias": 0.5, "sensor_cutoff_hz": 15.0}
CASES = [
    (PLANAR, {"task": "random-reach", **NOISY, "base_model": {"kind": "lagged", "slip_std": 0.1}}),
    (PLANAR, {"task": "random-reach", "resolver": "mpp", "base_model": "ideal"}),
    (PLANAR, {"task": "paper-rectangle", **NOISY, "base_model": "swerve"}),
    (UR10E, {"task": "random-reach-3d", **NOISY}),  # the swerve base
    (UR10E, {"task": "random-reach-3d", **NOISY, "base_model": {"kind": "lagged", "slip_std": 0.1}}),
    (UR10E, {"task": "random-reach-3d", "resolver": "mpp", "base_model": "ideal"}),
]
STEP_KEYS = ("manipulability", "gamma", "qdot", "q", "q_velocity", "ee_pose", "ee_velocity", "target",
             "tracking_error", "path_error", "progress", "is_success", "step", "xdot", "wrench",
             "measured_wrench", "sensed_wrench", "task_scale", "primary", "secondary", "unrecoverable")


def _same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same(a[k], b[k])
    else:
        assert type(a) is type(b) or (isinstance(a, np.ndarray) and isinstance(b, np.ndarray))
        np.testing.assert_array_equal(a, b)


def _episodes(env_id, fast, kwargs, steps, actions=None, operator=False, horizon=60):
    """The whole record of ``steps`` steps with resets, and the components' final states."""
    env = gym.make(env_id, compiled=fast, max_episode_steps=horizon, **kwargs)
    u = env.unwrapped
    assert u.compiled is fast, u.compile_refusal
    rng = np.random.default_rng(11)
    record = []
    obs, info = env.reset(seed=5)
    info = episode_info(env, info)
    op = TrajectoryOperator() if operator else None
    if op is not None:
        op.reset(info)
    record.append(obs)
    ends = 0
    for k in range(steps):
        if op is not None:
            a = op.act(obs, info).astype(np.float32)
        elif actions is not None:
            a = actions[k]
        else:
            a = rng.uniform(-1.3, 1.3, env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        assert set(STEP_KEYS) <= set(info) and set(REWARD_KEYS) <= set(info)
        record.append((obs, r, term, trunc, {k: info[k] for k in (*STEP_KEYS, *REWARD_KEYS)}))
        if term or trunc:
            ends += 1
            obs, info = env.reset()
            info = episode_info(env, info)
            if op is not None:
                op.reset(info)
            record.append(obs)
    bm = u.plant.base_model
    state = {
        "filter": u.sensor._state, "adm_x": u.admittance.position, "adm_v": u.admittance.velocity,
        "task": np.array([u.task._reached, u.task._step]), "progress": u._progress,
        "ctrl": u.plant.data.ctrl.copy(), "qpos": u.plant.data.qpos.copy(),
        "body_quat": u.plant.model.body_quat.copy(),
        "xfrc": u.plant.data.xfrc_applied.copy(), "trace": np.array(u._trace),
        "obs": u._get_obs(), "rng": np.array(list(str(u.np_random.bit_generator.state)), dtype="U1"),
    }
    for name in ("velocity", "steering_angles", "wheel_speeds"):
        value = getattr(bm, name, None)
        if value is not None:
            state[name] = value
    return record, state, ends


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_the_engine_gives_the_reference_paths_episodes_bitwise(env_id, kwargs):
    fast, fast_state, ends = _episodes(env_id, True, kwargs, 200)
    slow, slow_state, _ = _episodes(env_id, False, kwargs, 200)
    assert ends >= 2  # several resets in the record
    _same_records(fast, slow)
    _same(fast_state, slow_state)


def _same_records(fast, slow):
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow, strict=True):
        if isinstance(a, tuple):
            _same(a[0], b[0])
            assert a[1:4] == b[1:4] and type(a[1]) is type(b[1]) is float
            _same(a[4], b[4])
        else:
            _same(a, b)


@pytest.mark.parametrize("env_id", [PLANAR, UR10E])
def test_episodes_that_end_in_success_agree_too(env_id):
    kwargs = {"task": "random-reach" if env_id == PLANAR else "random-reach-3d", **NOISY}
    steps = 900 if env_id == PLANAR else 1400  # the operator completes the first reach by then
    fast, _, _ = _episodes(env_id, True, kwargs, steps, operator=True, horizon=2000)
    slow, _, _ = _episodes(env_id, False, kwargs, steps, operator=True, horizon=2000)
    successes = [s for s in fast if isinstance(s, tuple) and s[4]["is_success"]]
    assert successes, "the operator should complete a reach"
    for a, b in zip(fast, slow, strict=True):
        if isinstance(a, tuple):
            assert a[1:4] == b[1:4]
            _same(a[4], b[4])
        else:
            _same(a, b)


@pytest.mark.parametrize("env_id", [PLANAR, UR10E])
def test_task_velocities_beyond_the_kernels_range_take_the_same_safe_scale(env_id):
    # on the UR10e such a wrench goes into MuJoCo too (which resets the diverged simulation);
    # the planar robot's ideal transducer keeps it in the controller, where the safe scale acts
    t = 3 if env_id == PLANAR else 6
    kwargs = {"task": "random-reach" if env_id == PLANAR else "random-reach-3d",
              "wrench_scale": np.full(t, 1e200)}
    actions = np.random.default_rng(2).uniform(-1, 1, (20, t)).astype(np.float32)
    fast, _, _ = _episodes(env_id, True, kwargs, 20, actions)
    slow, _, _ = _episodes(env_id, False, kwargs, 20, actions)
    for a, b in zip(fast, slow, strict=True):
        if isinstance(a, tuple):
            if env_id == PLANAR:
                assert a[4]["task_scale"] < 1e-100  # the speed limit scaled the huge command down
            _same(a[4], b[4])
    if env_id == PLANAR:
        # without speed limiting the joint speeds reach 1e198: the platform term stays finite
        # (measured at a safe scale), and the same on both paths and in the vector env
        free = {**kwargs, "resolver_kwargs": {"limit_speed": False}}
        fast, _, _ = _episodes(env_id, True, free, 20, actions)
        slow, _, _ = _episodes(env_id, False, free, 20, actions)
        vec = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **free)
        vec.reset(seed=5)
        assert len(fast) == len(slow)
        checked = 0
        for k, (a, b) in enumerate(zip(fast[1:], slow[1:], strict=False)):
            if not isinstance(a, tuple):
                break  # the first episode ended: the vector env would reset on its next step
            assert np.isfinite(a[1]) and np.abs(a[4]["qdot"]).max() > 1e150
            assert a[1:4] == b[1:4]
            _same(a[4], b[4])
            _, rew, _, _, info = vec.step(actions[k][None])
            assert rew[0] == a[1]
            assert info["reward_platform"][0] == a[4]["reward_platform"]
            checked = k + 1
        assert checked >= 1
    # a state that is not finite (a diverged simulation) gets the resolver's refusal on both paths
    errors = []
    for compiled in (True, False):
        env = gym.make(env_id, compiled=compiled, task=kwargs["task"]).unwrapped
        env.reset(seed=0)
        env._q = np.full(env.robot.n, np.nan)
        with pytest.raises(NonFiniteInputError, match="q or xdot contains NaN or inf") as err:
            env.step(np.ones(t, dtype=np.float32))
        errors.append(str(err.value))
    assert errors[0] == errors[1]


@pytest.mark.parametrize("env_id", [PLANAR, UR10E])
def test_bad_actions_get_the_same_errors_and_draw_nothing(env_id):
    kwargs = {"task": "random-reach" if env_id == PLANAR else "random-reach-3d", **NOISY,
              "base_model": {"kind": "lagged", "slip_std": 0.1}}
    t = 3 if env_id == PLANAR else 6
    runs = []
    for compiled in (True, False):
        env = gym.make(env_id, compiled=compiled, **kwargs).unwrapped
        env.reset(seed=1)
        messages = []
        for bad in (np.full(t, np.nan), np.r_[np.inf, np.zeros(t - 1)], np.zeros(t + 1), "push"):
            with pytest.raises((NonFiniteInputError, ValueError, TypeError)) as err:
                env.step(bad)
            messages.append(str(err.value))
        obs = env.step(np.full(t, 0.3))[0]  # the refused actions drew no noise and no slip
        runs.append((messages, obs))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


class _OwnResolver(Resolver):
    name = "own"

    def solve_rows(self, q, xdot):
        return make_resolver("mpp", self.robot).solve_rows(q, xdot)


class _OwnTask(RandomReachTask):
    def step(self, ee_pose, ee_velocity=None):
        return super().step(ee_pose)  # no settling speed: done once inside the tolerance


class _OwnTask3D(RandomReach3DTask):
    def step(self, ee_pose, ee_velocity=None):
        return super().step(ee_pose)


class _OwnBase(BaseModel):
    def step_unchecked(self, command, control_dt):
        return 0.5 * command


def test_a_plant_of_another_kind_or_compiled_false_takes_the_reference_path():
    made = {
        "plant": gym.make(PLANAR, plant="kinematic"),
        "compiled": gym.make(PLANAR, compiled=False),
    }
    for what, env in made.items():
        u = env.unwrapped
        assert not u.compiled and what.split()[0] in u.compile_refusal.lower()
        assert "physics" not in u.python_stages and "task" in u.python_stages
        env.reset(seed=0)
        info = env.step(env.action_space.sample())[4]
        assert "python_stages" not in info  # on the env: every info value is numeric
    # the built-in components with their settings changed still take it
    assert gym.make(UR10E, resolver="pg-physical", task="edge-and-back",
                    base_model={"kind": "swerve", "slow_while_steering": True}).unwrapped.compiled
    with pytest.raises(InvalidParameterError, match="compiled must be True or False"):
        gym.make(PLANAR, compiled="yes")


OWN_CASES = [  # a resolver or a base model of a user's own: only its stage runs in Python
    (PLANAR, {"task": "random-reach", **NOISY, "base_model": {"kind": "lagged", "slip_std": 0.1},
              "resolver": "own"}, ("resolver", "speed_limits")),
    (UR10E, {"task": "random-reach-3d", **NOISY, "resolver": "own"}, ("resolver", "speed_limits")),
    (PLANAR, {"task": "random-reach", **NOISY, "base_model": "own"}, ("base_model",)),
    (UR10E, {"task": "random-reach-3d", **NOISY, "base_model": "own"}, ("base_model",)),
    (UR10E, {"task": "random-reach-3d", "resolver": "own", "base_model": "own"},
     ("resolver", "speed_limits", "base_model")),
    (PLANAR, {"task": "own", **NOISY, "base_model": {"kind": "lagged", "slip_std": 0.1}},
     ("task",)),
    (UR10E, {"task": "own", **NOISY}, ("task",)),
]


def _own(env_id, kwargs):
    """``kwargs`` with "own" replaced by instances of the user's classes above."""
    from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r

    robot = planar_2p3r() if env_id == PLANAR else mobile_ur10e()
    kw = dict(kwargs)
    if kw.get("resolver") == "own":
        kw["resolver"] = _OwnResolver(robot)
    if kw.get("base_model") == "own":
        kw["base_model"] = _OwnBase()
    if kw.get("task") == "own":
        kw["task"] = _OwnTask() if env_id == PLANAR else _OwnTask3D()
    return kw


@pytest.mark.parametrize(("env_id", "kwargs", "stages"), OWN_CASES)
def test_a_users_own_component_runs_only_its_stage_in_python_with_the_same_episodes(
        env_id, kwargs, stages):
    kw = _own(env_id, kwargs)
    env = gym.make(env_id, **kw).unwrapped
    assert env.compiled and env.python_stages == stages, env.compile_refusal
    env.reset(seed=1)
    env.step(env.action_space.sample())
    assert env.python_stages == stages
    fast, fast_state, ends = _episodes(env_id, True, kw, 150)
    slow, slow_state, _ = _episodes(env_id, False, kw, 150)
    assert ends >= 1
    _same_records(fast, slow)
    _same(fast_state, slow_state)


def test_a_refused_step_draws_what_the_reference_path_draws_and_leaves_the_state_at_rest():
    # the solve refuses (the joint speeds do not fit in a float): no slip is drawn on either path,
    # so the next episode (reset without a seed) is the same
    kwargs = {"task": "random-reach", "base_model": {"kind": "lagged", "slip_std": 0.1},
              "resolver_kwargs": {"limit_speed": False}, "wrench_scale": np.full(3, 1e308),
              "admittance": {"mass": [1e-3] * 3, "damping": [1.0] * 3}}
    after = []
    for compiled in (True, False):
        env = gym.make(PLANAR, compiled=compiled, **kwargs).unwrapped
        env.reset(seed=1)
        with pytest.raises(NonFiniteInputError, match="do not fit in a float"):
            env.step(np.ones(3))
        # the lag at rest: made on the first command (reference) or at the reset (the engine)
        v = env.plant.base_model.velocity
        assert v is None or not v.any()
        env.reset()
        after.append(env.episode_info["reference"]["pose"])
    np.testing.assert_array_equal(after[0], after[1])
    # a refused action leaves the filter and the lag unstarted on both paths
    for compiled in (True, False):
        env = gym.make(PLANAR, compiled=compiled).unwrapped
        env.reset(seed=1)
        with pytest.raises(NonFiniteInputError):
            env.step(np.full(3, np.nan))
        state, v = env.sensor._state, env.plant.base_model.velocity
        assert state is None or np.array_equal(state, env.sensor.bias)  # settled on the bias
        assert v is None or not v.any()


def test_settings_changed_mid_episode_take_effect_at_the_next_reset():
    # the engine reads the slip (like the other settings) when it binds at reset: switching
    # it off mid-episode must not make the kernel read a draw it did not get
    runs = []
    for compiled in (True, False):
        env = gym.make(PLANAR, compiled=compiled,
                       base_model={"kind": "lagged", "slip_std": 0.3}).unwrapped
        env.reset(seed=3)
        env.step(np.ones(3))
        env.plant.base_model.slip_std = 0.0
        assert np.isfinite(env.step(np.ones(3))[4]["qdot"]).all()
        env.reset(seed=4)  # from here both paths use the new value
        runs.append([env.step(np.full(3, 0.2))[0] for _ in range(5)])
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


def test_a_component_swapped_between_episodes_is_seen_at_reset():
    env = gym.make(PLANAR).unwrapped
    env.reset(seed=0)
    assert env.compiled and env.python_stages == ()
    env.task = _OwnTask()
    env.reset(seed=0)
    assert env.compiled and env.python_stages == ("task",)
    env.step(np.zeros(3))
    from mm_phri_env.sim.kinematic_plant import KinematicPlant

    env.plant = KinematicPlant(env.robot)
    env.reset(seed=0)
    assert not env.compiled and "plant" in env.compile_refusal
    env.step(np.zeros(3))
    # a swerve base whose module count differs from the UR10e's drawn wheels runs the plant's
    # own drive (which refuses to draw it)
    ur = gym.make(UR10E, base_model={"kind": "swerve",
                                     "module_positions": [[0.4, 0.25], [-0.4, 0.25], [0, -0.3]]})
    assert ur.unwrapped.compiled and ur.unwrapped.python_stages == ("base_model",)


def test_a_built_in_base_model_swapped_between_episodes_is_stepped_as_itself():
    from mm_phri_env.sim.base_models import LaggedBase

    swapped = gym.make(PLANAR, base_model="ideal").unwrapped
    swapped.reset(seed=0)
    swapped.plant.base_model = LaggedBase(time_constant=0.3)
    built = gym.make(PLANAR, base_model={"kind": "lagged", "time_constant": 0.3}).unwrapped
    for env in (swapped, built):
        env.reset(seed=3)
        assert env.compiled
    for _ in range(20):
        a = np.array([0.8, -0.4, 0.1])
        np.testing.assert_array_equal(swapped.step(a)[0], built.step(a)[0])


class _DoublingSensor(ForceTorqueSensor):
    def step_unchecked(self, wrench):
        return 2.0 * super().step_unchecked(wrench)


class _SlowAdmittance(AdmittanceController):
    def step_unchecked(self, wrench):
        return 0.5 * super().step_unchecked(wrench)


@pytest.mark.parametrize("env_id", [PLANAR, UR10E])
@pytest.mark.parametrize("which", ["sensor", "admittance", "both"])
def test_a_sensor_or_admittance_of_ones_own_runs_only_its_stage_in_python(env_id, which):
    import copy

    kwargs = {"task": "random-reach" if env_id == PLANAR else "random-reach-3d", **NOISY,
              "base_model": {"kind": "lagged", "slip_std": 0.1}}
    envs = []
    for fast in (True, False):
        env = gym.make(env_id, compiled=fast, max_episode_steps=60, **kwargs)
        u = env.unwrapped
        if which in ("sensor", "both"):
            u.sensor = copy.deepcopy(u.sensor)
            u.sensor.__class__ = _DoublingSensor
        if which in ("admittance", "both"):
            u.admittance = copy.deepcopy(u.admittance)
            u.admittance.__class__ = _SlowAdmittance
        env.reset(seed=4)
        envs.append(env)
    fast_env, slow_env = envs
    stages = {"sensor": ("ft_sensor",), "admittance": ("admittance",),
              "both": ("ft_sensor", "admittance")}[which]
    assert fast_env.unwrapped.compiled and fast_env.unwrapped.python_stages == stages
    assert not slow_env.unwrapped.compiled
    rng = np.random.default_rng(8)
    ends = 0
    for _ in range(150):
        a = rng.uniform(-1.2, 1.2, fast_env.action_space.shape)
        out = [e.step(a) for e in envs]
        for x, y in zip(out[0][:4], out[1][:4], strict=True):
            np.testing.assert_array_equal(x, y)
        for key in STEP_KEYS:
            np.testing.assert_array_equal(out[0][4][key], out[1][4][key])
        if which != "admittance":
            assert np.any(out[0][4]["sensed_wrench"] != 0)
        if out[0][2] or out[0][3]:
            ends += 1
            for e in envs:
                e.reset()
    assert ends >= 1
    np.testing.assert_array_equal(fast_env.unwrapped.admittance.velocity,
                                  slow_env.unwrapped.admittance.velocity)


def test_the_packed_settings_read_back_by_name():
    """pack_settings' layout and the kernels' named readers agree, field by field."""
    from mm_phri_env.envs._step_kernels import float_settings, int_settings, pack_settings

    t, n, nw = 6, 9, 4
    rng = np.random.default_rng(0)
    fields = [rng.normal(size=k) for k in (t, 3, t)]
    coefficients = rng.normal(size=(6, t))
    sw, lower, upper = rng.normal(size=6), rng.normal(size=n), rng.normal(size=n)
    scalars = (0.3, 0.2, 0.05, 0.11, 0.01)
    ids = [np.arange(4) + 1, np.arange(n) + 10, np.arange(nw) + 30, np.arange(nw) + 40]
    fstat, istat = pack_settings(*fields, coefficients, sw, lower, upper, scalars, (1, 3, 2, 1, nw),
                                 *ids)
    got = float_settings(fstat, t, n)
    for want, have in zip([*fields, coefficients, sw, lower, upper, *scalars], got, strict=True):
        np.testing.assert_array_equal(have, want)
    ft, n_p, kind, drawn, *got_ids = int_settings(istat, n)
    assert (ft, n_p, kind, drawn) == (True, 3, 2, True)
    for want, have in zip(ids, got_ids, strict=True):
        np.testing.assert_array_equal(have, want)


def test_the_engine_and_the_vector_env_read_no_other_objects_private_attributes():
    # each component hands over its settings and state through its own public methods; a
    # ``x._name`` on anything but ``self`` in these modules would be a component's insides
    import ast
    from pathlib import Path

    root = Path(__file__).parents[1] / "mm_phri_env" / "envs"
    found = []
    for name in ("engine.py", "_step_kernels.py", "vector.py"):
        for node in ast.walk(ast.parse((root / name).read_text())):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")
                    and not (isinstance(node.value, ast.Name) and node.value.id == "self")):
                found.append(f"{name}:{node.lineno} {ast.unparse(node)}")
    assert found == []


def test_the_engine_refuses_an_array_it_cannot_address():
    from mm_phri_env.envs.engine import _address
    from mm_phri_env.exceptions import MMPhriError

    with pytest.raises(MMPhriError, match="'filter' slot needs a C-contiguous float64 array"):
        _address(np.zeros((3, 2))[:, 0], np.float64, "filter")
    with pytest.raises(MMPhriError, match="'counts' slot needs a C-contiguous int64 array"):
        _address(np.zeros(2, dtype=np.int32), np.int64, "counts")
    assert _address(np.zeros(3), np.float64, "filter") > 0


def test_one_row_and_many_rows_of_the_engine_step_alike_with_a_task_of_ones_own():
    # a task whose step is its own runs in Python between the compiled state and finish stages,
    # on the single env's one row and on the vector env's rows alike
    class OwnTask(RandomReachTask):
        def step(self, ee_pose, ee_velocity=None):
            return super().step(ee_pose, ee_velocity)

    n = 3
    vec = gym.make_vec(PLANAR, num_envs=n, vectorization_mode="vector_entry_point",
                       max_episode_steps=30).unwrapped
    singles = [gym.make(PLANAR, max_episode_steps=30).unwrapped for _ in range(n)]
    for e in (*vec.envs, *singles):
        e.task = OwnTask()
    vec.reset(seed=[3, 4, 5])
    for i, s in enumerate(singles):
        s.reset(seed=3 + i)
    assert vec.engine is not None and vec.python_stages == ("task",)
    assert singles[0].engine is not None and singles[0].python_stages == ("task",)
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-1, 1, (n, 3))
        obs, rew, term, _, info = vec.step(a)
        for i, s in enumerate(singles):
            o, r, t, _, inf = s.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rew[i] == r and term[i] == t
            np.testing.assert_array_equal(info["target"][i], inf["target"])


def test_rows_whose_resolvers_differ_in_their_settings_are_not_solved_with_one_of_them():
    # a compiled resolver's parameters are part of the rows' settings: sub-envs whose resolvers
    # differ step each on its own, so every row equals its single env
    from mm_phri_env.kinematics import planar_2p3r

    kw = {"task": "random-reach"}
    vec = gym.make_vec(PLANAR, num_envs=2, vectorization_mode="vector_entry_point", **kw).unwrapped
    singles = [gym.make(PLANAR, **kw).unwrapped for _ in range(2)]
    for env in (vec.envs[1], singles[1]):
        env.resolver = make_resolver("pg-exp1", planar_2p3r(), secondary_gain=5.0)
    vec.reset(seed=[1, 2])
    for i, env in enumerate(singles):
        env.reset(seed=1 + i)
    assert vec.engine is None  # not one engine for both
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-1, 1, (2, 3))
        obs = vec.step(a)[0]
        for i, env in enumerate(singles):
            np.testing.assert_array_equal(obs[i], env.step(a[i])[0])


def test_the_engine_draws_the_noise_when_the_sensor_does():
    # the sensor's own flag decides whether it draws; changing its noise between episodes must
    # not make the engine draw where the sensor does not (the generator's stream would shift)
    for start, new in ((1.0, 0.0), (0.0, 1.0)):
        outs = []
        for compiled in (True, False):
            env = gym.make(PLANAR, task="random-reach", sensor_noise=start, compiled=compiled,
                           base_model={"kind": "lagged", "slip_std": 0.1}).unwrapped
            env.reset(seed=0)
            env.sensor.noise_std = np.full(3, new)
            env.reset(seed=1)
            run = [env.step(np.full(3, 0.4))[0] for _ in range(10)]
            env.reset()
            outs.append((np.array(run), env.episode_info["reference"]["pose"][-1]))
        np.testing.assert_array_equal(outs[0][0], outs[1][0])
        np.testing.assert_array_equal(outs[0][1], outs[1][1])


def test_a_task_whose_path_is_float32_runs_on_the_engine():
    class Float32Reach(RandomReachTask):
        def _draw(self, robot, control_dt, rng):
            q, ref = super()._draw(robot, control_dt, rng)
            return q, ref._replace(pose=ref.pose.astype(np.float32))

    outs = []
    for compiled in (True, False):
        env = gym.make(PLANAR, task=Float32Reach(), compiled=compiled).unwrapped
        env.reset(seed=2)
        outs.append(np.array([env.step(np.full(3, 0.3))[0] for _ in range(10)]))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_a_copied_vector_env_steps_on_after_a_setting_changed_mid_episode():
    import copy

    kw = {"task": "random-reach", "base_model": {"kind": "lagged", "slip_std": 0.3},
          "sensor_noise": 1.0}
    vec = gym.make_vec(PLANAR, num_envs=2, vectorization_mode="vector_entry_point", **kw).unwrapped
    vec.reset(seed=1)
    for _ in range(3):
        vec.step(np.full((2, 3), 0.5))
    vec.envs[1].plant.base_model.slip_std = 0.0  # read at the next reset, by both
    twin = copy.deepcopy(vec)
    for _ in range(3):
        np.testing.assert_array_equal(twin.step(np.full((2, 3), 0.5))[0],
                                      vec.step(np.full((2, 3), 0.5))[0])


def test_a_refused_solve_leaves_every_row_alike_whether_solved_in_the_pass_or_batched():
    kw = {"task": "random-reach", "resolver_kwargs": {"limit_speed": False},
          "wrench_scale": np.full(3, 1e308), "admittance": {"mass": [1e-3] * 3, "damping": [1.0] * 3}}
    states = []
    for in_pass in (True, False):
        vec = gym.make_vec(PLANAR, num_envs=3, vectorization_mode="vector_entry_point",
                           **kw).unwrapped
        vec.reset(seed=0)
        vec.engine.solve_in_pass = in_pass
        a = np.full((3, 3), 1e-300)
        a[0] = 1.0  # row 0's joint speeds do not fit in a float
        with pytest.raises(NonFiniteInputError, match="do not fit in a float"):
            vec.step(a)
        states.append([(e.sensor._state.copy(), e.admittance.velocity.copy(),
                        e.plant.data.qpos.copy()) for e in vec.envs])
    for one, other in zip(*states, strict=True):
        for x, y in zip(one, other, strict=True):
            np.testing.assert_array_equal(x, y)
    assert np.abs(states[0][2][0]).max() > 0  # row 2's controllers advanced, as batched


def test_components_built_for_another_robot_are_refused_by_name():
    from mm_phri_env.exceptions import InvalidShapeError

    env = gym.make(PLANAR).unwrapped
    env.sensor = ForceTorqueSensor(1, env.control_dt)
    with pytest.raises(InvalidShapeError, match=r"the sensor's bias must have shape \(3,\)"):
        env.reset(seed=0)
