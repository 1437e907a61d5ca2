"""Recorded people beside simulated ones: fit the person model to each recording and compare.

A recorded episode is replayed through its env (its actions, its seed: the same states, bit for
bit) into an :class:`~mm_phri_env.episode_log.EpisodeLog`, so the study's own measures
(:func:`~mm_phri_env.metrics.episode_metrics`) describe it as they describe a simulated person.
:func:`fit_recording` then fits the scripted person's pace (``preferred_speed``), arm stiffness
(``stiffness``), reaction delay (``reaction_delay``), motor noise (``noise_slope``) and planned
force (``comfortable_force``) to it by
bounded least squares (scipy's trust-region reflective method): each residual is a measure of
the simulated episode (same env, same seed) against the recording's, over a scale (the
recording's value, or a floor), so measures of different units weigh alike. The fitted person
is then run on :data:`SPREAD_SEEDS` seeds and :func:`compare` reports, per measure, the recording
beside the fitted people's mean, spread and whether the recording lies inside it.

The fit starts from a profile's median person and keeps every parameter inside its
:data:`~agents.human.PARAMETERS` range (narrowed to :data:`FIT_BOUNDS`, the ranges the person
model's sources give).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from mm_phri_env.exceptions import InvalidParameterError

#: The fitted parameters and their bounds (within the person model's stated ranges): a pace of
#: 0.05–1.0 m/s, an endpoint stiffness of 50–1500 N/m, a reaction delay of 0.05–0.4 s, a
#: signal-dependent noise of 0–20 % of the force, and the force a reach is planned with, 5–80 N
#: (guiding forces between partners are 10–30 N; a drag through the guide's spring reaches its
#: 45 N clip). Without the planned force the person's force is capped below what a recording
#: may hold, and no pace makes up for it (the plan binds, so the pace has no gradient).
FIT_BOUNDS = {"preferred_speed": (0.05, 1.0), "stiffness": (50.0, 1500.0),
              "reaction_delay": (0.05, 0.4), "noise_slope": (0.0, 0.2),
              "comfortable_force": (5.0, 80.0)}
#: The measures compared (metrics columns): time, path error, force, speed profile, smoothness,
#: the force's spectrum (its recurring oscillation).
MEASURES = {"completion_time": "time [s]", "tracking_rms": "path error RMS [m]",
            "rms_force": "force RMS [N]", "moving_force": "force while moving [N]",
            "peak_speed": "peak speed [m/s]", "mean_speed": "mean speed [m/s]",
            "sparc": "smoothness (SPARC)", "instability_peak": "force oscillation [N]"}
#: Seeds of the fitted person's spread (its own draws; the task stays the recording's).
SPREAD_SEEDS = tuple(range(8))
#: The smallest scale of a residual, per measure (a recording's value near zero would weigh it
#: without bound).
_FLOORS = {"completion_time": 1.0, "tracking_rms": 0.005, "rms_force": 1.0, "moving_force": 1.0,
           "peak_speed": 0.02, "mean_speed": 0.02, "sparc": 0.5, "instability_peak": 1.0}
#: The measures the fit matches (the others are only reported: a person's smoothness and
#: oscillation follow from the parameters and the robot, not one each).
FIT_ON = ("completion_time", "tracking_rms", "moving_force", "mean_speed", "peak_speed")


class ReplayOperator:
    """An operator that gives a recorded episode's actions, one a step (for :func:`record_episode`)."""

    def __init__(self, actions: np.ndarray) -> None:
        self.actions = np.asarray(actions)
        self.k = 0

    def reset(self, info: Any, rng: Any = None) -> None:
        """Start again from the first action."""
        self.k = 0

    def act(self, obs: Any, info: Any) -> np.ndarray:
        """The next recorded action (the last one again past the end)."""
        a = self.actions[min(self.k, len(self.actions) - 1)]
        self.k += 1
        return a


def measures(log: Any) -> dict[str, float]:
    """The compared measures of one episode log (:data:`MEASURES`; NaN where undefined)."""
    from mm_phri_env.metrics import episode_metrics

    row = episode_metrics(log)
    vel = np.asarray(log.arrays["ee_velocity"])
    speed = np.linalg.norm(vel[:, : 2 if vel.shape[1] == 3 else 3], axis=1)
    out = {}
    for key in MEASURES:
        if key == "peak_speed":
            out[key] = float(speed.max()) if speed.size else math.nan
        elif key == "mean_speed":
            out[key] = float(speed.mean()) if speed.size else math.nan
        else:
            v = row.get(key)
            out[key] = math.nan if v is None or v == "" else float(v)
    if not math.isfinite(out["completion_time"]):  # an episode that did not finish: its length
        out["completion_time"] = float(log.n_steps * float(log.meta["control_dt"]))
    return out


