"""Yoshikawa's manipulability of the arm and its analytic gradient (eq. 4)."""

from __future__ import annotations

import numpy as np

from mm_phri_env._validation import as_vectors
from mm_phri_env.exceptions import check_instance, check_positive
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.redundancy import _kernels as K


def _run(robot: Robot, q: object, want_grad: bool, rcond: float):
    check_instance("robot", robot, Robot, "a Robot (e.g. planar_2p3r())")
    rcond = check_positive("rcond", rcond)
    Q = as_vectors("q", q, robot.n)
    lead = Q.shape[:-1]
    Qf = np.ascontiguousarray(Q.reshape(-1, robot.n))
    m = np.empty(Qf.shape[0])
    g = np.empty((Qf.shape[0], robot.n) if want_grad else (1, 1))
    ch = robot.chain
    K.manipulability_batch(
        ch.dh, ch.prismatic, ch.base, ch.tool, robot.n_platform,
        np.asarray(robot.manipulability_rows, dtype=np.int64), Qf, rcond, want_grad, m, g,
    )
    return lead, m, g


def manipulability(robot: Robot, q: object) -> np.ndarray:
    """M = sqrt(det(A Aᵀ)) of the arm Jacobian A on ``robot.manipulability_rows``.

    Only the arm's columns count (the paper's "manipulator manipulability"); the platform never
    changes it. Computed as the product of A's singular values, so it is exactly 0, not NaN, at a
    singularity.

    Args:
        robot: The kinematic model.
        q: Joint positions (..., n).

    Returns:
        m with the leading shape of ``q`` (a float for a single q).

    Raises:
        InvalidShapeError: if ``q`` does not end in n.
        NonFiniteInputError: if ``q`` holds NaN or inf.
    """
    lead, m, _ = _run(robot, q, False, 1e-12)
    return m.reshape(lead) if lead else m[0]


def manipulability_gradient(robot: Robot, q: object, rcond: float = 1e-12) -> np.ndarray:
    """∂m/∂q (..., n) by eq. 4, m · trace(∂A/∂q_k · A⁺), with the analytic kinematic Hessian.

    Platform translations leave A unchanged, so those entries are 0. At an exact singularity (a
    singular value below ``rcond · σ_max``) the gradient is 0, where m has a kink.

    Raises:
        InvalidShapeError: if ``q`` does not end in n.
        NonFiniteInputError: if ``q`` holds NaN or inf.
    """
    lead, _, g = _run(robot, q, True, rcond)
    return g.reshape(*lead, robot.n)
