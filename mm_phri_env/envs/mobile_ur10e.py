"""``mm_phri_env/MobileUR10e-v0``: the paper's physical system, a UR10e on a swerve-drive base."""

from __future__ import annotations

from typing import Any, ClassVar

from gymnasium.utils import EzPickle

from mm_phri_env.envs.base import MMPhriEnv
from mm_phri_env.kinematics import mobile_ur10e
from mm_phri_env.sim.mobile_ur10e_plant import MobileUR10ePlant

#: Default wrench at action ±1: (Fx, Fy, Fz [N], τx, τy, τz [N·m]).
DEFAULT_WRENCH_SCALE = (150.0, 150.0, 150.0, 20.0, 20.0, 20.0)


class MobileUR10eEnv(MMPhriEnv, EzPickle):
    """A person guides a UR10e on a swerve-drive base by pushing on its tool.

    The paper's physical experiment (Sec. 3.2): a UR10e on an RB-Vogui, hand-guided through the
    arm's force-torque sensor. Each step the action, a normalised 6-D wrench, is applied to the
    tool body in MuJoCo and read back through the flange's F/T sensor (tool weight removed, tared
    at reset), then goes through the F/T signal model (noise, bias, IIR filter, as on the planar
    robot) and the admittance (Table 3) to a 6-D task velocity; the resolver (Table 1's physical
    preset by default) turns it into joint velocities, which MuJoCo executes through velocity
    servos. The platform executes its share through a swerve-drive model by default: each wheel
    module must first turn to the new heading, so the base lags the command after every change of
    direction, as the paper observed on the real robot.

    ## Action
    ``Box(-1, 1, (6,), float32)``: (Fx, Fy, Fz, τx, τy, τz) at the end effector in world axes, as
    fractions of ``wrench_scale``. Values outside [-1, 1] are clipped; NaN or inf raise
    ``NonFiniteInputError``; a wrong shape raises ``InvalidShapeError`` (a ``ValueError``).

    ## Observation
    ``Box(low, high, (44,), float32)`` with generous finite bounds (37 with
    ``observation_version=1``, which ends at γ):

    | index | quantity | unit |
    |---|---|---|
    | 0–2 | end-effector position x, y, z | m |
    | 3–6 | end-effector orientation quaternion qw, qx, qy, qz | – |
    | 7–12 | end-effector velocity vx, vy, vz, ωx, ωy, ωz (executed) | m/s, rad/s |
    | 13–18 | target − end effector: position and rotation vector (world axes) | m, rad |
    | 19–26 | q: platform_x, platform_y, shoulder_pan, shoulder_lift, elbow, wrist_1–3 | m, rad |
    | 27–34 | q̇ (executed) | m/s, rad/s |
    | 35 | arm manipulability m (full 6×6 arm Jacobian) | – |
    | 36 | activation γ (0.5 for MPP) | – |
    | 37–43 | the task's final target: position, quaternion (fixed for the episode) | m, – |

    m and γ, like ``info["manipulability"]``, ``info["gamma"]`` and ``info["qdot"]``, belong to the
    resolver's solve of the step just taken; the pose, velocity and q entries are read after it.
    ``info["measured_wrench"]`` is the F/T sensor's compensated reading, ``info["sensed_wrench"]``
    that reading after the signal model.

    ## Rewards
    As PlanarMM-v0: ``reward = Σ rewards.components(info)`` with ``progress`` (10 per whole task),
    ``completion`` (10 on success), ``platform`` (−1 per metre of commanded platform travel),
    ``manipulability`` (0.1 per second at the robot's ``manipulability_scale``, 0.3591) and
    ``effort`` (−0.01 per second of full-scale wrench squared).

    ## Episode end
    ``terminated`` when the task is complete or unrecoverable (the end effector more than the
    task's ``lost_distance`` from the path near the point reached, or a joint outside the limits of
    ``mobile_ur10e()``). ``truncated`` at the task's own time limit (``env.unwrapped.time_limit``,
    ``Task.time_limit``; about 100 s for the default edge-and-back push).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | resolver | ``"pg-physical"`` | preset name or a ``Resolver`` (used as given, its own ``limit_speed``) |
    | resolver_kwargs | ``None`` | overrides for a preset (``limit_speed=True`` is the env's default) |
    | task | ``"edge-and-back"`` | ``"edge-and-back"``, ``"random-reach-3d"``, ``"waypoints"`` or a ``Task`` |
    | task_kwargs | ``None`` | keyword arguments of the task (``waypoints`` needs ``points``) |
    | admittance | ``None`` | ``AdmittanceParams`` or a dict of its fields; None: Table 3 |
    | wrench_scale | ``(150.0, 150.0, 150.0, 20.0, 20.0, 20.0)`` | wrench at action ±1 [N, N·m] |
    | sensor_noise | ``0.0`` | F/T noise standard deviation [N, N·m] |
    | sensor_bias | ``0.0`` | F/T constant bias [N, N·m] |
    | sensor_cutoff_hz | ``None`` | F/T low-pass cut-off [Hz]; None: unfiltered |
    | base_model | ``"swerve"`` | ``"ideal"``, ``"lagged"``, ``"swerve"``, a dict or a ``BaseModel`` |
    | reward_weights | ``None`` | dict of ``RewardWeights`` overrides |
    | start | ``"task"`` | ``"task"`` (task's start), ``"home"`` (rest pose), ``"zero"`` (q = 0) or q |
    | control_dt | ``0.01`` | control period [s] |
    | sim_dt | ``0.002`` | physics step [s]; control_dt must be a multiple |
    | plant | ``"mujoco"`` | ``"mujoco"`` (servos, F/T sensor) or ``"kinematic"`` (exact q̇ integration) |
    | render_mode | ``None`` | ``"rgb_array"`` or ``"human"`` |
    | width | ``640`` | rendered width [px] |
    | height | ``480`` | rendered height [px] |
    | camera | ``"perspective"`` | camera name in the scene (``"perspective"``, ``"top"``) |
    | compiled | ``True`` | the step engine (a MuJoCo plant of this package); False: the reference path |
    | observation_version | ``2`` | 2: the observation ends with the final target; 1: without it |

    ## Version history
    * v0: first release.
    """

    #: This robot's defaults of the keyword arguments MMPhriEnv leaves to it; the constructor is
    #: built from MMPhriEnv's signature (``envs.base.robot_env_init``).
    robot_defaults: ClassVar[dict[str, Any]] = {
        "resolver": "pg-physical", "task": "edge-and-back", "wrench_scale": DEFAULT_WRENCH_SCALE,
        "base_model": "swerve", "camera": "perspective"}
    make_robot = staticmethod(mobile_ur10e)
    plant_class = MobileUR10ePlant
