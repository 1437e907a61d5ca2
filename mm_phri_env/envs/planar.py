"""``mm_phri_env/PlanarMM-v0``: the paper's planar 2P3R mobile manipulator, guided by a wrench."""

from __future__ import annotations

from typing import Any, ClassVar

from gymnasium.utils import EzPickle

from mm_phri_env.envs.base import MMPhriEnv
from mm_phri_env.kinematics import planar_2p3r
from mm_phri_env.sim import PlanarPlant

#: Default wrench at action ±1: (Fx [N], Fy [N], τz [N·m]).
DEFAULT_WRENCH_SCALE = (150.0, 150.0, 20.0)


class PlanarMMEnv(MMPhriEnv, EzPickle):
    """A person pushes the end effector of the planar mobile manipulator of the paper.

    The robot (Table 2 of the paper) is two prismatic platform joints and a 3-link arm in the x–y
    plane. Each step the action, a normalised planar wrench, goes through the F/T sensor model and
    the admittance controller (Table 3) to a task velocity; the redundancy resolver turns it into
    joint velocities, which MuJoCo executes through velocity servos. The platform executes its share
    through a base model (first-order lag by default), so using it costs end-effector accuracy.

    ## Action
    ``Box(-1, 1, (3,), float32)``: (Fx, Fy, τz) as fractions of ``wrench_scale``. Values outside
    [-1, 1] are clipped; NaN or inf raise ``NonFiniteInputError``; a wrong shape raises
    ``InvalidShapeError`` (a ``ValueError``).

    ## Observation
    ``Box(low, high, (26,), float32)`` with generous finite bounds (see ``MMPhriEnv._obs_bounds``;
    22 with ``observation_version=1``, which ends at γ):

    | index | quantity | unit |
    |---|---|---|
    | 0–3 | end-effector x, y, cos φ, sin φ | m, m, –, – |
    | 4–6 | end-effector velocity vx, vy, ωz (executed) | m/s, rad/s |
    | 7–9 | target − end effector: dx, dy, dφ (wrapped) | m, rad |
    | 10–14 | q: platform_y, platform_x, R1, R2, R3 | m, rad |
    | 15–19 | q̇ (executed) | m/s, rad/s |
    | 20 | arm manipulability m | – |
    | 21 | activation γ (0.5 for MPP) | – |
    | 22–25 | the task's final target: x, y, cos φ, sin φ (fixed for the episode) | m, m, –, – |

    The target is the task's current reference sample (the paper's path: where the person means
    the end effector to be now); the final target is where the path ends, as Reacher's
    observation shows its goal, so the first observation already says where the task goes. m and
    γ, like ``info["manipulability"]``, ``info["gamma"]`` and ``info["qdot"]``, belong to the
    resolver's solve of the step just taken, i.e. to the configuration at its start; the pose,
    velocity and q entries are read after it.

    Under PG the null-space term climbs the manipulability gradient, so the joints move a little
    even when nobody pushes (the end effector stays put).

    ## Rewards
    ``reward = Σ rewards.components(info)`` (the terms' flat keys ``info["reward_progress"]``,
    …) with weights ``reward_weights`` (defaults of :class:`mm_phri_env.rewards.RewardWeights`):
    ``progress`` (10 per whole task), ``completion`` (10 on success), ``platform`` (−1 per metre
    of commanded platform travel), ``manipulability`` (0.1 per second at the robot's
    ``manipulability_scale``, 2.3605) and ``effort`` (−0.01 per
    second of full-scale wrench squared).

    ## Episode end
    ``terminated`` when the task is complete (``info["is_success"]``) or unrecoverable
    (``info["unrecoverable"]``): the end effector more than ``lost_distance`` (1.5 m) from the
    path near the point it reached, or a joint outside ``robot.q_lower``/``q_upper``; the task is
    complete once the end effector has settled at the last target. ``truncated`` at the task's own
    time limit (``env.unwrapped.time_limit``, in seconds: ``Task.time_limit``), whatever ``control_dt``.
    With ``start`` other than ``"task"`` the intended path begins with an approach segment from
    where the end effector starts (segment index −1).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | resolver | ``"pg-exp1"`` | preset name or a ``Resolver`` (used as given, its own ``limit_speed``) |
    | resolver_kwargs | ``None`` | overrides for a preset (``limit_speed=True`` is the env's default) |
    | task | ``"paper-rectangle"`` | ``"paper-rectangle"``, ``"random-reach"`` or a ``Task`` |
    | task_kwargs | ``None`` | keyword arguments of the task |
    | admittance | ``None`` | ``AdmittanceParams`` or a dict of its fields; None: Table 3 |
    | wrench_scale | ``(150.0, 150.0, 20.0)`` | wrench at action ±1 [N, N, N·m] |
    | sensor_noise | ``0.0`` | F/T noise standard deviation [N, N·m] |
    | sensor_bias | ``0.0`` | F/T constant bias [N, N·m] |
    | sensor_cutoff_hz | ``None`` | F/T low-pass cut-off [Hz]; None: unfiltered |
    | base_model | ``"lagged"`` | ``"ideal"``, ``"lagged"``, a dict or a ``BaseModel`` |
    | reward_weights | ``None`` | dict of ``RewardWeights`` overrides |
    | start | ``"task"`` | ``"task"`` (task's start), ``"home"`` (rest pose), ``"zero"`` (singular) or q |
    | control_dt | ``0.01`` | control period [s] |
    | sim_dt | ``0.002`` | physics step [s]; control_dt must be a multiple |
    | plant | ``"mujoco"`` | ``"mujoco"`` (MuJoCo servos) or ``"kinematic"`` (exact q̇ integration) |
    | render_mode | ``None`` | ``"rgb_array"`` or ``"human"`` |
    | width | ``640`` | rendered width [px] |
    | height | ``480`` | rendered height [px] |
    | camera | ``"top"`` | camera name in the scene |
    | compiled | ``True`` | the step engine (a MuJoCo plant of this package); False: the reference path |
    | observation_version | ``2`` | 2: the observation ends with the final target; 1: without it |

    ## Version history
    * v0: first release.
    """

    #: This robot's defaults of the keyword arguments MMPhriEnv leaves to it; the constructor is
    #: built from MMPhriEnv's signature (``envs.base.robot_env_init``).
    robot_defaults: ClassVar[dict[str, Any]] = {
        "resolver": "pg-exp1", "task": "paper-rectangle", "wrench_scale": DEFAULT_WRENCH_SCALE,
        "base_model": "lagged", "camera": "top"}
    make_robot = staticmethod(planar_2p3r)
    plant_class = PlanarPlant
