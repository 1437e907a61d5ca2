"""A quantitative verdict on the paper's simulation claims C1–C4 (see shared/PAPER_NOTES.md).

Each claim gets a fixed numerical test, written down before any run was looked at; the thresholds
below are module constants so that a report can quote them, and they are not meant to be tuned to
the data. :func:`evaluate_claims` returns, per claim, a dict::

    {"statement": str,   # the paper's claim in one sentence
     "criterion": str,   # the test, in words, with the thresholds
     "measured": dict,   # the numbers behind the verdict: float or None (None: not computable)
     "checks": dict,     # each sub-condition → bool
     "holds": bool,      # every sub-condition is True
     "note": str}        # "" when it holds; otherwise which inequality failed, with its numbers

Nothing in the result is NaN or inf: a quantity that cannot be computed (missing log, empty
selection, zero denominator) is reported as ``None`` and makes its condition fail.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import rankdata

from mm_phri_env.exceptions import InvalidParameterError
from mm_phri_env.paper.logs import FIRST_RECTANGLE, RunLog, half_masks

# --- thresholds (fixed up front) -------------------------------------------------------------------
#: C1: PG Exp. 1 platform path on the first rectangle must be below this fraction of MPP's ...
C1_FIRST_RECTANGLE_RATIO = 0.25
#: ... and its path on the later segments above this multiple of its own first-rectangle path.
C1_LATER_FACTOR = 3.0
#: C2: width of the manipulability bins and the fewest samples a bin needs to be considered.
C2_BIN_WIDTH = 0.1
C2_MIN_BIN_COUNT = 10
#: C2: the bin of peak mean arm speed must be centred at m ≥ this ...
C2_PEAK_M_MIN = 1.0
#: ... and the lowest-m populated bin's mean arm speed below this fraction of the peak.
C2_LOW_BIN_RATIO = 0.8
#: C3: "high manipulability" means m above this.
C3_HIGH_M = 1.5
#: C3: the peak platform speeds are the samples at or above this percentile of speed ...
C3_PEAK_PERCENTILE = 95.0
#: ... and their median m must be below this.
C3_PEAK_M_MAX = 1.0
#: C4: in the second half, dynamic m must exceed simple m on at least this fraction of steps.
C4_MIN_FRACTION = 0.05

STATEMENTS = {
    "C1": "With MPP the platform moves even while the arm alone could do the task, whereas with PG "
          "(Experiment 1) the platform barely moves on the first rectangle and carries the motion "
          "on the second part of the path.",
    "C2": "Under PG (Experiment 1) platform speed is low at high manipulability and rises as m falls, "
          "while the arm joint speeds peak before m falls to about 1 and then fall.",
    "C3": "Experiment 2 uses the platform at high manipulability more than Experiment 1, but its "
          "peak platform speeds come only after m drops below about 1.",
    "C4": "With Experiment 3, dynamic secondary weights give slightly lower manipulability than "
          "simple ones in the first half of the trajectory and higher manipulability at points in "
          "the second half.",
}

CRITERIA = {
    "C1": f"With P1 = platform path length [m] over segments 0-3 (first rectangle) and P2 = over "
          f"segments 4-9: P1(pg-exp1) < {C1_FIRST_RECTANGLE_RATIO:g}·P1(mpp) and "
          f"P2(pg-exp1) > {C1_LATER_FACTOR:g}·P1(pg-exp1).",
    "C2": f"On pg-exp1, with m binned into bins of width {C2_BIN_WIDTH:g} and only bins holding at "
          f"least {C2_MIN_BIN_COUNT} samples considered: (a) the Spearman rank correlation between m "
          f"and platform speed ‖q̇[:2]‖ over all samples is < 0; (b) the populated bin with the "
          f"highest mean arm speed ‖q̇[2:]‖ has centre m* ≥ {C2_PEAK_M_MIN:g}, and the lowest-m "
          f"populated bin's mean arm speed is < {C2_LOW_BIN_RATIO:g}× the peak bin's.",
    "C3": f"(a) Mean platform speed over samples with m > {C3_HIGH_M:g}: pg-exp2 > pg-exp1; "
          f"(b) the median m of pg-exp2's samples whose platform speed is at or above its "
          f"{C3_PEAK_PERCENTILE:g}th percentile is < {C3_PEAK_M_MAX:g}.",
    "C4": f"Comparing pg-exp3-dynamic with pg-exp3-simple step by step (truncated to the shorter "
          f"log), with the first half t ≤ t_mid = (t_0 + t_end)/2: (a) mean m over the first half "
          f"is lower for dynamic than for simple; (b) in the second half m_dynamic > m_simple on "
          f"a fraction ≥ {C4_MIN_FRACTION:g} of the steps.",
}


# --- helpers ------------------------------------------------------------------------------------------
def _f(x: object) -> float | None:
    """A finite Python float, or None."""
    if x is None:
        return None
    v = float(x)  # type: ignore[arg-type]
    return v if math.isfinite(v) else None


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.4g}"


def _ratio(num: float | None, den: float | None) -> float | None:
    if num is None or den is None or den == 0.0:
        return None
    return _f(num / den)


def _mean(x: np.ndarray) -> float | None:
    return _f(x.mean()) if x.size else None


def _less(a: float | None, b: float | None) -> bool:
    return a is not None and b is not None and a < b


def spearman(x: np.ndarray, y: np.ndarray) -> float | None:
    """Spearman rank correlation of two samples (average ranks for ties).

    Args:
        x: First sample (N,).
        y: Second sample (N,).

    Returns:
        ρ in [−1, 1], or None when N < 3 or either sample is constant.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise InvalidParameterError(f"spearman needs two 1-D samples of equal length, got "
                                    f"{x.shape} and {y.shape}")
    if x.size < 3:
        return None
    rx = rankdata(x) - 0.5 * (x.size + 1)
    ry = rankdata(y) - 0.5 * (y.size + 1)
    den = math.sqrt(float(rx @ rx) * float(ry @ ry))
    if den == 0.0:
        return None
    return _f(np.clip(float(rx @ ry) / den, -1.0, 1.0))


