"""Reference paths: straight segments with trapezoidal velocity profiles, and the paper's rectangle."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from mm_phri_env._validation import as_real_array
from mm_phri_env.exceptions import InvalidParameterError, check_positive

#: The paper's waypoints (Sec. 3.1) in the listed order [m]: the first rectangle lies inside the
#: arm's 3.0 m reach from the origin, the second does not.
PAPER_WAYPOINTS = (
    (1.0, 1.5), (-1.0, 1.5), (-1.0, 2.5), (1.0, 2.5), (1.0, 1.5),
    (-3.5, 3.5), (-3.0, 3.0), (-1.0, 3.0), (-1.0, 2.0), (-3.0, 2.0), (-3.0, 3.0),
)
#: Default peak speed and acceleration of each segment [m/s], [m/s²].
PAPER_SPEED = 0.5
PAPER_ACCEL = 1.0


class Reference(NamedTuple):
    """A sampled reference path.

    Attributes:
        t: Sample times (T,) [s].
        pose: Poses per sample in the robot's layout: (T, 3) planar (x, y, φ) or (T, 7) spatial
            (x, y, z, qw, qx, qy, qz) [m], [rad], [-].
        velocity: Reference velocity on the task rows, (T, 3) planar or (T, 6) spatial
            [m/s], [rad/s].
        segment: Index of the segment each sample belongs to (T,); −1 marks an approach segment
            put in front by :meth:`mm_phri_env.tasks.Task.start_from`.
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    segment: np.ndarray


def trapezoid(length: float, v_max: float, a_max: float) -> tuple[float, float, float]:
    """Timing of a rest-to-rest trapezoidal (or triangular) profile.

    Returns:
        (t_acc, t_flat, v_peak): acceleration time [s], constant-speed time [s], peak speed [m/s].

    Raises:
        InvalidParameterError: on a negative length or non-positive limits.
    """
    if not length >= 0:
        raise InvalidParameterError(f"length must be >= 0, got {length}")
    check_positive("v_max", v_max)
    check_positive("a_max", a_max)
    if length == 0:
        return 0.0, 0.0, 0.0
    if length >= v_max**2 / a_max:
        t_acc = v_max / a_max
        return t_acc, (length - v_max**2 / a_max) / v_max, v_max
    t_acc = float(np.sqrt(length / a_max))
    return t_acc, 0.0, a_max * t_acc


def _profile(tau: np.ndarray, t_acc: float, t_flat: float, v: float, a: float):
    """Distance and speed along a trapezoid at times ``tau`` from the segment start."""
    t2 = t_acc + t_flat
    T = t2 + t_acc
    tau = np.clip(tau, 0.0, T)
    s = np.where(
        tau < t_acc, 0.5 * a * tau**2,
        np.where(tau < t2, 0.5 * a * t_acc**2 + v * (tau - t_acc),
                 0.5 * a * t_acc**2 + v * t_flat + v * (tau - t2) - 0.5 * a * (tau - t2) ** 2),
    )
    sd = np.where(tau < t_acc, a * tau, np.where(tau < t2, v, v - a * (tau - t2)))
    return s, np.maximum(sd, 0.0)


