"""Reproduce the paper's study: Figures 2, 4, 6, 7, 8 and claims C1–C6 as claims.json.

    python scripts/reproduce_paper.py --out results

Runs MPP, Experiment 1, Experiment 2 and Experiment 3 (simple and dynamic secondary weights) on the
paper's path in ``mm_phri_env/PlanarMM-v0``, and MPP and the physical preset on ``edge-and-back``
in ``mm_phri_env/MobileUR10e-v0`` (swerve base), each pushed by the trajectory-following operator
through ``env.step``; then repeats the planar runs for every start × base model of the sensitivity
table, and writes into ``--out``:

* ``figure2_activation.png``  γ against m for the four Table 1 presets
* ``figure4_snapshots.png``   MuJoCo frames at steps 0, 250, 500 for MPP and Experiment 1
* ``figure6_velocities.png``  |q̇_i| against m per joint for MPP, Experiments 1 and 2
* ``figure7_manipulability.png``  m over time, Experiment 3 simple against dynamic
* ``figure8_physical.png``    |q̇_i| against m for the UR10e's platform and arm joints (physical preset)
* ``claims.json`` (and ``claims.md``)  per claim: criterion, measured numbers, holds or not,
  the likely cause where not; plus each method's end-effector tracking error, how each run
  ended (steps, success), and the C1–C4 sensitivity table over start × base model
* ``logs/<method>.npz``, ``logs/ur10e/<method>.npz``  the episode logs behind all of it
  (``mm_phri_env.episode_log.EpisodeLog``; ``mm_phri_env.paper.load_logs`` reads them back)
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from tqdm import tqdm

from agents import TrajectoryOperator
from mm_phri_env.paper.claims import (
    claims_markdown,
    evaluate_claims,
    evaluate_physical_claims,
    write_claims_json,
)
from mm_phri_env.paper.figures import (
    figure2_activation,
    figure4_snapshots,
    figure6_velocities,
    figure7_manipulability,
    figure8_physical,
)
from mm_phri_env.paper.logs import FIRST_RECTANGLE, save_logs
from mm_phri_env.paper.runs import PAPER_METHODS, PHYSICAL_METHODS, UR10E_ENV_ID, run_method
from mm_phri_env.paper.sensitivity import (
    PAPER_MPP_DISPLACEMENT_250,
    sensitivity_markdown,
    sensitivity_table,
)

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
    # the physical experiment: the UR10e dragged out to its elbow singularity and back
    ur_logs, ur_outcomes = {}, {}
    for method in tqdm(PHYSICAL_METHODS, desc="UR10e runs"):
        run = run_method(method, TrajectoryOperator(), seed=args.seed, env_id=UR10E_ENV_ID)
        ur_logs[method], ur_outcomes[method] = run.log, run.outcome
    save_logs(ur_logs, out / "logs" / "ur10e")
    figure8_physical(ur_logs["pg-physical"], out / "figure8_physical.png")
    claims.update(evaluate_physical_claims(ur_logs))
    claims["runs_ur10e"] = ur_outcomes
    claims["tracking_error_ur10e"] = {
        name: {"mean": float(e.mean()), "max": float(e.max())}
        for name, log in ur_logs.items()
        for e in [np.linalg.norm(log.ee[:, :3] - log.reference[:, :3], axis=1)]}
    # how C1–C4 move with the start, which the paper does not give, and the base model
    cells = sensitivity_table(TrajectoryOperator, seed=args.seed)
    claims["sensitivity"] = {
        "cells": [{k: v for k, v in c.items() if k != "claims"}
                  | {"verdicts": {n: e["holds"] for n, e in c["claims"].items()},
                     "measured": {n: e["measured"] for n, e in c["claims"].items()}}
                  for c in cells],
        "paper_mpp_displacement_250": PAPER_MPP_DISPLACEMENT_250,
    }
    write_claims_json(claims, out / "claims.json")
    verdicts = {k: v for k, v in claims.items() if k.startswith("C")}
    table = sensitivity_markdown(cells)
    (out / "claims.md").write_text(claims_markdown(verdicts) + "\n## C1–C4 by start and base model\n\n"
                                   + table)
    print(claims_markdown(verdicts))
    print(table)
    print("end-effector tracking error [mm] (the lagging platform's cost):")
    for name, e in claims["tracking_error"].items():
        print(f"  {name:16s} first rectangle {1e3 * e['mean_first_rectangle']:5.1f}, "
              f"rest {1e3 * e['mean_rest']:5.1f}, max {1e3 * e['max']:5.1f}")
    for name, o in (outcomes | {f"ur10e {k}": v for k, v in ur_outcomes.items()}).items():
        if not o["is_success"]:
            print(f"warning: the {name} run did not complete the path: {o}")
    print(f"wrote figures, claims.json and logs to {out}/")


if __name__ == "__main__":
    main()
