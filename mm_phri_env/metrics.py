"""Per-episode metrics for studies, each computed from an :class:`~mm_phri_env.study.EpisodeLog`.

Notation: T steps of period Δt; p_k the end-effector position, v_k its executed velocity (linear
part), q_k the joints (the first n_p the platform's), F_k the operator's force (linear part of the
wrench), m_k the arm's manipulability. Every function returns a finite float (or None where the
quantity does not exist, e.g. the completion time of a failed episode); none returns NaN.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from mm_phri_env._validation import as_real_array
from mm_phri_env.episode_log import EpisodeLog
from mm_phri_env.exceptions import (
    InvalidParameterError,
    check_instance,
    check_nonnegative,
    check_open_unit,
    check_positive,
)

_F = TypeVar("_F", bound=Callable[..., Any])


def _takes_log(fn: _F) -> _F:
    """Refuse anything but an :class:`EpisodeLog` as the first argument, with a named error."""

    @functools.wraps(fn)
    def checked(log: object, *args: Any, **kwargs: Any) -> Any:
        check_instance("log", log, EpisodeLog, "an EpisodeLog (from record_episode or EpisodeLog.load)")
        return fn(log, *args, **kwargs)

    return cast(_F, checked)


def _n_pos(log: EpisodeLog) -> int:
    return 2 if log.ee_pose.shape[1] == 3 else 3


@_takes_log
def success(log: EpisodeLog) -> bool:
    """Whether the task was completed (the env's ``is_success`` at the last step)."""
    return log.success


@_takes_log
def completion_time(log: EpisodeLog) -> float | None:
    """T·Δt [s] when the episode succeeded, else None."""
    return log.n_steps * log.control_dt if log.success else None


@_takes_log
def tracking_error(log: EpisodeLog) -> tuple[float, float]:
    """RMS and maximum over the steps of e_k, the distance from the end effector to the intended path [m].

    e_k is the task's ``path_error``: the distance to the nearest path sample around the point
    reached, whatever the person's pace (see :func:`timing_error` for the error against the
    path's own clock).

    Returns:
        (rms, max) [m].
    """
    e = log.path_error
    return float(np.sqrt(np.mean(e**2))), float(e.max())


@_takes_log
def timing_error(log: EpisodeLog) -> tuple[float, float]:
    """RMS and maximum of ‖p_k − p*_k‖ [m], p*_k the reference sample due at step k by the path's timing.

    What the ideal follower is scored on; a person at its own pace is behind or ahead of it.
    """
    d = _n_pos(log)
    e = np.linalg.norm(log.ee_pose[:, :d] - log.intended[:, :d], axis=1)
    return float(np.sqrt(np.mean(e**2))), float(e.max())


@_takes_log
def platform_path_length(log: EpisodeLog) -> float:
    """Σ_k ‖q_{k+1, :n_p} − q_{k, :n_p}‖ [m]: how far the platform travelled (executed)."""
    qp = log.q[:, : log.n_platform]
    return float(np.linalg.norm(np.diff(qp, axis=0), axis=1).sum())


@_takes_log
def end_effector_path_length(log: EpisodeLog) -> float:
    """Σ_k ‖p_{k+1} − p_k‖ [m]."""
    d = _n_pos(log)
    return float(np.linalg.norm(np.diff(log.ee_pose[:, :d], axis=0), axis=1).sum())


@_takes_log
def platform_share(log: EpisodeLog) -> float:
    """Platform path length over end-effector path length [-] (0 when the end effector is still)."""
    ee = end_effector_path_length(log)
    return platform_path_length(log) / ee if ee > 0 else 0.0


@_takes_log
def platform_onsets(log: EpisodeLog, rest_speed: float = 0.01, rest_time: float = 0.5) -> int:
    """Number of times the platform starts moving after a rest.

    The platform rests at step k when its commanded speed ‖q̇_{k, :n_p}‖ < ``rest_speed`` [m/s]; an
    onset is a step where it moves (≥ rest_speed) after at least ``rest_time`` [s] of rest
    (the episode's start counts as rest).
    """
    rest_speed = check_positive("rest_speed", rest_speed)
    need = round(check_nonnegative("rest_time", rest_time) / log.control_dt)
    speed = np.linalg.norm(log.qdot[:, : log.n_platform], axis=1)
    onsets, resting = 0, need
    for s in speed:
        if s < rest_speed:
            resting += 1
        else:
            if resting >= need:
                onsets += 1
            resting = 0
    return onsets


@_takes_log
def manipulability_stats(log: EpisodeLog, threshold: float) -> dict[str, float]:
    """Time with m_k < ``threshold`` [s], and the minimum and mean m [-]."""
    m = log.manipulability
    return {"time_below": float((m < threshold).sum() * log.control_dt), "min": float(m.min()),
            "mean": float(m.mean())}


@_takes_log
def effort(log: EpisodeLog) -> dict[str, float]:
    """The person's effort: ∫‖F‖dt [N·s], work ∫F·v dt [J] and peak ‖F‖ [N] (linear parts)."""
    d = _n_pos(log)
    k = 2 if d == 2 else 3
    F = log.wrench[:, :k]
    v = log.ee_velocity[:, :k]
    norm = np.linalg.norm(F, axis=1)
    return {"impulse": float(norm.sum() * log.control_dt),
            "work": float(np.einsum("ij,ij->i", F, v).sum() * log.control_dt),
            "peak": float(norm.max())}


@_takes_log
def peak_joint_speeds(log: EpisodeLog) -> np.ndarray:
    """max_k |q̇_{k, i}| per joint (n,) [m/s] or [rad/s] (commanded)."""
    return np.abs(log.qdot).max(axis=0)


@_takes_log
def rms_jerk(log: EpisodeLog) -> float:
    """RMS of the end effector's jerk d³p/dt³ [m/s³], by finite differences of the executed velocity."""
    d = _n_pos(log)
    v = log.ee_velocity[:, :d]
    if v.shape[0] < 3:
        return 0.0
    jerk = np.diff(v, n=2, axis=0) / log.control_dt**2
    return float(np.sqrt(np.mean(np.sum(jerk**2, axis=1))))


def spectral_arc_length(speed: np.ndarray, control_dt: float, cutoff_hz: float = 10.0,
                        amplitude_threshold: float = 0.05, padding: int = 4) -> float:
    """SPARC, the spectral arc length of a speed profile (Balasubramanian et al. 2015) [-].

    The arc length of the normalised magnitude spectrum |V(f)| / |V(0)| from 0 up to the
    frequency where it last exceeds ``amplitude_threshold`` (at most ``cutoff_hz``), with the
    frequency axis normalised by that bound: −Σ sqrt((Δf/f_c)² + (Δ|V|)²). Smoother movements
    score closer to 0 (a single minimum-jerk reach ≈ −1.6); zero speed gives 0.

    Raises:
        InvalidParameterError: on a bad period, cut-off or threshold.
    """
    check_positive("control_dt", control_dt)
    check_positive("cutoff_hz", cutoff_hz)
    check_open_unit("amplitude_threshold", amplitude_threshold)
    if isinstance(padding, bool) or not isinstance(padding, int | np.integer) or not 0 <= padding <= 8:
        raise InvalidParameterError(
            f"padding must be an integer in [0, 8] (doublings of the FFT length), got {padding!r}")
    s = as_real_array("speed", speed)
    if s.ndim != 1 or not np.isfinite(s).all():
        raise InvalidParameterError(f"speed must be a finite 1-D profile, got shape {s.shape}")
    if s.size < 2 or not np.any(s > 0):
        return 0.0
    n = int(2 ** (np.ceil(np.log2(s.size)) + padding))
    spec = np.abs(np.fft.rfft(s, n))
    f = np.fft.rfftfreq(n, control_dt)
    spec = spec / spec[0] if spec[0] > 0 else spec / spec.max()
    keep = f <= cutoff_hz
    f, spec = f[keep], spec[keep]
    above = np.flatnonzero(spec >= amplitude_threshold)
    last = int(above[-1]) + 1 if above.size else 1
    f, spec = f[:last + 1], spec[:last + 1]
    if f.size < 2:
        return 0.0
    df = np.diff(f) / (f[-1] - f[0])
    return float(-np.sum(np.sqrt(df**2 + np.diff(spec) ** 2)))


@_takes_log
def smoothness(log: EpisodeLog) -> float:
    """SPARC of the end effector's executed speed ‖v_k‖ [-] (see :func:`spectral_arc_length`)."""
    d = _n_pos(log)
    return spectral_arc_length(np.linalg.norm(log.ee_velocity[:, :d], axis=1), log.control_dt)


#: The columns :func:`episode_metrics` gives before the per-joint peak speeds, in order.
METRIC_NAMES = ("success", "completion_time", "steps", "tracking_rms", "tracking_max", "timing_rms",
                "platform_path", "platform_share", "platform_onsets", "time_low_m", "min_m",
                "mean_m", "effort_impulse", "work", "peak_force", "rms_jerk", "sparc")


def metric_columns(joint_names: list[str] | tuple[str, ...]) -> list[str]:
    """Every column :func:`episode_metrics` gives for a robot with these joints, in order."""
    return [*METRIC_NAMES, *(f"peak_speed_{name}" for name in joint_names)]


@_takes_log
def episode_metrics(log: EpisodeLog, low_m_fraction: float = 0.25) -> dict[str, Any]:
    """Every metric of one episode, flat and JSON-ready (one row of a study's table).

    Args:
        log: The episode.
        low_m_fraction: "Low manipulability" means m below this fraction of the robot's
            manipulability scale (``log.meta["manipulability_scale"]``, 1 if absent).
    """
    rms, mx = tracking_error(log)
    t_rms, _ = timing_error(log)
    m = manipulability_stats(log, low_m_fraction * float(log.meta.get("manipulability_scale", 1.0)))
    e = effort(log)
    peaks = peak_joint_speeds(log)
    row: dict[str, Any] = {
        "success": success(log), "completion_time": completion_time(log),
        "steps": log.n_steps, "tracking_rms": rms, "tracking_max": mx, "timing_rms": t_rms,
        "platform_path": platform_path_length(log), "platform_share": platform_share(log),
        "platform_onsets": platform_onsets(log), "time_low_m": m["time_below"],
        "min_m": m["min"], "mean_m": m["mean"], "effort_impulse": e["impulse"],
        "work": e["work"], "peak_force": e["peak"], "rms_jerk": rms_jerk(log),
        "sparc": smoothness(log),
    }
    for name, v in zip(log.meta["joint_names"], peaks, strict=True):
        row[f"peak_speed_{name}"] = float(v)
    return row
