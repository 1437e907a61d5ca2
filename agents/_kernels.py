"""The scripted person's control step and the body's, compiled over rows of people.

Each function here is the numpy code of :class:`agents.human.ScriptedOperator`,
:class:`agents.intention.ReachPlanner` or :class:`agents.body.Body` written per row, formula for
formula and in the same order of operations, so a row of it gives the numpy code's numbers bit for
bit (tested against that code, which stays as the reference: ``compiled=False``). A person's step
is about a hundred small numpy calls; here it is two kernel calls, with the rare events (a plan
for the next reach, a re-plan, a fresh block of random numbers) left to the Python code between
them.

``_max`` and ``_min`` are numpy's ``maximum`` and ``minimum``: the second argument on a tie (so
signed zeros come out as numpy's do), and a NaN in either passes through (tested).

"Bit for bit" holds where numpy's float64 ``sin`` is the C library's, as on this project's
machines (x86-64 without AVX-512). On a CPU with AVX-512 numpy may take its own SIMD sine, which
can differ in the last bit; the tremor here uses the C library's, so there the compiled person and
its numpy reference can drift apart by rounding.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mm_phri_env.kinematics._pose_kernels import planar_error, spatial_error

#: Codes of the planner's check per row: nothing to do, move on to the next corner, re-plan, start
#: the reach's next sub-movement, correct towards the corner.
STAY, MOVE_ON, REPLAN, NEXT_PIECE, CORRECT = 0, 1, 2, 3, 4
#: The columns of a row's grip state: co-contraction and relaxation (0–1), ease (1: none), paused
#: (0/1), the plan's pace (1: as planned), and how long it has held still (negative: the time
#: left before it may pause again) [s].
COCONTRACTION, RELAXATION, EASE, PAUSED, PACE, HELD = range(6)


@njit(cache=True, nogil=True, inline="always")
def _max(a, b):  # pragma: no cover - compiled
    return a if (a > b or a != a) else b


@njit(cache=True, nogil=True, inline="always")
def _min(a, b):  # pragma: no cover - compiled
    return a if (a < b or a != a) else b


@njit(cache=True, nogil=True)
def _quintic_row(coef, tau, d, x, v, a):  # pragma: no cover - compiled
    """intention.evaluate_quintic for one row: coef (6, d) at time tau into x, v, a (d,)."""
    for j in range(d):
        c0, c1, c2, c3, c4, c5 = (coef[0, j], coef[1, j], coef[2, j], coef[3, j], coef[4, j],
                                  coef[5, j])
        x[j] = c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
        v[j] = c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
        a[j] = 2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))


@njit(cache=True, nogil=True)
def intended_rows(rows, t, t0, T, coef, x, v, a):  # pragma: no cover - compiled
    """ReachPlanner.intended for the given rows: each row's intention at its time t[r]."""
    d = x.shape[1]
    for r in rows:
        tau = _min(_max(t[r] - t0[r], 0.0), T[r])
        _quintic_row(coef[r], tau, d, x[r], v[r], a[r])


@njit(cache=True, nogil=True)
def follow_reference_rows(rows, poses, vels, lengths, step, ref_pose, ref_vel):  # pragma: no cover - compiled
    """The reference sample due next for the rows without intention (ScriptedOperator.references).

    Row ``rows[j]`` takes sample min(step + 1, length − 1) of its padded reference ``poses[j]``,
    ``vels[j]``, into ``ref_pose`` and ``ref_vel``.
    """
    for j in range(rows.shape[0]):
        r = rows[j]
        i = step[r] + 1
        if i > lengths[j] - 1:
            i = lengths[j] - 1
        ref_pose[r] = poses[j, i]
        ref_vel[r] = vels[j, i]


