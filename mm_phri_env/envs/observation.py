"""The observation's layout: its versions, the final target's entries, and how it is filled.

Shared by the single env, the vector env and the step engine (which writes the same layout in
its compiled finish stage, :func:`~mm_phri_env.envs._step_kernels.finish_stage`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError

#: How many entries hold the resolver's own state (m and γ), just before the task's goal: what a
#: person pushing on the robot cannot perceive (a learned person's limb leaves them out by default).
RESOLVER_STATE_SIZE = 2
#: The observation layouts: 1 ends at m and γ; 2 (the default) appends the task's final target
#: (its pose, laid out as the end effector's), so the first observation shows where the task goes.
OBSERVATION_VERSIONS = (1, 2)
OBSERVATION_VERSION = 2


def goal_size(n_task: int) -> int:
    """How many entries the final target takes at the end of a version-2 observation.

    4 for a planar task (x, y, cos φ, sin φ), 7 for a spatial one (position, quaternion).
    """
    return 4 if n_task == 3 else 7


def check_observation_version(value: Any) -> int:
    """``value`` as an observation version, or a named error listing the versions.

    Raises:
        InvalidParameterError: if it is not one of :data:`OBSERVATION_VERSIONS`.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer) \
            or int(value) not in OBSERVATION_VERSIONS:
        raise InvalidParameterError(
            f"observation_version must be one of {', '.join(map(str, OBSERVATION_VERSIONS))}, "
            f"got {value!r}")
    return int(value)


def goal_observation(planar: bool, pose: np.ndarray) -> np.ndarray:
    """A final target pose as the observation lays it out (planar φ as cos φ, sin φ)."""
    if planar:
        return np.array([pose[0], pose[1], math.cos(pose[2]), math.sin(pose[2])])
    return np.asarray(pose, dtype=np.float64).copy()


def fill_observation(obs: np.ndarray, planar: bool, ee: np.ndarray, ee_vel: np.ndarray,
                     pose_err: np.ndarray, q: np.ndarray, qd: np.ndarray, m: Any, gamma: Any) -> None:
    """Write the observation (layout in :class:`MMPhriEnv`'s docstring) into ``obs``.

    For one state (``obs`` (k,)) or a batch (``obs`` (N, k), every other argument with the same
    leading axis), so the single and the vector env lay it out with the same code.
    """
    if planar:
        obs[..., 0] = ee[..., 0]
        obs[..., 1] = ee[..., 1]
        obs[..., 2] = np.cos(ee[..., 2])
        obs[..., 3] = np.sin(ee[..., 2])
        i = 4
    else:
        obs[..., :7] = ee
        i = 7
    t, n = ee_vel.shape[-1], q.shape[-1]
    obs[..., i: i + t] = ee_vel
    i += t
    obs[..., i: i + t] = pose_err
    i += t
    obs[..., i: i + n] = q
    i += n
    obs[..., i: i + n] = qd
    i += n
    obs[..., i] = m
    obs[..., i + 1] = gamma


__all__ = ["OBSERVATION_VERSION", "OBSERVATION_VERSIONS", "RESOLVER_STATE_SIZE",
           "check_observation_version", "fill_observation", "goal_observation", "goal_size"]
