import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError
from mm_phri_env.study.config import StudyConfig
from mm_phri_env.study.runner import job_key, read_rows, run_study
from mm_phri_env.study.summary import box_plots, mean_ci, paired, summary_markdown

ROOT = Path(__file__).parents[1]
TINY = {"tasks": ["random-reach"], "profiles": ["novice"], "users": 2, "max_seconds": 15.0,
        "seeds": [0, 1]}


def _key_rows(rows):
    return sorted((job_key(r), tuple(sorted(r.items()))) for r in rows)


def test_config_refuses_bad_studies_before_running(tmp_path):
    with pytest.raises(InvalidParameterError, match=r"unknown study key.*valid: env"):
        StudyConfig.from_mapping({"resolverz": ["mpp"]})
    with pytest.raises(UnknownNameError, match="pg-exp1"):
        StudyConfig(resolvers=("pg-exp9",))
    with pytest.raises(UnknownNameError, match="elderly"):
        StudyConfig(profiles=("toddler",))
    with pytest.raises(UnknownNameError, match="paper-rectangle"):
        StudyConfig(tasks=("juggling",))
    with pytest.raises(InvalidParameterError, match="spatial"):
        StudyConfig(tasks=("edge-and-back",))  # a UR10e task on the planar robot
    with pytest.raises(InvalidParameterError, match="users"):
        StudyConfig(users=0)
    with pytest.raises(InvalidParameterError, match="max_seconds"):
        StudyConfig(max_seconds=-1.0)
    with pytest.raises(InvalidParameterError, match="does not exist"):
        StudyConfig(policies=({"path": str(tmp_path / "none")},))
    f = tmp_path / "s.toml"
    f.write_text('resolvers = ["mpp"]\ntasks = ["random-reach"]\nusers = 3\n')
    assert StudyConfig.from_toml(f).users == 3
    f.write_text("resolvers = [\n")
    with pytest.raises(InvalidParameterError, match="cannot read"):
        StudyConfig.from_toml(f)


def test_local_and_ray_backends_give_identical_rows(tmp_path):
    import ray  # noqa: F401  (a dev dependency: the test fails, not skips, without it)
    config = StudyConfig(**TINY)
    local = run_study(config, tmp_path / "local", backend="local", workers=2, progress=False)
    ray_rows = run_study(config, tmp_path / "ray", backend="ray", workers=2, progress=False)
    assert len(local) == 2 * 3 * 2  # resolvers × (trajectory + 2 users) × seeds
    assert _key_rows(local) == _key_rows(ray_rows)
    assert len({job_key(r) for r in local}) == len(local)
    # the study's configuration and package version are written beside the rows
    assert (tmp_path / "local" / "study.json").is_file()
    assert (tmp_path / "local" / "populations" / "novice.json").is_file()


