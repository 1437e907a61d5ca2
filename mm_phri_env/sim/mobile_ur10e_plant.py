"""The MuJoCo plant of the paper's physical system: a UR10e with a wrist F/T sensor on a swerve base.

The person's wrench is applied to the tool body in MuJoCo and read back through the flange's
force-torque sensor (MuJoCo ``force`` and ``torque`` sensors on ``ft_site``), as on the real robot.
The sensors read the wrench W that the wrist exerts on the tool, in the site frame R. With the tool
at rest, W balances the applied world force F and torque T (at the sensor point p) and the tool's
weight m g (centre of mass c):

    R · ft_force  = −F − m g
    R · ft_torque = −T − (c − p) × m g

The plant undoes the rotation and removes the tool's weight (the compensation a UR10e's controller
performs with its payload settings), then subtracts the reading it took at rest after the reset
(taring the sensor). What remains is the applied wrench plus the tool's inertial forces, m a and
the change of its angular momentum, which are small at hand-guiding accelerations.

The swerve modules are drawn from the base model's state: with a
:class:`~mm_phri_env.sim.swerve.SwerveBase` each module shows its own steering angle and wheel
speed; with another base model the wheels point along the executed platform velocity. They have no
joints: every control step the plant writes the module bodies' and wheel bodies' ``body_quat`` in
its own MjModel (the steering angle, and the spin integrated over the period), so the drawn wheels
cost the physics nothing and change nothing the slides feel (each module's centre of mass lies on
its steering axis and its wheel's on the axle).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
from numba import njit

from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.sim.base_models import SWERVE_KIND, BaseKernel, BaseModelSpec
from mm_phri_env.sim.mujoco_plant import ASSETS_DIR, MujocoPlant, PlantKernel, object_id

#: Module names in the MJCF (front-left, front-right, rear-left, rear-right).
MODULES = ("fl", "fr", "rl", "rr")


class MobileUR10ePlant(MujocoPlant):
    """The UR10e on its swerve base in ``mobile_ur10e_scene.xml``.

    Args:
        scene_path: MJCF scene to load; the UR10e scene in :data:`ASSETS_DIR` if None.
        sim_dt: Physics step [s], > 0; the model's own (0.002 s) if None.
        base_model: Platform execution model, anything
            :func:`~mm_phri_env.sim.base_models.make_base_model` accepts (None: ideal).
        robot: The kinematic model; ``mobile_ur10e()`` if None (pass one to choose its
            manipulability rows or speed limits; it must have no yaw joint and the model's 0.75 m
            mount).

    Raises:
        InvalidParameterError: as :class:`MujocoPlant`, or if ``robot`` is not the UR10e without yaw.
        UnknownNameError: if the tool body, F/T site or sensors are missing from the scene.
    """

    DEFAULT_SCENE: Path = ASSETS_DIR / "mobile_ur10e_scene.xml"
    TOOL_BODY = "tool"
    FT_SITE = "ft_site"

    def __init__(
        self,
        scene_path: str | Path | None = None,
        sim_dt: float | None = None,
        base_model: BaseModelSpec = None,
        robot: Robot | None = None,
    ) -> None:
        from mm_phri_env.kinematics.robots import mobile_ur10e

        robot = self._robot_or_default(robot, mobile_ur10e, "MobileUR10ePlant")
        super().__init__(robot, self.DEFAULT_SCENE if scene_path is None else scene_path, sim_dt,
                         base_model)
        m = self._model
        self._tool = object_id(m, mujoco.mjtObj.mjOBJ_BODY, self.TOOL_BODY, "body", m.nbody)
        self._ft_site = object_id(m, mujoco.mjtObj.mjOBJ_SITE, self.FT_SITE, "site", m.nsite)
        f_id = object_id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force", "sensor", m.nsensor)
        t_id = object_id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque", "sensor", m.nsensor)
        self._f_adr = int(m.sensor_adr[f_id])
        self._t_adr = int(m.sensor_adr[t_id])
        self._tool_mass = float(m.body_subtreemass[self._tool])
        self._weight = self._tool_mass * m.opt.gravity.copy()  # (3,) [N], world
        self._module_bodies = np.array([
            object_id(m, mujoco.mjtObj.mjOBJ_BODY, f"module_{w}", "body", m.nbody) for w in MODULES])
        self._wheel_bodies = np.array([
            object_id(m, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{w}", "body", m.nbody) for w in MODULES])
        self._wheel_radius = float(getattr(self.base_model, "wheel_radius", 0.1))
        #: the drawn modules' pose: steering angles (4) then wheel spin angles (4) [rad]
        self._wheel_pose = np.zeros(2 * len(MODULES))
        self._tare = np.zeros(6)
        self._reading = np.zeros(6)

    # -- the wrench at the tool ---------------------------------------------------------------
    def reset(self, q: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Put the robot at rest at ``q``, the wheels straight, and tare the F/T sensor."""
        super().reset(q, rng)
        self._wheel_pose[:] = 0.0
        pose_wheels(self._model.body_quat, self._module_bodies, self._wheel_bodies,
                    self._wheel_pose, np.zeros(len(MODULES)), 0.0)
        mujoco.mj_kinematics(self._model, self._data)
        self._tare[:] = 0.0
        self._tare[:] = self.apply_wrench_unchecked(np.zeros(6))  # in place: the step holds it

    def apply_wrench_unchecked(self, wrench: np.ndarray) -> np.ndarray:
        """Apply ``wrench`` (F, T) at the end effector [N, N·m], world axes; return the F/T reading.

        The reading is the sensor's at the end of the last physics step, i.e. of the wrench held
        over the previous control period (a transducer latency of one period; zero on the first
        step after a reset): reading it right after applying a new wrench would catch the instant
        before the servos respond, when the arm yields to the push like a free body. It is
        rotated into world axes, compensated for the tool's weight and tared. Then ``wrench`` is
        put on the tool body at ``ft_site`` for the coming physics steps (``data.xfrc_applied``
        at the tool's centre of mass, with the moment of the force about it).
        """
        d = self._data
        reading = np.empty(6)
        ft_exchange(d.site_xpos, d.xipos, d.site_xmat, d.sensordata, d.xfrc_applied, self._ft_site,
                    self._tool, self._f_adr, self._t_adr, self._weight, self._tare, wrench, reading)
        return reading

    # -- driving, with the wheels drawn -------------------------------------------------------
    def drive_unchecked(self, qdot: np.ndarray, control_dt: float) -> np.ndarray:
        """Like :meth:`drive`, for a validated command; also poses the drawn wheels."""
        ctrl = super().drive_unchecked(qdot, control_dt)
        pose = self._wheel_pose
        steer = getattr(self.base_model, "steering_angles", None)
        if steer is not None:
            pose[:len(MODULES)] = steer
            speeds = self.base_model.wheel_speeds  # type: ignore[attr-defined]
        else:  # no module state: the wheels point along the executed velocity
            speeds = np.empty(len(MODULES))
            draw_wheels(float(ctrl[0]), float(ctrl[1]), pose, self._wheel_radius, speeds)
        pose_wheels(self._model.body_quat, self._module_bodies, self._wheel_bodies, pose, speeds,
                    control_dt)
        return ctrl

    def kernel_settings(self) -> PlantKernel:
        """See :meth:`MujocoPlant.kernel_settings`: with the F/T transducer and the drawn wheels."""
        i64 = np.int64
        ft_ids = np.array([self._ft_site, self._tool, self._f_adr, self._t_adr], dtype=i64)
        return super().kernel_settings()._replace(
            transducer=True, ft_ids=ft_ids, weight=np.array(self._weight, dtype=np.float64),
            module_ids=self._module_bodies.astype(i64), wheel_ids=self._wheel_bodies.astype(i64),
            wheel_radius=float(self._wheel_radius))

    def base_kernel(self, control_dt: float) -> BaseKernel | None:
        """See :meth:`MujocoPlant.base_kernel`; None for swerve modules other than the drawn four."""
        kernel = super().base_kernel(control_dt)
        if (kernel is not None and kernel.kind == SWERVE_KIND
                and kernel.swerve_rows.shape[0] != len(self._module_bodies)):
            return None  # the wheels drawn from another count of modules: the own drive runs
        return kernel

    def kernel_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The F/T tare (6,) and the drawn wheels' pose (8,), updated in place by the step."""
        return self._tare, self._wheel_pose

    @property
    def steering_angles(self) -> np.ndarray:
        """The drawn modules' steering angles (4,) [rad], fl, fr, rl, rr."""
        return self._wheel_pose[:len(MODULES)].copy()

    @property
    def spin_angles(self) -> np.ndarray:
        """The drawn wheels' spin angles (4,) [rad], fl, fr, rl, rr (integrated wheel speed)."""
        return self._wheel_pose[len(MODULES):].copy()

    @property
    def tool_mass(self) -> float:
        """Mass of the tool the F/T sensor carries [kg]."""
        return self._tool_mass


