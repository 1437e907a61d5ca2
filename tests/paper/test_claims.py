"""Claims C1–C4 of the paper, from runs of this test's own through env.step.

Each test runs the documented set-up (PlanarMM-v0 defaults, paper-rectangle, the trajectory
operator) and pins what was measured: C1 and C2 hold; C3 and C4 do not, for the causes written into
claims.json (C3: Experiment 2 never takes the arm below m = 1.5; C4: dynamic weights raise m in both
halves). If a change to the library flips a verdict, these tests say so.
"""

import numpy as np
import pytest

from agents import TrajectoryOperator
from mm_phri_env.paper.claims import evaluate_claims
from mm_phri_env.paper.runs import PAPER_METHODS, run_method


@pytest.fixture(scope="module")
def runs():
    return {m: run_method(m, TrajectoryOperator()) for m in PAPER_METHODS}


@pytest.fixture(scope="module")
def logs(runs):
    return {m: r.log for m, r in runs.items()}


@pytest.fixture(scope="module")
def claims(logs):
    return evaluate_claims(logs)


def test_runs_complete_the_path(runs, logs):
    for run in runs.values():
        assert run.outcome["is_success"] and not run.outcome["unrecoverable"], run.outcome
    for log in logs.values():
        assert log.segment[-1] == 9  # reached the last segment
        # followed the path; the lagging platform costs centimetres (see the next test)
        assert np.abs(log.ee[:, :2] - log.reference[:, :2]).max() < 0.2
        assert np.isfinite(log.qdot).all()


def test_c1_platform_barely_moves_on_the_first_rectangle_under_pg(claims):
    c = claims["C1"]
    assert c["holds"], c["note"]
    m = c["measured"]
    assert m["P1_pg_exp1_over_P1_mpp"] < 0.25  # measured 0.14
    assert m["P1_mpp"] > 3.0  # MPP drives the platform ~3.8 m while the arm could do it all
    assert m["P2_pg_exp1_over_P1_pg_exp1"] > 3.0  # measured 9.5: the platform carries part 2


def test_c2_platform_speed_rises_as_m_falls(claims):
    c = claims["C2"]
    assert c["holds"], c["note"]
    m = c["measured"]
    assert m["spearman_rho_m_platform_speed"] < -0.5  # measured -0.75
    assert m["m_star_peak_arm_speed_bin"] >= 1.0
    assert m["arm_speed_lowest_over_peak"] < 0.5  # measured 0.23


def test_c3_does_not_hold_because_exp2_never_nears_a_singularity(claims):
    c = claims["C3"]
    m = c["measured"]
    assert c["checks"]["a"]  # Experiment 2 does use the platform more at high m ...
    assert m["mean_platform_speed_high_m_pg_exp2"] > 1.5 * m["mean_platform_speed_high_m_pg_exp1"]
    assert not c["checks"]["b"] and not c["holds"]  # ... but its peaks are not below m = 1
    assert m["m_min_pg_exp2"] > 1.4  # measured 1.52: there are no samples below m = 1 at all
    assert "never reached m < 1" in c["note"]


def test_c4_does_not_hold_dynamic_weights_help_in_both_halves(claims):
    c = claims["C4"]
    m = c["measured"]
    assert not c["checks"]["a"] and not c["holds"]
    assert m["mean_m_first_half_dynamic"] > m["mean_m_first_half_simple"]  # 1.91 vs 1.81
    assert c["checks"]["b"]  # the second-half part of the claim does hold
    assert m["fraction_second_half_dynamic_above_simple"] > 0.5
    assert m["mean_null_space_speed_first_half_dynamic"] > 10 * m[
        "mean_null_space_speed_first_half_simple"]


def test_platform_lag_shows_up_as_tracking_error_on_the_first_rectangle(logs):
    """The reason the method exists: the lagging base turns platform use into end-effector error."""
    err = {}
    for name in ("mpp", "pg-exp1"):
        log = logs[name]
        e = np.linalg.norm(log.ee[:, :2] - log.reference[:, :2], axis=1)
        err[name] = e[log.segment_mask([0, 1, 2, 3])].mean()
    assert err["pg-exp1"] < 0.5 * err["mpp"], err  # measured 5.0 mm against 20 mm
