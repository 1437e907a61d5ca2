"""A trajectory-following operator: the paper's runs, pushed through ``env.step`` like any user.

The operator knows the intended path (``reference`` in ``envs.episode_info(env, info)``, at reset)
and the admittance it pushes against. Each step it picks the constant wrench that brings its own
copy of the admittance to the reference velocity plus a small position correction in one control period:

    v_des = v_ref[k+1] + k_p · pose_error(p_ref[k+1], p_ee)
    F     = admittance.wrench_for(v_des)         (feed-forward: exact inverse of the discrete model)

``pose_error`` is the error in task-velocity coordinates for either pose layout (planar x, y, φ;
spatial position and quaternion), so the same operator pushes both robots.

and returns F / wrench_scale. With an ideal sensor and tracking arm, the end effector follows the
path to within millimetres; sensor noise, filter lag and platform lag show up as tracking error
that the feedback corrects, as a person would.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mm_phri_env._validation import as_real_array, check_mapping, check_rng
from mm_phri_env.control import AdmittanceController
from mm_phri_env.control.admittance import Coefficients, advance, wrench_for
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    NonFiniteInputError,
    check_nonnegative,
)


class TrajectoryOperator:
    """Follows ``info["reference"]`` with feed-forward plus position feedback.

    One row of :class:`TrajectoryRows` (the one implementation of the follower), behind the
    single-env ``Operator`` protocol.

    Args:
        position_gain: k_p on the position and heading error [1/s], ≥ 0.
        clip: Clip the action to [-1, 1] (the env clips anyway; turning this off lets the
            operator's own admittance copy see the wrench it asked for).

    Raises:
        InvalidParameterError: on a negative gain.
    """

    def __init__(self, position_gain: float = 2.0, clip: bool = True) -> None:
        self._rows = TrajectoryRows(1, position_gain, clip)

    @property
    def position_gain(self) -> float:
        """k_p [1/s]."""
        return self._rows.position_gain

    @property
    def clip(self) -> bool:
        """Whether the action is clipped to [-1, 1]."""
        return self._rows.clip

    def reset(self, info: dict[str, Any], rng: np.random.Generator | None = None) -> None:
        """Read the path, admittance, wrench scale and control period from the reset ``info``.

        Raises:
            InvalidParameterError: if ``info`` lacks one of them.
        """
        check_rng("rng", rng)  # deterministic: checked, not used
        keys = ("reference", "admittance", "wrench_scale", "control_dt")
        check_mapping("info", info, keys, "pass envs.episode_info(env, info) of env.reset()'s info")
        self._rows.reset({k: [info[k]] for k in keys})

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The normalised wrench for this step.

        Raises:
            InvalidParameterError: if called before :meth:`reset`.
            InvalidShapeError / NonFiniteInputError: on an end-effector pose of another layout
                than the path's, or one with NaN or inf.
        """
        if not self._rows._ready:
            raise InvalidParameterError("call reset(info) before act()")
        check_mapping("info", info, ("ee_pose",), "pass the info returned by env.step()")
        ee = as_real_array("info['ee_pose']", info["ee_pose"])
        width = self._rows._pose.shape[2]
        if ee.shape != (width,):
            raise InvalidShapeError(f"info['ee_pose'] must have shape ({width},), got {ee.shape}")
        if not np.isfinite(ee).all():
            raise NonFiniteInputError(f"info['ee_pose'] must be finite, got {ee!r}")
        return self._rows.act(obs, {"ee_pose": ee[None]})[0]


class TrajectoryRows:
    """N trajectory followers, a row each of a native vector env (the batched :class:`TrajectoryOperator`).

    ``reset(infos, rngs)`` takes the vector env's batched reset info (next-step mode), ``act(obs,
    infos)`` every step; a row whose episode has ended is stepped on and its action ignored (as
    :func:`~mm_phri_env.episode_log.iter_episodes` does). Row i gives the single operator's actions
    on the same episode bit for bit (it is this class at N = 1). Each row runs one episode per
    reset.

    Args:
        n: Number of rows.
        position_gain, clip: As in :class:`TrajectoryOperator`.

    Raises:
        InvalidParameterError: on a bad row count or a negative gain.
    """

    def __init__(self, n: int, position_gain: float = 2.0, clip: bool = True) -> None:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InvalidParameterError(f"n must be an integer >= 1, got {n!r}")
        self.n = int(n)
        self.position_gain = check_nonnegative("position_gain", position_gain)
        self.clip = bool(clip)
        self._ready = False

    def reset(self, infos: dict[str, Any], rngs: Any = None) -> None:
        """Read every row's path, admittance, wrench scale and control period from ``infos``.

        Raises:
            InvalidParameterError: if ``infos`` lacks one of them.
        """
        del rngs  # deterministic
        check_mapping("infos", infos, ("reference", "admittance", "wrench_scale", "control_dt"),
                      "pass the info returned by the vector env's reset()")
        n = self.n
        poses = [np.asarray(infos["reference"][i]["pose"], dtype=np.float64) for i in range(n)]
        vels = [np.asarray(infos["reference"][i]["velocity"], dtype=np.float64) for i in range(n)]
        T = max(p.shape[0] for p in poses)
        self._len = np.array([p.shape[0] for p in poses], dtype=np.int64)
        self._pose = np.zeros((n, T, poses[0].shape[1]))
        self._vel = np.zeros((n, T, vels[0].shape[1]))
        for i in range(n):
            self._pose[i, : self._len[i]] = poses[i]
            self._vel[i, : self._len[i]] = vels[i]
        self._scale = np.asarray(infos["wrench_scale"], dtype=np.float64).reshape(n, -1).copy()
        adms = [AdmittanceController(infos["admittance"][i], float(infos["control_dt"][i]))
                for i in range(n)]
        # each row's coefficients (φ00, φ01, Γ0, φ10, φ11, Γ1), stacked (N, n_task)
        c = [np.stack([a.coefficients[j] for a in adms]) for j in range(6)]
        self._coef: Coefficients = (c[0], c[1], c[2], c[3], c[4], c[5])
        self._x = np.zeros_like(self._scale)
        self._v = np.zeros_like(self._scale)
        self._k = 0
        self._ready = True

    def act(self, obs: np.ndarray, infos: dict[str, Any]) -> np.ndarray:
        """The normalised wrenches (N, n_task) for this step."""
        from mm_phri_env.kinematics._pose_kernels import pose_error_rows

        if not self._ready:
            raise InvalidParameterError("call reset(infos) before act()")
        check_mapping("infos", infos, ("ee_pose",), "pass the info returned by the vector env's step()")
        rows = np.arange(self.n)
        k = np.minimum(self._k + 1, self._len - 1)
        ee = np.ascontiguousarray(infos["ee_pose"], dtype=np.float64).reshape(self.n, -1)
        err = np.empty_like(self._scale)
        pose_error_rows(np.ascontiguousarray(self._pose[rows, k]), ee, err)
        v_des = self._vel[rows, k] + self.position_gain * err
        action = wrench_for(self._coef, self._x, self._v, v_des) / self._scale
        if self.clip:
            action = np.clip(action, -1.0, 1.0)
        self._x, self._v = advance(self._coef, self._x, self._v, action * self._scale)
        self._k += 1
        return action.astype(np.float32)
