"""One episode of any robot, one record per control step, saved and loaded losslessly.

:func:`record_episode` runs an operator through an environment and keeps, for every control step
k, the state at the start of the step and what the step did: time, q, the commanded and the
executed q̇, the null-space part, the operator's wrench and the sensed one, the end-effector pose
and velocity, the intended pose (the task's reference sample due then) and its segment, m, γ, the
reward and its components, and the task's errors after the step. :class:`EpisodeLog` stores it as
read-only arrays plus JSON metadata (env, resolver, task, operator, seed, control period, joint
names, outcome) and writes one ``.npz`` file that loads back bit for bit.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from mm_phri_env import rewards as R
from mm_phri_env._validation import check_int, check_mapping, check_path
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    InvalidTypeError,
    NonFiniteInputError,
)

#: The per-step arrays of a log: name → description (T rows each).
FIELDS = {
    "t": "time of the step's start [s]",
    "q": "joint positions at the step's start (T, n)",
    "qdot": "commanded joint velocities of the step (T, n)",
    "q_velocity": "executed joint velocities at the step's start (T, n)",
    "wrench": "the operator's wrench during the step (T, n_task) [N, N·m]",
    "sensed_wrench": "the wrench after the sensor model (T, n_task)",
    "ee_pose": "end-effector pose at the step's start (T, 3 or 7)",
    "ee_velocity": "executed end-effector velocity at the step's start (T, n_task)",
    "intended": "the task's reference pose due at the step's start (T, 3 or 7)",
    "segment": "the reference's path segment at the step's start (T,), −1 for an approach",
    "secondary": "the null-space part of the commanded joint velocities (T, n)",
    "manipulability": "the arm's manipulability the resolver used (T,)",
    "gamma": "the activation γ (T,)",
    "reward": "the step's reward (T,)",
    "path_error": "distance from the path after the step [m] (T,)",
    "tracking_error": "distance from the reference sample due after the step [m] (T,)",
}
#: Per-step arrays a log may hold beyond :data:`FIELDS` (logs written before them lack them).
OPTIONAL_FIELDS = {
    "xdot": "the admittance's commanded end-effector velocity of the step (T, n_task)",
}


@dataclass(frozen=True, eq=False)
class EpisodeLog:
    """The record of one episode (T control steps); see :data:`FIELDS` for the arrays.

    Attributes:
        arrays: Name → read-only float64 array with T rows (every key of :data:`FIELDS`).
        reward_components: Reward term → (T,) array; they sum to ``reward``.
        meta: JSON-ready metadata: at least ``control_dt``, ``joint_names``, ``n_platform`` and
            ``outcome`` (``is_success``, ``unrecoverable``, ``truncated``, ``steps``).

    Raises:
        InvalidShapeError: if an array is missing or its rows differ.
        NonFiniteInputError: if an array holds NaN or inf.
        InvalidParameterError: if the metadata lacks a required key.
    """

    arrays: dict[str, np.ndarray]
    reward_components: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = [k for k in FIELDS if k not in self.arrays]
        if missing:
            raise InvalidShapeError(f"EpisodeLog lacks {', '.join(missing)}")
        for key in ("control_dt", "joint_names", "n_platform", "outcome"):
            if key not in self.meta:
                raise InvalidParameterError(f"EpisodeLog.meta lacks {key!r}")
        T = None
        cleaned: list[dict[str, np.ndarray]] = [{}, {}]
        for group, clean in zip((self.arrays, self.reward_components), cleaned, strict=True):
            for name, value in group.items():
                a = np.array(value, dtype=np.float64)
                if T is None:
                    T = a.shape[0] if a.ndim else 0
                if a.ndim == 0 or a.shape[0] != T:
                    raise InvalidShapeError(f"EpisodeLog.{name} has shape {a.shape}, expected {T} rows")
                if not np.isfinite(a).all():
                    raise NonFiniteInputError(f"EpisodeLog.{name} contains NaN or inf")
                a.setflags(write=False)
                clean[name] = a
        object.__setattr__(self, "arrays", cleaned[0])
        object.__setattr__(self, "reward_components", cleaned[1])
        object.__setattr__(self, "meta", json.loads(json.dumps(self.meta)))

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def n_steps(self) -> int:
        """Number of steps T."""
        return int(self.arrays["t"].shape[0])

    @property
    def control_dt(self) -> float:
        """The control period [s]."""
        return float(self.meta["control_dt"])

    @property
    def n_platform(self) -> int:
        """Number of platform joints (the leading columns of q)."""
        return int(self.meta["n_platform"])

    @property
    def success(self) -> bool:
        """Whether the task was completed."""
        return bool(self.meta["outcome"]["is_success"])

    def save(self, path: str | PathLike[str]) -> Path:
        """Write the log to one compressed ``.npz`` (parent folders are created); returns the path."""
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_name(p.name + ".npz")
        p.parent.mkdir(parents=True, exist_ok=True)
        data = {f"a_{k}": v for k, v in self.arrays.items()}
        data |= {f"r_{k}": v for k, v in self.reward_components.items()}
        data["meta"] = np.array(json.dumps(self.meta))
        # np.savez_compressed's format at zlib's fastest level: half its time, 1 % larger
        with zipfile.ZipFile(p, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
            for name, value in data.items():
                with zf.open(name + ".npy", "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)
        return p

    @classmethod
    def load(cls, path: str | PathLike[str]) -> EpisodeLog:
        """Read a log written by :meth:`save` (validated like a new one).

        Raises:
            InvalidParameterError: if the file is not an episode log.
        """
        path = check_path("path", path)
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {k[2:]: data[k] for k in data.files if k.startswith("a_")}
                comps = {k[2:]: data[k] for k in data.files if k.startswith("r_")}
        except (OSError, KeyError, ValueError) as err:
            raise InvalidParameterError(f"{str(path)!r} is not an episode log: {err}") from err
        return cls(arrays, comps, meta)


#: How long a paper run may go on after its path's last sample is due, for the end effector to
#: settle at the last target (a lagging platform takes a few seconds to catch up) [s].
SETTLE_TIME = 5.0


#: "Every row" (a slice), where the stepped rows are all of them.
ALL = slice(None)
#: Per-step fields read from the info at a step's start (log name → info key).
_START_FIELDS = {"q": "q", "q_velocity": "q_velocity", "ee_pose": "ee_pose",
                 "ee_velocity": "ee_velocity", "intended": "target"}
#: Per-step fields read from the step's own info (log name → info key).
_STEP_FIELDS = {"qdot": "qdot", "secondary": "secondary", "wrench": "wrench",
                "sensed_wrench": "sensed_wrench", "manipulability": "manipulability",
                "gamma": "gamma", "path_error": "path_error", "tracking_error": "tracking_error",
                "xdot": "xdot"}

#: A recorded column's source in a compiled loop (:func:`record_columns`): the step's start (the
#: row's last state row), the step's control row, its state row.
SRC_START, SRC_CONTROL, SRC_STATE = range(3)


def record_columns(layout: list[tuple[str, bool, slice, tuple[int, ...]]], engine_layout: Any
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Where each column of :func:`iter_episodes`' store comes from in the engine's rows.

    ``layout`` is the store's (name, is a reward term, columns, shape) list and
    ``engine_layout`` the engine's :class:`~mm_phri_env.envs.engine.Layout`. Returns (src, col):
    column c is column ``col[c]`` of the source ``src[c]`` (``SRC_*``), so a compiled loop
    writes a step as the step-by-step store does.
    """
    from mm_phri_env.envs.engine import info_columns

    lay = engine_layout
    columns = info_columns(lay)
    src: list[int] = []
    col: list[int] = []
    for name, term, cols, _ in layout:
        if term:
            where, at = SRC_STATE, [lay.terms.start + R.REWARD_NAMES.index(name)]
        elif name == "reward":
            where, at = SRC_STATE, [lay.reward]
        else:
            start = name in _START_FIELDS
            kind, c = columns[_START_FIELDS[name] if start else _STEP_FIELDS[name]]
            where = SRC_START if start else SRC_CONTROL if kind == "control" else SRC_STATE
            at = list(range(c.start, c.stop)) if isinstance(c, slice) else [c]
        if len(at) != cols.stop - cols.start:
            raise InvalidShapeError(f"the store's {name!r} has {cols.stop - cols.start} columns, "
                                    f"the engine's rows {len(at)}")
        src += [where] * len(at)
        col += at
    return np.array(src, dtype=np.int64), np.array(col, dtype=np.int64)


