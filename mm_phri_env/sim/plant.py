"""The MuJoCo plant of the planar robot: velocity servos tracking the resolver's joint velocities."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import mujoco
import numpy as np

from mm_phri_env._validation import as_fixed
from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError, check_positive
from mm_phri_env.sim.base_models import BaseModel, BaseModelSpec, make_base_model

ASSETS_DIR = Path(__file__).parent / "assets"
"""Folder of the MJCF models."""


def _object_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, kind: str, count: int) -> int:
    """Id of the named object; the error lists the names that exist."""
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        raise UnknownNameError(kind, name, [mujoco.mj_id2name(model, obj, i) or "" for i in range(count)])
    return idx


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """``idx`` as a slice when it is a run of consecutive integers, else unchanged."""
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


class PlanarPlant:
    """A thin owner of the MjModel/MjData of a velocity-servoed mobile manipulator.

    Joint velocities commanded with :meth:`apply` go to one velocity servo per joint; the platform
    part first passes through a :class:`~mm_phri_env.sim.base_models.BaseModel` (lag, slip), the arm
    part goes through unchanged. :meth:`step` advances the physics. Every joint quantity is ordered
    like ``robot.joint_names`` of :func:`~mm_phri_env.kinematics.planar_2p3r`, whatever the qpos/dof
    layout of the model.

    After :meth:`reset` and :meth:`step` the derived quantities in ``data`` (site poses, body
    velocities) are refreshed with ``mj_forward``, so the properties always describe the current
    ``q`` and ``qdot``.

    The interface is meant to carry over to other robots: a UR10e plant would change the class
    attributes (scene, joint names, platform size, site names) and return a full pose and twist from
    ``ee_pose`` / ``ee_velocity``; constructor, ``reset``, ``apply``, ``step``, ``q``, ``qdot``,
    ``base_xy`` and ``warnings_count`` would stay as they are.

    Args:
        scene_path: MJCF scene to load; the planar scene in :data:`ASSETS_DIR` if None.
        timestep: Physics timestep [s], > 0; the model's own (0.002 s) if None.
        base_model: Platform execution model, anything :func:`make_base_model` accepts (None: ideal).

    Raises:
        InvalidParameterError: if the scene file does not exist, the timestep is not > 0, or a
            servo drives another joint than its name says.
        UnknownNameError: if a joint, actuator or site the plant needs is missing from the model.
    """

    DEFAULT_SCENE: Path = ASSETS_DIR / "planar_scene.xml"
    JOINT_NAMES: tuple[str, ...] = ("platform_y", "platform_x", "arm_r1", "arm_r2", "arm_r3")
    N_PLATFORM: int = 2
    ACTUATOR_PREFIX: str = "act_"
    EE_SITE: str = "ee_site"
    BASE_SITE: str = "base_site"

    def __init__(
        self,
        scene_path: str | Path | None = None,
        timestep: float | None = None,
        base_model: BaseModelSpec = None,
    ) -> None:
        path = Path(self.DEFAULT_SCENE if scene_path is None else scene_path)
        if not path.is_file():
            raise InvalidParameterError(f"scene file {str(path)!r} does not exist")
        self._model = mujoco.MjModel.from_xml_path(str(path))
        if timestep is not None:
            self._model.opt.timestep = check_positive("timestep", timestep)
        self._data = mujoco.MjData(self._model)
        # an instance is copied, so two plants built from one never share its state
        self.base_model: BaseModel = copy.deepcopy(make_base_model(base_model))

        m = self._model
        joint_ids = [_object_id(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint", m.njnt) for j in self.JOINT_NAMES]
        self._qpos_adr = m.jnt_qposadr[joint_ids].copy()  # (n,)
        self._dof_adr = m.jnt_dofadr[joint_ids].copy()  # (n,)
        self._act_ids = np.array(
            [
                _object_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, self.ACTUATOR_PREFIX + j, "actuator", m.nu)
                for j in self.JOINT_NAMES
            ]
        )
        for name, jid, aid in zip(self.JOINT_NAMES, joint_ids, self._act_ids, strict=True):
            if m.actuator_trntype[aid] != mujoco.mjtTrn.mjTRN_JOINT or m.actuator_trnid[aid, 0] != jid:
                raise InvalidParameterError(f"actuator {self.ACTUATOR_PREFIX + name} must drive joint {name}")
        self._ee_site = _object_id(m, mujoco.mjtObj.mjOBJ_SITE, self.EE_SITE, "site", m.nsite)
        self._base_site = _object_id(m, mujoco.mjtObj.mjOBJ_SITE, self.BASE_SITE, "site", m.nsite)
        limited = m.actuator_ctrllimited[self._act_ids].astype(bool)
        ranges = m.actuator_ctrlrange[self._act_ids]  # (n, 2)
        self._ctrl_lower = np.where(limited, ranges[:, 0], -np.inf)
        self._ctrl_upper = np.where(limited, ranges[:, 1], np.inf)
        self._vel6 = np.zeros(6)
        # index arrays that are runs of consecutive addresses become slices (cheaper per step)
        self._qpos_idx = _as_slice(self._qpos_adr)
        self._dof_idx = _as_slice(self._dof_adr)
        self._act_idx = _as_slice(self._act_ids)
        mujoco.mj_forward(m, self._data)

    # -- commands -------------------------------------------------------------------------------

    def reset(self, q: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Put the robot at rest at ``q`` and reset the base model.

        The whole MjData is reset first (time, warnings, controls), then ``q`` is written and
        ``mj_forward`` run.

        Args:
            q: Joint positions (n,) [m] or [rad], ordered like :attr:`JOINT_NAMES`.
            rng: Generator handed to the base model (None: a fresh unseeded one).

        Raises:
            InvalidShapeError: if ``q`` is not (n,).
            NonFiniteInputError: if ``q`` holds NaN or inf.
        """
        q = as_fixed("q", q, self.n, broadcast=False)
        mujoco.mj_resetData(self._model, self._data)
        self._data.qpos[self._qpos_adr] = q
        self._data.qvel[:] = 0.0
        self._data.ctrl[:] = 0.0
        mujoco.mj_forward(self._model, self._data)
        self.base_model.reset(rng)

    def apply(self, qdot_cmd: np.ndarray, dt_control: float) -> np.ndarray:
        """Set the servo references for the next control step.

        Args:
            qdot_cmd: Commanded joint velocities (n,) [m/s] or [rad/s], ordered like
                :attr:`JOINT_NAMES`.
            dt_control: Length of the control step [s], > 0 (the base model's step).

        Returns:
            The servo references written to ``data.ctrl`` (n,), after the base model and clipping
            to the actuators' control ranges.

        Raises:
            InvalidShapeError: if ``qdot_cmd`` is not (n,).
            NonFiniteInputError: if ``qdot_cmd`` holds NaN or inf.
            InvalidParameterError: if ``dt_control`` is not > 0.
        """
        cmd = as_fixed("qdot_cmd", qdot_cmd, self.n, broadcast=False)
        return self.drive(cmd, check_positive("dt_control", dt_control))

    def drive(self, qdot_cmd: np.ndarray, dt_control: float) -> np.ndarray:
        """Like :meth:`apply`, for a command the caller has already validated (no checks)."""
        cmd = qdot_cmd.copy()
        cmd[: self.N_PLATFORM] = self.base_model(cmd[: self.N_PLATFORM], dt_control)
        ctrl = np.minimum(np.maximum(cmd, self._ctrl_lower), self._ctrl_upper)
        self._data.ctrl[self._act_idx] = ctrl
        return ctrl

    def step(self, n_substeps: int = 1) -> None:
        """Advance the physics by ``n_substeps`` timesteps, then refresh the derived quantities.

        Raises:
            InvalidParameterError: if ``n_substeps`` is not a positive integer.
        """
        if int(n_substeps) != n_substeps or n_substeps < 1:
            raise InvalidParameterError(f"n_substeps must be a positive integer, got {n_substeps!r}")
        m, d = self._model, self._data
        for _ in range(int(n_substeps)):
            mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)

    # -- state ----------------------------------------------------------------------------------

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data."""
        return self._data

    @property
    def timestep(self) -> float:
        """Physics timestep [s]."""
        return float(self._model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self._data.time)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.JOINT_NAMES)

    @property
    def q(self) -> np.ndarray:
        """Joint positions (n,) [m] or [rad], a copy."""
        return self._data.qpos[self._qpos_idx].copy()

    @property
    def qdot(self) -> np.ndarray:
        """Joint velocities (n,) [m/s] or [rad/s], a copy."""
        return self._data.qvel[self._dof_idx].copy()

    @property
    def ee_pose(self) -> np.ndarray:
        """End-effector (x [m], y [m], φ [rad]) from ``ee_site``, φ = atan2(R[1, 0], R[0, 0])."""
        pos = self._data.site_xpos[self._ee_site]
        R = self._data.site_xmat[self._ee_site]  # (9,), row-major
        return np.array([pos[0], pos[1], math.atan2(R[3], R[0])])

    @property
    def ee_velocity(self) -> np.ndarray:
        """End-effector (vx [m/s], vy [m/s], ωz [rad/s]) of ``ee_site`` in world axes.

        Equal to ``robot.task_jacobian(q) @ qdot``.
        """
        vel = self._vel6  # (ωx, ωy, ωz, vx, vy, vz), a reused buffer
        mujoco.mj_objectVelocity(self._model, self._data, mujoco.mjtObj.mjOBJ_SITE, self._ee_site, vel, 0)
        return vel[[3, 4, 2]]

    @property
    def base_xy(self) -> np.ndarray:
        """Arm base position (x, y) [m] from ``base_site``."""
        return self._data.site_xpos[self._base_site, :2].copy()

    @property
    def warnings_count(self) -> int:
        """Total number of MuJoCo warnings raised since the last reset."""
        return int(sum(w.number for w in self._data.warning))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(timestep={self.timestep}, base_model={self.base_model!r})"
