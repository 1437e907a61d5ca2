"""The environment base: one data path from the person's wrench to the robot's joints.

``wrench = action · wrench_scale → plant's wrench transducer → F/T signal model → admittance →
resolver → joint-speed limits → plant``. The base knows no particular robot: the robot supplies
its kinematics, task layout, manipulability scale, admittance axes and home pose; the plant (any
:class:`~mm_phri_env.sim.plant.Plant`) executes the joint velocities; the task supplies the path.
Subclasses only choose the robot, the plant and their defaults.
"""

from __future__ import annotations

import copy
import inspect
import math
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from mm_phri_env import rewards as R
from mm_phri_env._validation import as_real_array, check_mapping
from mm_phri_env.control import AdmittanceController, AdmittanceParams, ForceTorqueSensor
from mm_phri_env.envs.engine import (
    PLANAR_OVERLAY_HEIGHT,
    STAGES,
    StepEngine,
    engine_refusal,
    python_stages,
)
from mm_phri_env.envs.observation import (  # re-exported: the observation's layout
    OBSERVATION_VERSION,
    OBSERVATION_VERSIONS,
    RESOLVER_STATE_SIZE,
    check_observation_version,
    fill_observation,
    goal_observation,
    goal_size,
)
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    MMPhriError,
    NonFiniteInputError,
    UnknownNameError,
    check_positive,
)
from mm_phri_env.kinematics.poses import linear_axes, pose_error_unchecked
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.redundancy import Resolver, make_resolver
from mm_phri_env.redundancy.presets import TAKES_HORIZON
from mm_phri_env.rendering import RENDER_MODES, SceneRenderer
from mm_phri_env.sim.kinematic_plant import KinematicPlant
from mm_phri_env.sim.plant import Plant
from mm_phri_env.tasks import Task, make_task
from mm_phri_env.tasks.base import TaskStatus

#: The plants an environment can run on: MuJoCo's physics, or exact kinematic integration.
PLANTS = ("mujoco", "kinematic")
#: Named start configurations: the task's own start, the robot's home pose, or q = 0.
#: The stages the reference path runs in Python: all but MuJoCo's physics.
GENERAL_STAGES = tuple(s for s in STAGES if s != "physics")
STARTS = ("task", "home", "zero")
REWARD_NAMES = R.REWARD_NAMES  # the reward terms, in the order they are summed
REWARD_KEYS = R.REWARD_KEYS  # their flat keys in info: "reward_progress", …
_REWARD_PAIRS = tuple(zip(REWARD_NAMES, REWARD_KEYS, strict=True))
_TRUE, _FALSE = np.array(True), np.array(False)  # info's flags (copied: a caller may write them)
#: The control stage's arrays a step's info carries as they are (the env makes them afresh).
_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)
_ROW0 = np.zeros(1, dtype=np.int64)  # the single env's one row of its engine
CONTROL_INFO_KEYS = ("xdot", "wrench", "measured_wrench", "sensed_wrench", "primary", "secondary")
#: Longest control period [s] and most physics steps per control step.
MAX_CONTROL_DT = 1.0
MAX_FRAME_SKIP = 1000


class ReferenceInfo(Mapping[str, np.ndarray]):
    """The intended path (``env.unwrapped.episode_info["reference"]``): read like a dict (``["pose"]``).

    It is a read-only mapping rather than a dict so that Gymnasium's vector envs keep each
    sub-env's own path as one object (paths differ in length, so they cannot be stacked).
    Keys: ``t`` (T,), ``pose`` (T, layout), ``velocity`` (T, n_task), ``segment`` (T,).
    """

    __slots__ = ("_arrays",)

    def __init__(self, t: np.ndarray, pose: np.ndarray, velocity: np.ndarray, segment: np.ndarray) -> None:
        self._arrays = {"t": t, "pose": pose, "velocity": velocity, "segment": segment}

    def __getitem__(self, key: str) -> np.ndarray:
        return self._arrays[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._arrays)

    def __len__(self) -> int:
        return len(self._arrays)

    def __getstate__(self) -> dict[str, np.ndarray]:
        return self._arrays

    def __setstate__(self, state: dict[str, np.ndarray]) -> None:
        self._arrays = state

    def __repr__(self) -> str:
        return f"ReferenceInfo({len(self._arrays['t'])} samples)"


#: The keys of ``env.unwrapped.episode_info``: the episode's intended path and settings, which an
#: operator reads at reset (:func:`episode_info` joins them to the reset's ``info``).
EPISODE_INFO_KEYS = ("reference", "admittance", "wrench_scale", "control_dt", "time_limit",
                     "observation_version")


