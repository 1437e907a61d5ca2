"""The compiled stages of a step, over rows: what :class:`~mm_phri_env.envs.engine.StepEngine` runs.

Each stage's formula lives in its component's module (the F/T signal model in
``control.ft_sensor``, the admittance in ``control.admittance``, the lag in ``sim.base_models``,
swerve in ``sim.swerve``, the F/T exchange and drawn wheels in ``sim.mobile_ur10e_plant``, the
resolver in ``redundancy``, MuJoCo's calls in ``sim._mujoco_calls``); this module strings them
into the stages of :data:`STAGE_CODES` and runs a range of them for each row (:func:`run_rows`).

A row's arrays are not passed one by one (nor as numba typed lists): the engine hands the kernel
one (N, :data:`N_SLOTS`) table of addresses (each component's state array, MuJoCo's buffers of
the row's plant, the task's path) and the shapes they share (:data:`SIZE_NAMES`), and the kernel
views each address as an array of its shape (:func:`_f1`, :func:`_f2`, :func:`_i1`). So one
call costs the same few arguments at N = 1 as at N = 1,000, and the arrays are the components'
own: a stage updates them in place.

Row layouts (named by :func:`mm_phri_env.envs.engine.layouts`):

- control row: [a (t) | wrench (t) | measured (t) | sensed (t) | ẋ (t) | q̇ (n) | primary (n) |
  secondary (n) | m | γ | task scale | command (n)];
- state row: [q (n) | q̇ (n) | ee (L) | ee velocity (t) | target (L) | trace point (3) | tracking
  error | path error | reward terms (5) | reward | progress | task progress | success | lost].
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, literal_unroll, njit, types
from numba.extending import intrinsic

from mm_phri_env.control.admittance import advance_kernel
from mm_phri_env.control.ft_sensor import signal_kernel
from mm_phri_env.kinematics._pose_kernels import last_within, nearest_within, planar_error, spatial_error
from mm_phri_env.redundancy import _kernels as K
from mm_phri_env.rewards import HUGE_SPEED
from mm_phri_env.sim._mujoco_calls import physics_stage
from mm_phri_env.sim.base_models import lag_kernel
from mm_phri_env.sim.mobile_ur10e_plant import draw_wheels, ft_exchange, pose_wheels
from mm_phri_env.sim.swerve import swerve_execute

#: The compiled stages of a step, in order, by code; :func:`run_rows` runs those in [start, stop).
#: ``action``: clip and scale the action and the wrench transducer; ``solve``: the resolver's
#: compiled solve of the row (the engine makes one batched call between passes instead for
#: many rows, or a resolver of the user's own).
STAGE_CODES = ("action", "ft_sensor", "admittance", "solve", "drive", "physics", "state", "task",
               "finish")
(S_ACTION, S_FT, S_ADMITTANCE, S_SOLVE, S_DRIVE, S_PHYSICS, S_STATE, S_TASK, S_FINISH,
 S_END) = range(10)

#: The slots of a row's address table, in order.
SLOT_NAMES = ("filter", "admittance_x", "admittance_v", "lag", "steer", "wheel", "heading", "tare",
              "wheel_pose", "qpos", "qvel", "site_xpos", "site_xmat", "xipos", "sensordata",
              "xfrc_applied", "ctrl", "body_quat", "path_pos", "path_pose", "speed", "path_corner",
              "counts", "model", "data")
(A_FILT, A_ADM_X, A_ADM_V, A_LAG, A_STEER, A_WHEEL, A_HEADING, A_TARE, A_VISUAL, A_QPOS, A_QVEL,
 A_SITE_XPOS, A_SITE_XMAT, A_XIPOS, A_SENSORDATA, A_XFRC, A_CTRL, A_BODY_QUAT, A_T_POS, A_T_POSE,
 A_SPEED, A_T_CORNER, A_COUNTS, A_MODEL, A_DATA) = range(25)
N_SLOTS = len(SLOT_NAMES)

#: The shapes and flags every row shares, in order (``sizes``).
SIZE_NAMES = ("nq", "nv", "nsite", "nbody", "nsensordata", "nu", "lag", "steer", "heading",
              "tare", "wheel_pose", "planar", "ee_site", "acc_stage", "frame_skip", "look_ahead")
(Z_NQ, Z_NV, Z_NSITE, Z_NBODY, Z_NSENSOR, Z_NU, Z_NLAG, Z_NSTEER, Z_NHEAD, Z_NTARE, Z_NVISUAL,
 Z_PLANAR, Z_EE_SITE, Z_ACC, Z_SKIP, Z_LOOK) = range(16)
N_SIZES = len(SIZE_NAMES)

#: The float settings beside ``fstat`` that the state, task and finish stages take (``reals``).
REAL_NAMES = ("manipulability_scale", "overlay_height", "tolerance_squared", "tolerance",
              "settle_speed", "lost_distance")
R_M_SCALE, R_OVERLAY, R_TOL2, R_TOL, R_SETTLE, R_LOST = range(6)

#: What :func:`run_rows` writes into ``codes[k]`` of the row it stops at (it returns k): the
#: resolver found q or ẋ not finite, or joint speeds that do not fit in a float.
SOLVE_NONFINITE, SOLVE_UNFIT = -2, -3
#: What it writes there when the row's action holds NaN or inf (checked before any row moves).
NONFINITE_ACTION = -4


def _pointer_of(item):
    """An intrinsic that reads an address (intp) as a pointer to ``item`` (a numba type)."""
    pointer = types.CPointer(item)

    def cast(typingctx, addr):  # pragma: no cover - compiled
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(pointer))

        return pointer(types.intp), codegen

    return intrinsic(cast)


_f64_ptr = _pointer_of(types.float64)
_i64_ptr = _pointer_of(types.int64)


@njit(cache=True, nogil=True, inline="always")
def _f1(addr, n):  # pragma: no cover - compiled
    """The float64 array of ``n`` at ``addr``."""
    return carray(_f64_ptr(addr), (n,))


@njit(cache=True, nogil=True, inline="always")
def _f2(addr, rows, cols):  # pragma: no cover - compiled
    """The C-ordered float64 array (rows, cols) at ``addr``."""
    return carray(_f64_ptr(addr), (rows, cols))


@njit(cache=True, nogil=True, inline="always")
def _i1(addr, n):  # pragma: no cover - compiled
    """The int64 array of ``n`` at ``addr``."""
    return carray(_i64_ptr(addr), (n,))


@njit(cache=True)
def addresses(arrays, out):  # pragma: no cover - compiled
    """The data addresses of ``arrays`` (a tuple of arrays) into ``out``, in order (one call)."""
    i = 0
    for a in literal_unroll(arrays):
        out[i] = a.ctypes.data
        i += 1


@njit(cache=True, nogil=True)
def control_stage(action, noise, tare, filt, adm_x, adm_v, out, start, stop, n, fstat, istat,
                  site_xpos, xipos, site_xmat, sensordata, xfrc_applied):  # pragma: no cover
    """The stages in [start, stop) of S_ACTION, S_FT, S_ADMITTANCE for one row, into ``out``.

    The action clipped and scaled and the wrench transducer (the UR10e's F/T exchange, or the
    ideal one); the F/T signal model (``filt``: the sensor's state); the admittance (``adm_x``,
    ``adm_v``). ``out`` is the row's control row; the action is finite (checked where it enters).
    """
    t = action.shape[0]
    ft, _, _, _, ft_ids, _, _, _ = int_settings(istat, n)
    wrench_scale, weight, bias, coefficients, _, _, _, alpha, _, _, _, _ = float_settings(fstat, t, n)
    a = out[0:t]
    wrench = out[t:2 * t]
    measured = out[2 * t:3 * t]
    sensed = out[3 * t:4 * t]
    xdot = out[4 * t:5 * t]
    if start <= S_ACTION < stop:
        for i in range(t):  # the action, clipped and scaled (MMPhriEnv.step)
            v = action[i]
            v = v if v >= -1.0 else -1.0
            v = v if v <= 1.0 else 1.0
            a[i] = v
            wrench[i] = v * wrench_scale[i]
        if ft:  # the wrench transducer (the plant's apply_wrench_unchecked)
            ft_exchange(site_xpos, xipos, site_xmat, sensordata, xfrc_applied, ft_ids[0],
                        ft_ids[1], ft_ids[2], ft_ids[3], weight, tare, wrench, measured)
        else:
            measured[:] = wrench
    if start <= S_FT < stop:
        signal_kernel(measured, bias, noise, alpha, filt, sensed)
    if start <= S_ADMITTANCE < stop:
        advance_kernel(coefficients, adm_x, adm_v, sensed, xdot)


@njit(cache=True, nogil=True)
def drive_stage(
    qdot, n_p, base_kind, lag_alpha, slip_std, lag_v, slip, sw_rows, sw_params, steer, wheel,
    heading, ctrl_lower, ctrl_upper, ctrl, act_ids, wheels, module_bodies, wheel_bodies, visual,
    body_quat, wheel_radius, control_dt, cmd,
):  # pragma: no cover - compiled
    """The plant's drive (MujocoPlant.drive_unchecked), into ``cmd`` (n,) and the controls.

    The base model on the platform part of ``qdot`` (its first n entries are used), the servo
    limits, the controls and the UR10e's drawn wheels.
    """
    n = cmd.shape[0]
    for i in range(n):
        cmd[i] = qdot[i]
    if base_kind == 1:  # LaggedBase.step_unchecked
        lag_kernel(cmd[:n_p], lag_alpha, slip_std, slip, lag_v[:n_p])
    elif base_kind == 2:  # SwerveBase.step_unchecked
        executed = np.empty(n_p)
        swerve_execute(cmd[:n_p], control_dt, sw_rows, sw_params[0], sw_params[1], sw_params[2],
                       sw_params[3], sw_params[4], sw_params[5] != 0.0, steer, wheel, heading,
                       executed)
        for i in range(n_p):
            cmd[i] = executed[i]
    for i in range(n):
        v = cmd[i]
        v = v if v >= ctrl_lower[i] else ctrl_lower[i]
        v = v if v <= ctrl_upper[i] else ctrl_upper[i]
        cmd[i] = v
        ctrl[act_ids[i]] = v
    # the UR10e's drawn wheels (MobileUR10ePlant.drive_unchecked): ``visual`` is the plant's
    # wheel pose (steering angles, spin angles), ``body_quat`` its model's
    if wheels:
        nw = module_bodies.shape[0]
        speeds = np.empty(nw)
        if base_kind == 2:
            for i in range(nw):
                visual[i] = steer[i]
                speeds[i] = wheel[i]
        else:
            draw_wheels(cmd[0], cmd[1], visual, wheel_radius, speeds)
        pose_wheels(body_quat, module_bodies, wheel_bodies, visual, speeds, control_dt)


@njit(cache=True, nogil=True)
def _distance(a, b, d):  # pragma: no cover - compiled
    """tasks.base._distance: the Euclidean distance of the first ``d`` entries."""
    s = 0.0
    for i in range(d):
        e = a[i] - b[i]
        s += e * e
    return math.sqrt(s)


@njit(cache=True, nogil=True, inline="always")
def _state_views(out, n, t, L):  # pragma: no cover - compiled
    """The views of the state row's layout: q, q̇, ee, ee velocity, target."""
    return (out[0:n], out[n:2 * n], out[2 * n:2 * n + L], out[2 * n + L:2 * n + L + t],
            out[2 * n + L + t:2 * n + 2 * L + t])