@njit(cache=True, nogil=True)
def perceive_plan_rows(
    ee, vel, seen_pose_ring, seen_vel_ring, w, lag, step, dt, force_plan, pools, fatigue_on,
    plan_force, corners, k, count, rest, t0, T, coef, settle_distance, settle_speed,
    replan_distance, last_replan, min_duration, intention_on, seen_pose, seen_vel, back, t, x, v,
    a, to_corner, codes, left, corrections, correcting, overlap, max_corrections,
):  # pragma: no cover - compiled
    """Steps 1 and 2 of ScriptedOperator.act up to the planner's decisions, for every row.

    Perception: this step's end-effector pose ``ee`` and velocity ``vel`` go into the rings at
    the next slot ``w``; ``seen_pose``/``seen_vel`` are the ones ``lag`` slots back (slot
    ``back``). Intention: each row's time ``t``, its planned force under fatigue (into
    ``plan_force``), its intended x, v, a and, for rows whose intention is on, the planner's
    decision in ``codes`` (STAY, MOVE_ON, REPLAN) with the distance to the corner in
    ``to_corner``. The decisions are ReachPlanner.update's, taken on the state before any of
    them is carried out (the caller carries them out).
    """
    N = ee.shape[0]
    S = seen_pose_ring.shape[1]
    d = x.shape[1]
    for r in range(N):
        wr = (w[r] + 1) % S
        w[r] = wr
        seen_pose_ring[r, wr] = ee[r]
        seen_vel_ring[r, wr] = vel[r]
        b = (wr - lag[r]) % S
        back[r] = b
        seen_pose[r] = seen_pose_ring[r, b]
        seen_vel[r] = seen_vel_ring[r, b]
        tr = step[r] * dt
        t[r] = tr
        cap = pools[1, r] + pools[0, r] if fatigue_on[r] else 1.0
        plan_force[r] = force_plan[r] * _max(cap, 0.05)
        speed = 0.0
        for j in range(d):
            speed += seen_vel[r, j] ** 2
        speed = math.sqrt(speed)
        kr = k[r]
        dist = 0.0
        for j in range(d):
            e = seen_pose[r, j] - corners[r, kr, j]
            dist += e ** 2
        dist = math.sqrt(dist)
        to_corner[r] = dist
        tau = _min(_max(tr - t0[r], 0.0), T[r])
        _quintic_row(coef[r], tau, d, x[r], v[r], a[r])
        code = STAY
        if intention_on[r]:
            elapsed = tr - t0[r]
            done = elapsed >= T[r] + rest[r, kr]
            stopped = speed < settle_speed
            if done and kr < count[r] - 1 and dist < settle_distance[r] and stopped:
                code = MOVE_ON
            elif left[r] > 0 and elapsed >= overlap * T[r]:
                code = NEXT_PIECE
            elif (correcting[r] and left[r] == 0 and elapsed >= T[r] and dist >= settle_distance[r]
                  and stopped and corrections[r] < max_corrections):
                code = CORRECT
            else:
                stray = 0.0
                for j in range(d):
                    e = seen_pose[r, j] - x[r, j]
                    stray += e ** 2
                stray = math.sqrt(stray)
                if (stray > replan_distance[r] and tr - last_replan[r] >= min_duration
                        and tr - t0[r] >= min_duration):
                    code = REPLAN
        codes[r] = code


@njit(cache=True, nogil=True)
def _limit_row(f, linear, cap_force, cap_torque):  # pragma: no cover - compiled
    """body.limit_rows for one row, in place: the force part to cap_force, the torque part to cap_torque."""
    for part in range(2):
        lin = part == 0
        cap = cap_force if lin else cap_torque
        s = 0.0
        for j in range(f.shape[0]):
            if linear[j] == lin:
                s += f[j] ** 2
        norm = math.sqrt(s)
        if norm > cap:
            factor = cap / norm
            for j in range(f.shape[0]):
                if linear[j] == lin:
                    f[j] *= factor


@njit(cache=True, nogil=True)
def _fatigue_row(pools, r, load, gain, fatigue_rate, recovery_rate, rest_recovery, rest_load,
                 dt):  # pragma: no cover - compiled
    """ThreeCompartmentFatigue.step for row r; returns the delivered fraction of the wanted force."""
    tl = _min(_max(load, 0.0), 1.0)
    mr, ma, mf = pools[0, r], pools[1, r], pools[2, r]
    capacity = ma + mr
    carried = _min(tl, capacity)
    recovery = rest_recovery * recovery_rate if tl < rest_load else recovery_rate
    n = _max(np.ceil(gain * dt / 0.5), 1.0)
    h = dt / n
    for _ in range(int(n)):
        if ma < carried and not mr > carried - ma:
            c = gain * mr
        else:
            c = gain * (carried - ma)
        fat = fatigue_rate * ma
        rec = recovery * mf
        ma = _max(ma + h * (c - fat), 0.0)
        mf = _max(mf + h * (fat - rec), 0.0)
        mr = _max(1.0 - ma - mf, 0.0)
    pools[0, r], pools[1, r], pools[2, r] = mr, ma, mf
    if tl <= 0.0:
        return 1.0
    return _min(1.0, capacity / tl)


