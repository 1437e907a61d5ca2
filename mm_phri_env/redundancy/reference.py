"""A plain-numpy reference of the whole PG solve, written for reading and checking, not speed.

Every step is the paper's equation written straight, with ``numpy.linalg.pinv`` for each
pseudoinverse. The test-suite checks the compiled resolvers against it, and
``scripts/benchmark.py`` uses it as the naive baseline.
"""

from __future__ import annotations

import numpy as np

from mm_phri_env.kinematics.robots import Robot


def reference_kinematics(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """FK (4, 4), Jacobian (6, n) and Hessian (n, 6, n) of one configuration, in numpy."""
    ch = robot.chain
    T = ch.base.copy()
    axes, origins = [], []
    for i, joint in enumerate(ch.joints):
        axes.append(T[:3, 2].copy())
        origins.append(T[:3, 3].copy())
        theta = joint.theta + (0.0 if joint.kind == "prismatic" else q[i])
        d = joint.d + (q[i] if joint.kind == "prismatic" else 0.0)
        ct, st = np.cos(theta), np.sin(theta)
        ca, sa = np.cos(joint.alpha), np.sin(joint.alpha)
        A = np.array([[ct, -st * ca, st * sa, joint.a * ct],
                      [st, ct * ca, -ct * sa, joint.a * st],
                      [0.0, sa, ca, d],
                      [0.0, 0.0, 0.0, 1.0]])
        T = T @ A
    T = T @ ch.tool
    n = ch.n
    J = np.zeros((6, n))
    for i, joint in enumerate(ch.joints):
        if joint.kind == "prismatic":
            J[:3, i] = axes[i]
        else:
            J[:3, i] = np.cross(axes[i], T[:3, 3] - origins[i])
            J[3:, i] = axes[i]
    H = np.zeros((n, 6, n))
    for k in range(n):
        for i in range(n):
            if k <= i and ch.joints[k].kind == "revolute":
                H[k, :3, i] = np.cross(axes[k], J[:3, i])
                H[k, 3:, i] = np.cross(axes[k], J[3:, i])
            elif k > i and ch.joints[i].kind == "revolute":
                H[k, :3, i] = np.cross(axes[i], J[:3, k])
    return T, J, H


def reference_solve(
    robot: Robot,
    q: np.ndarray,
    xdot: np.ndarray,
    *,
    beta: float | None,
    tau: float | None,
    m_a: float = 1e-5,
    gamma_min: float = 1e-6,
    secondary: str | None = "simple",
    epsilon: float = 1e-3,
    secondary_gain: float = 1.0,
    dynamic_threshold: float = 0.4,
) -> tuple[np.ndarray, float, float]:
    """One PG (or, with ``beta=None``, MPP) solve in numpy.

    Returns:
        (qdot (n,), manipulability, gamma).
    """
    _, J6, H6 = reference_kinematics(robot, np.asarray(q, dtype=np.float64))
    n_p = robot.n_platform
    rows = list(robot.manipulability_rows)
    J = J6[list(robot.task_rows)]
    A = J6[rows, n_p:]
    m = float(np.sqrt(max(np.linalg.det(A @ A.T), 0.0)))
    if beta is None:
        return np.linalg.pinv(J) @ xdot, m, 0.5
    assert tau is not None, "PG needs tau"
    gamma = float(np.clip(beta ** ((m - m_a) / tau), gamma_min, 1 - gamma_min))
    w = np.r_[np.full(n_p, 1 - gamma), np.full(robot.n_arm, gamma)]
    s = 1 / np.sqrt(w)
    qdot = s * (np.linalg.pinv(J * s) @ xdot)  # eq. 5 applied to ẋ
    if secondary is None or secondary_gain == 0:
        return qdot, m, gamma
    A_pinv = np.linalg.pinv(A, rcond=1e-12)
    grad = np.array([m * np.trace(H6[k][rows, n_p:] @ A_pinv) for k in range(robot.n)])  # eq. 4
    if secondary == "dynamic" and gamma < dynamic_threshold:
        wm = np.full(robot.n, gamma)
    else:
        wm = np.r_[np.ones(n_p), np.full(robot.n_arm, epsilon)]
    sm = 1 / np.sqrt(wm)
    Jwm_pinv = sm[:, None] * np.linalg.pinv(J * sm)
    qdot = qdot + (np.eye(robot.n) - Jwm_pinv @ J) @ (secondary_gain * grad)  # eq. 3
    return qdot, m, gamma