@njit(cache=True, nogil=True)
def state_stage(qpos, qvel, qpos_adr, dof_adr, site_xpos, site_xmat, ee_site, planar, quat, vel6,
                vel_rows, overlay, out):  # pragma: no cover - compiled
    """The plant's state after the physics into ``out`` (the state row's layout), and the trace point.

    The plant's q, qdot, ee_pose and ee_velocity (``quat`` from ``mju_mat2Quat`` and ``vel6``
    from ``mj_objectVelocity`` for the end-effector site).
    """
    n = qpos_adr.shape[0]
    t = vel_rows.shape[0]
    L = 3 if planar else 7
    q, qd, ee, ee_vel, target = _state_views(out, n, t, L)
    point = out[2 * n + 2 * L + t:2 * n + 2 * L + t + 3]
    # the plant's state (MujocoPlant.q, qdot, ee_pose, ee_velocity)
    for i in range(n):
        q[i] = qpos[qpos_adr[i]]
        qd[i] = qvel[dof_adr[i]]
    pos = site_xpos[ee_site]
    if planar:
        R = site_xmat[ee_site]
        ee[0] = pos[0]
        ee[1] = pos[1]
        ee[2] = math.atan2(R[3], R[0])
    else:
        ee[0] = pos[0]
        ee[1] = pos[1]
        ee[2] = pos[2]
        neg = quat[0] < 0.0
        for i in range(4):
            ee[3 + i] = -quat[i] if neg else quat[i]
    for i in range(t):
        ee_vel[i] = vel6[vel_rows[i]]
    # the point of the drawn trace (MMPhriEnv._ee_point)
    point[0] = ee[0]
    point[1] = ee[1]
    point[2] = overlay if planar else ee[2]


