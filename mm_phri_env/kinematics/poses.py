"""End-effector poses in the two task layouts, and the error between two poses.

A robot's task rows decide how its end-effector pose is written:

* ``"planar"``, rows (vx, vy, ωz): the pose is (x, y, φ) [m, m, rad], φ the heading about +z.
* ``"spatial"``, all six rows: the pose is (x, y, z, qw, qx, qy, qz), the position [m] and the
  orientation as a unit quaternion with qw ≥ 0.

:func:`pose_error` turns two poses into the task-velocity coordinates the admittance and the
resolvers work in: (dx, dy, dφ) planar, (dx, dy, dz, rx, ry, rz) spatial with r the rotation vector
(world axes) that takes the current orientation onto the target.
"""

from __future__ import annotations

import numpy as np

from mm_phri_env._validation import as_real_array
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    NonFiniteInputError,
    UnknownNameError,
)
from mm_phri_env.kinematics import _pose_kernels

#: The task rows of each layout.
TASK_LAYOUTS: dict[str, tuple[int, ...]] = {"planar": (0, 1, 5), "spatial": (0, 1, 2, 3, 4, 5)}
#: Width of a pose in each layout.
POSE_SIZES = {"planar": 3, "spatial": 7}


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap an angle (or array) into [-π, π) [rad]."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z), w ≥ 0, of rotation matrices (..., 3, 3).

    Shepperd's method: the largest of the four squared components is taken from the trace or a
    diagonal entry, so no branch divides by a small number.
    """
    R = np.asarray(R, dtype=np.float64)
    lead = R.shape[:-2]
    M = R.reshape(-1, 3, 3)
    t = np.stack([M[:, 0, 0] + M[:, 1, 1] + M[:, 2, 2], M[:, 0, 0], M[:, 1, 1], M[:, 2, 2]], -1)
    choice = np.argmax(t, axis=-1)
    q = np.empty((M.shape[0], 4))
    for k in range(4):
        sel = choice == k
        if not sel.any():
            continue
        m = M[sel]
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + t[sel, 0])
            q[sel] = np.stack([0.25 * s, (m[:, 2, 1] - m[:, 1, 2]) / s,
                               (m[:, 0, 2] - m[:, 2, 0]) / s, (m[:, 1, 0] - m[:, 0, 1]) / s], -1)
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2])
            q[sel] = np.stack([(m[:, 2, 1] - m[:, 1, 2]) / s, 0.25 * s,
                               (m[:, 0, 1] + m[:, 1, 0]) / s, (m[:, 0, 2] + m[:, 2, 0]) / s], -1)
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 + m[:, 1, 1] - m[:, 0, 0] - m[:, 2, 2])
            q[sel] = np.stack([(m[:, 0, 2] - m[:, 2, 0]) / s, (m[:, 0, 1] + m[:, 1, 0]) / s,
                               0.25 * s, (m[:, 1, 2] + m[:, 2, 1]) / s], -1)
        else:
            s = 2.0 * np.sqrt(1.0 + m[:, 2, 2] - m[:, 0, 0] - m[:, 1, 1])
            q[sel] = np.stack([(m[:, 1, 0] - m[:, 0, 1]) / s, (m[:, 0, 2] + m[:, 2, 0]) / s,
                               (m[:, 1, 2] + m[:, 2, 1]) / s, 0.25 * s], -1)
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return q.reshape(*lead, 4)


def quaternion_to_rotation(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) (w, x, y, z), normalised first."""
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of quaternions (..., 4) (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], -1)


def quaternion_to_rotvec(quat: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) [rad] of quaternions (..., 4), angle in [0, π]."""
    q = np.asarray(quat, dtype=np.float64)
    q = q * np.where(q[..., :1] < 0.0, -1.0, 1.0)  # the shorter way round
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    # angle / s → 2 / w as s → 0; the series keeps it exact near the identity
    small = s < 1e-8
    factor = np.where(small, 2.0 / np.where(small, q[..., 0], 1.0), angle / np.where(small, 1.0, s))
    return v * factor[..., None]


def rotvec_to_quaternion(rotvec: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) (w, x, y, z) of rotation vectors (..., 3) [rad]."""
    r = np.asarray(rotvec, dtype=np.float64)
    angle = np.linalg.norm(r, axis=-1)
    half = 0.5 * angle
    small = angle < 1e-8
    k = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(half)[..., None], r * k[..., None]], axis=-1)


