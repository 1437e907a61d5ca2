"""Reproduce the paper's simulation study: Figures 2, 4, 6, 7 and claims C1–C4 as claims.json.

    python scripts/reproduce_paper.py --out results

Runs MPP, Experiment 1, Experiment 2 and Experiment 3 (simple and dynamic secondary weights) on the
paper's path in ``mm_phri_env/PlanarMM-v0``, each pushed by the trajectory-following operator
through ``env.step``, then writes into ``--out``:

* ``figure2_activation.png``  γ against m for the four Table 1 presets
* ``figure4_snapshots.png``   MuJoCo frames at steps 0, 250, 500 for MPP and Experiment 1
* ``figure6_velocities.png``  |q̇_i| against m per joint for MPP, Experiments 1 and 2
* ``figure7_manipulability.png``  m over time, Experiment 3 simple against dynamic
* ``claims.json`` (and ``claims.md``)  per claim: criterion, measured numbers, holds or not,
  the likely cause where not; plus each method's end-effector tracking error and how each run
  ended (steps, success)
* ``logs/<method>.npz``        the per-step logs behind all of it
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from tqdm import tqdm

from agents import TrajectoryOperator
from mm_phri_env.paper.claims import claims_markdown, evaluate_claims, write_claims_json
from mm_phri_env.paper.figures import (
    figure2_activation,
    figure4_snapshots,
    figure6_velocities,
    figure7_manipulability,
)
from mm_phri_env.paper.logs import FIRST_RECTANGLE, save_logs
from mm_phri_env.paper.runs import PAPER_METHODS, run_method

SNAPSHOT_STEPS = (0, 250, 500)


def tracking_errors(logs: dict) -> dict:
    """Per method: mean position error [m] on the first rectangle and on the rest, and the max."""
    out = {}
    for name, log in logs.items():
        e = np.linalg.norm(log.ee[:, :2] - log.reference[:, :2], axis=1)
        first = log.segment_mask(FIRST_RECTANGLE)
        out[name] = {"mean_first_rectangle": float(e[first].mean()),
                     "mean_rest": float(e[~first].mean()), "max": float(e.max())}
    return out


def main(argv: list[str] | None = None) -> None:
    """Run the five simulations and write the figures and claims."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="seed of env.reset")
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    logs, frames, outcomes = {}, {}, {}
    for method in tqdm(PAPER_METHODS, desc="paper runs"):
        snaps = SNAPSHOT_STEPS if method in ("mpp", "pg-exp1") else ()
        run = run_method(method, TrajectoryOperator(), seed=args.seed, snapshot_steps=snaps)
        logs[method] = run.log
        outcomes[method] = run.outcome
        if run.frames:
            frames[method] = [run.frames[s] for s in SNAPSHOT_STEPS]
    save_logs(logs, out / "logs")
    figure2_activation(out / "figure2_activation.png")
    figure4_snapshots(frames, list(SNAPSHOT_STEPS), out / "figure4_snapshots.png")
    figure6_velocities(logs, out / "figure6_velocities.png")
    figure7_manipulability(logs["pg-exp3-simple"], logs["pg-exp3-dynamic"],
                           out / "figure7_manipulability.png")
    claims = evaluate_claims(logs)
    claims["tracking_error"] = tracking_errors(logs)
    claims["runs"] = outcomes
    write_claims_json(claims, out / "claims.json")
    verdicts = {k: v for k, v in claims.items() if k.startswith("C")}
    (out / "claims.md").write_text(claims_markdown(verdicts))
    print(claims_markdown(verdicts))
    print("end-effector tracking error [mm] (the lagging platform's cost):")
    for name, e in claims["tracking_error"].items():
        print(f"  {name:16s} first rectangle {1e3 * e['mean_first_rectangle']:5.1f}, "
              f"rest {1e3 * e['mean_rest']:5.1f}, max {1e3 * e['max']:5.1f}")
    for name, o in outcomes.items():
        if not o["is_success"]:
            print(f"warning: the {name} run did not complete the path: {o}")
    print(f"wrote figures, claims.json and logs to {out}/")


if __name__ == "__main__":
    main()
