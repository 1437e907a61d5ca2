"""Drive the paper's planar robot around the paper's rectangles with MPP and with PG Experiment 1.

    python scripts/demo.py

A simulated operator pushes the end effector through the Table 3 admittance along the 11-point path
(trapezoidal segments, orientation held); the resolver turns the admittance's velocity into joint
velocities, integrated kinematically. Prints how far the platform and each arm joint moved, on the
first rectangle (inside the arm's reach) and on the rest of the path.
"""

from __future__ import annotations

import argparse

import numpy as np

from mm_phri_env.kinematics import planar_2p3r
from mm_phri_env.kinematics.planar_ik import planar_arm_ik
from mm_phri_env.redundancy import make_resolver
from mm_phri_env.rollout import kinematic_rollout
from mm_phri_env.tasks import PAPER_WAYPOINTS, paper_rectangle


def main(argv: list[str] | None = None) -> None:
    """Run the demo and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dt", type=float, default=0.01, help="control period [s]")
    args = parser.parse_args(argv)
    robot = planar_2p3r()
    phi0 = np.pi / 2
    q0 = planar_arm_ik(robot, PAPER_WAYPOINTS[0], phi0)
    ref = paper_rectangle(args.dt, phi0)
    first = int(np.searchsorted(ref.segment, 4))  # samples of the first rectangle
    print(f"paper path: {len(PAPER_WAYPOINTS)} points, {ref.t[-1]:.1f} s at dt = {args.dt} s\n")
    print("| resolver | platform path, 1st rectangle [m] | platform path, rest [m] "
          "| arm joint travel R1, R2, R3 [rad] | max position error [mm] |")
    print("|---|---|---|---|---|")
    for name in ("mpp", "pg-exp1"):
        ro = kinematic_rollout(robot, make_resolver(name, robot), ref, q0, args.dt)
        step = np.linalg.norm(np.diff(ro.q[:, :2], axis=0), axis=1)
        arm = np.abs(np.diff(ro.q[:, 2:], axis=0)).sum(axis=0)
        err = 1e3 * np.abs(ro.ee[:, :2] - ref.pose[:, :2]).max()
        print(f"| {name} | {step[:first].sum():.2f} | {step[first:].sum():.2f} | "
              f"{', '.join(f'{a:.2f}' for a in arm)} | {err:.1f} |")


if __name__ == "__main__":
    main()
