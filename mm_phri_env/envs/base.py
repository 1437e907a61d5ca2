"""The environment base: one data path from the person's wrench to the robot's joints.

``wrench = action · wrench_scale → F/T sensor → admittance → resolver → joint-speed limits → plant``.
Subclasses choose the robot, the plant and the observation; the base owns the data path, the task,
the rewards, seeding and rendering.
"""

from __future__ import annotations

import itertools
import os
import sys
from abc import abstractmethod
from collections import deque
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from mm_phri_env import rewards as R
from mm_phri_env.control import AdmittanceController, AdmittanceParams, ForceTorqueSensor
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    MMPhriError,
    NonFiniteInputError,
    UnknownNameError,
    check_positive,
)
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.redundancy import Resolver, make_resolver
from mm_phri_env.tasks import Task, make_task

RENDER_MODES = ("human", "rgb_array")
#: Colours of the drawn overlays: the intended path (grey) and the end-effector trace (orange).
PATH_RGBA = (0.55, 0.55, 0.55, 0.8)
TRACE_RGBA = (1.0, 0.55, 0.0, 1.0)


class MMPhriEnv(gym.Env):
    """Base class; see :class:`mm_phri_env.envs.planar.PlanarMMEnv` for the documented interface."""

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        robot: Robot,
        plant: Any,
        *,
        resolver: str | Resolver,
        resolver_kwargs: dict[str, Any] | None,
        task: str | Task,
        task_kwargs: dict[str, Any] | None,
        admittance: AdmittanceParams | dict[str, Any] | None,
        wrench_scale: np.ndarray,
        sensor_noise: float | np.ndarray,
        sensor_bias: float | np.ndarray,
        sensor_cutoff_hz: float | None,
        reward_weights: dict[str, float] | R.RewardWeights | None,
        start: str | np.ndarray,
        control_dt: float,
        render_mode: str | None,
        width: int,
        height: int,
        camera: str,
    ) -> None:
        self.robot = robot
        self.plant = plant
        self.control_dt = check_positive("control_dt", control_dt)
        sim_dt = float(plant.timestep)
        ratio = self.control_dt / sim_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise InvalidParameterError(
                f"control_dt ({control_dt}) must be a whole multiple of the MuJoCo time step "
                f"({sim_dt})")
        self.frame_skip = round(ratio)
        if isinstance(resolver, Resolver):
            if resolver_kwargs:
                raise InvalidParameterError("resolver_kwargs only apply to a preset name")
            r = resolver.robot
            if (r.n, r.n_platform, r.task_rows) != (robot.n, robot.n_platform, robot.task_rows):
                raise InvalidParameterError(
                    f"the resolver was built for {r!r}, the environment's robot is {robot!r}")
            self.resolver = resolver  # used as given: its own limit_speed setting applies
        else:
            self.resolver = make_resolver(resolver, robot, **{"limit_speed": True,
                                                               **(resolver_kwargs or {})})
        if isinstance(task, Task) and task_kwargs:
            raise InvalidParameterError("task_kwargs only apply to a task name")
        self.task = make_task(task, **(task_kwargs or {}))
        if admittance is None:
            admittance = AdmittanceParams.table3("planar" if robot.n_task == 3 else "spatial")
        elif isinstance(admittance, dict):
            admittance = AdmittanceParams(**admittance)
        elif not isinstance(admittance, AdmittanceParams):
            raise InvalidParameterError(
                f"admittance must be AdmittanceParams, a dict of its fields or None, got "
                f"{type(admittance).__name__}")
        self.admittance_params = admittance
        if self.admittance_params.n != robot.n_task:
            raise InvalidParameterError(
                f"admittance has {self.admittance_params.n} axes, the task has {robot.n_task}")
        self.admittance = AdmittanceController(self.admittance_params, self.control_dt)
        self.wrench_scale = np.asarray(wrench_scale, dtype=np.float64)
        if (self.wrench_scale.shape != (robot.n_task,) or not np.all(self.wrench_scale > 0)
                or not np.isfinite(self.wrench_scale).all()):
            raise InvalidParameterError(
                f"wrench_scale must be {robot.n_task} finite positive numbers, got {wrench_scale!r}")
        self.sensor = ForceTorqueSensor(robot.n_task, self.control_dt, sensor_noise, sensor_bias,
                                        sensor_cutoff_hz)
        self.weights = R.RewardWeights.from_mapping(reward_weights)
        if isinstance(start, str):
            if start not in ("task", "zero"):
                raise UnknownNameError("start", start, ("task", "zero"))
            self._start: str | np.ndarray = start
        else:
            q0 = np.asarray(start, dtype=np.float64)
            if q0.shape != (robot.n,) or not np.isfinite(q0).all():
                raise InvalidShapeError(f"start must be 'task', 'zero' or a finite ({robot.n},) q")
            if np.any(q0 < robot.q_lower) or np.any(q0 > robot.q_upper):
                raise InvalidParameterError(
                    f"start {q0} lies outside the joint limits [{robot.q_lower}, {robot.q_upper}]")
            self._start = q0
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise UnknownNameError("render_mode", render_mode, RENDER_MODES)
        self.render_mode = render_mode
        self.width, self.height, self.camera = int(width), int(height), camera
        if self.width < 1 or self.height < 1:
            raise InvalidParameterError(f"width and height must be >= 1, got {width}, {height}")
        cameras = [plant.model.camera(i).name for i in range(plant.model.ncam)]
        if camera not in cameras:
            raise UnknownNameError("camera", camera, cameras)
        # the offscreen buffer must hold the requested frame
        vis = plant.model.vis.global_
        vis.offwidth = max(int(vis.offwidth), self.width)
        vis.offheight = max(int(vis.offheight), self.height)
        # playback speed of recorded frames: one frame per control step
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(robot.n_task,), dtype=np.float32)
        low, high = self._obs_bounds()
        self.observation_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                                dtype=np.float32)
        self._trace: deque[np.ndarray] = deque(maxlen=4000)
        self._last: dict[str, Any] = {}

    # -- subclass hooks -------------------------------------------------------------------------
    @abstractmethod
    def _obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the flat observation."""

    @abstractmethod
    def _get_obs(self) -> np.ndarray:
        """The observation for the current state."""

    # -- gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: draw the task, place the robot, settle the controllers."""
        super().reset(seed=seed)
        del options
        ref = self.task.reset(self.robot, self.control_dt, self.np_random)
        if isinstance(self._start, np.ndarray):
            q0 = self._start.copy()
        elif self._start == "zero":
            q0 = np.zeros(self.robot.n)
        else:
            assert self.task.start_q is not None  # set by task.reset
            q0 = self.task.start_q
        self.plant.reset(q0, self.np_random)
        self.admittance.reset()
        self.sensor.reset(rng=self.np_random)
        self._progress = 0.0
        self._steps = 0
        self._read_plant()
        if isinstance(self._start, np.ndarray) or self._start == "zero":
            # the path starts where the end effector is
            ref = self.task.start_from(self._ee, self.control_dt)
        sol = self.resolver.solve(self._q, np.zeros(self.robot.n_task))
        self._status = self.task.status(self._ee)
        self._last = {"manipulability": float(sol.manipulability), "gamma": float(sol.gamma),
                      "qdot": np.zeros(self.robot.n), "xdot": np.zeros(self.robot.n_task)}
        self._trace.clear()
        self._trace.append(self._ee[:2])
        info = self._info(reward_components=dict.fromkeys(self._reward_names(), 0.0))
        info["reference"] = {"t": ref.t.copy(), "pose": ref.pose.copy(),
                             "velocity": ref.velocity.copy(), "segment": ref.segment.copy()}
        info["admittance"] = self.admittance_params
        info["wrench_scale"] = self.wrench_scale.copy()
        info["dt"] = self.control_dt
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), info

    def step(self, action: Any):
        """Apply the person's normalised wrench for one control period.

        Raises:
            InvalidShapeError: if the action does not have the action space's shape.
            NonFiniteInputError: if it holds NaN or inf.
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise InvalidShapeError(
                f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise NonFiniteInputError(f"action contains NaN or inf: {a!r}")
        # the action is validated here, where it enters; the stages below take it as it is
        a = np.minimum(np.maximum(a, -1.0), 1.0)
        wrench = a * self.wrench_scale
        sensed = self.sensor.sense(wrench)
        xdot = self.admittance.advance(sensed)
        sol = self.resolver.solve(self._q, xdot)
        self.plant.drive(sol.qdot, self.control_dt)
        self.plant.step(self.frame_skip)
        self._steps += 1
        self._read_plant()
        status = self.task.update(self._ee)
        prev = self._progress
        self._progress = max(prev, status.progress)
        dt = self.control_dt
        w = self.weights
        m = float(sol.manipulability)
        comps = {
            "progress": w.progress * R.progress(prev, self._progress),
            "completion": w.completion * R.completion(status.success),
            "platform": w.platform * R.platform_motion(sol.qdot[: self.robot.n_platform], dt),
            "manipulability": w.manipulability * R.manipulability_term(m, self._m_max(), dt),
            "effort": w.effort * R.effort(a, dt),
        }
        reward = float(sum(comps.values()))
        q = self._q
        # NaN fails both comparisons, so a non-finite q counts as out of range too
        inside = bool(((q >= self.robot.q_lower) & (q <= self.robot.q_upper)).all())
        unrecoverable = status.lost or not inside
        terminated = bool(status.success or unrecoverable)
        self._status = status
        self._last = {"manipulability": m, "gamma": float(sol.gamma), "qdot": sol.qdot,
                      "xdot": xdot, "wrench": wrench, "sensed_wrench": sensed,
                      "scale": float(sol.scale), "primary": sol.primary,
                      "secondary": sol.secondary}
        self._trace.append(self._ee[:2])
        info = self._info(reward_components=comps)
        info["unrecoverable"] = unrecoverable
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, terminated, False, info

    def _read_plant(self) -> None:
        """Read the plant's state once per step (every consumer below shares these copies)."""
        self._q = self.plant.q
        self._qd = self.plant.qdot
        self._ee = self.plant.ee_pose
        self._ee_vel = self.plant.ee_velocity

    @staticmethod
    def _reward_names() -> tuple[str, ...]:
        return ("progress", "completion", "platform", "manipulability", "effort")

    def _m_max(self) -> float:
        return 2.36 if self.robot.n_task == 3 else 0.36

    def _info(self, reward_components: dict[str, float]) -> dict[str, Any]:
        st = self._status
        last = self._last
        info = {
            "manipulability": last["manipulability"],
            "gamma": last["gamma"],
            "qdot": last["qdot"],
            # copies: the env keeps using its own arrays in the next step
            "q": self._q.copy(),
            "q_velocity": self._qd.copy(),
            "ee_pose": self._ee.copy(),
            "target": st.target,
            "tracking_error": st.error,
            "progress": self._progress,
            "is_success": bool(st.success),
            "reward_components": reward_components,
            "step": self._steps,
        }
        for key in ("xdot", "wrench", "sensed_wrench", "scale", "primary", "secondary"):
            if key in last:
                info[key] = last[key]
        return info

    # -- rendering ------------------------------------------------------------------------------
    def render(self):
        """Render the current state.

        ``rgb_array``: an (height, width, 3) uint8 frame from ``camera`` with the end-effector trace
        (orange) and the intended path (grey) drawn in; ``human``: a passive MuJoCo viewer window
        (needs a display). Without a render mode: a warning and None.
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        if self.render_mode == "human":
            if self._viewer is None:
                if sys.platform.startswith("linux") and not (
                        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
                    # MuJoCo's viewer would end the process on a machine without a screen
                    raise MMPhriError(
                        "render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY is "
                        "unset); use render_mode='rgb_array' with MUJOCO_GL=egl headless")
                from mujoco import viewer  # imported on first use: it needs a display

                self._viewer = viewer.launch_passive(self.plant.model, self.plant.data)
            self._viewer.sync()
            return None
        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(self.plant.model, self.height, self.width)
            except Exception as err:  # MuJoCo raises a bare FatalError without a GL context
                raise MMPhriError(
                    f"could not create MuJoCo's offscreen renderer ({err}); on a machine without "
                    f"a screen set MUJOCO_GL=egl (or osmesa) before importing mujoco") from err
        r = self._renderer
        r.update_scene(self.plant.data, camera=self.camera)
        ref = self.task.reference
        if ref is not None:
            pts = ref.pose[:: max(1, ref.pose.shape[0] // 300), :2]
            self._draw_polyline(r.scene, pts, PATH_RGBA, 0.012)
        self._draw_polyline(r.scene, np.array(self._trace)[::2], TRACE_RGBA, 0.02)
        return r.render()

    @staticmethod
    def _draw_polyline(scene: mujoco.MjvScene, pts: np.ndarray, rgba, width: float) -> None:
        for p0, p1 in itertools.pairwise(pts):
            if scene.ngeom >= scene.maxgeom:
                return
            if np.allclose(p0, p1):
                continue
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                np.zeros(9), np.asarray(rgba, dtype=np.float32))
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width,
                                 np.array([p0[0], p0[1], 0.01]), np.array([p1[0], p1[1], 0.01]))
            scene.ngeom += 1

    def close(self) -> None:
        """Release the renderer and viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
