"""Claims C5 and C6 of the paper's physical experiment, from runs on MobileUR10e-v0.

The documented set-up: MobileUR10e-v0 defaults (swerve base, Table 3 admittance), the
edge-and-back push, the trajectory operator. Measured and pinned: C6 holds; C5 holds for the
platform and the elbow joints but not for the shoulder pan and the wrists, which on a straight
radial push with the orientation held have nothing to do near the singularity.
"""

import numpy as np
import pytest

from agents import TrajectoryOperator
from mm_phri_env.paper.claims import evaluate_physical_claims
from mm_phri_env.paper.figures import figure8_physical
from mm_phri_env.paper.runs import PHYSICAL_METHODS, UR10E_ENV_ID, run_method


@pytest.fixture(scope="module")
def runs():
    return {m: run_method(m, TrajectoryOperator(), env_id=UR10E_ENV_ID) for m in PHYSICAL_METHODS}


@pytest.fixture(scope="module")
def claims(runs):
    return evaluate_physical_claims({m: r.log for m, r in runs.items()})


def test_runs_complete_the_push(runs):
    for run in runs.values():
        assert run.outcome["is_success"] and not run.outcome["unrecoverable"], run.outcome
        log = run.log
        assert np.linalg.norm(log.ee[:, :3] - log.reference[:, :3], axis=1).max() < 0.01
    # PG lets the arm stretch towards the elbow singularity before the platform takes over; MPP
    # moves the platform all along and the arm never leaves its home manipulability
    assert runs["pg-physical"].log.m.min() < 0.6 * runs["mpp"].log.m.min()


def test_c5_platform_and_elbow_follow_the_paper_pan_and_wrists_do_not(claims):
    c = claims["C5"]
    m = c["measured"]
    assert c["checks"]["a"] and m["spearman_rho_m_platform_speed"] < -0.5  # measured -0.71
    assert c["checks"]["b_shoulder_lift"] and c["checks"]["b_elbow"]
    assert m["elbow_lowest_over_peak"] < 0.05  # measured 0.014: the elbow nearly stops
    assert not c["checks"]["c_shoulder_pan"] and not c["checks"]["c_wrist_3"]
    assert not c["holds"] and "radial push" in c["note"]


def test_c6_mpp_always_uses_the_platform_and_pg_has_no_jumps(claims):
    c = claims["C6"]
    assert c["holds"], c["note"]
    m = c["measured"]
    assert m["mpp_fraction_platform_moving"] > 0.95  # measured 0.997
    assert m["pg_max_jump_over_peak"] < 0.05  # measured 0.020


def test_figure8_draws_every_joint(runs, tmp_path):
    fig = figure8_physical(runs["pg-physical"].log, tmp_path / "f8.png")
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 8 and (tmp_path / "f8.png").stat().st_size > 10_000