def _log(arrays: dict[str, np.ndarray], comps: dict[str, np.ndarray], robot: Any, dt: float,
         seed: int, outcome: dict[str, Any], segments: np.ndarray, meta: dict[str, Any] | None,
         reference: Any = None) -> EpisodeLog:
    """One episode's log from its per-step arrays (both recorders end here).

    ``reference`` is the episode's intended path (the reset info's); its last pose is kept in
    the metadata as ``target`` (the reach measures of :mod:`mm_phri_env.metrics` read it).
    """
    T = int(outcome["steps"])
    arrays = {**arrays, "t": np.arange(T) * dt,
              "segment": segments[np.minimum(np.arange(T), segments.shape[0] - 1)]}
    full = {"control_dt": dt, "joint_names": list(robot.joint_names),
            "n_platform": robot.n_platform, "manipulability_scale": robot.manipulability_scale,
            "seed": int(seed), "outcome": outcome,
            "n_segments": int(max(int(segments.max()) + 1, 1)), **(meta or {})}
    if reference is not None:
        full.setdefault("target", [float(v) for v in np.asarray(reference["pose"])[-1]])
    keep = [*FIELDS, *(name for name in OPTIONAL_FIELDS if name in arrays)]
    return EpisodeLog({name: arrays[name] for name in keep}, comps, full)


