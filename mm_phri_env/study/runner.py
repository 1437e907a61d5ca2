"""Run a study: every job an episode, on a local process pool or on Ray, resumable row by row.

A job is one (resolver, operator, task, seed); its row is the study's configuration of that
episode plus :func:`mm_phri_env.metrics.episode_metrics`. Rows are appended to ``rows.csv`` as
their episodes finish, so a study that is killed and started again with the same command skips
the jobs already written and loses or duplicates none. Both backends give the same rows (the
episodes are seeded; only their order in the file may differ).
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Callable, Iterator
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
KEY_COLUMNS = ("resolver", "operator", "profile", "user", "task", "seed")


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
        cfg = json.loads((Path(p["path"]) / "config.json").read_text(encoding="utf-8")) if Path(
            p["path"]).is_dir() else {}
        operators.append({"operator": "policy", "profile": f"learned:{p['name']}", "user": 0,
                          "policy": p["path"], "trained_under": cfg.get("resolver", "")})
    out_jobs = []
    for resolver in config.resolvers:
        for op in operators:
            for task in config.tasks:
                for seed in config.seeds:
                    out_jobs.append({"resolver": resolver, "task": task, "seed": seed, **op,
                                     "env": config.env, "env_kwargs": config.env_kwargs,
                                     "max_seconds": config.max_seconds,
                                     "imports": list(config.imports)})
    return out_jobs


#: Study keys added after studies were first written, with the value an older study meant.
LATER_KEYS: dict[str, Any] = {"imports": []}


def job_key(row: dict[str, Any]) -> tuple[str, ...]:
    """The identity of a job (its row's key columns as strings)."""
    return tuple(str(row[k]) for k in KEY_COLUMNS)


def run_job(job: dict[str, Any], episode_path: str | None = None) -> dict[str, Any]:
    """Run one job and return its row (and save its episode log when ``episode_path`` is given).

    Raises:
        InvalidTypeError / InvalidParameterError: if ``job`` is not a dict from :func:`jobs`.
    """
    import gymnasium as gym

    check_mapping("job", job, (*KEY_COLUMNS, "env", "env_kwargs", "max_seconds"),
                  "pass a job from jobs(config, out)")
    if episode_path is not None:
        check_path("episode_path", episode_path)

    import mm_phri_env  # noqa: F401  (registers the envs in a worker)
    from agents import PolicyOperator, ScriptedOperator, TrajectoryOperator, load_population
    from mm_phri_env.episode_log import record_episode
    from mm_phri_env.metrics import episode_metrics
    from mm_phri_env.study.config import import_modules

    import_modules(job.get("imports", ()))  # a worker's fresh interpreter: the user's resolvers

    env = gym.make(job["env"], resolver=job["resolver"], task=job["task"], **job["env_kwargs"])
    if job["max_seconds"] is not None:  # cut short; otherwise the env's own time limit applies
        steps = round(job["max_seconds"] / env.unwrapped.control_dt)  # type: ignore[attr-defined]
        env = gym.make(job["env"], resolver=job["resolver"], task=job["task"],
                       max_episode_steps=steps, **job["env_kwargs"])
    if job["operator"] == "trajectory":
        op: Any = TrajectoryOperator()
    elif job["operator"] == "scripted":
        op = ScriptedOperator(load_population(job["population"])[job["user"]])
    else:
        op = PolicyOperator.load(job["policy"])
    log = record_episode(env, op, int(job["seed"]), meta={k: job[k] for k in KEY_COLUMNS})
    env.close()
    if episode_path is not None:
        log.save(episode_path)
    row = {k: job[k] for k in KEY_COLUMNS}
    row["trained_under"] = job.get("trained_under", "")
    row.update(episode_metrics(log))
    return row


def _episode_path(job: dict[str, Any], out: Path, keep: int) -> str | None:
    """Where to keep the job's episode log: the first ``keep`` users and seeds of each group."""
    if keep <= 0 or int(job["user"]) >= keep or job["seed"] != job.get("_first_seed", job["seed"]):
        return None
    profile = str(job["profile"]).replace(":", "-")
    name = f"{job['resolver']}_{profile}_{job['user']}_{job['task']}_{job['seed']}.npz"
    return str(out / "episodes" / name)


def _run_local(tasks: list[tuple[dict[str, Any], str | None]], workers: int) -> Iterator[dict[str, Any]]:
    import multiprocessing as mp

    if workers <= 1:
        for job, path in tasks:
            yield run_job(job, path)
        return
    ctx = mp.get_context("spawn")  # a clean interpreter per worker: no inherited MuJoCo/GL state
    with ctx.Pool(workers) as pool:
        yield from pool.imap_unordered(_star_run, tasks)


def _star_run(args: tuple[dict[str, Any], str | None]) -> dict[str, Any]:
    return run_job(*args)


def _run_ray(tasks: list[tuple[dict[str, Any], str | None]], workers: int,
             address: str | None) -> Iterator[dict[str, Any]]:
    try:
        import ray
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
    remote = ray.remote(run_job)
    try:
        pending = [remote.remote(job, path) for job, path in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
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


def run_study(config: StudyConfig, out: str | os.PathLike[str], backend: str = "local",
              workers: int = 2, address: str | None = None, progress: bool = True,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, str]]:
    """Run (or resume) the study into ``out``; return every row.

    Raises:
        UnknownNameError: on an unknown backend.
        InvalidParameterError: if ``out`` holds a study of another configuration.
    """
    import mm_phri_env

    check_instance("config", config, StudyConfig, "a StudyConfig (StudyConfig.from_toml or from_mapping)")
    backend = check_name("backend", backend, BACKENDS)
    check_int("workers", workers, 1, 256)
    if address is not None and not isinstance(address, str):
        raise InvalidTypeError(f"address must be a Ray address string or None, got {address!r}")
    if on_row is not None and not callable(on_row):
        raise InvalidTypeError(f"on_row must be callable or None, got {on_row!r}")
    out = check_path("out", out)
    out.mkdir(parents=True, exist_ok=True)
    cfg_path = out / "study.json"
    record = {"config": config.to_dict(), "package_version": mm_phri_env.__version__}
    if cfg_path.is_file():
        old = json.loads(cfg_path.read_text(encoding="utf-8"))
        # keys added since a study was written read as their defaults
        if {**LATER_KEYS, **old.get("config", {})} != record["config"]:
            raise InvalidParameterError(
                f"{str(out)!r} holds a study of another configuration; use a new folder")
    else:
        cfg_path.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    all_jobs = jobs(config, out)
    first_seed = min(config.seeds)
    rows_path = out / ROWS
    done = {job_key(r) for r in read_rows(rows_path)}
    todo = [j for j in all_jobs if job_key(j) not in done]
    tasks = [(j, _episode_path({**j, "_first_seed": first_seed}, out, config.save_episodes))
             for j in todo]
    results = (_run_local(tasks, workers) if backend == "local"
               else _run_ray(tasks, workers, address))
    from tqdm import tqdm

    bar = tqdm(total=len(all_jobs), initial=len(all_jobs) - len(todo), desc="episodes",
               disable=not progress, unit="ep")
    writer = None
    with rows_path.open("a", encoding="utf-8", newline="") as fh:
        header_needed = rows_path.stat().st_size == 0
        for row in results:
            if writer is None:
                writer = csv.DictWriter(fh, fieldnames=list(row))
                if header_needed:
                    writer.writeheader()
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
            fh.flush()
            os.fsync(fh.fileno())
            bar.update(1)
            if on_row is not None:
                on_row(row)
    bar.close()
    return read_rows(rows_path)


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
