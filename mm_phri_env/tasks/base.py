"""What the simulated person is trying to do: a reference path, a target, progress and success."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from mm_phri_env._validation import refuse_renamed
from mm_phri_env.exceptions import InvalidParameterError, check_positive
from mm_phri_env.kinematics._pose_kernels import last_within, nearest_within
from mm_phri_env.kinematics.poses import layout_of, wrap_angle
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.tasks.trajectories import PAPER_ACCEL, PAPER_SPEED, Reference, waypoint_path

#: How many reference samples ahead of the furthest one reached the progress search looks.
_LOOK_AHEAD = 100
#: A reach has ended when the end effector is slower than this inside the tolerance [m/s].
SETTLE_SPEED = 0.02
#: The time limit's slow person: the floor of the guiding-force band between human partners
#: (10 N, Sawers et al. 2017) as the peak force of minimum-jerk reaches against the admittance's
#: damping gives its mean speed, 10 N / (C · 1.875); each corner costs it CORNER_TIME, and the
#: limit is LIMIT_MARGIN times that plus LIMIT_SLACK.
SLOW_FORCE = 10.0
CORNER_TIME = 3.0
LIMIT_MARGIN = 2.0
LIMIT_SLACK = 10.0

__all__ = ["Task", "TaskStatus", "wrap_angle"]


class TaskKernel(NamedTuple):
    """A task's current path and tolerances as the compiled step takes them (:meth:`Task.kernel_arrays`).

    ``pos`` (M, d): the path's positions; ``corner`` (M,): each sample's segment end; ``pose``
    (M, L): the path; ``tol2``: the tolerance squared; ``settle``: (tolerance, settle speed);
    ``lost_distance``; ``look_ahead``: how many samples the progress search looks ahead.
    """

    pos: np.ndarray
    corner: np.ndarray
    pose: np.ndarray
    tol2: float
    settle: np.ndarray
    lost_distance: float
    look_ahead: int


class TaskStatus(NamedTuple):
    """The task's view of one step.

    Attributes:
        target: The pose the person is heading for now, in the robot's layout: (3,) planar
            (x, y, φ) or (7,) spatial (x, y, z, qw, qx, qy, qz).
        progress: Fraction of the task completed so far, in [0, 1].
        success: Whether the task is complete.
        lost: Whether the end effector is so far off the task that the episode cannot recover:
            farther than ``lost_distance`` from every point of the path in a short window around
            the furthest point reached (a spatial test, so a person who moves at their own pace,
            slower or faster than the path's timing, is not lost).
        error: Distance from the end effector's position to the current reference point [m]
            (the sample due now by the path's own timing).
        path_error: Distance from the end effector's position to the nearest point of the path
            in that window [m]: how far off the path it is, whatever its pace.
    """

    target: np.ndarray
    progress: float
    success: bool
    lost: bool
    error: float
    path_error: float


class Task(ABC):
    """A start configuration and an intended path for the end effector to follow.

    Subclasses draw their path in :meth:`_draw`, in the robot's pose layout (planar x, y, φ or
    spatial position and quaternion); the base class tracks progress along it. Progress is the
    furthest reference sample whose position the end effector has come within ``tolerance`` of
    (searching a short window ahead that never passes the next corner before the corner itself is
    reached, so a path that crosses itself or doubles back is followed in order), over the path
    length. Only positions count towards progress and success; the orientation held along
    the path is what the person aims for, and its error is reported by the environment.

    Class attributes:
        name: The name the task is registered under.
        layouts: The pose layouts (``"planar"``, ``"spatial"``) of the robots it works on.

    Args:
        tolerance: Distance counting as "reached" [m], > 0.
        lost_distance: Distance from the path (near the furthest point reached) that makes the
            episode unrecoverable [m], > tolerance.
        speed: Peak speed of the intended path's segments [m/s], > 0.
        accel: Their acceleration [m/s²], > 0.
        settle_speed: The task succeeds only once the end effector is inside the tolerance of
            the last target and slower than this [m/s], > 0: a reach ends when the hand has
            stopped.

    Raises:
        InvalidParameterError: on a value outside its range.
    """

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        refuse_renamed(cls, {"update": "step"})

    name: str = "task"
    layouts: tuple[str, ...] = ("planar", "spatial")

    def __init__(self, tolerance: float = 0.05, lost_distance: float = 1.5,
                 speed: float = PAPER_SPEED, accel: float = PAPER_ACCEL,
                 settle_speed: float = SETTLE_SPEED) -> None:
        # the progress counters (steps taken, furthest sample reached) and the end effector's
        # speed at the last step live in two small arrays, read and written through the
        # properties below, so a native vector env can make them rows of its own arrays and
        # update every sub-env's at once
        self._counts = np.zeros(2, dtype=np.int64)
        self._speed_cell = np.zeros(1)
        self.tolerance = check_positive("tolerance", tolerance)
        self.settle_speed = check_positive("settle_speed", settle_speed)
        self._speed = 0.0
        self.lost_distance = check_positive("lost_distance", lost_distance)
        if self.lost_distance <= self.tolerance:
            raise InvalidParameterError(
                f"lost_distance ({lost_distance}) must exceed tolerance ({tolerance})")
        self.speed = check_positive("speed", speed)
        self.accel = check_positive("accel", accel)
        self.reference: Reference | None = None
        self.start_q: np.ndarray | None = None
        self._reached = 0
        self._step = 0

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled task; one pickled before the counters were arrays gets them."""
        if "_counts" not in state:
            state = dict(state)
            state["_counts"] = np.array([state.pop("_step", 0), state.pop("_reached", 0)],
                                        dtype=np.int64)
            state["_speed_cell"] = np.array([state.pop("_speed", 0.0)], dtype=np.float64)
        self.__dict__.update(state)

    @property
    def _step(self) -> int:
        """Control steps taken this episode."""
        return int(self._counts[0])

    @_step.setter
    def _step(self, value: int) -> None:
        self._counts[0] = value

    @property
    def _reached(self) -> int:
        """The furthest reference sample reached so far."""
        return int(self._counts[1])

    @_reached.setter
    def _reached(self, value: int) -> None:
        self._counts[1] = value

    @property
    def _speed(self) -> float:
        """The end effector's speed at the last step [m/s] (for :meth:`status`)."""
        return float(self._speed_cell[0])

    @_speed.setter
    def _speed(self, value: float) -> None:
        self._speed_cell[0] = value

    @abstractmethod
    def _draw(self, robot: Robot, control_dt: float,
              rng: np.random.Generator) -> tuple[np.ndarray, Reference]:
        """Return the default start configuration (n,) and the intended path for this episode."""

    def check_robot(self, robot: Robot) -> None:
        """Refuse a robot whose pose layout this task does not support.

        Raises:
            InvalidParameterError: naming the task, the robot's layout and the supported ones.
        """
        if robot.pose_layout not in self.layouts:
            raise InvalidParameterError(
                f"task {self.name!r} works on {' and '.join(self.layouts)} robots; "
                f"{robot.name} is {robot.pose_layout}")

    def reset(self, robot: Robot, control_dt: float, rng: np.random.Generator) -> Reference:
        """Draw this episode's path; returns the :class:`Reference` the operator is told about.

        Args:
            robot: The robot the path is for.
            control_dt: Sample period of the path (the control period) [s].
            rng: The episode's generator.
        """
        self.check_robot(robot)
        self.start_q, ref = self._draw(robot, control_dt, rng)
        self._set_reference(ref)
        return ref

    def start_from(self, ee_pose: np.ndarray, control_dt: float) -> Reference:
        """Begin the path at ``ee_pose`` instead of the task's own start.

        When the end effector starts farther than ``tolerance`` from the path's first point (the
        env was given another start configuration), an approach segment from it to that point is
        put in front, with segment index −1 so the path's own segments keep their numbers.

        Returns:
            The (possibly extended) reference.
        """
        ref = self.reference
        assert ref is not None, "reset() first"
        d = self._dim
        start = np.asarray(ee_pose, dtype=np.float64)[:d]
        if float(np.linalg.norm(ref.pose[0, :d] - start)) <= self.tolerance:
            return ref
        # the approach holds the path's own orientation: the person turns the tool on the way
        held = float(ref.pose[0, 2]) if d == 2 else ref.pose[0, 3:]
        approach = waypoint_path([start, ref.pose[0, :d]], control_dt, self.speed, self.accel,
                                 orientation=held)
        k = approach.pose.shape[0] - 1  # its last sample is the path's first
        joined = Reference(
            t=np.concatenate([approach.t[:k], ref.t + approach.t[k]]),
            pose=np.vstack([approach.pose[:k], ref.pose]),
            velocity=np.vstack([approach.velocity[:k], ref.velocity]),
            segment=np.concatenate([np.full(k, -1), ref.segment]),
        )
        self._set_reference(joined)
        return joined

    def _set_reference(self, ref: Reference) -> None:
        self.reference = ref
        self._dim = 2 if layout_of(ref.pose) == "planar" else 3
        self._pos = np.ascontiguousarray(ref.pose[:, : self._dim])
        self._tol2 = self.tolerance**2
        # for each sample, the index of the corner its segment ends at (the next segment's first
        # sample, or the last sample): the progress search never looks past it, so a path that
        # doubles back (edge-and-back) cannot be short-cut onto its return leg
        seg = np.asarray(ref.segment)
        n = seg.shape[0]
        starts = np.flatnonzero(np.diff(seg) != 0) + 1
        nxt = np.searchsorted(starts, np.arange(n), side="right")
        self._corner = np.where(nxt < starts.size, starts[np.minimum(nxt, max(starts.size - 1, 0))],
                                n - 1) if starts.size else np.full(n, n - 1)
        self._reached = 0
        self._step = 0
        self._speed = 0.0

    def kernel_arrays(self) -> TaskKernel:
        """The episode's path and the tolerances for the compiled step (after :meth:`reset`)."""
        ref = self.reference
        assert ref is not None, "reset() first"
        return TaskKernel(np.ascontiguousarray(self._pos, dtype=np.float64),
                          np.ascontiguousarray(self._corner, dtype=np.int64),
                          np.ascontiguousarray(ref.pose, dtype=np.float64), float(self._tol2),
                          np.array([self.tolerance, self.settle_speed], dtype=np.float64),
                          float(self.lost_distance), _LOOK_AHEAD)

    def kernel_counters(self) -> tuple[np.ndarray, np.ndarray]:
        """The counters the compiled step advances in place: (steps, furthest sample) and the speed."""
        return self._counts, self._speed_cell

    def time_limit(self, damping: float) -> float:
        """The episode's time limit [s]: the path at a slow person's pace, with a margin.

        Args:
            damping: The admittance's damping on the linear axes [N·s/m] (the heavier the robot
                feels, the slower people move it).
        """
        ref = self.reference
        assert ref is not None, "reset() first"
        steps = np.sqrt((np.diff(self._pos, axis=0) ** 2).sum(axis=1))
        length = float(steps.sum())
        rest = float(np.diff(ref.t)[steps == 0].sum())  # where the path holds still
        seg = np.asarray(ref.segment)
        corners = np.unique(seg[:-1][steps > 0]).size  # the segments that move (not the rests)
        slow = SLOW_FORCE / (float(damping) * 1.875)
        return LIMIT_MARGIN * (length / slow + corners * CORNER_TIME) + rest + LIMIT_SLACK

    def status(self, ee_pose: np.ndarray) -> TaskStatus:
        """The task's view of the current step, without advancing it (the speed of the last step)."""
        ref = self.reference
        assert ref is not None, "reset() first"
        last = ref.pose.shape[0] - 1
        k = min(self._step, last)
        p = ee_pose[: self._dim]
        err = _distance(self._pos[k], p)
        final = _distance(self._pos[last], p)
        success = self._reached >= last and final < self.tolerance and self._speed < self.settle_speed
        off = math.sqrt(nearest_within(self._pos, max(self._reached - _LOOK_AHEAD, 0),
                                       min(self._reached + _LOOK_AHEAD, last) + 1, p))
        return TaskStatus(
            target=ref.pose[k].copy(),
            progress=self._reached / max(last, 1),
            success=bool(success),
            lost=off > self.lost_distance,
            error=err,
            path_error=off,
        )

    def step(self, ee_pose: np.ndarray, ee_velocity: np.ndarray | None = None) -> TaskStatus:
        """Advance one control step with the end effector at ``ee_pose`` (the robot's layout).

        ``ee_velocity`` (task rows; None: at rest) decides whether the end effector has settled.
        """
        assert self.reference is not None, "reset() first"
        self._step += 1
        if ee_velocity is None:
            self._speed = 0.0
        else:
            self._speed = speed_of(ee_velocity, self._dim)
        a = self._reached
        b = min(a + _LOOK_AHEAD, int(self._corner[a])) + 1
        k = last_within(self._pos, a, b, ee_pose, self._tol2)
        if k >= 0:
            self._reached = int(k)
        return self.status(ee_pose)


def speed_of(velocity: np.ndarray, dim: int) -> float:
    """The speed in the first ``dim`` task-velocity rows (the vector env's rows take it alike).

    Summed axis by axis with ``v * v``, not ``v ** 2``, which is libm's pow: a last bit apart at
    times.
    """
    s = 0.0
    for i in range(dim):
        v = float(velocity[i])
        s += v * v
    return math.sqrt(s)


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance of two 2- or 3-vectors, without numpy's call overhead."""
    s = 0.0
    for i in range(a.shape[0]):
        d = float(a[i]) - float(b[i])
        s += d * d
    return math.sqrt(s)
