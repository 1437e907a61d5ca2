"""The body of N people: what turns the force a person means into the force it pushes with.

Every simulated person pushes through the same body, over rows of people: the scripted person
(:class:`~agents.human.ScriptedOperator`) after its intention and hand, and a learned one
(:class:`~agents.limb.HumanLimb`) after its policy. Each control step, per row:

1. the meant force is limited to the voluntary ceiling (``max_force`` less a margin for the
   tremor and noise riding on it; feature ``force_limit``);
2. it is scaled by what the muscles still deliver (feature ``fatigue``: the 3CC-r model,
   :mod:`agents.fatigue`);
3. the muscles low-pass the command (feature ``activation``) and add signal-dependent noise
   (feature ``noise``) shaped by the motor-unit twitch: white noise through a critically damped
   second-order filter whose impulse response is Fuglevand et al.'s (1993) twitch
   ``t/T·e^(1 − t/T)`` (contraction time ``twitch_time``), scaled to unit variance, so its SD at
   the force is ``noise_floor + noise_slope·|F|`` as stated (:func:`motor_step`);
4. the hand trembles: ``hand_mass`` × the acceleration of a narrow-band oscillation (feature
   ``tremor``);
5. the result is clipped to ``max_force``/``max_torque``: the ceiling holds, noise and tremor
   included.

Each row draws its standard normals from its own generator, a block at a time.

The step runs as one compiled kernel over the rows (:func:`agents._kernels.push_rows`); the numpy
code of this module stays as its reference (``compiled=False``), which the kernel equals bit for
bit (tested).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from agents._kernels import push_rows
from agents.fatigue import REST_LOAD, ThreeCompartmentFatigue

#: Steps of random numbers a person draws at once (its stream is the same however it is consumed).
BLOCK = 256
#: Correlation times of the tremor's frequency and amplitude wander [s] (assumed: the tremor's
#: frequency drifts over fractions of a second; its amplitude waxes and wanes over about a second).
TREMOR_FREQUENCY_TIME = 0.5
TREMOR_AMPLITUDE_TIME = 1.0
#: SD of the tremor's relative amplitude modulation (assumed).
TREMOR_AMPLITUDE_SD = 0.3
#: The features the body applies (the rest are the scripted person's mind: intention, pacing,
#: variability; and the perception delay, which each kind of person applies to what it sees).
BODY_FEATURES = ("activation", "noise", "tremor", "fatigue", "force_limit")


def twitch_gain(a: np.ndarray | float) -> np.ndarray | float:
    """The gain that gives the twitch filter unit output variance for unit white input.

    Two first-order stages ``y ← y + (1 − a)(x − y)`` in series have the impulse response
    ``(1 − a)² (n + 1) aⁿ``, whose sum of squares is ``(1 − a)⁴ (1 + a²) / (1 − a²)³``.
    """
    a = np.asarray(a, dtype=np.float64)
    return 1.0 / np.sqrt((1.0 - a) ** 4 * (1.0 + a * a) / (1.0 - a * a) ** 3)


def motor_step(state: np.ndarray, command: np.ndarray, z: np.ndarray, alpha: np.ndarray | float,
               floor: np.ndarray, slope: np.ndarray | float, twitch: np.ndarray,
               b: np.ndarray | float, gain: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """The muscles over one control period, for one person (n,) or rows of people (N, n).

    The command's first-order activation low-pass with coefficient ``alpha`` (1: none) gives the
    new ``state``; the standard normals ``z`` (zeros: no noise) pass through the twitch filter
    (``twitch`` (2, …) its two stages, updated in place, with coefficient ``b = 1 − a``), scaled
    to unit variance by ``gain``, and add noise of SD ``floor + slope·|state|``. Returns the new
    state and the force the arm pushes with.
    """
    twitch[0] = twitch[0] + b * (z - twitch[0])
    twitch[1] = twitch[1] + b * (twitch[0] - twitch[1])
    state = state + alpha * (command - state)
    return state, state + (floor + slope * np.abs(state)) * (gain * twitch[1])


def limit_rows(force: np.ndarray, linear: np.ndarray, max_force: np.ndarray,
               max_torque: np.ndarray) -> np.ndarray:
    """Scale each row's force part to at most ``max_force`` and its torque part to ``max_torque`` (N,)."""
    out = force.copy()
    for mask, cap in ((linear, max_force), (~linear, max_torque)):
        norm = np.sqrt(np.sum(out[:, mask] ** 2, axis=1))
        over = norm > cap
        if over.any():
            factor = np.where(over, cap / np.where(over, norm, 1.0), 1.0)
            out[:, mask] *= factor[:, None]
    return out


