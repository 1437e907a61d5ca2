"""The compiled fast path of one environment step.

When the plant is a MuJoCo plant of this package, a step runs as two compiled calls around
MuJoCo's physics instead of about forty small numpy calls:

1. :func:`control_step`: clip and scale the action, the wrench transducer (ideal, or the UR10e's
   F/T sensor with the wrench put on the tool), the F/T signal model, the admittance, the resolver
   (the same compiled solve as :meth:`Resolver.solve`, the safe-scale solve included), the base
   model, the servo limits and the controls (and the UR10e's drawn wheels);
2. the plant's physics step (MuJoCo's own calls, as on the general path), and the two MuJoCo
   helpers the plant's properties use (``mju_mat2Quat``, ``mj_objectVelocity``);
3. :func:`observe_step`: read the state, advance the task's progress and status, the reward terms
   and their sum, termination and the observation.

A component of the user's own (a sensor or admittance subclass, a resolver, a base model, a task
with its own ``step``) splits these calls around its own method, which runs that stage alone in
Python (:func:`python_stages`). Python is left with the random draws (from the same generators,
in the same order as the general path: sensor noise, then base slip), those stages and building
``info``. Every formula is the one the general path runs, in the same order (several are
literally shared: the resolver, swerve, F/T and wheel kernels), so both paths give
bitwise-identical episodes; ``tests/test_fast_path.py`` checks that on both robots with noise and
slip on. The components keep their state (the filter, the admittance, the base model, the task's
counters) in their own attributes, updated in place, so a component can be inspected, copied or
pickled mid-episode whichever path runs. :class:`FastRows` runs the same kernels row by row for
the vector env.

:func:`fast_path_refusal` says why an environment takes the general path: a plant of another kind
(the kinematic plant, a user's), or an env class that overrides how the state is read or ``info``
built.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from numba import njit
from numba.typed import List

from mm_phri_env._validation import as_real_array
from mm_phri_env.control.admittance import AdmittanceController, advance_kernel
from mm_phri_env.control.ft_sensor import ForceTorqueSensor, signal_kernel
from mm_phri_env.exceptions import InvalidShapeError, NonFiniteInputError
from mm_phri_env.kinematics._pose_kernels import last_within, nearest_within, planar_error, spatial_error
from mm_phri_env.redundancy import KernelResolver
from mm_phri_env.redundancy import _kernels as K
from mm_phri_env.redundancy.base import UNFIT_MESSAGE
from mm_phri_env.rewards import HUGE_SPEED, REWARD_NAMES
from mm_phri_env.sim import _mujoco_calls
from mm_phri_env.sim._mujoco_calls import physics_stage
from mm_phri_env.sim.base_models import IdealBase, LaggedBase, lag_kernel
from mm_phri_env.sim.mobile_ur10e_plant import MobileUR10ePlant, draw_wheels, ft_exchange, pose_wheels
from mm_phri_env.sim.mujoco_plant import MujocoPlant, PlanarPlant
from mm_phri_env.sim.swerve import SwerveBase, swerve_execute
from mm_phri_env.tasks import Task
from mm_phri_env.tasks import base as task_base
from mm_phri_env.tasks.base import TaskStatus

if TYPE_CHECKING:
    from mm_phri_env.envs.base import MMPhriEnv

#: Height at which planar paths and traces are drawn [m] (just above the floor; envs.base
#: re-exports it).
PLANAR_OVERLAY_HEIGHT = 0.01

#: The plant classes whose transducer, drive and state the fast path reproduces.
FAST_PLANTS = (MujocoPlant, PlanarPlant, MobileUR10ePlant)
#: The base models it reproduces, by kind code (0 ideal, 1 lagged, 2 swerve).
FAST_BASES: dict[type, int] = {IdealBase: 0, LaggedBase: 1, SwerveBase: 2}
#: The kind code of a base model whose own ``step_unchecked`` runs (in the plant's drive).
PYTHON_BASE = -1

_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)
_object_velocity = mujoco.mj_objectVelocity
_SITE = mujoco.mjtObj.mjOBJ_SITE

# return codes of control_step (≥ 0: the resolver's non-finite sample)
OK, NONFINITE_ACTION, UNFIT = -1, -4, -3
# control_step's stages: it runs those in [start, upto); its ``upto`` names where it stops
AT_ACTION, AT_FT, AT_ADMITTANCE, AT_SOLVE, AT_DRIVE, AT_END = 0, 1, 2, 3, 4, 5
RUN_ALL, STOP_AFTER_SOLVE, STOP_BEFORE_SOLVE = AT_END, AT_DRIVE, AT_SOLVE

#: The stages of a step, in order (``env.python_stages`` names those that run in Python).
STAGES = ("action", "transducer", "ft_sensor", "admittance", "resolver", "speed_limits",
          "base_model", "servos", "physics", "state", "task", "rewards", "observation",
          "termination")
#: The stages a component of a user's own runs in Python while the others stay compiled.
PYTHON_STAGES = {"ft_sensor": ("ft_sensor",), "admittance": ("admittance",),
                 "resolver": ("resolver", "speed_limits"), "base_model": ("base_model",),
                 "task": ("task",)}
#: The Python stages the vector env's compiled rows take (others: each sub-env's general step).
ROW_PYTHON_STAGES = frozenset(("resolver", "speed_limits", "base_model", "task"))


def fast_path_refusal(env: MMPhriEnv, base_class: type[MMPhriEnv]) -> str | None:
    """Why ``env`` must take the general path, or None when the compiled one reproduces it.

    A component of the user's own does not refuse it: its stage alone runs in Python
    (:func:`python_stages`). ``base_class`` is the env base class whose state reads and
    info the compiled path reproduces (passed in, so this lower module never imports the env's).
    """
    plant = env.plant
    if type(plant) not in FAST_PLANTS:
        return f"the plant is a {type(plant).__name__}, not one of this package's MuJoCo plants"
    for what, obj, cls in (("sensor", env.sensor, ForceTorqueSensor),
                           ("admittance", env.admittance, AdmittanceController)):
        if not isinstance(obj, cls):
            return f"the {what} is a {type(obj).__name__}, not a {cls.__name__}"
    for name in ("_info", "_get_obs", "_read_plant"):
        if getattr(type(env), name) is not getattr(base_class, name):
            return f"{type(env).__name__} overrides {name}()"
    return None


def _compiled_resolver(resolver: Any) -> bool:
    """Whether the compiled step can run ``resolver``'s own kernel in place of its solve."""
    res = type(resolver)
    return issubclass(res, KernelResolver) and all(
        getattr(res, m) is getattr(KernelResolver, m)
        for m in ("solve", "solve_rows", "_rows", "_kernel_rows"))


def _compiled_task(task: Any) -> bool:
    """Whether the compiled step can run ``task``'s progress and status itself."""
    cls = type(task)
    return cls.step is Task.step and cls.status is Task.status


def _base_kind(plant: Any) -> int:
    """The compiled base model's kind code, or PYTHON_BASE when its own method must run."""
    bm = plant.base_model
    kind = FAST_BASES.get(type(bm), PYTHON_BASE)
    if (kind == 2 and isinstance(plant, MobileUR10ePlant)
            and bm.n_modules != len(plant._module_bodies)):
        return PYTHON_BASE  # drawn wheels of another count: the plant's own drive handles it
    return kind


def python_stages(env: MMPhriEnv) -> tuple[str, ...]:
    """The stages (of :data:`STAGES`) a compiled step of ``env`` runs through Python methods.

    Empty when every component is the package's own. A subclass of the F/T sensor or of the
    admittance adds ``ft_sensor`` or ``admittance`` (its ``step_unchecked``), a resolver of the
    user's own ``resolver`` and ``speed_limits`` (its ``solve``), a base model ``base_model`` (the
    plant's drive), a task with its own ``step`` or ``status`` ``task``. Only meaningful where
    :func:`fast_path_refusal` is None.
    """
    stages: list[str] = []
    if type(env.sensor) is not ForceTorqueSensor:
        stages += PYTHON_STAGES["ft_sensor"]
    if type(env.admittance) is not AdmittanceController:
        stages += PYTHON_STAGES["admittance"]
    if not _compiled_resolver(env.resolver):
        stages += PYTHON_STAGES["resolver"]
    if _base_kind(env.plant) == PYTHON_BASE:
        stages += PYTHON_STAGES["base_model"]
    if not _compiled_task(env.task):
        stages += PYTHON_STAGES["task"]
    return tuple(stages)


@njit(cache=True, nogil=True)
def control_step(
    action, noise, slip, tare, filt, adm_x, adm_v, q, lag_v, steer, wheel, heading, visual, out,
    start, upto, fstat, istat, site_xpos, xipos, site_xmat, sensordata, xfrc_applied, ctrl,
    body_quat,
    dh, prismatic, base, tool, task_rows, m_rows, params, opts, qdot_max, sw_rows,
):  # pragma: no cover - compiled
    """Everything of a step before MuJoCo's physics, into ``out`` and the components' states.

    The first sixteen arguments change every step (the action, the draws, the states, ``out``,
    and the stages to run, [``start``, ``upto``): RUN_ALL, STOP_AFTER_SOLVE for a caller that
    draws the slip or runs a base model of its own next, STOP_BEFORE_SOLVE for a caller whose
    resolver runs in Python, AT_FT or AT_ADMITTANCE before a sensor or admittance of the user's
    own, whose output the caller writes into ``out`` before it calls again from the next stage); the
    rest live for an episode: the settings packed by :meth:`FastPath.bind` (``fstat``: floats,
    ``istat``: integers, laid out in :func:`pack_settings`), MuJoCo's buffers and the
    resolver's arrays. ``out`` = [a (t) | wrench (t) | measured (t) | sensed (t) | ẋ (t) |
    solution (3n + 3) | ctrl (n)]. Returns OK, NONFINITE_ACTION, UNFIT, or the resolver's code
    for a non-finite q.
    """
    t = action.shape[0]
    n = q.shape[0]
    if start == AT_ACTION:
        for i in range(t):
            if not np.isfinite(action[i]):
                return NONFINITE_ACTION
    # the settings, by name (pack_settings' layout, read back by float_settings/int_settings)
    ft, n_p, base_kind, wheels, ft_ids, act_ids, module_bodies, wheel_bodies = int_settings(istat, n)
    (wrench_scale, weight, bias, coefficients, sw_params, ctrl_lower, ctrl_upper, alpha, lag_alpha,
     slip_std, wheel_radius, control_dt) = float_settings(fstat, t, n)
    a = out[0:t]
    wrench = out[t:2 * t]
    measured = out[2 * t:3 * t]
    sensed = out[3 * t:4 * t]
    xdot = out[4 * t:5 * t]
    sol = out[5 * t:5 * t + 3 * n + 3]
    cmd = out[5 * t + 3 * n + 3:5 * t + 4 * n + 3]
    if start == AT_ACTION:
        # the action, clipped and scaled (MMPhriEnv.step)
        for i in range(t):
            v = action[i]
            v = v if v >= -1.0 else -1.0
            v = v if v <= 1.0 else 1.0
            a[i] = v
            wrench[i] = v * wrench_scale[i]
        # the wrench transducer (the plant's apply_wrench_unchecked)
        if ft:
            ft_exchange(site_xpos, xipos, site_xmat, sensordata, xfrc_applied, ft_ids[0],
                        ft_ids[1], ft_ids[2], ft_ids[3], weight, tare, wrench, measured)
        else:
            measured[:] = wrench
    if upto <= AT_FT:
        return OK
    if start <= AT_FT:
        signal_kernel(measured, bias, noise, alpha, filt, sensed)  # the F/T signal model
    if upto <= AT_ADMITTANCE:
        return OK
    if start <= AT_ADMITTANCE:
        advance_kernel(coefficients, adm_x, adm_v, sensed, xdot)  # the admittance
    if upto <= AT_SOLVE:
        return OK
    # the resolver (Resolver.solve: the same kernels)
    Q = q.reshape((1, n))
    X = xdot.reshape((1, t))
    S = sol.reshape((1, 3 * n + 3))
    bad = K.solve_batch(dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, X, params, opts,
                        qdot_max, S)
    if bad == -2:
        if K.solve_scaled_batch(dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, X, params,
                                opts, qdot_max, S) == K.UNFIT:
            return UNFIT
    elif bad >= 0:
        return bad
    if upto == RUN_ALL:
        drive_stage(sol, n_p, base_kind, lag_alpha, slip_std, lag_v, slip, sw_rows, sw_params,
                    steer, wheel, heading, ctrl_lower, ctrl_upper, ctrl, act_ids, wheels,
                    module_bodies, wheel_bodies, visual, body_quat, wheel_radius, control_dt, cmd)
    return OK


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
    """The views of track_stage's layout: q, q̇, ee, ee velocity, target."""
    return (out[0:n], out[n:2 * n], out[2 * n:2 * n + L], out[2 * n + L:2 * n + L + t],
            out[2 * n + L + t:2 * n + 2 * L + t])


@njit(cache=True, nogil=True)
def state_stage(qpos, qvel, qpos_adr, dof_adr, site_xpos, site_xmat, ee_site, planar, quat, vel6,
                vel_rows, overlay, out):  # pragma: no cover - compiled
    """The plant's state after the physics into ``out`` (track_stage's layout), and the trace point.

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
def track_stage(
    qpos, qvel, qpos_adr, dof_adr, site_xpos, site_xmat, ee_site, planar, quat, vel6, vel_rows,
    t_pos, t_corner, t_pose, tol2, settle, lost_distance, look_ahead, reached, step, overlay,
    out,
):  # pragma: no cover - compiled
    """The state after the physics and the task's view of it, into ``out``.

    The plant's q, qdot, ee_pose and ee_velocity (``quat`` from ``mju_mat2Quat`` and ``vel6``
    from ``mj_objectVelocity`` for the end-effector site), the trace point, then Task.step and
    Task.status with the task's counters ``reached`` and ``step`` (already advanced).
    ``out`` = [q (n) | q̇ (n) | ee (L) | ee velocity (t) | target (L) | trace point (3) |
    tracking error | path error]. Returns ``4 · reached + 2 · success + lost``.
    """
    state_stage(qpos, qvel, qpos_adr, dof_adr, site_xpos, site_xmat, ee_site, planar, quat, vel6,
                vel_rows, overlay, out)
    n = qpos_adr.shape[0]
    t = vel_rows.shape[0]
    L = 3 if planar else 7
    d = 2 if planar else 3
    q, qd, ee, ee_vel, target = _state_views(out, n, t, L)
    k0 = 2 * n + 2 * L + t + 3
    # the task (Task.step, then Task.status)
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
    return 4 * reached + (2 if success else 0) + (1 if off > lost_distance else 0)


@njit(cache=True, nogil=True)
def observe_step(
    reached, step, prev_progress, control, obs32, out,
    qpos, qvel, qpos_adr, dof_adr, site_xpos, site_xmat, ee_site, planar, quat, vel6, vel_rows,
    t_pos, t_corner, t_pose, tol2, settle, lost_distance, look_ahead,
    weights, n_p, m_scale, dt, q_lower, q_upper, overlay, obs64,
):  # pragma: no cover - compiled
    """Everything of a step after MuJoCo's physics, into ``out`` and the observation.

    track_stage, then the reward terms (the rewards' unchecked twins) and their sum, the joint
    limits and the observation (envs.base.fill_observation). The first six arguments change every
    step; ``control`` is control_step's ``out``; ``out`` = track_stage's layout, then
    [reward terms (5) | reward | progress | the task's own progress].
    Returns ``8 · reached + 4 · success + 2 · lost + inside``.
    """
    packed = track_stage(qpos, qvel, qpos_adr, dof_adr, site_xpos, site_xmat, ee_site, planar,
                         quat, vel6, vel_rows, t_pos, t_corner, t_pose, tol2, settle,
                         lost_distance, look_ahead, reached, step, overlay, out)
    reached = packed >> 2
    last = t_pos.shape[0] - 1
    task_progress = reached / (last if last > 1 else 1)
    return 8 * reached + finish_stage(task_progress, (packed & 2) != 0, (packed & 1) != 0,
                                      prev_progress, control, obs32, out, qpos_adr.shape[0],
                                      vel_rows.shape[0], planar, weights, n_p, m_scale, dt,
                                      q_lower, q_upper, obs64)


@njit(cache=True, nogil=True)
def finish_stage(
    task_progress, success, lost, prev_progress, control, obs32, out, n, t, planar, weights, n_p,
    m_scale, dt, q_lower, q_upper, obs64,
):  # pragma: no cover - compiled
    """The reward terms and their sum, the joint limits and the observation, into ``out``.

    After the state and the task's status are in ``out`` (track_stage's layout); the task's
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


@njit(cache=True, nogil=True)
def control_rows(
    idx, actions, noises, tares, filts, adm_xs, adm_vs, qs, ctl, fstat, istat, site_xposs, xiposs,
    site_xmats, sensordatas, xfrcs, ctrls, body_quats, dh, prismatic, base, tool, task_rows, m_rows,
    params, opts, qdot_max, sw_rows,
):  # pragma: no cover - compiled
    """control_step up to the solve for the sub-envs ``idx`` of a vector env.

    Row k of ``actions``, ``noises`` and ``ctl`` is sub-env idx[k]; ``filts``, ``adm_xs``,
    ``adm_vs`` and ``qs`` have a row per sub-env (the vector env's states, updated in place); the
    typed lists hold each sub-env's MuJoCo buffers. Returns −1, or the first row whose action is
    not finite.
    """
    e = np.zeros(0)
    for k in range(idx.shape[0]):
        i = idx[k]
        code = control_step(actions[k], noises[k], e, tares[i], filts[i], adm_xs[i], adm_vs[i],
                            qs[i], e, e, e, e, e, ctl[k], AT_ACTION, STOP_BEFORE_SOLVE, fstat,
                            istat, site_xposs[i], xiposs[i], site_xmats[i], sensordatas[i], xfrcs[i],
                            ctrls[i], body_quats[i], dh, prismatic, base, tool, task_rows, m_rows,
                            params, opts, qdot_max, sw_rows)
        if code != OK:
            return k
    return -1


@njit(cache=True, nogil=True)
def advance_rows(
    drive, physics, observe, idx, qdot, cmd, cmd_start, n_p, base_kind, lag_alpha, slip_std,
    lag_vs, slips, sw_rows, sw_params, steers, wheels, headings, ctrl_lower, ctrl_upper, ctrls,
    act_ids, wheels_drawn, module_bodies, wheel_bodies, visuals, body_quats, wheel_radius,
    control_dt, models, datas, n_substeps, acc_stages, site, reached, steps, prev, ctl, obs32,
    block, qposs, qvels, qpos_adr, dof_adr, site_xposs, site_xmats, ee_site, planar, quats, vel6s,
    vel_rows, t_poss, t_corners, t_poses, tol2, settle, lost_distance, look_ahead, weights,
    m_scale, q_lower, q_upper, overlay, obs64, packed,
):  # pragma: no cover - compiled
    """The drive, the physics and the observation of the sub-envs ``idx``, each sub-env in turn.

    ``drive``, ``physics`` and ``observe`` say which of the three stages run (drive_stage with
    the command into ``ctl`` from column ``cmd_start``; physics_stage; observe_step into
    ``block``, ``obs32``, ``obs64`` and ``packed``); a stage that runs in Python (a base model, a
    task of the user's own, MuJoCo through the bindings) is left out and run between calls. The
    sub-envs share no state, so one call of all three stages gives what three calls of one stage
    each give; it fetches a sub-env's MuJoCo data into the cache once per step instead of three
    times, which is what a vector env of some hundred robots pays for. Row k of ``qdot``,
    ``slips``, ``cmd``, ``reached``, ``steps``, ``prev``, ``ctl`` and the outputs is sub-env
    idx[k]; the typed lists and ``quats``/``vel6s`` have an entry per sub-env.
    """
    for k in range(idx.shape[0]):
        i = idx[k]
        if drive:
            drive_stage(qdot[k], n_p, base_kind, lag_alpha, slip_std, lag_vs[i], slips[k],
                        sw_rows, sw_params, steers[i], wheels[i], headings[i], ctrl_lower,
                        ctrl_upper, ctrls[i], act_ids, wheels_drawn, module_bodies, wheel_bodies,
                        visuals[i], body_quats[i], wheel_radius, control_dt, cmd[k])
            for j in range(cmd.shape[1]):
                ctl[k, cmd_start + j] = cmd[k, j]
        if physics:
            physics_stage(models[i], datas[i], n_substeps, acc_stages[i], not planar, site,
                          site_xmats[i], quats[i], vel6s[i])
        if not observe:
            continue
        packed[k] = observe_step(reached[k], steps[k], prev[k], ctl[k], obs32[k], block[k],
                                 qposs[i], qvels[i], qpos_adr, dof_adr, site_xposs[i],
                                 site_xmats[i], ee_site, planar, quats[i], vel6s[i], vel_rows,
                                 t_poss[i], t_corners[i], t_poses[i], tol2, settle, lost_distance,
                                 look_ahead, weights, n_p, m_scale, control_dt, q_lower, q_upper,
                                 overlay, obs64[k])


@njit(cache=True)
def _list_of(a):  # pragma: no cover - compiled
    """A typed list holding ``a`` (made here, in a cached kernel, so no process compiles it)."""
    out = List()
    out.append(a)
    return out


@njit(cache=True)
def _list_append(lst, a):  # pragma: no cover - compiled
    lst.append(a)


@njit(cache=True)
def _list_set(lst, i, a):  # pragma: no cover - compiled
    lst[i] = a


def typed_list(arrays: list[np.ndarray]) -> Any:
    """A numba typed list of ``arrays`` (all of one type), built by cached kernels.

    numba's own Python-side ``List()``, ``append`` and ``__setitem__`` compile their helpers
    afresh in every process (about two seconds for a vector env's lists); these are cached.
    """
    out = _list_of(arrays[0])
    for a in arrays[1:]:
        _list_append(out, a)
    return out


#: control_step's float settings, in the order :func:`pack_settings` lays them out, each with its
#: length (t: task axes, n: joints); :func:`float_settings` reads them back by these names.
FLOAT_SETTINGS = ("wrench_scale (t)", "weight (3)", "bias (t)", "coefficients (6 t)",
                  "swerve (6)", "ctrl_lower (n)", "ctrl_upper (n)", "alpha (1)", "lag_alpha (1)",
                  "slip_std (1)", "wheel_radius (1)", "control_dt (1)")
#: Its integer settings, likewise (nw: drawn wheels); :func:`int_settings` reads them back.
INT_SETTINGS = ("transducer (1)", "n_platform (1)", "base_kind (1)", "wheels_drawn (1)",
                "n_wheels (1)", "ft_ids (4)", "act_ids (n)", "module_ids (nw)", "wheel_ids (nw)")


def pack_settings(wrench_scale: np.ndarray, weight: np.ndarray, bias: np.ndarray,
                  coefficients: np.ndarray, sw_params: np.ndarray, ctrl_lower: np.ndarray,
                  ctrl_upper: np.ndarray, scalars: tuple[float, ...], ints: tuple[int, ...],
                  ft_ids: np.ndarray, act_ids: np.ndarray, module_ids: np.ndarray,
                  wheel_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """control_step's settings as one float and one integer array (fewer arguments to pass).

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


def put_solution(ctl: np.ndarray, sol: Any, t: int, n: int) -> None:
    """Write a resolver's :class:`Solution` into control rows (control_step's layout), in place.

    ``ctl`` is one row (control size,) or rows (K, control size); ``sol`` the matching solve.
    """
    k = 5 * t
    ctl[..., k:k + n] = sol.qdot
    ctl[..., k + n:k + 2 * n] = sol.primary
    ctl[..., k + 2 * n:k + 3 * n] = sol.secondary
    ctl[..., k + 3 * n] = sol.manipulability
    ctl[..., k + 3 * n + 1] = sol.gamma
    ctl[..., k + 3 * n + 2] = sol.scale


def python_task_stage(task: Any, out: np.ndarray, layout: tuple[slice, ...], k_errors: int,
                      state_args: tuple[Any, ...], prev: float, ctl: np.ndarray,
                      obs32: np.ndarray, finish_args: tuple[Any, ...],
                      obs64: np.ndarray) -> tuple[int, Any]:
    """A task's own step between the compiled state read and the compiled rewards and observation.

    ``out`` is observe_step's row (track_stage's layout: ``layout`` = FastPath's slices);
    ``state_args`` are state_stage's arguments but ``out``, ``finish_args`` finish_stage's
    settings (n, t, planar, weights, n_p, m scale, dt, joint limits); ``prev`` is the progress so
    far, ``ctl`` the control row. Returns finish_stage's code and the task's status.
    """
    s_ee, s_eev, s_target = layout[2], layout[3], layout[4]
    state: Any = state_stage  # compiled: the arguments are checked by numba, not by mypy
    finish: Any = finish_stage
    state(*state_args, out)
    status = task.step(out[s_ee], out[s_eev])
    out[s_target] = status.target
    out[k_errors] = status.error
    out[k_errors + 1] = status.path_error
    code = finish(float(status.progress), bool(status.success), bool(status.lost), float(prev),
                  ctl, obs32, out, *finish_args, obs64)
    return int(code), status


def _placeholder_resolver(robot: Any) -> KernelResolver:
    """A compiled resolver of ``robot`` whose arrays fill control_step's resolver arguments."""
    from mm_phri_env.redundancy import make_resolver

    res = make_resolver("mpp", robot)
    assert isinstance(res, KernelResolver)
    return res


def _floats(x: Any) -> np.ndarray:
    """A fresh C-contiguous float64 copy (one compiled signature whatever the source array)."""
    return np.array(x, dtype=np.float64)


class FastPath:
    """The compiled step of one environment (see the module docstring).

    Built by the environment when :func:`fast_path_refusal` finds nothing; :meth:`bind` (after
    every reset, and after a copy) fetches the arrays that live for an episode, :meth:`step` is the
    environment's step.
    """

    def __init__(self, env: MMPhriEnv) -> None:
        self.env = env
        robot = env.robot
        plant = env.plant
        self._n, self._t, self._np = robot.n, robot.n_task, robot.n_platform
        self._planar = robot.pose_layout == "planar"
        self._ctrl_size = 5 * self._t + 4 * self._n + 3
        L = 3 if self._planar else 7
        self._L = L
        self._obs_size = 2 * self._n + 2 * L + self._t + 3 + 2 + 5 + 3
        self._empty = np.zeros(0)
        n, t = self._n, self._t
        k0 = 2 * n + 2 * L + t
        # where step() finds each quantity in the kernels' outputs
        self._in_control = (slice(t, 2 * t), slice(2 * t, 3 * t), slice(3 * t, 4 * t),
                            slice(4 * t, 5 * t), slice(5 * t, 5 * t + n),
                            slice(5 * t + n, 5 * t + 2 * n), slice(5 * t + 2 * n, 5 * t + 3 * n),
                            slice(5 * t + 3 * n, 5 * t + 3 * n + 3))
        self._in_cmd = slice(5 * t + 3 * n + 3, 5 * t + 4 * n + 3)
        self._in_out = (slice(0, n), slice(n, 2 * n), slice(2 * n, 2 * n + L),
                        slice(2 * n + L, k0 - L), slice(k0 - L, k0), slice(k0, k0 + 3),
                        slice(k0 + 3, k0 + 13), slice(0, k0 - L))
        self._ur10e = isinstance(plant, MobileUR10ePlant)
        self._base_kind = _base_kind(plant)
        self._py_resolver = not _compiled_resolver(env.resolver)
        #: for a resolver of the user's own, a compiled one whose arrays fill control_step's
        #: (unused) resolver arguments
        self._placeholder = _placeholder_resolver(env.robot) if self._py_resolver else None
        self._py_task = not _compiled_task(env.task)
        self._py_sensor = type(env.sensor) is not ForceTorqueSensor
        self._py_admittance = type(env.admittance) is not AdmittanceController
        self._k_errors = k0 + 3  # the tracking error's and path error's place in ``out``
        #: the stages this step runs in Python (python_stages), as info reports them
        self.python_stages = python_stages(env)
        self._layout = self._components(env)
        self._bound = False

    @staticmethod
    def _components(env: MMPhriEnv) -> tuple[Any, ...]:
        """What this step was built for: the component types its kernels and stages follow."""
        plant = env.plant
        return (type(plant), type(plant.base_model), _base_kind(plant), type(env.resolver),
                type(env.task), type(env.sensor), type(env.admittance), python_stages(env))

    def fits(self, env: MMPhriEnv) -> bool:
        """Whether this step was built for ``env``'s components as they are now (else rebuild)."""
        return env is self.env and self._components(env) == self._layout

    def row_settings(self) -> tuple[Any, ...]:
        """The bound settings :class:`FastRows` takes from its first sub-env for every row.

        The base model's lag, slip and swerve settings, the servo limits, the drawn wheels, the
        task's tolerances, the reward weights and joint limits, and the F/T, admittance and
        kinematic settings: sub-envs step as rows of one vector env only where these are equal
        (:func:`same_settings`). Valid after :meth:`bind`.
        """
        b = self._b_control
        return (self._b_lag, self._b_sw, self._b_ctrl[:2], self._b_ctrl[3:],
                self._b_wheel_radius, self._b_task[3:], self._b_weights, self._b_limits,
                b[0], b[1], b[9:19])

    # -- copies: the cached MuJoCo views belong to one MjData; a copy fetches its own ---------------
    def __getstate__(self) -> dict[str, Any]:
        state = {k: v for k, v in self.__dict__.items() if not k.startswith("_b_")}
        state["_bound"] = False
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def bind(self) -> None:
        """Fetch the arrays that live for an episode (MuJoCo's buffers, the task's path)."""
        env = self.env
        plant: Any = env.plant  # one of FAST_PLANTS, whose internals this path reproduces
        model, data = plant.model, plant.data
        res: Any = env.resolver
        if self._placeholder is not None:  # the resolver's solve runs instead of the kernel
            res = self._placeholder
        bm: Any = plant.base_model
        npf = self._np
        empty_i = np.zeros(0, dtype=np.int64)
        ur = self._ur10e
        if ur:
            ft_ids = np.array([plant._ft_site, plant._tool, plant._f_adr, plant._t_adr],
                              dtype=np.int64)
            weight = plant._weight
            module_ids = plant._module_bodies.astype(np.int64)
            wheel_ids = plant._wheel_bodies.astype(np.int64)
            wheel_radius = plant._wheel_radius
        else:
            ft_ids = np.zeros(4, dtype=np.int64)
            weight = np.zeros(3)
            module_ids = wheel_ids = empty_i
            wheel_radius = 1.0
        kind = self._base_kind
        lag_alpha, slip_std = 0.0, 0.0
        sw_rows, sw_params = np.zeros((0, 8)), np.zeros(6)
        if kind == 1:
            if env.control_dt != bm._alpha_dt:  # LaggedBase's cached factor for the period
                bm._alpha_dt, bm._alpha = env.control_dt, -np.expm1(-env.control_dt / bm.time_constant)
            lag_alpha, slip_std = float(bm._alpha), float(bm.slip_std)
        elif kind == 2:
            bm.check_command_size(npf)
            sw_rows = np.ascontiguousarray(bm._rows).copy()
            sw_params = np.array([bm.steering_rate, bm.wheel_acceleration, bm.wheel_radius,
                                  bm.wheel_speed_limit, bm.speed_deadband,
                                  float(bm.slow_while_steering)])
        coeffs = np.array(env.admittance.coefficients)
        dh, prismatic, base, tool, _, task_rows, m_rows = res._static
        n_p = env.robot.n_platform
        weight = _floats(weight)
        #: the UR10e's F/T exchange: MuJoCo's buffers it reads and writes, the ids, the tool weight
        self._b_ft = (data.xipos, data.sensordata, data.xfrc_applied, ft_ids, weight)
        self._b_resolver_tail = (res._params, res._opts, res._qdot_max)
        self._b_lag = (lag_alpha, slip_std)
        self._b_sw = (sw_rows, sw_params)
        self._b_ctrl = (_floats(plant._ctrl_lower), _floats(plant._ctrl_upper), data.ctrl,
                        np.asarray(plant._act_ids, dtype=np.int64), ur, module_ids, wheel_ids)
        self._b_wheel_radius = float(wheel_radius)
        sensor = env.sensor
        fstat, istat = pack_settings(
            _floats(env.wrench_scale), weight, _floats(sensor.bias), coeffs, sw_params,
            self._b_ctrl[0], self._b_ctrl[1],
            (float(sensor.alpha), lag_alpha, slip_std, self._b_wheel_radius, float(env.control_dt)),
            (int(ur), int(n_p), kind, int(ur), module_ids.shape[0]), ft_ids, self._b_ctrl[3],
            module_ids, wheel_ids)
        self._b_control = (fstat, istat, data.site_xpos, data.xipos, data.site_xmat,
                           data.sensordata, data.xfrc_applied, data.ctrl, model.body_quat, dh,
                           prismatic, base, tool, task_rows, m_rows, *self._b_resolver_tail,
                           sw_rows)
        task = env.task
        ref = task.reference
        assert ref is not None  # bound after a reset
        self._b_post = (
            data.qpos, data.qvel, np.asarray(plant._qpos_adr, dtype=np.int64),
            np.asarray(plant._dof_adr, dtype=np.int64), data.site_xpos, data.site_xmat,
            int(plant._ee_site), self._planar,
        )
        if self._py_task:  # the task runs its own step: the compiled task's arrays stand empty
            self._b_task = (np.zeros((1, 2 if self._planar else 3)), np.zeros(1, dtype=np.int64),
                            np.zeros((1, self._L)), 0.0, np.zeros(2), 0.0, task_base._LOOK_AHEAD)
        else:
            self._b_task = (_floats(task._pos), np.array(task._corner, dtype=np.int64),
                            _floats(ref.pose), float(task._tol2),
                            np.array([task.tolerance, task.settle_speed], dtype=np.float64),
                            float(task.lost_distance), task_base._LOOK_AHEAD)
        w = env.weights
        self._obs_len = env._obs_buffer.shape[0]
        self._b_weights = np.array([w.progress, w.completion, w.platform, w.manipulability,
                                    w.effort])
        self._b_limits = (_floats(env.robot.q_lower), _floats(env.robot.q_upper))
        self._b_model = model
        self._b_data = data
        self._b_model_addr, self._b_data_addr = model._address, data._address
        #: MuJoCo's calls from compiled code, where the plant steps as MujocoPlant does
        self._compiled_physics = (_mujoco_calls.AVAILABLE
                                  and type(plant).step_unchecked is MujocoPlant.step_unchecked
                                  and "step_unchecked" not in getattr(plant, "__dict__", {}))
        self._b_xmat = data.site_xmat[plant._ee_site]
        self._b_quat = np.zeros(4)
        self._b_vel6 = np.zeros(6)
        self._b_vel_rows = np.asarray(plant._vel_rows, dtype=np.int64)
        self._b_site = int(plant._ee_site)
        self._b_observe = (*self._b_post, self._b_quat, self._b_vel6, self._b_vel_rows,
                           *self._b_task, self._b_weights, self._np, float(env._m_scale),
                           float(env.control_dt), *self._b_limits, PLANAR_OVERLAY_HEIGHT,
                           env._obs_buffer)
        #: state_stage's and finish_stage's arguments, for a task that runs its own step
        self._b_state = (*self._b_post, self._b_quat, self._b_vel6, self._b_vel_rows,
                         PLANAR_OVERLAY_HEIGHT)
        self._b_finish = (self._n, self._t, self._planar, self._b_weights, self._np,
                          float(env._m_scale), float(env.control_dt), *self._b_limits)
        self._bound = True

    # -- the step --------------------------------------------------------------------------------
    def step(self, action: Any):
        """One environment step; the same results as :meth:`MMPhriEnv.step`'s general path."""
        env = self.env
        if not self._bound:
            self.bind()
        # a float array goes in as it is (float32 is widened exactly in the kernel)
        if type(action) is np.ndarray and (action.dtype is _F64 or action.dtype is _F32):
            a = action
        else:
            a = as_real_array("action", action)
        if a.shape != (self._t,):
            raise InvalidShapeError(
                f"action must have shape {env.action_space.shape}, got {a.shape}")
        sensor = env.sensor
        plant: Any = env.plant
        bm: Any = plant.base_model
        kind = self._base_kind
        noisy = sensor._noisy
        e = self._empty
        if noisy and not np.isfinite(a).all():
            # refused before the noise is drawn, as the general path refuses it
            a = as_real_array("action", action)
            raise NonFiniteInputError(f"action contains NaN or inf: {a!r}")
        py_sensor, py_admittance = self._py_sensor, self._py_admittance
        filt: Any
        if py_sensor:  # the sensor's own step keeps its filter and draws its noise
            filt, made_filter, noise = e, False, e
        else:
            filt = sensor._state
            made_filter = filt is None
            if made_filter:  # at rest before contact the filter has settled on the bias
                filt = sensor._state = sensor.bias.copy()
            noise = sensor.draw_noise() if noisy else e  # the general path's first draw
        lag_v = steer = wheel = heading = e
        made_lag = False
        # the slip (the general path's second draw) comes after the solve: a refused solve
        # draws nothing, so the drive then runs as its own compiled call (slip_std as bound)
        slip_on = kind == 1 and self._b_lag[1] != 0.0
        if kind == 1:
            lag_v = bm._velocity
            made_lag = lag_v is None
            if made_lag:  # LaggedBase starts its lag state on the first command
                lag_v = bm._velocity = np.zeros(self._np)
        elif kind == 2:
            steer, wheel, heading = bm._steer, bm._wheel, bm._heading_cell
        adm = env.admittance
        if self._ur10e:
            tare, visual = plant._tare, plant._wheel_pose
        else:
            tare = visual = e
        ctl = np.empty(self._ctrl_size)
        py_base = kind == PYTHON_BASE
        if self._py_resolver:
            upto = STOP_BEFORE_SOLVE
        else:
            upto = STOP_AFTER_SOLVE if slip_on or py_base else RUN_ALL
        adm_x, adm_v = (e, e) if py_admittance else (adm.position, adm.velocity)
        start = AT_ACTION
        code = OK
        if py_sensor or py_admittance:  # the compiled stages up to the first Python one
            stop = AT_FT if py_sensor else AT_ADMITTANCE
            code = control_step(a, noise, e, tare, filt, adm_x, adm_v, env._q, lag_v, steer, wheel,
                                heading, visual, ctl, start, stop, *self._b_control)
            t = self._t
            try:
                if code == OK and py_sensor:
                    ctl[3 * t:4 * t] = sensor.step_unchecked(ctl[2 * t:3 * t].copy())
                if code == OK and py_admittance:
                    ctl[4 * t:5 * t] = adm.step_unchecked(ctl[3 * t:4 * t].copy())
            except BaseException:
                if made_lag:  # not made yet on the general path
                    bm._velocity = None
                raise
            start = AT_SOLVE if py_admittance else AT_ADMITTANCE
        if code == OK and start < upto:
            code = control_step(a, noise, e, tare, filt, adm_x, adm_v, env._q, lag_v, steer, wheel,
                                heading, visual, ctl, start, upto, *self._b_control)
        if code != OK:
            # undo what the general path would not have made before refusing
            if made_lag:
                bm._velocity = None
            if made_filter and code == NONFINITE_ACTION:
                sensor._state = None
            self._refuse(code, action, ctl)
        if self._py_resolver:  # the resolver's own solve (validation and speed stage included)
            try:
                sol = env.resolver.solve(env._q, ctl[self._in_control[3]])
            except BaseException:
                if made_lag:
                    bm._velocity = None
                raise
            put_solution(ctl, sol, self._t, self._n)
        if py_base:  # the plant's own drive, with the base model of the user's own
            ctl[self._in_cmd] = plant.drive_unchecked(ctl[self._in_control[4]], env.control_dt)
        elif slip_on or self._py_resolver:
            if slip_on:
                slip = bm._rng.standard_normal(self._np)
            else:
                slip = e
            drive_stage(ctl[self._in_control[4]], self._np, kind, *self._b_lag, lag_v, slip,
                        *self._b_sw, steer, wheel, heading, *self._b_ctrl, visual,
                        self._b_model.body_quat,
                        self._b_wheel_radius, env.control_dt, ctl[self._in_cmd])
        if self._compiled_physics:  # MuJoCo's calls only
            physics_stage(self._b_model_addr, self._b_data_addr, env.frame_skip, plant._acc_stage,
                          not self._planar, self._b_site, self._b_post[5], self._b_quat,
                          self._b_vel6)
        else:
            plant.step_unchecked(env.frame_skip)
            if not self._planar:
                mujoco.mju_mat2Quat(self._b_quat, self._b_xmat)
            _object_velocity(self._b_model, self._b_data, _SITE, self._b_site, self._b_vel6, 0)
        task = env.task
        out = np.empty(self._obs_size)
        obs = np.empty(self._obs_len, dtype=np.float32)
        s_q, s_qd, s_ee, s_eev, s_target, s_point, s_scalars, s_state = self._in_out
        status = None
        if self._py_task:  # the task's own step, between the compiled state and finish stages
            packed, status = python_task_stage(
                task, out, self._in_out, self._k_errors, self._b_state, env._progress, ctl, obs,
                self._b_finish, env._obs_buffer)
        else:
            step = task._step + 1
            packed = observe_step(task._reached, step, env._progress, ctl, obs, out,
                                  *self._b_observe)
            task._reached = packed >> 3
            task._step = step
        success, lost, inside = bool(packed & 4), bool(packed & 2), bool(packed & 1)
        # the env's state and info, as the general path leaves and builds them
        env._steps += 1
        env._q = out[s_q]
        env._qd = out[s_qd]
        env._ee = out[s_ee]
        env._ee_vel = out[s_eev]
        if status is None:  # for task.status()
            task._speed = task_base.speed_of(env._ee_vel, task._dim)
        target = out[s_target] if status is None else status.target
        env._trace.append(out[s_point])
        error, path_error, c0, c1, c2, c3, c4, reward, progress, task_progress = \
            out[s_scalars].tolist()
        env._progress = progress
        env._status = (TaskStatus(target, task_progress, success, lost, error, path_error)
                       if status is None else status)
        s_wrench, s_measured, s_sensed, s_xdot, s_qdot, s_primary, s_secondary, s_m = \
            self._in_control
        m, gamma, scale = ctl[s_m].tolist()
        qdot, xdot, wrench = ctl[s_qdot], ctl[s_xdot], ctl[s_wrench]
        measured, sensed = ctl[s_measured], ctl[s_sensed]
        primary, secondary = ctl[s_primary], ctl[s_secondary]
        env._last = {"manipulability": m, "gamma": gamma, "qdot": qdot, "xdot": xdot,
                     "wrench": wrench, "measured_wrench": measured, "sensed_wrench": sensed,
                     "scale": scale, "primary": primary, "secondary": secondary}
        comps = dict(zip(REWARD_NAMES, (c0, c1, c2, c3, c4), strict=True))
        info = env._info(comps, lost or not inside)
        unrecoverable = lost or not inside
        if env.render_mode == "human":
            env.render()
        return obs, reward, success or unrecoverable, False, info

    def _refuse(self, code: int, action: Any, ctl: np.ndarray) -> None:
        """Raise the general path's error for control_step's failure ``code``."""
        env = self.env
        if code == NONFINITE_ACTION:
            a = as_real_array("action", action)
            raise NonFiniteInputError(f"action contains NaN or inf: {a!r}")
        if code == UNFIT:
            raise NonFiniteInputError(UNFIT_MESSAGE)
        raise NonFiniteInputError(
            f"q or xdot contains NaN or inf (sample 0: q={env._q!r}, "
            f"xdot={ctl[4 * self._t:5 * self._t]!r})")


def same_settings(a: Any, b: Any) -> bool:
    """Whether two :meth:`FastPath.row_settings` (nested tuples of arrays and numbers) are equal."""
    if isinstance(a, tuple | list):
        return (isinstance(b, tuple | list) and len(a) == len(b)
                and all(same_settings(x, y) for x, y in zip(a, b, strict=True)))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape
                and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f")))
    return bool(a == b)


class FastRows:
    """The compiled step of a vector env's sub-envs (all on the fast path), over rows.

    The same kernels as one env's :class:`FastPath`, row by row: :meth:`control` runs
    control_step up to the solve for the stepped sub-envs (control_rows: the action, the
    transducer, the F/T model and the admittance, on the vector env's (N, ·) states), the vector
    env makes one batched resolver call, and :meth:`advance` drives the plants, makes MuJoCo's
    calls and runs observe_step (the state, the task, the reward terms, termination and the
    observation) for every stepped sub-env, in one pass (advance_rows), or with a stage of the
    user's own (a base model's drive, a task) or MuJoCo through the bindings run in Python
    between passes. So a sub-env's step is its single env's step
    formula by formula. Call :meth:`rebind` after a sub-env's reset (its task has a new path).
    """

    def __init__(self, fasts: list[FastPath]) -> None:
        for f in fasts:
            if not f._bound:
                f.bind()
        f0 = fasts[0]
        self._fasts = fasts
        self._envs = [f.env for f in fasts]
        self._plants: list[Any] = [e.plant for e in self._envs]
        self._bms: list[Any] = [p.base_model for p in self._plants]
        self._tasks = [e.task for e in self._envs]
        N = len(fasts)
        self._np, self._n, self._t, self._kind = f0._np, f0._n, f0._t, f0._base_kind
        self._ur10e, self._planar, self._L = f0._ur10e, f0._planar, f0._L
        self._dim = 2 if self._planar else 3  # the task's position axes
        # every sub-env's task counters (steps, furthest sample reached; the last speed) as rows
        # of two arrays, each task holding views of its rows, so a step updates them all at once
        self._task_counts = np.zeros((N, 2), dtype=np.int64)
        self._task_speeds = np.zeros(N)
        for i, task in enumerate(self._tasks):
            if isinstance(task, Task):
                self._task_counts[i] = task._counts
                self._task_speeds[i] = task._speed_cell[0]
                task._counts = self._task_counts[i]
                task._speed_cell = self._task_speeds[i:i + 1]
        self._ctrl_size = f0._ctrl_size
        self._width = f0._obs_size
        self._obs_len = f0._obs_len
        self._skip = f0.env.frame_skip
        self._dt = f0.env.control_dt
        self._site = f0._b_site
        self._lag, self._sw = f0._b_lag, f0._b_sw
        self._ctrl = f0._b_ctrl[:2], f0._b_ctrl[3:]  # limits; act ids, drawn, module and wheel ids
        self._wheel_radius = f0._b_wheel_radius
        post = f0._b_post  # qpos, qvel, qpos_adr, dof_adr, site_xpos, site_xmat, ee_site, planar
        self._post_static = post[2:4], post[6:8]
        self._task_static = f0._b_task[3:]  # tol2, (tolerance, settle speed), lost distance, look-ahead
        self._vel_rows = f0._b_vel_rows
        self._reward_static = (f0._b_weights, f0._np, float(f0.env._m_scale),
                               float(f0.env.control_dt), *f0._b_limits, PLANAR_OVERLAY_HEIGHT)
        self._py_task = f0._py_task
        #: where each quantity lies in the control rows and observe rows (FastPath's slices)
        self.in_control, self.in_cmd, self.in_out = f0._in_control, f0._in_cmd, f0._in_out

        typed = typed_list
        e = np.zeros(0)
        self._ctrls = typed([f._b_ctrl[2] for f in fasts])
        self._qposs = typed([f._b_post[0] for f in fasts])
        self._qvels = typed([f._b_post[1] for f in fasts])
        self._xposs = typed([f._b_post[4] for f in fasts])
        self._xmats = typed([f._b_post[5] for f in fasts])
        # the F/T exchange's buffers (read by the UR10e's transducer only)
        self._xiposs = typed([f._b_ft[0] for f in fasts])
        self._sensordatas = typed([f._b_ft[1] for f in fasts])
        self._xfrcs = typed([f._b_ft[2] for f in fasts])
        self._tares = typed([p._tare if self._ur10e else e for p in self._plants])
        self._visuals = typed([p._wheel_pose if self._ur10e else e for p in self._plants])
        self._body_quats = typed([p.model.body_quat for p in self._plants])
        swerve = self._kind == 2
        self._steers = typed([b._steer if swerve else e for b in self._bms])
        self._wheels = typed([b._wheel if swerve else e for b in self._bms])
        self._headings = typed([b._heading_cell if swerve else e for b in self._bms])
        self._lag_vs = typed([e] * N)
        # sub-envs whose lag state may be new (after a reset LaggedBase makes it on the first
        # command; then it is updated in place)
        self._lag_fresh = np.ones(N, dtype=bool)
        self._t_poss = typed([f._b_task[0] for f in fasts])
        self._t_corners = typed([f._b_task[1] for f in fasts])
        self._t_poses = typed([f._b_task[2] for f in fasts])
        self._quats = np.zeros((N, 4))
        self._vel6s = np.zeros((N, 6))
        self._quat_rows = list(self._quats)
        self._vel6_rows = list(self._vel6s)
        self._xmat_rows = [f._b_xmat for f in fasts]
        # what the loop of MuJoCo's calls needs per sub-env, in one tuple
        self._calls = [(p.step_unchecked, f._b_model, f._b_data, self._vel6_rows[i],
                        self._quat_rows[i], self._xmat_rows[i])
                       for i, (p, f) in enumerate(zip(self._plants, fasts, strict=True))]
        # MuJoCo's calls from a compiled loop, where every plant steps as MujocoPlant does
        self._compiled_physics = all(f._compiled_physics for f in fasts)
        self._model_addrs = np.array([f._b_model._address for f in fasts], dtype=np.intp)
        self._data_addrs = np.array([f._b_data._address for f in fasts], dtype=np.intp)
        self._acc_stages = np.array([p._acc_stage for p in self._plants], dtype=np.bool_)
        #: Drive, step and observe each sub-env in one pass (advance_rows) where its stages are
        #: all compiled; False runs them as one pass per stage (the same results).
        self.fused = True

    def holds(self, i: int) -> bool:
        """Whether sub-env ``i``'s task, plant and base model are the objects these rows hold.

        A component swapped for another of its class keeps the sub-env's fast path (which reads
        them afresh at each reset), but these rows hold the old objects: build them anew.
        """
        env = self._envs[i]
        plant = env.plant
        return (env.task is self._tasks[i] and plant is self._plants[i]
                and plant.base_model is self._bms[i])

    def rebind(self, i: int) -> None:
        """Fetch sub-env ``i``'s new path after its reset (its fast path is bound by the reset)."""
        f = self._fasts[i]
        for lst, a in zip((self._t_poss, self._t_corners, self._t_poses), f._b_task[:3],
                          strict=True):
            _list_set(lst, i, a)
        self._lag_fresh[i] = True
        if self._ur10e:
            _list_set(self._tares, i, self._plants[i]._tare)  # taken afresh by the reset

    def control(self, idx: np.ndarray, actions: np.ndarray, noises: np.ndarray,
                filts: np.ndarray, adm_xs: np.ndarray, adm_vs: np.ndarray,
                qs: np.ndarray) -> np.ndarray:
        """control_step up to the solve for the sub-envs ``idx``: their rows (K, control size).

        ``actions`` (K, t) finite, ``noises`` (K, t) or (K, 0); the states (N, ·) are updated in
        place. The solution's columns are left for the caller's resolver call.
        """
        ctl = np.empty((idx.shape[0], self._ctrl_size))
        b = self._fasts[0]._b_control  # fstat, istat, then sub-env 0's buffers, then the resolver's
        control_rows(idx, np.ascontiguousarray(actions, dtype=np.float64), noises, self._tares,
                     filts, adm_xs, adm_vs, qs, ctl, b[0], b[1], self._xposs, self._xiposs,
                     self._xmats, self._sensordatas, self._xfrcs, self._ctrls, self._body_quats,
                     *b[9:18], b[18])
        return ctl

    def advance(self, idx: np.ndarray, ctl: np.ndarray, prev: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Drive, step and observe the sub-envs ``idx`` under their control rows ``ctl`` (K, ·).

        ``prev`` (K,) is each sub-env's progress so far. Returns observe_step's rows (K, width),
        its codes (K,: ``8 · reached + 4 · success + 2 · lost + inside``) and the observations.
        """
        K = idx.shape[0]
        bms = self._bms
        n_p, n = self._np, self._n
        qdot = np.ascontiguousarray(ctl[:, self.in_control[4]])
        if self._kind == 1:
            fresh = idx[self._lag_fresh[idx]]
            for i in fresh.tolist():
                bm = bms[i]
                v = bm._velocity
                if v is None:  # LaggedBase starts its lag state on the first command
                    v = bm._velocity = np.zeros(n_p)
                _list_set(self._lag_vs, i, v)
                self._lag_fresh[i] = False
            if self._lag[1] != 0.0:  # each sub-env's own generator, after its sensor noise
                slips = np.array([bms[i]._rng.standard_normal(n_p) for i in idx.tolist()])
            else:
                slips = np.empty((K, 0))
        else:
            slips = np.empty((K, 0))
        cmd = np.empty((K, n))
        limits, acts = self._ctrl
        rows = idx.tolist()
        steps = self._task_counts[idx, 0] + 1
        reached = self._task_counts[idx, 1]
        block = np.empty((K, self._width))
        packed = np.empty(K, dtype=np.int64)
        obs32 = np.empty((K, self._obs_len), dtype=np.float32)
        obs64 = np.empty((K, self._obs_len))
        (qpos_adr, dof_adr), (ee_site, planar) = self._post_static
        prev = np.ascontiguousarray(prev, dtype=np.float64)
        drive, physics = self._kind != PYTHON_BASE, self._compiled_physics
        observe = not self._py_task
        args = (idx, qdot, cmd, self.in_cmd.start, n_p, self._kind, *self._lag, self._lag_vs,
                slips, *self._sw, self._steers, self._wheels, self._headings, *limits, self._ctrls,
                *acts, self._visuals, self._body_quats, self._wheel_radius, self._dt,
                self._model_addrs, self._data_addrs, self._skip, self._acc_stages, self._site,
                reached, steps, prev, ctl, obs32, block, self._qposs, self._qvels, qpos_adr,
                dof_adr, self._xposs, self._xmats, ee_site, planar, self._quats, self._vel6s,
                self._vel_rows, self._t_poss, self._t_corners, self._t_poses, *self._task_static,
                self._reward_static[0], self._reward_static[2], *self._reward_static[4:], obs64,
                packed)
        if self.fused and drive and physics and observe:  # sub-env by sub-env, in one pass
            advance_rows(True, True, True, *args)
            return self._finish_tasks(idx, steps, block, packed, obs32)
        if drive:
            advance_rows(True, False, False, *args)
        else:  # each plant's own drive, with the user's base model
            plants, dt = self._plants, self._dt
            for k, i in enumerate(rows):
                cmd[k] = plants[i].drive_unchecked(qdot[k], dt)
            ctl[:, self.in_cmd] = cmd
        if physics:
            advance_rows(False, True, False, *args)
        else:  # through the bindings, row by row: the same calls
            skip, site, spatial = self._skip, self._site, not self._planar
            objvel, SITE, mat2quat = _object_velocity, _SITE, mujoco.mju_mat2Quat
            for i in rows:
                step, model, data, vel6, quat, xmat = self._calls[i]
                step(skip)
                if spatial:
                    mat2quat(quat, xmat)
                objvel(model, data, SITE, site, vel6, 0)
        if not observe:
            self._observe_python_tasks(idx, prev, ctl, obs32, block, obs64, packed)
            return block, packed, obs32
        advance_rows(False, False, True, *args)
        return self._finish_tasks(idx, steps, block, packed, obs32)

    def _finish_tasks(self, idx: np.ndarray, steps: np.ndarray, block: np.ndarray,
                      packed: np.ndarray, obs32: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The tasks' counters after observe_step (rows of the tasks' own); advance's return value."""
        self._task_counts[idx, 0] = steps
        self._task_counts[idx, 1] = packed >> 3
        v0 = 2 * self._n + self._L  # the end-effector velocity's columns, for task.status()
        v = block[:, v0:v0 + self._dim]
        s = v[:, 0] * v[:, 0]  # tasks.base.speed_of over the rows
        for j in range(1, self._dim):
            s = s + v[:, j] * v[:, j]
        self._task_speeds[idx] = np.sqrt(s)
        return block, packed, obs32

    def _observe_python_tasks(self, idx: np.ndarray, prev: np.ndarray, ctl: np.ndarray,
                              obs32: np.ndarray, block: np.ndarray, obs64: np.ndarray,
                              packed: np.ndarray) -> None:
        """observe_step's work with each sub-env's own task.step between the compiled stages."""
        f0 = self._fasts[0]
        for k, i in enumerate(idx.tolist()):
            f = self._fasts[i]
            # the rows' own quaternion and velocity buffers (the loop of MuJoCo's calls fills them)
            state_args = (*f._b_post, self._quats[i], self._vel6s[i], self._vel_rows,
                          PLANAR_OVERLAY_HEIGHT)
            packed[k], _ = python_task_stage(
                self._tasks[i], block[k], f0._in_out, f0._k_errors, state_args, prev[k], ctl[k],
                obs32[k], f._b_finish, obs64[k])


__all__ = ["FAST_BASES", "FAST_PLANTS", "PLANAR_OVERLAY_HEIGHT", "PYTHON_STAGES", "STAGES",
           "FastPath", "FastRows", "fast_path_refusal", "put_solution", "python_stages",
           "python_task_stage"]
