"""MuJoCo plants: velocity servos tracking the resolver's joint velocities.

:class:`MujocoPlant` is a thin owner of an MjModel/MjData in which every joint of a
:class:`~mm_phri_env.kinematics.robots.Robot` has a velocity servo named ``act_<joint>`` and the
end effector and the arm's base are the sites ``ee_site`` and ``base_site``. Everything about the
particular robot comes from the robot (joint names, platform size, pose layout) and the scene file;
:class:`PlanarPlant` is the paper's planar robot in its scene.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from mm_phri_env._validation import as_fixed, check_rng
from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError, check_positive
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.sim.base_models import BaseKernel, BaseModel, BaseModelSpec
from mm_phri_env.sim.base_registry import make_base_model
from mm_phri_env.sim.plant import Plant

ASSETS_DIR = Path(__file__).parent / "assets"
"""Folder of the MJCF models."""


def object_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, kind: str, count: int) -> int:
    """Id of the named MuJoCo object; the error lists the names that exist.

    Raises:
        UnknownNameError: if the model has no such object.
    """
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        raise UnknownNameError(kind, name, [mujoco.mj_id2name(model, obj, i) or "" for i in range(count)])
    return idx


def as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """``idx`` as a slice when it is a run of consecutive integers, else unchanged."""
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


#: Parsed scenes by (path, the modification times and sizes of the XML files beside it).
_SCENES: dict[tuple, mujoco.MjModel] = {}


def _scene_key(path: Path) -> tuple:
    """The scene cache's key of the resolved scene file ``path`` (see :func:`load_model`)."""
    stamp = tuple((f.name, f.stat().st_mtime_ns, f.stat().st_size)
                  for f in sorted(path.parent.glob("*.xml")))
    return (str(path), stamp)


def load_model(path: str | Path) -> mujoco.MjModel:
    """A fresh ``MjModel`` of the scene file ``path``: a copy of the one parsed at the first call.

    Parsing a scene takes 20–40 ms, and a vector env of 256 robots builds 256 plants; copying a
    parsed model (``mj_copyModel``) gives the same model in a fifth of that. The cache follows the
    XML files in the scene's folder (the package's scenes and every file they include lie there):
    one that changed on disk is parsed afresh. A mesh, a texture or an included file elsewhere is
    not watched; a scene of one's own that uses them is re-read in a new process.
    """
    return _load_scene(path)[0]


def _load_scene(path: str | Path) -> tuple[mujoco.MjModel, tuple]:
    """:func:`load_model`'s model and the cache's key of the scene it copies."""
    key = _scene_key(Path(path).resolve())
    model = _SCENES.get(key)
    if model is None:
        model = _SCENES[key] = mujoco.MjModel.from_xml_path(key[0])
    return copy.copy(model), key


class PlantKernel(NamedTuple):
    """A MuJoCo plant's settings as the compiled step takes them (:meth:`MujocoPlant.kernel_settings`).

    The joints' ``qpos``/``qvel`` addresses, the servos' actuator ids and control limits, the end
    effector's site and its task rows of MuJoCo's 6-D velocity, whether a step ends with the
    acceleration stage; the F/T transducer (``ft_ids``: F/T site, tool body, force and torque
    sensor addresses; ``weight``: the tool's weight [N]) and the drawn wheels (module and wheel
    body ids, wheel radius), both off on the planar plant.
    """

    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    act_ids: np.ndarray
    ctrl_lower: np.ndarray
    ctrl_upper: np.ndarray
    ee_site: int
    vel_rows: np.ndarray
    acc_stage: bool
    transducer: bool
    ft_ids: np.ndarray
    weight: np.ndarray
    module_ids: np.ndarray
    wheel_ids: np.ndarray
    wheel_radius: float


class PlantBuffers(NamedTuple):
    """The MuJoCo arrays one plant's compiled step reads and writes, and its model and data addresses."""

    qpos: np.ndarray
    qvel: np.ndarray
    site_xpos: np.ndarray
    site_xmat: np.ndarray
    xipos: np.ndarray
    sensordata: np.ndarray
    xfrc_applied: np.ndarray
    ctrl: np.ndarray
    body_quat: np.ndarray
    model_address: int
    data_address: int


_NO_IDS = np.zeros(0, dtype=np.int64)