@njit(cache=True, nogil=True)
def task_stage(counts, speed, t_pos, t_corner, t_pose, tol2, settle, lost_distance, look_ahead,
               n, t, planar, out):  # pragma: no cover - compiled
    """Task.step then Task.status on the row's state, into ``out`` and the task's counters.

    ``counts`` = (steps, furthest sample reached) and ``speed`` (1,) are the task's own cells
    (:meth:`Task.kernel_counters`), advanced in place; ``settle`` = (tolerance, settle speed).
    """
    L = 3 if planar else 7
    d = 2 if planar else 3
    q, qd, ee, ee_vel, target = _state_views(out, n, t, L)
    k0 = 2 * n + 2 * L + t + 3
    step = counts[0] + 1
    reached = counts[1]
    stop = reached + look_ahead
    if t_corner[reached] < stop:
        stop = t_corner[reached]
    k = last_within(t_pos, reached, stop + 1, ee, tol2)
    if k >= 0:
        reached = k
    last = t_pos.shape[0] - 1
    kk = step if step < last else last
    out[k0] = _distance(t_pos[kk], ee, d)
    final = _distance(t_pos[last], ee, d)
    # settled at the last target: inside the tolerance (settle[0]) and slower than settle[1]
    speed2 = 0.0
    for i in range(d):
        speed2 += ee_vel[i] * ee_vel[i]
    success = reached >= last and final < settle[0] and speed2 < settle[1] * settle[1]
    lo = reached - look_ahead if reached - look_ahead > 0 else 0
    hi = reached + look_ahead if reached + look_ahead < last else last
    off = math.sqrt(nearest_within(t_pos, lo, hi + 1, ee))
    out[k0 + 1] = off
    for i in range(L):
        target[i] = t_pose[kk, i]
    counts[0] = step
    counts[1] = reached
    speed[0] = math.sqrt(speed2)  # tasks.base.speed_of
    out[k0 + 9] = reached / (last if last > 1 else 1)
    out[k0 + 10] = 1.0 if success else 0.0
    out[k0 + 11] = 1.0 if off > lost_distance else 0.0


