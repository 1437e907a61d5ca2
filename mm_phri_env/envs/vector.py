"""A native vector environment: N robots stepped as N rows of one step engine.

``gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=N, vectorization_mode="vector_entry_point")``
(or MobileUR10e-v0) returns a :class:`MMPhriVectorEnv`. Each sub-env is a full single environment
built from the same keyword arguments (so it owns copies of the task, base model and plant, and
its own random generator); the vector env uses them for resets, and steps them all at once.

When every sub-env runs on the step engine (:mod:`mm_phri_env.envs.engine`) with one setting, a
step is one :class:`~mm_phri_env.envs.engine.StepEngine` over the stepped rows, the engine whose
one row is a single env's step:

    run_rows (action, transducer, F/T model, admittance, per row) → one batched resolver call →
    run_rows (drive, MuJoCo's calls, state, task, rewards, termination, observation, per row)

with a component of the user's own (sensor, admittance, resolver, base model, task) running its
own stage in Python between the passes. So a sub-env's trajectory is bit-identical to a single
env's with the same seed and actions, through resets (tested). Otherwise (a plant of the user's
own, or sub-envs with different settings) each sub-env takes its own step, the single env's.
Autoreset: Gymnasium 1.x's three modes, chosen with ``autoreset_mode`` and read back from the
attribute of that name (as Gymnasium's own vector envs carry it):

- ``"next_step"`` (the default, Gymnasium's): the step after a sub-env's episode ends resets it and
  returns its first observation with reward 0;
- ``"same_step"``: the step that ends an episode resets the sub-env at once and returns its first
  observation, the last one in ``info["final_obs"]`` and the step's info in ``info["final_info"]``
  (each beside its ``_final_…`` mask);
- ``"disabled"``: nothing resets by itself; reset the ended rows with
  ``reset(options={"reset_mask": mask})`` before stepping them again.

In the same-step and disabled modes (those torchrl takes) a reset row's info, from ``reset`` or
an autoreset, holds only the numeric keys every step has (:data:`ROW_INFO_KEYS`), so libraries
that read the reset's info as the spec of every step's see one key set; the episode's path and
settings are on the sub-env (``vec.envs[i].task.reference``, ``.admittance_params``,
``.wrench_scale``, ``.control_dt``, ``.time_limit``, all in ``.episode_info``). Next-step mode's
reset infos carry them beside the numeric keys, for the package's batched operators, which read
each reset row's path there.

``max_episode_steps`` (``gym.make_vec(..., max_episode_steps=K)``) truncates each sub-env's
episode at K steps where its task's own time limit has not ended it first.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mm_phri_env._validation import as_real_array, check_int
from mm_phri_env.envs.base import (
    CONTROL_INFO_KEYS,
    REWARD_KEYS,
    REWARD_NAMES,
    MMPhriEnv,
)
from mm_phri_env.envs.engine import (
    STAGES,
    StepEngine,
    engine_settings,
    info_columns,
    layouts,
    same_settings,
)
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    MMPhriError,
    NonFiniteInputError,
    UnknownNameError,
)

#: Most sub-environments one vector env holds.
MAX_NUM_ENVS = 65536

#: The autoreset modes by name: ours, then Gymnasium's own spellings of the same three.
AUTORESET_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
                   "disabled": AutoresetMode.DISABLED, **{m.value: m for m in AutoresetMode}}

#: Keys of every step's ``info`` (batched along the first axis), as in the single env.
STEP_INFO_KEYS = ("manipulability", "gamma", "qdot", "q", "q_velocity", "ee_pose", "ee_velocity",
                  "target", "tracking_error", "path_error", "progress", "is_success", "step",
                  "xdot", "wrench", "measured_wrench", "sensed_wrench", "task_scale", "primary",
                  "secondary", "unrecoverable")


#: The keys a reset row carries into a step's info in same-step autoreset (those of the reset's
#: info that every step has).
ROW_INFO_KEYS = (*(k for k in STEP_INFO_KEYS
                   if k not in (*CONTROL_INFO_KEYS, "task_scale", "unrecoverable")), *REWARD_KEYS)


class RowArrays(NamedTuple):
    """A vector env's per-row bookkeeping, live (:meth:`MMPhriVectorEnv.row_arrays`).

    ``steps`` (N,) int64 each row's steps this episode (info's ``step``), ``progress`` (N,)
    the task's progress, ``elapsed`` (N,) int64 the steps its time limit counts, ``limits``
    (N,) int64 that limit (the task's, cut to ``max_episode_steps``; a copy), ``autoreset`` (N,)
    bool the rows whose episode has ended, ``obs`` (N, observation size) float32 the latest
    observations.
    """

    steps: np.ndarray
    progress: np.ndarray
    elapsed: np.ndarray
    limits: np.ndarray
    autoreset: np.ndarray
    obs: np.ndarray


class MMPhriVectorEnv(VectorEnv):
    """N sub-environments of one env class stepped together (see the module docstring).

    Args:
        env_class: The single env class (:class:`~mm_phri_env.envs.PlanarMMEnv` or
            :class:`~mm_phri_env.envs.MobileUR10eEnv`).
        num_envs: Number of sub-environments, in [1, :data:`MAX_NUM_ENVS`].
        max_episode_steps: Steps after which a sub-env's episode is truncated, if its task's own
            time limit has not ended it first (None: the task's limit alone), as ``gym.make``'s
            ``max_episode_steps`` does for a single env.
        autoreset_mode: ``"next_step"``, ``"same_step"`` or ``"disabled"`` (or the
            ``gymnasium.vector.AutoresetMode``): see the module docstring.
        share_model: Let the sub-envs' plants step on one MjModel where they can (the planar
            robot's plant; see ``MujocoPlant.share_model``): the same results, less memory and
            a cheaper physics step. :attr:`shares_model` says whether they do. With False each
            sub-env keeps its own copy, to edit it alone (e.g. to vary a mass per sub-env).
        **kwargs: Keyword arguments of the single env, shared by every sub-env (instances are
            copied per sub-env by the single env's constructor).

    Raises:
        InvalidParameterError: on a bad ``num_envs`` or ``max_episode_steps``; the single env's
            errors for bad keyword arguments.
        UnknownNameError: on an unknown ``autoreset_mode`` (the message lists the three).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(self, env_class: type[MMPhriEnv], num_envs: int, max_episode_steps: int | None = None,
                 share_model: bool = True, autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **kwargs: Any) -> None:
        self.num_envs = check_int("num_envs", num_envs, 1, MAX_NUM_ENVS)
        self.metadata = dict(self.metadata)
        self.autoreset_mode = autoreset_mode
        if max_episode_steps is not None:
            check_int("max_episode_steps", max_episode_steps, 1)
        self.max_episode_steps = max_episode_steps
        if not isinstance(share_model, bool | np.bool_):
            raise InvalidParameterError(f"share_model must be True or False, got {share_model!r}")
        self.envs: list[MMPhriEnv] = [env_class(**kwargs) for _ in range(self.num_envs)]
        e0 = self.envs[0]
        #: Whether every sub-env's plant steps on sub-env 0's MjModel (see ``share_model``).
        self.shares_model = bool(share_model) and self.num_envs > 1 and all(
            [e.share_model_with(e0) for e in self.envs[1:]])
        self.render_mode = e0.render_mode
        self.metadata = {**e0.metadata, "autoreset_mode": self._autoreset_mode}
        self.single_action_space = e0.action_space
        self.single_observation_space = e0.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        r = e0.robot
        self.robot = r
        self._n, self._t, self._np = r.n, r.n_task, r.n_platform
        self._planar = r.pose_layout == "planar"
        self._dt = e0.control_dt
        self._skip = e0.frame_skip
        self._m_scale = r.manipulability_scale
        self._w = e0.weights
        self._scale = e0.wrench_scale.copy()
        #: The step engine over every sub-env's row, when they all run on it with one setting
        #: (chosen again at each reset); None: each sub-env takes its own step.
        self.engine: StepEngine | None = None
        N = self.num_envs
        self._progress = np.zeros(N)
        self._steps = np.zeros(N, dtype=np.int64)
        self._elapsed = np.zeros(N, dtype=np.int64)
        self._limits = np.zeros(N, dtype=np.int64)
        self._autoreset = np.zeros(N, dtype=bool)
        obs_size = e0.observation_space.shape[0]  # type: ignore[index]
        self._obs = np.zeros((N, obs_size), dtype=np.float32)
        # the observation's final target (version 2): each row's, written at its reset; the
        # compiled rows write the entries before it
        self._goal_size = e0.goal_size
        self._goal = np.zeros((N, self._goal_size), dtype=np.float32)
        # where the rows hold each step info value (the info and a compiled recorder read them so)
        self._columns = info_columns(layouts(self._n, self._t, self._planar))
        self._ready = False

    def row_arrays(self) -> RowArrays:
        """The rows' bookkeeping arrays, for a loop that steps the engine's rows itself.

        The arrays themselves (``limits`` excepted), so a compiled loop that writes them as
        :meth:`step_rows` would leaves the env as :meth:`step_rows` leaves it; read them again
        after a reset. :func:`mm_phri_env.episode_log.iter_episodes`' compiled episodes use them.
        """
        limits = (self._limits.copy() if self.max_episode_steps is None
                  else np.minimum(self._limits, self.max_episode_steps))
        return RowArrays(self._steps, self._progress, self._elapsed, limits, self._autoreset,
                         self._obs)

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """How an ended sub-env is reset (see the module docstring); settable between steps.

        Raises:
            UnknownNameError: on setting a mode other than the three (the message lists them).
        """
        return self._autoreset_mode

    @autoreset_mode.setter
    def autoreset_mode(self, value: str | AutoresetMode) -> None:
        if isinstance(value, AutoresetMode):
            mode = value
        elif isinstance(value, str) and value in AUTORESET_MODES:
            mode = AUTORESET_MODES[value]
        else:
            raise UnknownNameError("autoreset_mode", value, AUTORESET_MODES)
        self._autoreset_mode = mode
        self.metadata["autoreset_mode"] = self._autoreset_mode

    # -- reset ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-env (or those in ``options["reset_mask"]``).

        ``seed``: None, one int (sub-env i gets ``seed + i``) or a list of N ints or Nones.

        Raises:
            InvalidParameterError: on a bad seed list or reset mask.
        """
        N = self.num_envs
        if seed is None or (isinstance(seed, int | np.integer) and not isinstance(seed, bool)):
            seeds: list[int | None] = [None] * N if seed is None else [int(seed) + i for i in range(N)]
        elif isinstance(seed, list | tuple) and len(seed) == N:
            seeds = list(seed)
        else:
            raise InvalidParameterError(f"seed must be None, an int or a list of {N} seeds, got {seed!r}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(N, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (N,) or mask.dtype != np.bool_:
                raise InvalidParameterError(
                    f"options['reset_mask'] must be a ({N},) bool array, got {mask!r}")
        if not self._ready and not mask.all():
            raise MMPhriError("the first reset() must reset every sub-env (no reset_mask)")
        infos: dict[str, Any] = {}
        numeric = self._autoreset_mode is not AutoresetMode.NEXT_STEP
        for i in np.flatnonzero(mask):
            info = self._reset_one(int(i), seeds[i], options or None, choose=False)
            if numeric:  # the keys every step has (see the module docstring)
                info = {k: info[k] for k in ROW_INFO_KEYS}
            infos = self._add_info(infos, info, int(i))
        self._choose_path()  # once for all the sub-envs reset here
        self._ready = True
        return self._obs.copy(), infos

    def _reset_one(self, i: int, seed: int | None, options: dict[str, Any] | None,
                   choose: bool = True) -> dict[str, Any]:
        env = self.envs[i]
        obs, info = env.reset(seed=seed, options=options)
        self._obs[i] = obs
        if self._goal_size:
            self._goal[i] = obs[-self._goal_size:]
        self._progress[i] = 0.0
        self._steps[i] = 0
        self._elapsed[i] = 0
        self._limits[i] = env.time_limit_steps
        self._autoreset[i] = False
        if choose:  # after the row holds the new episode (a change of path syncs every row)
            engine = self.engine
            if engine is None or not engine.holds(i) or not engine.bind(i):
                self._choose_path()  # a component swapped, or the settings changed, at this reset
        # next-step mode's reset rows carry the episode's path and settings (the package's
        # batched operators read them there); the other modes keep only the numeric keys
        assert env.episode_info is not None  # set by its reset
        return {**info, **env.episode_info}

    @property
    def python_stages(self) -> tuple[str, ...]:
        """The stages (:data:`~mm_phri_env.envs.engine.STAGES`) a step runs in Python.

        On the engine, the stages of the sub-envs' components of the user's own; otherwise those
        any sub-env's own step runs in Python (every stage but the physics on the reference
        path).
        """
        if self.engine is not None:
            return self.engine.python_stages
        own = {s for e in self.envs for s in e.python_stages}
        return tuple(s for s in STAGES if s in own)

    def _same_settings(self, i: int) -> bool:
        """Whether sub-env i's engine settings (:func:`engine_settings`) are sub-env 0's.

        The engine steps one setting for all rows (a task drawn per episode with its own
        tolerances, or a base model swapped for one with another lag, sends the sub-envs to
        their own steps until the settings agree again).
        """
        return same_settings(tuple(engine_settings(self.envs[i])),
                             tuple(engine_settings(self.envs[0])))

    def _choose_path(self) -> None:
        """Choose how the sub-envs step: one engine over all rows, or each sub-env its own step.

        One engine where every sub-env runs on the engine with one setting; else each sub-env
        steps on its own (its own engine of one row, or the reference path).
        """
        envs = self.envs
        ok = (all(e.compiled for e in envs)
              and all(self._same_settings(i) for i in range(1, self.num_envs)))
        if ok:  # a new engine: it takes the components and settings as they are now
            self.engine = StepEngine(envs)
            for i in range(self.num_envs):
                self.engine.bind(i)
            return
        if self.engine is not None and self._ready:
            # mid-episode: the sub-envs take their state back from the rows, for their own steps
            for i, env in enumerate(envs):
                env.adopt_row(self._progress[i], self._steps[i])
        self.engine = None

    # -- step -------------------------------------------------------------------------------------
    def step(self, actions: Any, active: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-env with its row of ``actions`` (N, n_task); see the module docstring.

        ``active`` (optional, (N,) bool): only these sub-envs step (or autoreset); the others stand
        still this call (their observation unchanged, reward 0, not done, a pending autoreset kept),
        so a caller that holds each action for several steps can stop the rows whose episode ended
        inside the hold.

        Raises:
            MMPhriError: before the first :meth:`reset`; with ``autoreset_mode`` ``"same_step"``
                or ``"disabled"``, on a row left ended (by :meth:`step_rows`, or not reset).
            InvalidShapeError / NonFiniteInputError: on actions of the wrong shape or with NaN/inf.
            InvalidParameterError: on an ``active`` that is not an (N,) bool array.
        """
        A, active, resetting, idx = self._prepare(actions, active)
        if resetting.any() and self.autoreset_mode is not AutoresetMode.NEXT_STEP:
            raise MMPhriError(
                f"rows {np.flatnonzero(resetting).tolist()} ended their episode and autoreset_mode "
                f"is {self.autoreset_mode.value!r}: reset them with "
                f"reset(options={{'reset_mask': mask}}) before stepping them")
        N = self.num_envs
        rewards = np.zeros(N)
        terminated = np.zeros(N, dtype=bool)
        truncated = np.zeros(N, dtype=bool)
        all_step = idx.size == N
        infos: dict[str, Any] = {}
        if idx.size:
            values, comps = self._step_rows(idx, all_step, A if all_step else A[idx], rewards,
                                            terminated, truncated)
            infos = self._batched_info(idx, all_step, values, comps)
        for i in np.flatnonzero(resetting):
            infos = self._add_info(infos, self._reset_one(int(i), None, None), int(i))
        done = terminated | truncated
        if self.autoreset_mode is AutoresetMode.SAME_STEP and done.any():
            # the ended rows' last observation and info, then their first observation in place
            infos["final_obs"], infos["_final_obs"] = self._obs.copy(), done.copy()
            infos["final_info"], infos["_final_info"] = _masked(infos, done), done.copy()
            stale = [k for k in STEP_INFO_KEYS if k not in ROW_INFO_KEYS and k in infos]
            for k in stale:  # the ended step's control values are not the new episode's
                infos[k], infos["_" + k] = infos[k].copy(), infos["_" + k].copy()
            for i in np.flatnonzero(done):
                # the new episode's numeric keys only: the reset's path and settings stay on the
                # sub-env (vec.envs[i].task.reference), so every step's info has the same keys
                first = self._reset_one(int(i), None, None)
                infos = self._add_info(infos, {k: first[k] for k in ROW_INFO_KEYS}, int(i))
                for k in stale:  # kept as keys (one key set), zeroed and masked out for the row
                    infos[k][i] = 0
                    infos["_" + k][i] = False
            done = np.zeros(N, dtype=bool)
        kept = self._autoreset & ~active if active is not None else False  # pending, stood still
        self._autoreset = done | kept
        return self._obs.copy(), rewards, terminated, truncated, infos

    def step_rows(self, actions: Any, active: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                             dict[str, np.ndarray], dict[str, np.ndarray]]:
        """:meth:`step` for a recorder that reads the stepped rows itself, without Gymnasium's info.

        The same step as :meth:`step` (same arguments, same checks), for rows none of which has an
        autoreset pending. Returns the observations, rewards, terminated and truncated (N rows,
        as :meth:`step`), the stepped rows ``idx``, and their info values and reward terms: each
        key of :data:`STEP_INFO_KEYS` and of the reward components, an array of ``idx.size``
        rows (the ``_key`` masks and the N-row padding of :meth:`step`'s info are not built).
        :func:`mm_phri_env.episode_log.iter_episodes` steps through it. It resets nothing in any
        ``autoreset_mode``: an ended row waits for :meth:`step` (next-step mode) or a
        ``reset(options={"reset_mask": …})``.

        Raises:
            MMPhriError: if a row to step has an autoreset pending (step it with :meth:`step`),
                or before the first :meth:`reset`.
        """
        A, active, resetting, idx = self._prepare(actions, active)
        if resetting.any():
            raise MMPhriError(
                f"rows {np.flatnonzero(resetting).tolist()} have an autoreset pending: step them "
                f"with step(), or leave them out of active")
        N = self.num_envs
        rewards = np.zeros(N)
        terminated = np.zeros(N, dtype=bool)
        truncated = np.zeros(N, dtype=bool)
        values: dict[str, np.ndarray] = {}
        comps: dict[str, np.ndarray] = {}
        all_step = idx.size == N
        if idx.size:
            values, comps = self._step_rows(idx, all_step, A if all_step else A[idx], rewards,
                                            terminated, truncated)
        kept = self._autoreset & ~active if active is not None else False
        self._autoreset = terminated | truncated | kept
        return self._obs.copy(), rewards, terminated, truncated, idx, values, comps

    def _prepare(self, actions: Any, active: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
        """A step's checks: the actions (N, t), ``active``, the rows to reset and those to step."""
        if not self._ready:
            raise MMPhriError("call reset() before step()")
        N, t = self.num_envs, self._t
        A = as_real_array("actions", actions)
        if A.shape != (N, t):
            raise InvalidShapeError(f"actions must have shape ({N}, {t}), got {A.shape}")
        if not np.isfinite(A).all():
            raise NonFiniteInputError(f"actions contain NaN or inf: {A!r}")
        if active is None:
            resetting = self._autoreset.copy()
            idx = np.flatnonzero(~resetting)
        else:
            active = np.asarray(active)
            if active.shape != (N,) or active.dtype != np.bool_:
                raise InvalidParameterError(f"active must be a ({N},) bool array, got {active!r}")
            resetting = self._autoreset & active
            idx = np.flatnonzero(~self._autoreset & active)
        return A, active, resetting, idx

    def _step_rows(self, idx: np.ndarray, all_step: bool, A: np.ndarray, rewards: np.ndarray,
                   terminated: np.ndarray, truncated: np.ndarray
                   ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Step the sub-envs ``idx`` (A holds their actions) and fill their rows of the outputs.

        Returns their info values and reward terms (``idx.size`` rows each).
        """
        rows = slice(None) if all_step else idx
        if self.engine is None:
            values, comps, reward, success, unrecoverable = self._step_objects(idx, A)
        else:
            values, comps, reward, success, unrecoverable = self._step_compiled(idx, rows, A)
        rewards[idx] = reward
        terminated[idx] = success | unrecoverable
        self._elapsed[rows] += 1
        # each sub-env's own time limit (its task's), cut to max_episode_steps as gym.make's
        # TimeLimit cuts a single env's
        limit = self._limits[rows] if self.max_episode_steps is None else np.minimum(
            self._limits[rows], self.max_episode_steps)
        truncated[idx] = (self._elapsed[rows] >= limit) & ~terminated[idx]
        return values, comps

    def _step_compiled(self, idx: np.ndarray, rows: slice | np.ndarray, A: np.ndarray
                       ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray,
                                  np.ndarray, np.ndarray]:
        """The sub-envs' step as rows of the engine."""
        engine, envs = self.engine, self.envs
        assert engine is not None
        out = engine.step(idx, A, self._progress[rows])
        lay = engine.layout
        ctl, block, packed, obs = out.control, out.state, out.codes, out.obs
        terms = block[:, lay.terms]
        reward = block[:, lay.reward]
        success = (packed & 4) != 0
        unrecoverable = ((packed & 2) != 0) | ((packed & 1) == 0)
        steps = self._steps[rows] + 1
        self._steps[rows] = steps
        self._progress[rows] = block[:, lay.progress]
        self._obs[rows] = obs  # the final target's entries included (the engine holds them)
        held = {key: (ctl if src == "control" else block)[:, c]
                for key, (src, c) in self._columns.items()}
        held.update(is_success=success, step=steps, unrecoverable=unrecoverable)
        values = {key: held[key] for key in STEP_INFO_KEYS}
        ee = held["ee_pose"]
        comps = {name: terms[:, j] for j, name in enumerate(REWARD_NAMES)}
        if self.render_mode is not None:  # the drawn trace, as the single env's step extends it
            for j, i in enumerate(idx.tolist()):
                envs[i].extend_trace(ee[j])
        return values, comps, reward, success, unrecoverable

    def _step_objects(self, idx: np.ndarray, A: np.ndarray
                      ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray,
                                 np.ndarray, np.ndarray]:
        """Each sub-env's own step (a plant of the user's own, or mixed settings)."""
        envs = self.envs
        obs, infos, rewards = [], [], []
        for k, i in enumerate(idx.tolist()):
            o, r, _, info = envs[i].step_row(A[k])
            obs.append(o)
            infos.append(info)
            rewards.append(r)
        values = {key: np.array([info[key] for info in infos]) for key in STEP_INFO_KEYS}
        comps = {name: np.array([info[key] for info in infos])
                 for name, key in zip(REWARD_NAMES, REWARD_KEYS, strict=True)}
        rows = idx
        self._obs[rows] = np.array(obs)
        self._steps[rows] = values["step"]
        self._progress[rows] = values["progress"]
        return (values, comps, np.array(rewards, dtype=np.float64), values["is_success"],
                values["unrecoverable"])

    def _batched_info(self, idx: np.ndarray, all_step: bool, values: dict[str, np.ndarray],
                      comps: dict[str, np.ndarray]) -> dict[str, Any]:
        """Gymnasium's vector ``info``: every key an (N, ...) array beside its ``_key`` mask."""
        N = self.num_envs
        mask = np.ones(N, dtype=bool) if all_step else np.isin(np.arange(N), idx)
        infos: dict[str, Any] = {}

        def put(target: dict[str, Any], key: str, value: np.ndarray) -> None:
            if all_step:
                target[key] = value
            else:
                full = np.zeros((N, *value.shape[1:]), dtype=value.dtype)
                full[idx] = value
                target[key] = full
            target["_" + key] = mask.copy()

        for key in STEP_INFO_KEYS:
            put(infos, key, values[key])
        for name, key in zip(REWARD_NAMES, REWARD_KEYS, strict=True):
            put(infos, key, comps[name])
        return infos

    # -- rendering and closing ----------------------------------------------------------------------
    def render(self) -> tuple[np.ndarray, ...] | None:
        """Each sub-env's frame (``render_mode="rgb_array"``), or None without a render mode."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        return tuple(e.render() for e in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Close every sub-env's renderer."""
        for e in self.envs:
            e.close()

    def __repr__(self) -> str:
        return f"MMPhriVectorEnv({type(self.envs[0]).__name__}, num_envs={self.num_envs})"


def _masked(infos: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """A batched info with every ``_key`` mask cut to ``mask`` (the ended rows' ``final_info``)."""
    out: dict[str, Any] = {}
    for key, value in infos.items():
        if key.startswith("_"):
            out[key] = value & mask
        elif isinstance(value, dict):
            out[key] = _masked(value, mask)
        else:
            out[key] = value.copy() if isinstance(value, np.ndarray) else value
    return out


def make_planar_vector(num_envs: int, max_episode_steps: int | None = None,
                       share_model: bool = True,
                       autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                       **kwargs: Any) -> MMPhriVectorEnv:
    """The vector entry point of ``mm_phri_env/PlanarMM-v0``."""
    from mm_phri_env.envs.planar import PlanarMMEnv

    return MMPhriVectorEnv(PlanarMMEnv, num_envs, max_episode_steps, share_model,
                           autoreset_mode, **kwargs)


def make_mobile_ur10e_vector(num_envs: int, max_episode_steps: int | None = None,
                             share_model: bool = True,
                             autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                             **kwargs: Any) -> MMPhriVectorEnv:
    """The vector entry point of ``mm_phri_env/MobileUR10e-v0``."""
    from mm_phri_env.envs.mobile_ur10e import MobileUR10eEnv

    return MMPhriVectorEnv(MobileUR10eEnv, num_envs, max_episode_steps, share_model,
                           autoreset_mode, **kwargs)