class MujocoPlant(Plant):
    """A velocity-servoed mobile manipulator in MuJoCo.

    Joint velocities commanded with :meth:`drive` go to one velocity servo per joint; the platform
    part first passes through a :class:`~mm_phri_env.sim.base_models.BaseModel` (lag, slip, swerve
    steering), the arm part goes through unchanged. :meth:`step` advances the physics. Every joint
    quantity is ordered like ``robot.joint_names``, whatever the qpos/dof layout of the model.

    After :meth:`reset` and :meth:`step` the position- and velocity-dependent quantities in ``data``
    (site poses, body velocities, and sensors) describe the current ``q`` and ``qdot``, so the
    properties always do. :meth:`step` relies on that: its first physics step reuses them
    (``mj_step2``), and it ends with ``mj_step1``, or ``mj_forward`` when the model has
    acceleration-stage sensors (the UR10e's F/T sensor); the sequence gives bitwise the states of
    plain ``mj_step`` calls followed by ``mj_forward``. Edit ``data.qpos`` or ``data.qvel`` only
    through :meth:`reset` (or call ``mujoco.mj_forward`` after editing them).

    Args:
        robot: The kinematic model the scene implements.
        scene_path: MJCF scene to load.
        sim_dt: Physics step [s], > 0; the model's own if None.
        base_model: Platform execution model, anything :func:`make_base_model` accepts (None: ideal).
            An instance is copied, so two plants never share its state.

    Raises:
        InvalidParameterError: if the scene file does not exist, ``sim_dt`` is not > 0, or a servo
            drives another joint than its name says.
        UnknownNameError: if a joint, actuator or site the plant needs is missing from the model.
    """

    #: Whether the plant writes its MjModel as it runs (the UR10e poses its drawn wheels there).
    #: Only a class that says False in its own body can share a model (:meth:`share_model`): a
    #: subclass of one's own may write it, so it does not inherit the permission.
    WRITES_MODEL: bool = True

    ACTUATOR_PREFIX: str = "act_"
    EE_SITE: str = "ee_site"
    BASE_SITE: str = "base_site"

    def __init__(
        self,
        robot: Robot,
        scene_path: str | Path,
        sim_dt: float | None = None,
        base_model: BaseModelSpec = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidParameterError(f"robot must be a Robot, got {type(robot).__name__}")
        self.robot = robot
        path = Path(scene_path)
        if not path.is_file():
            raise InvalidParameterError(f"scene file {str(path)!r} does not exist")
        self._model, self._scene = _load_scene(path)
        if sim_dt is not None:
            sim_dt = check_positive("sim_dt", sim_dt)
            if not 1e-5 <= sim_dt <= 0.05:
                raise InvalidParameterError(f"sim_dt must lie in [1e-05, 0.05] s, got {sim_dt!r}")
            self._model.opt.timestep = sim_dt
        self._data = mujoco.MjData(self._model)
        self.base_model: BaseModel = copy.deepcopy(make_base_model(base_model))
        self._n_platform = robot.n_platform
        self._layout = robot.pose_layout

        m = self._model
        names = robot.joint_names
        joint_ids = [object_id(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint", m.njnt) for j in names]
        self._qpos_adr = m.jnt_qposadr[joint_ids].copy()  # (n,)
        self._dof_adr = m.jnt_dofadr[joint_ids].copy()  # (n,)
        self._act_ids = np.array([
            object_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, self.ACTUATOR_PREFIX + j, "actuator", m.nu)
            for j in names
        ])
        for name, jid, aid in zip(names, joint_ids, self._act_ids, strict=True):
            if m.actuator_trntype[aid] != mujoco.mjtTrn.mjTRN_JOINT or m.actuator_trnid[aid, 0] != jid:
                raise InvalidParameterError(f"actuator {self.ACTUATOR_PREFIX + name} must drive joint {name}")
        self._ee_site = object_id(m, mujoco.mjtObj.mjOBJ_SITE, self.EE_SITE, "site", m.nsite)
        self._base_site = object_id(m, mujoco.mjtObj.mjOBJ_SITE, self.BASE_SITE, "site", m.nsite)
        limited = m.actuator_ctrllimited[self._act_ids].astype(bool)
        ranges = m.actuator_ctrlrange[self._act_ids]  # (n, 2)
        self._ctrl_lower = np.where(limited, ranges[:, 0], -np.inf)
        self._ctrl_upper = np.where(limited, ranges[:, 1], np.inf)
        self._vel6 = np.zeros(6)
        self._quat = np.zeros(4)
        # the task rows of (ωx, ωy, ωz, vx, vy, vz), MuJoCo's order of a 6-D velocity
        self._vel_rows = np.array([(r + 3) % 6 for r in robot.task_rows])
        # index arrays that are runs of consecutive addresses become slices (cheaper per step)
        self._qpos_idx = as_slice(self._qpos_adr)
        self._dof_idx = as_slice(self._dof_adr)
        self._act_idx = as_slice(self._act_ids)
        # how a step ends: the acceleration stage too only where a sensor needs it
        self._acc_stage = bool(np.any(m.sensor_needstage == mujoco.mjtStage.mjSTAGE_ACC))
        mujoco.mj_forward(m, self._data)

    def share_model(self, other: MujocoPlant) -> bool:
        """Step on ``other``'s MjModel from now on, in place of this plant's own copy of it.

        MuJoCo's physics only reads the model, so plants of one scene and timestep can share one,
        and a vector env of some hundred robots then keeps one model in the cache instead of a
        copy per robot (about 2 µs of a planar robot's 15 µs of physics per control step, and
        0.8 MB a robot). The plant gets a new MjData of the shared model holding its state
        (``mjSTATE_INTEGRATION``, then ``mj_forward``), so it goes on bit for bit as before.

        Refused (False, nothing changed) unless both plants are of one class that declares
        ``WRITES_MODEL = False`` in its own body, loaded the same scene file (the same file
        stamps) and run the same timestep. Whoever edits one of the shared models edits it for
        every plant that shares it.
        """
        cls = type(self)
        if (type(other) is not cls or cls.__dict__.get("WRITES_MODEL", True)
                or other._scene != self._scene
                or other._model.opt.timestep != self._model.opt.timestep):
            return False
        if other._model is self._model:
            return True
        m, old = other._model, self._data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self._model, spec))
        mujoco.mj_getState(self._model, old, state, spec)
        self._model, self._data = m, mujoco.MjData(m)
        mujoco.mj_setState(m, self._data, state, spec)
        mujoco.mj_forward(m, self._data)
        return True

    @staticmethod
    def _robot_or_default(robot: Robot | None, factory: Any, plant: str) -> Robot:
        """``robot``, or ``factory()`` when None; refused unless it is the robot the scene models."""
        default = factory()
        if robot is None:
            return default
        if not isinstance(robot, Robot) or robot.name != default.name:
            raise InvalidParameterError(f"{plant} needs the {default.name} robot, got {robot!r}")
        return robot

    # -- commands -------------------------------------------------------------------------------

    def reset(self, q: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Put the robot at rest at ``q`` and reset the base model.

        The whole MjData is reset first (time, warnings, controls), then ``q`` is written and
        ``mj_forward`` run.

        Args:
            q: Joint positions (n,) [m] or [rad], ordered like ``robot.joint_names``.
            rng: Generator handed to the base model (None: a fresh unseeded one).

        Raises:
            InvalidShapeError: if ``q`` is not (n,).
            NonFiniteInputError: if ``q`` holds NaN or inf.
        """
        q = as_fixed("q", q, self.robot.n, broadcast=False)
        mujoco.mj_resetData(self._model, self._data)
        self._data.qpos[self._qpos_adr] = q
        self._data.qvel[:] = 0.0
        self._data.ctrl[:] = 0.0
        mujoco.mj_forward(self._model, self._data)
        self.base_model.reset(check_rng("rng", rng))

    def apply_wrench_unchecked(self, wrench: np.ndarray) -> np.ndarray:
        """An ideal transducer: the reading is the wrench (the servos are stiff; no force is applied)."""
        return wrench.copy()

    def drive_unchecked(self, qdot: np.ndarray, control_dt: float) -> np.ndarray:
        """Like :meth:`drive`, for a command the caller has already validated (no checks)."""
        cmd = qdot.copy()
        npf = self._n_platform
        cmd[:npf] = self.base_model.step_unchecked(cmd[:npf], control_dt)
        ctrl = np.minimum(np.maximum(cmd, self._ctrl_lower), self._ctrl_upper)
        self._data.ctrl[self._act_idx] = ctrl
        return ctrl

    # -- what the compiled step takes -----------------------------------------------------------
    def kernel_settings(self) -> PlantKernel:
        """This plant's settings for the compiled step (fixed for the plant's life)."""
        i64 = np.int64
        return PlantKernel(
            np.asarray(self._qpos_adr, dtype=i64), np.asarray(self._dof_adr, dtype=i64),
            np.asarray(self._act_ids, dtype=i64), np.array(self._ctrl_lower, dtype=np.float64),
            np.array(self._ctrl_upper, dtype=np.float64), int(self._ee_site),
            np.asarray(self._vel_rows, dtype=i64), self._acc_stage, False,
            np.zeros(4, dtype=i64), np.zeros(3), _NO_IDS, _NO_IDS, 1.0)

    def base_kernel(self, control_dt: float) -> BaseKernel | None:
        """The base model's :class:`BaseKernel` for this plant's drive, or None (it runs in Python)."""
        return self.base_model.kernel_settings(control_dt, self._n_platform)

    def kernel_buffers(self) -> PlantBuffers:
        """The MuJoCo arrays of this plant's data (fixed for the MjData's life) and its addresses."""
        d = self._data
        return PlantBuffers(d.qpos, d.qvel, d.site_xpos, d.site_xmat, d.xipos, d.sensordata,
                            d.xfrc_applied, d.ctrl, self._model.body_quat,
                            int(self._model._address), int(d._address))

    def kernel_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The transducer's tare (6,) and the drawn wheels' pose, updated by the step (empty here)."""
        return np.zeros(0), np.zeros(0)

    def step_unchecked(self, n_substeps: int) -> None:
        """Like :meth:`step`, for a positive int (no checks)."""
        m, d = self._model, self._data
        # the state's position and velocity stages are current (see the class docstring), so
        # the first physics step needs only its second half
        mujoco.mj_step2(m, d)
        if n_substeps > 1:
            mujoco.mj_step(m, d, n_substeps - 1)
        if self._acc_stage:
            mujoco.mj_forward(m, d)
        else:
            mujoco.mj_step1(m, d)

    # -- state ----------------------------------------------------------------------------------

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data."""
        return self._data

    def mujoco_scene(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The MuJoCo model and data to render."""
        return self._model, self._data

    @property
    def sim_dt(self) -> float:
        """Physics step [s]."""
        return float(self._model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self._data.time)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n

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
        """End-effector pose of ``ee_site`` in the robot's layout.

        Planar: (x [m], y [m], φ [rad]) with φ = atan2(R[1, 0], R[0, 0]). Spatial: the position
        [m] and the unit quaternion (w, x, y, z) with w ≥ 0.
        """
        pos = self._data.site_xpos[self._ee_site]
        R = self._data.site_xmat[self._ee_site]  # (9,), row-major
        if self._layout == "planar":
            return np.array([pos[0], pos[1], math.atan2(R[3], R[0])])
        quat = self._quat
        mujoco.mju_mat2Quat(quat, R)
        if quat[0] < 0.0:
            quat = -quat
        return np.concatenate([pos, quat])

    @property
    def ee_velocity(self) -> np.ndarray:
        """End-effector velocity of ``ee_site`` on the task rows, world axes.

        Planar (vx, vy, ωz), spatial (vx, vy, vz, ωx, ωy, ωz) [m/s], [rad/s]; equal to
        ``robot.task_jacobian(q) @ qdot``.
        """
        vel = self._vel6  # (ωx, ωy, ωz, vx, vy, vz), a reused buffer
        mujoco.mj_objectVelocity(self._model, self._data, mujoco.mjtObj.mjOBJ_SITE, self._ee_site, vel, 0)
        return vel[self._vel_rows]

    @property
    def base_position(self) -> np.ndarray:
        """Arm base position (x, y) [m] from ``base_site``."""
        return self._data.site_xpos[self._base_site, :2].copy()

    @property
    def warnings_count(self) -> int:
        """Total number of MuJoCo warnings raised since the last reset."""
        return int(sum(w.number for w in self._data.warning))

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(robot={self.robot.name!r}, sim_dt={self.sim_dt}, "
                f"base_model={self.base_model!r})")


class PlanarPlant(MujocoPlant):
    """The paper's planar 2P3R robot in ``planar_scene.xml``.

    Args:
        scene_path: MJCF scene to load; the planar scene in :data:`ASSETS_DIR` if None.
        sim_dt: Physics step [s], > 0; the model's own (0.002 s) if None.
        base_model: Platform execution model, anything :func:`make_base_model` accepts (None: ideal).
        robot: The kinematic model; ``planar_2p3r()`` if None (pass one to choose its
            manipulability rows or speed limits).

    Raises:
        InvalidParameterError: as :class:`MujocoPlant`, or if ``robot`` is not the planar robot.
    """

    DEFAULT_SCENE: Path = ASSETS_DIR / "planar_scene.xml"
    WRITES_MODEL = False

    def __init__(
        self,
        scene_path: str | Path | None = None,
        sim_dt: float | None = None,
        base_model: BaseModelSpec = None,
        robot: Robot | None = None,
    ) -> None:
        from mm_phri_env.kinematics.robots import planar_2p3r

        robot = self._robot_or_default(robot, planar_2p3r, "PlanarPlant")
        super().__init__(robot, self.DEFAULT_SCENE if scene_path is None else scene_path, sim_dt,
                         base_model)
