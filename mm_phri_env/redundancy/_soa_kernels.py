"""The PG solve across a batch, structure of arrays: every quantity is a row over the samples.

:func:`solve_batch_soa` computes what :func:`mm_phri_env.redundancy._kernels.solve_batch` computes,
operation for operation in the same order, but a chunk of ``CHUNK`` samples at a time with the
sample index innermost, so that the compiler vectorises across samples (SIMD lanes hold samples)
rather than within one small matrix. The per-sample kernel's branches become per-lane selects:
the Jacobi rotation of the manipulability rows (closed form, two rows), the Householder signs and
the speed scaling. Samples whose QR is rank deficient (the per-sample kernel then takes the SVD)
are flagged and solved again by the per-sample kernel, so the result is the same.

It needs a robot whose manipulability has two rows and whose arm joints are all revolute (the
planar 2P3R); :func:`supports` says whether a robot qualifies.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mm_phri_env.redundancy._kernels import (
    _EPS,
    O_LIMIT,
    O_PG,
    O_SECONDARY,
    P_DYN,
    P_EPS,
    P_FIXED_GAMMA,
    P_GMIN,
    P_K0,
    P_LOG_BETA,
    P_MA,
    P_RCOND,
    P_TAU,
    QR_RANK_TOL,
    SECONDARY_DYNAMIC,
    SECONDARY_NONE,
    scan_inputs,
    solve_batch,
)

#: Samples per chunk: the working set of one chunk stays in the L1/L2 cache.
CHUNK = 64


def supports(n_platform: int, prismatic: np.ndarray, m_rows: np.ndarray) -> bool:
    """Whether the structure-of-arrays kernel applies: two manipulability rows, a revolute arm."""
    return int(m_rows.shape[0]) == 2 and not bool(np.any(prismatic[n_platform:]))


@njit(cache=True, nogil=True, inline="always")
def _qr_solve_soa(A, rhs, M, rdiag, vnorm, x, fail, B):  # pragma: no cover - compiled
    """Minimum-norm A x = rhs per lane, by Householder QR of Aᵀ (see _qr_min_norm_solve).

    A (t, c, B), rhs (t, B), x (c, B); lanes whose A is (close to) rank deficient get ``fail``.
    """
    t = A.shape[0]
    c = A.shape[1]
    for i in range(t):
        for k in range(c):
            for b in range(B):
                M[i, k, b] = A[i, k, b]
    rmax = np.zeros(B)
    nrm = np.empty(B)
    d = np.empty(B)
    for j in range(t):
        for b in range(B):
            nrm[b] = 0.0
        for k in range(j, c):
            for b in range(B):
                nrm[b] += M[j, k, b] * M[j, k, b]
        for b in range(B):
            nb = np.sqrt(nrm[b])
            mjj = M[j, j, b]
            if nb == 0.0:
                fail[b] = True
            alpha = -nb if mjj >= 0.0 else nb
            two_over_vv = 1.0 / (nb * (nb + abs(mjj)))
            M[j, j, b] = mjj - alpha
            rdiag[j, b] = alpha
            vnorm[j, b] = two_over_vv
            aa = abs(alpha)
            if aa > rmax[b]:
                rmax[b] = aa
        for col in range(j + 1, t):
            for b in range(B):
                d[b] = 0.0
            for k in range(j, c):
                for b in range(B):
                    d[b] += M[j, k, b] * M[col, k, b]
            for b in range(B):
                d[b] = d[b] * vnorm[j, b]
            for k in range(j, c):
                for b in range(B):
                    M[col, k, b] -= d[b] * M[j, k, b]
    for j in range(t):
        for b in range(B):
            if abs(rdiag[j, b]) <= QR_RANK_TOL * rmax[b]:
                fail[b] = True
    for i in range(t):
        for b in range(B):
            d[b] = rhs[i, b]
        for p in range(i):
            for b in range(B):
                d[b] -= M[i, p, b] * x[p, b]
        for b in range(B):
            x[i, b] = d[b] / rdiag[i, b]
    for k in range(t, c):
        for b in range(B):
            x[k, b] = 0.0
    for j in range(t - 1, -1, -1):
        for b in range(B):
            d[b] = 0.0
        for k in range(j, c):
            for b in range(B):
                d[b] += M[j, k, b] * x[k, b]
        for b in range(B):
            d[b] = d[b] * vnorm[j, b]
        for k in range(j, c):
            for b in range(B):
                x[k, b] -= d[b] * M[j, k, b]


@njit(cache=True, nogil=True)
def solve_batch_soa(
    dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, X, params, opts, qdot_max, out
):  # pragma: no cover - compiled
    """Like :func:`~mm_phri_env.redundancy._kernels.solve_batch` (same arguments, same returns)."""
    N = Q.shape[0]
    bad = scan_inputs(Q, X)
    if bad != -1:
        return bad
    n = dh.shape[0]
    t = task_rows.shape[0]
    na = n - n_p
    C = CHUNK
    pg = opts[O_PG] != 0
    sec_mode = opts[O_SECONDARY] if pg else SECONDARY_NONE
    want_grad = sec_mode != SECONDARY_NONE and params[P_K0] != 0.0
    rcond = params[P_RCOND]
    limit = opts[O_LIMIT] != 0
    R = np.empty((9, C))
    P = np.empty((3, C))
    ax = np.empty((n, 3, C))
    org = np.empty((n, 3, C))
    J = np.empty((6, n, C))
    G = np.empty((na, 6, C))
    grad = np.empty((n, C))
    A2 = np.empty((2, na, C))
    V = np.empty((4, C))
    sig = np.empty((2, C))
    m = np.empty(C)
    gamma = np.empty(C)
    Aw = np.empty((t, n, C))
    M = np.empty((t, n, C))
    rd = np.empty((t, C))
    vn = np.empty((t, C))
    y = np.empty((n, C))
    rhs = np.empty((t, C))
    winv = np.empty((n, C))
    fail = np.zeros(C, dtype=np.bool_)
    o = np.empty((3 * n + 3, C))
    ct = np.empty(C)
    st = np.empty(C)
    dd = np.empty(C)
    redo = np.zeros(N, dtype=np.bool_)
    for s0 in range(0, N, C):
        B = min(C, N - s0)
        # -- forward kinematics (frames_into), the running transform in rows R (9) and P (3)
        for k in range(9):
            for b in range(B):
                R[k, b] = base[k // 3, k % 3]
        for k in range(3):
            for b in range(B):
                P[k, b] = base[k, 3]
        for i in range(n):
            for k in range(3):
                for b in range(B):
                    ax[i, k, b] = R[3 * k + 2, b]
                    org[i, k, b] = P[k, b]
            if prismatic[i]:
                for b in range(B):
                    ct[b] = dh[i, 4]
                    st[b] = dh[i, 5]
                    dd[b] = dh[i, 1] + Q[s0 + b, i]
            else:
                for b in range(B):
                    theta = dh[i, 0] + Q[s0 + b, i]
                    ct[b] = np.cos(theta)
                    st[b] = np.sin(theta)
                    dd[b] = dh[i, 1]
            a = dh[i, 2]
            ca = dh[i, 6]
            sa = dh[i, 7]
            for b in range(B):
                c_, s_, d_ = ct[b], st[b], dd[b]
                for row in range(3):
                    r0 = R[3 * row, b]
                    r1 = R[3 * row + 1, b]
                    r2 = R[3 * row + 2, b]
                    P[row, b] += r0 * a * c_ + r1 * a * s_ + r2 * d_
                    R[3 * row, b] = r0 * c_ + r1 * s_
                    R[3 * row + 1, b] = -r0 * s_ * ca + r1 * c_ * ca + r2 * sa
                    R[3 * row + 2, b] = r0 * s_ * sa - r1 * c_ * sa + r2 * ca
        # end-effector point (T[:3, 3] = R tool[:3, 3] + P), then the Jacobian (jacobian_into)
        for row in range(3):
            for b in range(B):
                P[row, b] = (R[3 * row, b] * tool[0, 3] + R[3 * row + 1, b] * tool[1, 3]
                             + R[3 * row + 2, b] * tool[2, 3] + P[row, b])
        for i in range(n):
            if prismatic[i]:
                for b in range(B):
                    J[0, i, b] = ax[i, 0, b]
                    J[1, i, b] = ax[i, 1, b]
                    J[2, i, b] = ax[i, 2, b]
                    J[3, i, b] = 0.0
                    J[4, i, b] = 0.0
                    J[5, i, b] = 0.0
            else:
                for b in range(B):
                    zx, zy, zz = ax[i, 0, b], ax[i, 1, b], ax[i, 2, b]
                    rx = P[0, b] - org[i, 0, b]
                    ry = P[1, b] - org[i, 1, b]
                    rz = P[2, b] - org[i, 2, b]
                    J[0, i, b] = zy * rz - zz * ry
                    J[1, i, b] = zz * rx - zx * rz
                    J[2, i, b] = zx * ry - zy * rx
                    J[3, i, b] = zx
                    J[4, i, b] = zy
                    J[5, i, b] = zz
        # -- manipulability of the two arm rows: one closed-form Jacobi rotation per lane
        for a_ in range(2):
            for k in range(na):
                for b in range(B):
                    A2[a_, k, b] = J[m_rows[a_], n_p + k, b]
        for b in range(B):
            aa = 0.0
            bb = 0.0
            g = 0.0
            for k in range(na):
                qi = A2[0, k, b]
                qj = A2[1, k, b]
                aa += qi * qi
                bb += qj * qj
                g += qi * qj
            rot = not (g == 0.0 or abs(g) <= _EPS * np.sqrt(aa * bb))
            # the rotation of jacobi_rows, or none (cs = 1, sn = 0 leaves the rows as they are)
            gs = g if rot else 1.0
            zeta = (bb - aa) / (2.0 * gs)
            root = np.sqrt(1.0 + zeta * zeta)
            tt = 1.0 / (zeta + root) if zeta >= 0.0 else -1.0 / (-zeta + root)
            cr = 1.0 / np.sqrt(1.0 + tt * tt)
            cs = cr if rot else 1.0
            sn = cr * tt if rot else 0.0
            V[0, b] = cs
            V[1, b] = sn
            V[2, b] = cs * 0.0 - sn * 1.0
            V[3, b] = cs
            ct[b] = cs
            st[b] = sn
            fail[b] = rot
        for k in range(na):
            for b in range(B):
                if fail[b]:
                    qi = A2[0, k, b]
                    qj = A2[1, k, b]
                    A2[0, k, b] = ct[b] * qi - st[b] * qj
                    A2[1, k, b] = st[b] * qi + ct[b] * qj
        for b in range(B):
            sig[0, b] = 0.0
            sig[1, b] = 0.0
        for k in range(na):
            for b in range(B):
                sig[0, b] += A2[0, k, b] * A2[0, k, b]
                sig[1, b] += A2[1, k, b] * A2[1, k, b]
        for b in range(B):
            sig[0, b] = np.sqrt(sig[0, b])
            sig[1, b] = np.sqrt(sig[1, b])
            m[b] = (1.0 * sig[0, b]) * sig[1, b]
        if want_grad:
            for k in range(na):
                for c in range(6):
                    for b in range(B):
                        G[k, c, b] = 0.0
            for k in range(n):
                for b in range(B):
                    grad[k, b] = 0.0
            for j in range(2):
                # per lane: the weight c_j / σ_j of singular pair j, or 0 where it is dropped
                for b in range(B):
                    sj = sig[j, b]
                    smax = sig[0, b] if sig[0, b] > sig[1, b] else sig[1, b]
                    keep = not (sj <= rcond * smax or sj == 0.0)
                    scale = (1.0 * sig[1 - j, b]) / (sj if keep else 1.0)
                    dd[b] = scale if (keep and scale != 0.0) else 0.0
                    fail[b] = keep and scale != 0.0
                for a_ in range(2):
                    row = m_rows[a_]
                    for k in range(na):
                        for b in range(B):
                            if fail[b]:
                                G[k, row, b] += (dd[b] * V[2 * a_ + j, b]) * A2[j, k, b]
            cx = np.empty(C)
            cy = np.empty(C)
            cz = np.empty(C)
            for k in range(na):
                i = n_p + k
                for b in range(B):
                    gvx, gvy, gvz = G[k, 0, b], G[k, 1, b], G[k, 2, b]
                    gwx, gwy, gwz = G[k, 3, b], G[k, 4, b], G[k, 5, b]
                    jvx, jvy, jvz = J[0, i, b], J[1, i, b], J[2, i, b]
                    jwx, jwy, jwz = J[3, i, b], J[4, i, b], J[5, i, b]
                    cx[b] = jvy * gvz - jvz * gvy + jwy * gwz - jwz * gwy
                    cy[b] = jvz * gvx - jvx * gvz + jwz * gwx - jwx * gwz
                    cz[b] = jvx * gvy - jvy * gvx + jwx * gwy - jwy * gwx
                for kk in range(i + 1):
                    if not prismatic[kk]:
                        for b in range(B):
                            grad[kk, b] += ax[kk, 0, b] * cx[b] + ax[kk, 1, b] * cy[b] + ax[kk, 2, b] * cz[b]
                for b in range(B):
                    zx, zy, zz = ax[i, 0, b], ax[i, 1, b], ax[i, 2, b]
                    gvx, gvy, gvz = G[k, 0, b], G[k, 1, b], G[k, 2, b]
                    cx[b] = gvy * zz - gvz * zy
                    cy[b] = gvz * zx - gvx * zz
                    cz[b] = gvx * zy - gvy * zx
                for kk in range(i + 1, n):
                    for b in range(B):
                        grad[kk, b] += J[0, kk, b] * cx[b] + J[1, kk, b] * cy[b] + J[2, kk, b] * cz[b]
        # -- activation (eq. 7) and the primary weights (eqs. 5, 6)
        for b in range(B):
            if pg:
                expo = (m[b] - params[P_MA]) / params[P_TAU]
                gm = np.exp(expo * params[P_LOG_BETA])
                if gm < params[P_GMIN]:
                    gm = params[P_GMIN]
                elif gm > 1.0 - params[P_GMIN]:
                    gm = 1.0 - params[P_GMIN]
            else:
                gm = params[P_FIXED_GAMMA]
            gamma[b] = gm
        for b in range(B):
            wp = 1.0 / np.sqrt(1.0 - gamma[b])
            wa = 1.0 / np.sqrt(gamma[b])
            for k in range(n):
                winv[k, b] = wp if k < n_p else wa
        for i in range(t):
            for k in range(n):
                for b in range(B):
                    Aw[i, k, b] = J[task_rows[i], k, b] * winv[k, b]
        for i in range(t):
            for b in range(B):
                rhs[i, b] = X[s0 + b, i]
        for b in range(B):
            fail[b] = False
        _qr_solve_soa(Aw, rhs, M, rd, vn, y, fail, B)
        for k in range(n):
            for b in range(B):
                o[n + k, b] = winv[k, b] * y[k, b]
                o[2 * n + k, b] = 0.0
        # -- secondary task (eq. 3)
        if want_grad:
            k0 = params[P_K0]
            ea = 1.0 / np.sqrt(params[P_EPS])
            for b in range(B):
                plain = sec_mode == SECONDARY_DYNAMIC and gamma[b] < params[P_DYN]
                for k in range(n):
                    winv[k, b] = 1.0 if (plain or k < n_p) else ea
            for i in range(t):
                for b in range(B):
                    rhs[i, b] = 0.0
                for k in range(n):
                    for b in range(B):
                        jk = J[task_rows[i], k, b]
                        rhs[i, b] += jk * k0 * grad[k, b]
                        Aw[i, k, b] = jk * winv[k, b]
            _qr_solve_soa(Aw, rhs, M, rd, vn, y, fail, B)
            for k in range(n):
                for b in range(B):
                    o[2 * n + k, b] = k0 * grad[k, b] - winv[k, b] * y[k, b]
        # -- joint-speed scaling, then out (N, 3n + 3) row by row
        for b in range(B):
            scale = 1.0
            for k in range(n):
                v = o[n + k, b] + o[2 * n + k, b]
                o[k, b] = v
                if limit:
                    av = abs(v)
                    if av * scale > qdot_max[k]:
                        scale = qdot_max[k] / av
            if scale < 1.0:
                for k in range(3 * n):
                    o[k, b] *= scale
            o[3 * n, b] = m[b]
            o[3 * n + 1, b] = gamma[b]
            o[3 * n + 2, b] = scale
            redo[s0 + b] = fail[b]
        for k in range(3 * n + 3):
            for b in range(B):
                out[s0 + b, k] = o[k, b]
    # lanes whose QR was rank deficient: the per-sample kernel (its SVD path) solves them again
    bad = np.flatnonzero(redo)
    if bad.size:
        Qb = np.ascontiguousarray(Q[bad])
        Xb = np.ascontiguousarray(X[bad])
        ob = np.empty((bad.size, 3 * n + 3))
        solve_batch(dh, prismatic, base, tool, n_p, task_rows, m_rows, Qb, Xb, params, opts,
                    qdot_max, ob)
        for r in range(bad.size):
            for k in range(3 * n + 3):
                out[bad[r], k] = ob[r, k]
    return -1