@njit(cache=True, nogil=True)
def push_row(
    r, meant, out, linear, vcap_force, vcap_torque, max_force, max_torque, max_voluntary_force,
    pools, gain, fatigue_rate, recovery_rate, rest_recovery, rest_load, fatigue_on, dt, block,
    ptr, noise_on, state, alpha, floor, slope, dfreq, amod, phase, rf, ra, bandwidth,
    amplitude_sd, f0, tremor_amplitude, twitch, twitch_b, twitch_gain,
):  # pragma: no cover - compiled
    """Body.push for row r: the force ``meant`` (n_task,) → the force pushed with, into ``out``.

    ``meant`` is limited in place. The row's standard normals are ``block[r, ptr[r]]`` (the caller
    keeps the block filled); ``ptr[r]`` moves on by one.
    """
    k = meant.shape[0]
    _limit_row(meant, linear, vcap_force[r], vcap_torque[r])
    s = 0.0
    for j in range(k):
        if linear[j]:
            s += meant[j] ** 2
    load = math.sqrt(s) / max_voluntary_force[r]
    delivered = _fatigue_row(pools, r, load, gain[r], fatigue_rate[r], recovery_rate[r],
                             rest_recovery[r], rest_load, dt)
    scale = delivered if fatigue_on[r] else 1.0
    z = block[r, ptr[r]]
    ptr[r] += 1
    # the muscles (motor_step), then the tremor on the linear axes
    pushed = np.empty(k)
    for j in range(k):
        command = meant[j] * scale
        noise = z[j] if noise_on[r] else 0.0
        b = twitch_b[r, 0]
        twitch[0, r, j] = twitch[0, r, j] + b * (noise - twitch[0, r, j])
        twitch[1, r, j] = twitch[1, r, j] + b * (twitch[0, r, j] - twitch[1, r, j])
        state[r, j] = state[r, j] + alpha[r, 0] * (command - state[r, j])
        pushed[j] = state[r, j] + (floor[r, j] + slope[r, 0] * abs(state[r, j])) * (
            twitch_gain[r, 0] * twitch[1, r, j])
    sd_f = bandwidth[r] * math.sqrt(1.0 - rf * rf)
    sd_a = amplitude_sd * math.sqrt(1.0 - ra * ra)
    two_pi = 2.0 * np.pi
    dl = 0
    for j in range(k):
        if linear[j]:
            dl += 1
    i = 0
    for j in range(k):
        if not linear[j]:
            out[j] = pushed[j] + 0.0
            continue
        dfreq[r, i] = rf * dfreq[r, i] + sd_f * z[k + i]
        amod[r, i] = ra * amod[r, i] + sd_a * z[k + dl + i]
        freq = _max(f0[r] + dfreq[r, i], 0.25 * f0[r])
        phase[r, i] = (phase[r, i] + two_pi * freq * dt) % two_pi
        ratio = freq / f0[r]
        amp = tremor_amplitude[r] * ratio ** 2 * _max(1.0 + amod[r, i], 0.0)
        out[j] = pushed[j] + amp * math.sin(phase[r, i])
        i += 1
    _limit_row(out, linear, max_force[r], max_torque[r])


@njit(cache=True, nogil=True)
def _grip_row(r, felt_force, felt, osc, grip, w, back, reflex_lag, felt_coef, adapt_coef, linear,
              threshold, pause_ratio, relaxed_share, cocontraction_gain, share, cocontraction_on,
              relax_on, slow_down_on, dt, max_pause, refractory):  # pragma: no cover - compiled
    """ScriptedOperator._grip_reference for row r.

    Returns (grip factor, voluntary factor, intrinsic damping factor).
    """
    S = osc.shape[1] - 1
    n_task = felt.shape[2]
    a_hp, a_lp, a_ms = felt_coef[0], felt_coef[1], felt_coef[2]
    ms = 0.0
    for j in range(n_task):
        f = felt_force[r, j] - felt[r, 3, j]
        felt[r, 1, j] = a_hp * (felt[r, 1, j] + f - felt[r, 0, j])
        felt[r, 0, j] = f
        felt[r, 2, j] = felt[r, 2, j] + a_lp * (felt[r, 1, j] - felt[r, 2, j])
        if linear[j]:
            ms += felt[r, 2, j] ** 2
    osc[r, 0] = osc[r, 0] + a_ms * (ms - osc[r, 0])
    osc[r, 1 + w] = math.sqrt(osc[r, 0])
    thr = threshold[r]
    quick = osc[r, 1 + (w - reflex_lag[r]) % S]
    slow = osc[r, 1 + back]
    up, down = adapt_coef[0, r], adapt_coef[1, r]
    for col in range(2):
        felt_now = quick if col == 0 else slow
        on = cocontraction_on[r] if col == 0 else (relax_on[r] or slow_down_on[r])
        excess = felt_now / thr - 1.0
        if excess > 0.0:
            learnt = _min(grip[r, col] + up * excess, 1.0)
        else:
            learnt = grip[r, col] - down * grip[r, col]
        grip[r, col] = learnt if on else 0.0
    was = grip[r, PAUSED] > 0.0
    held = grip[r, HELD] + dt if was else grip[r, HELD]
    end_time = was and held >= max_pause
    end_calm = was and slow < thr and not end_time
    start = (not was) and held >= 0.0 and slow > pause_ratio[r] * thr
    if was:
        paused = 0.0 if (end_time or end_calm) else 1.0
    else:
        paused = 1.0 if start else 0.0
    if end_time:
        held = -refractory
    elif end_calm or start:
        held = 0.0
    elif (not was) and held < 0.0:
        held = _min(held + dt, 0.0)
    grip[r, PAUSED] = paused if slow_down_on[r] else 0.0
    grip[r, HELD] = held if slow_down_on[r] else 0.0
    relaxed = 1.0 - grip[r, RELAXATION] * (1.0 - relaxed_share[r]) if relax_on[r] else 1.0
    intrinsic = share[r] * (1.0 + cocontraction_gain[r] * grip[r, COCONTRACTION])
    return relaxed, (1.0 - share[r]) * relaxed, intrinsic


