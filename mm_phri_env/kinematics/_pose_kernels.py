"""Compiled single-pose error kernels: the per-step compiled path of :func:`~.poses.pose_error`.

The environment computes one pose error per step for its observation and the operators one per
action; numpy's call overhead on 3- and 7-vectors costs more than the arithmetic, so the single-pose
case runs here. The tests check these against the batched numpy code in :mod:`.poses`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def planar_error(t, c, out):  # pragma: no cover - compiled
    """(dx, dy, wrapped dφ) from pose ``c`` (3,) to pose ``t`` (3,) into ``out`` (3,)."""
    out[0] = t[0] - c[0]
    out[1] = t[1] - c[1]
    out[2] = (t[2] - c[2] + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, nogil=True)
def spatial_error(t, c, out):  # pragma: no cover - compiled
    """(dp, rotation vector of q_t ⊗ q_c⁻¹) from pose ``c`` (7,) to pose ``t`` (7,) into ``out`` (6,)."""
    out[0] = t[0] - c[0]
    out[1] = t[1] - c[1]
    out[2] = t[2] - c[2]
    aw, ax, ay, az = t[3], t[4], t[5], t[6]
    bw, bx, by, bz = c[3], -c[4], -c[5], -c[6]
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    if w < 0.0:  # the shorter way round
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    factor = 2.0 / w if s < 1e-8 else 2.0 * math.atan2(s, w) / s
    out[3] = x * factor
    out[4] = y * factor
    out[5] = z * factor


@njit(cache=True, nogil=True)
def pose_error_rows(targets, currents, out):  # pragma: no cover - compiled
    """planar_error or spatial_error (by the pose length) row by row: (N, 3|7) poses into out (N, 3|6)."""
    planar = targets.shape[1] == 3
    for k in range(targets.shape[0]):
        if planar:
            planar_error(targets[k], currents[k], out[k])
        else:
            spatial_error(targets[k], currents[k], out[k])


@njit(cache=True, nogil=True)
def last_within(points, start, stop, p, tol2):  # pragma: no cover - compiled
    """The last index k in [start, stop) with ‖points[k] − p‖² < tol2, or −1."""
    d = points.shape[1]
    found = -1
    for k in range(start, stop):
        s = 0.0
        for i in range(d):
            e = points[k, i] - p[i]
            s += e * e
        if s < tol2:
            found = k
    return found


@njit(cache=True, nogil=True)
def nearest_within(points, start, stop, p):  # pragma: no cover - compiled
    """The smallest squared distance from ``p`` to ``points[start:stop]`` (inf when empty)."""
    d = points.shape[1]
    best = np.inf
    for k in range(start, stop):
        s = 0.0
        for i in range(d):
            e = points[k, i] - p[i]
            s += e * e
        if s < best:
            best = s
    return best


def warm_up() -> None:
    """Compile the kernels (numba caches them after the first call)."""
    out = np.empty(6)
    planar_error(np.zeros(3), np.zeros(3), out)
    spatial_error(np.r_[0.0, 0, 0, 1, 0, 0, 0], np.r_[0.0, 0, 0, 1, 0, 0, 0], out)
    last_within(np.zeros((2, 3)), 0, 2, np.zeros(3), 1.0)
