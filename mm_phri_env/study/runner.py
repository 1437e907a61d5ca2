"""Run a study: every job an episode, on a local process pool or on Ray, resumable row by row.

A job is one (resolver, operator, task, seed); its row is the study's configuration of that
episode plus :func:`mm_phri_env.metrics.episode_metrics`. The jobs run in units: scripted people
who share a resolver, task and env configuration as the rows of one native vector env
(:func:`run_group`), every other job alone (:func:`run_job`); a row is the same either way.
Rows are appended to ``rows.csv`` as each episode ends (on the local backend; Ray's as their unit
finishes), so a study that is killed and started again with the same command skips the jobs
already written, loses only the episodes that were in flight and duplicates none. Both backends
give the same rows (the episodes are seeded; only their order in the file may differ). An
episode that raises, or a worker that dies or hangs, costs only its own unit (see
:func:`run_unit` and :func:`_run_local`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mm_phri_env._validation import check_int, check_mapping, check_path, check_rows
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidTypeError,
    check_instance,
    check_name,
)
from mm_phri_env.study.config import StudyConfig

BACKENDS = ("local", "ray")
ROWS = "rows.csv"
TIMING = "timing.json"
KEY_COLUMNS = ("resolver", "operator", "profile", "user", "task", "seed", "regime")
#: Key columns added after rows were first written, with the value an older row meant.
LATER_COLUMNS: dict[str, str] = {"regime": ""}


def jobs(config: StudyConfig, out: Path) -> list[dict[str, Any]]:
    """Every job of the study (its populations are written to ``out`` so the study repeats exactly)."""
    from agents import sample_population, save_population

    check_instance("config", config, StudyConfig, "a StudyConfig (StudyConfig.from_toml or from_mapping)")
    out = check_path("out", out)

    operators: list[dict[str, Any]] = []
    if config.trajectory:
        operators.append({"operator": "trajectory", "profile": "ideal", "user": 0})
    for profile in config.profiles:
        users = sample_population(config.users, config.population_seed, profile)
        path = save_population(out / "populations" / f"{profile}.json", users)
        operators += [{"operator": "scripted", "profile": profile, "user": i, "population": str(path)}
                      for i in range(len(users))]
    for p in config.policies:
        folder = Path(p["path"]) if Path(p["path"]).is_dir() else Path(p["path"]).parent
        cfg = json.loads((folder / "config.json").read_text(encoding="utf-8"))  # checked: it loads
        operators.append({"operator": "policy", "profile": f"learned:{p['name']}", "user": 0,
                          "policy": p["path"], "trained_under": cfg.get("resolver", "")})
    out_jobs = []
    for regime, env_id, env_kwargs, tasks in config.regime_list():
        for resolver in config.resolvers:
            for op in operators:
                for task in tasks:
                    for seed in config.seeds:
                        out_jobs.append({"resolver": resolver, "task": task, "seed": seed, **op,
                                         "regime": regime, "env": env_id, "env_kwargs": env_kwargs,
                                         "max_seconds": config.max_seconds,
                                         "imports": list(config.imports),
                                         "practice": config.practice})
    return out_jobs


#: Study keys added after studies were first written, with the value an older study meant.
LATER_KEYS: dict[str, Any] = {"imports": [], "regimes": [], "measures": [], "practice": 0}


def practice_seeds(seed: int, practice: int) -> list[int]:
    """The env seeds of the familiarisation episodes before the measured episode of ``seed``.

    Drawn from ``SeedSequence([seed, i])`` (32-bit), so they repeat exactly and stay clear of the
    small seeds studies use: for measured seeds below 20,000 and up to ten practice episodes
    the smallest is 30,223 (checked), though no collision is ruled out in general.
    """
    return [int(np.random.SeedSequence([int(seed), i]).generate_state(1)[0]) for i in range(practice)]


def job_key(row: dict[str, Any]) -> tuple[str, ...]:
    """The identity of a job (its row's key columns as strings)."""
    return tuple(str(row[k] if k in row else LATER_COLUMNS[k]) for k in KEY_COLUMNS)


def run_job(job: dict[str, Any], episode_path: str | None = None) -> dict[str, Any]:
    """Run one job alone and return its row (and save its episode log when ``episode_path`` is given).

    This is the one-episode path; :func:`run_group` runs many scripted people at once and gives
    the same rows.

    Raises:
        InvalidTypeError / InvalidParameterError: if ``job`` is not a dict from :func:`jobs`.
    """
    import gymnasium as gym

    _check_job(job)
    if episode_path is not None:
        check_path("episode_path", episode_path)

    from agents import PolicyOperator, ScriptedOperator, TrajectoryOperator
    from mm_phri_env.episode_log import record_episode

    env = gym.make(job["env"], resolver=job["resolver"], task=job["task"], **job["env_kwargs"])
    if job["max_seconds"] is not None:  # cut short, as gym.make(max_episode_steps=...) would
        steps = round(job["max_seconds"] / env.unwrapped.control_dt)  # type: ignore[attr-defined]
        env = gym.wrappers.TimeLimit(env, steps)
    if job["operator"] == "trajectory":
        op: Any = TrajectoryOperator()
    elif job["operator"] == "scripted":
        op = ScriptedOperator(_people(job["population"])[job["user"]], keep_learning=True)
        for seed in practice_seeds(int(job["seed"]), int(job.get("practice", 0))):
            record_episode(env, op, seed)  # familiarisation: only its learnt grip carries on
    else:
        op = PolicyOperator.load(job["policy"])
    log = record_episode(env, op, int(job["seed"]), meta={k: job[k] for k in KEY_COLUMNS})
    env.close()
    return _row(job, log, episode_path)


def _check_job(job: Any) -> None:
    check_mapping("job", job, (*KEY_COLUMNS, "env", "env_kwargs", "max_seconds"),
                  "pass a job from jobs(config, out)")
    import mm_phri_env  # noqa: F401  (registers the envs in a worker)
    from mm_phri_env.study.config import import_modules

    import_modules(job.get("imports", ()))  # a worker's fresh interpreter: the user's resolvers


def _limit_steps(job: dict[str, Any]) -> int | None:
    """The job's ``max_seconds`` in control steps (None: the env's own time limit alone)."""
    if job["max_seconds"] is None:
        return None
    import gymnasium as gym

    env = gym.make(job["env"], resolver=job["resolver"], task=job["task"], **job["env_kwargs"])
    dt = float(env.unwrapped.control_dt)  # type: ignore[attr-defined]
    env.close()
    return round(job["max_seconds"] / dt)


_PEOPLE: dict[tuple[str, int, int], list[Any]] = {}


def _people(path: str) -> list[Any]:
    """A population file's people (read once per process and version of the file)."""
    from agents import load_population

    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_mtime_ns, st.st_size)
    if key not in _PEOPLE:
        _PEOPLE.clear()
        _PEOPLE[key] = load_population(path)
    return _PEOPLE[key]