@njit(cache=True, nogil=True)
def _pace_row(r, meant, linear, grip, bearable, ease_coef, slowing, ease_off_on,
              slow_down_on):  # pragma: no cover - compiled
    """ScriptedOperator._pace_reference for row r: the plan's pace for the next step, in grip[r, PACE]."""
    s = 0.0
    for j in range(meant.shape[0]):
        if linear[j]:
            s += meant[j] ** 2
    need = math.sqrt(s)
    goal = bearable[r] / (need if need > 0.0 else 1.0) if need > bearable[r] else 1.0
    eased = grip[r, EASE] + ease_coef * (goal - grip[r, EASE])
    grip[r, EASE] = eased if ease_off_on[r] else 1.0
    slowed = 1.0 - slowing[r] * grip[r, RELAXATION] if slow_down_on[r] else 1.0
    goal = 0.0 if grip[r, PAUSED] > 0.0 else slowed * grip[r, EASE]
    grip[r, PACE] = grip[r, PACE] + ease_coef * (goal - grip[r, PACE])


@njit(cache=True, nogil=True)
def hand_body_rows(
    x, v, a, corners, k, d, intention_on, ref_pose, ref_vel, w, back, int_pose_ring,
    int_vel_ring, pacing, seen_pose, seen_vel, stiffness, damping, adm_mass, adm_damping,
    last_intended, step, wrench_scale, action, last,
    # the grip
    ee, vel, felt_force, felt, osc, grip, clock, reflex_lag, felt_coef, adapt_coef, bearable,
    threshold, pause_ratio, relaxed_share, cocontraction_gain, share, slowing, cocontraction_on,
    relax_on, slow_down_on, ease_off_on, grip_dt, max_pause, refractory,
    # the body (push_row's arguments after ``out``)
    linear, vcap_force, vcap_torque, max_force, max_torque, max_voluntary_force, pools, gain,
    fatigue_rate, recovery_rate, rest_recovery, rest_load, fatigue_on, dt, block, ptr, noise_on,
    state, alpha, floor, slope, dfreq, amod, phase, rf, ra, bandwidth, amplitude_sd, f0,
    tremor_amplitude, twitch, twitch_b, twitch_gain,
):  # pragma: no cover - compiled
    """Steps 2 (the target) to 7 of ScriptedOperator.act for every row, into ``action`` (N, n_task).

    The target is the corner's orientation with the intended position x, v, a; rows whose
    intention is off follow the reference (``ref_pose``/``ref_vel``, filled by the caller for
    those rows). The hand's feedback (with pacing, on what it intended when it saw) and
    feed-forward give the meant force; :func:`push_row` the force pushed with (into ``last``).
    """
    N, n_task = action.shape
    L = last_intended.shape[1]
    target = np.empty(L)
    tvel = np.empty(n_task)
    tacc = np.empty(n_task)
    err = np.empty(n_task)
    meant = np.empty(n_task)
    out = np.empty(n_task)
    err_now = np.empty(n_task)
    planar = L == 3
    for r in range(N):
        rate = grip[r, PACE]
        if intention_on[r]:
            target[:] = corners[r, k[r]]
            tvel[:] = 0.0
            tacc[:] = 0.0
            for j in range(d):
                target[j] = x[r, j]
                tvel[j] = rate * v[r, j]
                tacc[j] = rate * rate * a[r, j]
        else:
            target[:] = ref_pose[r]
            tvel[:] = ref_vel[r]
            tacc[:] = 0.0
        wr, b = w[r], back[r]
        int_pose_ring[r, wr] = target
        int_vel_ring[r, wr] = tvel
        cmp_pose = int_pose_ring[r, b] if pacing[r] else target
        cmp_vel = int_vel_ring[r, b] if pacing[r] else tvel
        if planar:
            planar_error(cmp_pose, seen_pose[r], err)
            planar_error(target, ee[r], err_now)
        else:
            spatial_error(cmp_pose, seen_pose[r], err)
            spatial_error(target, ee[r], err_now)
        relaxed, voluntary, intrinsic = _grip_row(
            r, felt_force, felt, osc, grip, wr, b, reflex_lag, felt_coef, adapt_coef, linear,
            threshold, pause_ratio, relaxed_share, cocontraction_gain, share, cocontraction_on,
            relax_on, slow_down_on, grip_dt, max_pause, refractory)
        held = share[r] * relaxed
        for j in range(n_task):
            f = (voluntary * stiffness[r, j]) * err[j] + (voluntary * damping[r, j]) * (
                cmp_vel[j] - seen_vel[r, j])
            f = f + ((held * stiffness[r, j]) * err_now[j]
                     + (intrinsic * damping[r, j]) * (tvel[j] - vel[r, j]))
            ff = adm_mass[r, j] * tacc[j] + adm_damping[r, j] * tvel[j] if pacing[r] else 0.0
            felt[r, 3, j] = ff
            meant[j] = f + ff
        _pace_row(r, meant, linear, grip, bearable, adapt_coef[2, r], slowing, ease_off_on,
                  slow_down_on)
        push_row(r, meant, out, linear, vcap_force, vcap_torque, max_force, max_torque,
                 max_voluntary_force, pools, gain, fatigue_rate, recovery_rate, rest_recovery,
                 rest_load, fatigue_on, dt, block, ptr, noise_on, state, alpha, floor, slope,
                 dfreq, amod, phase, rf, ra, bandwidth, amplitude_sd, f0, tremor_amplitude,
                 twitch, twitch_b, twitch_gain)
        last[r] = out
        last_intended[r] = target
        step[r] += 1
        clock[r] += grip[r, PACE]
        for j in range(n_task):
            action[r, j] = np.float32(_min(_max(out[j] / wrench_scale[r, j], -1.0), 1.0))


