"""The study's summary (means with 95 % CIs, paired tests against MPP, the transfer table) and figures.

Statistics come from scipy.stats: the t-interval of a mean, the Wilcoxon signed-rank test of the
paired differences, and the paired effect size d_z = mean(Δ) / sd(Δ) (Cohen's d for paired data).
Rows are paired on the same operator, user, task and seed.
"""

from __future__ import annotations

from collections import defaultdict
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from mm_phri_env._validation import as_real_array, check_path, check_rows
from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, InvalidTypeError
from mm_phri_env.study.runner import numeric


def _profile(name: str, x: object) -> np.ndarray:
    a = as_real_array(name, x)
    if a.ndim != 1:
        raise InvalidShapeError(f"{name} must be a 1-D array of values, got shape {a.shape}")
    return a

#: The metrics the summary reports: column → (label, unit).
KEY_METRICS = {
    "success": ("success", "fraction"),
    "completion_time": ("completion time", "s"),
    "tracking_rms": ("tracking error RMS", "m"),
    "platform_path": ("platform path", "m"),
    "platform_share": ("platform share of EE motion", "-"),
    "platform_onsets": ("platform onsets", "count"),
    "effort_impulse": ("human effort ∫‖F‖dt", "N·s"),
    "peak_force": ("peak force", "N"),
    "min_m": ("minimum manipulability", "-"),
}


def _values(rows: list[dict[str, str]], column: str) -> np.ndarray:
    if column == "success":
        return np.array([1.0 if r["success"] in ("True", "true", "1") else 0.0 for r in rows])
    return numeric(rows, column)


def mean_ci(x: np.ndarray) -> tuple[float, float, float] | None:
    """Mean and its 95 % t-interval of the finite values of ``x`` (None when there are none)."""
    x = _profile("x", x)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    m = float(x.mean())
    if x.size < 2 or np.all(x == x[0]):
        return m, m, m
    lo, hi = stats.t.interval(0.95, x.size - 1, loc=m, scale=stats.sem(x))
    return m, float(lo), float(hi)


def paired(a: np.ndarray, b: np.ndarray) -> dict[str, float] | None:
    """Paired comparison a − b: mean difference with its 95 % CI, Wilcoxon p, effect size d_z."""
    a, b = _profile("a", a), _profile("b", b)
    if a.shape != b.shape:
        raise InvalidShapeError(f"a and b must pair up, got shapes {a.shape} and {b.shape}")
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    if d.size == 0:
        return None
    ci = mean_ci(d)
    assert ci is not None
    if d.size < 2 or np.all(d == 0):
        p, dz = 1.0, 0.0
    else:
        p = float(stats.wilcoxon(d).pvalue) if np.any(d != 0) else 1.0
        sd = float(d.std(ddof=1))
        dz = float(d.mean() / sd) if sd > 0 else 0.0
    return {"n": float(d.size), "mean": ci[0], "lo": ci[1], "hi": ci[2], "p": p, "dz": dz}


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def wilson(successes: int, n: int) -> tuple[float, float, float]:
    """The success rate and its 95 % Wilson score interval (valid at 0 and n successes too)."""
    if n < 1:
        raise InvalidParameterError(f"a success rate needs at least one episode, got n = {n}")
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(0.95, method="wilson")
    return successes / n, float(ci.low), float(ci.high)