def record_episode(env: Any, operator: Any, seed: int, meta: dict[str, Any] | None = None,
                   max_steps: int | None = None, frames: dict[int, np.ndarray] | None = None,
                   stop_at_path_end: bool = False) -> EpisodeLog:
    """Run one episode of ``operator`` in ``env`` (reset with ``seed``) and log every step.

    Args:
        env: An mm-phri-env environment (wrapped or not).
        operator: Anything with ``reset(info, rng)`` and ``act(obs, info)``.
        seed: Seed of ``env.reset``; the operator gets a generator seeded with it.
        meta: Extra metadata to store (e.g. the study's resolver, operator and task names).
        max_steps: Stop after this many steps even if the env does not (None: run to the end).
        frames: If given, rendered RGB frames are put here (step → image) for each step key it
            already holds (the env needs ``render_mode="rgb_array"``).
        stop_at_path_end: Also stop :data:`SETTLE_TIME` after the intended path's last sample is
            due (the paper's runs; the time lets the end effector settle at the last target).

    Returns:
        The :class:`EpisodeLog`.
    """
    import gymnasium as gym

    from mm_phri_env.envs.base import MMPhriEnv, episode_info

    if not isinstance(env, gym.Env) or not isinstance(env.unwrapped, MMPhriEnv):
        raise InvalidTypeError(
            f"env must be an mm-phri-env environment (gym.make('mm_phri_env/...')), got {env!r:.80}")
    if not (callable(getattr(operator, "reset", None)) and callable(getattr(operator, "act", None))):
        raise InvalidTypeError(
            f"operator must have reset(info, rng) and act(obs, info), got {operator!r:.80}")
    seed = check_int("seed", seed, 0)
    if meta is not None:
        check_mapping("meta", meta)
    if max_steps is not None:
        check_int("max_steps", max_steps, 1)
    if frames is not None:
        check_mapping("frames", frames)
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    info = episode_info(env, info)
    operator.reset(info, np.random.default_rng(seed))
    rows: dict[str, list] = {name: [] for name in (*_START_FIELDS, *_STEP_FIELDS, "reward")}
    comps: dict[str, list] = {}
    dt = float(info["control_dt"])
    segments = np.asarray(info["reference"]["segment"])
    info_reference = info["reference"]
    outcome = {"is_success": False, "unrecoverable": False, "truncated": False, "steps": 0}
    k = 0
    wanted = set(frames) if frames is not None else set()
    path_end = segments.shape[0] - 1
    # a task ends when the end effector has settled at the last target: give it time for that
    settle_steps = round(SETTLE_TIME / dt)
    while max_steps is None or k < max_steps:
        if k in wanted:
            frames[k] = np.asarray(env.render())  # type: ignore[index]
        if stop_at_path_end and k >= path_end + settle_steps:
            break
        start = info
        obs, reward, terminated, truncated, info = env.step(operator.act(obs, start))
        for name, key in _START_FIELDS.items():
            rows[name].append(start[key])
        for name, key in _STEP_FIELDS.items():
            rows[name].append(info[key])
        rows["reward"].append(reward)
        for name, value in R.components(info).items():
            comps.setdefault(name, []).append(value)
        k += 1
        outcome = {"is_success": bool(info["is_success"]),
                   "unrecoverable": bool(info.get("unrecoverable", False)),
                   "truncated": bool(truncated), "steps": k}
        if terminated or truncated:
            break
    return _log({name: np.asarray(v) for name, v in rows.items()},
                {name: np.asarray(v) for name, v in comps.items()}, base.robot, dt, seed, outcome,
                segments, meta, info_reference)


