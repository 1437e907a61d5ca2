"""The resolver interface: a resolver of a user's own, by name, in the env, the vector env and a study."""

import re
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    InvalidTypeError,
    NonFiniteInputError,
    UnknownNameError,
)
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.redundancy import (
    Resolver,
    Solution,
    limit_speeds,
    make_resolver,
    register_resolver,
    resolver_names,
    unregister_resolver,
)

README = Path(__file__).parents[1] / "README.md"
PLANAR = "mm_phri_env/PlanarMM-v0"


def _readme_example(name: str) -> str:
    text = README.read_text(encoding="utf-8")
    found = re.search(rf"<!-- example: {name} -->\n```python\n(.*?)```", text, re.S)
    assert found, f"README has no example {name!r}"
    return found.group(1)


@pytest.fixture
def dls(tmp_path):
    """The README's damped-least-squares resolver, written to a file and imported from it."""
    from mm_phri_env.study.config import import_modules

    path = tmp_path / "my_dls.py"
    path.write_text(_readme_example("dls"), encoding="utf-8")
    import_modules([str(path)])
    yield path
    unregister_resolver("dls-fixed")
    for key in [k for k in sys.modules if k.startswith("_mm_phri_study_import_my_dls")]:
        del sys.modules[key]


def test_the_readme_resolver_is_damped_least_squares(dls):
    robot = planar_2p3r()
    r = make_resolver("dls-fixed", robot, damping=0.1)
    assert "dls-fixed" in resolver_names() and r.damping == 0.1
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, (7, robot.n))
    x = rng.uniform(-0.2, 0.2, (7, robot.n_task))
    sol = r.solve(q, x)
    for i in range(7):  # the closed form, row by row
        J = robot.task_jacobian(q[i])
        expect = J.T @ np.linalg.solve(J @ J.T + 0.01 * np.eye(3), x[i])
        np.testing.assert_allclose(sol.qdot[i], expect, rtol=1e-12, atol=1e-15)
    # what solve fills: m from the robot's model, γ neutral, no null-space part, no scaling
    from mm_phri_env.redundancy import manipulability

    np.testing.assert_allclose(sol.manipulability, manipulability(robot, q), rtol=1e-12)
    assert np.all(sol.gamma == 0.5) and np.all(sol.scale == 1.0)
    np.testing.assert_array_equal(sol.primary, sol.qdot)
    np.testing.assert_array_equal(sol.secondary, np.zeros_like(sol.qdot))
    one = r.solve(q[0], x[0])  # unbatched input, unbatched result
    assert one.qdot.shape == (robot.n,) and np.ndim(one.manipulability) == 0
    with pytest.raises(NonFiniteInputError, match="sample 2"):
        r.solve(np.where(np.arange(7)[:, None] == 2, np.nan, q), x)
    with pytest.raises(InvalidShapeError):
        r.solve(q[:, :3], x)


def test_the_speed_stage_applies_to_any_resolver_and_is_the_kernels_to_the_bit(dls):
    robot = planar_2p3r()
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, (64, robot.n))
    x = rng.uniform(-3, 3, (64, robot.n_task))  # fast enough that most rows are limited
    free = make_resolver("dls-fixed", robot).solve(q, x)
    held = make_resolver("dls-fixed", robot, limit_speed=True).solve(q, x)
    qmax = robot.qdot_max
    assert np.all(np.abs(held.qdot) <= qmax * (1 + 1e-12))
    assert (held.scale < 1).mean() > 0.5
    np.testing.assert_allclose(held.qdot, free.qdot * held.scale[:, None], rtol=1e-14)
    # the compiled family fuses the same stage into its kernel: unlimited rows, staged in numpy,
    # equal the kernel's own limited result bit for bit (both robots, the batched kernel too)
    for rb, name in ((planar_2p3r(), "pg-exp1"), (mobile_ur10e(), "pg-physical")):
        for N in (5, 300):
            q = rng.uniform(-1, 1, (N, rb.n))
            x = rng.uniform(-2, 2, (N, rb.n_task))
            plain = make_resolver(name, rb).solve_rows(q, x)
            staged = limit_speeds(plain.qdot, plain.primary, plain.secondary, rb.qdot_max)
            fused = make_resolver(name, rb, limit_speed=True).solve(q, x)
            assert (fused.scale < 1).any()
            for a, b in zip(staged, (fused.qdot, fused.primary, fused.secondary, fused.scale),
                            strict=True):
                np.testing.assert_array_equal(a, b)


def test_the_readme_resolver_runs_in_the_env_and_the_vector_env_by_name(dls):
    env = gym.make(PLANAR, resolver="dls-fixed", task="random-reach", max_episode_steps=40)
    u = env.unwrapped
    assert type(u.resolver).__name__ == "DampedLeastSquares" and u.resolver.limit_speed
    assert u.compiled and u.python_stages == ("resolver", "speed_limits")  # its stage alone
    n = 3
    vec = gym.make_vec(PLANAR, num_envs=n, vectorization_mode="vector_entry_point", resolver="dls-fixed",
                       task="random-reach", max_episode_steps=40)
    singles = [gym.make(PLANAR, resolver="dls-fixed", task="random-reach", max_episode_steps=40)
               for _ in range(n)]
    obs, _ = vec.reset(seed=5)
    for i, s in enumerate(singles):
        np.testing.assert_array_equal(obs[i], s.reset(seed=5 + i)[0])
    rng = np.random.default_rng(2)
    for _ in range(25):
        a = rng.uniform(-0.5, 0.5, (n, 3)).astype(np.float32)
        obs, rew, term, trunc, info = vec.step(a)
        for i, s in enumerate(singles):
            o, r, *_ = s.step(a[i])
            # the batched numpy solve may round differently from one row at a time
            np.testing.assert_allclose(obs[i], o, rtol=1e-6, atol=1e-9)
            assert np.isfinite(o).all()