def episode_info(env: Any, info: Mapping[str, Any]) -> dict[str, Any]:
    """The reset's ``info`` with the episode's path and settings beside it.

    This is what an operator's ``reset`` takes: ``op.reset(episode_info(env, info))``.

    Every ``info`` the env returns, the reset's included, holds the same numeric keys (so that
    libraries which read the reset's info as the spec of every step's see one key set); the
    episode's intended path (``reference``), ``admittance``, ``wrench_scale``, ``control_dt``,
    ``time_limit`` and the env's ``observation_version`` are on the env
    (``env.unwrapped.episode_info``). ``env`` may be wrapped.

    Raises:
        MMPhriError: if ``env`` is not a reset env of this package.
    """
    check_mapping("info", info)
    extra = getattr(getattr(env, "unwrapped", env), "episode_info", None)
    if not isinstance(extra, dict):
        raise MMPhriError(f"env must be an env of this package after reset(), got {env!r:.80}")
    return {**info, **extra}


#: The plant's keyword arguments of a robot env, with their defaults (``base_model``'s is the
#: robot's own: ``robot_defaults``); the others are :class:`MMPhriEnv`'s.
PLANT_KWARGS: dict[str, Any] = {"base_model": "ideal", "sim_dt": 0.002, "plant": "mujoco"}
_PLANT_ANNOTATIONS = {"base_model": "str | dict[str, Any] | BaseModel", "sim_dt": "float",
                      "plant": "str"}


def robot_env_init(cls: type[MMPhriEnv]) -> Callable[..., None]:
    """The constructor of a robot env: :class:`MMPhriEnv`'s keyword arguments, then the plant's.

    Every argument is keyword-only, with ``cls.robot_defaults`` filling in the defaults the base
    leaves to the robot; the constructor records its arguments for pickling (``EzPickle``),
    builds ``cls.make_robot()`` and its plant (:func:`make_plant` with ``cls.plant_class``) and
    hands the rest to :class:`MMPhriEnv`. Its ``__signature__`` lists them, so ``help()`` and
    ``inspect.signature`` show each robot's own defaults.

    Raises:
        TypeError: if ``robot_defaults`` names an argument there is not, or leaves one without a
            default.
    """
    from gymnasium.utils import EzPickle

    base = inspect.signature(MMPhriEnv.__init__).parameters
    defaults = {**PLANT_KWARGS, **cls.robot_defaults}
    unknown = sorted(set(defaults) - set(base) - set(PLANT_KWARGS))
    if unknown:
        raise TypeError(f"{cls.__name__}.robot_defaults names unknown arguments: {unknown}")
    empty = inspect.Parameter.empty
    params = [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    for name, p in [*((n, q) for n, q in base.items() if n not in ("self", "robot", "plant")),
                    *((n, None) for n in PLANT_KWARGS)]:
        default = defaults.get(name, empty if p is None else p.default)
        if default is empty:
            raise TypeError(f"{cls.__name__}.robot_defaults lacks a default for {name!r}")
        params.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default,
                                        annotation=_PLANT_ANNOTATIONS[name] if p is None
                                        else p.annotation))
    signature = inspect.Signature(params)

    def __init__(self: MMPhriEnv, **kwargs: Any) -> None:
        unknown = [k for k in kwargs if k not in signature.parameters]
        if unknown:  # Python's own words (libraries such as torchrl read them), then the valid names
            raise TypeError(f"{type(self).__name__}.__init__() got an unexpected keyword argument "
                            f"{unknown[0]!r}; valid: {', '.join(list(signature.parameters)[1:])}")
        bound = signature.bind(self, **kwargs)
        bound.apply_defaults()
        values = {k: v for k, v in bound.arguments.items() if k != "self"}
        EzPickle.__init__(self, **values)  # type: ignore[arg-type]  # robot envs are EzPickles
        robot = type(self).make_robot()
        plant = make_plant(values.pop("plant"), type(self).plant_class, robot, values.pop("sim_dt"),
                           values.pop("base_model"))
        MMPhriEnv.__init__(self, robot, plant, **values)

    __init__.__signature__ = signature  # type: ignore[attr-defined]
    __init__.__qualname__ = f"{cls.__name__}.__init__"
    __init__.__doc__ = f"Keyword arguments and their defaults: the table in {cls.__name__}'s docstring."
    return __init__


