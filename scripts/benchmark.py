"""Throughput benchmarks, each reported as a ratio against a baseline measured in the same run.

    python scripts/benchmark.py                  # every section
    python scripts/benchmark.py --section solve  # PG solves per second only

Sections:
    solve  PG solves per second (Jacobian, Hessian, manipulability, gradient and both weighted
           pseudoinverses) for both robots, single and batched, against a plain-numpy reference
           of the same maths that calls numpy.linalg.pinv per solve.
    env    environment steps per second (random actions, resets included) of PlanarMM-v0 with
           MPP and with PG against Gymnasium's Reacher-v5, and of MobileUR10e-v0 against
           Gymnasium's Pusher-v5 (the 7-DoF arm of Gymnasium's MuJoCo suite), in the same run;
           the step engine (the default) and the reference path (compiled=False).
    vector the native vector env at N = 256 against the single env, and MuJoCo's physics for
           the N robots alone (the floor of a vector step).
    people the scripted operator's ``act`` for 256 people in rows (people per second) against
           the vector env's step for 256 robots (robot steps per second), and one person's
           ``act`` against one env's step, in the same run.
    qp     the holistic-qp resolver's solves per second on the planar robot (its task, speed and
           position bounds, manipulability term), single and in a batch of 64 rows, against
           mink 1.3's solve_ik on the same robot's MJCF (a frame task, configuration and velocity
           limits, DAQP), in the same run; mink solves one configuration a call, so its batch is
           a loop.
    study  a study's env steps per second on one core (``--study-people`` scripted people under
           PG Exp. 1 on the paper's path, whole episodes, rows and metrics written) against the
           vector env's zero-action rate at N = 256 in the same run; then the default study
           (``scripts/evaluate.py`` as the README runs it, two workers) end to end, and with
           ``--population`` the population study (1,000 people, 250 per profile, × MPP and
           PG Exp. 1 on the paper's path, two workers), each against its time target.

Every section ends in one summary table: each figure beside its baseline from the same run, the
ratio, and the issue's target.

The machines this runs on are shared and noisy: read the ratios, not the absolute numbers, and run
it on an otherwise idle machine. Pin one core with ``taskset -c 0`` for the one-core figures.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.redundancy import make_resolver
from mm_phri_env.redundancy.reference import reference_solve


def rate(fn: Callable[[], object], items: int, min_time: float, repeats: int = 5) -> float:
    """Items per second of ``fn``: the best of ``repeats`` timings of at least ``min_time / repeats``.

    The best repeat is the one least disturbed by the other work of a shared machine.
    """
    fn()  # warm-up (compilation, caches)
    best = 0.0
    for _ in range(repeats):
        calls, start = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_time / repeats:
                break
        best = max(best, calls * items / elapsed)
    return best


def bench_solve(min_time: float, batches: tuple[int, ...]) -> list[tuple]:
    """Rows (robot, batch, compiled solves/s, reference solves/s, ratio)."""
    rows = []
    for robot in (planar_2p3r(), mobile_ur10e()):
        res = make_resolver("pg-exp1", robot)
        kw = {"beta": 0.3, "tau": 0.7, "secondary": "simple"}
        rng = np.random.default_rng(0)
        for batch in batches:
            lo = np.maximum(robot.q_lower, -np.pi)
            hi = np.minimum(robot.q_upper, np.pi)
            if batch == 1:
                q = rng.uniform(lo, hi)
                x = rng.normal(size=robot.n_task)
                fast = rate(lambda q=q, x=x, res=res: res.solve(q, x), 1, min_time)
                slow = rate(lambda q=q, x=x, r=robot, kw=kw: reference_solve(r, q, x, **kw), 1, min_time)
            else:
                Q = rng.uniform(lo, hi, (batch, robot.n))
                X = rng.normal(size=(batch, robot.n_task))
                fast = rate(lambda Q=Q, X=X, res=res: res.solve(Q, X), batch, min_time)
                sub = min(batch, 64)  # the reference loops in Python: time a slice of the batch
                slow = rate(
                    lambda Q=Q, X=X, r=robot, kw=kw, sub=sub: [
                        reference_solve(r, Q[i], X[i], **kw) for i in range(sub)
                    ],
                    sub, min_time)
            rows.append((robot.name, batch, fast, slow, fast / slow))
    return rows


def env_rate(make: Callable[[], object], min_time: float) -> float:
    """Steps per second of random actions on the env built by ``make`` (resets included)."""
    import gymnasium as gym

    env = make()
    assert isinstance(env, gym.Env)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(1000)]

    def run() -> None:
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

    r = rate(run, len(actions), min_time)
    env.close()
    return r


def physics_floor_rate(env_id: str, min_time: float, **kwargs: object) -> float:
    """Env steps per second that MuJoCo alone allows: the plant's physics of one control period.

    The floor of an env step: ``plant.step_unchecked(frame_skip)``, which makes MuJoCo's calls
    only (the second half of one ``mj_step``, ``frame_skip − 1`` whole ones, then ``mj_step1``, or
    ``mj_forward`` for a model with F/T sensors), with nothing of the data path around it.
    """
    import gymnasium as gym

    env = gym.make(env_id, **kwargs).unwrapped
    env.reset(seed=0)
    plant = env.plant  # type: ignore[attr-defined]
    skip = env.frame_skip  # type: ignore[attr-defined]

    def run() -> None:
        for _ in range(1000):
            plant.step_unchecked(skip)

    return rate(run, 1000, min_time)


def _users_resolver() -> object:
    """PG Experiment 1 behind a resolver class of a user's own (its solve runs in Python)."""
    from mm_phri_env.kinematics import planar_2p3r
    from mm_phri_env.redundancy import Resolver, make_resolver

    class UsersPG(Resolver):
        name = "users-pg"

        def __init__(self, robot: object) -> None:
            pg = make_resolver("pg-exp1", robot)
            super().__init__(robot, limit_speed=pg.limit_speed)  # type: ignore[arg-type]
            self._pg = pg

        def solve_rows(self, q: np.ndarray, xdot: np.ndarray) -> object:
            return self._pg.solve_rows(q, xdot)

    return UsersPG(planar_2p3r())