def waypoint_path(
    waypoints: np.ndarray | Sequence[Sequence[float]] | Sequence[np.ndarray],
    control_dt: float,
    v_max: float = PAPER_SPEED,
    a_max: float = PAPER_ACCEL,
    orientation: float | Sequence[float] | np.ndarray | None = None,
    start: Sequence[float] | None = None,
    dwell: float | Sequence[float] | np.ndarray = 0.0,
) -> Reference:
    """Sample straight segments through ``waypoints``, each with a rest-to-rest trapezoid.

    Args:
        waypoints: (W, 2) planar or (W, 3) spatial positions [m].
        control_dt: Sample period (the control period) [s].
        v_max: Peak speed per segment [m/s].
        a_max: Acceleration limit [m/s²].
        orientation: If given, the orientation held along the path (velocity 0): a heading φ [rad]
            for planar points (one column is added: the planar pose x, y, φ), or a unit quaternion
            (w, x, y, z) for spatial points (four columns are added, and three zero angular
            velocity columns: the spatial pose x, y, z, qw, qx, qy, qz).
        start: Optional start position; a first segment from it to the first waypoint is added.
        dwell: Time the path rests at each waypoint before it moves on [s], ≥ 0: one value for
            every interior waypoint, or one per waypoint (W,) (the first and last must be 0). A
            rest is a segment of its own, with the position held and velocity 0.

    Returns:
        The sampled :class:`Reference`, starting at rest on the first point and ending at rest.

    Raises:
        InvalidParameterError: on fewer than two points, points that are not 2- or 3-D, an
            orientation that does not fit them, or bad limits.
    """
    pts = as_real_array("waypoints", waypoints)
    prefix = start is not None and pts.ndim == 2
    if prefix:
        pts = np.vstack([as_real_array("start", start)[None, : pts.shape[1]], pts])
    if (pts.ndim != 2 or pts.shape[1] not in (2, 3) or pts.shape[0] < 2
            or not np.isfinite(pts).all()):
        raise InvalidParameterError(
            f"waypoints must be a finite (W >= 2, 2 or 3) array, got {pts!r}")
    check_positive("control_dt", control_dt)
    rest = _dwell(dwell, pts.shape[0] - prefix)
    if prefix:
        rest = np.concatenate([[0.0], rest])
    dt = control_dt
    dim = pts.shape[1]
    ts, poses, vels, segs = [], [], [], []
    t0 = 0.0
    seg = 0
    for i in range(pts.shape[0] - 1):
        if rest[i] > 0:
            k = max(int(np.ceil(rest[i] / dt - 1e-9)), 1)
            poses.append(np.repeat(pts[i][None], k, axis=0))
            vels.append(np.zeros((k, dim)))
            ts.append(t0 + np.arange(k) * dt)
            segs.append(np.full(k, seg))
            seg += 1
            t0 += k * dt
        p0, p1 = pts[i], pts[i + 1]
        d = p1 - p0
        length = float(np.linalg.norm(d))
        t_acc, t_flat, v_peak = trapezoid(length, v_max, a_max)
        duration = 2 * t_acc + t_flat
        a = v_peak / t_acc if t_acc > 0 else 0.0
        k = max(int(np.ceil(duration / dt - 1e-9)), 1)
        tau = np.arange(k) * dt
        s, sd = _profile(tau, t_acc, t_flat, v_peak, a)
        u = d / length if length > 0 else np.zeros(dim)
        poses.append(p0 + s[:, None] * u)
        vels.append(sd[:, None] * u)
        ts.append(t0 + tau)
        segs.append(np.full(k, seg))
        seg += 1
        t0 += k * dt
    poses.append(pts[-1][None])
    vels.append(np.zeros((1, dim)))
    ts.append(np.array([t0]))
    segs.append(np.array([seg - 1]))
    pose = np.vstack(poses)
    vel = np.vstack(vels)
    if orientation is not None:
        pose, vel = _hold_orientation(pose, vel, orientation)
    return Reference(np.concatenate(ts), pose, vel, np.concatenate(segs))


def _dwell(dwell: object, n_points: int) -> np.ndarray:
    """The rest at each of ``n_points`` waypoints [s] (validated)."""
    d = as_real_array("dwell", dwell)
    if d.ndim == 0:
        d = np.concatenate([[0.0], np.full(n_points - 2, float(d)), [0.0]])
    if d.shape != (n_points,) or not np.isfinite(d).all() or (d < 0).any():
        raise InvalidParameterError(
            f"dwell must be a finite value >= 0 or {n_points} of them, got {dwell!r}")
    if d[0] != 0 or d[-1] != 0:
        raise InvalidParameterError(
            f"dwell of the first and last waypoints must be 0 (a path starts and ends at rest), "
            f"got {d[0]} and {d[-1]}")
    return d


def _hold_orientation(pose: np.ndarray, vel: np.ndarray, orientation: object):
    """Append a constant orientation to positions (T, 2) or (T, 3) and zero angular velocity."""
    n = pose.shape[0]
    if pose.shape[1] == 2:
        phi = as_real_array("orientation", orientation)
        if phi.shape != () or not np.isfinite(phi):
            raise InvalidParameterError(
                f"a planar path holds a heading (one finite angle [rad]), got {orientation!r}")
        return (np.hstack([pose, np.full((n, 1), float(phi))]), np.hstack([vel, np.zeros((n, 1))]))
    quat = as_real_array("orientation", orientation)
    if quat.shape != (4,) or not np.isfinite(quat).all() or abs(np.linalg.norm(quat) - 1.0) > 1e-6:
        raise InvalidParameterError(
            f"a spatial path holds a unit quaternion (w, x, y, z), got {orientation!r}")
    quat = quat / np.linalg.norm(quat)
    if quat[0] < 0:
        quat = -quat
    return (np.hstack([pose, np.tile(quat, (n, 1))]), np.hstack([vel, np.zeros((n, 3))]))


def paper_rectangle(control_dt: float, orientation: float, v_max: float = PAPER_SPEED,
                    a_max: float = PAPER_ACCEL) -> Reference:
    """The paper's 11-point, two-rectangle path with the orientation held at ``orientation``."""
    return waypoint_path(PAPER_WAYPOINTS, control_dt, v_max, a_max, orientation=orientation)