@njit(cache=True, nogil=True)
def run_rows(start, stop, idx, actions, noises, slips, prev, addr, path_len, sizes, fstat, istat,
             reals, sw_rows, qpos_adr, dof_adr, vel_rows, weights, q_lower, q_upper, dh,
             prismatic, base, tool, task_rows, m_rows, params, opts, qdot_max, q, ctl, block,
             obs32, obs64, quats, vel6s, codes):  # pragma: no cover - compiled
    """The stages in [start, stop) (:data:`STAGE_CODES`) for the rows ``idx``; returns −1 or a row.

    Row k of ``actions``, ``noises``, ``slips``, ``prev`` (the progress so far), ``ctl``,
    ``block``, ``obs32`` and ``codes`` is row idx[k] of ``addr`` (its address table),
    ``path_len``, ``q`` (the joint positions the solve takes; the state stage writes them),
    ``obs64``, ``quats`` and ``vel6s``. ``sizes``, ``fstat``, ``istat``, ``reals`` and the
    resolver's arrays (``dh`` … ``qdot_max``: :meth:`KernelResolver.kernel_arrays`) are what
    every row shares. Every row's control stages run first, then every row's solve, then the
    other stages row by row, so a refused solve (the row k returned, its reason in
    ``codes[k]``) leaves every row's controllers advanced and no row driven, as the batched
    solve's refusal does. ``codes[k]`` gets the finish stage's ``4 · success + 2 · lost + inside``.
    """
    n = qpos_adr.shape[0]
    t = actions.shape[1]
    _, n_p, base_kind, wheels, _, act_ids, module_bodies, wheel_bodies = int_settings(istat, n)
    (_, _, _, _, sw_params, ctrl_lower, ctrl_upper, _, lag_alpha, slip_std, wheel_radius,
     control_dt) = float_settings(fstat, t, n)
    planar = sizes[Z_PLANAR] != 0
    L = 3 if planar else 7
    d = 2 if planar else 3
    nsite, nbody = sizes[Z_NSITE], sizes[Z_NBODY]
    ee_site = sizes[Z_EE_SITE]
    settle = np.empty(2)
    settle[0] = reals[R_TOL]
    settle[1] = reals[R_SETTLE]
    ks = 2 * n + 2 * L + t + 3  # the tracking error's column in a state row
    if start == S_ACTION:  # every row's action finite before any row moves
        for k in range(idx.shape[0]):
            for j in range(t):
                if not np.isfinite(actions[k, j]):
                    codes[k] = NONFINITE_ACTION
                    return k
    for k in range(idx.shape[0] if start < S_SOLVE else 0):
        i = idx[k]
        a = addr[i]
        control_stage(actions[k], noises[k], _f1(a[A_TARE], sizes[Z_NTARE]), _f1(a[A_FILT], t),
                      _f1(a[A_ADM_X], t), _f1(a[A_ADM_V], t), ctl[k], start, stop, n, fstat,
                      istat, _f2(a[A_SITE_XPOS], nsite, 3), _f2(a[A_XIPOS], nbody, 3),
                      _f2(a[A_SITE_XMAT], nsite, 9), _f1(a[A_SENSORDATA], sizes[Z_NSENSOR]),
                      _f2(a[A_XFRC], nbody, 6))
    # every row's solve after every row's control stages, as one batched solve leaves them
    for k in range(idx.shape[0] if start <= S_SOLVE < stop else 0):
        i = idx[k]
        c = ctl[k]  # Resolver.solve's kernels, the safe-scale solve included
        X = c[4 * t:5 * t].reshape((1, t))
        S = c[5 * t:5 * t + 3 * n + 3].reshape((1, 3 * n + 3))
        Q = q[i:i + 1]
        bad = K.solve_batch(dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, X, params, opts,
                            qdot_max, S)
        if bad == -2:
            if K.solve_scaled_batch(dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, X,
                                    params, opts, qdot_max, S) == K.UNFIT:
                codes[k] = SOLVE_UNFIT
                return k
        elif bad >= 0:
            codes[k] = SOLVE_NONFINITE
            return k
    for k in range(idx.shape[0] if stop > S_DRIVE else 0):
        i = idx[k]
        a = addr[i]
        c = ctl[k]
        out = block[k]
        site_xmat = _f2(a[A_SITE_XMAT], nsite, 9)
        if start <= S_DRIVE < stop:
            drive_stage(c[5 * t:5 * t + 3 * n + 3], n_p, base_kind, lag_alpha, slip_std,
                        _f1(a[A_LAG], sizes[Z_NLAG]), slips[k], sw_rows, sw_params,
                        _f1(a[A_STEER], sizes[Z_NSTEER]), _f1(a[A_WHEEL], sizes[Z_NSTEER]),
                        _f1(a[A_HEADING], sizes[Z_NHEAD]), ctrl_lower, ctrl_upper,
                        _f1(a[A_CTRL], sizes[Z_NU]), act_ids, wheels, module_bodies,
                        wheel_bodies, _f1(a[A_VISUAL], sizes[Z_NVISUAL]),
                        _f2(a[A_BODY_QUAT], nbody, 4), wheel_radius, control_dt,
                        c[5 * t + 3 * n + 3:5 * t + 4 * n + 3])
        if start <= S_PHYSICS < stop:
            physics_stage(a[A_MODEL], a[A_DATA], sizes[Z_SKIP], sizes[Z_ACC] != 0, not planar,
                          ee_site, site_xmat, quats[i], vel6s[i])
        if start <= S_STATE < stop:
            state_stage(_f1(a[A_QPOS], sizes[Z_NQ]), _f1(a[A_QVEL], sizes[Z_NV]), qpos_adr,
                        dof_adr, _f2(a[A_SITE_XPOS], nsite, 3), site_xmat, ee_site, planar,
                        quats[i], vel6s[i], vel_rows, reals[R_OVERLAY], out)
            for j in range(n):
                q[i, j] = out[j]
        if start <= S_TASK < stop:
            m = path_len[i]
            task_stage(_i1(a[A_COUNTS], 2), _f1(a[A_SPEED], 1), _f2(a[A_T_POS], m, d),
                       _i1(a[A_T_CORNER], m), _f2(a[A_T_POSE], m, L), reals[R_TOL2], settle,
                       reals[R_LOST], sizes[Z_LOOK], n, t, planar, out)
        if start <= S_FINISH < stop:
            codes[k] = finish_stage(out[ks + 9], out[ks + 10] != 0.0, out[ks + 11] != 0.0,
                                    prev[k], c, obs32[k], out, n, t, planar, weights, n_p,
                                    reals[R_M_SCALE], control_dt, q_lower, q_upper, obs64[i])
    return -1


