"""The step engine: one compiled step over rows, for the single env (N = 1) and the vector env (N).

A step of an environment whose plant is one of this package's MuJoCo plants runs as a few
compiled passes over its rows (:func:`~mm_phri_env.envs._step_kernels.run_rows`) instead of
about forty small numpy calls:

1. the action, the wrench transducer, the F/T signal model and the admittance;
2. one batched resolver call (:meth:`Resolver.solve_packed`: the same compiled kernel, sample by
   sample, as :meth:`Resolver.solve`);
3. the base model and the servos, MuJoCo's physics (called from compiled code), the state, the
   task's progress and status, the reward terms, termination and the observation.

The single env is the engine at N = 1 and the native vector env the engine at N; neither has a
step of its own. Each component hands the engine its settings and state through its own public
methods (``kernel_settings``, ``kernel_state``, ``kernel_buffers``, ``kernel_arrays``,
``kernel_counters``), and the kernels update the components' own arrays in place through an
address table (:meth:`StepEngine.bind`), so a component can be inspected, copied or pickled
mid-episode and the engine reads nobody's private attributes.

A component of the user's own (a sensor or admittance subclass, a resolver, a base model, a task
with its own ``step``) runs its own method in Python for its stage alone, between compiled
passes (:func:`python_stages`); where MuJoCo's library cannot be called from compiled code, the
physics runs through the bindings. Python is left with the random draws (from the same
generators, in the same order as the reference path: sensor noise, then base slip), those stages
and the batched resolver call. Every formula is the one the components' Python methods run, in
the same order (several are literally shared), so the engine and the reference path (the env's
``compiled=False``) give bitwise-identical episodes; ``tests/test_engine.py`` checks that on both
robots with noise and slip on.

:func:`engine_refusal` says why an environment takes the reference path instead: a plant of
another kind (the kinematic plant, a user's), or an env class that overrides how the state is
read or ``info`` built.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import mujoco
import numpy as np

from mm_phri_env.control.admittance import AdmittanceController
from mm_phri_env.control.ft_sensor import ForceTorqueSensor
from mm_phri_env.envs import _step_kernels as SK
from mm_phri_env.envs.observation import goal_observation, goal_size
from mm_phri_env.exceptions import InvalidShapeError, MMPhriError, NonFiniteInputError
from mm_phri_env.redundancy import KernelResolver, make_resolver
from mm_phri_env.redundancy._soa_kernels import CHUNK
from mm_phri_env.redundancy.base import UNFIT_MESSAGE
from mm_phri_env.sim import _mujoco_calls
from mm_phri_env.sim.base_models import LAGGED_KIND, SWERVE_KIND
from mm_phri_env.sim.mobile_ur10e_plant import MobileUR10ePlant
from mm_phri_env.sim.mujoco_plant import MujocoPlant, PlanarPlant
from mm_phri_env.tasks import Task

if TYPE_CHECKING:
    from mm_phri_env.envs.base import MMPhriEnv

#: Height at which planar paths and traces are drawn [m] (just above the floor; envs.base
#: re-exports it).
PLANAR_OVERLAY_HEIGHT = 0.01

#: The plant classes whose transducer, drive and state the engine reproduces.
ENGINE_PLANTS = (MujocoPlant, PlanarPlant, MobileUR10ePlant)

#: The stages of a step, in order (``env.python_stages`` names those that run in Python).
STAGES = ("action", "transducer", "ft_sensor", "admittance", "resolver", "speed_limits",
          "base_model", "servos", "physics", "state", "task", "rewards", "observation",
          "termination")
#: The stages a component of a user's own runs in Python while the others stay compiled.
PYTHON_STAGES = {"ft_sensor": ("ft_sensor",), "admittance": ("admittance",),
                 "resolver": ("resolver", "speed_limits"), "base_model": ("base_model",),
                 "task": ("task",)}

_SITE = mujoco.mjtObj.mjOBJ_SITE
_F64, _I64 = np.dtype(np.float64), np.dtype(np.int64)
_NO_SLIPS = np.empty((1, 0))  # one row, no slip drawn (never written)
_DUMMY_F = np.zeros(1)  # what an unused slot points at (never read: its shape is 0)
_DUMMY_I = np.zeros(1, dtype=np.int64)


def engine_refusal(env: MMPhriEnv, base_class: type[MMPhriEnv]) -> str | None:
    """Why ``env`` must take the reference path, or None when the engine reproduces it.

    A component of the user's own does not refuse it: its stage alone runs in Python
    (:func:`python_stages`). ``base_class`` is the env base class whose state reads and info
    the engine reproduces (passed in, so this lower module never imports the env's).
    """
    plant = env.plant
    if type(plant) not in ENGINE_PLANTS:
        return f"the plant is a {type(plant).__name__}, not one of this package's MuJoCo plants"
    for what, obj, cls in (("sensor", env.sensor, ForceTorqueSensor),
                           ("admittance", env.admittance, AdmittanceController)):
        if not isinstance(obj, cls):
            return f"the {what} is a {type(obj).__name__}, not a {cls.__name__}"
    for name in ("_info", "_get_obs", "_read_plant"):
        if getattr(type(env), name) is not getattr(base_class, name):
            return f"{type(env).__name__} overrides {name}()"
    return None


def compiled_resolver(resolver: Any) -> bool:
    """Whether the engine can call ``resolver``'s packed kernel in place of its ``solve``."""
    res = type(resolver)
    return issubclass(res, KernelResolver) and all(
        getattr(res, m) is getattr(KernelResolver, m)
        for m in ("solve", "solve_rows", "solve_packed"))


def compiled_task(task: Any) -> bool:
    """Whether the engine can run ``task``'s progress and status itself."""
    cls = type(task)
    return isinstance(task, Task) and cls.step is Task.step and cls.status is Task.status


def python_stages(env: MMPhriEnv) -> tuple[str, ...]:
    """The stages (of :data:`STAGES`) the engine runs through ``env``'s components' Python methods.

    Empty when every component is the package's own. A subclass of the F/T sensor or of the
    admittance adds ``ft_sensor`` or ``admittance`` (its ``step_unchecked``), a resolver of the
    user's own ``resolver`` and ``speed_limits`` (its ``solve``), a base model ``base_model`` (the
    plant's drive), a task with its own ``step`` or ``status`` ``task``. Only meaningful where
    :func:`engine_refusal` is None.
    """
    stages: list[str] = []
    if type(env.sensor) is not ForceTorqueSensor:
        stages += PYTHON_STAGES["ft_sensor"]
    if type(env.admittance) is not AdmittanceController:
        stages += PYTHON_STAGES["admittance"]
    if not compiled_resolver(env.resolver):
        stages += PYTHON_STAGES["resolver"]
    if env.plant.base_kernel(env.control_dt) is None:  # type: ignore[attr-defined]
        stages += PYTHON_STAGES["base_model"]
    if not compiled_task(env.task):
        stages += PYTHON_STAGES["task"]
    return tuple(stages)


class Layout(NamedTuple):
    """Where each quantity lies in the engine's control rows and state rows (named slices).

    Control row: ``action``, ``wrench``, ``measured``, ``sensed``, ``xdot``, ``solution`` (q̇,
    primary, secondary, m, γ, task scale: :meth:`Resolver.solve_packed`'s columns), of which
    ``qdot``, ``primary``, ``secondary``, and the columns ``m``, ``gamma``, ``scale``; then the
    servo ``command``. State row: ``q``, ``qd``, ``ee``, ``ee_vel``, ``target``, ``point`` (the
    trace's), and the columns ``error``, ``path_error``, ``terms`` (the five reward terms),
    ``reward``, ``progress``, ``task_progress``, ``success``, ``lost``.
    """

    control_size: int
    action: slice
    wrench: slice
    measured: slice
    sensed: slice
    xdot: slice
    solution: slice
    qdot: slice
    primary: slice
    secondary: slice
    m: int
    gamma: int
    scale: int
    command: slice
    state_size: int
    q: slice
    qd: slice
    ee: slice
    ee_vel: slice
    target: slice
    point: slice
    error: int
    path_error: int
    terms: slice
    reward: int
    progress: int
    task_progress: int
    success: int
    lost: int


def layouts(n: int, t: int, planar: bool) -> Layout:
    """The :class:`Layout` of a robot of ``n`` joints and ``t`` task axes (the kernels' layout)."""
    L = 3 if planar else 7
    s = 5 * t  # the solution's first column
    k = 2 * n + 2 * L + t + 3  # the tracking error's column
    return Layout(
        5 * t + 4 * n + 3, slice(0, t), slice(t, 2 * t), slice(2 * t, 3 * t),
        slice(3 * t, 4 * t), slice(4 * t, 5 * t), slice(s, s + 3 * n + 3), slice(s, s + n),
        slice(s + n, s + 2 * n), slice(s + 2 * n, s + 3 * n), s + 3 * n, s + 3 * n + 1,
        s + 3 * n + 2, slice(s + 3 * n + 3, s + 4 * n + 3),
        k + 12, slice(0, n), slice(n, 2 * n), slice(2 * n, 2 * n + L),
        slice(2 * n + L, 2 * n + L + t), slice(2 * n + L + t, 2 * n + 2 * L + t),
        slice(k - 3, k), k, k + 1, slice(k + 2, k + 7), k + 7, k + 8, k + 9, k + 10, k + 11)


def info_columns(lay: Layout) -> dict[str, tuple[str, slice | int]]:
    """Where each step info value the rows hold lies: key → (``"control"`` or ``"state"``, columns).

    The keys of :data:`~mm_phri_env.envs.vector.STEP_INFO_KEYS` that are columns of the rows
    (``is_success``, ``unrecoverable`` and ``step`` are not: they come from the codes and the
    step count). The vector env's info and a compiled recorder both read the rows through it.
    """
    return {"manipulability": ("control", lay.m), "gamma": ("control", lay.gamma),
            "qdot": ("control", lay.qdot), "q": ("state", lay.q), "q_velocity": ("state", lay.qd),
            "ee_pose": ("state", lay.ee), "ee_velocity": ("state", lay.ee_vel),
            "target": ("state", lay.target), "tracking_error": ("state", lay.error),
            "path_error": ("state", lay.path_error), "progress": ("state", lay.progress),
            "xdot": ("control", lay.xdot), "wrench": ("control", lay.wrench),
            "measured_wrench": ("control", lay.measured), "sensed_wrench": ("control", lay.sensed),
            "task_scale": ("control", lay.scale), "primary": ("control", lay.primary),
            "secondary": ("control", lay.secondary)}


class EngineSettings(NamedTuple):
    """What every row of one engine shares (:func:`engine_settings`).

    Rows of unequal settings cannot step together.
    """

    fstat: np.ndarray
    istat: np.ndarray
    reals: np.ndarray
    sw_rows: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    vel_rows: np.ndarray
    weights: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    look_ahead: int
    base_kind: int
    slip: bool
    noisy: bool
    python_stages: tuple[str, ...]
    resolver: type
    resolver_state: tuple[np.ndarray, ...]


def engine_settings(env: MMPhriEnv) -> EngineSettings:
    """``env``'s :class:`EngineSettings`, gathered from its components' public methods.

    Read afresh at each reset, so a setting changed mid-episode takes effect at the next one.
    """
    robot = env.robot
    plant: Any = env.plant  # one of ENGINE_PLANTS (engine_refusal is None)
    pk = plant.kernel_settings()
    n_p = robot.n_platform
    bk = plant.base_kernel(env.control_dt)
    kind = -1 if bk is None else bk.kind
    lag_alpha = slip_std = 0.0
    sw_rows, sw_params = np.zeros((0, 8)), np.zeros(6)
    if bk is not None:
        lag_alpha, slip_std = bk.lag_alpha, bk.slip_std
        sw_rows, sw_params = bk.swerve_rows, bk.swerve_params
    sensor, adm = env.sensor, env.admittance
    _check_sizes(env, pk)
    fstat, istat = SK.pack_settings(
        np.array(env.wrench_scale, dtype=np.float64), pk.weight,
        np.array(sensor.bias, dtype=np.float64), adm.kernel_settings(), sw_params, pk.ctrl_lower,
        pk.ctrl_upper,
        (float(sensor.alpha), lag_alpha, slip_std, pk.wheel_radius, float(env.control_dt)),
        (int(pk.transducer), int(n_p), kind, int(pk.module_ids.shape[0] > 0),
         pk.module_ids.shape[0]), pk.ft_ids, pk.act_ids, pk.module_ids, pk.wheel_ids)
    task = env.task
    tk = task.kernel_arrays() if compiled_task(task) else None
    tol, settle, lost = ((tk.settle[0], tk.settle[1], tk.lost_distance) if tk is not None
                         else (0.0, 0.0, 0.0))
    tol2 = 0.0 if tk is None else tk.tol2
    reals = np.array([robot.manipulability_scale, PLANAR_OVERLAY_HEIGHT, tol2, tol, settle, lost],
                     dtype=np.float64)
    w = env.weights
    resolver: Any = env.resolver
    # a compiled resolver's parameters (rows solved with one resolver must agree on them)
    state = (tuple(np.array(a) for a in resolver.kernel_arrays()[7:])
             if compiled_resolver(resolver) else ())
    return EngineSettings(
        fstat, istat, reals, np.ascontiguousarray(sw_rows, dtype=np.float64), pk.qpos_adr,
        pk.dof_adr, pk.vel_rows,
        np.array([w.progress, w.completion, w.platform, w.manipulability, w.effort]),
        np.array(robot.q_lower, dtype=np.float64), np.array(robot.q_upper, dtype=np.float64),
        0 if tk is None else int(tk.look_ahead), kind, kind == LAGGED_KIND and slip_std != 0.0,
        bool(sensor.noisy), python_stages(env), type(resolver), state)


def _check_sizes(env: MMPhriEnv, pk: Any) -> None:
    """Refuse components whose settings do not have the robot's sizes (they would be misread).

    Raises:
        InvalidShapeError: naming the component, its size and the robot's.
    """
    t, n = env.robot.n_task, env.robot.n
    sensor, adm = env.sensor, env.admittance
    for what, shape, want in (("the wrench scale", np.shape(env.wrench_scale), (t,)),
                              ("the sensor's bias", np.shape(sensor.bias), (t,)),
                              ("the sensor's noise", np.shape(sensor.noise_std), (t,)),
                              ("the admittance's axes", (adm.n,), (t,)),
                              ("the servos' limits", pk.ctrl_lower.shape, (n,))):
        if shape != want:
            raise InvalidShapeError(
                f"{what} must have shape {want} (the robot's {t} task axes, {n} joints), got "
                f"{shape}: build the component for {env.robot.name}")


def same_settings(a: Any, b: Any) -> bool:
    """Whether two settings (nested tuples of arrays, numbers, strings and types) are equal.

    Arrays compare bit for bit (their dtype, shape and bytes): settings that differ only in the
    sign of a zero count as different, so such rows step apart, never wrongly together.
    """
    if isinstance(a, tuple | list):
        if not (isinstance(b, tuple | list) and len(a) == len(b)):
            return False
        for x, y in zip(a, b, strict=True):
            if not same_settings(x, y):
                return False
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape
                and a.dtype == b.dtype and a.tobytes() == b.tobytes())
    return bool(a == b)