def _users_base() -> object:
    """An ideal base behind a base-model class of a user's own (its step runs in Python)."""
    from mm_phri_env.sim.base_models import BaseModel

    class UsersIdealBase(BaseModel):
        def step_unchecked(self, command: np.ndarray, control_dt: float) -> np.ndarray:
            return command.copy()

    return UsersIdealBase()


def _users_task() -> object:
    """Random reaches behind a task class of a user's own (its step runs in Python)."""
    from mm_phri_env.tasks import RandomReachTask

    class UsersReach(RandomReachTask):
        def step(self, ee_pose: np.ndarray, ee_velocity: np.ndarray | None = None) -> object:
            return super().step(ee_pose, ee_velocity)

    return UsersReach()


def bench_env(min_time: float) -> list[tuple]:
    """Rows (env, steps/s, baseline, ratio to the baseline)."""
    import gymnasium as gym

    import mm_phri_env  # noqa: F401  (registers the ids)

    planar = "mm_phri_env/PlanarMM-v0"
    ur10e = "mm_phri_env/MobileUR10e-v0"
    makers = {
        "Reacher-v5": (lambda: gym.make("Reacher-v5"), None),
        "PlanarMM-v0 (mpp)": (lambda: gym.make(planar, resolver="mpp", task="random-reach"),
                              "Reacher-v5"),
        "PlanarMM-v0 (pg-exp1)": (lambda: gym.make(planar, resolver="pg-exp1", task="random-reach"),
                                  "Reacher-v5"),
        # the same env on the reference path (every stage through the components' Python methods)
        "PlanarMM-v0 (pg-exp1, reference path)": (lambda: gym.make(
            planar, resolver="pg-exp1", task="random-reach", compiled=False), "Reacher-v5"),
        # a resolver and a base model of a user's own: only their stage runs in Python
        "PlanarMM-v0 (pg-exp1 as a user's resolver)": (lambda: gym.make(
            planar, resolver=_users_resolver(), task="random-reach"), "Reacher-v5"),
        "PlanarMM-v0 (pg-exp1, a user's base model)": (lambda: gym.make(
            planar, resolver="pg-exp1", task="random-reach", base_model=_users_base()),
            "Reacher-v5"),
        "PlanarMM-v0 (pg-exp1, a user's task)": (lambda: gym.make(
            planar, resolver="pg-exp1", task=_users_task()), "Reacher-v5"),
        # two MuJoCo steps per env step like Reacher-v5 (here 5 ms each, control still at 100 Hz)
        "PlanarMM-v0 (pg-exp1, sim_dt=0.005)": (lambda: gym.make(
            planar, resolver="pg-exp1", task="random-reach", sim_dt=0.005), "Reacher-v5"),
        "Pusher-v5": (lambda: gym.make("Pusher-v5"), None),
        "MobileUR10e-v0 (mpp)": (lambda: gym.make(ur10e, resolver="mpp", task="random-reach-3d"),
                                 "Pusher-v5"),
        "MobileUR10e-v0 (pg-physical)": (lambda: gym.make(ur10e, task="random-reach-3d"),
                                         "Pusher-v5"),
        "MobileUR10e-v0 (pg-physical, reference path)": (lambda: gym.make(
            ur10e, task="random-reach-3d", compiled=False), "Pusher-v5"),
        "MobileUR10e-v0 (pg-physical, ideal base)": (lambda: gym.make(
            ur10e, task="random-reach-3d", base_model="ideal"), "Pusher-v5"),
    }
    rates = {name: env_rate(make, min_time) for name, (make, _) in makers.items()}
    # the floor: MuJoCo's physics of one control period alone, nothing of the data path around it
    floors = {
        "PlanarMM-v0 physics alone (floor)": (physics_floor_rate(planar, min_time), "Reacher-v5"),
        "MobileUR10e-v0 physics alone (floor)": (physics_floor_rate(ur10e, min_time), "Pusher-v5"),
    }
    for name, (r, base) in floors.items():
        rates[name] = r
        makers[name] = (lambda: None, base)  # type: ignore[assignment,return-value]
    rows = []
    for name, (_, base) in makers.items():
        ref = base or name
        rows.append((name, rates[name], ref, rates[name] / rates[ref]))
    return rows


