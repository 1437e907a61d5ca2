"""Guide the robot from a browser: a page served over HTTP and a websocket, stepped in real time.

:class:`GuideServer` serves one page (``page.html``) and a websocket on one port. The page draws
the robot from above (and, on the UR10e, from the side, where a drag sets the height), the
intended path, the end effector's trace and the current force; the participant drags the handle
at the end effector with a mouse, a touch screen or a trackpad (pointer events), and the drag
becomes the wrench through a :class:`~mm_phri_env.guide.spring.VirtualSpring` from the cursor to
the handle. The server steps the env at its control rate (100 Hz) on a fixed schedule and sends
the state at a third of that (about 33 frames a second); each step's *lateness* (its start
after its scheduled time) is measured, and a step is *on time* when it starts within half a
control period of its schedule. The page shows both.

Why a page of our own over websockets rather than viser: the scene is a handful of lines and
discs in two views, which a 2-D canvas draws at any frame rate, and the control loop must own
its clock; a small asyncio server with the maintained ``websockets`` library keeps both in one
process with nothing else to install, and the page is one file anyone can read.

A session (:class:`~mm_phri_env.guide.session.Session`) walks the participant through its trials
in the participant's counterbalanced order: each trial waits for the participant's "start",
runs its episode (recorded by :class:`~mm_phri_env.guide.recording.SessionRecorder` and written
when it ends), then after a condition's last trial the questionnaire, then the rest. Without a
session the server runs one free condition until it is stopped.
"""

from __future__ import annotations

import asyncio
import errno
import json
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mm_phri_env.exceptions import MMPhriError, check_finite_number
from mm_phri_env.guide.recording import SessionRecorder
from mm_phri_env.guide.session import Condition, Session, Trial, participant_number, tlx_scores
from mm_phri_env.guide.spring import CursorFilter, VirtualSpring

#: The page the server hands a browser.
PAGE = Path(__file__).with_name("page.html")
#: The state goes to the page every this many control steps (100 Hz / 3: about 33 frames a second).
SEND_EVERY = 3
#: Trace points sent per state message at most (the page keeps the trace).
TRACE_CHUNK = 64


class PortInUseError(MMPhriError, OSError):
    """The server's port is taken (another guide server, or another program)."""


@dataclass
class Timing:
    """The control loop's lateness: every step's start after its schedule [s]."""

    period: float
    lateness: list[float] = field(default_factory=list)

    def add(self, late: float) -> None:
        """Keep one step's lateness."""
        self.lateness.append(late)

    def summary(self) -> dict[str, float]:
        """Steps, the share on time (within half a period), the mean, 99th percentile and largest [ms]."""
        if not self.lateness:
            return {"steps": 0, "on_time": 1.0, "mean_ms": 0.0, "p99_ms": 0.0, "max_ms": 0.0}
        a = np.asarray(self.lateness)
        return {"steps": int(a.size), "on_time": float(np.mean(a < 0.5 * self.period)),
                "mean_ms": float(a.mean() * 1e3), "p99_ms": float(np.percentile(a, 99) * 1e3),
                "max_ms": float(a.max() * 1e3)}


def _arm_bodies(model: Any) -> list[int]:
    """The bodies the page draws the arm through: the platform and the arm's links, in order."""
    import mujoco

    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) or "" for i in range(model.nbody)]
    return [i for i, n in enumerate(names)
            if n == "platform" or n.startswith("link") or n.endswith("_link") or n == "tool"]


