"""The compiled loop of a study's episodes: scripted people, the step engine and the recorder.

:func:`scripted_steps` runs control steps of a group of scripted people on a native vector env's
engine rows, one after another, without returning to Python: each step is the person's act
(:func:`agents._kernels.perceive_plan_rows` and :func:`agents._kernels.hand_body_rows`, as
:meth:`agents.ScriptedOperator.act`), the engine's one compiled pass
(:func:`mm_phri_env.envs._step_kernels.run_rows`, as
:meth:`mm_phri_env.envs.vector.MMPhriVectorEnv.step_rows`), the vector env's bookkeeping and the
recorder's write of the step (as :func:`mm_phri_env.episode_log.iter_episodes`' store). It
returns to Python at an *event*, where Python's own code (the same as the step-by-step path's)
carries the step on: the planner's decisions (``EV_PLAN``: a person moves on, re-plans, starts a
sub-movement), a body whose block of normal draws is used up (``EV_FILL``), a new block of the
store (``EV_BLOCK``), episodes that ended (``EV_END``), or a refusal (``EV_REFUSED``,
``EV_BAD_ACTION``). ``state`` holds the step ``k`` and the phase of the step to resume at, so
after an event the loop carries on where it stopped. Every formula is the one the step-by-step
path runs, so the logs are bit for bit its logs (tested).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from agents._kernels import follow_reference_rows, hand_body_rows, perceive_plan_rows
from mm_phri_env.envs._step_kernels import S_ACTION, S_END, S_SOLVE, run_rows
from mm_phri_env.episode_log import SRC_CONTROL, SRC_START

#: ``state``'s entries: the step, the phase to resume at, the first step of the store's current
#: block, the step to stop after (None: a huge number), the event, the refused sample.
K_STEP, K_PHASE, K_BLOCK_START, K_MAX, K_EVENT, K_REFUSED = range(6)
#: The phases of a step: the person perceives and decides; follows its reference and draws;
#: pushes (then the engine steps and the recorder writes); the engine's second pass after a
#: batched solve in Python.
P_PERCEIVE, P_REFERENCE, P_HAND, P_SOLVED = range(4)
#: Why the loop returned.
EV_PLAN, EV_FILL, EV_BLOCK, EV_END, EV_REFUSED, EV_BAD_ACTION, EV_SOLVE = range(1, 8)


@njit(cache=True, nogil=True)
def scripted_steps(state, idx, slot, store, src, col, last_state, ee_cols, vel_cols, ee, vel,
                   ref_rows, ref_poses, ref_vels, ref_lengths, ref_pose, ref_vel, person_step,
                   noise_block,
                   noise_ptr, action, felt_force, pushed, perceive, decide, target, hand, grip_body,
                   work, shared, tail, actions, noises, slips, prev, ctl, block, obs, codes,
                   progress_col, steps, progress, elapsed, limits, autoreset, vec_obs, row_steps,
                   flags, ended, in_pass):  # pragma: no cover - compiled
    """Run control steps of the rows ``idx`` until an event; returns the event (``EV_*``).

    ``store`` is the recorder's current block (BLOCK, rows, columns); row i writes at place
    ``slot[i]``, column c from ``src[c]`` at column ``col[c]``. ``last_state`` (N, state size)
    holds each row's last state row (the step's start fields and what the person sees);
    ``ee_cols``/``vel_cols`` its pose and velocity columns. ``felt_force`` is the body's last
    force and ``pushed`` where the next goes (swapped each step; the caller reads the last
    force from ``felt_force`` after the return). ``ref_rows`` … ``ref_vel``:
    :meth:`ScriptedOperator.references` and the arrays the reference goes into, by the person's
    step counter ``person_step``. ``steps`` … ``vec_obs`` are the vector env's
    rows (:meth:`MMPhriVectorEnv.row_arrays`), ``row_steps`` the recorder's step counts,
    ``flags`` (N, 3) each ended row's success, loss and truncation, ``ended`` (N,) the rows
    that ended at the last step. ``in_pass``: the engine's step is one pass; else it stops
    before the solve (``EV_SOLVE``: the caller solves the rows in a batch, between passes, as
    :meth:`StepEngine.step` does for many rows) and goes on after it.
    """
    N = ee.shape[0]
    K = idx.shape[0]
    x, v, a, to_corner, plan_codes = work
    C = src.shape[0]
    while True:
        k = state[K_STEP]
        phase = state[K_PHASE]
        if phase == P_PERCEIVE:
            if k >= state[K_BLOCK_START] + store.shape[0]:
                state[K_EVENT] = EV_BLOCK
                return EV_BLOCK
            for r in range(N):  # what each person sees: its row's latest state
                for j in range(ee_cols.shape[0]):
                    ee[r, j] = last_state[r, ee_cols[j]]
                for j in range(vel_cols.shape[0]):
                    vel[r, j] = last_state[r, vel_cols[j]]
            perceive_plan_rows(ee, vel, *perceive, x, v, a, to_corner, plan_codes, *decide)
            state[K_PHASE] = P_REFERENCE
            for r in range(N):
                if plan_codes[r] != 0:
                    state[K_EVENT] = EV_PLAN
                    return EV_PLAN
            phase = P_REFERENCE
        if phase == P_REFERENCE:
            follow_reference_rows(ref_rows, ref_poses, ref_vels, ref_lengths, person_step,
                                  ref_pose, ref_vel)
            state[K_PHASE] = P_HAND
            for r in range(N):
                if noise_ptr[r] >= noise_block.shape[1]:
                    state[K_EVENT] = EV_FILL
                    return EV_FILL
        if phase != P_SOLVED:
            hand_body_rows(x, v, a, *target, ref_pose, ref_vel, *hand, action, pushed, ee, vel,
                           felt_force, *grip_body)
            # the body's new last force is ``pushed``: swap, so felt_force holds it
            for r in range(N):
                for j in range(action.shape[1]):
                    f = pushed[r, j]
                    pushed[r, j] = felt_force[r, j]
                    felt_force[r, j] = f
            state[K_PHASE] = P_PERCEIVE
            for r in range(N):  # the vector env refuses a non-finite action in any row
                for j in range(action.shape[1]):
                    if not math.isfinite(action[r, j]):
                        state[K_EVENT] = EV_BAD_ACTION
                        return EV_BAD_ACTION
            for jj in range(K):
                i = idx[jj]
                for j in range(action.shape[1]):
                    actions[jj, j] = np.float64(action[i, j])
                prev[jj] = progress[i]
            stop = S_END if in_pass else S_SOLVE
            bad = run_rows(S_ACTION, stop, idx, actions, noises, slips, prev, *shared, ctl, block,
                           obs, *tail, codes)
            if bad < 0 and not in_pass:
                state[K_PHASE] = P_SOLVED
                state[K_EVENT] = EV_SOLVE
                return EV_SOLVE
        else:
            state[K_PHASE] = P_PERCEIVE
            bad = run_rows(S_SOLVE + 1, S_END, idx, actions, noises, slips, prev, *shared, ctl,
                           block, obs, *tail, codes)
        if bad >= 0:
            state[K_REFUSED] = bad
            state[K_EVENT] = EV_REFUSED
            return EV_REFUSED
        b = k - state[K_BLOCK_START]
        any_ended = False
        for jj in range(K):
            i = idx[jj]
            p = slot[i]
            for c in range(C):
                s = src[c]
                if s == SRC_START:
                    store[b, p, c] = last_state[i, col[c]]
                elif s == SRC_CONTROL:
                    store[b, p, c] = ctl[jj, col[c]]
                else:
                    store[b, p, c] = block[jj, col[c]]
            last_state[i] = block[jj]
            code = codes[jj]
            success = (code & 4) != 0
            lost = ((code & 2) != 0) or ((code & 1) == 0)
            steps[i] += 1
            progress[i] = block[jj, progress_col]
            vec_obs[i] = obs[jj]
            elapsed[i] += 1
            terminated = success or lost
            truncated = elapsed[i] >= limits[i] and not terminated
            autoreset[i] = terminated or truncated
            row_steps[i] += 1
            flags[i, 0] = success
            flags[i, 1] = lost
            flags[i, 2] = truncated
            ended[i] = terminated or truncated
            any_ended = any_ended or ended[i]
        state[K_STEP] = k + 1
        if any_ended or k + 1 >= state[K_MAX]:
            state[K_EVENT] = EV_END
            return EV_END