def bench_vector(min_time: float, num_envs: int = 256) -> list[tuple]:
    """Rows (env, vector steps/s, single steps/s, physics-floor steps/s) at ``num_envs``."""
    import gymnasium as gym

    import mm_phri_env  # noqa: F401

    rows = []
    for env_id, task in (("mm_phri_env/PlanarMM-v0", "random-reach"),
                         ("mm_phri_env/MobileUR10e-v0", "random-reach-3d")):
        vec = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                           task=task)
        vec.reset(seed=0)
        rng = np.random.default_rng(0)
        actions = rng.uniform(-1, 1, (20, num_envs, vec.single_action_space.shape[0])).astype(np.float32)

        def run(vec=vec, actions=actions) -> None:
            for a in actions:
                vec.step(a)

        vector = rate(run, actions.shape[0] * num_envs, min_time)
        single = env_rate(lambda env_id=env_id, task=task: gym.make(env_id, task=task), min_time)
        subs = vec.unwrapped.envs
        skip = subs[0].frame_skip
        plants = [e.plant for e in subs]

        def physics(plants=plants, skip=skip) -> None:
            for plant in plants:  # each sub-env's physics of one control period, nothing else
                plant.step_unchecked(skip)

        floor = rate(physics, num_envs, min_time)
        rows.append((env_id.split("/")[1], vector, single, floor))
        vec.close()
    return rows