@njit(cache=True, nogil=True)
def finish_stage(
    task_progress, success, lost, prev_progress, control, obs32, out, n, t, planar, weights, n_p,
    m_scale, dt, q_lower, q_upper, obs64,
):  # pragma: no cover - compiled
    """The reward terms and their sum, the joint limits and the observation, into ``out``.

    After the state and the task's status are in ``out`` (the state row's layout); the task's
    progress, success and lost come in as arguments. Returns ``4 · success + 2 · lost + inside``.
    """
    L = 3 if planar else 7
    q, qd, ee, ee_vel, target = _state_views(out, n, t, L)
    k0 = 2 * n + 2 * L + t + 5
    comps = out[k0:k0 + 5]
    progress = task_progress if task_progress > prev_progress else prev_progress
    # the reward terms (the rewards' unchecked twins) and their sum
    a = control[0:t]
    sol = control[5 * t:5 * t + 3 * n + 3]
    m = sol[3 * n]
    gamma = sol[3 * n + 1]
    comps[0] = weights[0] * (progress - prev_progress)
    comps[1] = weights[1] * (1.0 if success else 0.0)
    top = 0.0
    for i in range(n_p):
        if abs(sol[i]) > top:
            top = abs(sol[i])
    s = 0.0
    if top > HUGE_SPEED:  # rewards.platform_motion_unchecked's safe scale
        for i in range(n_p):
            u = sol[i] / top
            s += u * u
        norm = top * math.sqrt(s)
    else:
        for i in range(n_p):
            s += sol[i] * sol[i]
        norm = math.sqrt(s)
    comps[2] = weights[2] * (-norm * dt)
    r = m / m_scale
    comps[3] = weights[3] * ((r if r <= 1.0 else 1.0) * dt)
    s = 0.0
    for i in range(t):
        s += a[i] * a[i]
    comps[4] = weights[4] * (-s * dt)
    total = 0.0
    for i in range(5):
        total += comps[i]
    out[k0 + 5] = total
    out[k0 + 6] = progress
    out[k0 + 7] = task_progress
    inside = True
    for i in range(n):
        if not (q[i] >= q_lower[i] and q[i] <= q_upper[i]):
            inside = False
    # the observation (envs.base.fill_observation, with the pose error to the target)
    if planar:
        obs64[0] = ee[0]
        obs64[1] = ee[1]
        obs64[2] = math.cos(ee[2])
        obs64[3] = math.sin(ee[2])
        j = 4
    else:
        for i in range(7):
            obs64[i] = ee[i]
        j = 7
    for i in range(t):
        obs64[j + i] = ee_vel[i]
    j += t
    perr = obs64[j:j + t]
    if planar:
        planar_error(target, ee, perr)
    else:
        spatial_error(target, ee, perr)
    j += t
    for i in range(n):
        obs64[j + i] = q[i]
    j += n
    for i in range(n):
        obs64[j + i] = qd[i]
    j += n
    obs64[j] = m
    obs64[j + 1] = gamma
    for i in range(obs64.shape[0]):
        obs32[i] = np.float32(obs64[i])
    return (4 if success else 0) + (2 if lost else 0) + (1 if inside else 0)