@njit(cache=True, nogil=True)
def ft_exchange(site_xpos, xipos, site_xmat, sensordata, xfrc_applied, ft_site, tool, f_adr, t_adr,
                weight, tare, wrench, reading):  # pragma: no cover - compiled
    """Read the F/T sensor into ``reading`` (6,), then put ``wrench`` (6,) on the tool.

    The reading is the applied wrench the sensor implies, quasi-statically, at the last forward
    pass. The sensor reads the wrench W the wrist exerts on the tool; the tool at rest balances
    W + (F, T) + its weight = 0, so F = −R·f − m g and T = −R·t − (c − p) × m g; then the tare is
    subtracted. The wrench goes to ``xfrc_applied[tool]`` at the tool's centre of mass c, with the
    moment of the force about it, T + (p − c) × F. Shared by
    :meth:`MobileUR10ePlant.apply_wrench_unchecked` and the environments' compiled step.
    """
    p = site_xpos[ft_site]
    c = xipos[tool]
    rx = p[0] - c[0]
    ry = p[1] - c[1]
    rz = p[2] - c[2]
    R = site_xmat[ft_site]  # (9,), row-major
    w0, w1, w2 = weight[0], weight[1], weight[2]
    cx, cy, cz = -rx, -ry, -rz  # c − p
    moment = (cy * w2 - cz * w1, cz * w0 - cx * w2, cx * w1 - cy * w0)
    for i in range(3):
        f = R[3 * i] * sensordata[f_adr] + R[3 * i + 1] * sensordata[f_adr + 1] \
            + R[3 * i + 2] * sensordata[f_adr + 2]
        t = R[3 * i] * sensordata[t_adr] + R[3 * i + 1] * sensordata[t_adr + 1] \
            + R[3 * i + 2] * sensordata[t_adr + 2]
        reading[i] = (-f - weight[i]) - tare[i]
        reading[3 + i] = (-t - moment[i]) - tare[3 + i]
    xfrc = xfrc_applied[tool]
    fx, fy, fz = wrench[0], wrench[1], wrench[2]
    xfrc[0] = fx
    xfrc[1] = fy
    xfrc[2] = fz
    xfrc[3] = wrench[3] + ry * fz - rz * fy
    xfrc[4] = wrench[4] + rz * fx - rx * fz
    xfrc[5] = wrench[5] + rx * fy - ry * fx


