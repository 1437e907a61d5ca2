"""The analysis layer (mm_phri_env.paper) on synthetic logs built so each claim holds or fails."""

import json
import math

import numpy as np
import pytest
from scipy.stats import spearmanr

from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    NonFiniteInputError,
    UnknownNameError,
)
from mm_phri_env.paper import (
    RunLog,
    claims_markdown,
    evaluate_claims,
    figure2_activation,
    figure4_snapshots,
    figure6_velocities,
    figure7_manipulability,
    half_masks,
    load_logs,
    load_npz,
    save_logs,
    write_claims_json,
)
from mm_phri_env.paper.claims import binned_means, m_at_peak_speed, spearman
from mm_phri_env.redundancy import PRESETS

DT = 0.01


def make_log(method, m, qdot, segment=None, t=None):
    """A log whose q integrates qdot exactly (q[k+1] = q[k] + qdot[k]·dt)."""
    m = np.asarray(m, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    n = m.size
    if segment is None:  # first 40 % of the steps on the first rectangle, the rest on segments 4..9
        n1 = int(0.4 * n)
        segment = np.concatenate([np.repeat(np.arange(4), -(-n1 // 4))[:n1],
                                  np.repeat(np.arange(4, 10), -(-(n - n1) // 6))[: n - n1]])
    q = np.vstack([np.zeros(5), np.cumsum(qdot * DT, axis=0)[:-1]])
    t = np.arange(n) * DT if t is None else t
    ee = np.column_stack([np.linspace(1, -1, n), np.full(n, 1.5), np.zeros(n)])
    return RunLog(method, t, m, np.clip(0.3 ** (m / 0.7), 0, 1), qdot, q, ee, ee + 0.01, segment)


def qdot_from(platform_speed, arm_speed):
    """Joint velocities with the given platform and arm speed norms (split over the joints)."""
    p = np.asarray(platform_speed, dtype=float)[:, None] * np.array([0.6, 0.8])
    a = np.asarray(arm_speed, dtype=float)[:, None] * np.array([2, 2, 1]) / 3.0
    return np.hstack([p, a])


def sweep(n=2000, hi=2.0, lo=0.2):
    return np.linspace(hi, lo, n)


def bump(m, centre, width=0.4):
    return np.exp(-(((m - centre) / width) ** 2))


# ----------------------------------------------------------------------------------------------- RunLog
def test_runlog_stores_read_only_copies_and_derived_quantities():
    qd = qdot_from(np.full(5, 0.5), np.full(5, 0.3))
    log = make_log("pg-exp1", np.linspace(1, 2, 5), qd, segment=[0, 0, 1, 4, 9])
    assert log.n_steps == 5 and log.segment.dtype == np.int64
    np.testing.assert_allclose(log.platform_speed, 0.5)
    np.testing.assert_allclose(log.arm_speed, 0.3)
    np.testing.assert_allclose(log.platform_path(), 4 * 0.5 * DT)
    # step k counts its own displacement q[k+1] - q[k]; the last step has none
    np.testing.assert_allclose(log.platform_path(log.segment_mask([0, 1, 2, 3])), 3 * 0.5 * DT)
    np.testing.assert_allclose(log.platform_path(log.segment_mask(9)), 0.0)
    assert log.platform_path(np.zeros(5, bool)) == 0.0
    with pytest.raises(ValueError):
        log.m[0] = 3.0
    with pytest.raises(InvalidShapeError):
        log.platform_path(np.ones(4, bool))
    short = log.truncated(2)
    assert short.n_steps == 2 and short.method == "pg-exp1"


def _fields(n=6):
    z1, z5, z3 = np.zeros(n), np.zeros((n, 5)), np.zeros((n, 3))
    return dict(method="mpp", t=np.arange(n) * DT, m=z1 + 1, gamma=z1, qdot=z5, q=z5, ee=z3,
                reference=z3, segment=np.zeros(n, int))


@pytest.mark.parametrize(
    ("change", "error"),
    [
        ({"qdot": np.zeros((6, 4))}, InvalidShapeError),
        ({"ee": np.zeros(6)}, InvalidShapeError),
        ({"m": np.zeros((6, 1))}, InvalidShapeError),
        ({"q": np.zeros((7, 5))}, InvalidShapeError),
        ({"gamma": np.zeros(5)}, InvalidShapeError),
        ({"t": np.zeros(0), "m": np.zeros(0)}, InvalidShapeError),
        ({"m": np.array([1, 1, np.nan, 1, 1, 1.0])}, NonFiniteInputError),
        ({"reference": np.full((6, 3), np.inf)}, NonFiniteInputError),
        ({"method": "pg-exp4"}, UnknownNameError),
        ({"segment": np.array([0, 1, 2, 3, 4, 10])}, InvalidParameterError),
        ({"segment": np.array([0, 1, 2, 3, 4, 4.5])}, InvalidParameterError),
        ({"t": np.array([0, 1, 2, 1, 4, 5.0])}, InvalidParameterError),
    ],
)
def test_runlog_validation(change, error):
    RunLog(**_fields())  # the unchanged fields are valid
    with pytest.raises(error):
        RunLog(**{**_fields(), **change})


def _episode(log):
    """An episode log holding ``log``'s arrays (zeros for what a run log does not keep)."""
    from mm_phri_env.episode_log import EpisodeLog

    T, n = log.qdot.shape
    z = np.zeros(T)
    arrays = {"t": log.t, "q": log.q, "qdot": log.qdot, "q_velocity": np.zeros((T, n)),
              "wrench": np.zeros((T, 3)), "sensed_wrench": np.zeros((T, 3)), "ee_pose": log.ee,
              "ee_velocity": np.zeros((T, 3)), "intended": log.reference, "segment": log.segment,
              "secondary": np.zeros((T, n)), "manipulability": log.m, "gamma": log.gamma,
              "reward": z, "path_error": z, "tracking_error": z}
    meta = {"control_dt": DT, "joint_names": list(log.joint_names), "n_platform": 2,
            "n_segments": 10, "resolver": log.method,
            "outcome": {"is_success": False, "unrecoverable": False, "truncated": True, "steps": T}}
    return EpisodeLog(arrays, {"progress": z}, meta)


def test_run_logs_are_saved_as_their_episode_logs(tmp_path):
    rng = np.random.default_rng(0)
    bare = make_log("pg-exp3-dynamic", rng.uniform(0, 2, 50), rng.normal(size=(50, 5)))
    log = RunLog.from_episode(_episode(bare), "pg-exp3-dynamic")
    written = save_logs({"pg-exp3-dynamic": log}, tmp_path / "logs")
    assert written["pg-exp3-dynamic"].name == "pg-exp3-dynamic.npz"
    from mm_phri_env.episode_log import EpisodeLog

    assert EpisodeLog.load(written["pg-exp3-dynamic"]).meta["resolver"] == "pg-exp3-dynamic"
    back = load_logs(tmp_path / "logs")
    assert set(back) == {"pg-exp3-dynamic"}
    for b in (back["pg-exp3-dynamic"], load_npz(written["pg-exp3-dynamic"])):
        assert b.method == log.method and b.episode is not None
        for f in ("t", "m", "gamma", "qdot", "q", "ee", "reference", "segment"):
            np.testing.assert_array_equal(getattr(b, f), getattr(bare, f))
        assert b.segment.dtype == np.int64
    # a run log built from arrays has no episode log behind it: refused by name
    with pytest.raises(InvalidParameterError, match="pg-exp3-dynamic"):
        save_logs({"pg-exp3-dynamic": bare}, tmp_path / "more")
    np.savez(tmp_path / "bad.npz", t=np.zeros(3))
    with pytest.raises(InvalidParameterError, match="not an episode log"):
        load_npz(tmp_path / "bad.npz")


# ----------------------------------------------------------------------------------------------- helpers
def test_spearman_matches_scipy_with_ties():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 10, 300).astype(float)
    y = x + rng.normal(size=300) * 3
    y[:50] = 0.0
    assert spearman(x, y) == pytest.approx(spearmanr(x, y).statistic, abs=1e-12)
    assert spearman(np.ones(5), np.arange(5.0)) is None
    assert spearman(np.arange(2.0), np.arange(2.0)) is None


def test_binned_means_bins_edges_and_drops_sparse_bins():
    m = np.concatenate([np.full(10, 0.3), np.full(9, 0.75), np.full(12, 1.0)])
    v = np.concatenate([np.full(10, 1.0), np.full(9, 5.0), np.full(12, 2.0)])
    centres, means, counts = binned_means(m, v)
    np.testing.assert_allclose(centres, [0.35, 1.05])
    np.testing.assert_allclose(means, [1.0, 2.0])
    np.testing.assert_array_equal(counts, [10, 12])


def test_half_masks_use_common_steps():
    a = make_log("pg-exp3-simple", np.ones(11), np.zeros((11, 5)))
    b = make_log("pg-exp3-dynamic", np.ones(15), np.zeros((15, 5)))
    first, second, t_mid = half_masks(a, b)
    assert first.size == 11 and t_mid == pytest.approx(0.05)
    assert first.sum() == 6 and second.sum() == 5


# ----------------------------------------------------------------------------------------------- claims
def c1_logs(pg_first=0.01, pg_later=0.3, mpp_speed=0.2, n=2000):
    seg = make_log("mpp", np.ones(n), np.zeros((n, 5))).segment
    first = seg <= 3
    pg_speed = np.where(first, pg_first, pg_later)
    return {
        "mpp": make_log("mpp", np.ones(n), qdot_from(np.full(n, mpp_speed), np.full(n, 0.5))),
        "pg-exp1": make_log("pg-exp1", np.ones(n), qdot_from(pg_speed, np.full(n, 0.5))),
    }


def test_c1_holds_when_the_pg_platform_waits_for_the_second_part():
    r = evaluate_claims(c1_logs())["C1"]
    assert r["holds"] and r["note"] == ""
    meas = r["measured"]
    assert meas["P1_pg_exp1_over_P1_mpp"] == pytest.approx(0.05, rel=1e-3)
    assert meas["P2_pg_exp1"] > 3 * meas["P1_pg_exp1"]
    assert meas["P1_mpp"] == pytest.approx(0.2 * DT * 800, rel=1e-6)


@pytest.mark.parametrize(("kwargs", "failed"), [
    ({"pg_first": 0.2}, "a"),     # the PG platform moves as much as MPP's on the first rectangle
    ({"pg_later": 0.01}, "b"),    # ... or never picks up the motion later
])
def test_c1_fails(kwargs, failed):
    r = evaluate_claims(c1_logs(**kwargs))["C1"]
    assert not r["holds"] and not r["checks"][failed]
    assert f"({failed})" in r["note"] and "Does not hold" in r["note"]


def c2_log(platform=lambda m: 0.5 * np.exp(-2 * m), arm=lambda m: bump(m, 1.3), n=2000):
    m = sweep(n)
    m = np.concatenate([m, np.full(5, 0.01)])   # a sparse bin (5 < 10 samples) that must be ignored
    arm_speed = np.concatenate([arm(m[:n]), np.full(5, 50.0)])
    return {"pg-exp1": make_log("pg-exp1", m, qdot_from(platform(m), arm_speed))}


def test_c2_holds_for_the_ideal_velocity_shapes():
    r = evaluate_claims(c2_log())["C2"]
    assert r["holds"], r["note"]
    meas = r["measured"]
    assert meas["spearman_rho_m_platform_speed"] < -0.99
    assert meas["m_star_peak_arm_speed_bin"] == pytest.approx(1.35)
    assert meas["m_lowest_bin"] == pytest.approx(0.25)  # the 5 samples at m = 0.01 are ignored
    assert meas["arm_speed_lowest_over_peak"] < 0.1
    assert meas["m_min"] == pytest.approx(0.01) and meas["m_max"] == pytest.approx(2.0)


def test_c2_caveat_when_the_arm_speed_only_falls():
    ideal = evaluate_claims(c2_log())["C2"]
    assert ideal["holds"] and ideal["note"] == ""  # a hump with its peak inside the range
    r = evaluate_claims(c2_log(arm=lambda m: 0.5 * m))["C2"]  # monotone: peak in the top bin
    assert r["holds"]
    assert "at the top" in r["note"] and "barely seen" in r["note"]


@pytest.mark.parametrize(("kwargs", "failed"), [
    ({"platform": lambda m: 0.2 * m}, "a"),                          # platform faster at high m
    ({"arm": lambda m: bump(m, 0.6)}, "b_peak"),                      # arm peaks below m = 1
    ({"arm": lambda m: 1.0 + 0.1 * bump(m, 1.3)}, "b_fall"),          # arm speed never falls off
])
def test_c2_fails(kwargs, failed):
    r = evaluate_claims(c2_log(**kwargs))["C2"]
    assert not r["holds"] and not r["checks"][failed]
    assert sum(not ok for ok in r["checks"].values()) == 1
    assert f"({failed})" in r["note"]


def c3_logs(exp2_base=0.05, exp2_peak_m=0.6, exp1_high=0.0, n=2000):
    m = sweep(n, hi=2.0, lo=0.1)
    exp1 = 0.5 * np.exp(-3 * m) + exp1_high * (m > 1.5)
    exp2 = exp2_base + 0.3 * bump(m, exp2_peak_m, 0.2)
    arm = bump(m, 1.3)
    return {"pg-exp1": make_log("pg-exp1", m, qdot_from(exp1, arm)),
            "pg-exp2": make_log("pg-exp2", m, qdot_from(exp2, arm))}


def test_c3_holds_when_exp2_moves_early_but_peaks_late():
    r = evaluate_claims(c3_logs())["C3"]
    assert r["holds"], r["note"]
    meas = r["measured"]
    assert meas["mean_platform_speed_high_m_pg_exp2"] > meas["mean_platform_speed_high_m_pg_exp1"]
    assert meas["m_at_peak_platform_speed_pg_exp2"] == pytest.approx(0.6, abs=0.02)
    assert meas["m_min_pg_exp2"] == pytest.approx(0.1)


@pytest.mark.parametrize(("kwargs", "failed"), [
    ({"exp2_base": 0.0, "exp1_high": 0.1}, "a"),  # Exp. 1 uses the platform more at high m
    ({"exp2_peak_m": 1.3}, "b"),                  # Exp. 2 peaks at high m
])
def test_c3_fails(kwargs, failed):
    r = evaluate_claims(c3_logs(**kwargs))["C3"]
    assert not r["holds"] and not r["checks"][failed]
    assert sum(not ok for ok in r["checks"].values()) == 1


def c4_logs(first_offset=-0.05, second_share=0.2, n=1001, n_dynamic=None):
    ms = 1.5 + 0.1 * np.sin(np.linspace(0, 6, n))
    md = ms.copy()
    half = np.arange(n) * DT <= (n - 1) * DT / 2
    md[half] += first_offset
    later = np.flatnonzero(~half)
    k = int(second_share * later.size)
    md[later] -= 0.05
    md[later[:k]] += 0.15
    n_d = n if n_dynamic is None else n_dynamic
    md = np.resize(md, n_d)
    return {"pg-exp3-simple": make_log("pg-exp3-simple", ms, np.zeros((n, 5))),
            "pg-exp3-dynamic": make_log("pg-exp3-dynamic", md, np.zeros((n_d, 5)))}


def test_c4_holds_for_worse_first_half_and_better_points_later():
    r = evaluate_claims(c4_logs())["C4"]
    assert r["holds"], r["note"]
    meas = r["measured"]
    assert meas["fraction_second_half_dynamic_above_simple"] == pytest.approx(0.2, abs=0.01)
    assert meas["mean_m_first_half_dynamic"] < meas["mean_m_first_half_simple"]
    assert meas["t_mid"] == pytest.approx(5.0) and meas["n_compared"] == 1001.0


def test_c4_truncates_to_the_shorter_log():
    r = evaluate_claims(c4_logs(n_dynamic=1300))["C4"]
    assert r["measured"]["n_compared"] == 1001.0 and r["holds"]


@pytest.mark.parametrize(("kwargs", "failed"), [
    ({"first_offset": 0.05}, "a"),    # dynamic is better already in the first half
    ({"second_share": 0.0}, "b"),     # ... or never better in the second
    ({"second_share": 0.04}, "b"),    # just under the 5 % threshold
])
def test_c4_fails(kwargs, failed):
    r = evaluate_claims(c4_logs(**kwargs))["C4"]
    assert not r["holds"] and not r["checks"][failed]
    assert sum(not ok for ok in r["checks"].values()) == 1


def _all_plain(obj):
    if isinstance(obj, dict):
        return all(_all_plain(v) for v in obj.values())
    return obj is None or isinstance(obj, str | bool) or (isinstance(obj, float) and math.isfinite(obj))


def test_full_result_is_json_serialisable(tmp_path):
    logs = {**c1_logs(), **c3_logs(), **c4_logs()}
    logs["pg-exp1"] = c2_log()["pg-exp1"]
    result = evaluate_claims(logs)
    assert set(result) == {"C1", "C2", "C3", "C4"}
    for entry in result.values():
        assert set(entry) >= {"statement", "criterion", "measured", "holds", "note"}
        assert isinstance(entry["holds"], bool) and entry["statement"] and entry["criterion"]
        assert all(v is None or isinstance(v, float) for v in entry["measured"].values())
        assert _all_plain(entry)
    p = write_claims_json(result, tmp_path / "out" / "claims.json")
    assert json.loads(p.read_text()) == json.loads(json.dumps(result))
    table = claims_markdown(result)
    assert table.count("\n") == 6 and "| C4 |" in table


def test_missing_logs_and_empty_selections_give_none_not_nan():
    result = evaluate_claims({})
    for entry in result.values():
        assert entry["holds"] is False and "missing log" in entry["note"]
        assert all(v is None for v in entry["measured"].values())
    json.dumps(result, allow_nan=False)

    n = 50  # no first-rectangle steps, m never above 1.5, a platform that never moves
    later = np.full(n, 5)
    logs = {
        "mpp": make_log("mpp", np.ones(n), np.zeros((n, 5)), segment=later),
        "pg-exp1": make_log("pg-exp1", np.ones(n), np.zeros((n, 5)), segment=later),
        "pg-exp2": make_log("pg-exp2", np.ones(n), np.zeros((n, 5)), segment=later),
        "pg-exp3-simple": make_log("pg-exp3-simple", np.ones(1), np.zeros((1, 5))),
        "pg-exp3-dynamic": make_log("pg-exp3-dynamic", np.ones(1), np.zeros((1, 5))),
    }
    result = evaluate_claims(logs)
    json.dumps(result, allow_nan=False)
    assert not any(entry["holds"] for entry in result.values())
    assert result["C1"]["measured"]["P1_mpp"] is None
    assert result["C2"]["measured"]["spearman_rho_m_platform_speed"] is None
    assert result["C3"]["measured"]["mean_platform_speed_high_m_pg_exp1"] is None
    assert result["C3"]["measured"]["m_at_peak_platform_speed_pg_exp2"] is None
    assert m_at_peak_speed(logs["pg-exp2"]) is None
    assert result["C4"]["measured"]["fraction_second_half_dynamic_above_simple"] is None
    assert all(entry["note"] for entry in result.values())


def test_logs_filed_under_the_wrong_name_are_rejected():
    with pytest.raises(InvalidParameterError):
        evaluate_claims({"mpp": c1_logs()["pg-exp1"]})


# ----------------------------------------------------------------------------------------------- figures
def test_figure2(tmp_path):
    for preset, (beta, tau) in {"pg-exp1": (0.3, 0.7), "pg-exp2": (0.66, 0.4),
                                "pg-exp3-simple": (0.77, 0.1), "pg-physical": (0.07, 0.2)}.items():
        assert (PRESETS[preset][1]["beta"], PRESETS[preset][1]["tau"]) == (beta, tau)
    fig = figure2_activation(tmp_path / "fig2.png")
    assert (tmp_path / "fig2.png").stat().st_size > 0 and len(fig.axes) == 1
    lines = fig.axes[0].get_lines()
    assert len(lines) == 4 and "β = 0.3, τ = 0.7" in lines[0].get_label()
    np.testing.assert_allclose(lines[0].get_xdata()[[0, -1]], [0.0, 2.0])


def test_figure6(tmp_path):
    logs = {**c1_logs(), **c3_logs()}
    fig = figure6_velocities(logs, tmp_path / "fig6.png")
    assert (tmp_path / "fig6.png").exists() and len(fig.axes) == 15
    assert fig.axes[0].get_title() == "MPP" and "m/s" in fig.axes[0].get_ylabel()
    assert "rad/s" in fig.axes[-3].get_ylabel() and fig.axes[-1].get_xlabel() == "manipulability m"
    assert len(figure6_velocities(logs, methods=("pg-exp1",)).axes) == 5
    with pytest.raises(UnknownNameError):
        figure6_velocities({"mpp": logs["mpp"]})


def test_figure7(tmp_path):
    logs = c4_logs(n_dynamic=900)
    fig = figure7_manipulability(logs["pg-exp3-simple"], logs["pg-exp3-dynamic"], tmp_path / "f7.pdf")
    assert (tmp_path / "f7.pdf").exists() and len(fig.axes) == 1
    assert len(fig.axes[0].get_lines()) == 3  # two runs and the midpoint marker


def test_figure4(tmp_path):
    rng = np.random.default_rng(2)
    frames = {name: [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(3)]
              for name in ("mpp", "pg-exp1")}
    fig = figure4_snapshots(frames, [0, 250, 500], tmp_path / "fig4.png")
    assert (tmp_path / "fig4.png").exists() and len(fig.axes) == 6
    assert fig.axes[1].get_title() == "MPP, step 250"
    assert fig.axes[5].get_title() == "PG Exp. 1, step 500"
    with pytest.raises(InvalidShapeError):
        figure4_snapshots(frames, [0, 250])
    with pytest.raises(InvalidShapeError):
        figure4_snapshots({"mpp": [np.zeros((4, 4))]}, [0])
    with pytest.raises(InvalidParameterError):
        figure4_snapshots({}, [0])