#: The control stages' float settings, in the order :func:`pack_settings` lays them out, each with its
#: length (t: task axes, n: joints); :func:`float_settings` reads them back by these names.
FLOAT_SETTINGS = ("wrench_scale (t)", "weight (3)", "bias (t)", "coefficients (6 t)",
                  "swerve (6)", "ctrl_lower (n)", "ctrl_upper (n)", "alpha (1)", "lag_alpha (1)",
                  "slip_std (1)", "wheel_radius (1)", "control_dt (1)")
#: Their integer settings, likewise (nw: drawn wheels); :func:`int_settings` reads them back.
INT_SETTINGS = ("transducer (1)", "n_platform (1)", "base_kind (1)", "wheels_drawn (1)",
                "n_wheels (1)", "ft_ids (4)", "act_ids (n)", "module_ids (nw)", "wheel_ids (nw)")


def pack_settings(wrench_scale: np.ndarray, weight: np.ndarray, bias: np.ndarray,
                  coefficients: np.ndarray, sw_params: np.ndarray, ctrl_lower: np.ndarray,
                  ctrl_upper: np.ndarray, scalars: tuple[float, ...], ints: tuple[int, ...],
                  ft_ids: np.ndarray, act_ids: np.ndarray, module_ids: np.ndarray,
                  wheel_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The control stages' settings as one float and one integer array (fewer arguments to pass).

    Laid out as :data:`FLOAT_SETTINGS` and :data:`INT_SETTINGS` name them; ``scalars`` are the
    five float scalars (α … control period) and ``ints`` the five integer ones (transducer …
    number of drawn wheels), in those orders. The kernels read them back by name with
    :func:`float_settings` and :func:`int_settings` (tested: a round trip gives each back).
    """
    fstat = np.concatenate([wrench_scale, weight, bias, np.ravel(coefficients), sw_params,
                            ctrl_lower, ctrl_upper, np.array(scalars, dtype=np.float64)])
    istat = np.concatenate([np.array(ints, dtype=np.int64), ft_ids, act_ids, module_ids,
                            wheel_ids]).astype(np.int64)
    return np.ascontiguousarray(fstat, dtype=np.float64), istat


@njit(cache=True, nogil=True)
def float_settings(fstat, t, n):  # pragma: no cover - compiled
    """The float settings :func:`pack_settings` packed, by name (views and scalars).

    Returns (wrench_scale, weight, bias, coefficients (6, t), swerve, ctrl_lower, ctrl_upper,
    alpha, lag_alpha, slip_std, wheel_radius, control_dt), :data:`FLOAT_SETTINGS`' order.
    """
    c = 0
    wrench_scale = fstat[c:c + t]
    c += t
    weight = fstat[c:c + 3]
    c += 3
    bias = fstat[c:c + t]
    c += t
    coefficients = fstat[c:c + 6 * t].reshape((6, t))
    c += 6 * t
    swerve = fstat[c:c + 6]
    c += 6
    ctrl_lower = fstat[c:c + n]
    c += n
    ctrl_upper = fstat[c:c + n]
    c += n
    return (wrench_scale, weight, bias, coefficients, swerve, ctrl_lower, ctrl_upper, fstat[c],
            fstat[c + 1], fstat[c + 2], fstat[c + 3], fstat[c + 4])


@njit(cache=True, nogil=True)
def int_settings(istat, n):  # pragma: no cover - compiled
    """The integer settings :func:`pack_settings` packed, by name.

    Returns (transducer, n_platform, base_kind, wheels_drawn, ft_ids, act_ids, module_ids,
    wheel_ids), :data:`INT_SETTINGS`' order (the number of drawn wheels sizes the last two).
    """
    nw = istat[4]
    c = 5
    ft_ids = istat[c:c + 4]
    c += 4
    act_ids = istat[c:c + n]
    c += n
    module_ids = istat[c:c + nw]
    c += nw
    return (istat[0] != 0, istat[1], istat[2], istat[3] != 0, ft_ids, act_ids, module_ids,
            istat[c:c + nw])
