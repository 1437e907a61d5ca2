"""Reference paths: straight segments with trapezoidal velocity profiles, and the paper's rectangle."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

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
        pose: Positions, and the held orientation, per sample (T, k) [m], [rad].
        velocity: Reference velocity (T, k) [m/s], [rad/s].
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
    dt: float,
    v_max: float = PAPER_SPEED,
    a_max: float = PAPER_ACCEL,
    orientation: float | None = None,
    start: Sequence[float] | None = None,
) -> Reference:
    """Sample straight segments through ``waypoints``, each with a rest-to-rest trapezoid.

    Args:
        waypoints: (W, 2) positions [m].
        dt: Sample period [s].
        v_max: Peak speed per segment [m/s].
        a_max: Acceleration limit [m/s²].
        orientation: If given, a third column holding this constant orientation [rad] is added
            (velocity 0): the paper holds the end effector's orientation.
        start: Optional start position; a first segment from it to the first waypoint is added.

    Returns:
        The sampled :class:`Reference`, starting at rest on the first point and ending at rest.

    Raises:
        InvalidParameterError: on fewer than two points or bad limits.
    """
    pts = np.asarray(waypoints, dtype=np.float64)
    if start is not None:
        pts = np.vstack([np.asarray(start, dtype=np.float64)[None, :2], pts])
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.isfinite(pts).all():
        raise InvalidParameterError(f"waypoints must be a finite (W >= 2, 2) array, got {pts!r}")
    check_positive("dt", dt)
    ts, poses, vels, segs = [], [], [], []
    t0 = 0.0
    for i in range(pts.shape[0] - 1):
        p0, p1 = pts[i], pts[i + 1]
        d = p1 - p0
        length = float(np.linalg.norm(d))
        t_acc, t_flat, v_peak = trapezoid(length, v_max, a_max)
        duration = 2 * t_acc + t_flat
        a = v_peak / t_acc if t_acc > 0 else 0.0
        k = max(int(np.ceil(duration / dt - 1e-9)), 1)
        tau = np.arange(k) * dt
        s, sd = _profile(tau, t_acc, t_flat, v_peak, a)
        u = d / length if length > 0 else np.zeros(2)
        poses.append(p0 + s[:, None] * u)
        vels.append(sd[:, None] * u)
        ts.append(t0 + tau)
        segs.append(np.full(k, i))
        t0 += k * dt
    poses.append(pts[-1][None])
    vels.append(np.zeros((1, 2)))
    ts.append(np.array([t0]))
    segs.append(np.array([pts.shape[0] - 2]))
    pose = np.vstack(poses)
    vel = np.vstack(vels)
    if orientation is not None:
        pose = np.hstack([pose, np.full((pose.shape[0], 1), float(orientation))])
        vel = np.hstack([vel, np.zeros((vel.shape[0], 1))])
    return Reference(np.concatenate(ts), pose, vel, np.concatenate(segs))


def paper_rectangle(dt: float, orientation: float, v_max: float = PAPER_SPEED,
                    a_max: float = PAPER_ACCEL) -> Reference:
    """The paper's 11-point, two-rectangle path with the orientation held at ``orientation``."""
    return waypoint_path(PAPER_WAYPOINTS, dt, v_max, a_max, orientation=orientation)