def test_a_killed_study_resumes_without_lost_or_duplicated_rows(tmp_path):
    out = tmp_path / "study"
    args = [sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--out", str(out),
            "--tasks", "random-reach", "--profiles", "novice,expert", "--users", "3",
            "--seeds", "0,1", "--workers", "1", "--no-progress"]
    env = {**os.environ, "MUJOCO_GL": "egl"}
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    rows_file = out / "rows.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if rows_file.is_file() and len(read_rows(rows_file)) >= 3:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = read_rows(rows_file)
    total = 2 * (1 + 6) * 2
    assert 3 <= len(partial) < total  # killed mid-study
    subprocess.run(args, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = read_rows(rows_file)
    keys = [job_key(r) for r in rows]
    assert len(rows) == total and len(set(keys)) == total  # none lost, none duplicated
    with rows_file.open() as fh:
        assert sum(1 for _ in csv.reader(fh)) == total + 1  # one header
    assert (out / "summary.md").read_text().count("| pg-exp1 |") > 0
    assert (out / "boxplots.png").stat().st_size > 10_000


def test_statistics_on_known_data():
    m, lo, hi = mean_ci(np.array([1.0, 2.0, 3.0, 4.0]))
    assert m == 2.5 and lo == pytest.approx(2.5 - 3.182446 * np.std([1, 2, 3, 4], ddof=1) / 2)
    assert mean_ci(np.array([np.nan])) is None
    a = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    pr = paired(a + 1.0 + 0.1 * np.arange(6), a)
    assert pr["mean"] == pytest.approx(1.25) and pr["p"] == pytest.approx(0.03125)  # exact Wilcoxon
    assert pr["dz"] == pytest.approx(1.25 / np.std(1 + 0.1 * np.arange(6), ddof=1))


def test_summary_pairs_on_the_same_users(tmp_path):
    rows = []
    for res, off in (("mpp", 1.0), ("pg-exp1", 0.0)):
        for u in range(5):
            rows.append({"resolver": res, "operator": "scripted", "profile": "novice", "user": str(u),
                         "task": "t", "seed": "0", "success": "True", "completion_time": "10",
                         "tracking_rms": str(0.01 * u + off * 0.01), "platform_path": str(off + u),
                         "platform_share": "0.1", "platform_onsets": "1", "effort_impulse": "5",
                         "peak_force": "10", "min_m": "1", "trained_under": ""})
    text = summary_markdown(rows)
    line = next(ln for ln in text.splitlines() if "| pg-exp1 | novice | platform path" in ln)
    assert "| 5 | -1 [-1, -1] |" in line
    box_plots(rows, tmp_path / "b.png")
    assert (tmp_path / "b.png").is_file()


def test_learned_operators_get_a_transfer_table(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_operator", ROOT / "scripts" / "train_operator.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(["--steps", "256", "--n-envs", "1", "--eval-freq", "100000", "--heldout-episodes", "1",
              "--max-episode-steps", "100", "--warm-start-steps", "2000", "--no-progress-bar",
              "--heldout-max-steps", "100", "--carry-over", "none", "--seeds", "0,1",
              "--task", "random-reach", "--vector-envs", "2", "--n-steps", "64", "--batch-size", "64",
              "--resolvers", "mpp,pg-exp1", "--out", str(tmp_path / "runs")])
    runs = [(r, k) for r in ("mpp", "pg-exp1") for k in (0, 1)]
    config = StudyConfig(tasks=("random-reach",), profiles=(), trajectory=False, max_seconds=10.0,
                         policies=tuple({"path": str(tmp_path / "runs" / r / f"seed{k}"),
                                         "name": f"{r}-{k}"} for r, k in runs))
    rows = run_study(config, tmp_path / "study", workers=1, progress=False)
    assert len(rows) == 8  # 4 policies × 2 resolvers
    assert {(r["trained_under"], r["resolver"]) for r in rows} == {
        ("mpp", "mpp"), ("mpp", "pg-exp1"), ("pg-exp1", "mpp"), ("pg-exp1", "pg-exp1")}
    text = summary_markdown(rows)
    assert "## Transfer" in text and "| random-reach | mpp | pg-exp1 | 2 | 2 |" in text


def test_the_transfer_table_counts_training_runs_as_units():
    from scipy import stats

    from mm_phri_env.study.summary import transfer_table, wilson

    def row(run, success, track):
        return {"task": "random-reach", "trained_under": "mpp", "resolver": "pg-exp1",
                "profile": f"learned:{run}", "success": str(success), "tracking_rms": str(track)}

    rows = [row("a", True, 0.01), row("a", True, 0.03), row("b", False, 0.05), row("b", True, 0.07)]
    line = next(x for x in transfer_table(rows) if x.startswith("| random-reach"))
    # across runs: a = 1, b = 0.5 -> mean 0.75 with a t-interval on one degree of freedom
    # (sem 0.25); tracking: a = 0.02, b = 0.06 m -> 0.04 (sem 0.02)
    t = stats.t.ppf(0.975, 1)
    lo, hi = wilson(3, 4)[1:]
    assert line == (f"| random-reach | mpp | pg-exp1 | 2 | 4 | 0.75 [{0.75 - t * 0.25:.3g}, "
                    f"{0.75 + t * 0.25:.3g}] | 0.75 [{lo:.3g}, {hi:.3g}] | 0.04 [{0.04 - t * 0.02:.3g}, "
                    f"{0.04 + t * 0.02:.3g}] |")
    # Wilson at the edges: never beyond [0, 1], and not degenerate at 0 of n
    rate, lo, hi = wilson(0, 8)
    assert rate == 0 and lo == 0 and hi == pytest.approx(0.3244, abs=1e-4)
    rate, lo, hi = wilson(8, 8)
    assert rate == 1 and hi == 1 and lo == pytest.approx(1 - 0.3244, abs=1e-4)