@njit(cache=True, nogil=True)
def push_rows(
    meant, out, linear, vcap_force, vcap_torque, max_force, max_torque, max_voluntary_force, pools,
    gain, fatigue_rate, recovery_rate, rest_recovery, rest_load, fatigue_on, dt, block, ptr,
    noise_on, state, alpha, floor, slope, dfreq, amod, phase, rf, ra, bandwidth, amplitude_sd, f0,
    tremor_amplitude, twitch, twitch_b, twitch_gain,
):  # pragma: no cover - compiled
    """Body.push for every row: ``meant`` (N, n_task, limited in place) → ``out`` (N, n_task)."""
    for r in range(meant.shape[0]):
        push_row(r, meant[r], out[r], linear, vcap_force, vcap_torque, max_force, max_torque,
                 max_voluntary_force, pools, gain, fatigue_rate, recovery_rate, rest_recovery,
                 rest_load, fatigue_on, dt, block, ptr, noise_on, state, alpha, floor, slope,
                 dfreq, amod, phase, rf, ra, bandwidth, amplitude_sd, f0, tremor_amplitude,
                 twitch, twitch_b, twitch_gain)


#: The activations :func:`dense_rows` applies after a layer's affine map.
IDENTITY, TANH, RELU = 0, 1, 2


@njit(cache=True)
def dense_rows(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, activation: int,
               out: np.ndarray) -> None:
    """One dense layer of a policy, row by row: ``out[n] = act(weight @ x[n] + bias)`` in float64.

    Each output is the bias plus the products summed in input order, one row at a time, so a row
    gets the same bits whatever the batch around it (a BLAS matrix product blocks its sums by
    the batch's shape). Strict IEEE arithmetic (no fastmath) keeps that order.
    """
    for n in range(x.shape[0]):
        for i in range(weight.shape[0]):
            acc = bias[i]
            for j in range(weight.shape[1]):
                acc += weight[i, j] * x[n, j]
            if activation == TANH:
                acc = math.tanh(acc)
            elif activation == RELU:
                acc = acc if acc > 0.0 else 0.0
            out[n, i] = acc