def replay_log(dataset: Any, index: int, make_env: Any) -> Any:
    """Recorded episode ``index`` as an :class:`EpisodeLog` (its actions replayed in its env)."""
    from mm_phri_env.episode_log import record_episode
    from mm_phri_env.guide.recording import episode_metadata

    meta = episode_metadata(dataset, index)
    env = make_env(meta)
    actions = np.asarray(dataset[index].actions)
    log = record_episode(env, ReplayOperator(actions), int(meta["seed"]), max_steps=len(actions))
    env.close()
    return log


class _Reseeded:
    """A person whose own draws come from ``seed``, whatever the env's seed."""

    def __init__(self, operator: Any, seed: int) -> None:
        self.operator, self.seed = operator, seed

    def reset(self, info: Any, rng: Any = None) -> None:
        self.operator.reset(info, np.random.default_rng(self.seed))

    def act(self, obs: Any, info: Any) -> Any:
        return self.operator.act(obs, info)


def simulate(person: Any, make_env: Any, meta: dict[str, Any], person_seed: int | None = None,
             max_steps: int | None = None) -> Any:
    """One episode of the scripted ``person`` in the recording's env and task (its seed).

    ``person_seed``: the person's own draws (its variability); None: the env's seed, as a study
    seeds them.
    """
    from agents import ScriptedOperator
    from mm_phri_env.episode_log import record_episode

    env = make_env(meta)
    seed = int(meta["seed"])
    op: Any = ScriptedOperator(person)
    if person_seed is not None:
        op = _Reseeded(op, person_seed)
    log = record_episode(env, op, seed, max_steps=max_steps)
    env.close()
    return log


@dataclass
class Fit:
    """One recording's fit: the parameters, the recording's and the fitted people's measures."""

    index: int
    condition: str
    parameters: dict[str, float]
    recorded: dict[str, float]
    simulated: list[dict[str, float]]
    cost: float
    evaluations: int


def _with(person: Any, theta: np.ndarray) -> Any:
    return dataclasses.replace(person, **{k: float(v) for k, v in zip(FIT_BOUNDS, theta, strict=True)})


def fit_recording(dataset: Any, index: int, make_env: Any, start: Any = None,
                  max_evaluations: int = 60, spread_seeds: tuple[int, ...] = SPREAD_SEEDS) -> Fit:
    """Fit the person model to recorded episode ``index`` (see the module docstring).

    ``start``: the person to start from (default: the median novice of
    :func:`agents.population.sample_population`'s draw). The simulated episodes run as long as
    the recording's time limit allows.
    """
    from scipy.optimize import least_squares

    from agents import sample_population
    from mm_phri_env.guide.recording import episode_metadata

    meta = episode_metadata(dataset, index)
    recorded = measures(replay_log(dataset, index, make_env))
    person = start if start is not None else sample_population(1, 0, "novice")[0]
    lo = np.array([b[0] for b in FIT_BOUNDS.values()])
    hi = np.array([b[1] for b in FIT_BOUNDS.values()])
    x0 = np.clip([getattr(person, k) for k in FIT_BOUNDS], lo, hi)
    scale = np.array([max(abs(recorded[k]), _FLOORS[k]) if math.isfinite(recorded[k]) else 1.0
                      for k in FIT_ON])
    count = [0]

    def residuals(theta: np.ndarray) -> np.ndarray:
        count[0] += 1
        sim = measures(simulate(_with(person, theta), make_env, meta))
        r = []
        for j, key in enumerate(FIT_ON):
            a, b = sim[key], recorded[key]
            r.append(0.0 if not math.isfinite(b) else (a - b) / scale[j] if math.isfinite(a) else 10.0)
        return np.array(r)

    # the parameters on a common scale: a step of the finite differences moves each alike
    result = least_squares(residuals, x0, bounds=(lo, hi), x_scale=hi - lo, diff_step=0.05,
                           max_nfev=max_evaluations, method="trf")
    fitted = _with(person, result.x)
    # the fitted person's own variability on the recording's task: its draws from other seeds
    spread = [measures(simulate(fitted, make_env, meta, 10_000 + s)) for s in spread_seeds]
    parameters = dict(zip(FIT_BOUNDS, map(float, result.x), strict=True))
    return Fit(index, str(meta.get("condition", "")), parameters, recorded, spread,
               float(result.cost), count[0])