def make_plant(plant: str, mujoco_plant: type, robot: Robot, sim_dt: float,
               base_model: Any) -> Plant:
    """The plant an environment asked for by name: its MuJoCo plant class, or the kinematic one.

    Raises:
        UnknownNameError: on a name not in :data:`PLANTS`.
    """
    if plant == "mujoco":
        return mujoco_plant(sim_dt=sim_dt, base_model=base_model, robot=robot)
    if plant == "kinematic":
        return KinematicPlant(robot, sim_dt=sim_dt, base_model=base_model)
    raise UnknownNameError("plant", plant, PLANTS)


class MMPhriEnv(gym.Env):
    """Base class; see :class:`mm_phri_env.envs.planar.PlanarMMEnv` for the documented interface.

    The observation is built from the robot's layout (``n_pos`` = 2 planar, 3 spatial; ``n_rot`` =
    2 planar (cos φ, sin φ), 4 spatial (quaternion); ``t`` = n_task; ``n`` joints):
    end-effector position and orientation, its velocity (t), the pose error to the target (t,
    task-velocity coordinates), q (n), q̇ (n), m and γ.
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 25}  # noqa: RUF012
    #: A robot env's own defaults of the keyword arguments without one here (``resolver``,
    #: ``task``, ``wrench_scale``, ``camera``) and of the plant's (:data:`PLANT_KWARGS`). A
    #: subclass that sets it, with ``make_robot`` and ``plant_class``, gets its constructor from
    #: this class's signature (:func:`robot_env_init`): the keyword arguments are written once.
    robot_defaults: ClassVar[dict[str, Any]] = {}
    make_robot: ClassVar[Callable[[], Robot]]
    plant_class: ClassVar[type]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "robot_defaults" in cls.__dict__ and "__init__" not in cls.__dict__:
            cls.__init__ = robot_env_init(cls)  # type: ignore[method-assign]

    def __init__(
        self,
        robot: Robot,
        plant: Plant,
        *,
        resolver: str | Resolver,
        resolver_kwargs: dict[str, Any] | None = None,
        task: str | Task,
        task_kwargs: dict[str, Any] | None = None,
        admittance: AdmittanceParams | dict[str, Any] | None = None,
        wrench_scale: Any,
        sensor_noise: float | np.ndarray = 0.0,
        sensor_bias: float | np.ndarray = 0.0,
        sensor_cutoff_hz: float | None = None,
        reward_weights: dict[str, float] | R.RewardWeights | None = None,
        start: str | np.ndarray = "task",
        control_dt: float = 0.01,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str,
        compiled: bool = True,
        observation_version: int = OBSERVATION_VERSION,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidParameterError(f"robot must be a Robot, got {type(robot).__name__}")
        if not isinstance(plant, Plant):
            raise InvalidParameterError(f"plant must implement the Plant protocol, got {plant!r}")
        self.robot = robot
        self.plant = plant
        self.control_dt = check_positive("control_dt", control_dt)
        if self.control_dt > MAX_CONTROL_DT:
            raise InvalidParameterError(
                f"control_dt must lie in (0, {MAX_CONTROL_DT:g}] s (a hand-guiding controller runs "
                f"at 1 Hz or faster), got {control_dt!r}")
        sim_dt = float(plant.sim_dt)
        ratio = self.control_dt / sim_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise InvalidParameterError(
                f"control_dt ({control_dt}) must be a whole multiple of the physics step sim_dt "
                f"({sim_dt})")
        self.frame_skip = round(ratio)
        if self.frame_skip > MAX_FRAME_SKIP:
            raise InvalidParameterError(
                f"control_dt / sim_dt = {self.frame_skip} physics steps per control step; at most "
                f"{MAX_FRAME_SKIP} are allowed")
        for label, kw in (("resolver_kwargs", resolver_kwargs), ("task_kwargs", task_kwargs)):
            if kw is not None and not isinstance(kw, dict):
                raise InvalidParameterError(f"{label} must be a dict or None, got {kw!r}")
        if isinstance(resolver, Resolver):
            if resolver_kwargs:
                raise InvalidParameterError("resolver_kwargs only apply to a resolver name")
            r = resolver.robot
            if (r.n, r.n_platform, r.task_rows) != (robot.n, robot.n_platform, robot.task_rows):
                raise InvalidParameterError(
                    f"the resolver was built for {r!r}, the environment's robot is {robot!r}")
            self.resolver = resolver  # used as given: its own limit_speed setting applies
        else:
            # resolvers whose position bounds hold over one period get the env's period
            period = {"horizon": self.control_dt} if resolver in TAKES_HORIZON else {}
            self.resolver = make_resolver(resolver, robot, **{"limit_speed": True, **period,
                                                               **(resolver_kwargs or {})})
        if isinstance(task, Task) and task_kwargs:
            raise InvalidParameterError("task_kwargs only apply to a task name")
        # an instance is copied: two environments made from one task never share its progress
        self.task = copy.deepcopy(task) if isinstance(task, Task) else make_task(task, **(task_kwargs or {}))
        self.task.check_robot(robot)
        if admittance is None:
            admittance = AdmittanceParams.table3(robot.linear_task_axes)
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
        self.wrench_scale = as_real_array("wrench_scale", wrench_scale).copy()
        if (self.wrench_scale.shape != (robot.n_task,) or not np.all(self.wrench_scale > 0)
                or not np.isfinite(self.wrench_scale).all()):
            raise InvalidParameterError(
                f"wrench_scale must be {robot.n_task} finite positive numbers, got {wrench_scale!r}")
        self.sensor = ForceTorqueSensor(robot.n_task, self.control_dt, sensor_noise, sensor_bias,
                                        sensor_cutoff_hz)
        self.weights = R.RewardWeights.from_mapping(reward_weights)
        if isinstance(start, str):
            if start not in STARTS:
                raise UnknownNameError("start", start, STARTS)
            self._start: str | np.ndarray = start
        else:
            q0 = as_real_array("start", start)
            if q0.shape != (robot.n,):
                raise InvalidShapeError(
                    f"start must be one of {', '.join(STARTS)} or a finite ({robot.n},) q")
            if not np.isfinite(q0).all():
                raise NonFiniteInputError(f"start contains NaN or inf: {q0!r}")
            if np.any(q0 < robot.q_lower) or np.any(q0 > robot.q_upper):
                raise InvalidParameterError(
                    f"start {q0} lies outside the joint limits [{robot.q_lower}, {robot.q_upper}]")
            self._start = q0
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise UnknownNameError("render_mode", render_mode, RENDER_MODES)
        self.render_mode = render_mode
        for label, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or not 1 <= v <= 8192:
                raise InvalidParameterError(f"{label} must be an integer in [1, 8192] px, got {v!r}")
        if not isinstance(camera, str):
            raise UnknownNameError("camera", camera, ())
        self.width, self.height, self.camera = int(width), int(height), camera
        scene = plant.mujoco_scene()
        self._scene_renderer: SceneRenderer | None = None
        if scene is not None:
            self._scene_renderer = SceneRenderer(*scene, render_mode or "rgb_array", width, height,
                                                 camera)
        elif render_mode is not None:
            raise InvalidParameterError(
                f"render_mode={render_mode!r} needs a plant with a MuJoCo scene; "
                f"{type(plant).__name__} has none (use the MuJoCo plant to render)")
        # playback speed of recorded frames: one frame per control step
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}
        self._planar = robot.pose_layout == "planar"
        self._m_scale = robot.manipulability_scale
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(robot.n_task,), dtype=np.float32)
        #: The observation's layout (:data:`OBSERVATION_VERSIONS`): 2 ends with the final target.
        self.observation_version = check_observation_version(observation_version)
        self._goal_size = goal_size(robot.n_task) if self.observation_version >= 2 else 0
        low, high = self._obs_bounds()
        self.observation_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                                dtype=np.float32)
        self._obs_buffer = np.empty(low.shape[0])
        self._trace: deque[np.ndarray] = deque(maxlen=4000)
        self._count = np.zeros(1, dtype=np.int64)  # info["step"]'s cell (see _info)
        self._prev = np.zeros(1)  # the progress before a step, as the engine takes it
        self._action_row = np.zeros((1, robot.n_task))  # the action, as the engine takes it
        self._last: dict[str, Any] = {}
        self._ready = False
        self.episode_info: dict[str, Any] | None = None  # set by reset (EPISODE_INFO_KEYS)
        if not isinstance(compiled, bool | np.bool_):
            raise InvalidParameterError(f"compiled must be True or False, got {compiled!r}")
        self._compile_wanted = bool(compiled)
        #: Why a step takes the reference path (None: the step engine runs); looked at again at
        #: each reset, so a component swapped between episodes is seen.
        self.compile_refusal: str | None = (
            engine_refusal(self, MMPhriEnv) if compiled else "compiled=False was given")
        #: The step engine of this env's one row (made at the first reset).
        self._engine: StepEngine | None = None

    @property
    def engine(self) -> StepEngine | None:
        """The step engine of this env's one row (None before the first reset, or off it)."""
        return self._engine

    @property
    def compiled(self) -> bool:
        """Whether a step runs the step engine (:mod:`mm_phri_env.envs.engine`), one row of it."""
        return self.compile_refusal is None

    @property
    def python_stages(self) -> tuple[str, ...]:
        """The stages of a step (:data:`~mm_phri_env.envs.engine.STAGES`) run in Python.

        Empty on the engine with the package's own components; a resolver or a base model of a
        user's own runs only its own stage in Python; on the reference path every stage does
        (MuJoCo's physics aside). On the env, not in ``info``: every info value is numeric.
        """
        if self.compile_refusal is not None:
            return GENERAL_STAGES
        return self._engine.python_stages if self._engine is not None else python_stages(self)

    # -- observation ----------------------------------------------------------------------------
    def _obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Generous finite bounds of the flat observation (Gymnasium warns on infinite ones)."""
        r = self.robot
        t = r.n_task
        # joint bounds: the limits (an episode ends when a joint leaves them) plus one step's
        # worth of margin, so the terminal observation is still inside the space
        q_hi = np.maximum(np.abs(r.q_lower), np.abs(r.q_upper)) + 1.0
        lin = np.array(r.linear_task_axes)
        high = np.concatenate([
            np.full(r.n_position, 15.0),                       # end-effector position [m]
            np.ones(2 if self._planar else 4),                 # cos φ, sin φ or the quaternion
            np.where(lin, 20.0, 50.0),                         # end-effector velocity [m/s], [rad/s]
            np.where(lin, 30.0, np.pi),                        # target − end effector [m], [rad]
            q_hi,                                              # q [m], [rad]
            np.full(r.n, 50.0),                                # q̇ [m/s], [rad/s]
            [max(3.0, 1.5 * self.robot.manipulability_scale), 1.0],   # m, γ
        ])
        del t
        low = -high
        low[-2:] = 0.0
        if self._goal_size:  # the final target: a position, then cos φ, sin φ or a quaternion
            goal = np.concatenate([np.full(r.n_position, 15.0), np.ones(2 if self._planar else 4)])
            low, high = np.concatenate([low, -goal]), np.concatenate([high, goal])
        return low, high

    def _get_obs(self) -> np.ndarray:
        """The observation for the current state (layout in the class docstring)."""
        obs = self._obs_buffer
        fill_observation(obs, self._planar, self._ee, self._ee_vel,
                         pose_error_unchecked(self._status.target, self._ee), self._q, self._qd,
                         self._last["manipulability"], self._last["gamma"])
        return obs.astype(np.float32)

    # -- gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: draw the task, place the robot, settle the controllers."""
        super().reset(seed=seed)
        del options
        ref = self.task.reset(self.robot, self.control_dt, self.np_random)
        own_start = False
        if isinstance(self._start, np.ndarray):
            q0 = self._start.copy()
        elif self._start == "zero":
            q0 = np.zeros(self.robot.n)
        elif self._start == "home":
            q0 = self.robot.home_q.copy()
        else:
            assert self.task.start_q is not None  # set by task.reset
            q0 = self.task.start_q
            own_start = True
        self.plant.reset(q0, self.np_random)
        self.admittance.reset()
        self.sensor.reset(rng=self.np_random)
        self._progress = 0.0
        self._steps = 0
        self._read_plant()
        if not own_start:  # the path starts where the end effector is
            ref = self.task.start_from(self._ee, self.control_dt)
        sol = self.resolver.solve(self._q, np.zeros(self.robot.n_task))
        self._status = self.task.status(self._ee)
        n, t = self.robot.n, self.robot.n_task
        # every key a step's info has, so the reset's info has them too: nothing commanded yet
        self._last = {"manipulability": float(sol.manipulability), "gamma": float(sol.gamma),
                      "qdot": np.zeros(n), "xdot": np.zeros(t), "wrench": np.zeros(t),
                      "measured_wrench": np.zeros(t), "sensed_wrench": np.zeros(t),
                      "scale": 1.0, "primary": np.zeros(n), "secondary": np.zeros(n)}
        self._trace.clear()
        self._trace.append(self._ee_point())
        self._ready = True
        if self._goal_size:  # written once an episode: the steps leave the last entries alone
            self._obs_buffer[-self._goal_size:] = goal_observation(self._planar, ref.pose[-1])
        info = self._info(reward_components=dict.fromkeys(REWARD_NAMES, 0.0), unrecoverable=False)
        damping = self.admittance_params.damping[linear_axes(self.robot.n_task)]
        #: The episode's time limit [s] and in steps (the task's: its path at a slow pace).
        self.time_limit = float(self.task.time_limit(float(np.max(damping))))
        self.time_limit_steps = max(1, math.ceil(self.time_limit / self.control_dt - 1e-9))
        #: What an operator needs to start the episode (:data:`EPISODE_INFO_KEYS`): on the env,
        #: not in ``info``, so that the reset's info has the same numeric keys as every step's.
        self.episode_info = {
            "reference": ReferenceInfo(ref.t.copy(), ref.pose.copy(), ref.velocity.copy(),
                                       ref.segment.copy()),
            "admittance": self.admittance_params, "wrench_scale": self.wrench_scale.copy(),
            "control_dt": self.control_dt, "time_limit": self.time_limit,
            "observation_version": self.observation_version}
        if self._compile_wanted:
            self.compile_refusal = engine_refusal(self, MMPhriEnv)
        if self.compile_refusal is not None:
            self._engine = None
        elif self._engine is None or not self._engine.holds(0):  # new, or a component swapped
            self._engine = StepEngine([self])
        if self._engine is not None:
            self._engine.bind(0)  # this episode's path and settings
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), info

    def step(self, action: Any):
        """Apply the person's normalised wrench for one control period.

        Raises:
            MMPhriError: if the environment has not been reset.
            InvalidShapeError: if the action does not have the action space's shape.
            NonFiniteInputError: if it holds NaN or inf.
        """
        if not self._ready:
            raise MMPhriError("call reset() before step()")
        obs, reward, terminated, info = self.step_row(action)
        # the env's own time limit (the task's, set at reset): no TimeLimit wrapper needed
        truncated = not terminated and self._steps >= self.time_limit_steps
        return obs, reward, terminated, truncated, info

    def step_row(self, action: Any) -> tuple[np.ndarray, float, bool, dict[str, Any]]:
        """:meth:`step` without the time limit: obs, reward, terminated, info.

        On the engine (this env's one row) or the reference path. The native vector env steps
        a sub-env through it where the sub-envs cannot share one engine (it keeps the clock).
        """
        if self._engine is None:
            obs, reward, terminated, _, info = self._step_general(action)
            return obs, reward, terminated, info
        # a float array goes in as it is (float32 is widened exactly into the engine's row)
        if type(action) is np.ndarray and (action.dtype is _F64 or action.dtype is _F32):
            a = action
        else:
            a = as_real_array("action", action)
        if a.shape != self.action_space.shape:
            raise InvalidShapeError(
                f"action must have shape {self.action_space.shape}, got {a.shape}")
        engine = self._engine
        if engine.noisy and not np.isfinite(a).all():  # refused before the noise is drawn
            a = as_real_array("action", action)
            raise NonFiniteInputError(f"action contains NaN or inf: {a!r}")
        self._prev[0] = self._progress
        engine.q[0] = self._q  # the state the solve starts from is the env's
        row = self._action_row
        row[0] = a
        rows = engine.step(_ROW0, row, self._prev)
        lay = engine.layout
        c, b = rows.control[0], rows.state[0]
        code = int(rows.codes[0])
        success, lost, inside = bool(code & 4), bool(code & 2), bool(code & 1)
        # the env's state and info, as the reference path leaves and builds them
        self._steps += 1
        self._q: np.ndarray = b[lay.q]
        self._qd: np.ndarray = b[lay.qd]
        self._ee: np.ndarray = b[lay.ee]
        self._ee_vel: np.ndarray = b[lay.ee_vel]
        error, path_error, c0, c1, c2, c3, c4, reward, progress, task_progress = \
            b[lay.error:lay.task_progress + 1].tolist()
        self._progress = progress
        status = rows.statuses[0] if rows.statuses is not None else None
        self._status = (TaskStatus(b[lay.target], task_progress, success, lost, error, path_error)
                        if status is None else status)
        self._trace.append(b[lay.point])
        m, gamma, scale = c[lay.m:lay.scale + 1].tolist()
        self._last = {"manipulability": m, "gamma": gamma, "qdot": c[lay.qdot],
                      "xdot": c[lay.xdot], "wrench": c[lay.wrench],
                      "measured_wrench": c[lay.measured], "sensed_wrench": c[lay.sensed],
                      "scale": scale, "primary": c[lay.primary], "secondary": c[lay.secondary]}
        comps = dict(zip(REWARD_NAMES, (c0, c1, c2, c3, c4), strict=True))
        unrecoverable = lost or not inside
        info = self._info(comps, unrecoverable)
        if self.render_mode == "human":
            self.render()
        return rows.obs[0], reward, success or unrecoverable, info

    def _step_general(self, action: Any):
        """One step through the components' Python methods (see :meth:`step`)."""
        a = as_real_array("action", action)
        if a.shape != self.action_space.shape:
            raise InvalidShapeError(
                f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise NonFiniteInputError(f"action contains NaN or inf: {a!r}")
        # the action is validated here, where it enters; the stages below take it as it is
        a = np.minimum(np.maximum(a, -1.0), 1.0)
        wrench = a * self.wrench_scale
        measured = self.plant.apply_wrench_unchecked(wrench)
        sensed = self.sensor.step_unchecked(measured)
        xdot = self.admittance.step_unchecked(sensed)
        sol = self.resolver.solve(self._q, xdot)
        self.plant.drive_unchecked(sol.qdot, self.control_dt)
        self.plant.step_unchecked(self.frame_skip)
        self._steps += 1
        self._read_plant()
        status = self.task.step(self._ee, self._ee_vel)
        prev = self._progress
        self._progress = max(prev, status.progress)
        dt = self.control_dt
        w = self.weights
        m = float(sol.manipulability)
        # the unchecked twins of the reward terms: every input here is already finite and in range
        comps = {
            "progress": w.progress * float(R.progress_unchecked(prev, self._progress)),
            "completion": w.completion * R.completion(status.success),
            "platform": w.platform * float(R.platform_motion_unchecked(
                sol.qdot[: self.robot.n_platform], dt)),
            "manipulability": w.manipulability * float(R.manipulability_term_unchecked(
                m, self._m_scale, dt)),
            "effort": w.effort * float(R.effort_unchecked(a, dt)),
        }
        reward = 0.0  # summed in this order on every path (sum() rounds differently on 3.12+)
        for value in comps.values():
            reward += value
        q = self._q
        # NaN fails both comparisons, so a non-finite q counts as out of range too
        inside = bool(((q >= self.robot.q_lower) & (q <= self.robot.q_upper)).all())
        unrecoverable = status.lost or not inside
        terminated = bool(status.success or unrecoverable)
        self._status = status
        self._last = {"manipulability": m, "gamma": float(sol.gamma), "qdot": sol.qdot,
                      "xdot": xdot, "wrench": wrench, "measured_wrench": measured,
                      "sensed_wrench": sensed, "scale": float(sol.scale), "primary": sol.primary,
                      "secondary": sol.secondary}
        self._trace.append(self._ee_point())
        info = self._info(comps, unrecoverable)
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, terminated, False, info

    def _read_plant(self) -> None:
        """Read the plant's state once per step (every consumer below shares these copies)."""
        self._q = self.plant.q
        self._qd = self.plant.qdot
        self._ee = self.plant.ee_pose
        self._ee_vel = self.plant.ee_velocity

    # -- the row a vector env keeps of this env -------------------------------------------------
    def adopt_row(self, progress: float, steps: int) -> None:
        """Take back the state a vector env's engine stepped this env to, mid-episode.

        The components' own state (filter, admittance, base model, task counters) and the plant's
        are already theirs, updated in place by the engine; this reads the env's own state off
        the plant again (the engine's state stage reads the same values) and takes the
        episode's ``progress`` and ``steps``, after which the env steps on its own
        (:meth:`step_row`).
        """
        self._read_plant()
        self._progress, self._steps = float(progress), int(steps)
        if self._engine is not None:
            self._engine.bind(0)

    def extend_trace(self, ee: np.ndarray) -> None:
        """Append the end-effector pose ``ee`` to the drawn trace (a vector env's stepped row)."""
        self._trace.append(self._ee_point(ee))

    @property
    def goal_size(self) -> int:
        """How many entries the final target takes at the observation's end (0 in version 1)."""
        return self._goal_size

    def _ee_point(self, ee: np.ndarray | None = None) -> np.ndarray:
        """The end effector's position (``ee``, default the env's own) as a world point of the trace.

        Planar: on the overlay plane. The native vector env passes its row of the batched pose.
        """
        ee = self._ee if ee is None else ee
        if self._planar:
            return np.array([ee[0], ee[1], PLANAR_OVERLAY_HEIGHT])
        return np.array(ee[:3], dtype=np.float64)

    def _info(self, reward_components: dict[str, float],
              unrecoverable: bool | None = None) -> dict[str, Any]:
        """The step's ``info`` from the env's state (the one builder of a row's info).

        Every value is numeric, a numpy scalar or array (RL libraries that stack infos into
        tensors, torchrl's among them, need that), with the same keys every step and at reset;
        what is not numeric lives on the env (:attr:`python_stages`, :attr:`episode_info`).
        """
        st = self._status
        last = self._last
        f64 = np.float64
        count = self._count  # a numpy int64 from a cell: a tenth of np.int64(n)'s cost
        count[0] = self._steps
        info: dict[str, Any] = {
            "manipulability": f64(last["manipulability"]),
            "gamma": f64(last["gamma"]),
            "qdot": last["qdot"],
            # copies: the env keeps using its own arrays in the next step
            "q": self._q.copy(),
            "q_velocity": self._qd.copy(),
            "ee_pose": self._ee.copy(),
            "ee_velocity": self._ee_vel.copy(),
            "target": st.target,
            "tracking_error": f64(st.error),
            "path_error": f64(st.path_error),
            "progress": f64(self._progress),
            # 0-d arrays, not np.bool_: Gymnasium's vector envs batch np.bool_ into object arrays
            "is_success": _TRUE.copy() if st.success else _FALSE.copy(),
            "step": count[0],
        }
        for name, key in _REWARD_PAIRS:
            info[key] = f64(reward_components[name])
        for key in CONTROL_INFO_KEYS:
            if key in last:
                info[key] = last[key]
        if "scale" in last:  # the resolver's task scale (not "scale": torchrl's policies write that)
            info["task_scale"] = f64(last["scale"])
        if unrecoverable is not None:
            info["unrecoverable"] = _TRUE.copy() if unrecoverable else _FALSE.copy()
        return info

    # -- a shared MuJoCo model ------------------------------------------------------------------
    def share_model_with(self, other: MMPhriEnv) -> bool:
        """Step this env's plant on ``other``'s plant's MjModel (``MujocoPlant.share_model``).

        For the vector env, before the first reset; True if the model is now shared. Refused
        for an env class of one's own (its code may write the model), once this env has been
        reset or drawn, and where the plant refuses.
        """
        share = getattr(self.plant, "share_model", None)
        renderer = self._scene_renderer
        if (not type(self).__module__.startswith("mm_phri_env.") or self._ready or share is None
                or (renderer is not None and renderer._renderer is not None)
                or not share(other.plant)):
            return False
        scene = self.plant.mujoco_scene()
        if renderer is not None and scene is not None:
            renderer.model, renderer.data = scene
        return True

    # -- copies -----------------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        """The whole state, so that a copy or an unpickled env continues the same episode.

        MuJoCo's model and data, the controllers' and filters' states, the task's progress, the
        base model and every random generator are kept; the live renderer and viewer are not (a
        copy opens its own on its first render).
        """
        state = self.__dict__.copy()
        renderer = state.get("_scene_renderer")
        if renderer is not None:
            quiet = copy.copy(renderer)
            quiet._renderer = None
            quiet._viewer = None
            state["_scene_renderer"] = quiet
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`__getstate__` kept."""
        self.__dict__.update(state)

    # -- rendering ------------------------------------------------------------------------------
    @property
    def render_shadows(self) -> bool:
        """Whether ``rgb_array`` frames draw the light's shadows (off: see :mod:`~mm_phri_env.rendering`).

        Raises:
            MMPhriError: on setting it for an env whose plant has no MuJoCo scene.
        """
        return self._scene_renderer is not None and self._scene_renderer.shadows

    @render_shadows.setter
    def render_shadows(self, value: bool) -> None:
        if self._scene_renderer is None:
            raise MMPhriError("render_shadows needs a plant with a MuJoCo scene; this env's "
                              "plant has none (the kinematic plant draws nothing)")
        self._scene_renderer.shadows = value

    def render(self):
        """Render the current state.

        ``rgb_array``: an (height, width, 3) uint8 frame from ``camera`` with the end-effector trace
        (orange) and the intended path (grey) drawn in 3-D; ``human``: a passive MuJoCo viewer
        window (needs a display). Without a render mode: a warning and None.
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        assert self._scene_renderer is not None  # checked in __init__
        ref = self.task.reference
        path = None
        if ref is not None:
            if self._planar:
                path = np.column_stack([ref.pose[:, :2], np.full(len(ref.pose), PLANAR_OVERLAY_HEIGHT)])
            else:
                path = ref.pose[:, :3]
        trace = np.array(self._trace) if self._trace else np.zeros((0, 3))
        return self._scene_renderer.render(path, trace)

    def close(self) -> None:
        """Release the renderer and viewer."""
        if self._scene_renderer is not None:
            self._scene_renderer.close()


__all__ = ["CONTROL_INFO_KEYS", "EPISODE_INFO_KEYS", "GENERAL_STAGES", "OBSERVATION_VERSION",
           "OBSERVATION_VERSIONS", "PLANAR_OVERLAY_HEIGHT", "RESOLVER_STATE_SIZE", "MMPhriEnv",
           "check_observation_version", "episode_info", "fill_observation", "goal_observation",
           "goal_size"]
