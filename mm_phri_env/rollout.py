"""Kinematic roll-outs: follow a reference through the admittance and a resolver, without MuJoCo.

This is the paper's own simulation set-up (joint velocities integrated exactly, no plant), used by
the demo and by tests that need the resolver's behaviour alone. The MuJoCo environments add the
plant on top of the same data path.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mm_phri_env.control.admittance import AdmittanceController, AdmittanceParams
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.redundancy.base import Resolver
from mm_phri_env.tasks.trajectories import Reference


class Rollout(NamedTuple):
    """Per-step logs of a kinematic roll-out (T steps).

    Attributes:
        q: Joint positions (T + 1, n).
        qdot: Joint velocities (T, n).
        manipulability: m per step (T,).
        gamma: γ per step (T,).
        wrench: Operator wrench per step (T, n_task).
        ee: End-effector task pose per step (T + 1, n_task).
    """

    q: np.ndarray
    qdot: np.ndarray
    manipulability: np.ndarray
    gamma: np.ndarray
    wrench: np.ndarray
    ee: np.ndarray


def task_pose(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The task coordinates of the end effector: planar (x, y, φ); spatial (x, y, z, rx, ry, rz).

    For the spatial case the rotation part is the rotation vector of the end-effector frame.
    """
    T = robot.fk(q)
    if robot.task_rows == (0, 1, 5):
        return np.stack([T[..., 0, 3], T[..., 1, 3], np.arctan2(T[..., 1, 0], T[..., 0, 0])], -1)
    from scipy.spatial.transform import Rotation

    R = T[..., :3, :3].reshape(-1, 3, 3)
    rv = Rotation.from_matrix(R).as_rotvec().reshape(*T.shape[:-2], 3)
    return np.concatenate([T[..., :3, 3], rv], axis=-1)


def kinematic_rollout(
    robot: Robot,
    resolver: Resolver,
    reference: Reference,
    q0: np.ndarray,
    dt: float,
    position_gain: float = 2.0,
    admittance: AdmittanceParams | None = None,
) -> Rollout:
    """Push the end effector along ``reference`` through an admittance and the resolver.

    At each step the simulated operator picks the wrench that makes the admittance reach the
    reference velocity plus ``position_gain`` times the pose error in one period; the resolver
    turns the resulting task velocity into q̇, which is integrated exactly (q += q̇ dt).

    Returns:
        The :class:`Rollout` logs.
    """
    adm = AdmittanceController(admittance or AdmittanceParams.table3("planar"
                               if robot.n_task == 3 else "spatial"), dt)
    steps = reference.pose.shape[0] - 1
    q = np.array(q0, dtype=np.float64)
    out_q = np.empty((steps + 1, robot.n))
    out_qd = np.empty((steps, robot.n))
    out_m = np.empty(steps)
    out_g = np.empty(steps)
    out_w = np.empty((steps, robot.n_task))
    out_ee = np.empty((steps + 1, robot.n_task))
    out_q[0] = q
    out_ee[0] = task_pose(robot, q)
    for k in range(steps):
        err = reference.pose[k + 1] - out_ee[k]
        if robot.n_task == 3:
            err[2] = (err[2] + np.pi) % (2 * np.pi) - np.pi
        wrench = adm.wrench_for(reference.velocity[k + 1] + position_gain * err)
        xdot = adm.step(wrench)
        sol = resolver.solve(q, xdot)
        q = q + sol.qdot * dt
        out_q[k + 1] = q
        out_qd[k] = sol.qdot
        out_m[k] = sol.manipulability
        out_g[k] = sol.gamma
        out_w[k] = wrench
        out_ee[k + 1] = task_pose(robot, q)
    return Rollout(out_q, out_qd, out_m, out_g, out_w, out_ee)
