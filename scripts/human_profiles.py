"""How each synthetic user profile fares on the paper's path under MPP and PG Experiment 1.

    python scripts/human_profiles.py --users 5 --out results/profiles.md

Draws ``--users`` people per profile (``expert``, ``novice``, ``elderly``, ``impaired``; seed
``--seed``), lets each push the planar robot along ``paper-rectangle`` (scripted operator, default
lagged base) with each resolver, and prints a Markdown table per profile and resolver: the share of
users who complete the path, their completion time, and their tracking error: the RMS and the
maximum of ``info["path_error"]``, the distance from the intended path (not from the sample due by
the path's own clock, which a person at its own pace is not aiming at). Episodes may last up to
``--max-seconds`` (150 s by default; the env's own limit, 50 s, is too short for the slower
profiles).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import mm_phri_env  # noqa: F401  (registers the environments)
from agents import PROFILES, ScriptedOperator, sample_population

RESOLVERS = ("mpp", "pg-exp1")


def episode(user, resolver: str, seed: int, max_seconds: float) -> dict[str, float]:
    """One user on paper-rectangle: success, completion time [s], path error RMS and max [m]."""
    env = gym.make("mm_phri_env/PlanarMM-v0", resolver=resolver, task="paper-rectangle",
                   max_episode_steps=1)  # replaced below, once the control period is known
    control_dt = env.unwrapped.control_dt  # type: ignore[attr-defined]
    env = gym.make("mm_phri_env/PlanarMM-v0", resolver=resolver, task="paper-rectangle",
                   max_episode_steps=round(max_seconds / control_dt))
    obs, info = env.reset(seed=seed)
    op = ScriptedOperator(user)
    op.reset(info, np.random.default_rng(seed))
    errors = []
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(op.act(obs, info))
        errors.append(info["path_error"])
        done = term or trunc
    env.close()
    e = np.asarray(errors)
    return {"success": float(info["is_success"]), "time": len(e) * control_dt,
            "rms": float(np.sqrt(np.mean(e**2))), "max": float(e.max())}


def main(argv: list[str] | None = None) -> None:
    """Run every profile × resolver and print (and optionally write) the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--users", type=int, default=5, help="people per profile")
    parser.add_argument("--seed", type=int, default=0, help="seed of the populations")
    parser.add_argument("--max-seconds", type=float, default=150.0, help="episode time limit [s]")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(argv)
    rows = []
    jobs = [(p, r, u, i) for p in PROFILES for i, u in enumerate(sample_population(args.users, args.seed, p))
            for r in RESOLVERS]
    results: dict[tuple[str, str], list[dict[str, float]]] = {}
    for profile, resolver, user, i in tqdm(jobs, desc="episodes"):
        res = episode(user, resolver, args.seed + i, args.max_seconds)
        results.setdefault((profile, resolver), []).append(res)
    lines = [f"Paper path (`paper-rectangle`), scripted operator, {args.users} users per profile "
             f"(population seed {args.seed}), lagged base, time limit {args.max_seconds:g} s.",
             "", "| profile | resolver | success | completion time [s] | tracking error RMS [mm] "
             "| tracking error max [mm] |", "|---|---|---|---|---|---|"]
    for (profile, resolver), res in results.items():
        s = np.array([r["success"] for r in res])
        t = np.array([r["time"] for r in res if r["success"]])
        rms = np.array([r["rms"] for r in res]) * 1e3
        mx = np.array([r["max"] for r in res]) * 1e3
        time_text = f"{t.mean():.1f} ± {t.std():.1f}" if t.size else "–"
        lines.append(f"| {profile} | {resolver} | {int(s.sum())}/{s.size} | {time_text} | "
                     f"{rms.mean():.1f} ± {rms.std():.1f} | {mx.mean():.0f} ± {mx.std():.0f} |")
        rows.append((profile, resolver))
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