def _result(claim: str, measured: dict[str, float | None],
            checks: dict[str, tuple[bool, str]], cause: str = "",
            caveat: str = "") -> dict[str, Any]:
    """Assemble one claim's entry; ``checks`` maps a condition to (passed, text when it fails).

    ``cause`` is the likely cause drawn from the logs when the claim fails ("" if none was found);
    ``caveat`` is what a reader should know when it holds (the note is then the caveat).
    """
    holds = bool(checks) and all(ok for ok, _ in checks.values())
    failed = [f"({k}) {text}" for k, (ok, text) in checks.items() if not ok]
    why = cause or "not diagnosed from the logs"
    note = caveat if holds else "Does not hold: " + "; ".join(failed) + f". Likely cause: {why}"
    return {
        "statement": STATEMENTS[claim],
        "criterion": CRITERIA[claim],
        "measured": {k: _f(v) for k, v in measured.items()},
        "checks": {k: bool(ok) for k, (ok, _) in checks.items()},
        "holds": holds,
        "note": note,
    }


def _missing(claim: str, logs: Mapping[str, RunLog], needed: tuple[str, ...],
             keys: tuple[str, ...]) -> dict[str, Any] | None:
    absent = [n for n in needed if n not in logs]
    if not absent:
        return None
    return _result(claim, dict.fromkeys(keys),
                   {"logs": (False, f"missing log(s) {', '.join(absent)}; cannot evaluate")})


# --- the claims -------------------------------------------------------------------------------------
_C1_KEYS = ("P1_mpp", "P2_mpp", "P1_pg_exp1", "P2_pg_exp1", "P1_pg_exp1_over_P1_mpp",
            "P2_pg_exp1_over_P1_pg_exp1")


