"""Scripted people's episodes run as one compiled loop with the step engine and the recorder.

:class:`ScriptedLoop` is what :meth:`agents.ScriptedOperator.episode_loop` hands
:func:`mm_phri_env.episode_log.iter_episodes`: it runs the group's steps in
:func:`agents._episode_kernels.scripted_steps` and carries out, in Python, only what the
step-by-step path does in Python too (the planner's decisions, the body's draws), so the logs
are that path's bit for bit. :func:`loop_refusal` says why a group steps one call at a time
instead.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from agents import _episode_kernels as EK
from mm_phri_env.envs.engine import info_columns
from mm_phri_env.exceptions import NonFiniteInputError

if TYPE_CHECKING:
    from agents.human import ScriptedOperator

#: A step bound where the caller sets none.
NO_LIMIT = 2**62


def loop_refusal(operator: ScriptedOperator, vec_env: Any) -> str | None:
    """Why ``operator``'s rows of ``vec_env`` cannot run as a compiled loop, or None.

    They can where the operator is compiled, ``vec_env`` is a native vector env (unwrapped, not
    rendering) on one engine, and a step of its rows is one compiled pass
    (:meth:`~mm_phri_env.envs.engine.StepEngine.one_pass`), or two around the batched solve
    (:meth:`~mm_phri_env.envs.engine.StepEngine.split_at_solve`, for 64 rows or more): every
    component the package's own, no sensor noise or slip to draw.
    """
    from mm_phri_env.envs.vector import MMPhriVectorEnv

    if not isinstance(vec_env, MMPhriVectorEnv):
        return f"the env is a {type(vec_env).__name__}, not an unwrapped native vector env"
    if not operator.compiled:
        return "the operator runs its numpy reference (compiled=False)"
    if operator.n != vec_env.num_envs or getattr(operator, "_single", False):
        return f"the operator has {operator.n} rows, the env {vec_env.num_envs}"
    if vec_env.render_mode is not None:
        return "the env renders (its trace is drawn step by step)"
    engine = vec_env.engine
    if engine is None:
        return "the sub-envs take their own steps (not one engine)"
    if not (engine.one_pass(vec_env.num_envs) or engine.split_at_solve()):
        return ("a step is not one compiled pass or two around the batched solve (a component "
                "of one's own, sensor noise, or a slip)")
    return None


class ScriptedLoop:
    """A group's compiled steps (see the module docstring); built by ``episode_loop``.

    Args:
        operator: The group's :class:`~agents.ScriptedOperator` (reset, one step taken).
        vec_env: Its native vector env (:func:`loop_refusal` is None).
        src, col: Each recorded column's source (``SRC_START``, ``SRC_CONTROL``,
            ``SRC_STATE`` of :mod:`mm_phri_env.episode_log`) and column in it, by info key
            through :func:`~mm_phri_env.envs.engine.info_columns`.
        start: Each row's latest step info values of the step's start fields (``q``,
            ``q_velocity``, ``ee_pose``, ``ee_velocity``, ``target``), (N, ·) each.
    """

    #: :meth:`advance`'s events: a new store block is due, or episodes ended.
    BLOCK, END = EK.EV_BLOCK, EK.EV_END

    def __init__(self, operator: ScriptedOperator, vec_env: Any, src: np.ndarray,
                 col: np.ndarray, start: dict[str, np.ndarray]) -> None:
        self._op = operator
        self._vec = vec_env
        self._engine = vec_env.engine
        lay = self._engine.layout
        N = vec_env.num_envs
        self._src = np.ascontiguousarray(src, dtype=np.int64)
        self._col = np.ascontiguousarray(col, dtype=np.int64)
        self._last_state = np.zeros((N, lay.state_size))
        columns = info_columns(lay)
        for key, values in start.items():
            self._last_state[:, columns[key][1]] = np.asarray(values, dtype=np.float64).reshape(N, -1)
        self._ee_cols = np.arange(lay.ee.start, lay.ee.stop, dtype=np.int64)
        self._vel_cols = np.arange(lay.ee_vel.start, lay.ee_vel.stop, dtype=np.int64)
        k = lay.action.stop - lay.action.start
        self._ee = np.zeros((N, self._ee_cols.size))
        self._vel = np.zeros((N, k))
        self._ref_now = (np.zeros((N, self._ee_cols.size)), np.zeros((N, k)))
        self._action = np.zeros((N, k), dtype=np.float32)
        self._felt = np.array(operator.body.last_force, dtype=np.float64)
        self._pushed = np.zeros_like(self._felt)
        self._rows = vec_env.row_arrays()
        self._state = np.zeros(6, dtype=np.int64)
        #: (N, 3) each row's success, loss and truncation at its last step.
        self.flags = np.zeros((N, 3), dtype=np.bool_)
        #: (N,) the rows whose episode ended at their last step.
        self.ended = np.zeros(N, dtype=np.bool_)
        self._progress_col = lay.progress

    def advance(self, k: int, max_steps: int | None, idx: np.ndarray, store: np.ndarray,
                block_start: int, slot: np.ndarray, row_steps: np.ndarray) -> tuple[int, int]:
        """Run steps from ``k`` for the rows ``idx`` until a new store block or an episode's end.

        ``store`` is the block that began at step ``block_start`` (``slot`` its places);
        ``row_steps`` the recorder's step counts (advanced in place). Returns the next step
        and ``EV_BLOCK`` or ``EV_END`` (rows ended: :attr:`ended`; or ``max_steps`` reached).

        Raises:
            NonFiniteInputError: as the vector env's step, on a non-finite action or the
                resolver's refusal.
        """
        op, engine, rows = self._op, self._engine, self._rows
        K = idx.shape[0]
        lay = engine.layout
        t = self._action.shape[1]
        actions = np.zeros((K, t))
        prev = np.zeros(K)
        ctl = np.empty((K, lay.control_size))
        block = np.empty((K, lay.state_size))
        obs = np.empty((K, rows.obs.shape[1]), dtype=np.float32)
        codes = np.empty(K, dtype=np.int64)
        noises, slips = np.empty((K, 0)), np.empty((K, 0))
        state = self._state
        state[EK.K_STEP] = k
        state[EK.K_PHASE] = EK.P_PERCEIVE
        state[EK.K_BLOCK_START] = block_start
        state[EK.K_MAX] = NO_LIMIT if max_steps is None else max_steps
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        in_pass = engine.one_pass(K)  # else two passes around the batched solve (step()'s plan)
        while True:
            parts = op.kernel_parts()
            noise_block, noise_ptr = op.body.noise_draws()
            shared, tail = engine.pass_arrays()
            event = EK.scripted_steps(
                state, idx, slot, store, self._src, self._col, self._last_state, self._ee_cols,
                self._vel_cols, self._ee, self._vel, *op.references(),
                *self._ref_now, parts.counter, noise_block, noise_ptr, self._action, self._felt,
                self._pushed, parts.perceive, parts.decide, parts.target, parts.hand,
                parts.grip_body, parts.work, shared, tail, actions, noises, slips, prev, ctl,
                block, obs, codes, self._progress_col, rows.steps, rows.progress, rows.elapsed,
                rows.limits, rows.autoreset, rows.obs, row_steps, self.flags, self.ended, in_pass)
            op.body.last_force = self._felt.copy()
            if event == EK.EV_SOLVE:
                engine.solve_between(idx, ctl)
            elif event == EK.EV_PLAN:
                op.carry_out(parts)
            elif event == EK.EV_FILL:
                op.body.fill()
            elif event == EK.EV_BAD_ACTION:
                A = self._action.astype(np.float64)
                raise NonFiniteInputError(f"actions contain NaN or inf: {A!r}")
            elif event == EK.EV_REFUSED:
                j = int(state[EK.K_REFUSED])
                engine.refuse(j, int(idx[j]), int(codes[j]), ctl, actions)
            else:
                return int(state[EK.K_STEP]), int(event)

    def outcome(self, i: int, steps: int) -> dict[str, Any]:
        """Row ``i``'s outcome after its last step (``steps`` steps), as the recorder writes it."""
        success, lost, truncated = (bool(f) for f in self.flags[i])
        return {"is_success": success, "unrecoverable": lost, "truncated": truncated,
                "steps": int(steps)}