def _components(env: MMPhriEnv) -> tuple[Any, ...]:
    """The objects an engine's rows hold of ``env`` (a swapped one needs a new engine or a bind)."""
    plant = env.plant
    return (plant, plant.base_model, env.task, env.sensor, env.admittance,
            env.resolver)


def put_solution(ctl: np.ndarray, sol: Any, layout: Layout) -> None:
    """Write a resolver's :class:`Solution` into control rows, in place.

    ``ctl`` is one row (control size,) or rows (K, control size); ``sol`` the matching solve.
    """
    ctl[..., layout.qdot] = sol.qdot
    ctl[..., layout.primary] = sol.primary
    ctl[..., layout.secondary] = sol.secondary
    ctl[..., layout.m] = sol.manipulability
    ctl[..., layout.gamma] = sol.gamma
    ctl[..., layout.scale] = sol.scale


class EngineRows(NamedTuple):
    """One step of the rows ``idx`` (row k is row idx[k]): what :meth:`StepEngine.step` returns.

    ``control`` (K, control size) and ``state`` (K, state size) in :class:`Layout`'s layout;
    ``obs`` (K, observation size) float32; ``codes`` (K,) ``4 · success + 2 · lost + inside``;
    ``statuses``: each row's :class:`TaskStatus` where the task's own step ran, else None.
    """

    control: np.ndarray
    state: np.ndarray
    obs: np.ndarray
    codes: np.ndarray
    statuses: list[Any] | None