class GuideServer:
    """The browser guide (see the module docstring).

    Args:
        session: The session to walk through, or None for one free condition (``free``).
        participant: The participant's id (with a session).
        out: Where the session's dataset and questionnaire go.
        free: The free condition's env id and keyword arguments, without a session.
        host, port: Where to serve (the page at ``http://host:port/``).
        speed: Control steps per real control period (1: real time; more, for dry runs and
            tests).

    Raises:
        SessionError: on a bad participant id.
        InvalidParameterError: on a bad speed.
    """

    def __init__(self, session: Session | None = None, participant: str | None = None,
                 out: Any = "results/guide", free: tuple[str, dict[str, Any]] | None = None,
                 host: str = "127.0.0.1", port: int = 8765, speed: float = 1.0) -> None:
        self.session = session
        if session is not None:
            participant_number(participant)  # refused here, by name
            self.plan: list[Trial] = session.trial_plan(str(participant))
            self.spring = session.spring
            self.recorder: SessionRecorder | None = SessionRecorder(
                out, str(participant), session.to_dict())
        else:
            self.plan = []
            self.spring = VirtualSpring()
            self.recorder = None
        self.participant = participant
        self.free = free or ("mm_phri_env/PlanarMM-v0", {"resolver": "pg-exp1", "task": "paper-rectangle"})
        self.host, self.port = host, int(port)
        self.speed = check_finite_number("speed", speed)
        if not 0.1 <= self.speed <= 100.0:
            raise MMPhriError(f"speed must lie in [0.1, 100], got {speed!r}")
        self.phase = "ready"  # ready (waiting for start), trial, questionnaire, rest, done
        self.trial_index = 0
        self.cursor: np.ndarray | None = None
        self.clients: set[Any] = set()
        self.timing: Timing | None = None
        self.env: Any = None
        self.info: dict[str, Any] = {}
        self.trace: list[list[float]] = []
        self._sent_trace = 0
        self.force = np.zeros(3)
        self.finished: list[dict[str, Any]] = []  # each ended trial: condition, steps, outcome
        self._rest_until = 0.0
        self._scene: dict[str, Any] = {}
        self._outbox = ""
        self._last_view: dict[str, Any] = {}
        self._lock = threading.Lock()  # the control thread's state against the messages

    # -- the trials -----------------------------------------------------------------------------
    @property
    def trial(self) -> Trial | None:
        """The current trial of the session (None without one, or when it is done)."""
        return self.plan[self.trial_index] if self.trial_index < len(self.plan) else None

    def _start_trial(self) -> None:
        import gymnasium as gym

        import mm_phri_env  # noqa: F401

        trial = self.trial
        if trial is not None and self.session is not None:
            self.env = self.session.make_env(trial.condition)
            seed = trial.seed
        else:
            env_id, kwargs = self.free
            self.env = gym.make(env_id, **kwargs)
            seed = 0
        obs, info = self.env.reset(seed=seed)
        base = self.env.unwrapped
        self.info = info
        self._d = 2 if base.robot.pose_layout == "planar" else 3
        self._filter = CursorFilter(self._d, base.control_dt)
        self._bodies = _arm_bodies(base.plant.model)
        self.trace = [list(map(float, info["ee_pose"][: self._d]))]
        self._sent_trace = 0
        self.timing = Timing(base.control_dt)
        path = base.task.reference.pose[:, : self._d]
        self._scene = {"type": "scene", "robot": "planar" if self._d == 2 else "spatial",
                       "path": np.round(path[:: max(1, len(path) // 400)], 4).tolist(),
                       "spring": {"stiffness": self.spring.stiffness, "damping": self.spring.damping,
                                  "max_force": self.spring.max_force}}
        if self.recorder is not None and trial is not None:
            c = trial.condition
            self.recorder.begin(self.env, c.index, {
                "condition": c.name, "condition_index": c.index, "resolver": c.resolver,
                "task": c.task, "regime": c.regime, "practice": trial.practice,
                "trial": trial.number, "seed": seed, "env_id": self.env.spec.id,
                "env_kwargs": c.env_kwargs, "spring": self._scene["spring"]})
            self.recorder.reset(obs, info)
        self.phase = "trial"

    def _end_trial(self, terminated: bool, truncated: bool) -> None:
        trial = self.trial
        steps = int(self.info["step"])
        record = {"steps": steps, "success": bool(self.info["is_success"]),
                  "truncated": bool(truncated), "timing": self.timing.summary() if self.timing else {}}
        if self.recorder is not None and trial is not None:
            record["episode"] = self.recorder.end_episode()
            record["condition"] = trial.condition.name
            record["practice"] = trial.practice
        self.finished.append(record)
        self.env.close()
        self.env = None
        self.cursor = None
        if self.session is None or trial is None:
            self.phase = "ready"
            return
        last_of_condition = (self.trial_index + 1 >= len(self.plan)
                             or self.plan[self.trial_index + 1].condition is not trial.condition)
        if last_of_condition and self.session.questionnaire != "none":
            self.phase = "questionnaire"
        else:
            self._next()

    def _next(self) -> None:
        """After a trial (and its condition's questionnaire): the rest, the next trial, or the end."""
        assert self.session is not None
        prev = self.trial
        self.trial_index += 1
        nxt = self.trial
        if nxt is None:
            self.phase = "done"
        elif prev is not None and nxt.condition is not prev.condition and self.session.rest_seconds > 0:
            self.phase = "rest"
            self._rest_until = time.monotonic() + self.session.rest_seconds / self.speed
        else:
            self.phase = "ready"

    # -- the messages ---------------------------------------------------------------------------
    def handle(self, message: dict[str, Any]) -> dict[str, Any] | None:
        """Act on one message from the page; an error message back, or None."""
        kind = message.get("type")
        if kind == "cursor":
            if message.get("down"):
                point = [message.get(k) for k in ("x", "y", "z")[: getattr(self, "_d", 2)]]
                if any(not isinstance(v, int | float) or not math.isfinite(v) for v in point):
                    return {"type": "error", "message": f"cursor needs finite x, y (z), got {message!r:.80}"}
                self.cursor = np.array(point, dtype=np.float64)
            else:
                self.cursor = None
            return None
        if kind == "start":
            if self.phase == "ready":
                self._start_trial()
            return None
        if kind == "tlx":
            if self.phase != "questionnaire" or self.trial is None or self.recorder is None:
                return {"type": "error", "message": "no questionnaire is open"}
            try:
                scores = tlx_scores(message.get("scores"))
            except MMPhriError as err:
                return {"type": "error", "message": str(err)}
            self.recorder.answer(self.trial.condition.name, scores)
            self._next()
            return None
        return {"type": "error", "message": f"unknown message type {kind!r:.40}; valid: cursor, start, tlx"}

    def state(self) -> dict[str, Any]:
        """What the page draws now (the phase, the robot, the trace since the last, the force, the timing)."""
        out: dict[str, Any] = {"type": "state", "phase": self.phase,
                               "trial": self.trial_index, "trials": len(self.plan)}
        trial = self.trial
        if trial is not None:
            out["condition"] = {"number": self.plan.index(trial) + 1, "practice": trial.practice,
                                "name": trial.condition.name}
        if self.phase == "rest":
            out["rest_left"] = max(0.0, (self._rest_until - time.monotonic()) * self.speed)
        if self.env is not None:
            base = self.env.unwrapped
            d = self._d
            xpos = base.plant.data.xpos
            out["links"] = np.round(xpos[self._bodies][:, :3], 4).tolist()
            out["ee"] = np.round(self.info["ee_pose"][:d], 4).tolist()
            out["progress"] = float(self.info["progress"])
            out["force"] = np.round(self.force, 2).tolist()
            new = self.trace[self._sent_trace:self._sent_trace + TRACE_CHUNK]
            out["trace_from"] = self._sent_trace
            out["trace"] = new
            self._sent_trace += len(new)
            self._last_view = {k: out[k] for k in ("links", "ee")}
        elif self._last_view:  # between trials the page keeps drawing the robot where it stopped
            out.update(self._last_view)
        if self.cursor is not None:
            out["cursor"] = self.cursor.tolist()
        if self.timing is not None:
            out["timing"] = self.timing.summary()
        return out

    # -- the control loop -----------------------------------------------------------------------
    def control_step(self, lateness: float) -> None:
        """One control step of the trial running: the spring's wrench, the env's step, the record."""
        env, info, d = self.env, self.info, self._d
        base = env.unwrapped
        ee, vel = info["ee_pose"][:d], info["ee_velocity"][:d]
        cv = self._filter.update(self.cursor)
        if self.cursor is None:
            force = np.zeros(d)
        else:
            force = self.spring.force(self.cursor, cv, ee, vel)
        action = self.spring.action(force, base.wrench_scale)
        obs, reward, terminated, truncated, info = env.step(action)
        self.info = info
        self.force = force
        self.trace.append([float(v) for v in info["ee_pose"][:d]])
        if self.timing is not None:
            self.timing.add(lateness)
        if self.recorder is not None and self.trial is not None:
            self.recorder.step(action, obs, reward, terminated, truncated, info, lateness)
        if terminated or truncated:
            self._end_trial(bool(terminated), bool(truncated))

    def _control(self, stop: threading.Event, sent: Any) -> None:
        """The control loop, in a thread of its own: a step every period on a fixed schedule.

        ``time.sleep`` sleeps to within a fraction of a millisecond here, where asyncio's timers
        round to the millisecond; the state for the page is made every :data:`SEND_EVERY` steps
        and ``sent()`` tells the server's loop to send it.
        """
        period = 0.01 / self.speed
        start = time.perf_counter()
        k = 0
        while not stop.is_set():
            k += 1
            due = start + k * period
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            late = time.perf_counter() - due
            with self._lock:
                if self.phase == "trial" and self.env is not None:
                    self.control_step(max(late, 0.0) * self.speed)
                elif self.phase == "rest" and time.monotonic() >= self._rest_until:
                    self.phase = "ready"
                if k % SEND_EVERY == 0:
                    self._outbox = json.dumps(self.state())
                    sent()
            if late > 10 * period:  # far behind (a stall between trials): a new schedule from now
                start, k = time.perf_counter(), 0

    async def _broadcast(self, stop: asyncio.Event, news: asyncio.Event) -> None:
        while not stop.is_set():
            await news.wait()
            news.clear()
            msg = self._outbox
            for ws in list(self.clients):
                try:
                    await ws.send(msg)
                except Exception:  # a closed tab: forget it
                    self.clients.discard(ws)

    async def _client(self, ws: Any) -> None:
        self.clients.add(ws)
        try:
            if self._scene:
                await ws.send(json.dumps(self._scene))
            asks = self.session.questionnaire if self.session else "none"
            await ws.send(json.dumps({"type": "hello", "participant": self.participant,
                                      "questionnaire": asks}))
            async for raw in ws:
                try:
                    message = json.loads(raw)
                except ValueError:
                    message = {"type": None}
                scene_before = self._scene.get("path")
                with self._lock:
                    reply = self.handle(message if isinstance(message, dict) else {"type": None})
                if reply is not None:
                    await ws.send(json.dumps(reply))
                if self._scene.get("path") is not scene_before:  # a new trial: its scene
                    msg = json.dumps(self._scene)
                    for c in list(self.clients):
                        await c.send(msg)
        finally:
            self.clients.discard(ws)

    def _warm(self) -> None:
        """Step each env kind once, so no trial's first step waits for numba's cached kernels."""
        import gymnasium as gym

        import mm_phri_env  # noqa: F401

        if self.session is not None:
            kinds = {c.resolver: c for c in self.session.conditions}.values()
            envs = [self.session.make_env(c) for c in kinds]
        else:
            envs = [gym.make(self.free[0], **self.free[1])]
        for env in envs:
            env.reset(seed=0)
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            env.close()

    @staticmethod
    def _http(connection: Any, request: Any) -> Any:
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        if request.path.split("?")[0] == "/ws":
            return None  # the websocket
        if request.path.split("?")[0] in ("/", "/index.html"):
            body = PAGE.read_bytes()
            headers = Headers([("Content-Type", "text/html; charset=utf-8"),
                               ("Content-Length", str(len(body))), ("Cache-Control", "no-store")])
            return Response(200, "OK", headers, body)
        return connection.respond(404, "not found\n")

    async def serve(self, stop: asyncio.Event | None = None, ready: Any = None) -> None:
        """Serve until ``stop`` is set (a finished session's page says so and waits).

        ``ready`` (a callable) hears the bound port once the server listens.

        Raises:
            PortInUseError: where the port is taken (the message names it).
        """
        from websockets.asyncio.server import serve

        stop = stop or asyncio.Event()
        self._warm()
        try:
            server = await serve(self._client, self.host, self.port, process_request=self._http,
                                 compression=None)
        except OSError as err:
            if err.errno == errno.EADDRINUSE:
                raise PortInUseError(
                    errno.EADDRINUSE, f"port {self.port} on {self.host} is in use (another guide "
                    f"server?); stop it or pass another --port") from err
            raise
        port = next(iter(server.sockets)).getsockname()[1]
        self.port = port
        if ready is not None:
            ready(port)
        loop = asyncio.get_running_loop()
        news = asyncio.Event()
        halt = threading.Event()
        control = threading.Thread(target=self._control, name="guide-control", daemon=True,
                                   args=(halt, lambda: loop.call_soon_threadsafe(news.set)))
        control.start()
        sender = asyncio.create_task(self._broadcast(stop, news))
        try:
            await stop.wait()
        finally:
            halt.set()
            await asyncio.to_thread(control.join, 5.0)
            sender.cancel()
            server.close()
            await server.wait_closed()
            with self._lock:
                if self.env is not None:
                    self.env.close()
                    self.env = None


def condition_of(session: Session, name: str) -> Condition:
    """The session's condition called ``name``.

    Raises:
        MMPhriError: on a name that is none of them (the message lists them).
    """
    for cond in session.conditions:
        if cond.name == name:
            return cond
    raise MMPhriError(f"no condition {name!r}; the session's: {[c.name for c in session.conditions]}")
