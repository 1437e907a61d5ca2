"""The plant protocol: what executes the resolver's joint velocities.

The environment is typed against :class:`Plant`, never against a simulator. A plant owns the robot's
state: it is put at rest with :meth:`Plant.reset`, receives the person's wrench at the tool
(:meth:`Plant.apply_wrench`, which returns what the wrench transducer reads), is driven with joint
velocities (:meth:`Plant.drive`) and advanced by whole physics steps (:meth:`Plant.step`). The
environment then reads ``q``, ``qdot``, ``ee_pose`` and ``ee_velocity`` once per control period.

Two kinds of plant implement it:

* :class:`~mm_phri_env.sim.kinematic_plant.KinematicPlant`: exact integration of q̇, no simulator
  (the paper's own simulation set-up);
* :class:`~mm_phri_env.sim.mujoco_plant.MujocoPlant` and its robots
  (:class:`~mm_phri_env.sim.mujoco_plant.PlanarPlant`,
  :class:`~mm_phri_env.sim.mobile_ur10e_plant.MobileUR10ePlant`): velocity servos in MuJoCo.

Naming rule of the package: a public method ``name`` validates its input; its twin
``name_unchecked`` trusts the caller (the environment validates the action once where it enters
and then calls the unchecked twins). Periods: ``control_dt`` is the control period [s] (one env
step), ``sim_dt`` the physics step [s]; a control period is a whole number of physics steps.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from mm_phri_env._validation import as_fixed
from mm_phri_env.exceptions import InvalidParameterError, InvalidTypeError, check_positive

if TYPE_CHECKING:
    import mujoco

    from mm_phri_env.kinematics.robots import Robot
    from mm_phri_env.sim.base_models import BaseModel

#: Most physics steps one call of :meth:`Plant.step` takes (the env's MAX_FRAME_SKIP).
MAX_SUBSTEPS = 1000


@runtime_checkable
class Plant(Protocol):
    """What the environment needs of the thing that moves the robot.

    Implementations subclass this protocol explicitly to inherit the validated methods, which
    check their arguments and call the ``*_unchecked`` twins.

    Attributes:
        robot: The kinematic model; joint quantities are ordered like ``robot.joint_names``.
        base_model: How the platform executes its share of q̇.
    """

    robot: Robot
    base_model: BaseModel

    # -- the methods each plant implements -----------------------------------------------------
    def reset(self, q: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Put the robot at rest at ``q`` (n,) and reset the base model with ``rng``."""
        ...

    def apply_wrench_unchecked(self, wrench: np.ndarray) -> np.ndarray:
        """Like :meth:`apply_wrench`, for a finite (n_task,) float64 wrench."""
        ...

    def drive_unchecked(self, qdot: np.ndarray, control_dt: float) -> np.ndarray:
        """Like :meth:`drive`, for a finite (n,) float64 command and a checked period."""
        ...

    def step_unchecked(self, n_substeps: int) -> None:
        """Like :meth:`step`, for a positive int."""
        ...

    @property
    def sim_dt(self) -> float:
        """The physics step [s]."""
        ...

    @property
    def q(self) -> np.ndarray:
        """Joint positions (n,) [m] or [rad] (a copy)."""
        ...

    @property
    def qdot(self) -> np.ndarray:
        """Executed joint velocities (n,) [m/s] or [rad/s] (a copy)."""
        ...

    @property
    def ee_pose(self) -> np.ndarray:
        """End-effector pose in the robot's layout: (x, y, φ) or (x, y, z, qw, qx, qy, qz)."""
        ...

    @property
    def ee_velocity(self) -> np.ndarray:
        """Executed end-effector velocity (n_task,) in the task rows, world axes."""
        ...

    @property
    def base_position(self) -> np.ndarray:
        """Position of the arm's base on the platform (x, y) [m]."""
        ...

    @property
    def warnings_count(self) -> int:
        """Simulator warnings since the last reset (0 for a plant without a simulator)."""
        ...

    def mujoco_scene(self) -> tuple[mujoco.MjModel, mujoco.MjData] | None:
        """The MuJoCo model and data to render, or None for a plant without a scene."""
        ...

    # -- validated entry points, shared by every plant ----------------------------------------
    def apply_wrench(self, wrench: object) -> np.ndarray:
        """The person applies ``wrench`` at the tool; returns what the wrench transducer reads.

        Args:
            wrench: (n_task,) force and torque at the end effector in world axes, on the task
                rows [N], [N·m].

        Returns:
            The transducer's reading (n_task,), in the same axes and units, before the F/T
            signal model (noise, bias, filter) of the environment. An ideal transducer returns
            the wrench itself.

        Raises:
            InvalidShapeError: if ``wrench`` is not (n_task,).
            NonFiniteInputError: if it holds NaN or inf.
        """
        return self.apply_wrench_unchecked(
            as_fixed("wrench", wrench, self.robot.n_task, broadcast=False))

    def drive(self, qdot: object, control_dt: float) -> np.ndarray:
        """Command joint velocities for the next control period.

        Args:
            qdot: Commanded joint velocities (n,) [m/s] or [rad/s].
            control_dt: Length of the control period [s], > 0 (the base model's step).

        Returns:
            The velocity references the plant executes (n,), after the base model and any
            actuator limits.

        Raises:
            InvalidShapeError: if ``qdot`` is not (n,).
            NonFiniteInputError: if it holds NaN or inf.
            InvalidParameterError: if ``control_dt`` is not > 0.
        """
        cmd = as_fixed("qdot", qdot, self.robot.n, broadcast=False)
        return self.drive_unchecked(cmd, check_positive("control_dt", control_dt))

    def step(self, n_substeps: int = 1) -> None:
        """Advance by ``n_substeps`` physics steps of :attr:`sim_dt`.

        Raises:
            InvalidTypeError: if ``n_substeps`` is not an integer.
            InvalidParameterError: if it lies outside [1, :data:`MAX_SUBSTEPS`].
        """
        if isinstance(n_substeps, bool) or not isinstance(n_substeps, int | np.integer):
            raise InvalidTypeError(f"n_substeps must be an integer, got {n_substeps!r}")
        if not 1 <= n_substeps <= MAX_SUBSTEPS:
            raise InvalidParameterError(
                f"n_substeps must lie in [1, {MAX_SUBSTEPS}], got {n_substeps!r}")
        self.step_unchecked(int(n_substeps))
