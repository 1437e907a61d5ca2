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

from mm_phri_env._validation import check_mapping, check_rng
from mm_phri_env.control import AdmittanceController
from mm_phri_env.exceptions import InvalidParameterError, check_nonnegative
from mm_phri_env.kinematics.poses import pose_error


class TrajectoryOperator:
    """Follows ``info["reference"]`` with feed-forward plus position feedback.

    Args:
        position_gain: k_p on the position and heading error [1/s], ≥ 0.
        clip: Clip the action to [-1, 1] (the env clips anyway; turning this off lets the
            operator's own admittance copy see the wrench it asked for).

    Raises:
        InvalidParameterError: on a negative gain.
    """

    def __init__(self, position_gain: float = 2.0, clip: bool = True) -> None:
        self.position_gain = check_nonnegative("position_gain", position_gain)
        self.clip = bool(clip)
        self._adm: AdmittanceController | None = None
        self._k = 0

    def reset(self, info: dict[str, Any], rng: np.random.Generator | None = None) -> None:
        """Read the path, admittance, wrench scale and control period from the reset ``info``.

        Raises:
            InvalidParameterError: if ``info`` lacks one of them.
        """
        check_rng("rng", rng)  # deterministic: checked, not used
        check_mapping("info", info, ("reference", "admittance", "wrench_scale", "control_dt"),
                      "pass the info returned by env.reset()")
        self._pose = np.asarray(info["reference"]["pose"])
        self._vel = np.asarray(info["reference"]["velocity"])
        self._scale = np.asarray(info["wrench_scale"], dtype=np.float64)
        self._adm = AdmittanceController(info["admittance"], float(info["control_dt"]))
        self._k = 0

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The normalised wrench for this step."""
        if self._adm is None:
            raise InvalidParameterError("call reset(info) before act()")
        check_mapping("info", info, ("ee_pose",), "pass the info returned by env.step()")
        k = min(self._k + 1, self._pose.shape[0] - 1)
        ee = np.asarray(info["ee_pose"], dtype=np.float64)
        v_des = self._vel[k] + self.position_gain * pose_error(self._pose[k], ee)
        wrench = self._adm.wrench_for(v_des)
        action = wrench / self._scale
        if self.clip:
            action = np.clip(action, -1.0, 1.0)
        self._adm.step(action * self._scale)
        self._k += 1
        return action.astype(np.float32)