def claim_c1(logs: Mapping[str, RunLog]) -> dict[str, Any]:
    """C1: platform path on the first rectangle vs the rest of the path (MPP vs PG Exp. 1)."""
    if (miss := _missing("C1", logs, ("mpp", "pg-exp1"), _C1_KEYS)) is not None:
        return miss
    paths: dict[str, tuple[float | None, float | None]] = {}
    for name in ("mpp", "pg-exp1"):
        log = logs[name]
        first = log.segment_mask(FIRST_RECTANGLE)
        p1 = log.platform_path(first) if first.any() else None
        p2 = log.platform_path(~first) if (~first).any() else None
        paths[name] = (p1, p2)
    (p1_mpp, p2_mpp), (p1_pg, p2_pg) = paths["mpp"], paths["pg-exp1"]
    lim_a = None if p1_mpp is None else C1_FIRST_RECTANGLE_RATIO * p1_mpp
    lim_b = None if p1_pg is None else C1_LATER_FACTOR * p1_pg
    measured = dict(zip(_C1_KEYS, (p1_mpp, p2_mpp, p1_pg, p2_pg, _ratio(p1_pg, p1_mpp),
                                   _ratio(p2_pg, p1_pg)), strict=True))
    checks = {
        "a": (_less(p1_pg, lim_a),
              f"P1(pg-exp1) = {_fmt(p1_pg)} m is not < {C1_FIRST_RECTANGLE_RATIO:g}·P1(mpp) = "
              f"{_fmt(lim_a)} m"),
        "b": (_less(lim_b, p2_pg),
              f"P2(pg-exp1) = {_fmt(p2_pg)} m is not > {C1_LATER_FACTOR:g}·P1(pg-exp1) = "
              f"{_fmt(lim_b)} m"),
    }
    return _result("C1", measured, checks)


_C2_KEYS = ("spearman_rho_m_platform_speed", "m_star_peak_arm_speed_bin", "m_lowest_bin",
            "arm_speed_peak_bin", "arm_speed_lowest_bin", "arm_speed_lowest_over_peak",
            "n_bins_considered", "n_samples", "m_min", "m_max")