def compare(fit: Fit) -> list[dict[str, Any]]:
    """Per measure: the recording, the fitted people's mean and [min, max], and whether it lies inside."""
    out = []
    for key, label in MEASURES.items():
        sims = np.array([s[key] for s in fit.simulated], dtype=np.float64)
        sims = sims[np.isfinite(sims)]
        rec = fit.recorded[key]
        if sims.size == 0 or not math.isfinite(rec):
            out.append({"measure": label, "recorded": rec, "mean": math.nan, "low": math.nan,
                        "high": math.nan, "inside": None})
            continue
        lo, hi = float(sims.min()), float(sims.max())
        # inside the fitted people's spread, widened by a tenth of its width on each side
        pad = 0.1 * (hi - lo)
        out.append({"measure": label, "recorded": rec, "mean": float(sims.mean()), "low": lo,
                    "high": hi, "inside": bool(lo - pad <= rec <= hi + pad)})
    return out


def condition_spread(fits: list[Fit]) -> dict[str, list[dict[str, Any]]]:
    """The fitted people against the recordings' own spread, per condition of two trials or more.

    Per measure: the recordings' [min, max] over the condition's trials, the fitted people's
    mean (over every fit of it and their seeds) and whether that mean lies inside the
    recordings' spread (widened by a tenth of its width each side).
    """
    by: dict[str, list[Fit]] = {}
    for f in fits:
        by.setdefault(f.condition, []).append(f)
    out: dict[str, list[dict[str, Any]]] = {}
    for cond, group in by.items():
        if len(group) < 2:
            continue
        rows = []
        for key, label in MEASURES.items():
            rec = np.array([f.recorded[key] for f in group], dtype=np.float64)
            rec = rec[np.isfinite(rec)]
            sims = np.array([s[key] for f in group for s in f.simulated], dtype=np.float64)
            sims = sims[np.isfinite(sims)]
            if rec.size < 2 or sims.size == 0:
                rows.append({"measure": label, "low": math.nan, "high": math.nan,
                             "fitted": math.nan, "inside": None, "trials": int(rec.size)})
                continue
            lo, hi, mean = float(rec.min()), float(rec.max()), float(sims.mean())
            pad = 0.1 * (hi - lo)
            rows.append({"measure": label, "low": lo, "high": hi, "fitted": mean,
                         "inside": bool(lo - pad <= mean <= hi + pad), "trials": int(rec.size)})
        out[cond] = rows
    return out


def report(fits: list[Fit]) -> str:
    """A Markdown report: each recording's fit and measures, then each condition's spread.

    Per recording, its fitted parameters and its measures beside the fitted people's; per
    condition of several trials, the fitted people against the recordings' spread.
    """
    lines = ["# Recorded people beside fitted simulated ones", ""]
    for f in fits:
        lines += [f"## Episode {f.index}: {f.condition}", "",
                  "Fitted: " + ", ".join(f"{k} = {v:.3g}" for k, v in f.parameters.items())
                  + f" ({f.evaluations} simulated episodes; cost {f.cost:.3g})", "",
                  f"| measure | recorded | fitted people, mean "
                  f"| [min, max] over {len(f.simulated)} seeds | inside |",
                  "|---|---|---|---|---|"]
        for row in compare(f):
            inside = "–" if row["inside"] is None else ("yes" if row["inside"] else "**no**")
            lines.append(f"| {row['measure']} | {row['recorded']:.4g} | {row['mean']:.4g} | "
                         f"[{row['low']:.4g}, {row['high']:.4g}] | {inside} |")
        lines.append("")
    for cond, rows in condition_spread(fits).items():
        lines += [f"## {cond}: the fitted people against the recordings' spread", "",
                  f"| measure | recorded [min, max] over {rows[0]['trials']} trials | fitted people, "
                  f"mean | inside |", "|---|---|---|---|"]
        for row in rows:
            inside = "–" if row["inside"] is None else ("yes" if row["inside"] else "**no**")
            lines.append(f"| {row['measure']} | [{row['low']:.4g}, {row['high']:.4g}] | "
                         f"{row['fitted']:.4g} | {inside} |")
        lines.append("")
    return "\n".join(lines)


def check_bounds(parameters: dict[str, float]) -> None:
    """Refuse parameters outside :data:`FIT_BOUNDS` (named)."""
    for k, v in parameters.items():
        lo, hi = FIT_BOUNDS[k]
        if not lo <= v <= hi:
            raise InvalidParameterError(f"{k} = {v!r} lies outside its range [{lo}, {hi}]")


def env_maker(meta: dict[str, Any], **extra: Any) -> Any:
    """The env of a recorded episode, from its metadata (its id, resolver, task, keyword arguments)."""
    import mm_phri_env  # noqa: F401

    return gym.make(meta["env_id"], resolver=meta["resolver"], task=meta["task"],
                    **meta.get("env_kwargs", {}), **extra)