def test_a_study_names_the_readme_resolver_in_its_worker_processes(dls, tmp_path):
    from mm_phri_env.study.config import StudyConfig
    from mm_phri_env.study.runner import run_study

    config = StudyConfig(resolvers=("mpp", "dls-fixed"), tasks=("random-reach",), profiles=(),
                         imports=(str(dls),), seeds=(0,), max_seconds=2.0, save_episodes=0)
    rows = run_study(config, tmp_path / "study", workers=2, progress=False)
    assert sorted(r["resolver"] for r in rows) == ["dls-fixed", "mpp"]
    assert all(np.isfinite(float(r["tracking_rms"])) and int(r["steps"]) == 200 for r in rows)
    with pytest.raises(InvalidParameterError, match=r"study import .*nothing\.py"):
        StudyConfig(resolvers=("mpp",), imports=(str(tmp_path / "nothing.py"),))


def test_registration_is_checked_where_it_enters():
    robot = planar_2p3r()
    with pytest.raises(InvalidParameterError, match="built-in preset"):
        register_resolver("mpp", lambda robot, **kw: None)
    with pytest.raises(InvalidParameterError, match="non-empty string"):
        register_resolver(" x", lambda robot, **kw: None)
    with pytest.raises(InvalidParameterError, match="callable"):
        register_resolver("x", 3)
    register_resolver("not-a-resolver", lambda robot, **kw: "junk")
    register_resolver("wrong-robot", lambda robot, **kw: make_resolver("mpp", mobile_ur10e()))
    try:
        with pytest.raises(InvalidParameterError, match="already registered"):
            register_resolver("not-a-resolver", lambda robot, **kw: None)
        with pytest.raises(InvalidTypeError, match="not a Resolver"):
            make_resolver("not-a-resolver", robot)
        with pytest.raises(InvalidTypeError, match="not the robot it was given"):
            make_resolver("wrong-robot", robot)
    finally:
        unregister_resolver("not-a-resolver")
        unregister_resolver("wrong-robot")
    with pytest.raises(UnknownNameError, match=r"valid choices: .*mpp"):
        make_resolver("dls-typo", robot)
    with pytest.raises(InvalidParameterError, match="takes no option"):
        make_resolver("mpp", robot, beta=0.3)


class _Broken(Resolver):
    def solve_rows(self, q, xdot):
        return Solution(qdot=np.full((q.shape[0], 3), np.inf))


def test_a_resolver_that_breaks_its_contract_gets_a_named_error():
    r = _Broken(planar_2p3r())
    with pytest.raises(InvalidShapeError, match=r"_Broken\.solve_rows gave qdot of shape"):
        r.solve(np.zeros(5), np.zeros(3))
    with pytest.raises(TypeError):  # the one abstract method must be there
        Resolver(planar_2p3r())


def _run_example(name: str) -> dict:
    scope: dict = {}
    exec(compile(_readme_example(name), f"README:{name}", "exec"), scope)
    return scope


def test_the_readme_base_model_executes_its_share_and_is_its_own_python_stage():
    Sluggish = _run_example("base-model")["Sluggish"]
    env = gym.make(PLANAR, base_model=Sluggish(0.8), task="random-reach").unwrapped
    env.reset(seed=0)
    assert env.compiled and env.python_stages == ("base_model",)
    command = np.array([0.2, -0.1, 0.3, 0.0, -0.2])
    executed = env.plant.drive(command, env.control_dt)
    np.testing.assert_allclose(executed[:2], 0.8 * command[:2], rtol=1e-15)
    np.testing.assert_array_equal(executed[2:], command[2:])
    for _ in range(5):
        *_, info = env.step(np.array([0.5, 0.2, 0.0]))
    assert env.python_stages == ("base_model",)
    # the same episode on the reference path, bit for bit
    slow = gym.make(PLANAR, base_model=Sluggish(0.8), task="random-reach", compiled=False)
    fast = gym.make(PLANAR, base_model=Sluggish(0.8), task="random-reach")
    for e in (slow, fast):
        e.reset(seed=2)
    for _ in range(30):
        a = np.array([0.6, -0.3, 0.1])
        np.testing.assert_array_equal(slow.step(a)[0], fast.step(a)[0])


def test_the_readme_task_is_a_compiled_square_around_the_home_pose():
    Square = _run_example("task")["Square"]
    env = gym.make(PLANAR, task=Square()).unwrapped
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    assert env.compiled and env.python_stages == ()
    pose = info["reference"]["pose"]
    x, y = pose[0, :2]
    corners = np.array([(x + 0.3, y), (x + 0.3, y + 0.3), (x, y + 0.3), (x, y)])
    for c in corners:  # the path passes through every corner and holds the heading
        assert np.min(np.linalg.norm(pose[:, :2] - c, axis=1)) < 1e-9
    np.testing.assert_allclose(pose[:, 2], pose[0, 2])
    np.testing.assert_allclose(pose[-1, :2], (x, y), atol=1e-12)
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.array([0.3, 0.0, 0.0]))
    assert np.isfinite(obs).all() and not term and env.python_stages == ()