class Body:
    """The muscles and hands of N people (see the module docstring).

    Args:
        p: Each :class:`~agents.human.HumanModel` parameter as an (N,) array.
        on: Each feature switch as an (N,) boolean array.
        linear: Which task axes are forces (True) or torques (False), (n_task,).
        control_dt: Control period [s].
        compiled: Step through the compiled kernel (True) or this module's numpy code, its
            reference (False); the two agree bit for bit.
    """

    def __init__(self, p: dict[str, np.ndarray], on: dict[str, np.ndarray], linear: np.ndarray,
                 control_dt: float, compiled: bool = True) -> None:
        self._p, self._on = p, on
        self.compiled = bool(compiled)
        self.n = int(p["max_force"].shape[0])
        self.linear = np.asarray(linear, dtype=bool)
        self.k = int(self.linear.shape[0])
        self.dl = int(self.linear.sum())
        self.dt = float(control_dt)
        N, k, dl, lin = self.n, self.k, self.dl, self.linear
        self._floor = np.where(lin, p["noise_floor"][:, None],
                               (p["noise_floor"] * p["max_torque"] / p["max_force"])[:, None])
        self._slope = p["noise_slope"][:, None]
        a = np.exp(-self.dt / p["twitch_time"])
        self._twitch_b = (1.0 - a)[:, None]
        self._twitch_gain = np.asarray(twitch_gain(a))[:, None]
        self._twitch = np.zeros((2, self.n, self.k))
        alpha = -np.expm1(-self.dt / p["activation_time_constant"])
        self._alpha = np.where(on["activation"], alpha, 1.0)[:, None]
        self.fatigue = ThreeCompartmentFatigue(p["fatigue_rate"], p["recovery_rate"],
                                               p["recruitment_gain"], p["rest_recovery"], size=N)
        amp = p["hand_mass"] * (2.0 * np.pi * p["tremor_frequency"]) ** 2 * p["tremor_amplitude"]
        #: Each row's tremor force amplitude [N] (0 where the tremor is off).
        self.tremor_amplitude = np.where(on["tremor"], amp, 0.0)
        # the voluntary force keeps a margin below the ceiling for the tremor riding on it and the
        # muscles' noise (three SDs of it at the ceiling), so a person at its ceiling still
        # trembles; the ceiling itself clips whatever gets past
        noise_sd = np.where(on["noise"], p["noise_floor"] + p["noise_slope"] * p["max_force"], 0.0)
        margin = self.tremor_amplitude * (1.0 + 2.0 * TREMOR_AMPLITUDE_SD) + 3.0 * noise_sd
        limit = on["force_limit"]
        #: The voluntary ceilings per row [N], [N·m] (applied where ``force_limit`` is on).
        self.voluntary_force = np.maximum(p["max_force"] - margin, 0.5 * p["max_force"])
        self.voluntary_torque = np.maximum(p["max_torque"] * (1.0 - margin / p["max_force"]),
                                           0.5 * p["max_torque"])
        self._vcap = (np.where(limit, self.voluntary_force, np.inf),
                      np.where(limit, self.voluntary_torque, np.inf))
        self._max_force = np.where(limit, p["max_force"], np.inf)
        self._max_torque = np.where(limit, p["max_torque"], np.inf)
        self._state = np.zeros((N, k))
        self._phase = np.zeros((N, dl))
        self._dfreq = np.zeros((N, dl))
        self._amod = np.zeros((N, dl))
        self._width = k + 2 * dl
        self._block = np.zeros((N, BLOCK, self._width))
        self._ptr = np.full(N, BLOCK, dtype=np.int64)
        self._gens: list[np.random.Generator | None] = [None] * N
        self._last = np.zeros((N, k))
        # the tremor's wander coefficients per control step (as _tremor computes them)
        self._rf = math.exp(-self.dt / TREMOR_FREQUENCY_TIME)
        self._ra = math.exp(-self.dt / TREMOR_AMPLITUDE_TIME)

    def reset_rows(self, rows: np.ndarray, gens: Sequence[np.random.Generator],
                   phase: np.ndarray, wander: np.ndarray) -> None:
        """Start ``rows`` afresh: relaxed muscles, rested, each with its generator.

        ``phase`` (rows, dl) is the tremor's starting phase per linear axis [rad]; ``wander``
        (rows, 2, dl) the standard normals that start its frequency and amplitude wander.
        """
        rows = np.asarray(rows, dtype=np.int64)
        for j, r in enumerate(rows):
            self._gens[r] = gens[j]
        self._phase[rows] = phase
        self._dfreq[rows] = self._p["tremor_bandwidth"][rows, None] * wander[:, 0]
        self._amod[rows] = TREMOR_AMPLITUDE_SD * wander[:, 1]
        self._state[rows] = 0.0
        self._twitch[:, rows] = 0.0
        self._ptr[rows] = BLOCK
        self._last[rows] = 0.0
        self.fatigue.reset(rows)

    @property
    def muscle_force(self) -> np.ndarray:
        """The force the muscles' activation gives now, without noise or tremor (N, n_task), a copy."""
        return self._state.copy()

    @property
    def last_force(self) -> np.ndarray:
        """The force pushed with at the last step, tremor and ceiling included (N, n_task)."""
        return self._last

    @last_force.setter
    def last_force(self, force: np.ndarray) -> None:
        # a compiled act's push (the kernels write the new force into an array of their own)
        self._last = force

    def capacity(self) -> np.ndarray:
        """The fatigue model's residual capacity per row (1 where fatigue is off)."""
        return np.where(self._on["fatigue"], np.asarray(self.fatigue.capacity), 1.0)

    def push(self, meant: np.ndarray) -> np.ndarray:
        """One control step of every row: the force meant (N, n_task) → the force pushed with."""
        if not self.compiled:
            return self._push_reference(meant)
        self.fill()
        force = np.array(meant, dtype=np.float64)  # limited in place by the kernel
        out = np.empty((self.n, self.k))
        push_rows(force, out, *self.kernel_args())
        self._last = out
        return out

    def kernel_args(self) -> tuple:
        """The body's arguments of :func:`agents._kernels.push_row` (after ``out``), as they are now."""
        p, on, fat = self._p, self._on, self.fatigue
        return (self.linear, *self._vcap, self._max_force, self._max_torque,
                p["max_voluntary_force"], fat._pools, fat.recruitment_gain, fat.fatigue_rate,
                fat.recovery_rate, fat.rest_recovery, REST_LOAD, on["fatigue"], self.dt,
                self._block, self._ptr, on["noise"], self._state, self._alpha, self._floor,
                self._slope, self._dfreq, self._amod, self._phase, self._rf, self._ra,
                p["tremor_bandwidth"], TREMOR_AMPLITUDE_SD, p["tremor_frequency"],
                self.tremor_amplitude, self._twitch, self._twitch_b, self._twitch_gain)

    def _push_reference(self, meant: np.ndarray) -> np.ndarray:
        """:meth:`push` in numpy (the kernel's reference)."""
        lin = self.linear
        force = limit_rows(meant, lin, *self._vcap)
        load = np.sqrt(np.sum(force[:, lin] ** 2, axis=1)) / self._p["max_voluntary_force"]
        delivered = self.fatigue.step(load, self.dt)
        force = force * np.where(self._on["fatigue"], delivered, 1.0)[:, None]
        z = self._draw()
        noise = np.where(self._on["noise"][:, None], z[:, : self.k], 0.0)
        self._state, pushed = motor_step(self._state, force, noise, self._alpha, self._floor,
                                         self._slope, self._twitch, self._twitch_b, self._twitch_gain)
        out = pushed + self._tremor(z[:, self.k:])
        out = limit_rows(out, lin, self._max_force, self._max_torque)
        self._last = out
        return out

    def noise_draws(self) -> tuple[np.ndarray, np.ndarray]:
        """Each row's block of standard normals (N, BLOCK, width) and the next one's index (N,).

        A row whose index has reached BLOCK needs :meth:`fill` before its next push.
        """
        return self._block, self._ptr

    def fill(self) -> None:
        """Draw a new block of standard normals for every row that has used up its block."""
        empty = np.flatnonzero(self._ptr >= BLOCK)
        for r in empty:
            g = self._gens[r]
            assert g is not None, "reset_rows first"
            self._block[r] = g.standard_normal((BLOCK, self._width))
        self._ptr[empty] = 0

    def _draw(self) -> np.ndarray:
        """This step's standard normals (N, width): each row from its own stream, a block at a time."""
        self.fill()
        z = self._block[np.arange(self.n), self._ptr]
        self._ptr += 1
        return z

    def _tremor(self, z: np.ndarray) -> np.ndarray:
        """The tremor's force on the linear axes (N, n_task): a narrow-band oscillation per axis."""
        dl, dt, p = self.dl, self.dt, self._p
        rf = math.exp(-dt / TREMOR_FREQUENCY_TIME)
        ra = math.exp(-dt / TREMOR_AMPLITUDE_TIME)
        bw = p["tremor_bandwidth"][:, None]
        self._dfreq = rf * self._dfreq + bw * math.sqrt(1.0 - rf * rf) * z[:, :dl]
        self._amod = ra * self._amod + TREMOR_AMPLITUDE_SD * math.sqrt(1.0 - ra * ra) * z[:, dl:]
        f0 = p["tremor_frequency"][:, None]
        freq = np.maximum(f0 + self._dfreq, 0.25 * f0)
        self._phase = (self._phase + 2.0 * np.pi * freq * dt) % (2.0 * np.pi)
        # a(t) = (2π f)² A: the hand's acceleration at the tremor's frequency, times its mass
        amp = self.tremor_amplitude[:, None] * (freq / f0) ** 2 * np.maximum(1.0 + self._amod, 0.0)
        out = np.zeros((self.n, self.k))
        out[:, self.linear] = amp * np.sin(self._phase)
        return out
