"""Compiled per-sample kernels for standard-DH chains (forward kinematics, Jacobian, Hessian).

The public, batched and validated entry points are in :mod:`mm_phri_env.kinematics.chain`. Each
kernel here works on one configuration and writes into caller-provided buffers so that the batched
loops and the resolver kernels can reuse them without allocating.

Conventions: ``dh`` is ``(n, 4)`` with columns ``(theta, d, a, alpha)`` (the joint variable is added to
``theta`` for revolute joints and to ``d`` for prismatic ones); ``prismatic`` is a ``(n,)`` uint8 mask.
``axes[i]`` and ``origins[i]`` are the world-frame z axis and origin of the frame *before* joint i,
i.e. joint i's axis and a point on it.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def mat4_mul_into(A, B, out):  # pragma: no cover - compiled
    """out = A @ B for 4x4 homogeneous transforms (bottom row assumed [0, 0, 0, 1])."""
    for r in range(3):
        a0 = A[r, 0]
        a1 = A[r, 1]
        a2 = A[r, 2]
        a3 = A[r, 3]
        for c in range(4):
            out[r, c] = a0 * B[0, c] + a1 * B[1, c] + a2 * B[2, c]
        out[r, 3] += a3
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, nogil=True)
def frames_into(dh, prismatic, base, tool, q, axes, origins, T, A, tmp):  # pragma: no cover
    """Fill joint axes/origins (n, 3) and the end-effector transform ``T`` (4, 4) for one q."""
    n = dh.shape[0]
    for r in range(4):
        for c in range(4):
            T[r, c] = base[r, c]
    for i in range(n):
        for r in range(3):
            axes[i, r] = T[r, 2]
            origins[i, r] = T[r, 3]
        if prismatic[i]:
            theta = dh[i, 0]
            d = dh[i, 1] + q[i]
        else:
            theta = dh[i, 0] + q[i]
            d = dh[i, 1]
        a = dh[i, 2]
        ct = np.cos(theta)
        st = np.sin(theta)
        ca = np.cos(dh[i, 3])
        sa = np.sin(dh[i, 3])
        A[0, 0] = ct
        A[0, 1] = -st * ca
        A[0, 2] = st * sa
        A[0, 3] = a * ct
        A[1, 0] = st
        A[1, 1] = ct * ca
        A[1, 2] = -ct * sa
        A[1, 3] = a * st
        A[2, 0] = 0.0
        A[2, 1] = sa
        A[2, 2] = ca
        A[2, 3] = d
        mat4_mul_into(T, A, tmp)
        for r in range(4):
            for c in range(4):
                T[r, c] = tmp[r, c]
    mat4_mul_into(T, tool, tmp)
    for r in range(4):
        for c in range(4):
            T[r, c] = tmp[r, c]


@njit(cache=True, nogil=True)
def jacobian_into(prismatic, axes, origins, T, J):  # pragma: no cover - compiled
    """Fill the (6, n) world-frame geometric Jacobian (rows vx vy vz wx wy wz)."""
    n = axes.shape[0]
    px = T[0, 3]
    py = T[1, 3]
    pz = T[2, 3]
    for i in range(n):
        zx = axes[i, 0]
        zy = axes[i, 1]
        zz = axes[i, 2]
        if prismatic[i]:
            J[0, i] = zx
            J[1, i] = zy
            J[2, i] = zz
            J[3, i] = 0.0
            J[4, i] = 0.0
            J[5, i] = 0.0
        else:
            rx = px - origins[i, 0]
            ry = py - origins[i, 1]
            rz = pz - origins[i, 2]
            J[0, i] = zy * rz - zz * ry
            J[1, i] = zz * rx - zx * rz
            J[2, i] = zx * ry - zy * rx
            J[3, i] = zx
            J[4, i] = zy
            J[5, i] = zz


@njit(cache=True, nogil=True)
def hessian_into(prismatic, axes, J, H):  # pragma: no cover - compiled
    """Fill the kinematic Hessian H (n, 6, n) with H[k, :, i] = dJ[:, i]/dq_k, analytically.

    Joint k moves everything downstream of it rigidly. For k <= i and k revolute the column i is
    rotated about axis z_k: dJ_i = [z_k x Jv_i; z_k x Jw_i]. For k > i only the end-effector point
    moves (by Jv_k), so a revolute column changes by [z_i x Jv_k; 0]. Every other block is zero.
    """
    n = axes.shape[0]
    for k in range(n):
        for i in range(n):
            if k <= i:
                if prismatic[k]:
                    for r in range(6):
                        H[k, r, i] = 0.0
                else:
                    zx = axes[k, 0]
                    zy = axes[k, 1]
                    zz = axes[k, 2]
                    for b in range(0, 6, 3):
                        vx = J[b, i]
                        vy = J[b + 1, i]
                        vz = J[b + 2, i]
                        H[k, b, i] = zy * vz - zz * vy
                        H[k, b + 1, i] = zz * vx - zx * vz
                        H[k, b + 2, i] = zx * vy - zy * vx
            else:
                if prismatic[i]:
                    for r in range(6):
                        H[k, r, i] = 0.0
                else:
                    zx = axes[i, 0]
                    zy = axes[i, 1]
                    zz = axes[i, 2]
                    vx = J[0, k]
                    vy = J[1, k]
                    vz = J[2, k]
                    H[k, 0, i] = zy * vz - zz * vy
                    H[k, 1, i] = zz * vx - zx * vz
                    H[k, 2, i] = zx * vy - zy * vx
                    H[k, 3, i] = 0.0
                    H[k, 4, i] = 0.0
                    H[k, 5, i] = 0.0


@njit(cache=True, nogil=True)
def kinematics_batch(dh, prismatic, base, tool, Q, want_jac, want_hess, T_out, J_out, H_out):
    """Batched FK (N, 4, 4), Jacobian (N, 6, n) and Hessian (N, n, 6, n) into the given buffers."""
    N = Q.shape[0]
    n = dh.shape[0]
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    A = np.eye(4)
    tmp = np.empty((4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    for s in range(N):
        frames_into(dh, prismatic, base, tool, Q[s], axes, origins, T, A, tmp)
        for r in range(4):
            for c in range(4):
                T_out[s, r, c] = T[r, c]
        if want_jac or want_hess:
            jacobian_into(prismatic, axes, origins, T, J)
            if want_jac:
                for r in range(6):
                    for c in range(n):
                        J_out[s, r, c] = J[r, c]
            if want_hess:
                hessian_into(prismatic, axes, J, H_out[s])
