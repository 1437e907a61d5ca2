"""Compiled per-sample kernels of the redundancy layer.

Everything a PG solve needs for one configuration runs here in one call: forward kinematics, the
Jacobian, the arm's manipulability and its gradient (eq. 4, contracted with the Hessian's
rigid-motion structure without forming it), the activation (eq. 7),
the weights (eq. 6) and the two weighted pseudoinverse solves (eq. 5), then eq. 3 and the optional
uniform speed scaling. The public, validated API is in the sibling modules.

Pseudoinverses come from a one-sided (Hestenes) Jacobi SVD, which is accurate to the matrix's own
condition number (forming J Jᵀ would square it) and handles rank deficiency by dropping singular
values below ``rcond · σ_max``. Only matrix-vector products with the pseudoinverse are formed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mm_phri_env.kinematics._kernels import frames_into, jacobian_into

MAX_SWEEPS = 40
# QR is used when every |R_jj| exceeds this fraction of the largest; otherwise the SVD.
QR_RANK_TOL = 1e-8
_EPS = np.finfo(np.float64).eps

# Layout of the float parameter vector passed to solve_batch.
#: Task velocities above this would overflow the solve's intermediates (see solve_scaled_batch).
HUGE_XDOT = 1e150

P_BETA, P_TAU, P_MA, P_GMIN, P_EPS, P_K0, P_DYN, P_RCOND, P_FIXED_GAMMA, P_LOG_BETA = range(10)
N_PARAMS = 10
# Layout of the integer option vector.
O_PG, O_SECONDARY, O_LIMIT = range(3)
SECONDARY_NONE, SECONDARY_SIMPLE, SECONDARY_DYNAMIC = 0, 1, 2


@njit(cache=True, nogil=True, inline="always")
def jacobi_rows(Q, V, sig):  # pragma: no cover - compiled
    """Orthogonalise the rows of ``Q`` (r, c) in place by plane rotations.

    On return ``A = V @ Q`` for the input A, the rows of ``Q`` are mutually orthogonal with norms
    ``sig`` (r,) so that ``A = V diag(sig) W`` with ``W[j] = Q[j] / sig[j]``; ``V`` is (r, r)
    orthogonal.
    """
    r, c = Q.shape
    for i in range(r):
        for j in range(r):
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(MAX_SWEEPS):
        rotated = False
        for i in range(r - 1):
            for j in range(i + 1, r):
                a = 0.0
                b = 0.0
                g = 0.0
                for k in range(c):
                    qi = Q[i, k]
                    qj = Q[j, k]
                    a += qi * qi
                    b += qj * qj
                    g += qi * qj
                if g == 0.0 or abs(g) <= _EPS * np.sqrt(a * b):
                    continue
                rotated = True
                zeta = (b - a) / (2.0 * g)
                if zeta >= 0.0:
                    t = 1.0 / (zeta + np.sqrt(1.0 + zeta * zeta))
                else:
                    t = -1.0 / (-zeta + np.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / np.sqrt(1.0 + t * t)
                sn = cs * t
                for k in range(c):
                    qi = Q[i, k]
                    qj = Q[j, k]
                    Q[i, k] = cs * qi - sn * qj
                    Q[j, k] = sn * qi + cs * qj
                for k in range(r):
                    vi = V[k, i]
                    vj = V[k, j]
                    V[k, i] = cs * vi - sn * vj
                    V[k, j] = sn * vi + cs * vj
        # two rows are orthogonal after one exact rotation: skip the confirming sweep
        if not rotated or r == 2:
            break
    for i in range(r):
        s = 0.0
        for k in range(c):
            s += Q[i, k] * Q[i, k]
        sig[i] = np.sqrt(s)


@njit(cache=True, nogil=True)
def _svd_pinv_solve(A, b, rcond, Q, V, sig, x):  # pragma: no cover - compiled
    r, c = A.shape
    for i in range(r):
        for k in range(c):
            Q[i, k] = A[i, k]
    jacobi_rows(Q, V, sig)
    smax = 0.0
    for i in range(r):
        if sig[i] > smax:
            smax = sig[i]
    tol = rcond * smax
    for k in range(c):
        x[k] = 0.0
    rank = 0
    if smax == 0.0:
        return 0
    for j in range(r):
        if sig[j] <= tol:
            continue
        rank += 1
        vb = 0.0
        for i in range(r):
            vb += V[i, j] * b[i]
        coef = vb / (sig[j] * sig[j])
        for k in range(c):
            x[k] += coef * Q[j, k]
    return rank


@njit(cache=True, nogil=True, inline="always")
def _qr_min_norm_solve(A, b, M, rdiag, vnorm, x):  # pragma: no cover - compiled
    """Minimum-norm solution of A x = b (A (t, c), t <= c) by Householder QR of Aᵀ.

    ``vnorm[j]`` keeps 2 / |v_j|² of each reflector (a product is cheaper than a division).

    ``M`` (t, c) holds Aᵀ transposed, i.e. row j of ``M`` is column j of Aᵀ, so every loop runs
    along contiguous memory. Returns False (and leaves x undefined) when |R_jj| falls below
    ``QR_RANK_TOL · max|R_jj|``, i.e. A is (close to) rank deficient; the caller then falls back
    to the SVD.
    """
    t, c = A.shape
    for i in range(t):
        for k in range(c):
            M[i, k] = A[i, k]
    rmax = 0.0
    for j in range(t):
        nrm = 0.0
        for k in range(j, c):
            nrm += M[j, k] * M[j, k]
        nrm = np.sqrt(nrm)
        if nrm == 0.0:
            return False
        alpha = -nrm if M[j, j] >= 0.0 else nrm
        # v = column j below the diagonal with v_j = M_jj - alpha; |v|² = 2 nrm (nrm + |M_jj|)
        two_over_vv = 1.0 / (nrm * (nrm + abs(M[j, j])))  # 2 / |v|²
        M[j, j] -= alpha
        rdiag[j] = alpha
        vnorm[j] = two_over_vv
        if abs(alpha) > rmax:
            rmax = abs(alpha)
        for col in range(j + 1, t):
            d = 0.0
            for k in range(j, c):
                d += M[j, k] * M[col, k]
            f = d * two_over_vv
            for k in range(j, c):
                M[col, k] -= f * M[j, k]
    for j in range(t):
        if abs(rdiag[j]) <= QR_RANK_TOL * rmax:
            return False
    # Rᵀ y = b (forward substitution); R[p, i] = M[i, p] for p < i, R[i, i] = rdiag[i]
    for i in range(t):
        s = b[i]
        for p in range(i):
            s -= M[i, p] * x[p]
        x[i] = s / rdiag[i]
    for k in range(t, c):
        x[k] = 0.0
    # x = H_0 ⋯ H_{t-1} [y; 0]
    for j in range(t - 1, -1, -1):
        d = 0.0
        for k in range(j, c):
            d += M[j, k] * x[k]
        f = d * vnorm[j]
        for k in range(j, c):
            x[k] -= f * M[j, k]
    return True


@njit(cache=True, nogil=True, inline="always")
def pinv_solve(A, b, rcond, Q, V, sig, x, M, rdiag, vnorm):  # pragma: no cover - compiled
    """X = A⁺ b for A (r, c), r <= c, singular values below ``rcond · σ_max`` treated as zero.

    Full-row-rank, well-conditioned A (the common case) takes a Householder QR of Aᵀ; otherwise a
    one-sided Jacobi SVD. ``Q`` (r, c), ``V`` (r, r), ``sig`` (r,), ``M`` (r, c), ``rdiag`` (r,)
    and ``vnorm`` (r,) are work buffers.
    """
    if _qr_min_norm_solve(A, b, M, rdiag, vnorm, x):
        return A.shape[0]
    return _svd_pinv_solve(A, b, rcond, Q, V, sig, x)


@njit(cache=True, nogil=True, inline="always")
def manipulability_and_gradient(
    J, axes, prismatic, n_p, m_rows, rcond, want_grad, Q, V, sig, G, grad
):  # pragma: no cover - compiled
    """Yoshikawa's index of the arm Jacobian on ``m_rows`` and its gradient (eq. 4).

    ``m = Π σ_j`` of ``A = J[m_rows, n_p:]``. The gradient is ``m · trace(∂A/∂q_k · A⁺)`` written as
    ``Σ_j (Π_{l≠j} σ_l) v_jᵀ (∂A/∂q_k) w_j`` over the singular values above ``rcond · σ_max``, which
    avoids dividing by m; at an exact singularity it is 0 (m is not differentiable there).
    Returns m; fills ``grad`` (n,) when ``want_grad``.
    """
    r = m_rows.shape[0]
    n = J.shape[1]
    na = n - n_p
    for i in range(r):
        for k in range(na):
            Q[i, k] = J[m_rows[i], n_p + k]
    jacobi_rows(Q, V, sig)
    m = 1.0
    smax = 0.0
    for j in range(r):
        m *= sig[j]
        if sig[j] > smax:
            smax = sig[j]
    if not want_grad:
        return m
    for k in range(n):
        grad[k] = 0.0
    # G (na, 6) = Σ_j (Π_{l≠j} σ_l) w_j ṽ_jᵀ = m·A⁺ scattered onto the six Jacobian rows, so that
    # ∂m/∂q_k = Σ_i ⟨∂J_i/∂q_k, G_i⟩ over the arm columns i (eq. 4). With the rigid-motion form of
    # ∂J_i/∂q_k (see hessian_into) this needs no Hessian:
    #   revolute k ≤ i:  ⟨[z_k × Jv_i; z_k × Jω_i], G_i⟩ = z_k · (Jv_i × Gv_i + Jω_i × Gω_i)
    #   revolute i < k:  ⟨[z_i × Jv_k; 0], G_i⟩         = Jv_k · (Gv_i × z_i)
    tol = rcond * smax
    for b in range(na):
        for c in range(6):
            G[b, c] = 0.0
    for j in range(r):
        if sig[j] <= tol or sig[j] == 0.0:
            continue
        cj = 1.0
        for p in range(r):
            if p != j:
                cj *= sig[p]
        # c_j · w_j = (c_j / σ_j) · Q[j] (no separate normalisation of w_j)
        scale = cj / sig[j]
        if scale == 0.0:
            continue
        for a in range(r):
            f = scale * V[a, j]
            row = m_rows[a]
            for b in range(na):
                G[b, row] += f * Q[j, b]
    for b in range(na):
        i = n_p + b
        if prismatic[i]:
            continue  # the arm's own prismatic joints (none in this package's robots)
        gvx, gvy, gvz = G[b, 0], G[b, 1], G[b, 2]
        gwx, gwy, gwz = G[b, 3], G[b, 4], G[b, 5]
        jvx, jvy, jvz = J[0, i], J[1, i], J[2, i]
        jwx, jwy, jwz = J[3, i], J[4, i], J[5, i]
        cx = jvy * gvz - jvz * gvy + jwy * gwz - jwz * gwy
        cy = jvz * gvx - jvx * gvz + jwz * gwx - jwx * gwz
        cz = jvx * gvy - jvy * gvx + jwx * gwy - jwy * gwx
        for k in range(i + 1):
            if not prismatic[k]:
                grad[k] += axes[k, 0] * cx + axes[k, 1] * cy + axes[k, 2] * cz
        zx, zy, zz = axes[i, 0], axes[i, 1], axes[i, 2]
        dx = gvy * zz - gvz * zy
        dy = gvz * zx - gvx * zz
        dz = gvx * zy - gvy * zx
        for k in range(i + 1, n):
            grad[k] += J[0, k] * dx + J[1, k] * dy + J[2, k] * dz
    return m


@njit(cache=True, nogil=True)
def _finite_row(a):  # pragma: no cover - compiled
    for k in range(a.shape[0]):
        if not np.isfinite(a[k]):
            return False
    return True


@njit(cache=True, nogil=True)
def scan_inputs(Q, X):  # pragma: no cover - compiled
    """-1 if every q and ẋ is finite with |ẋ| <= HUGE_XDOT; else the first non-finite sample, or -2."""
    huge = False
    for s in range(Q.shape[0]):
        if not (_finite_row(Q[s]) and _finite_row(X[s])):
            return s
        for v in X[s]:
            if abs(v) > HUGE_XDOT:
                huge = True
    return -2 if huge else -1


@njit(cache=True, nogil=True)
def solve_batch(
    dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, X, params, opts, qdot_max, out
):  # pragma: no cover - compiled
    """Solve every row of Q (N, n) with X (N, t) into out (N, 3n + 3): [qdot | primary | secondary | m, γ, s].

    Returns -1 on success, the index of the first sample whose q or ẋ holds NaN/inf, or -2 when
    some |ẋ| exceeds HUGE_XDOT (both checked before anything is computed; the caller then solves
    at a safe scale).
    """
    N = Q.shape[0]
    bad = scan_inputs(Q, X)
    if bad != -1:
        return bad
    n = dh.shape[0]
    t = task_rows.shape[0]
    r = m_rows.shape[0]
    na = n - n_p
    # work buffers, allocated once per batch and passed explicitly (a tuple of arrays would cost
    # a reference-count update per array and sample)
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    G = np.zeros((na, 6))
    Qm = np.empty((r, na))
    Vm = np.empty((r, r))
    sm = np.empty(r)
    grad = np.zeros(n)
    Aw = np.empty((t, n))
    Qw = np.empty((t, n))
    Vw = np.empty((t, t))
    sw = np.empty(t)
    y = np.empty(n)
    b = np.empty(t)
    winv = np.empty(n)
    M = np.empty((t, n))
    rd = np.empty(t)
    vn = np.empty(t)
    for smp in range(N):
        # one solve, written inline: a call passing ~30 work arrays costs more than the solve itself
        q = Q[smp]
        xdot = X[smp]
        o = out[smp]
        frames_into(dh, prismatic, base, tool, q, axes, origins, T)
        jacobian_into(prismatic, axes, origins, T, J)
        pg = opts[O_PG] != 0
        sec_mode = opts[O_SECONDARY] if pg else SECONDARY_NONE
        want_grad = sec_mode != SECONDARY_NONE and params[P_K0] != 0.0
        rcond = params[P_RCOND]
        m = manipulability_and_gradient(
            J, axes, prismatic, n_p, m_rows, rcond, want_grad, Qm, Vm, sm, G, grad
        )
        # Activation (eq. 7), clamped so that W stays positive definite.
        if pg:
            gmin = params[P_GMIN]
            expo = (m - params[P_MA]) / params[P_TAU]
            gamma = np.exp(expo * params[P_LOG_BETA])  # β^expo, with ln β computed once
            if gamma < gmin:
                gamma = gmin
            elif gamma > 1.0 - gmin:
                gamma = 1.0 - gmin
        else:
            gamma = params[P_FIXED_GAMMA]
        # Primary task: W = diag((1 - γ) I_np, γ I_nm); x = W^-1/2 (J W^-1/2)^+ xdot  (eqs. 5, 6)
        wp = 1.0 / np.sqrt(1.0 - gamma)
        wa = 1.0 / np.sqrt(gamma)
        for k in range(n):
            winv[k] = wp if k < n_p else wa
        for i in range(t):
            for k in range(n):
                Aw[i, k] = J[task_rows[i], k] * winv[k]
        pinv_solve(Aw, xdot, rcond, Qw, Vw, sw, y, M, rd, vn)
        for k in range(n):
            o[n + k] = winv[k] * y[k]
            o[2 * n + k] = 0.0
        # Secondary task: (I - J_wm^+ J) k0 ∇m, with an oblique projector from W_m  (eq. 3)
        if want_grad:
            k0 = params[P_K0]
            if sec_mode == SECONDARY_DYNAMIC and gamma < params[P_DYN]:
                for k in range(n):
                    winv[k] = 1.0  # W_m = γ I: a multiple of I, i.e. the plain pseudoinverse
            else:
                ea = 1.0 / np.sqrt(params[P_EPS])
                for k in range(n):
                    winv[k] = 1.0 if k < n_p else ea
            for i in range(t):
                acc = 0.0
                for k in range(n):
                    acc += J[task_rows[i], k] * k0 * grad[k]
                    Aw[i, k] = J[task_rows[i], k] * winv[k]
                b[i] = acc
            pinv_solve(Aw, b, rcond, Qw, Vw, sw, y, M, rd, vn)
            for k in range(n):
                o[2 * n + k] = k0 * grad[k] - winv[k] * y[k]
        scale = 1.0
        for k in range(n):
            v = o[n + k] + o[2 * n + k]
            o[k] = v
            if opts[O_LIMIT] != 0:
                av = abs(v)
                if av * scale > qdot_max[k]:
                    scale = qdot_max[k] / av
        if scale < 1.0:
            for k in range(3 * n):
                o[k] *= scale
        o[3 * n] = m
        o[3 * n + 1] = gamma
        o[3 * n + 2] = scale
    return -1

#: What solve_scaled_batch returns when a joint velocity does not fit in a float.
UNFIT = -3


@njit(cache=True, nogil=True, error_model="numpy")
def solve_scaled_batch(
    dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, X, params, opts, qdot_max, out
):  # pragma: no cover - compiled
    """Like solve_batch, for finite ẋ too large for its intermediates (|ẋ| > HUGE_XDOT).

    The primary part is linear in ẋ, so each sample is solved with ẋ / s (s its largest entry,
    at least 1) and no speed limit, and scaled back: primary = s·p, secondary unchanged. With
    speed limiting the uniform factor k is applied as k·s = min(s, min_i q̇max_i / |p_i + sec_i / s|),
    which never forms s·p, so the result is finite whenever the limited one is. Returns -1, or
    UNFIT when a result does not fit in a float (possible only without limiting).
    """
    N = X.shape[0]
    n = Q.shape[1]
    t = X.shape[1]
    Xs = np.empty_like(X)
    scale = np.empty(N)
    for s in range(N):
        top = 0.0
        for j in range(t):
            a = abs(X[s, j])
            if a > top:
                top = a
        sc = top if top > 1.0 else 1.0
        scale[s] = sc
        for j in range(t):
            Xs[s, j] = X[s, j] / sc
    plain = opts.copy()
    plain[O_LIMIT] = 0
    solve_batch(dh, prismatic, base, tool, n_p, task_rows, m_rows, Q, Xs, params, plain, qdot_max,
                out)
    limit = opts[O_LIMIT] != 0
    for s in range(N):
        sc = scale[s]
        o = out[s]
        ks = sc
        if limit:
            for i in range(n):
                r = qdot_max[i] / abs(o[n + i] + o[2 * n + i] / sc)
                if r < ks:
                    ks = r
        kr = ks / sc
        for i in range(n):
            primary = ks * o[n + i]
            secondary = kr * o[2 * n + i]
            if not (np.isfinite(primary) and np.isfinite(secondary)):
                return UNFIT
            o[n + i] = primary
            o[2 * n + i] = secondary
            o[i] = primary + secondary
        o[3 * n + 2] = kr
    return -1


@njit(cache=True, nogil=True)
def manipulability_batch(dh, prismatic, base, tool, n_p, m_rows, Q, rcond, want_grad, out_m, out_g):
    """M (N,) and, when ``want_grad``, ∂m/∂q (N, n) for every row of Q."""
    N = Q.shape[0]
    n = dh.shape[0]
    r = m_rows.shape[0]
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    Qm = np.empty((r, n - n_p))
    Vm = np.empty((r, r))
    sm = np.empty(r)
    G = np.zeros((n - n_p, 6))
    grad = np.zeros(n)
    for s in range(N):
        frames_into(dh, prismatic, base, tool, Q[s], axes, origins, T)
        jacobian_into(prismatic, axes, origins, T, J)
        out_m[s] = manipulability_and_gradient(
            J, axes, prismatic, n_p, m_rows, rcond, want_grad, Qm, Vm, sm, G, grad
        )
        if want_grad:
            for k in range(n):
                out_g[s, k] = grad[k]
