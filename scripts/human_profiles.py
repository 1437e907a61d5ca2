"""How each synthetic user profile fares on a task under MPP and PG, as a table and as plots.

    python scripts/human_profiles.py --users 5 --out results/profiles.md
    python scripts/human_profiles.py --env mm_phri_env/MobileUR10e-v0 --plots results/profiles

Draws ``--users`` people per profile (``expert``, ``novice``, ``elderly``, ``impaired``; seed
``--seed``), lets each push the robot along ``--task`` (scripted operator, the env's defaults and
its own time limit) with each resolver, and prints a Markdown table per profile and resolver: the
share of users who complete the task, their completion time, their path error (RMS of
``info["path_error"]``, the distance from the intended path), the mean force while the end
effector moves, the share of steps with the force at the person's ceiling (≥ 98 % of
``max_force``) and the 99.9th percentile of the force's change between consecutive steps.
Also per profile: the share of reaches whose speed is bell-shaped (peak / mean 1.6–2.1), the
tremor's amplitude in the applied force and how far its band stands above its neighbours, and
the median overshoot of the path's farthest point; ``--trials K`` runs every user on K env seeds
and reports each one's completion-time coefficient of variation.
``--plots DIR`` writes, per profile, the first user's force, end-effector speed, path and applied
force spectrum (``DIR/<profile>.png``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import mm_phri_env  # noqa: F401  (registers the environments)
from agents import PROFILES, ScriptedOperator, sample_population
from agents.measures import overshoot, peak_over_mean_speed, tremor_band
from mm_phri_env.envs import episode_info

RESOLVERS = {"mm_phri_env/PlanarMM-v0": ("mpp", "pg-exp1"),
             "mm_phri_env/MobileUR10e-v0": ("mpp", "pg-physical")}


def episode(user, env_id: str, task: str, resolver: str, seed: int,
            task_kwargs: dict | None = None) -> dict:
    """One user on ``task``: the summary numbers and the per-step traces."""
    env = gym.make(env_id, resolver=resolver, task=task, task_kwargs=task_kwargs or {})
    obs, info = env.reset(seed=seed)
    info = episode_info(env, info)
    dt = float(info["control_dt"])
    op = ScriptedOperator(user)
    op.reset(info, np.random.default_rng(seed))
    d = 2 if info["wrench_scale"].shape[0] == 3 else 3
    errors, forces, speeds, points, reach = [], [], [], [], []
    path = np.asarray(info["reference"]["pose"])[:, :d]
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(op.act(obs, info))
        errors.append(info["path_error"])
        forces.append(op.last_force[:d].copy())
        speeds.append(float(np.linalg.norm(info["ee_velocity"][:d])))
        points.append(info["ee_pose"][:d].copy())
        reach.append(int(op.planner.k[0]))
        done = term or trunc
    env.close()
    e, f, v = np.asarray(errors), np.asarray(forces), np.asarray(speeds)
    norm = np.linalg.norm(f, axis=1)
    jump = np.abs(np.diff(f, axis=0)).max(axis=1)
    band, ratio = tremor_band(f, dt, user.tremor_frequency)
    pts = np.asarray(points)
    return {"success": float(info["is_success"]), "time": len(e) * dt, "dt": dt,
            "rms": float(np.sqrt(np.mean(e**2))), "moving_force": float(norm[v > 0.02].mean()),
            "ceiling": float(np.mean(norm >= 0.98 * user.max_force)),
            "jump999": float(np.quantile(jump, 0.999)), "bell": peak_over_mean_speed(v, np.asarray(reach)),
            "tremor": band, "tremor_ratio": ratio, "overshoot": overshoot(pts, path),
            "final_speed": float(v[-1]), "force": f, "speed": v, "points": pts, "path": path,
            "user": user}


def plot(profile: str, res: dict, path: Path) -> None:
    """Force, speed, path and force spectrum of one episode, on one figure."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7), layout="constrained")
    ax = fig.subplots(2, 2)
    t = np.arange(res["force"].shape[0]) * res["dt"]
    norm = np.linalg.norm(res["force"], axis=1)
    ax[0, 0].plot(t, norm, lw=0.8)
    ax[0, 0].axhline(res["user"].max_force, color="r", ls="--", lw=1, label="max_force")
    ax[0, 0].axhspan(10, 30, color="g", alpha=0.1, label="10–30 N (Sawers et al. 2017)")
    ax[0, 0].set(xlabel="time [s]", ylabel="|F| [N]", title="applied force")
    ax[0, 0].legend(loc="upper right", fontsize=8)
    ax[0, 1].plot(t, res["speed"], lw=0.8)
    ax[0, 1].set(xlabel="time [s]", ylabel="speed [m/s]", title="end-effector speed")
    ax[1, 0].plot(res["path"][:, 0], res["path"][:, 1], color="0.6", lw=2, label="task path")
    ax[1, 0].plot(res["points"][:, 0], res["points"][:, 1], lw=0.8, label="end effector")
    ax[1, 0].set(xlabel="x [m]", ylabel="y [m]", title="path (top view)")
    lo, hi = res["path"][:, 1].min(), res["path"][:, 1].max()
    if hi - lo < 0.2:  # a straight push: show its sideways error at a readable scale
        mid = 0.5 * (lo + hi)
        ax[1, 0].set_ylim(mid - 0.1, mid + 0.1)
    ax[1, 0].legend(fontsize=8)
    from scipy.signal import welch

    n = min(res["force"].shape[0], round(10.0 / res["dt"]))
    hz, psd = welch(res["force"], fs=1.0 / res["dt"], nperseg=n, axis=0, detrend="linear")
    ax[1, 1].semilogy(hz[1:], psd.sum(axis=1)[1:], lw=0.8)
    f0 = res["user"].tremor_frequency
    ax[1, 1].axvspan(f0 - 1, f0 + 1, color="orange", alpha=0.25, label=f"tremor band {f0:.1f} ± 1 Hz")
    for lo in (f0 - 3, f0 + 1):
        ax[1, 1].axvspan(lo, lo + 2, color="0.5", alpha=0.12)
    ax[1, 1].set(xlabel="frequency [Hz]", ylabel="PSD of F, summed over axes [N²/Hz]",
                 title=f"applied force spectrum (band / neighbours {res['tremor_ratio']:.1f}×)",
                 xlim=(0, 20))
    ax[1, 1].legend(fontsize=8)
    fig.suptitle(f"{profile}: success {bool(res['success'])}, {res['time']:.1f} s")
    fig.savefig(path, dpi=90)