def transfer_table(rows: list[dict[str, str]]) -> list[str]:
    """The transfer table of learned operators' rows, per task: trained under × evaluated under.

    Each training run (a learned operator, its ``profile``) is one unit: its episodes' mean is
    its value, and the cell's mean and 95 % t-interval are across runs (the training seeds), so
    the interval says how much a person's result depends on the training run. Beside it the
    pooled success over every episode with its Wilson interval.
    """
    lines = ["", "## Transfer: learned operators trained under one resolver, evaluated under another",
             "", "Per task. Runs: training runs (seeds) in the cell, each one unit; the mean and its "
             "95 % t-interval are across runs (– where there is one run). Pooled: every episode, "
             "with the Wilson score interval.", "",
             "| task | trained under | evaluated under | runs | episodes | success across runs "
             "[95 % CI] | success pooled [95 % Wilson] | tracking error RMS [m] across runs [95 % CI] |",
             "|---|---|---|---|---|---|---|---|"]
    cells: dict[tuple[str, str, str], dict[str, list[dict[str, str]]]] = defaultdict(
        lambda: defaultdict(list))
    for r in rows:
        cells[(r["task"], r["trained_under"], r["resolver"])][r["profile"]].append(r)

    def across(values: list[float]) -> str:
        mc = mean_ci(np.array(values))
        if mc is None:
            return "–"
        return _fmt(mc[0]) if len(values) < 2 else f"{_fmt(mc[0])} [{_fmt(mc[1])}, {_fmt(mc[2])}]"

    for (task, trained, evaluated), runs in sorted(cells.items()):
        episodes = [r for group in runs.values() for r in group]
        wins = int(_values(episodes, "success").sum())
        rate, lo, hi = wilson(wins, len(episodes))
        success = [float(_values(g, "success").mean()) for g in runs.values()]
        track = [float(np.nanmean(t)) for g in runs.values()
                 if np.isfinite(t := _values(g, "tracking_rms")).any()]
        lines.append(f"| {task} | {trained} | {evaluated} | {len(runs)} | {len(episodes)} | "
                     f"{across(success)} | {_fmt(rate)} [{_fmt(lo)}, {_fmt(hi)}] | "
                     f"{across(track)} |")
    return lines


def summary_markdown(rows: list[dict[str, str]], baseline: str = "mpp",
                     header: str = "") -> str:
    """The study's summary as Markdown."""
    rows = check_rows("rows", rows, ("resolver", "profile"))
    for label, v in (("baseline", baseline), ("header", header)):
        if not isinstance(v, str):
            raise InvalidTypeError(f"{label} must be a string, got {v!r}")
    lines = [header] if header else []
    by = defaultdict(list)
    for r in rows:
        by[(r["resolver"], r["profile"])].append(r)
    resolvers = sorted({r["resolver"] for r in rows})
    profiles = sorted({r["profile"] for r in rows})
    lines += ["## Mean and 95 % CI per resolver and user profile", ""]
    cols = list(KEY_METRICS)
    lines.append("| resolver | profile | n | " + " | ".join(
        f"{KEY_METRICS[c][0]} [{KEY_METRICS[c][1]}]" for c in cols) + " |")
    lines.append("|---|---|---|" + "---|" * len(cols))
    for res in resolvers:
        for prof in profiles:
            group = by.get((res, prof), [])
            if not group:
                continue
            cells = []
            for c in cols:
                mc = mean_ci(_values(group, c))
                cells.append("–" if mc is None else f"{_fmt(mc[0])} [{_fmt(mc[1])}, {_fmt(mc[2])}]")
            lines.append(f"| {res} | {prof} | {len(group)} | " + " | ".join(cells) + " |")
    lines += ["", f"## Each resolver paired against {baseline} (same operator, user, task and seed)", "",
              "Δ = resolver − baseline; CI: 95 % t-interval of the mean difference; p: Wilcoxon "
              "signed-rank test; d_z: mean(Δ) / sd(Δ).", "",
              "| resolver | profile | metric | n | mean Δ [95 % CI] | p | d_z |",
              "|---|---|---|---|---|---|---|"]
    base = {(r["operator"], r["profile"], r["user"], r["task"], r["seed"]): r
            for r in rows if r["resolver"] == baseline}
    for res in resolvers:
        if res == baseline:
            continue
        for prof in [*profiles, "all"]:
            mine = [r for r in rows if r["resolver"] == res and (prof == "all" or r["profile"] == prof)]
            pairs = [(r, base[k]) for r in mine
                     if (k := (r["operator"], r["profile"], r["user"], r["task"], r["seed"])) in base]
            if not pairs:
                continue
            for c in ("platform_path", "tracking_rms", "effort_impulse", "completion_time"):
                a = _values([p[0] for p in pairs], c)
                b = _values([p[1] for p in pairs], c)
                pr = paired(a, b)
                if pr is None:
                    continue
                lines.append(f"| {res} | {prof} | {KEY_METRICS[c][0]} [{KEY_METRICS[c][1]}] | "
                             f"{int(pr['n'])} | {_fmt(pr['mean'])} [{_fmt(pr['lo'])}, {_fmt(pr['hi'])}] "
                             f"| {pr['p']:.2g} | {_fmt(pr['dz'])} |")
    learned = [r for r in rows if r.get("trained_under")]
    if learned:
        lines += transfer_table(learned)
    return "\n".join(lines) + "\n"