class StepEngine:
    """The compiled step of N environments' rows (N = 1: the single env; see the module docstring).

    Built for environments whose :func:`engine_refusal` is None and whose
    :func:`engine_settings` agree; :meth:`bind` (after each row's reset, and lazily after a copy)
    takes each row's arrays, :meth:`step` steps the rows ``idx``.

    Attributes:
        q: (N, n) each row's joint positions, for the resolver's solve (written by each step).
        layout: the rows' :class:`Layout`.
        python_stages: the stages its rows run in Python (:func:`python_stages`).
    """

    def __init__(self, envs: Sequence[MMPhriEnv]) -> None:
        if not envs:
            raise MMPhriError("a step engine needs at least one environment")
        self.envs = list(envs)
        e0 = self.envs[0]
        robot = e0.robot
        N = len(self.envs)
        self._n, self._t, self._np = robot.n, robot.n_task, robot.n_platform
        self._planar = robot.pose_layout == "planar"
        self.layout = layouts(self._n, self._t, self._planar)
        self._dt, self._skip = e0.control_dt, e0.frame_skip
        self._obs_len = e0.observation_space.shape[0]  # type: ignore[index]
        self._goal = goal_size(self._t) if e0.observation_version >= 2 else 0
        self.q = np.zeros((N, self._n))
        self._quats = np.zeros((N, 4))
        self._vel6s = np.zeros((N, 6))
        self._obs64 = np.zeros((N, self._obs_len))
        self._addr = np.zeros((N, SK.N_SLOTS), dtype=np.intp)
        self._path_len = np.zeros(N, dtype=np.int64)
        self._sizes = np.zeros(SK.N_SIZES, dtype=np.int64)
        self._keep: list[Any] = [None] * N  # the arrays each row's addresses point into
        self._held: list[tuple[Any, ...] | None] = [None] * N
        self._bound = np.zeros(N, dtype=bool)
        self._ready = False  # every row bound
        #: Solve each row in the compiled pass (a compiled resolver, fewer rows than its batched
        #: kernel's chunk); False: one batched call between passes, as for many rows (the same bits).
        self.solve_in_pass = True
        self.settings = engine_settings(e0)
        self._apply(self.settings)

    # -- settings and the plan of passes --------------------------------------------------------
    def _apply(self, s: EngineSettings) -> None:
        """Take ``s`` as the rows' settings and plan the passes (compiled runs and Python stages)."""
        self.settings = s
        self.python_stages = s.python_stages
        e0 = self.envs[0]
        plant: Any = e0.plant
        py = set(s.python_stages)
        self._compiled_res = "resolver" not in py
        #: Whether MuJoCo's calls are made from compiled code (else through the bindings).
        self.compiled_physics = (_mujoco_calls.AVAILABLE
                                 and type(plant).step_unchecked is MujocoPlant.step_unchecked
                                 and "step_unchecked" not in getattr(plant, "__dict__", {}))
        python: dict[int, Any] = {}
        if "ft_sensor" in py:
            python[SK.S_FT] = self._py_sensor
        if "admittance" in py:
            python[SK.S_ADMITTANCE] = self._py_admittance
        if "base_model" in py:
            python[SK.S_DRIVE] = self._py_drive
        if not self.compiled_physics:
            python[SK.S_PHYSICS] = self._py_physics
        if "task" in py:
            python[SK.S_TASK] = self._py_task
        slip = s.slip and SK.S_DRIVE not in python
        # the passes with the solve compiled, row by row (a compiled resolver, fewer rows than
        # its batched kernel's chunk), and with the solve as one batched call
        self._plan_rows = _plan(python, slip, self._draw_slips) if self._compiled_res else None
        self._plan_batched = _plan({**python, SK.S_SOLVE: self._solve}, slip, self._draw_slips)
        #: Whether the sensor draws noise (a caller refuses a non-finite action before the draw).
        self.noisy = s.noisy
        self._draw = self.noisy and "ft_sensor" not in py  # the engine draws it (else the sensor)
        self._res_arrays = self._resolver_arrays()

    def _resolver_arrays(self) -> tuple[Any, ...]:
        """The first row's resolver's compiled arrays (a placeholder's for one of the user's own)."""
        e0 = self.envs[0]
        resolver: Any = e0.resolver
        if not self._compiled_res:  # the kernel's (unused) solve arguments: a compiled resolver's
            resolver = make_resolver("mpp", e0.robot)
        return resolver.kernel_arrays()

    # -- binding a row --------------------------------------------------------------------------
    def holds(self, i: int) -> bool:
        """Whether row ``i``'s components are the objects bound (a swapped one needs a bind)."""
        held = self._held[i]
        return held is not None and all(
            a is b for a, b in zip(held, _components(self.envs[i]), strict=True))

    def bind(self, i: int) -> bool:
        """Take row ``i``'s settings and arrays (after its reset); False if its settings differ.

        A single-row engine adopts the new settings; an engine of several rows keeps its own and
        leaves the row unbound (the caller steps it another way until the settings agree again).
        """
        env = self.envs[i]
        s = engine_settings(env)
        if len(self.envs) == 1:
            self._apply(s)
        elif not same_settings(tuple(s), tuple(self.settings)):
            self._bound[i] = False
            self._ready = False
            return False
        self._bind_arrays(i)
        return True

    def _bind_arrays(self, i: int) -> None:
        """Take row ``i``'s arrays under the engine's settings (checked, then written).

        Raises:
            InvalidShapeError: on a component state or MuJoCo buffer of another shape than the
                engine's kernels view (named), before the row's addresses change.
        """
        env = self.envs[i]
        self._bound[i] = False
        self._ready = False
        plant: Any = env.plant
        n_p = self._np
        py = set(self.python_stages)
        buf = plant.kernel_buffers()
        tare, visual = plant.kernel_state()
        if "ft_sensor" in py:
            filt = _DUMMY_F
        else:
            filt = env.sensor.kernel_state()
        if "admittance" in py:
            adm_x = adm_v = _DUMMY_F
        else:
            adm_x, adm_v = env.admittance.kernel_state()
        if "base_model" in py:
            lag = steer = wheel = heading = _DUMMY_F
        else:
            lag, steer, wheel, heading = plant.base_model.kernel_state(n_p)
        task = env.task
        if "task" in py:
            t_pos, t_pose, t_corner, m = _DUMMY_F, _DUMMY_F, _DUMMY_I, 0
            counts, speed = _DUMMY_I, _DUMMY_F
        else:
            tk = task.kernel_arrays()
            t_pos, t_pose, t_corner, m = tk.pos, tk.pose, tk.corner, tk.pos.shape[0]
            counts, speed = task.kernel_counters()
        f_arrays = (filt, adm_x, adm_v, lag, steer, wheel, heading, tare, visual, buf.qpos,
                    buf.qvel, buf.site_xpos, buf.site_xmat, buf.xipos, buf.sensordata,
                    buf.xfrc_applied, buf.ctrl, buf.body_quat, t_pos, t_pose, speed)
        i_arrays = (t_corner, counts)
        for slot, a in enumerate(f_arrays):
            _check_addressable(a, _F64, SK.SLOT_NAMES[slot])
        for slot, a in enumerate(i_arrays, start=len(f_arrays)):
            _check_addressable(a, _I64, SK.SLOT_NAMES[slot])
        self._check_shapes(py, f_arrays, i_arrays, m)
        pk = plant.kernel_settings()
        own_base = "base_model" not in py
        sizes = np.array([
            buf.qpos.shape[0], buf.qvel.shape[0], buf.site_xpos.shape[0], buf.xipos.shape[0],
            buf.sensordata.shape[0], buf.ctrl.shape[0], lag.shape[0] if own_base else 0,
            steer.shape[0] if own_base else 0, heading.shape[0] if own_base else 0,
            tare.shape[0], visual.shape[0], int(self._planar), pk.ee_site, int(pk.acc_stage),
            self._skip, self.settings.look_ahead], dtype=np.int64)
        if self._bound.any() and not np.array_equal(sizes, self._sizes):
            raise MMPhriError(
                f"row {i}'s MuJoCo model or component states differ in shape from the other rows' "
                f"({dict(zip(SK.SIZE_NAMES, sizes.tolist(), strict=True))} against "
                f"{dict(zip(SK.SIZE_NAMES, self._sizes.tolist(), strict=True))})")
        row = self._addr[i]
        SK.addresses((*f_arrays, *i_arrays), row)  # the slots in SLOT_NAMES' order
        row[SK.A_MODEL], row[SK.A_DATA] = buf.model_address, buf.data_address
        self._path_len[i] = m
        self._sizes[:] = sizes
        if i == 0:  # the resolver every row's solve runs (its arrays hold its current settings)
            self._res_arrays = self._resolver_arrays()
        self._keep[i] = (f_arrays, i_arrays, plant.model, plant.data)
        self._held[i] = _components(env)
        self.q[i] = plant.q
        if self._goal:
            ref = task.reference
            assert ref is not None  # bound after a reset
            self._obs64[i, -self._goal:] = goal_observation(self._planar, ref.pose[-1])
        self._bound[i] = True
        self._ready = bool(self._bound.all())

    def _check_shapes(self, py: set[str], f_arrays: tuple[np.ndarray, ...],
                      i_arrays: tuple[np.ndarray, ...], m: int) -> None:
        """Refuse a row whose arrays have other shapes than the kernels view them with."""
        t, n_p, L = self._t, self._np, 3 if self._planar else 7
        d = 2 if self._planar else 3
        (filt, adm_x, adm_v, lag, steer, wheel, heading, tare, visual, qpos, qvel, site_xpos,
         site_xmat, xipos, sensordata, xfrc, ctrl, body_quat, t_pos, t_pose, speed) = f_arrays
        t_corner, counts = i_arrays
        nbody, nsite = xipos.shape[0], site_xpos.shape[0]
        s = self.settings
        nw = int(s.sw_rows.shape[0])
        want: list[tuple[str, np.ndarray, tuple[int, ...]]] = [
            ("site_xpos", site_xpos, (nsite, 3)), ("site_xmat", site_xmat, (nsite, 9)),
            ("xipos", xipos, (nbody, 3)), ("xfrc_applied", xfrc, (nbody, 6)),
            ("body_quat", body_quat, (nbody, 4))]
        if "ft_sensor" not in py:
            want.append(("the sensor's filter", filt, (t,)))
        if "admittance" not in py:
            want += [("the admittance's position", adm_x, (t,)),
                     ("the admittance's velocity", adm_v, (t,))]
        if s.base_kind == LAGGED_KIND:
            want.append(("the lag state", lag, (n_p,)))
        elif s.base_kind == SWERVE_KIND:
            want += [("the steering angles", steer, (nw,)), ("the wheel speeds", wheel, (nw,)),
                     ("the heading cell", heading, (1,))]
        if "task" not in py:
            want += [("the path's positions", t_pos, (m, d)), ("the path", t_pose, (m, L)),
                     ("the path's corners", t_corner, (m,)), ("the task's counters", counts, (2,)),
                     ("the task's speed cell", speed, (1,))]
        for what, a, shape in want:
            if a.shape != shape:
                raise InvalidShapeError(
                    f"{what} has shape {a.shape}, the engine's kernels view it as {shape}")
        del tare, visual, qpos, qvel, sensordata, ctrl

    # -- copies: addresses belong to one process's arrays; a copy binds its own ------------------
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        N = len(self.envs)
        state["_addr"] = np.zeros_like(self._addr)
        state["_keep"] = [None] * N
        state["_held"] = [None] * N
        state["_bound"] = np.zeros(N, dtype=bool)
        state["_ready"] = False
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    # -- the step ---------------------------------------------------------------------------------
    def step(self, idx: np.ndarray, actions: np.ndarray, prev: np.ndarray) -> EngineRows:
        """Step the rows ``idx`` (int64 (K,)) under ``actions`` (K, t) from progress ``prev`` (K,).

        Raises:
            NonFiniteInputError: on an action with NaN or inf (before any row moves; where the
                sensor is noisy, check before, as the noise is drawn first), or the resolver's
                refusal (before any row is driven).
        """
        shared, tail = self.pass_arrays()  # after a copy: binds the copy's own arrays first
        K = idx.shape[0]
        lay = self.layout
        envs = self.envs
        plan = self._plan_rows if self._in_pass(K) and self._plan_rows is not None else self._plan_batched
        if self._draw and K == 1:  # each row's own generator, in the reference path's order
            noises = envs[int(idx[0])].sensor.draw_noise().reshape(1, -1)
        elif self._draw:
            noises = np.array([envs[i].sensor.draw_noise() for i in idx.tolist()])
        else:
            noises = np.empty((K, 0))
        ctl = np.empty((K, lay.control_size))
        block = np.empty((K, lay.state_size))
        obs = np.empty((K, self._obs_len), dtype=np.float32)
        codes = np.empty(K, dtype=np.int64)
        if actions.dtype is not _F64 or not actions.flags.c_contiguous:
            actions = np.ascontiguousarray(actions, dtype=np.float64)
        if prev.dtype is not _F64 or not prev.flags.c_contiguous:
            prev = np.ascontiguousarray(prev, dtype=np.float64)
        work = _Work(idx, actions, noises, _NO_SLIPS if K == 1 else np.empty((K, 0)), prev, ctl,
                     block, obs, codes, None)
        for start, stop, python in plan:
            if python is not None:
                python(work)
                continue
            k = SK.run_rows(start, stop, idx, work.actions, work.noises, work.slips, work.prev,
                            *shared, ctl, block, obs, *tail, codes)  # type: ignore[call-arg]
            if k >= 0:
                self.refuse(k, int(idx[k]), int(codes[k]), ctl, work.actions)
        return EngineRows(ctl, block, obs, codes, work.statuses)

    def _in_pass(self, K: int) -> bool:
        """Whether ``K`` rows are solved inside the compiled pass (else in one batch between passes)."""
        return self._plan_rows is not None and K < CHUNK and self.solve_in_pass

    def one_pass(self, K: int) -> bool:
        """Whether a step of ``K`` rows is one compiled pass: every stage compiled, no draw.

        Where it is, a loop of one's own may call :func:`~mm_phri_env.envs._step_kernels.run_rows`
        over every stage (``SK.S_ACTION`` to ``SK.S_END``) with :meth:`pass_arrays` and get
        :meth:`step`'s bits (the study's compiled episodes do).
        """
        return (self._in_pass(K) and self._plan_rows is not None
                and len(self._plan_rows) == 1 and self._plan_rows[0][2] is None and not self._draw)

    def split_at_solve(self) -> bool:
        """Whether a step can be two compiled passes with :meth:`solve_between` between them.

        The passes are ``SK.S_ACTION`` to ``SK.S_SOLVE`` and ``SK.S_SOLVE + 1`` to ``SK.S_END``:
        :meth:`step`'s own plan for as many rows as the batched resolver's chunk, where every
        component is the package's own and no noise is drawn.
        """
        return (self._compiled_res and not self._draw and self._plan_batched == [
            (SK.S_ACTION, SK.S_SOLVE, None), (SK.S_SOLVE, SK.S_SOLVE + 1, self._solve),
            (SK.S_SOLVE + 1, SK.S_END, None)])

    def solve_between(self, idx: np.ndarray, ctl: np.ndarray) -> None:
        """The batched solve of the rows ``idx`` between two passes, into their control rows ``ctl``.

        Raises:
            NonFiniteInputError: the resolver's refusal.
        """
        lay = self.layout
        ctl[:, lay.solution] = self.envs[0].resolver.solve_packed(
            np.ascontiguousarray(self.q[idx]), np.ascontiguousarray(ctl[:, lay.xdot]))

    def pass_arrays(self) -> tuple[tuple[Any, ...], tuple[np.ndarray, ...]]:
        """:func:`~mm_phri_env.envs._step_kernels.run_rows`'s shared arguments, as they are now.

        ``(addr … q)`` (after ``prev``) and ``(obs64, quats, vel6s)`` (after ``obs32``); every
        row bound first (as :meth:`step` does after a copy).
        """
        if not self._ready:
            for i in np.flatnonzero(~self._bound).tolist():
                self._bind_arrays(i)
        s = self.settings
        dh, prismatic, base, tool, _, task_rows, m_rows, params, opts, qdot_max = self._res_arrays
        return ((self._addr, self._path_len, self._sizes, s.fstat, s.istat, s.reals, s.sw_rows,
                 s.qpos_adr, s.dof_adr, s.vel_rows, s.weights, s.q_lower, s.q_upper, dh,
                 prismatic, base, tool, task_rows, m_rows, params, opts, qdot_max, self.q),
                (self._obs64, self._quats, self._vel6s))

    def refuse(self, k: int, i: int, code: int, ctl: np.ndarray, actions: np.ndarray) -> None:
        """Raise the error for the compiled pass's refusal of sample ``k`` (row ``i``)."""
        if code == SK.NONFINITE_ACTION:
            raise NonFiniteInputError(f"action contains NaN or inf: {actions[k]!r}")
        if code == SK.SOLVE_UNFIT:
            raise NonFiniteInputError(UNFIT_MESSAGE)
        raise NonFiniteInputError(
            f"q or xdot contains NaN or inf (sample {k}: q={self.q[i]!r}, "
            f"xdot={ctl[k, self.layout.xdot]!r})")

    # -- the stages that run in Python ----------------------------------------------------------
    def _solve(self, w: _Work) -> None:
        """The resolver: one batched call (its packed kernel, or its own ``solve``)."""
        lay = self.layout
        idx, ctl = w.idx, w.ctl
        resolver = self.envs[0].resolver
        if self._compiled_res:
            self.solve_between(idx, ctl)
        elif len(self.envs) == 1:  # one row: the solve of one sample, as the reference path's
            put_solution(ctl[0], resolver.solve(self.q[0].copy(), ctl[0, lay.xdot].copy()), lay)
        elif all(self.envs[i].resolver is resolver for i in idx.tolist()):  # one batched solve
            put_solution(ctl, resolver.solve(self.q[idx], ctl[:, lay.xdot]), lay)
        else:  # resolvers of one's own, one per row (their settings cannot be compared)
            for k, i in enumerate(idx.tolist()):
                own = self.envs[i].resolver
                put_solution(ctl[k], own.solve(self.q[i].copy(), ctl[k, lay.xdot].copy()), lay)

    def _draw_slips(self, w: _Work) -> None:
        """The lagged base's slip, from each row's own generator, after the solve."""
        n_p = self._np
        w.slips = np.array([self.envs[i].plant.base_model.draw_slip(n_p)
                            for i in w.idx.tolist()])

    def _py_sensor(self, w: _Work) -> None:
        lay = self.layout
        for k, i in enumerate(w.idx.tolist()):
            w.ctl[k, lay.sensed] = self.envs[i].sensor.step_unchecked(w.ctl[k, lay.measured].copy())

    def _py_admittance(self, w: _Work) -> None:
        lay = self.layout
        for k, i in enumerate(w.idx.tolist()):
            w.ctl[k, lay.xdot] = self.envs[i].admittance.step_unchecked(
                w.ctl[k, lay.sensed].copy())

    def _py_drive(self, w: _Work) -> None:
        """Each plant's own drive, with the base model of the user's own."""
        lay, dt = self.layout, self._dt
        for k, i in enumerate(w.idx.tolist()):
            w.ctl[k, lay.command] = self.envs[i].plant.drive_unchecked(w.ctl[k, lay.qdot], dt)

    def _py_physics(self, w: _Work) -> None:
        """MuJoCo's calls through the bindings, row by row (the same calls as the compiled pass)."""
        skip, site, spatial = self._skip, int(self._sizes[SK.Z_EE_SITE]), not self._planar
        for i in w.idx.tolist():
            plant: Any = self.envs[i].plant
            plant.step_unchecked(skip)
            model, data = plant.model, plant.data
            if spatial:
                mujoco.mju_mat2Quat(self._quats[i], data.site_xmat[site])
            mujoco.mj_objectVelocity(model, data, _SITE, site, self._vel6s[i], 0)

    def _py_task(self, w: _Work) -> None:
        """Each row's own task step, between the compiled state and finish stages."""
        lay = self.layout
        statuses = []
        for k, i in enumerate(w.idx.tolist()):
            out = w.block[k]
            status = self.envs[i].task.step(out[lay.ee], out[lay.ee_vel])
            out[lay.target] = status.target
            out[lay.error] = status.error
            out[lay.path_error] = status.path_error
            out[lay.task_progress] = status.progress
            out[lay.success] = 1.0 if status.success else 0.0
            out[lay.lost] = 1.0 if status.lost else 0.0
            statuses.append(status)
        w.statuses = statuses