def main(argv: list[str] | None = None) -> None:
    """Run every profile × resolver and print (and optionally write) the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--users", type=int, default=5, help="people per profile")
    parser.add_argument("--seed", type=int, default=0, help="seed of the populations")
    parser.add_argument("--env", default="mm_phri_env/PlanarMM-v0", choices=sorted(RESOLVERS))
    parser.add_argument("--task", default=None, help="task (default: the env's paper task)")
    parser.add_argument("--trials", type=int, default=1,
                        help="env seeds per user (> 1 also reports each user's completion-time CV)")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    parser.add_argument("--plots", type=Path, default=None, help="write per-profile plots here")
    args = parser.parse_args(argv)
    if args.users < 1 or args.trials < 1:
        parser.error(f"--users and --trials must be >= 1, got {args.users} and {args.trials}")
    task = args.task or ("paper-rectangle" if "Planar" in args.env else "edge-and-back")
    resolvers = RESOLVERS[args.env]
    jobs = [(p, r, u, i, t) for p in PROFILES
            for i, u in enumerate(sample_population(args.users, args.seed, p))
            for r in resolvers for t in range(args.trials)]
    results: dict[tuple[str, str], list[dict]] = {}
    for profile, resolver, user, i, trial in tqdm(jobs, desc="episodes"):
        res = episode(user, args.env, task, resolver, args.seed + i + 1000 * trial)
        res["index"] = i
        results.setdefault((profile, resolver), []).append(res)
        if args.plots is not None and i == 0 and trial == 0 and resolver == resolvers[-1]:
            args.plots.mkdir(parents=True, exist_ok=True)
            plot(profile, res, args.plots / f"{profile}.png")
    print(table(results, args, task))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table(results, args, task), encoding="utf-8")


def table(results: dict[tuple[str, str], list[dict]], args: argparse.Namespace, task: str) -> str:
    """The Markdown table: one row per profile and resolver."""
    lines = [f"`{args.env}`, `{task}`, scripted operator, {args.users} users per profile "
             f"(population seed {args.seed}) × {args.trials} env seed(s), the env's defaults and "
             "time limit. Force while moving: mean over users; at the ceiling and 99.9 % of "
             "abs(ΔF): the worst user; bell: the share of reaches with peak / mean speed in "
             "1.6–2.1; tremor: amplitude in the applied force (mean, range) and the lowest "
             "band-over-neighbours ratio; overshoot: the median; CV: the mean over users of the "
             "completion time's coefficient of variation across env seeds.", "",
             "| profile | resolver | success | completion time [s] | CV [%] | path error RMS [mm] | "
             "force while moving [N] | at the ceiling [%] | 99.9 % of abs(ΔF) [N] | bell [%] | "
             "tremor [N] | tremor ratio | overshoot [mm] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (profile, resolver), res in results.items():
        s = np.array([r["success"] for r in res])
        t = np.array([r["time"] for r in res if r["success"]])
        col = {k: np.array([r[k] for r in res])
               for k in ("rms", "moving_force", "ceiling", "jump999", "tremor", "tremor_ratio",
                         "overshoot")}
        bells = np.concatenate([r["bell"] for r in res])
        in_band = f"{np.mean((bells >= 1.6) & (bells <= 2.1)) * 100:.0f}" if bells.size else "–"
        cvs = []
        for i in sorted({r["index"] for r in res}):
            times = [r["time"] for r in res if r["index"] == i]
            if len(times) > 1:
                cvs.append(np.std(times, ddof=1) / np.mean(times) * 100)
        cv = f"{np.mean(cvs):.1f}" if cvs else "–"
        time_text = f"{t.mean():.1f} ± {t.std():.1f}" if t.size else "–"
        lines.append(f"| {profile} | {resolver} | {int(s.sum())}/{s.size} | {time_text} | {cv} | "
                     f"{col['rms'].mean() * 1e3:.1f} | {col['moving_force'].mean():.1f} | "
                     f"{col['ceiling'].max() * 100:.2f} | {col['jump999'].max():.2f} | "
                     f"{in_band} | {col['tremor'].mean():.2f} ({col['tremor'].min():.2f}–"
                     f"{col['tremor'].max():.2f}) | {col['tremor_ratio'].min():.1f} | "
                     f"{np.median(col['overshoot']) * 1e3:.0f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
