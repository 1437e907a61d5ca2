"""Drive the paper's planar robot around the paper's rectangles with MPP and with PG Experiment 1.

    python scripts/demo.py

The ideal operator pushes the end effector through the Table 3 admittance along the 11-point path
(trapezoidal segments, orientation held); the resolver turns the admittance's velocity into joint
velocities, integrated exactly by the kinematic plant (``plant="kinematic"``, the paper's own
set-up, through the environment's one data path). Prints how far the platform and each arm joint
moved, on the first rectangle (inside the arm's reach) and on the rest of the path.
"""

from __future__ import annotations

import argparse

import numpy as np

import mm_phri_env  # noqa: F401  (registers the environments)
from agents import TrajectoryOperator
from mm_phri_env.paper.logs import FIRST_RECTANGLE
from mm_phri_env.paper.runs import run_method


def main(argv: list[str] | None = None) -> None:
    """Run the demo and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--control-dt", type=float, default=0.01, help="control period [s]")
    args = parser.parse_args(argv)
    env_kwargs = {"plant": "kinematic", "base_model": "ideal", "control_dt": args.control_dt,
                  "sim_dt": args.control_dt}
    print(f"paper path, kinematic plant, control period {args.control_dt} s\n")
    print("| resolver | platform path, 1st rectangle [m] | platform path, rest [m] "
          "| arm joint travel R1, R2, R3 [rad] | max position error [mm] |")
    print("|---|---|---|---|---|")
    for name in ("mpp", "pg-exp1"):
        log = run_method(name, TrajectoryOperator(), env_kwargs=env_kwargs).log
        first = log.segment_mask(FIRST_RECTANGLE)
        arm = np.abs(np.diff(log.q[:, 2:], axis=0)).sum(axis=0)
        err = 1e3 * np.abs(log.ee[:, :2] - log.reference[:, :2]).max()
        print(f"| {name} | {log.platform_path(first):.2f} | {log.platform_path(~first):.2f} | "
              f"{', '.join(f'{a:.2f}' for a in arm)} | {err:.1f} |")


if __name__ == "__main__":
    main()