def pose_from_transform(T: np.ndarray, layout: str) -> np.ndarray:
    """The pose of homogeneous transforms (..., 4, 4) in ``layout`` (``"planar"`` or ``"spatial"``).

    Raises:
        UnknownNameError: on an unknown layout.
    """
    T = np.asarray(T, dtype=np.float64)
    if layout == "planar":
        return np.stack([T[..., 0, 3], T[..., 1, 3], np.arctan2(T[..., 1, 0], T[..., 0, 0])], -1)
    if layout == "spatial":
        return np.concatenate([T[..., :3, 3], rotation_to_quaternion(T[..., :3, :3])], axis=-1)
    raise UnknownNameError("pose layout", layout, POSE_SIZES)


def linear_axes(n_task: int) -> np.ndarray:
    """Which of a task's velocity rows are linear (force) axes: (vx, vy | ωz) planar, 3 + 3 spatial."""
    return np.arange(n_task) < (2 if n_task == 3 else 3)


def layout_of(pose: np.ndarray) -> str:
    """The layout of a pose array from its last axis (3: planar, 7: spatial).

    Raises:
        InvalidShapeError: if the last axis is neither 3 nor 7 long.
    """
    size = np.shape(pose)[-1] if np.ndim(pose) else 0
    for name, n in POSE_SIZES.items():
        if size == n:
            return name
    raise InvalidShapeError(
        f"a pose must end in 3 (planar x, y, φ) or 7 (spatial x, y, z, qw, qx, qy, qz), got shape "
        f"{np.shape(pose)}")


def pose_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """The error from ``current`` to ``target`` in task-velocity coordinates.

    Args:
        target: Poses (..., 3) or (..., 7).
        current: Poses of the same layout, broadcasting against ``target``.

    Returns:
        Planar (..., 3): (dx, dy, wrapped dφ) [m, m, rad]. Spatial (..., 6): (dx, dy, dz) [m] and the
        rotation vector [rad] in world axes of ``R_target · R_currentᵀ``.

    Raises:
        InvalidShapeError: if the layouts differ or are unknown.
        NonFiniteInputError: if a pose holds NaN or inf.
        InvalidParameterError: if a spatial pose's quaternion is zero.
    """
    t = as_real_array("target", target)
    c = as_real_array("current", current)
    if not (np.isfinite(t).all() and np.isfinite(c).all()):
        raise NonFiniteInputError(f"poses must be finite, got {t!r} and {c!r}")
    if t.shape[-1:] == (7,) and (np.any(np.linalg.norm(t[..., 3:], axis=-1) < 1e-9)
                                 or np.any(np.linalg.norm(c[..., 3:], axis=-1) < 1e-9)):
        raise InvalidParameterError("a spatial pose's quaternion must not be zero")
    if t.ndim == 1 and c.ndim == 1 and t.shape == c.shape and t.shape[0] in (3, 7):
        return pose_error_unchecked(t, c)
    layout = layout_of(t)
    if layout_of(c) != layout:
        raise InvalidShapeError(f"target {t.shape} and current {c.shape} poses differ in layout")
    if layout == "planar":
        err = t - c
        err[..., 2] = wrap_angle(err[..., 2])
        return err
    qc_inv = c[..., 3:] * np.array([1.0, -1.0, -1.0, -1.0])
    rot = quaternion_to_rotvec(quaternion_multiply(t[..., 3:], qc_inv))
    return np.concatenate([t[..., :3] - c[..., :3], rot], axis=-1)


def pose_error_unchecked(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Like :func:`pose_error` for one pair of finite float64 poses of one layout (no checks)."""
    if target.shape[0] == 3:
        out = np.empty(3)
        _pose_kernels.planar_error(target, current, out)
    else:
        out = np.empty(6)
        _pose_kernels.spatial_error(target, current, out)
    return out


def position(pose: np.ndarray) -> np.ndarray:
    """The position part of poses: (..., 2) planar, (..., 3) spatial [m]."""
    p = np.asarray(pose)
    return p[..., :2] if layout_of(p) == "planar" else p[..., :3]
