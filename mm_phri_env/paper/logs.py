"""The paper's view of an episode: the single data the figures and the claims verdict read.

A :class:`RunLog` holds one episode of one resolver, sampled once per control step: the paper's
planar path by default, or any robot when its joint names, platform size and segment count are
given (the UR10e runs behind Figure 8). Row ``k`` of every array describes step ``k``: ``q[k]`` is
the configuration at the start of the step, ``qdot[k]`` the joint velocity commanded during it,
``m[k]`` and ``gamma[k]`` the manipulability and activation the resolver used, and ``segment[k]``
the path segment the reference was on. A roll-out that also stores the final configuration
(``T + 1`` rows of ``q``) must drop it before building the log.

A run log has no file format of its own: a run is recorded as an
:class:`~mm_phri_env.episode_log.EpisodeLog` (the one per-step record of the package, which the
studies write too), :meth:`RunLog.from_episode` views it, and :func:`save_logs` /
:func:`load_logs` write and read the episode logs themselves. A run log built from arrays (as the
analysis tests do) can be analysed but not saved.
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    NonFiniteInputError,
    UnknownNameError,
)
from mm_phri_env.kinematics.robots import planar_2p3r

#: The paper's methods: the MPP baseline and its PG experiments (the built-in presets). A log
#: may also belong to a resolver registered with ``register_resolver``.
METHODS = ("mpp", "pg-exp1", "pg-exp2", "pg-exp3-simple", "pg-exp3-dynamic", "pg-physical")
#: Default joint order of ``q``/``qdot`` (the planar robot): two platform translations, then the
#: three arm revolutes.
JOINT_NAMES = planar_2p3r().joint_names
N_JOINTS = len(JOINT_NAMES)
#: Number of platform joints (the leading columns of ``q``/``qdot``).
N_PLATFORM = 2
#: Number of path segments (11 waypoints) and the segments of the first rectangle, which lies
#: inside the arm's reach; the later segments leave it.
N_SEGMENTS = 10
FIRST_RECTANGLE = (0, 1, 2, 3)

# field name -> number of columns (None: a 1-D array of length T; "n": one per joint; "pose": the
# pose width, 3 planar or 7 spatial)
_COLUMNS: dict[str, int | str | None] = {
    "t": None,
    "m": None,
    "gamma": None,
    "qdot": "n",
    "q": "n",
    "ee": "pose",
    "reference": "pose",
    "segment": None,
}


@dataclass(frozen=True, eq=False)
class RunLog:
    """One episode of one method, T control steps.

    Attributes:
        method: A resolver name: one of :data:`METHODS` or a registered resolver's.
        t: Time of each step (T,) [s], non-decreasing.
        m: Arm manipulability at each step (T,) [m² for the default translational rows].
        gamma: Activation γ at each step (T,) [-].
        qdot: Commanded joint velocities (T, n), order ``joint_names`` [m/s], [rad/s].
        q: Joint positions at the start of each step (T, n) [m], [rad].
        ee: End-effector pose (T, 3) planar (x, y, φ) or (T, 7) spatial (position, quaternion).
        reference: Reference pose (T, 3) or (T, 7), the layout of ``ee``.
        segment: Path segment of each step (T,), integers in 0 .. ``n_segments`` − 1, or −1 for
            an approach segment from a start off the path.
        secondary: Optional null-space part of q̇ (T, n) [m/s, rad/s]; used to explain C4.
        joint_names: Names of the joints (n of them), platform first; the planar robot's by default.
        n_platform: Number of platform joints (the leading columns of ``q``/``qdot``).
        n_segments: Number of segments of the path (10 for the paper's path).
        episode: The :class:`~mm_phri_env.episode_log.EpisodeLog` this is a view of (set by
            :meth:`from_episode`; what :func:`save_logs` writes), or None for a log built from
            arrays.

    The arrays are stored as read-only float64 copies (``segment`` as int64).

    Raises:
        UnknownNameError: if ``method`` names no resolver.
        InvalidShapeError: if an array has the wrong shape, the lengths differ or T = 0.
        NonFiniteInputError: if an array contains NaN or inf.
        InvalidParameterError: if ``t`` decreases or ``segment`` holds a non-integer or out-of-range
            value.
    """

    method: str
    t: np.ndarray
    m: np.ndarray
    gamma: np.ndarray
    qdot: np.ndarray
    q: np.ndarray
    ee: np.ndarray
    reference: np.ndarray
    segment: np.ndarray
    secondary: np.ndarray | None = None
    joint_names: tuple[str, ...] = JOINT_NAMES
    n_platform: int = N_PLATFORM
    n_segments: int = N_SEGMENTS
    episode: Any = None

    def __post_init__(self) -> None:
        from mm_phri_env.redundancy import resolver_names

        if self.method not in resolver_names():
            raise UnknownNameError("method", self.method, resolver_names())
        names = tuple(str(j) for j in self.joint_names)
        object.__setattr__(self, "joint_names", names)
        n = len(names)
        if not 0 <= int(self.n_platform) < n or int(self.n_segments) < 1:
            raise InvalidParameterError(
                f"RunLog needs 0 <= n_platform < {n} joints and n_segments >= 1, got "
                f"{self.n_platform} and {self.n_segments}")
        pose_width = np.shape(self.ee)[-1] if np.ndim(self.ee) == 2 else 3
        if pose_width not in (3, 7):
            raise InvalidShapeError(f"RunLog.ee must have 3 or 7 columns, got shape {np.shape(self.ee)}")
        width = {"n": n, "pose": pose_width}
        length: int | None = None
        for name, spec in _COLUMNS.items():
            cols = None if spec is None else width[str(spec)]
            arr = np.array(getattr(self, name), dtype=np.float64)  # a copy: the caller keeps theirs
            expected = "(T,)" if cols is None else f"(T, {cols})"
            if arr.ndim != (1 if cols is None else 2) or (cols is not None and arr.shape[1] != cols):
                raise InvalidShapeError(f"RunLog.{name} must have shape {expected}, got {arr.shape}")
            if length is None:
                length = arr.shape[0]
                if length == 0:
                    raise InvalidShapeError("RunLog needs at least one step, got T = 0")
            elif arr.shape[0] != length:
                raise InvalidShapeError(
                    f"RunLog.{name} has {arr.shape[0]} rows but RunLog.t has {length}; all arrays "
                    "need one row per step"
                )
            if not np.isfinite(arr).all():
                raise NonFiniteInputError(f"RunLog.{name} contains NaN or inf")
            if name == "segment":
                if not (np.all(arr == np.round(arr)) and arr.min() >= -1
                        and arr.max() < self.n_segments):
                    raise InvalidParameterError(
                        f"RunLog.segment must hold integers in -1..{self.n_segments - 1} (−1: an "
                        f"approach segment), got values in "
                        f"[{arr.min()}, {arr.max()}]"
                    )
                arr = arr.astype(np.int64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(np.diff(self.t) < 0):
            raise InvalidParameterError("RunLog.t must be non-decreasing")
        if self.secondary is not None:
            sec = np.array(self.secondary, dtype=np.float64)
            if sec.shape != (length, n):
                raise InvalidShapeError(
                    f"RunLog.secondary must have shape ({length}, {n}), got {sec.shape}")
            if not np.isfinite(sec).all():
                raise NonFiniteInputError("RunLog.secondary contains NaN or inf")
            sec.setflags(write=False)
            object.__setattr__(self, "secondary", sec)

    @property
    def n_steps(self) -> int:
        """Number of steps T."""
        return int(self.t.shape[0])

    @property
    def platform_speed(self) -> np.ndarray:
        """Commanded platform speed ‖q̇[:, :n_platform]‖ (T,) [m/s]."""
        return np.linalg.norm(self.qdot[:, : self.n_platform], axis=1)

    @property
    def arm_speed(self) -> np.ndarray:
        """Norm of the commanded arm joint velocities ‖q̇[:, n_platform:]‖ (T,) [rad/s]."""
        return np.linalg.norm(self.qdot[:, self.n_platform :], axis=1)

    def segment_mask(self, segments: object) -> np.ndarray:
        """Boolean mask (T,) of the steps whose segment is in ``segments`` (an int or an iterable)."""
        return np.isin(self.segment, np.atleast_1d(np.asarray(segments, dtype=np.int64)))

    def platform_path(self, mask: np.ndarray | None = None) -> float:
        """Distance the platform travelled [m], summed over the selected steps.

        Step k contributes ‖q[k+1, :2] − q[k, :2]‖, the displacement during that step, when
        ``mask[k]`` is set; the last step has no successor row and contributes nothing.

        Args:
            mask: Boolean selection of steps (T,); ``None`` selects every step.

        Returns:
            The path length [m] (0.0 for an empty selection).

        Raises:
            InvalidShapeError: if ``mask`` is not of shape (T,).
        """
        steps = np.linalg.norm(np.diff(self.q[:, : self.n_platform], axis=0), axis=1)  # (T - 1,)
        if mask is None:
            return float(steps.sum())
        sel = np.asarray(mask, dtype=bool)
        if sel.shape != (self.n_steps,):
            raise InvalidShapeError(f"mask must have shape ({self.n_steps},), got {sel.shape}")
        return float(steps[sel[:-1]].sum())

    @classmethod
    def from_episode(cls, log: Any, method: str) -> RunLog:
        """The paper's view of an :class:`~mm_phri_env.study.EpisodeLog` of ``method``.

        Args:
            log: An episode log (any robot; the planar defaults are replaced by its joints).
            method: The resolver preset the episode ran.
        """
        segment = np.asarray(log.segment, dtype=np.int64)
        return cls(method=method, t=log.t, m=log.manipulability, gamma=log.gamma, qdot=log.qdot,
                   q=log.q, ee=log.ee_pose, reference=log.intended, segment=segment,
                   secondary=log.secondary,
                   joint_names=tuple(log.meta["joint_names"]), n_platform=log.n_platform,
                   n_segments=int(log.meta.get("n_segments", max(int(segment.max()) + 1, 1))),
                   episode=log)

    def truncated(self, n: int) -> RunLog:
        """A copy holding the first ``n`` steps (1 ≤ n ≤ T); a view of no saved episode."""
        if not 1 <= n <= self.n_steps:
            raise InvalidParameterError(f"n must lie in 1..{self.n_steps}, got {n}")
        cols = {f: getattr(self, f)[:n] for f in _COLUMNS}
        return RunLog(method=self.method, **cols,
                      secondary=None if self.secondary is None else self.secondary[:n],
                      joint_names=self.joint_names, n_platform=self.n_platform,
                      n_segments=self.n_segments)


def load_npz(path: str | PathLike[str], method: str | None = None) -> RunLog:
    """The run log of the episode log at ``path`` (written by :func:`save_logs`).

    Args:
        path: An :class:`~mm_phri_env.episode_log.EpisodeLog` file.
        method: Its resolver; by default the log's ``resolver`` metadata, else the file's stem.

    Raises:
        InvalidParameterError: if the file is not an episode log.
        UnknownNameError: if the method names no resolver.
    """
    from mm_phri_env.episode_log import EpisodeLog

    episode = EpisodeLog.load(path)
    name = method or str(episode.meta.get("resolver") or Path(path).stem)
    return RunLog.from_episode(episode, name)


def save_logs(logs: dict[str, RunLog], folder: str | PathLike[str]) -> dict[str, Path]:
    """Write each log's episode log to ``folder/<method>.npz``.

    Returns:
        Method name → file written.

    Raises:
        InvalidParameterError: naming a log built from arrays, which has no episode log to save.
    """
    bare = [name for name, log in logs.items() if log.episode is None]
    if bare:
        raise InvalidParameterError(
            f"run logs {bare} were built from arrays, not recorded episodes (RunLog.from_episode), "
            f"so there is no episode log to save")
    return {name: log.episode.save(Path(folder) / f"{log.method}.npz")
            for name, log in logs.items()}


def load_logs(folder: str | PathLike[str]) -> dict[str, RunLog]:
    """Read every ``<method>.npz`` of :data:`METHODS` found in ``folder``, keyed by method."""
    out = {}
    for method in METHODS:
        p = Path(folder) / f"{method}.npz"
        if p.exists():
            out[method] = load_npz(p, method)
    return out


def half_masks(simple: RunLog, dynamic: RunLog) -> tuple[np.ndarray, np.ndarray, float]:
    """The first/second-half split used by claim C4 and Fig. 7.

    Both logs are compared step by step, so only their first n = min(T_simple, T_dynamic) steps
    count. The midpoint is t_mid = (t[0] + t[n−1]) / 2 on the simple log's clock; a step is in the
    first half when t ≤ t_mid.

    Returns:
        (first, second, t_mid): boolean masks (n,) over the common steps and t_mid [s].
    """
    n = min(simple.n_steps, dynamic.n_steps)
    t = simple.t[:n]
    t_mid = 0.5 * float(t[0] + t[-1])
    first = t <= t_mid
    return first, ~first, t_mid