def record_episodes(vec_env: Any, operator: Any, seeds: Any, metas: list[dict[str, Any]] | None = None,
                    max_steps: int | None = None, on_done: Any = None) -> list[EpisodeLog]:
    """Run one episode in every row of a native vector env at once and log each, as :func:`record_episode`.

    The list of :func:`iter_episodes`' logs; see there.
    """
    return list(iter_episodes(vec_env, operator, seeds, metas, max_steps, on_done))


#: Control steps per block of :func:`iter_episodes`' store (it grows a block at a time).
BLOCK = 1024


def iter_episodes(vec_env: Any, operator: Any, seeds: Any, metas: list[dict[str, Any]] | None = None,
                  max_steps: int | None = None, on_done: Any = None,
                  on_episode: Any = None, compiled: bool = True) -> Iterator[EpisodeLog]:
    """Run one episode in every row of a native vector env at once; then yield row i's log, i = 0, 1, ...

    Row i is reset with ``seeds[i]`` and its operator row with a generator seeded with it, so its
    log is bit for bit the one :func:`record_episode` writes for a single env of the same
    configuration, seed and person (tested). A row whose episode ends stands still (the vector
    env's ``active`` mask) while the others go on. The steps are kept in blocks of
    :data:`BLOCK` steps, each holding the rows still running when it began (float64: about 400
    bytes per robot-step on the planar robot), so the store grows with the steps the episodes
    take, not with the longest episode times N. Each log is cut out of the blocks when it is
    yielded, so a caller that turns each log into a row and drops it holds one log at a time
    besides the blocks.

    Args:
        vec_env: A :class:`~mm_phri_env.envs.vector.MMPhriVectorEnv` of N rows.
        operator: A batched operator (``reset(infos, rngs)``, ``act(obs, infos)`` → (N, n_task)),
            e.g. :class:`agents.ScriptedOperator` over N people.
        seeds: N env seeds (integers >= 0).
        metas: N dicts of extra metadata (default: none).
        max_steps: Stop every row after this many steps (None: at its own end).
        on_done: Called with the number of rows whose episode has ended, each time it grows
            (e.g. a progress bar's update).
        on_episode: Called with ``(i, log)`` as soon as row i's episode ends, its log the one
            the iterator yields for it later (a study writes each row as its episode ends, so a
            killed run loses only the episodes in flight).
        compiled: Let an operator that offers one (``operator.episode_loop``: the scripted
            people's) run the steps after the first as one compiled loop with the engine and
            this store, returning to Python only at its events (the same logs, bit for bit:
            tested); False steps one call at a time.

    Raises:
        InvalidTypeError: if ``vec_env`` is not a native vector env or ``operator`` lacks its
            methods, or ``on_done`` or ``on_episode`` is not callable.
        InvalidParameterError: on seeds or metas that are not one per row.
    """
    from mm_phri_env.envs.vector import MMPhriVectorEnv

    base = getattr(vec_env, "unwrapped", vec_env)
    if not isinstance(base, MMPhriVectorEnv):
        raise InvalidTypeError(
            f"vec_env must be a native vector env (gym.make_vec(..., vectorization_mode="
            f"'vector_entry_point')), got {vec_env!r:.80}")
    if not (callable(getattr(operator, "reset", None)) and callable(getattr(operator, "act", None))):
        raise InvalidTypeError(
            f"operator must have reset(infos, rngs) and act(obs, infos), got {operator!r:.80}")
    N = base.num_envs
    if not isinstance(seeds, list | tuple | np.ndarray) or len(seeds) != N:
        raise InvalidParameterError(f"seeds must be a list of {N} integers >= 0, got {seeds!r:.80}")
    seeds = [check_int("seeds entry", s, 0) for s in seeds]
    if metas is None:
        metas = [{} for _ in range(N)]
    if not isinstance(metas, list | tuple) or len(metas) != N:
        raise InvalidParameterError(f"metas must be a list of {N} dicts, got {metas!r:.80}")
    for m in metas:
        check_mapping("metas entry", m)
    if max_steps is not None:
        check_int("max_steps", max_steps, 1)
    if not isinstance(compiled, bool | np.bool_):
        raise InvalidTypeError(f"compiled must be True or False, got {compiled!r:.80}")
    for label, fn in (("on_done", on_done), ("on_episode", on_episode)):
        if fn is not None and not callable(fn):
            raise InvalidTypeError(f"{label} must be callable or None, got {fn!r:.80}")

    from gymnasium.vector import AutoresetMode

    if base.autoreset_mode is not AutoresetMode.NEXT_STEP:
        raise InvalidParameterError(
            f"iter_episodes needs a vector env in autoreset_mode 'next_step' (its resets carry "
            f"the episodes' paths), got {base.autoreset_mode.value!r}")
    obs, info = vec_env.reset(seed=list(seeds))
    operator.reset(info, [np.random.default_rng(s) for s in seeds])
    dt = float(base.envs[0].control_dt)
    segments = [np.asarray(info["reference"][i]["segment"]) for i in range(N)]
    references = [info["reference"][i] for i in range(N)]
    # every field of a step side by side in one float64 row per robot, so a step is one write:
    # blocks of (BLOCK, rows running, columns); ``layout`` names each field's columns and shape
    blocks: list[np.ndarray] = []
    layout: list[tuple[str, bool, slice, tuple[int, ...]]] = []  # name, is a reward term, ...

    def row(i: int, T: int) -> np.ndarray:
        # row i ran in every block up to step T's, each holding it at its own place
        return np.concatenate([b[:, slots[j][i]] for j, b in enumerate(blocks[: -(-T // BLOCK)])])[:T]

    def log_of(i: int) -> EpisodeLog:  # row i's log, cut out of the blocks once its episode ended
        T = int(steps[i])
        table = row(i, T)
        fields: dict[str, np.ndarray] = {}
        terms: dict[str, np.ndarray] = {}
        for name, term, cols, shape in layout:
            (terms if term else fields)[name] = table[:, cols].reshape(T, *shape)
        return _log(fields, terms, base.robot, dt, seeds[i], outcome[i], segments[i], metas[i],
                    references[i])

    # block b holds the rows running at its first step, in order: slots[b][i] is row i's place
    # in it (−1: ended before the block began); rows ended since then keep their place
    slots: list[np.ndarray] = []
    where: Any = ALL  # the places of the rows stepped at this step, in the current block

    def keep(k: int, parts: list[tuple[str, bool, Any]]) -> None:
        # the rows stepped at step k, in order: every field's values as one (rows, columns) write
        arrays = [np.asarray(v, dtype=np.float64) for _, _, v in parts]
        if not layout:
            c = 0
            for (name, term, _), a in zip(parts, arrays, strict=True):
                size = int(np.prod(a.shape[1:], dtype=np.int64))
                layout.append((name, term, slice(c, c + size), a.shape[1:]))
                c += size
        if k // BLOCK == len(blocks):
            blocks.append(np.zeros((BLOCK, width, layout[-1][2].stop)))
        K = arrays[0].shape[0]
        blocks[k // BLOCK][k % BLOCK, where] = np.concatenate(
            [a.reshape(K, -1) for a in arrays], axis=1)

    # the vector env's own lean step where nothing wraps it (the same step, without Gymnasium's
    # info: tested equal), else the public one
    lean = vec_env is base
    seen: dict[str, Any] = info  # what the operator reads: each row's latest info (a finished row's last)
    done = np.zeros(N, dtype=bool)
    steps = np.zeros(N, dtype=np.int64)
    outcome = [{"is_success": False, "unrecoverable": False, "truncated": False, "steps": 0}
               for _ in range(N)]
    k = 0
    width = N

    def finish(ended: np.ndarray) -> None:  # rows whose episode has just ended
        done[ended] = True
        if ended.size and callable(getattr(operator, "end_rows", None)):
            operator.end_rows(ended)  # an operator that keeps state across episodes notes their end
        if on_episode is not None:
            for i in ended.tolist():
                on_episode(i, log_of(i))
        if ended.size and on_done is not None:
            on_done(int(done.sum()))

    # after the first step, an operator may run the steps as a compiled loop of its own
    # (ScriptedOperator.episode_loop), returning here at a new block and at episodes' ends
    loop: Any = None
    while not done.all() and (max_steps is None or k < max_steps):
        live = ~done
        rows: Any = ALL if not done.any() else np.flatnonzero(live)
        if k % BLOCK == 0 and len(slots) == k // BLOCK:  # a new block, for the rows running now
            slot = np.full(N, -1, dtype=np.int64)
            width = N if rows is ALL else rows.size
            slot[rows] = np.arange(width)
            slots.append(slot)
        if loop is not None:
            if len(blocks) == k // BLOCK:
                blocks.append(np.zeros((BLOCK, width, layout[-1][2].stop)))
            idx = np.flatnonzero(live)
            k, event = loop.advance(k, max_steps, idx, blocks[-1], (len(blocks) - 1) * BLOCK,
                                    slots[-1], steps)
            if event == loop.END:
                ended = idx if max_steps is not None and k == max_steps else idx[loop.ended[idx]]
                for e in ended.tolist():
                    outcome[e] = loop.outcome(e, steps[e])
                finish(ended)
            continue
        if rows is ALL or rows.size == width:  # every row of the block steps
            where = ALL
        else:
            where = slots[-1][rows]
        actions = np.asarray(operator.act(obs, seen), dtype=np.float64)
        # the state at the step's start: the last info's
        parts: list[tuple[str, bool, Any]] = [
            (name, False, seen[key] if rows is ALL else seen[key][rows])
            for name, key in _START_FIELDS.items()]
        active = None if rows is ALL else live
        if lean:
            obs, reward, terminated, truncated, _, values, terms = base.step_rows(actions, active)
        else:
            obs, reward, terminated, truncated, step_info = vec_env.step(actions, active=active)
            values = {key: value if rows is ALL else value[rows]
                      for key, value in step_info.items()
                      if not key.startswith("_") and key not in R.REWARD_KEYS}
            terms = {name: value if rows is ALL else value[rows]
                     for name, value in R.components(step_info).items()}
        parts += [(name, False, values[key]) for name, key in _STEP_FIELDS.items()]
        parts.append(("reward", False, reward if rows is ALL else reward[rows]))
        parts += [(name, True, value) for name, value in terms.items()]
        keep(k, parts)
        if k == 0:  # from now on the operator reads each row's latest step info, kept in place
            seen = {key: np.array(value) for key, value in values.items()}
        elif rows is ALL and lean:  # the lean step's arrays are fresh every step: kept as they are
            seen = values
        else:  # the same keys as at the first step, written in place (a wrapper's own stay its)
            for key, value in seen.items():
                value[rows] = values[key]
        steps[rows] += 1
        ended = np.flatnonzero(live & (terminated | truncated))
        if max_steps is not None and k + 1 == max_steps:
            ended = np.flatnonzero(live)
        for e in ended:
            outcome[e] = {"is_success": bool(seen["is_success"][e]),
                          "unrecoverable": bool(seen["unrecoverable"][e]),
                          "truncated": bool(truncated[e]), "steps": int(steps[e])}
        finish(ended)
        k += 1
        if k == 1 and lean and compiled and callable(getattr(operator, "episode_loop", None)):
            src, col = record_columns(layout, base.engine.layout) if base.engine else (None, None)
            if src is not None:
                loop = operator.episode_loop(
                    base, src, col, {key: seen[key] for key in _START_FIELDS.values()})

    def cut() -> Iterator[EpisodeLog]:  # every episode has run: the logs, one at a time
        for i in range(N):
            yield log_of(i)

    return cut()