def bench_people(min_time: float, num_envs: int = 256) -> list[tuple]:
    """Rows (what, operator acts/s per person, env steps/s per robot) for N = ``num_envs`` and 1."""
    import gymnasium as gym

    import mm_phri_env  # noqa: F401
    from agents import ScriptedOperator, sample_population
    from mm_phri_env.envs import episode_info

    env_id, task = "mm_phri_env/PlanarMM-v0", "random-reach"
    people = [u for p in ("expert", "novice", "elderly", "impaired")
              for u in sample_population(num_envs // 4, 0, p)]
    vec = gym.make_vec(env_id, num_envs=len(people), vectorization_mode="vector_entry_point",
                       task=task)
    obs, info = vec.reset(seed=0)
    op = ScriptedOperator(people)
    op.reset(info)
    actions = op.act(obs, info)
    vec_rate = rate(lambda: vec.step(actions), len(people), min_time)
    # the people act on the vector env's own observation and info (stepped once, so the info is
    # a step's, not a reset's)
    obs, _, _, _, info = vec.step(actions)
    act_rate = rate(lambda: op.act(obs, info), len(people), min_time)
    vec.close()
    env = gym.make(env_id, task=task)
    obs1, info1 = env.reset(seed=0)
    one = ScriptedOperator(people[0])
    one.reset(episode_info(env, info1))
    a1 = one.act(obs1, info1)
    env_rate1 = _single_rate(env, a1, min_time)
    obs1, _, _, _, info1 = env.step(a1)
    act_rate1 = rate(lambda: one.act(obs1, info1), 1, min_time)
    env.close()
    return [(f"{len(people)} people in rows", act_rate, vec_rate), ("1 person", act_rate1, env_rate1)]


def bench_metrics(min_time: float) -> list[tuple]:
    """Rows (what, steps/s compiled, steps/s numpy reference) of the instability index.

    On the force of one 70 s episode (7,000 control steps, planar: two axes), high-passed once:
    the index's windowed autocorrelation over every lag up to 4 s, the kernel against its numpy
    reference.
    """
    from mm_phri_env import metrics

    T = 7000
    rng = np.random.default_rng(0)
    t = np.arange(T) * 0.01
    force = np.column_stack([20 * np.sin(2 * np.pi * 0.3 * t), 10 * np.cos(2 * np.pi * 0.2 * t)])
    force += rng.normal(scale=2.0, size=force.shape)
    high = np.ascontiguousarray(metrics._zero_phase(force, metrics.INSTABILITY_CROSSOVER_HZ, 0.01,
                                                     "highpass"))
    w = round(metrics.INSTABILITY_WINDOW / 0.01)
    L = round(metrics.INSTABILITY_LONGEST_PERIOD / 0.01)
    fast = rate(lambda: metrics._recurring_peak(high, w, L), T, min_time)
    slow = rate(lambda: metrics._recurring_peak_reference(high, w, L), T, min_time, repeats=2)
    return [("instability index, one 70 s episode", fast, slow)]


def bench_qp(min_time: float) -> list[tuple]:
    """Rows (what, holistic-qp solves/s, mink solves/s) on the planar robot."""
    import mink
    import mujoco

    from mm_phri_env.sim.mujoco_plant import ASSETS_DIR

    robot = planar_2p3r()
    res = make_resolver("holistic-qp", robot, horizon=0.01)
    rng = np.random.default_rng(0)
    Q = np.clip(robot.home_q + rng.normal(0, 0.3, (64, robot.n)), robot.q_lower, robot.q_upper)
    X = rng.normal(0, 0.1, (64, robot.n_task))
    one = rate(lambda: res.solve(Q[0], X[0]), 1, min_time)
    batch = rate(lambda: res.solve(Q, X), 64, min_time)

    model = mujoco.MjModel.from_xml_path(str(ASSETS_DIR / "planar_2p3r.xml"))
    configuration = mink.Configuration(model)
    configuration.update(np.asarray(robot.home_q))
    task = mink.FrameTask("ee_site", "site", position_cost=1.0, orientation_cost=1.0)
    pose = configuration.get_transform_frame_to_world("ee_site", "site")
    task.set_target(pose.multiply(mink.SE3.from_translation(np.array([0.001, -0.0005, 0.0]))))
    names = [model.joint(i).name for i in range(model.njnt)]
    limits = [mink.ConfigurationLimit(model),
              mink.VelocityLimit(model, dict(zip(names, robot.qdot_max, strict=True)))]
    mink_rate = rate(lambda: mink.solve_ik(configuration, [task], 0.01, "daqp", limits=limits), 1,
                     min_time)
    return [("single", one, mink_rate), ("batch of 64 rows (mink: a loop)", batch, mink_rate)]


def bench_study(people: int, population: bool) -> tuple[list[tuple], list[tuple]]:
    """Rows (figure, value, baseline, baseline value, ratio, target) and (study, wall s, target s)."""
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    import gymnasium as gym

    import mm_phri_env  # noqa: F401
    from mm_phri_env.study.config import StudyConfig
    from mm_phri_env.study.runner import numeric, run_study

    env_id, task = "mm_phri_env/PlanarMM-v0", "paper-rectangle"
    vec = gym.make_vec(env_id, num_envs=256, vectorization_mode="vector_entry_point", task=task,
                       resolver="pg-exp1")
    vec.reset(seed=0)
    zeros = np.zeros((256, vec.single_action_space.shape[0]))

    def run(vec=vec) -> None:
        for _ in range(20):
            vec.step(zeros)

    zero_rate = rate(run, 20 * 256, 2.0)
    vec.close()
    per_profile = max(people // 4, 1)
    with tempfile.TemporaryDirectory() as tmp:
        config = StudyConfig(resolvers=("pg-exp1",), tasks=(task,), users=per_profile, trajectory=False)
        start = time.perf_counter()
        rows = run_study(config, Path(tmp) / "rate", workers=1, progress=False)
        wall = time.perf_counter() - start
        steps = float(np.nansum(numeric(rows, "steps")))
        study_rate = steps / wall
        figures = [(f"study env steps/s, one core ({len(rows)} people, whole episodes)", study_rate,
                    "vector env N=256, zero actions", zero_rate, study_rate / zero_rate, ">= 0.8")]
        env = {**os.environ, "MUJOCO_GL": "egl"}
        script = str(Path(__file__).parent / "evaluate.py")
        walls = []
        runs = [("default study (66 episodes, two workers)", [], 20.0)]
        if population:
            runs.append(("population study (1,000 people x MPP and PG Exp. 1, two workers)",
                         ["--users", "250", "--resolvers", "mpp,pg-exp1"], 300.0))
        for name, extra, target in runs:
            start = time.perf_counter()
            # every core of the machine, even when this process is pinned to one (taskset)
            subprocess.run([sys.executable, script, "--out", str(Path(tmp) / name.split()[0]),
                            "--no-progress", *extra], env=env, check=True, stdout=subprocess.DEVNULL,
                           preexec_fn=lambda: os.sched_setaffinity(0, range(os.cpu_count() or 1)))
            walls.append((name, time.perf_counter() - start, target))
    return figures, walls


def _single_rate(env, action, min_time: float) -> float:
    """Steps per second of one env under a fixed action (resets included)."""
    def run() -> None:
        for _ in range(20):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset()
    return rate(run, 20, min_time)


def print_table(title: str, header: tuple[str, ...], rows: list[tuple]) -> None:
    """Print a Markdown table."""
    print(f"\n### {title}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for r in rows:
        cells = [f"{c:,.0f}" if isinstance(c, float) and c >= 100 else
                 (f"{c:.2f}" if isinstance(c, float) else str(c)) for c in r]
        print("| " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> None:
    """Parse arguments and run the chosen sections."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--section", choices=("all", "solve", "env", "vector", "people", "metrics",
                                              "qp", "study"),
                        default="all")
    parser.add_argument("--study-people", type=int, default=64,
                        help="scripted people of the study section's one-core rate (default 64)")
    parser.add_argument("--population", action="store_true",
                        help="also time the population study (1,000 people x 2 resolvers: minutes)")
    parser.add_argument("--min-time", type=float, default=1.0,
                        help="seconds each measurement runs for (default 1.0)")
    args = parser.parse_args(argv)
    summary: list[tuple] = []
    if args.section in ("all", "solve"):
        rows = bench_solve(args.min_time, (1, 64, 4096))
        print_table("PG solves per second (pg-exp1), compiled vs numpy reference",
                    ("robot", "batch", "mm_phri_env [1/s]", "numpy reference [1/s]", "ratio"),
                    rows)
        for robot, batch, fast, slow, ratio in rows:
            target = ">= 1.4 M/s" if (robot, batch) == ("planar_2p3r", 4096) else ""
            summary.append((f"{robot} PG solves/s, batch {batch}", fast, "numpy reference", slow,
                            ratio, target))
    if args.section in ("all", "env"):
        rows = bench_env(args.min_time)
        print_table("Environment steps per second (random actions), against Gymnasium's MuJoCo envs",
                    ("env", "steps/s", "baseline", "ratio to baseline"), rows)
        rates = {name: r for name, r, _, _ in rows}
        for name, r, base, ratio in rows:
            if name != base:
                target = {"PlanarMM-v0 (pg-exp1)": ">= 1.2",
                          "MobileUR10e-v0 (pg-physical)": ">= 1.0"}.get(name, "")
                summary.append((f"{name} steps/s", r, base, rates[base], ratio, target))
    if args.section in ("all", "vector"):
        rows = bench_vector(args.min_time)
        print_table("Native vector env, N = 256 (one core)",
                    ("env", "vector steps/s", "single env steps/s", "physics alone (floor) steps/s"),
                    rows)
        for name, vector, single, floor in rows:
            summary.append((f"{name} vector N=256 steps/s", vector, f"{name} single env", single,
                            vector / single, ""))
            # at most 1.3x the floor's time: at least 1/1.3 = 0.77 of its rate
            summary.append((f"{name} vector N=256: floor time / vector time", vector,
                            "physics of 256 robots alone (floor)", floor, vector / floor, ">= 0.77"))
    if args.section in ("all", "people"):
        rows = bench_people(args.min_time)
        print_table("Scripted people against the env they push (PlanarMM-v0, random-reach, one core)",
                    ("what", "operator acts/s per person", "env steps/s per robot", "ratio"),
                    [(w, a, e, a / e) for w, a, e in rows])
        for what, act, env_steps in rows:
            target = ">= 1" if what.endswith("rows") else ""
            summary.append((f"ScriptedOperator.act, {what}: acts/s per person", act,
                            "env steps/s per robot", env_steps, act / env_steps, target))
    if args.section in ("all", "metrics"):
        rows = bench_metrics(args.min_time)
        print_table("Episode measures: the instability index, compiled vs numpy reference",
                    ("what", "steps/s", "numpy reference steps/s", "ratio"),
                    [(w, f, r, f / r) for w, f, r in rows])
        for what, fast, slow in rows:
            summary.append((f"{what}: steps/s", fast, "numpy reference", slow, fast / slow, ""))
    if args.section in ("all", "qp"):
        rows = bench_qp(args.min_time)
        print_table("holistic-qp against mink's solve_ik (planar robot, DAQP both)",
                    ("what", "holistic-qp solves/s", "mink solves/s", "ratio"),
                    [(w, f, m, f / m) for w, f, m in rows])
        for what, fast, mk in rows:
            summary.append((f"holistic-qp solves/s, {what}", fast, "mink solve_ik", mk, fast / mk,
                            ">= 1"))
    if args.section in ("all", "study"):
        figures, walls = bench_study(args.study_people, args.population)
        summary += figures
        print_table("Studies end to end (wall-clock time)", ("study", "wall [s]", "target [s]"),
                    [(name, wall, f"<= {target:.0f}") for name, wall, target in walls])
    print_table("Summary: every figure beside its baseline from this run",
                ("figure", "value [1/s]", "baseline", "baseline [1/s]", "ratio", "target"), summary)

if __name__ == "__main__":
    main()
