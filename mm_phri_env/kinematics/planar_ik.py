"""Closed-form inverse kinematics of the planar robot's 3-link arm."""

from __future__ import annotations

import numpy as np

from mm_phri_env._validation import as_fixed
from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError, check_finite_number
from mm_phri_env.kinematics.robots import Robot

ELBOWS = ("up", "down")


def planar_arm_ik(
    robot: Robot,
    position: object,
    phi: float,
    platform: object = (0.0, 0.0),
    elbow: str = "up",
) -> np.ndarray:
    """Joint positions putting the planar robot's end effector at ``position`` with heading ``phi``.

    The platform stays at ``platform`` = (x, y); only the arm moves. Headings are measured from +x,
    so the straight arm at q = 0 has φ = π/2. ``elbow="up"`` takes the solution with q_R2 < 0.

    Args:
        robot: A robot built by :func:`planar_2p3r`.
        position: End-effector (x, y) [m].
        phi: End-effector heading [rad].
        platform: Platform (x, y) [m].
        elbow: ``"up"`` or ``"down"``.

    Returns:
        q (5,) ordered [platform_y, platform_x, R1, R2, R3].

    Raises:
        InvalidParameterError: if the wrist point is out of the arm's reach or the robot is not
            the planar 2P3R.
        UnknownNameError: on an unknown elbow choice.
    """
    if not isinstance(robot, Robot) or robot.name != "planar_2p3r":
        got = robot.name if isinstance(robot, Robot) else f"{robot!r:.60} ({type(robot).__name__})"
        raise InvalidParameterError(
            f"planar_arm_ik needs the planar_2p3r robot (planar_2p3r()), got {got}")
    if elbow not in ELBOWS:
        raise UnknownNameError("elbow", elbow, ELBOWS)
    l1, l2, l3 = (j.a for j in robot.chain.joints[2:])
    px, py = (float(v) for v in as_fixed("position", position, 2, broadcast=False))
    bx, by = (float(v) for v in as_fixed("platform", platform, 2, broadcast=False))
    phi = check_finite_number("phi", phi)
    wx = px - l3 * np.cos(phi) - bx
    wy = py - l3 * np.sin(phi) - by
    c2 = (wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise InvalidParameterError(
            f"wrist point ({wx + bx:.3f}, {wy + by:.3f}) is out of the arm's reach "
            f"[{abs(l1 - l2):.3f}, {l1 + l2:.3f}] m from the platform at ({bx}, {by})"
        )
    q2 = np.arccos(c2) * (-1.0 if elbow == "up" else 1.0)
    heading1 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    q1 = heading1 - np.pi / 2
    q3 = phi - np.pi / 2 - q1 - q2
    wrap = lambda a: (a + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    return np.array([by, bx, wrap(q1), wrap(q2), wrap(q3)])