@njit(cache=True, nogil=True)
def draw_wheels(vx, vy, pose, radius, speeds):  # pragma: no cover - compiled
    """Point the drawn wheels along the executed platform velocity (vx, vy), in place.

    Each module takes the shorter turn to the heading (a wheel may roll backwards rather than
    turn half round) and spins at the ground speed; below 1 µm/s the wheels keep their angles and
    stop. ``pose`` holds the drawn steering angles in its first entries (one per module);
    ``speeds`` (one per module) receives the wheel speeds [rad/s]. Shared by
    :meth:`MobileUR10ePlant.drive_unchecked` and the environments' compiled step.
    """
    nm = speeds.shape[0]
    speed = math.hypot(vx, vy)
    if speed > 1e-6:
        heading = math.atan2(vy, vx)
        for i in range(nm):
            delta = (heading - pose[i] + math.pi / 2) % math.pi - math.pi / 2
            pose[i] = pose[i] + delta
            s = math.cos(pose[i] - heading)
            sign = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
            speeds[i] = sign * speed / radius
    else:
        for i in range(nm):
            speeds[i] = 0.0


@njit(cache=True, nogil=True)
def pose_wheels(body_quat, module_bodies, wheel_bodies, pose, speeds,
                dt):  # pragma: no cover - compiled
    """Advance the drawn wheels' spin by ``speeds · dt`` and write their bodies' quaternions.

    ``pose`` = [steering angles (k) | spin angles (k)]; module i turns about its +z by its
    steering angle, its wheel about its +y by its spin angle (``body_quat`` rows, in place).
    """
    k = module_bodies.shape[0]
    for i in range(k):
        spin = pose[k + i] + speeds[i] * dt
        pose[k + i] = spin
        h = 0.5 * pose[i]
        q = body_quat[module_bodies[i]]
        q[0] = math.cos(h)
        q[1] = 0.0
        q[2] = 0.0
        q[3] = math.sin(h)
        h = 0.5 * spin
        q = body_quat[wheel_bodies[i]]
        q[0] = math.cos(h)
        q[1] = 0.0
        q[2] = math.sin(h)
        q[3] = 0.0