def _plan(python: dict[int, Any], slip: bool, draw_slips: Any) -> list[tuple[int, int, Any]]:
    """The passes of a step, in order.

    Compiled runs of stages (start, stop, None), the Python stages (code, code + 1, handler)
    between them, and the slip's draw (code, code, handler) before the drive.
    """
    plan: list[tuple[int, int, Any]] = []
    start = SK.S_ACTION
    for code in range(SK.S_ACTION, SK.S_END):
        if slip and code == SK.S_DRIVE:
            if start < code:
                plan.append((start, code, None))
            plan.append((code, code, draw_slips))
            start = code
        if code in python:
            if start < code:
                plan.append((start, code, None))
            plan.append((code, code + 1, python[code]))
            start = code + 1
    if start < SK.S_END:
        plan.append((start, SK.S_END, None))
    return plan


class _Work:
    """One step's arrays, handed from pass to pass (the Python stages fill in their parts)."""

    __slots__ = (
        "actions",
        "block",
        "codes",
        "ctl",
        "idx",
        "noises",
        "obs",
        "prev",
        "slips",
        "statuses",
    )

    def __init__(self, idx: np.ndarray, actions: np.ndarray, noises: np.ndarray,
                 slips: np.ndarray, prev: np.ndarray, ctl: np.ndarray, block: np.ndarray,
                 obs: np.ndarray, codes: np.ndarray, statuses: list[Any] | None) -> None:
        self.idx, self.actions, self.noises, self.slips, self.prev = idx, actions, noises, slips, prev
        self.ctl, self.block, self.obs, self.codes, self.statuses = ctl, block, obs, codes, statuses


def _check_addressable(a: Any, dtype: np.dtype, name: str) -> None:
    """Refuse ``a`` for an address slot unless it is a C-contiguous array of ``dtype``."""
    if not (type(a) is np.ndarray and a.dtype == dtype and a.flags.c_contiguous):
        raise MMPhriError(
            f"the engine's {name!r} slot needs a C-contiguous {dtype.name} array, got "
            f"{type(a).__name__} {getattr(a, 'dtype', '')} {getattr(a, 'shape', '')}")


def _address(a: Any, dtype: Any, name: str) -> int:
    """The address of ``a``'s data, refused unless it is a C-contiguous array of ``dtype``."""
    _check_addressable(a, np.dtype(dtype), name)
    return int(a.ctypes.data)


__all__ = ["ENGINE_PLANTS", "PLANAR_OVERLAY_HEIGHT", "PYTHON_STAGES", "STAGES", "EngineRows",
           "EngineSettings", "Layout", "StepEngine", "compiled_resolver", "compiled_task",
           "engine_refusal", "engine_settings", "info_columns", "layouts", "put_solution", "python_stages",
           "same_settings"]