def _row(job: dict[str, Any], log: Any, episode_path: str | None) -> dict[str, Any]:
    from mm_phri_env.metrics import episode_metrics

    if episode_path is not None:
        log.save(episode_path)
    row = {k: job[k] for k in KEY_COLUMNS}
    row["trained_under"] = job.get("trained_under", "")
    row["error"] = ""
    row.update(episode_metrics(log))
    return row


def group_key(job: dict[str, Any]) -> tuple[str, ...] | None:
    """Jobs with one group key can run as rows of one vector env (None: the job runs alone).

    Scripted people group on the resolver, task, env and its configuration; a learned person's
    episodes (its seeds) on the same and its policy; the trajectory follower's on the same. Every
    job of a study has a group; None is kept for jobs of another operator.
    """
    kind = job["operator"]
    if kind == "scripted":
        own = str(job.get("practice", 0))
    elif kind == "policy":
        own = f"policy:{job['policy']}"
    elif kind == "trajectory":
        own = "trajectory"
    else:
        return None
    return (job["resolver"], job["task"], job["env"], json.dumps(job["env_kwargs"], sort_keys=True),
            repr(job["max_seconds"]), json.dumps(list(job.get("imports", ()))), own)


def run_group(tasks: list[tuple[dict[str, Any], str | None]],
              on_done: Callable[[int], None] | None = None,
              on_row: Callable[[int, dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run jobs of one :func:`group_key` as the rows of one native vector env; their rows, in order.

    Each row is the one :func:`run_job` gives for its job (the vector env and the batched people,
    scripted, learned or the trajectory follower, are the single ones row by row: tested).
    ``on_done(k)`` hears how many episodes have ended, ``on_row(k, row)`` each job's row as soon
    as its episode ends.

    Raises:
        InvalidParameterError: if the jobs do not share a group key.
    """
    import gymnasium as gym

    from agents import PolicyOperator, ScriptedOperator
    from agents.learned import PolicyRows
    from agents.trajectory import TrajectoryRows
    from mm_phri_env.episode_log import iter_episodes

    if not isinstance(tasks, list) or not tasks:
        raise InvalidParameterError(
            f"tasks must be a non-empty list of (job, episode path), got {tasks!r:.80}")
    for job, _ in tasks:
        _check_job(job)
    j0 = tasks[0][0]
    key = group_key(j0)
    if key is None or any(group_key(job) != key for job, _ in tasks):
        raise InvalidParameterError(
            "run_group runs jobs that share a group_key (scripted, learned or trajectory); run "
            "others with run_job")
    steps = _limit_steps(j0)
    vec = gym.make_vec(j0["env"], num_envs=len(tasks), vectorization_mode="vector_entry_point",
                       max_episode_steps=steps, resolver=j0["resolver"], task=j0["task"],
                       **j0["env_kwargs"])
    people: Any
    if j0["operator"] == "policy":  # one trained person, a row per seed
        people = PolicyRows(PolicyOperator.load(j0["policy"]), len(tasks))
    elif j0["operator"] == "trajectory":
        people = TrajectoryRows(len(tasks))
    else:
        people = ScriptedOperator([_people(job["population"])[job["user"]] for job, _ in tasks],
                                  keep_learning=True)
        practice = [practice_seeds(int(job["seed"]), int(j0.get("practice", 0)))
                    for job, _ in tasks]
        for seeds in zip(*practice, strict=True):  # familiarisation: the learnt grip carries on
            iter_episodes(vec, people, list(seeds), [{} for _ in tasks])  # runs them; no log cut
    rows: list[dict[str, Any] | None] = [None] * len(tasks)

    def ended(k: int, log: Any) -> None:  # a row as its episode ends; its log is dropped
        job, path = tasks[k]
        row = rows[k] = _row(job, log, path)
        if on_row is not None:
            on_row(k, row)

    iter_episodes(vec, people, [int(job["seed"]) for job, _ in tasks],
                  [{k: job[k] for k in KEY_COLUMNS} for job, _ in tasks], on_done=on_done,
                  on_episode=ended)
    vec.close()
    del vec
    give_back_memory()
    assert all(r is not None for r in rows)  # every episode ends
    return rows  # type: ignore[return-value]


def give_back_memory() -> None:
    """Hand the heap a finished group freed back to the system (Linux's C library).

    glibc keeps freed heap pages for the process: after a group of 48 people on the paper's path
    a worker still held 530 MB, 210 MB once trimmed (measured), and a worker that ran groups of
    250 one after another peaked at twice one group's memory.
    """
    import ctypes
    import sys

    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL("libc.so.6").malloc_trim(0)


def _episode_path(job: dict[str, Any], out: Path, keep: int) -> str | None:
    """Where to keep the job's episode log: the first ``keep`` users and seeds of each group."""
    if keep <= 0 or int(job["user"]) >= keep or job["seed"] != job.get("_first_seed", job["seed"]):
        return None
    profile = str(job["profile"]).replace(":", "-")
    regime = f"{job['regime']}_" if job.get("regime") else ""
    name = f"{regime}{job['resolver']}_{profile}_{job['user']}_{job['task']}_{job['seed']}.npz"
    return str(out / "episodes" / name)


def failed_row(job: dict[str, Any], error: str) -> dict[str, Any]:
    """The row of a job whose episode could not be run: its key, ``error`` and no metrics."""
    row = {k: job[k] for k in KEY_COLUMNS}
    row["trained_under"] = job.get("trained_under", "")
    row["error"] = " ".join(str(error).split())[:500] or "failed"
    row["success"] = False
    return row


def run_unit(tasks: list[tuple[dict[str, Any], str | None]],
             on_done: Callable[[int], None] | None = None,
             on_row: Callable[[int, dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """A unit of the pool's or Ray's work: a group of scripted people together, any other job alone.

    An episode that raises costs only itself: the group is run again one episode at a time, and
    the episode that raises gets a failed row naming its error. ``on_done(k)`` hears how many of
    the unit's episodes have ended (for a progress bar), ``on_row(k, row)`` job k's row as soon
    as it is known (a row already heard is not said again when a group is run again alone).
    """
    heard: set[int] = set()

    def said(k: int, row: dict[str, Any]) -> None:
        heard.add(k)
        if on_row is not None:
            on_row(k, row)

    if len(tasks) > 1:
        with contextlib.suppress(Exception):  # an episode raised: find it, one episode at a time
            return run_group(tasks, on_done, said)
    rows: list[dict[str, Any]] = []
    for k, (job, path) in enumerate(tasks):
        try:
            rows.append(run_job(job, path))
        except Exception as err:  # recorded as the job's failed row
            rows.append(failed_row(job, f"{type(err).__name__}: {err}"))
        if k not in heard:
            said(k, rows[-1])
        if on_done is not None:
            on_done(len(rows))
    return rows


#: Most episodes of one group (one vector env): enough rows to spread Python's per-step cost.
BATCH = 256


def units(tasks: list[tuple[dict[str, Any], str | None]], batch: int = BATCH, workers: int = 1
          ) -> list[list[tuple[dict[str, Any], str | None]]]:
    """The study's work in units: groups of at most ``batch`` jobs, split so every worker has one."""
    groups: dict[tuple[str, ...], list[tuple[dict[str, Any], str | None]]] = {}
    alone = []
    for task in tasks:
        key = group_key(task[0])
        if key is None or batch <= 1:
            alone.append([task])
        else:
            groups.setdefault(key, []).append(task)
    n_groups = len(groups)
    split = []
    for members in groups.values():
        # as many pieces as it takes for groups to fill the workers, each at most batch long
        pieces = max(-(-len(members) // batch), min(max(workers // max(n_groups, 1), 1), len(members)))
        size = -(-len(members) // pieces)
        split.append([members[i:i + size] for i in range(0, len(members), size)])
    # the groups' pieces dealt in turn (piece 0 of every group, then piece 1, ...): the pieces of
    # one place in their groups hold like people (the jobs run profile by profile), so the units
    # the workers take side by side take about as long. Queued group after group, the
    # population study had one worker run both resolvers' impaired people (the longest episodes)
    # while the other ran out of work.
    out = [in_group[j] for j in range(max(map(len, split), default=0)) for in_group in split
           if j < len(in_group)]
    return alone + out  # the short units first: the progress bar moves from the start


_PROGRESS: Any = None  # a worker's queue to the study (set when the worker starts)

#: How often a pool worker says it is alive while it runs a unit [s].
HEARTBEAT = 2.0
#: A unit whose worker has said nothing for this long is taken as hung (stopped, or stuck in a
#: call that holds Python's interpreter lock; the beat comes from a thread of the worker):
#: its worker is killed, and the unit runs once more alone, then gets failed rows [s].
HANG_TIMEOUT = 60.0


def _init_worker(queue: Any) -> None:
    global _PROGRESS
    _PROGRESS = queue


def _run_unit_reporting(i: int, unit: list[tuple[dict[str, Any], str | None]]) -> list[dict[str, Any]]:
    """:func:`run_unit` in a pool worker, saying how unit ``i`` goes.

    It says when the unit starts (and in which process), that it is alive every
    :data:`HEARTBEAT` seconds, as its episodes end, and each row as it is known.
    """
    import threading

    queue = _PROGRESS
    if queue is None:
        return run_unit(unit)
    queue.put(("start", i, os.getpid()))  # written before the unit runs: a worker that dies has said so
    stop = threading.Event()

    def beat() -> None:  # a stopped or hung process stops beating: the study notices the silence
        while not stop.wait(HEARTBEAT):
            queue.put(("alive", i, 0))

    beating = threading.Thread(target=beat, daemon=True)
    beating.start()
    try:
        return run_unit(unit, lambda k: queue.put(("ended", i, k)),
                        lambda k, row: queue.put(("row", i, (k, row))))
    finally:
        stop.set()
        beating.join()


Units = list[list[tuple[dict[str, Any], str | None]]]
#: Where a unit's rows go as they are known: ``write(unit, rows, unit_finished)``.
Writer = Callable[[int, list[dict[str, Any]], bool], None]


def _run_local(work: Units, workers: int, write: Writer,
               progress: Callable[[int, int], None] | None = None,
               hang_timeout: float = HANG_TIMEOUT) -> None:
    """Run the units, handing each row to ``write`` as its episode ends and each unit's end.

    A worker that dies breaks the pool, and every unit not yet finished is lost with it and runs
    again in a new pool, without the episodes whose rows were already written. A unit that was
    running when its pool broke is a suspect; one that was a suspect twice runs once more alone,
    in a pool of its own, and if it dies there too its jobs get failed rows naming the cause. A
    worker silent for ``hang_timeout`` seconds (stopped, or stuck holding the interpreter lock) is
    killed: its unit runs once more alone, and if it hangs again its rows are failed ones naming
    the hang. So a unit is failed only when it alone killed or stalled its worker, and the others
    lose at most the episodes in flight. ``progress(i, k)`` hears that k of unit i's episodes
    have ended.
    """
    import functools
    import multiprocessing as mp
    import signal
    import time
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    written: list[set[tuple[str, ...]]] = [set() for _ in work]  # job keys already handed on

    def stream(i: int, k: int, row: dict[str, Any]) -> None:
        key = job_key(work[i][k][0])
        if key not in written[i]:
            written[i].add(key)
            write(i, [row], False)

    def finish(i: int, rows: list[dict[str, Any]]) -> None:
        left = [row for (job, _), row in zip(work[i], rows, strict=True)
                if job_key(job) not in written[i]]
        write(i, left, True)

    if workers <= 1:  # in this process (a crash here ends the study, which resumes where it was)
        for i, unit in enumerate(work):
            finish(i, run_unit(unit, None if progress is None else functools.partial(progress, i),
                               functools.partial(stream, i)))
        return
    ctx = mp.get_context("spawn")  # a clean interpreter per worker: no inherited MuJoCo/GL state
    # each pool its own queue, written synchronously (a start is seen even if the worker dies);
    # a new one per pool, since a worker killed inside put() keeps its queue's lock
    queues: list[Any] = []
    running: set[int] = set()
    pids: dict[int, int] = {}
    heard: dict[int, float] = {}
    hung = [0] * len(work)
    killed = [False]  # whether the current pool was broken by watch() killing a hung worker

    def drain() -> None:  # read every message, so no worker ever blocks on a full pipe
        queue = queues[-1]
        while not queue.empty():
            what, i, k = queue.get()
            heard[i] = time.monotonic()
            if what == "start":
                running.add(i)
                pids[i] = k
            elif what == "row":
                stream(i, *k)
            elif what == "ended" and progress is not None:
                progress(i, k)

    def watch() -> None:
        """Kill the worker of a unit that has been silent for hang_timeout (it is hung)."""
        now = time.monotonic()
        for i in list(running):
            if now - heard.get(i, now) > hang_timeout and i in pids:
                hung[i] += 1
                killed[0] = True  # the pool breaks by our hand: its other units are not suspects
                running.discard(i)
                with contextlib.suppress(OSError):  # it may have died meanwhile
                    os.kill(pids.pop(i), signal.SIGKILL)

    def reap() -> None:
        """Kill the workers still holding units when a pool ends broken.

        A stopped process never takes the pool's SIGTERM or its sentinel, and the pool's
        shutdown would wait for it for ever.
        """
        for pid in set(pids.values()):
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        pids.clear()

    def outcome(f: Future, i: int) -> list[dict[str, Any]] | None:
        """The unit's rows, or None if its pool broke (then a suspect if it was running)."""
        try:
            return f.result()
        except BrokenProcessPool:
            if i in running and not killed[0]:
                suspect[i] += 1
            return None
        except Exception as err:  # the unit's rows say what failed
            return [failed_row(job, f"{type(err).__name__}: {err}") for job, _ in work[i]]

    def pool_of(n: int) -> ProcessPoolExecutor:
        queues[:] = [ctx.SimpleQueue()]
        heard.clear()
        killed[0] = False
        return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_init_worker,
                                   initargs=(queues[-1],))

    def trimmed(i: int) -> None:  # run again without the episodes already written
        work[i] = [t for t in work[i] if job_key(t[0]) not in written[i]]

    suspect = [0] * len(work)
    todo = list(range(len(work)))
    while todo:
        for i in todo:
            trimmed(i)
            if hung[i]:
                suspect[i] = max(suspect[i], 2)  # a hang: once more, alone
        done_now = [i for i in todo if not work[i]]  # every row already written
        for i in done_now:
            write(i, [], True)
        todo = [i for i in todo if work[i]]
        alone = [i for i in todo if suspect[i] >= 2]
        shared = [i for i in todo if suspect[i] < 2]
        todo = []
        for i in alone:  # twice a suspect, or hung once: does it kill or stall a worker alone?
            before = hung[i]
            with pool_of(1) as pool:
                f = pool.submit(_run_unit_reporting, i, work[i])
                heard[i] = time.monotonic()
                while not f.done():
                    wait([f], timeout=0.5)
                    drain()
                    watch()
                drain()
                if f.exception() is None:
                    pids.clear()
                reap()
            rows = outcome(f, i)
            running.discard(i)
            if rows is None:
                why = (f"its worker hung (no word for {hang_timeout:g} s, twice, the last alone)"
                       if hung[i] > before else
                       "its worker process died (three tries, the last alone)")
                rows = [failed_row(job, why) for job, _ in work[i]]
            finish(i, rows)
        if not shared:
            continue
        with pool_of(workers) as pool:
            futures = {pool.submit(_run_unit_reporting, i, work[i]): i for i in shared}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                drain()
                watch()
                for f in done:
                    i = futures[f]
                    rows = outcome(f, i)
                    running.discard(i)
                    if rows is None:
                        todo.append(i)
                    else:
                        finish(i, rows)
                        pids.pop(i, None)
            drain()
            reap()
        running.clear()
        pids.clear()


def _ray_unit(queue: Any, attempt: tuple[int, int], unit: list[tuple[dict[str, Any], str | None]]
              ) -> list[dict[str, Any]]:
    """:func:`_run_unit_reporting` in a Ray worker, saying how it goes through ``queue``.

    Its messages name the ``attempt`` (unit, try), so a killed try's late words are read
    against the jobs that try was given.
    """
    global _PROGRESS
    _PROGRESS = queue
    try:
        return _run_unit_reporting(attempt, unit)  # type: ignore[arg-type]
    finally:
        _PROGRESS = None


def _run_ray(work: Units, workers: int, address: str | None, write: Writer,
             progress: Callable[[int, int], None] | None = None,
             hang_timeout: float = HANG_TIMEOUT) -> None:
    """:func:`_run_local` on Ray: rows handed to ``write`` as episodes end, hung units cut short.

    The workers report through a Ray queue (an actor) as the pool's do. A unit whose worker is
    lost (a crash, a lost node) or that falls silent for ``hang_timeout`` seconds (then it is
    cancelled, its worker killed) runs once more, without the rows already written; if it is
    lost or hangs again, its rows are failed ones naming the cause. The study's own retries, not
    Ray's (``max_retries=0``), so every try starts its watch afresh.
    """
    import time

    try:
        import ray
        from ray.exceptions import RayError, RayTaskError
        from ray.util.queue import Queue
    except ImportError as err:
        raise InvalidParameterError(
            "the ray backend needs Ray: pip install -e \".[ray]\" (or use --backend local)") from err
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        else:
            ray.init(num_cpus=max(workers, 1), ignore_reinit_error=True, log_to_driver=False,
                     include_dashboard=False)
        started = True
    written: list[set[tuple[str, ...]]] = [set() for _ in work]
    given: dict[tuple[int, int], list[tuple[dict[str, Any], str | None]]] = {}  # each try's jobs
    tries = [0] * len(work)
    heard: dict[int, float] = {}  # the current try's last word
    hung = [0] * len(work)
    lost = [0] * len(work)
    refs: dict[Any, int] = {}
    cancelled: set[Any] = set()
    try:
        queue = Queue()
        remote = ray.remote(max_retries=0, retry_exceptions=False)(_ray_unit)

        def submit(i: int) -> None:
            unit = [t for t in work[i] if job_key(t[0]) not in written[i]]
            if not unit:
                write(i, [], True)
                return
            work[i] = unit
            tries[i] += 1
            given[(i, tries[i])] = unit
            heard.pop(i, None)
            refs[remote.remote(queue, (i, tries[i]), unit)] = i

        def drain() -> None:
            while not queue.empty():
                for what, attempt, k in queue.get_nowait_batch(queue.qsize()):
                    i, n = attempt
                    if n == tries[i]:  # a killed try's late words do not keep the new one alive
                        heard[i] = time.monotonic()
                    if what == "row":
                        job = given[(i, n)][k[0]][0]
                        if job_key(job) not in written[i]:
                            written[i].add(job_key(job))
                            write(i, [k[1]], False)
                    elif what == "ended" and progress is not None and n == tries[i]:
                        progress(i, k)

        def finish(i: int, rows: list[dict[str, Any]]) -> None:
            write(i, [row for (job, _), row in zip(work[i], rows, strict=True)
                      if job_key(job) not in written[i]], True)

        for i in range(len(work)):
            submit(i)
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1, timeout=0.5)
            drain()
            now = time.monotonic()
            for ref, i in list(refs.items()):  # a try that started and fell silent: hung
                if ref not in done and i in heard and now - heard[i] > hang_timeout:
                    hung[i] += 1
                    heard.pop(i)
                    cancelled.add(ref)
                    ray.cancel(ref, force=True)
            for ref in done:
                i = refs.pop(ref)
                try:
                    rows = ray.get(ref)
                except RayError as err:
                    drain()
                    text = str(err).strip()
                    reason = f"{type(err).__name__}: {text.splitlines()[0] if text else ''}"
                    if ref in cancelled:  # whatever the error Ray raises for a killed task
                        why = f"its worker hung (no word for {hang_timeout:g} s, twice)"
                    elif isinstance(err, RayTaskError):  # the unit raised: no retry helps
                        hung[i] = lost[i] = 2
                        why = reason
                    else:
                        lost[i] += 1
                        why = f"its worker was lost twice ({reason})"
                    if hung[i] + lost[i] < 2:
                        submit(i)  # once more
                        continue
                    rows = [failed_row(job, why) for job, _ in work[i]]
                else:
                    drain()
                cancelled.discard(ref)
                finish(i, rows)
    finally:
        if started:
            ray.shutdown()


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows written so far (an incomplete last line, from a killed run, is dropped)."""
    path = check_path("path", path)
    if not path.is_file():
        return []
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        path.write_text(text, encoding="utf-8")
    return list(csv.DictReader(text.splitlines()))


#: Study keys whose lists are sets: their order changes no job.
SET_KEYS = ("resolvers", "tasks", "profiles", "seeds", "policies", "imports")


def _comparable(config: dict[str, Any]) -> dict[str, Any]:
    """A study configuration with its order-free lists as sorted lists (so the order does not count)."""
    out = {**LATER_KEYS, **config}
    for key in SET_KEYS:
        if isinstance(out.get(key), list):
            out[key] = sorted(json.dumps(v, sort_keys=True) for v in out[key])
    return out


def _read_json(path: Path, what: str) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise InvalidParameterError(f"{str(path)!r} is not a readable {what}: {err}") from err
    if not isinstance(data, dict):
        raise InvalidParameterError(f"{str(path)!r} is not a {what} (it holds {type(data).__name__})")
    return data


def _check_record(out: Path, record: dict[str, Any], allow_version_mix: bool) -> None:
    """Refuse to resume a study of another configuration (naming the keys) or, unless allowed, version."""
    old = _read_json(out / "study.json", "study record (study.json)")
    if not isinstance(old.get("config", {}), dict):
        raise InvalidParameterError(f"{str(out / 'study.json')!r} holds no study configuration")
    before, now = _comparable(old.get("config", {})), _comparable(record["config"])
    differ = sorted(k for k in set(before) | set(now) if before.get(k) != now.get(k))
    if differ:
        detail = "; ".join(f"{k}: {json.dumps(old.get('config', {}).get(k, LATER_KEYS.get(k)))} "
                           f"there, {json.dumps(record['config'].get(k))} here" for k in differ)
        raise InvalidParameterError(
            f"{str(out)!r} holds a study of another configuration ({detail}); use a new folder")
    version = old.get("package_version")
    if version != record["package_version"] and not allow_version_mix:
        raise InvalidParameterError(
            f"{str(out)!r} holds a study begun with mm-phri-env {version}, and this is "
            f"{record['package_version']}: its rows would mix code versions; use a new folder, or "
            f"allow_version_mix=True (--allow-version-mix) to go on anyway")


def study_seconds(out: str | os.PathLike[str]) -> float:
    """Seconds every run of the study in ``out`` has taken so far (a killed run up to its last unit)."""
    path = check_path("out", out) / TIMING
    try:
        seconds = float(json.loads(path.read_text(encoding="utf-8")).get("seconds", 0.0))
    except (OSError, ValueError, TypeError, AttributeError):
        return 0.0  # none yet (or one a kill left unreadable: the time from here on still counts)
    return seconds if np.isfinite(seconds) and seconds >= 0 else 0.0


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _prepare_rows(path: Path, columns: list[str]) -> tuple[set[tuple[str, ...]], list[str]]:
    """The keys of the rows already written, and the columns to go on writing with.

    Rows with an ``error`` are dropped from the file, so their jobs run again. A file whose header
    lacks some of this version's columns is rewritten with them (its rows' new cells empty).

    Raises:
        InvalidParameterError: if the file's header lacks a key column.
    """
    rows = read_rows(path)
    if not path.is_file() or path.stat().st_size == 0:
        return set(), columns
    with path.open(encoding="utf-8") as fh:
        header = next(csv.reader(fh), [])
    missing = [k for k in KEY_COLUMNS if k not in header and k not in LATER_COLUMNS]
    if missing:
        raise InvalidParameterError(
            f"{str(path)!r} is not a study's rows: its header lacks {', '.join(missing)}")
    kept = [r for r in rows if not r.get("error")]
    full = [*header, *(c for c in columns if c not in header)]
    if len(kept) < len(rows) or full != header:
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=full, restval="")
        writer.writeheader()
        writer.writerows(kept)
        _write_atomic(path, buf.getvalue())
    return {job_key(r) for r in kept}, full


def run_study(config: StudyConfig, out: str | os.PathLike[str], backend: str = "local",
              workers: int = 2, address: str | None = None, progress: bool = True,
              on_row: Callable[[dict[str, Any]], None] | None = None, batch: int = BATCH,
              allow_version_mix: bool = False,
              hang_timeout: float = HANG_TIMEOUT) -> list[dict[str, str]]:
    """Run (or resume) the study into ``out``; return every row.

    Scripted people of one resolver, task and env run as the rows of one vector env (groups of
    at most ``batch``; 1 runs every episode alone); the rows are the same either way. Each row
    is written to ``rows.csv`` as its episode ends, so a killed study loses only the episodes in
    flight; a pool worker silent for ``hang_timeout`` seconds is killed and its unit run once
    more alone, then failed (the local backend; Ray retries a lost worker's unit once).

    Raises:
        UnknownNameError: on an unknown backend.
        InvalidParameterError: if ``out`` holds a study of another configuration (naming the
            keys that differ) or, unless ``allow_version_mix``, of another package version.
    """
    import time

    import mm_phri_env

    check_instance("config", config, StudyConfig, "a StudyConfig (StudyConfig.from_toml or from_mapping)")
    backend = check_name("backend", backend, BACKENDS)
    check_int("workers", workers, 1, 256)
    check_int("batch", batch, 1, 65536)
    if (isinstance(hang_timeout, bool) or not isinstance(hang_timeout, int | float)
            or not math.isfinite(hang_timeout) or hang_timeout < 5 * HEARTBEAT):
        raise InvalidParameterError(
            f"hang_timeout must be a number of seconds >= {5 * HEARTBEAT:g} (the workers say they "
            f"are alive every {HEARTBEAT:g} s), got {hang_timeout!r}")
    if address is not None and not isinstance(address, str):
        raise InvalidTypeError(f"address must be a Ray address string or None, got {address!r}")
    if on_row is not None and not callable(on_row):
        raise InvalidTypeError(f"on_row must be callable or None, got {on_row!r}")
    if not isinstance(allow_version_mix, bool):
        raise InvalidTypeError(f"allow_version_mix must be True or False, got {allow_version_mix!r}")
    out = check_path("out", out)
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"out {str(out)!r} is a file, not a folder")
    for parent in out.parents:
        if parent.exists() and not parent.is_dir():
            raise InvalidParameterError(f"out {str(out)!r} lies under {str(parent)!r}, which is a file")
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    cfg_path = out / "study.json"
    record = {"config": config.to_dict(), "package_version": mm_phri_env.__version__}
    if cfg_path.is_file():
        _check_record(out, record, allow_version_mix)
    else:
        cfg_path.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    before = study_seconds(out)

    def clock() -> None:
        _write_atomic(out / TIMING, json.dumps({"seconds": before + time.perf_counter() - started}) + "\n")

    all_jobs = jobs(config, out)
    first_seed = min(config.seeds)
    rows_path = out / ROWS
    from mm_phri_env.metrics import metric_columns

    done, columns = _prepare_rows(
        rows_path, [*KEY_COLUMNS, "trained_under", "error", *metric_columns(_joint_names(config))])
    todo = [j for j in all_jobs if job_key(j) not in done]
    tasks = [(j, _episode_path({**j, "_first_seed": first_seed}, out, config.save_episodes))
             for j in todo]
    work = units(tasks, batch, workers)
    from tqdm import tqdm

    written = len(all_jobs) - len(todo)
    running: dict[int, int] = {}  # unit → its episodes ended so far
    wrote: dict[int, int] = {}  # unit → its rows written so far
    bar = tqdm(total=len(all_jobs), initial=written, desc="episodes", disable=not progress,
               unit="ep", smoothing=0.0, dynamic_ncols=True)
    ran_from, t0 = written, time.perf_counter()

    def show() -> None:
        bar.n = written + sum(max(k - wrote.get(i, 0), 0) for i, k in running.items())
        finished = bar.n - ran_from
        if finished > 0 and bar.n < len(all_jobs):
            left = (time.perf_counter() - t0) / finished * (len(all_jobs) - bar.n)
            bar.set_postfix_str(f"finish ≈ {time.strftime('%H:%M', time.localtime(time.time() + left))}",
                                refresh=False)
        bar.refresh()

    finished: set[int] = set()

    def heard(i: int, k: int) -> None:
        if i not in finished:  # a late message of a unit already written counts no more
            running[i] = max(running.get(i, 0), k)
            show()

    with rows_path.open("a", encoding="utf-8", newline="") as fh:
        # every column a row has is in the header (extrasaction="raise": nothing dropped silently)
        writer = csv.DictWriter(fh, fieldnames=columns, restval="")
        if rows_path.stat().st_size == 0:
            writer.writeheader()

        def write(i: int, rows: list[dict[str, Any]], unit_finished: bool) -> None:
            """Rows as their episodes end (synced to disk: a kill loses only those in flight)."""
            nonlocal written
            for row in rows:
                writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
            fh.flush()
            os.fsync(fh.fileno())
            clock()
            written += len(rows)
            if unit_finished:
                finished.add(i)
                running.pop(i, None)
                wrote.pop(i, None)
            else:
                wrote[i] = wrote.get(i, 0) + len(rows)
            show()
            if on_row is not None:
                for row in rows:
                    on_row(row)

        if backend == "local":
            _run_local(work, workers, write, heard, hang_timeout)
        else:
            _run_ray(work, workers, address, write, heard, hang_timeout)
    bar.close()
    clock()
    return read_rows(rows_path)


def _joint_names(config: StudyConfig) -> list[str]:
    """The joints of every regime's robot, in order of first appearance."""
    import gymnasium as gym

    names: list[str] = []
    for _, env_id, kwargs, tasks in config.regime_list():
        env = gym.make(env_id, task=tasks[0], **kwargs)
        names += [n for n in env.unwrapped.robot.joint_names if n not in names]  # type: ignore[attr-defined]
        env.close()
    return names


def numeric(rows: list[dict[str, str]], column: str) -> np.ndarray:
    """A column as floats; empty cells (a quantity that does not exist, e.g. a failed episode's time) are NaN.

    Raises:
        InvalidTypeError / InvalidParameterError: if ``rows`` are not row dicts holding ``column``.
        InvalidParameterError: if a cell is not a number.
    """
    if not isinstance(column, str):
        raise InvalidTypeError(f"column must be a string, got {column!r}")
    rows = check_rows("rows", rows, (column,))
    try:
        return np.array([float(r[column]) if r[column] not in ("", "None") else np.nan for r in rows])
    except (TypeError, ValueError) as err:
        raise InvalidParameterError(f"column {column!r} holds a cell that is not a number: {err}") from err