def box_plots(rows: list[dict[str, str]], path: str | PathLike[str],
              metrics: tuple[str, ...] = ("platform_path", "tracking_rms", "effort_impulse",
                                          "completion_time")) -> Path:
    """One box plot per key metric, grouped by profile, one box per resolver."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not isinstance(metrics, list | tuple) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise InvalidTypeError(f"metrics must be a non-empty tuple of column names, got {metrics!r}")
    rows = check_rows("rows", rows, ("resolver", "profile", *metrics))
    if not rows:
        raise InvalidParameterError("rows is empty: there is nothing to plot")
    path = check_path("path", path)

    resolvers = sorted({r["resolver"] for r in rows})
    profiles = sorted({r["profile"] for r in rows})
    fig = Figure(figsize=(4.2 * len(metrics), 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    width = 0.8 / max(len(resolvers), 1)
    colours = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "k"]
    for ax, metric in zip(axes, metrics, strict=True):
        for i, res in enumerate(resolvers):
            data, pos = [], []
            for j, prof in enumerate(profiles):
                x = _values([r for r in rows if r["resolver"] == res and r["profile"] == prof], metric)
                x = x[np.isfinite(x)]
                if x.size:
                    data.append(x)
                    pos.append(j + (i - (len(resolvers) - 1) / 2) * width)
            if data:
                bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True,
                                manage_ticks=False)
                for box in bp["boxes"]:
                    box.set_facecolor(colours[i % len(colours)])
                    box.set_alpha(0.5)
                ax.plot([], [], color=colours[i % len(colours)], label=res, linewidth=6, alpha=0.5)
        ax.set_xticks(range(len(profiles)), profiles, rotation=30)
        ax.set_title(f"{KEY_METRICS[metric][0]} [{KEY_METRICS[metric][1]}]", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend()
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=120)
    return p


def velocity_scatter(episode_paths: list[Path], path: str | PathLike[str]) -> Path | None:
    """Figure 6-style scatter: |q̇_i| against m per joint (rows), one column per resolver."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mm_phri_env.episode_log import EpisodeLog

    if not isinstance(episode_paths, list | tuple):
        raise InvalidTypeError(f"episode_paths must be a list of paths, got {episode_paths!r:.80}")
    episode_paths = [check_path("episode_paths entry", p) for p in episode_paths]
    path = check_path("path", path)
    logs: dict[str, list[Any]] = defaultdict(list)
    for ep in episode_paths:
        log = EpisodeLog.load(ep)
        logs[str(log.meta["resolver"])].append(log)
    if not logs:
        return None
    resolvers = sorted(logs)
    names = logs[resolvers[0]][0].meta["joint_names"]
    fig = Figure(figsize=(3.0 * len(resolvers) + 0.5, 1.6 * len(names) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(names), len(resolvers), sharex=True, sharey="row", squeeze=False)
    for c, res in enumerate(resolvers):
        m = np.concatenate([lg.manipulability for lg in logs[res]])
        qd = np.abs(np.concatenate([lg.qdot for lg in logs[res]]))
        for j, name in enumerate(names):
            ax = axes[j, c]
            ax.scatter(m, qd[:, j], s=3, alpha=0.1, edgecolors="none", rasterized=True,
                       color="tab:orange" if j < logs[res][0].n_platform else "k")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_title(res)
            if c == 0:
                ax.set_ylabel(f"|q̇| {name}", fontsize=8)
        axes[-1, c].set_xlabel("manipulability m")
    fig.suptitle("Joint speed against manipulability (the saved episodes of the study)")
    p = Path(path)
    fig.savefig(p, dpi=120)
    return p
