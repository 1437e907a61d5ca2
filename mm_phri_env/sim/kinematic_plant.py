"""A plant without a simulator: joint velocities integrated exactly, as in the paper's simulations."""

from __future__ import annotations

import copy

import numpy as np

from mm_phri_env._validation import as_fixed, check_rng
from mm_phri_env.exceptions import InvalidParameterError, check_positive
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.sim.base_models import BaseModel, BaseModelSpec
from mm_phri_env.sim.base_registry import make_base_model
from mm_phri_env.sim.plant import Plant


class KinematicPlant(Plant):
    """Exact integration of the commanded joint velocities, no dynamics and no MuJoCo.

    The command of a control period (after the base model for the platform part) is held
    constant, so ``q ← q + q̇ · n · sim_dt`` over ``n`` physics steps is exact. The end-effector pose
    and velocity come from the robot's DH model; the wrench transducer is ideal. This is the
    paper's own simulation set-up; with ``base_model="ideal"`` the arm and platform execute their
    commands exactly.

    Args:
        robot: The kinematic model.
        sim_dt: Integration step [s], > 0 (a control period must be a whole number of them).
        base_model: Platform execution model, anything :func:`make_base_model` accepts (None: ideal).
            An instance is copied.

    Raises:
        InvalidParameterError: if ``robot`` is not a Robot or ``sim_dt`` is not > 0.
    """

    def __init__(self, robot: Robot, sim_dt: float = 0.002, base_model: BaseModelSpec = None) -> None:
        if not isinstance(robot, Robot):
            raise InvalidParameterError(f"robot must be a Robot, got {type(robot).__name__}")
        self.robot = robot
        self._sim_dt = check_positive("sim_dt", sim_dt)
        if self._sim_dt > 1.0:
            raise InvalidParameterError(f"sim_dt must lie in (0, 1] s, got {sim_dt!r}")
        self.base_model: BaseModel = copy.deepcopy(make_base_model(base_model))
        self._q = robot.home_q.copy()
        self._qdot = np.zeros(robot.n)
        self._n_platform = robot.n_platform
        self._update()

    def _update(self) -> None:
        self._pose = self.robot.task_pose(self._q)
        self._J = self.robot.task_jacobian(self._q)
        self._base = self.robot.base_position(self._q)

    def reset(self, q: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Put the robot at rest at ``q`` (n,) and reset the base model.

        Raises:
            InvalidShapeError: if ``q`` is not (n,).
            NonFiniteInputError: if ``q`` holds NaN or inf.
        """
        self._q = as_fixed("q", q, self.robot.n, broadcast=False).copy()
        self._qdot = np.zeros(self.robot.n)
        self.base_model.reset(check_rng("rng", rng))
        self._update()

    def apply_wrench_unchecked(self, wrench: np.ndarray) -> np.ndarray:
        """An ideal transducer: the reading is the wrench."""
        return wrench.copy()

    def drive_unchecked(self, qdot: np.ndarray, control_dt: float) -> np.ndarray:
        """Hold ``qdot`` (the platform part through the base model) for the next steps."""
        cmd = qdot.copy()
        npf = self._n_platform
        cmd[:npf] = self.base_model.step_unchecked(cmd[:npf], control_dt)
        self._qdot = cmd
        return cmd.copy()

    def step_unchecked(self, n_substeps: int) -> None:
        """Integrate the held q̇ over ``n_substeps`` steps of ``sim_dt``."""
        self._q = self._q + self._qdot * (n_substeps * self._sim_dt)
        self._update()

    @property
    def sim_dt(self) -> float:
        """Integration step [s]."""
        return self._sim_dt

    @property
    def q(self) -> np.ndarray:
        """Joint positions (n,), a copy."""
        return self._q.copy()

    @property
    def qdot(self) -> np.ndarray:
        """Executed joint velocities (n,), a copy."""
        return self._qdot.copy()

    @property
    def ee_pose(self) -> np.ndarray:
        """End-effector pose in the robot's layout (``robot.task_pose(q)``)."""
        return self._pose.copy()

    @property
    def ee_velocity(self) -> np.ndarray:
        """End-effector velocity on the task rows, ``robot.task_jacobian(q) @ qdot``."""
        return self._J @ self._qdot

    @property
    def base_position(self) -> np.ndarray:
        """Arm base position (x, y) [m]."""
        return self._base[:2].copy()

    @property
    def warnings_count(self) -> int:
        """Always 0: there is no simulator to warn."""
        return 0

    def mujoco_scene(self) -> None:
        """None: a kinematic plant has no scene to render."""
        return None

    def __repr__(self) -> str:
        return (f"KinematicPlant(robot={self.robot.name!r}, sim_dt={self._sim_dt}, "
                f"base_model={self.base_model!r})")