def binned_means(m: np.ndarray, values: np.ndarray, width: float = C2_BIN_WIDTH,
                 min_count: int = C2_MIN_BIN_COUNT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean of ``values`` per manipulability bin [k·width, (k+1)·width), keeping bins with enough data.

    Args:
        m: Manipulability per sample (N,).
        values: Quantity per sample (N,).
        width: Bin width (same unit as m).
        min_count: Fewest samples for a bin to be kept.

    Returns:
        (centres, means, counts) of the kept bins, sorted by m, each of shape (K,).
    """
    idx = np.floor(np.round(np.asarray(m, dtype=np.float64) / width, 9)).astype(np.int64)
    if idx.size == 0:
        empty = np.empty(0)
        return empty, empty, empty.astype(np.int64)
    bins, inverse, counts = np.unique(idx, return_inverse=True, return_counts=True)
    sums = np.bincount(inverse, weights=np.asarray(values, dtype=np.float64), minlength=bins.size)
    keep = counts >= min_count
    return (bins[keep] + 0.5) * width, sums[keep] / counts[keep], counts[keep]


def claim_c2(logs: Mapping[str, RunLog]) -> dict[str, Any]:
    """C2: PG Exp. 1 platform speed rises as m falls; arm speed peaks at m ≥ 1 and then falls."""
    if (miss := _missing("C2", logs, ("pg-exp1",), _C2_KEYS)) is not None:
        return miss
    log = logs["pg-exp1"]
    rho = spearman(log.m, log.platform_speed)
    centres, means, _ = binned_means(log.m, log.arm_speed)
    caveat = ""
    if centres.size:
        k = int(np.argmax(means))
        m_star, peak = float(centres[k]), float(means[k])
        m_low, low = float(centres[0]), float(means[0])
        above = centres.size - 1 - k  # populated bins above the peak
        if above <= 1:
            caveat = (f"Holds by the fixed criterion, but the arm-speed peak is in the populated bin "
                      f"{'at the top' if above == 0 else 'second from the top'} (m = {m_star:.3g} "
                      f"of {float(centres[-1]):.3g}): over the range visited the arm speed mostly "
                      f"falls as m falls, and the rise to the peak that the paper describes is "
                      f"barely seen.")
    else:
        m_star = peak = m_low = low = None  # type: ignore[assignment]
    lim_low = None if peak is None else C2_LOW_BIN_RATIO * peak
    measured = dict(zip(_C2_KEYS, (rho, m_star, m_low, peak, low, _ratio(low, peak),
                                   float(centres.size), float(log.n_steps), float(log.m.min()),
                                   float(log.m.max())), strict=True))
    no_bins = f"no bin of width {C2_BIN_WIDTH:g} holds {C2_MIN_BIN_COUNT} samples"
    checks = {
        "a": (_less(rho, 0.0), f"Spearman rho(m, platform speed) = {_fmt(rho)} is not < 0"),
        "b_peak": (m_star is not None and m_star >= C2_PEAK_M_MIN,
                   no_bins if m_star is None else
                   f"peak mean arm speed is in the bin centred at m* = {_fmt(m_star)}, not ≥ "
                   f"{C2_PEAK_M_MIN:g} (m stayed within [{_fmt(float(log.m.min()))}, "
                   f"{_fmt(float(log.m.max()))}])"),
        "b_fall": (_less(low, lim_low),
                   no_bins if low is None else
                   f"lowest-m bin (centre {_fmt(m_low)}) mean arm speed = {_fmt(low)} rad/s is not < "
                   f"{C2_LOW_BIN_RATIO:g}× peak = {_fmt(lim_low)} rad/s"),
    }
    return _result("C2", measured, checks, caveat=caveat)


_C3_KEYS = ("mean_platform_speed_high_m_pg_exp1", "mean_platform_speed_high_m_pg_exp2",
            "n_high_m_pg_exp1", "n_high_m_pg_exp2", "m_at_peak_platform_speed_pg_exp2",
            "m_at_peak_platform_speed_pg_exp1", "m_min_pg_exp2", "m_max_pg_exp2")


def m_at_peak_speed(log: RunLog, percentile: float = C3_PEAK_PERCENTILE) -> float | None:
    """Median m of the samples whose platform speed is at or above its ``percentile``-th percentile.

    Returns:
        That m, or None when the platform never moves (every speed is 0).
    """
    speed = log.platform_speed
    if not speed.max() > 0.0:
        return None
    top = speed >= np.percentile(speed, percentile)
    return _f(np.median(log.m[top]))


def claim_c3(logs: Mapping[str, RunLog]) -> dict[str, Any]:
    """C3: Exp. 2 uses the platform more at high m than Exp. 1, but peaks only below m ≈ 1."""
    if (miss := _missing("C3", logs, ("pg-exp1", "pg-exp2"), _C3_KEYS)) is not None:
        return miss
    e1, e2 = logs["pg-exp1"], logs["pg-exp2"]
    hi1, hi2 = e1.m > C3_HIGH_M, e2.m > C3_HIGH_M
    mean1, mean2 = _mean(e1.platform_speed[hi1]), _mean(e2.platform_speed[hi2])
    m_peak2 = m_at_peak_speed(e2)
    measured = dict(zip(_C3_KEYS, (mean1, mean2, float(hi1.sum()), float(hi2.sum()), m_peak2,
                                   m_at_peak_speed(e1), float(e2.m.min()), float(e2.m.max())),
                        strict=True))
    if mean1 is None or mean2 is None:
        text_a = (f"no samples with m > {C3_HIGH_M:g} in "
                  + ", ".join(n for n, v in (("pg-exp1", mean1), ("pg-exp2", mean2)) if v is None))
    else:
        text_a = (f"mean platform speed at m > {C3_HIGH_M:g}: pg-exp2 = {_fmt(mean2)} m/s is not > "
                  f"pg-exp1 = {_fmt(mean1)} m/s")
    cause = ""
    if m_peak2 is not None and not _less(m_peak2, C3_PEAK_M_MAX) and e2.m.min() >= C3_PEAK_M_MAX:
        k = int(np.argmin(e2.m))
        cause = (
            f"pg-exp2 never reached m < {C3_PEAK_M_MAX:g} (its lowest m is {e2.m.min():.3g}, where "
            f"γ = {e2.gamma[k]:.2g}, so a platform joint cost only (1 − γ)/γ = "
            f"{(1 - e2.gamma[k]) / e2.gamma[k]:.2g}× an arm joint): Experiment 2's activation "
            f"hands so much of the motion to the platform already at high m that, on "
            f"this path with this start and segment timing, the arm is never pushed near a "
            f"singularity, so no platform peak below m ≈ 1 can occur. The paper gives neither its "
            f"start configuration nor its timing, which decide how far the arm is pushed."
        )
    checks = {
        "a": (_less(mean1, mean2), text_a),
        "b": (_less(m_peak2, C3_PEAK_M_MAX),
              "pg-exp2's platform never moves" if m_peak2 is None else
              f"pg-exp2's top-{100 - C3_PEAK_PERCENTILE:g}% platform speeds sit at median "
              f"m = {_fmt(m_peak2)}, not < {C3_PEAK_M_MAX:g} (pg-exp2's m stayed within "
              f"[{_fmt(float(e2.m.min()))}, {_fmt(float(e2.m.max()))}])"),
    }
    return _result("C3", measured, checks, cause)


_C4_KEYS = ("t_mid", "n_compared", "mean_m_first_half_simple", "mean_m_first_half_dynamic",
            "mean_m_second_half_simple", "mean_m_second_half_dynamic",
            "fraction_second_half_dynamic_above_simple")


def claim_c4(logs: Mapping[str, RunLog]) -> dict[str, Any]:
    """C4: dynamic secondary weights: lower m in the first half, higher at points in the second."""
    if (miss := _missing("C4", logs, ("pg-exp3-simple", "pg-exp3-dynamic"), _C4_KEYS)) is not None:
        return miss
    simple, dynamic = logs["pg-exp3-simple"], logs["pg-exp3-dynamic"]
    first, second, t_mid = half_masks(simple, dynamic)
    n = first.size
    ms, md = simple.m[:n], dynamic.m[:n]
    s1, d1 = _mean(ms[first]), _mean(md[first])
    s2, d2 = _mean(ms[second]), _mean(md[second])
    frac = _mean((md[second] > ms[second]).astype(np.float64))
    measured = dict(zip(_C4_KEYS, (t_mid, float(n), s1, d1, s2, d2, frac), strict=True))
    cause = ""
    if not _less(d1, s1):
        frac_low = float((dynamic.gamma[:n][first] < 0.4).mean()) if first.any() else 0.0
        cause = (f"with dynamic weights γ stayed below 0.4 on {100 * frac_low:.0f}% of the "
                 f"first-half steps, so W_m = γ·I let the platform join the null-space climb from "
                 f"the start")
        if simple.secondary is not None and dynamic.secondary is not None and first.any():
            vs = float(np.linalg.norm(simple.secondary[:n][first], axis=1).mean())
            vd = float(np.linalg.norm(dynamic.secondary[:n][first], axis=1).mean())
            measured["mean_null_space_speed_first_half_simple"] = _f(vs)
            measured["mean_null_space_speed_first_half_dynamic"] = _f(vd)
            cause += (f" (mean null-space speed {vd:.3g} against {vs:.3g} with simple weights)")
        cause += (". The planar arm has 3 joints for a 3-D task, so it has no null space of its "
                  "own: the simple weights (platform 1, arm ε) leave almost no null-space motion, "
                  "and the dynamic weights raise m in the first half too. The paper's first-half "
                  "deficit is not reproduced under this set-up.")
    checks = {
        "a": (_less(d1, s1), f"first-half mean m: dynamic = {_fmt(d1)} is not < simple = {_fmt(s1)}"),
        "b": (frac is not None and frac >= C4_MIN_FRACTION,
              "the second half holds no common steps" if frac is None else
              f"m_dynamic > m_simple on a fraction {_fmt(frac)} of second-half steps, not ≥ "
              f"{C4_MIN_FRACTION:g}"),
    }
    return _result("C4", measured, checks, cause)


CLAIMS: dict[str, Callable[[Mapping[str, RunLog]], dict[str, Any]]] = {
    "C1": claim_c1, "C2": claim_c2, "C3": claim_c3, "C4": claim_c4,
}


def evaluate_claims(logs: Mapping[str, RunLog]) -> dict[str, dict[str, Any]]:
    """Test claims C1–C4 on a set of run logs.

    Args:
        logs: Method name → log. C1 needs ``mpp`` and ``pg-exp1``; C2 ``pg-exp1``; C3 ``pg-exp1``
            and ``pg-exp2``; C4 ``pg-exp3-simple`` and ``pg-exp3-dynamic``. A claim whose logs are
            missing is reported as not holding, with a note saying so.

    Returns:
        ``{"C1": {...}, "C2": {...}, "C3": {...}, "C4": {...}}``, each entry as described in the
        module docstring; JSON-serialisable, without NaN or inf.

    Raises:
        InvalidParameterError: if a log is filed under another method's name.
    """
    for key, log in logs.items():
        if log.method != key:
            raise InvalidParameterError(f"logs[{key!r}] holds a log of method {log.method!r}")
    return {name: fn(logs) for name, fn in CLAIMS.items()}


def _plain(obj: Any) -> Any:
    """A JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return _f(obj)
    return obj


def write_claims_json(result: Mapping[str, Any], path: str | PathLike[str]) -> Path:
    """Write an :func:`evaluate_claims` result as indented JSON (parent folders are created).

    Returns:
        The path written.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(_plain(result), indent=2, allow_nan=False, ensure_ascii=False) + "\n",
                 encoding="utf-8")
    return p


def claims_markdown(result: Mapping[str, Mapping[str, Any]]) -> str:
    """A Markdown table summarising an :func:`evaluate_claims` result (claim, verdict, numbers, note)."""
    lines = ["| claim | holds | measured | note |", "|---|---|---|---|"]
    for name, entry in result.items():
        nums = ", ".join(f"{k} = {_fmt(v)}" for k, v in entry["measured"].items())
        note = str(entry["note"]).replace("|", "\\|")
        lines.append(f"| {name} | {'yes' if entry['holds'] else 'no'} | {nums} | {note} |")
    return "\n".join(lines) + "\n"


# --- the physical experiment (UR10e): C5 and C6 ----------------------------------------------------
#: C5: width of the manipulability bins (the UR10e's m spans about 0–0.36) and fewest samples a bin
#: needs to be considered.
C5_BIN_WIDTH = 0.02
C5_MIN_BIN_COUNT = 10
#: C5 (b): the elbow joints' (shoulder lift and elbow: the paper's joints 2 and 3) mean speed in the
#: lowest-m bin must be below this fraction of their peak bin's ...
C5_ELBOW_LOW_RATIO = 0.25
#: ... and (c) the shoulder pan's and wrists' (joints 1, 5, 6) at least this fraction of theirs,
#: with a peak bin above C5_MOVING [rad/s] (the joint moves at all).
C5_KEEP_RATIO = 0.5
C5_MOVING = 0.01
#: Which arm joints (indices among the UR10e's six) the paper calls elbow joints and which keep moving.
C5_ELBOW_JOINTS = (1, 2)
C5_KEEP_JOINTS = (0, 4, 5)
#: C6 (a): MPP's platform counts as moving at a commanded speed above this [m/s] ...
C6_MOVING = 0.01
#: ... on at least this fraction of the steps where the end effector is commanded to move faster
#: than C6_MOVING ...
C6_MPP_FRACTION = 0.9
#: ... and (b) no step changes PG's commanded platform speed by more than this fraction of its peak.
C6_MAX_JUMP_FRACTION = 0.05

STATEMENTS["C5"] = (
    "Dragging the UR10e towards an elbow singularity and back, the platform speed rises as m falls, "
    "the elbow joints' speeds fall towards zero, and the shoulder pan and the wrist joints keep "
    "moving.")
STATEMENTS["C6"] = ("MPP always involves the platform; PG transitions smoothly (no jumps) between "
                    "the arm and the platform.")
CRITERIA["C5"] = (
    f"On pg-physical (edge-and-back), with m binned into bins of width {C5_BIN_WIDTH:g} holding at "
    f"least {C5_MIN_BIN_COUNT} samples and |q̇| the commanded speeds: (a) Spearman ρ(m, platform "
    f"speed) < 0; (b) for shoulder lift and elbow (joints 2, 3) the lowest-m bin's mean |q̇| is < "
    f"{C5_ELBOW_LOW_RATIO:g}× the joint's peak bin mean; (c) for shoulder pan, wrist 2 and wrist 3 "
    f"(joints 1, 5, 6) the peak bin mean is > {C5_MOVING:g} rad/s and the lowest-m bin's mean is "
    f"≥ {C5_KEEP_RATIO:g}× it.")
CRITERIA["C6"] = (
    f"(a) On mpp, the commanded platform speed exceeds {C6_MOVING:g} m/s on a fraction ≥ "
    f"{C6_MPP_FRACTION:g} of the steps whose reference (intended) end-effector speed exceeds {C6_MOVING:g} "
    f"m/s; (b) on pg-physical, max_k |v_p[k+1] − v_p[k]| ≤ {C6_MAX_JUMP_FRACTION:g}·max_k v_p[k], "
    f"v_p the commanded platform speed.")

_C5_KEYS = ("spearman_rho_m_platform_speed", "m_min", "m_max", "m_lowest_bin", "n_bins")


def claim_c5(logs: Mapping[str, RunLog]) -> dict[str, Any]:
    """C5: on the UR10e, platform speed rises as m falls; elbow joints stop, pan and wrists do not."""
    if (miss := _missing("C5", logs, ("pg-physical",), _C5_KEYS)) is not None:
        return miss
    log = logs["pg-physical"]
    rho = spearman(log.m, log.platform_speed)
    speeds = np.abs(log.qdot[:, log.n_platform:])
    measured: dict[str, float | None] = dict(zip(
        _C5_KEYS, (rho, float(log.m.min()), float(log.m.max()), None, 0.0), strict=True))
    checks: dict[str, tuple[bool, str]] = {
        "a": (_less(rho, 0.0), f"Spearman rho(m, platform speed) = {_fmt(rho)} is not < 0")}
    names = log.joint_names[log.n_platform:]
    for group, joints, test in (("b", C5_ELBOW_JOINTS, "elbow"), ("c", C5_KEEP_JOINTS, "keep")):
        for j in joints:
            centres, means, _ = binned_means(log.m, speeds[:, j], C5_BIN_WIDTH, C5_MIN_BIN_COUNT)
            key = f"{group}_{names[j]}"
            if not centres.size:
                checks[key] = (False, f"no bin of width {C5_BIN_WIDTH:g} holds {C5_MIN_BIN_COUNT} samples")
                continue
            peak, low = float(means.max()), float(means[0])
            measured["m_lowest_bin"] = float(centres[0])
            measured["n_bins"] = float(centres.size)
            measured[f"{names[j]}_peak_bin_speed"] = peak
            measured[f"{names[j]}_lowest_bin_speed"] = low
            measured[f"{names[j]}_lowest_over_peak"] = _ratio(low, peak)
            if test == "elbow":
                checks[key] = (low < C5_ELBOW_LOW_RATIO * peak,
                               f"{names[j]}'s lowest-m bin mean speed {_fmt(low)} rad/s is not < "
                               f"{C5_ELBOW_LOW_RATIO:g}× its peak {_fmt(peak)} rad/s")
            else:
                checks[key] = (peak > C5_MOVING and low >= C5_KEEP_RATIO * peak,
                               f"{names[j]}: peak bin mean speed {_fmt(peak)} rad/s, lowest-m bin "
                               f"{_fmt(low)} rad/s; it needs a peak > {C5_MOVING:g} and a lowest "
                               f"bin ≥ {C5_KEEP_RATIO:g}× the peak")
    cause = ""
    failed_keep = [k for k in checks if k.startswith("c_") and not checks[k][0]]
    if failed_keep:
        cause = (f"{', '.join(k[2:] for k in failed_keep)} slow down with the elbow or barely move: "
                 f"edge-and-back is a straight radial push with the tool's orientation held, so "
                 f"the shoulder pan and the last wrist joints move only with the null-space climb "
                 f"and small corrections, which fade as the arm stretches. In the paper's "
                 f"experiment the person moved the end effector freely, sideways and in "
                 f"orientation as well, which is what those joints carry.")
    return _result("C5", measured, checks, cause)


_C6_KEYS = ("mpp_fraction_platform_moving", "pg_fraction_platform_moving", "pg_max_jump",
            "pg_peak_platform_speed", "pg_max_jump_over_peak", "mpp_max_jump_over_peak")


def _jump_over_peak(log: RunLog) -> tuple[float | None, float | None, float | None]:
    v = log.platform_speed
    if v.size < 2 or not v.max() > 0.0:
        return None, _f(v.max()) if v.size else None, None
    jump = float(np.abs(np.diff(v)).max())
    return jump, float(v.max()), jump / float(v.max())


def _moving_fraction(log: RunLog) -> float | None:
    # the commanded end-effector speed: the arm's share J q̇ is not logged, so the task speed of the
    # reference stands in (the operator asks for it)
    ee_speed = np.linalg.norm(np.diff(log.reference[:, :3], axis=0), axis=1) / np.maximum(
        np.diff(log.t), 1e-12)
    moving = ee_speed > C6_MOVING
    if not moving.any():
        return None
    return float((log.platform_speed[:-1][moving] > C6_MOVING).mean())


def claim_c6(logs: Mapping[str, RunLog]) -> dict[str, Any]:
    """C6: MPP always moves the platform; PG's platform speed changes without jumps."""
    if (miss := _missing("C6", logs, ("mpp", "pg-physical"), _C6_KEYS)) is not None:
        return miss
    mpp, pg = logs["mpp"], logs["pg-physical"]
    f_mpp, f_pg = _moving_fraction(mpp), _moving_fraction(pg)
    jump, peak, ratio = _jump_over_peak(pg)
    _, _, ratio_mpp = _jump_over_peak(mpp)
    measured = dict(zip(_C6_KEYS, (f_mpp, f_pg, jump, peak, ratio, ratio_mpp), strict=True))
    checks = {
        "a": (f_mpp is not None and f_mpp >= C6_MPP_FRACTION,
              f"MPP's platform moves on a fraction {_fmt(f_mpp)} of the moving steps, not ≥ "
              f"{C6_MPP_FRACTION:g}"),
        "b": (ratio is not None and ratio <= C6_MAX_JUMP_FRACTION,
              f"PG's largest step-to-step change of platform speed is {_fmt(ratio)} of its peak, "
              f"not ≤ {C6_MAX_JUMP_FRACTION:g}"),
    }
    return _result("C6", measured, checks)


PHYSICAL_CLAIMS: dict[str, Callable[[Mapping[str, RunLog]], dict[str, Any]]] = {
    "C5": claim_c5, "C6": claim_c6,
}


def evaluate_physical_claims(logs: Mapping[str, RunLog]) -> dict[str, dict[str, Any]]:
    """Test claims C5 and C6 on the UR10e's edge-and-back logs (``mpp`` and ``pg-physical``).

    Returns:
        ``{"C5": {...}, "C6": {...}}``, entries as in the module docstring.

    Raises:
        InvalidParameterError: if a log is filed under another method's name.
    """
    for key, log in logs.items():
        if log.method != key:
            raise InvalidParameterError(f"logs[{key!r}] holds a log of method {log.method!r}")
    return {name: fn(logs) for name, fn in PHYSICAL_CLAIMS.items()}
