"""Compiled per-sample kernels for standard-DH chains (forward kinematics, Jacobian, Hessian).

The public, batched and validated entry points are in :mod:`mm_phri_env.kinematics.chain`. Each
kernel here works on one configuration and writes into caller-provided buffers so that the batched
loops and the resolver kernels can reuse them without allocating.

Conventions: ``dh`` is ``(n, 8)`` with columns ``(theta, d, a, alpha, cos θ, sin θ, cos α, sin α)``
(the joint variable is added to ``theta`` for revolute joints and to ``d`` for prismatic ones);
``prismatic`` is a ``(n,)`` uint8 mask.
``axes[i]`` and ``origins[i]`` are the world-frame z axis and origin of the frame *before* joint i,
i.e. joint i's axis and a point on it.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def frames_into(dh, prismatic, base, tool, q, axes, origins, T):  # pragma: no cover
    """Fill joint axes/origins (n, 3) and the end-effector transform ``T`` (4, 4) for one q.

    The running transform is kept in scalars (rotation r.. and position p.) rather than 4x4
    buffers.
    """
    n = dh.shape[0]
    r00 = base[0, 0]
    r01 = base[0, 1]
    r02 = base[0, 2]
    r10 = base[1, 0]
    r11 = base[1, 1]
    r12 = base[1, 2]
    r20 = base[2, 0]
    r21 = base[2, 1]
    r22 = base[2, 2]
    px = base[0, 3]
    py = base[1, 3]
    pz = base[2, 3]
    for i in range(n):
        axes[i, 0] = r02
        axes[i, 1] = r12
        axes[i, 2] = r22
        origins[i, 0] = px
        origins[i, 1] = py
        origins[i, 2] = pz
        # dh columns 4..7 hold cos/sin of the constant theta and alpha (see DHChain)
        if prismatic[i]:
            ct = dh[i, 4]
            st = dh[i, 5]
            d = dh[i, 1] + q[i]
        else:
            theta = dh[i, 0] + q[i]
            ct = np.cos(theta)
            st = np.sin(theta)
            d = dh[i, 1]
        a = dh[i, 2]
        ca = dh[i, 6]
        sa = dh[i, 7]
        # A = [[ct, -st ca, st sa, a ct], [st, ct ca, -ct sa, a st], [0, sa, ca, d]]
        # p += R @ (a ct, a st, d)
        px += r00 * a * ct + r01 * a * st + r02 * d
        py += r10 * a * ct + r11 * a * st + r12 * d
        pz += r20 * a * ct + r21 * a * st + r22 * d
        # R = R @ A[:3, :3], row by row
        n0 = r00 * ct + r01 * st
        n1 = -r00 * st * ca + r01 * ct * ca + r02 * sa
        n2 = r00 * st * sa - r01 * ct * sa + r02 * ca
        r00, r01, r02 = n0, n1, n2
        n0 = r10 * ct + r11 * st
        n1 = -r10 * st * ca + r11 * ct * ca + r12 * sa
        n2 = r10 * st * sa - r11 * ct * sa + r12 * ca
        r10, r11, r12 = n0, n1, n2
        n0 = r20 * ct + r21 * st
        n1 = -r20 * st * ca + r21 * ct * ca + r22 * sa
        n2 = r20 * st * sa - r21 * ct * sa + r22 * ca
        r20, r21, r22 = n0, n1, n2
    # T = current @ tool
    T[0, 0] = r00 * tool[0, 0] + r01 * tool[1, 0] + r02 * tool[2, 0]
    T[0, 1] = r00 * tool[0, 1] + r01 * tool[1, 1] + r02 * tool[2, 1]
    T[0, 2] = r00 * tool[0, 2] + r01 * tool[1, 2] + r02 * tool[2, 2]
    T[0, 3] = r00 * tool[0, 3] + r01 * tool[1, 3] + r02 * tool[2, 3] + px
    T[1, 0] = r10 * tool[0, 0] + r11 * tool[1, 0] + r12 * tool[2, 0]
    T[1, 1] = r10 * tool[0, 1] + r11 * tool[1, 1] + r12 * tool[2, 1]
    T[1, 2] = r10 * tool[0, 2] + r11 * tool[1, 2] + r12 * tool[2, 2]
    T[1, 3] = r10 * tool[0, 3] + r11 * tool[1, 3] + r12 * tool[2, 3] + py
    T[2, 0] = r20 * tool[0, 0] + r21 * tool[1, 0] + r22 * tool[2, 0]
    T[2, 1] = r20 * tool[0, 1] + r21 * tool[1, 1] + r22 * tool[2, 1]
    T[2, 2] = r20 * tool[0, 2] + r21 * tool[1, 2] + r22 * tool[2, 2]
    T[2, 3] = r20 * tool[0, 3] + r21 * tool[1, 3] + r22 * tool[2, 3] + pz
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0


@njit(cache=True, nogil=True, inline="always")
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


@njit(cache=True, nogil=True, inline="always")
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
    T = np.empty((4, 4))
    J = np.empty((6, n))
    for s in range(N):
        frames_into(dh, prismatic, base, tool, Q[s], axes, origins, T)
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
