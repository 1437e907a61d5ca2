import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError
from mm_phri_env.study.config import StudyConfig
from mm_phri_env.study.runner import job_key, read_rows, run_study
from mm_phri_env.study.summary import (
    box_plots,
    censored_rank_test,
    holm,
    mcnemar_exact,
    mean_ci,
    paired,
    summary_markdown,
    wilson,
)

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


def test_local_and_ray_backends_and_batched_and_single_episodes_give_identical_rows(tmp_path):
    import ray  # noqa: F401  (a dev dependency: the test fails, not skips, without it)
    config = StudyConfig(**TINY)
    local = run_study(config, tmp_path / "local", backend="local", workers=2, progress=False)
    ray_rows = run_study(config, tmp_path / "ray", backend="ray", workers=2, progress=False)
    alone = run_study(config, tmp_path / "alone", workers=1, progress=False, batch=1)
    assert len(local) == 2 * 3 * 2  # resolvers × (trajectory + 2 users) × seeds
    assert _key_rows(local) == _key_rows(ray_rows) == _key_rows(alone)
    assert len({r["steps"] for r in local if r["operator"] == "scripted"}) > 1  # rows end apart
    assert len({job_key(r) for r in local}) == len(local)
    # the study's configuration and package version are written beside the rows
    assert (tmp_path / "local" / "study.json").is_file()
    assert (tmp_path / "local" / "populations" / "novice.json").is_file()


def test_practice_carries_the_learnt_grip_into_the_measured_episode_batched_or_alone(tmp_path):
    import gymnasium as gym

    from agents import ScriptedOperator, sample_population
    from mm_phri_env.episode_log import record_episode
    from mm_phri_env.study.runner import practice_seeds

    light = {"base_model": "lagged", "admittance": {"mass": [11.25, 11.25, 0.66],
                                                    "damping": [12.5, 12.5, 1.77]}}
    tiny = {**TINY, "trajectory": False, "resolvers": ("mpp",), "env_kwargs": light}
    config = StudyConfig(**tiny, practice=1)
    batched = run_study(config, tmp_path / "batched", workers=1, progress=False)
    alone = run_study(config, tmp_path / "alone", workers=1, progress=False, batch=1)
    assert _key_rows(batched) == _key_rows(alone)
    naive = run_study(StudyConfig(**tiny), tmp_path / "naive", workers=1, progress=False)
    assert _key_rows(naive) != _key_rows(batched)
    # by hand: the practice episode's learnt grip is where the measured one starts
    person = sample_population(config.users, config.population_seed, config.profiles[0])[0]
    env = gym.make(config.env, resolver="mpp", task=config.tasks[0], **light)
    op = ScriptedOperator(person, keep_learning=True)
    (practice,) = practice_seeds(config.seeds[0], 1)
    assert practice not in config.seeds
    record_episode(env, op, practice)
    learnt = op.grip_state
    obs, info = env.reset(seed=config.seeds[0])
    info = episode_info(env, info)
    op.reset(info, np.random.default_rng(config.seeds[0]))
    assert op.grip_state["relaxation"] == learnt["relaxation"] > 0.0  # it felt the light robot shake
    assert op.grip_state["cocontraction"] == learnt["cocontraction"]
    fresh = ScriptedOperator(person)
    fresh.reset(info, np.random.default_rng(0))
    assert fresh.grip_state["relaxation"] == 0.0
    with pytest.raises(InvalidParameterError, match="practice"):
        StudyConfig(**tiny, practice=-1)
    with pytest.raises(InvalidParameterError, match="practice must lie"):
        StudyConfig(**tiny, practice=100)
    with pytest.raises(InvalidParameterError, match="keep_learning"):
        ScriptedOperator(person, keep_learning="yes")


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


def test_exact_and_interval_statistics_on_known_data():
    # Wilson at the edges: 0/8 and 8/8 keep a width; z² / (n + z²) is the closed form of the bound
    z2 = 1.959963984540054 ** 2
    assert wilson(0, 8)[1:] == pytest.approx((0.0, z2 / (8 + z2)))
    assert wilson(8, 8)[1:] == pytest.approx((8 / (8 + z2), 1.0))
    # McNemar: 5 pairs only a succeeded, none only b: p = 2 · 0.5⁵
    a = np.array([1, 1, 1, 1, 1, 1, 0, 0.0])
    b = np.array([0, 0, 0, 0, 0, 1, 0, 0.0])
    m = mcnemar_exact(a, b)
    assert (m["a_only"], m["b_only"], m["p"]) == (5, 0, pytest.approx(0.0625))
    assert np.isnan(mcnemar_exact(a, a)["p"])  # no discordant pair: no test
    # censored completion times: the two failures of a rank after every success of b
    ta, tb = np.array([10.0, 12, 0, 0, 9]), np.array([11.0, 11, 9, 30, 9])
    ok_a, ok_b = np.array([1, 1, 0, 0, 1], bool), np.ones(5, bool)
    c = censored_rank_test(ta, ok_a, tb, ok_b)
    from scipy import stats
    expected = stats.wilcoxon([-1.0, 1.0, 100.0, 100.0, 0.0], method="approx").pvalue  # ties: normal
    assert (c["both"], c["a_only_failed"], c["p"]) == (3, 2, pytest.approx(expected))
    # Holm on three p-values: 0.01·3, 0.03·2, then max(0.04·1, 0.06)
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, np.nan]), [0.03, 0.06, 0.06, np.nan])


def test_undefined_statistics_are_nan_and_print_as_a_dash_with_a_reason():
    one = paired(np.array([2.0]), np.array([1.0]))
    assert one["mean"] == 1.0 and all(np.isnan(one[k]) for k in ("lo", "hi", "p", "dz"))
    same = paired(np.array([2.0, 3.0, 4.0]), np.array([1.0, 2.0, 3.0]))  # Δ = 1 each time
    assert (same["lo"], same["hi"]) == (1.0, 1.0) and np.isnan(same["dz"]) and same["p"] < 1
    rows = []
    for res in ("mpp", "pg-exp1"):
        rows.append({"resolver": res, "operator": "trajectory", "profile": "ideal", "user": "0",
                     "task": "t", "seed": "0", "success": "True", "completion_time": "10",
                     "tracking_rms": "0.01", "platform_path": "1", "platform_share": "0.1",
                     "platform_onsets": "1", "effort_impulse": "5", "peak_force": "10",
                     "min_m": "1", "trained_under": "", "error": ""})
        for prof in ("novice", "elderly"):
            for u in range(4):
                ok = not (res == "pg-exp1" and prof == "elderly" and u < 2)
                rows.append({**rows[0], "resolver": res, "operator": "scripted", "profile": prof,
                             "user": str(u), "success": str(ok), "completion_time": "20" if ok else "",
                             "platform_path": str(u + (res == "mpp"))})
    rows.append({**rows[-1], "resolver": "pg-exp1", "profile": "novice", "user": "9", "error": "boom"})
    text = summary_markdown(rows)
    ideal = next(ln for ln in text.splitlines() if ln.startswith("| pg-exp1 | ideal | platform path"))
    assert "| 1 / 1 | 0 [–" in ideal and ideal.count("–") == 5  # no interval, p, Holm p, d_z or TOST
    assert "¹ " in text or "² " in text  # the reasons are written out
    # the pooled row covers the simulated people only, and failures count in completion time
    pooled = next(ln for ln in text.splitlines() if ln.startswith("| pg-exp1 | all simulated people |")
                  and "/ 8 |" in ln)
    assert "| 6 / 8 |" in pooled and "| 2 | 0 |" in pooled
    succ = next(ln for ln in text.splitlines() if ln.startswith("| pg-exp1 | elderly | 4 | 0.5 |"))
    assert "| 0.5 | 1 | 0 | 2 |" in succ  # rates, then the discordant pairs
    estimates = next(ln for ln in text.splitlines() if ln.startswith("| pg-exp1 | elderly | 4 | 0.5 ["))
    assert "20 [20, 20] (2/4)" in estimates  # completion time over the successes: n used / n
    assert "1 episode(s) could not be run" in text and "boom" in text
    assert "p (Holm)" in text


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
    assert "| 5 / 5 | -1 [-1, -1] |" in line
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
    # (sem 0.25); tracking, shown in mm: a = 20, b = 60 mm -> 40 (sem 20)
    t = stats.t.ppf(0.975, 1)
    lo, hi = wilson(3, 4)[1:]
    assert line == (f"| random-reach | mpp | pg-exp1 | 2 | 4 | 0.75 [{0.75 - t * 0.25:.3g}, "
                    f"{0.75 + t * 0.25:.3g}] | 0.75 [{lo:.3g}, {hi:.3g}] | 40 [{40 - t * 20:.3g}, "
                    f"{40 + t * 20:.3g}] |")
    # Wilson at the edges: never beyond [0, 1], and not degenerate at 0 of n
    rate, lo, hi = wilson(0, 8)
    assert rate == 0 and lo == 0 and hi == pytest.approx(0.3244, abs=1e-4)
    rate, lo, hi = wilson(8, 8)
    assert rate == 1 and hi == 1 and lo == pytest.approx(1 - 0.3244, abs=1e-4)


def _evaluate(*args, cwd=None):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "evaluate.py"), *args], env=env,
                          capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize(("args", "match"), [
    (["--seeds", "a"], "--seeds: seeds are comma-separated integers"),
    (["--seeds", "0,0"], "seeds list 0 twice"),
    (["--resolvers", "mpp,pg-exp1,mpp"], "resolvers list 'mpp' twice"),
    (["--profiles", "novice,novice"], "profiles list 'novice' twice"),
    (["--resolvers", "pg-exp9"], "unknown resolver 'pg-exp9'; valid choices: dls, holistic-qp, mpp"),
    (["--out", "README.md/sub"], "which is a file"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_cli_refusals_are_one_line_with_exit_code_2(args, match):
    r = _evaluate(*args, "--no-progress", cwd=ROOT)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and match in r.stderr and "Traceback" not in r.stderr
    debug = _evaluate(*args, "--no-progress", "--debug", cwd=ROOT)
    assert debug.returncode != 0
    if args[0] not in ("--seeds", "--bogus") or args[1:] == ["0,0"]:  # argparse's own stay one line
        assert "Traceback" in debug.stderr


def test_a_policy_folder_without_a_model_is_refused_before_any_episode(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text("{}")
    with pytest.raises(InvalidParameterError, match=r"policy .*run.* cannot be loaded: no saved model"):
        StudyConfig(policies=({"path": str(run), "name": "a"},))
    with pytest.raises(InvalidParameterError, match="policy paths list"):
        StudyConfig(policies=({"path": str(run), "name": "a"}, {"path": str(run), "name": "b"}))


def test_resume_refuses_another_configuration_naming_keys_and_another_version(tmp_path):
    import json

    import mm_phri_env.study.runner as runner

    small = {**TINY, "profiles": [], "seeds": [0], "resolvers": ["mpp", "pg-exp1"], "max_seconds": 2.0}
    out = tmp_path / "s"
    first = run_study(StudyConfig(**small), out, workers=1, progress=False)
    seconds = runner.study_seconds(out)
    assert seconds > 0
    # the same jobs, lists in another order: the same study, nothing to run
    again = run_study(StudyConfig(**{**small, "resolvers": ["pg-exp1", "mpp"]}), out, workers=1,
                      progress=False)
    assert _key_rows(again) == _key_rows(first)
    assert runner.study_seconds(out) >= seconds  # the timing adds up every run of the study
    with pytest.raises(InvalidParameterError, match=r"another configuration \(max_seconds: 2.0 there, "
                       r"3.0 here; seeds: \[0\] there, \[0, 1\] here\)"):
        run_study(StudyConfig(**{**small, "max_seconds": 3.0, "seeds": [0, 1]}), out, progress=False)
    record = json.loads((out / "study.json").read_text())
    record["package_version"] = "0.0.1"
    (out / "study.json").write_text(json.dumps(record))
    with pytest.raises(InvalidParameterError, match=r"begun with mm-phri-env 0.0.1.*--allow-version-mix"):
        run_study(StudyConfig(**small), out, workers=1, progress=False)
    assert len(run_study(StudyConfig(**small), out, workers=1, progress=False,
                         allow_version_mix=True)) == len(first)


FAULTS = str(ROOT / "tests" / "study_faults.py")


def test_an_episode_that_raises_is_a_failed_row_and_the_study_goes_on(tmp_path):
    config = StudyConfig(**{**TINY, "seeds": [0], "max_seconds": 2.0, "resolvers": ["mpp", "raises"],
                            "imports": [FAULTS]})
    rows = run_study(config, tmp_path / "s", workers=1, progress=False)
    bad = [r for r in rows if r["resolver"] == "raises"]
    good = [r for r in rows if r["resolver"] == "mpp"]
    assert len(bad) == len(good) == 3
    assert all("RuntimeError: this resolver fails on purpose" in r["error"] for r in bad)
    assert all(r["error"] == "" and r["steps"] for r in good)
    text = summary_markdown(rows)
    assert "3 episode(s) could not be run" in text


@pytest.mark.parametrize("backend", ["local", "ray"])
def test_a_killed_worker_costs_only_its_own_unit_and_the_study_never_hangs(tmp_path, monkeypatch,
                                                                            backend):
    if backend == "ray":
        import ray  # noqa: F401  (a dev dependency: the test fails, not skips, without it)
    monkeypatch.setenv("MM_PHRI_FAULT_MARKER", str(tmp_path / "crashed"))
    config = StudyConfig(**{**TINY, "seeds": [0], "max_seconds": 2.0,
                            "resolvers": ["mpp", "crash-once", "crash-always"], "imports": [FAULTS]})
    start = time.time()
    rows = run_study(config, tmp_path / "s", backend=backend, workers=2, progress=False)
    assert time.time() - start < 240
    assert (tmp_path / "crashed").is_file()  # crash-once did kill its worker, once
    by = {res: [r for r in rows if r["resolver"] == res] for res in config.resolvers}
    assert all(len(v) == 3 for v in by.values())
    # the unit that died once was run again and is whole; the one that always dies is failed, named
    assert all(r["error"] == "" for r in by["mpp"] + by["crash-once"])
    assert all(r["error"] and r["success"] == "False" for r in by["crash-always"])
    assert {r["steps"] for r in by["crash-once"]} == {r["steps"] for r in by["mpp"]}


@pytest.mark.parametrize("backend", ["local", "ray"])
def test_a_stopped_worker_costs_only_its_own_unit_retried_once_then_failed(tmp_path, monkeypatch,
                                                                           backend):
    """A worker that stops (SIGSTOP) is found by its silence, killed, and its unit run again
    (alone, on the local pool); one that stops every time gets failed rows naming the hang; the
    study never hangs."""
    monkeypatch.setenv("MM_PHRI_FAULT_MARKER", str(tmp_path / "hung"))
    config = StudyConfig(**{**TINY, "seeds": [0], "max_seconds": 2.0,
                            "resolvers": ["mpp", "hang-once", "hang-always"], "imports": [FAULTS]})
    start = time.time()
    rows = run_study(config, tmp_path / "s", backend=backend, workers=2, progress=False,
                     hang_timeout=10.0)
    assert time.time() - start < 240
    assert (tmp_path / "hung").is_file()  # hang-once did stop its worker, once
    by = {res: [r for r in rows if r["resolver"] == res] for res in config.resolvers}
    assert all(len(v) == 3 for v in by.values())
    assert all(r["error"] == "" for r in by["mpp"] + by["hang-once"])
    assert all("hung" in r["error"] and r["success"] == "False" for r in by["hang-always"])
    assert {r["steps"] for r in by["hang-once"]} == {r["steps"] for r in by["mpp"]}
    with pytest.raises(InvalidParameterError, match="hang_timeout"):
        run_study(config, tmp_path / "t", hang_timeout=1.0)


@pytest.mark.parametrize("backend", ["local", "ray"])
def test_rows_are_written_as_each_episode_ends_not_as_the_unit_ends(tmp_path, backend):
    """A group's rows reach rows.csv one episode at a time (a kill loses only those in flight)."""
    seen: list[int] = []
    rows_file = tmp_path / "s" / "rows.csv"

    def count(row):
        seen.append(len(read_rows(rows_file)))  # rows on disk when this row is handed on

    config = StudyConfig(**{**TINY, "seeds": [0], "users": 3, "resolvers": ["mpp"]})
    rows = run_study(config, tmp_path / "s", backend=backend, workers=1, progress=False,
                     on_row=count)
    assert len(rows) == len(seen) == 4  # the ideal follower alone, then a group of three people
    assert seen == [1, 2, 3, 4]  # each on disk before the next episode's row (not 1, 4, 4, 4)


def test_a_resume_runs_failed_rows_again_and_upgrades_an_older_header(tmp_path, monkeypatch):
    marker = tmp_path / "marker"
    monkeypatch.setenv("MM_PHRI_FAULT_MARKER", str(marker))
    config = StudyConfig(**{**TINY, "seeds": [0], "max_seconds": 2.0,
                            "resolvers": ["mpp", "raises-once"], "imports": [FAULTS]})
    out = tmp_path / "s"
    first = run_study(config, out, workers=1, progress=False)
    assert sum(bool(r["error"]) for r in first) == 3
    marker.write_text("now it works\n")
    second = run_study(config, out, workers=1, progress=False)
    assert len(second) == len(first) and not any(r["error"] for r in second)
    assert len({job_key(r) for r in second}) == len(second)
    # a file from before the error column: rewritten with it, its rows kept, nothing dropped
    rows_file = out / "rows.csv"
    with rows_file.open() as fh:
        reader = csv.DictReader(fh)
        header, rows = [c for c in reader.fieldnames if c != "error"], list(reader)
    with rows_file.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=header, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows[:-1])
    third = run_study(config, out, workers=1, progress=False)
    assert len(third) == len(first) and "error" in rows_file.read_text().splitlines()[0]
    assert _key_rows([{k: v for k, v in r.items() if k != "error"} for r in third]) == _key_rows(
        [{k: v for k, v in r.items() if k != "error"} for r in second])


def test_junk_in_a_study_or_its_folder_is_a_named_error(tmp_path):
    for bad, match in (({"resolvers": 5}, "resolvers must be a list"),
                       ({"policies": 5}, "policies must be a list"),
                       ({"policies": [{"path": 3}]}, "non-empty strings"),
                       ({"env_kwargs": {"resolver": "mpp"}}, "may not set resolver"),
                       ({"max_seconds": 1e-6}, "shorter than one control step")):
        with pytest.raises(InvalidParameterError, match=match):
            StudyConfig.from_mapping({**TINY, **bad})
    config = StudyConfig(**{**TINY, "profiles": [], "seeds": [0], "max_seconds": 1.0})
    out = tmp_path / "s"
    run_study(config, out, workers=1, progress=False)
    (out / "timing.json").write_text("")  # as a kill mid-write could once leave it
    run_study(config, out, workers=1, progress=False)
    (out / "study.json").write_text("[1, 2]")
    with pytest.raises(InvalidParameterError, match="is not a study record"):
        run_study(config, out, workers=1, progress=False)
    other = tmp_path / "o"
    other.mkdir()
    (other / "rows.csv").write_text("a,b\n1,2\n")
    with pytest.raises(InvalidParameterError, match="header lacks resolver"):
        run_study(config, other, workers=1, progress=False)


def test_a_population_file_written_again_is_read_again(tmp_path):
    from agents import sample_population, save_population
    from mm_phri_env.study.runner import _people

    path = tmp_path / "p.json"
    save_population(path, sample_population(2, 0, "novice"))
    first = _people(str(path))
    save_population(path, sample_population(3, 1, "novice"))
    os.utime(path, ns=(time.time_ns(), time.time_ns() + 10**9))
    assert len(_people(str(path))) == 3 and _people(str(path))[0] != first[0]


def test_every_group_hands_its_freed_memory_back(tmp_path, monkeypatch):
    from mm_phri_env.study import runner

    calls = []
    monkeypatch.setattr(runner, "give_back_memory", lambda: calls.append(1))
    rows = run_study(StudyConfig(**TINY), tmp_path / "s", workers=1, progress=False)
    # a group per resolver and operator kind (the ideal follower's seeds are a group too)
    groups = {(r["resolver"], r["operator"]) for r in rows}
    assert len(calls) == len(groups) == 4
    monkeypatch.undo()
    runner.give_back_memory()  # and the real one runs here


def test_units_deal_every_groups_pieces_in_turn_and_keep_every_job_once():
    from mm_phri_env.study.runner import units

    def job(resolver, profile, i):
        return ({"operator": "scripted", "resolver": resolver, "task": "paper-rectangle",
                 "env": "mm_phri_env/PlanarMM-v0", "env_kwargs": {}, "max_seconds": None,
                 "profile": profile, "user": i}, None)

    # an operator of no group (every kind of the study's has one) runs alone
    ideal = ({"operator": "other", "resolver": "mpp", "profile": "ideal"}, None)
    tasks = [ideal] + [job(r, p, i) for r in ("mpp", "pg-exp1") for p in ("expert", "impaired")
                       for i in range(6)]
    work = units(tasks, batch=6, workers=2)
    assert work[0] == [ideal]  # a job that runs alone first
    order = [(u[0][0]["resolver"], u[0][0]["profile"], len(u)) for u in work[1:]]
    assert order == [("mpp", "expert", 6), ("pg-exp1", "expert", 6),
                     ("mpp", "impaired", 6), ("pg-exp1", "impaired", 6)]
    assert sorted(map(id, (t for u in work for t in u))) == sorted(map(id, tasks))
    # one group: its pieces in their order; groups of unequal pieces: the longer one's last
    assert [len(u) for u in units(tasks[1:13], batch=4, workers=2)] == [4, 4, 4]
    mixed = units(tasks[1:13] + tasks[13:17], batch=4, workers=2)
    assert [(u[0][0]["resolver"], len(u)) for u in mixed] == [
        ("mpp", 4), ("pg-exp1", 4), ("mpp", 4), ("mpp", 4)]


# -- regimes: the map of where the resolvers differ -------------------------------------------------

LIGHT = {"base_model": "ideal", "admittance": {"mass": [2.0, 2.0, 0.1176],
                                               "damping": [12.5, 12.5, 1.771]}}


@pytest.mark.parametrize(("regimes", "match"), [
    ([{"env_kwargs": {}}], "each regime needs a name"),
    ([{"name": "a/b"}], "each regime needs a name"),
    ([{"name": "a", "speed": 3}], r"unknown regime key\(s\) speed in 'a'; valid: name, env"),
    ([{"name": "a"}, {"name": "a"}], "regime names list 'a' twice"),
    ([{"name": "a", "env_kwargs": {"task": "random-reach"}}], "may not set task"),
    ([{"name": "a", "tasks": ["teleport"]}], "teleport"),
    ([{"name": "a", "env": "mm_phri_env/Nope-v0"}], "Nope"),
    ([{"name": "heavy", "env_kwargs": {"admittance": {"mass": [-1.0, 1.0, 1.0],
                                                      "damping": [1.0, 1.0, 1.0]}}}],
     "regime 'heavy'.*mass"),
    ({"name": "a"}, "regimes must be a list"),
])
def test_bad_regimes_are_one_named_error_before_any_episode(regimes, match):
    with pytest.raises((InvalidParameterError, UnknownNameError), match=match):
        StudyConfig(**TINY, regimes=regimes)


def test_a_study_of_regimes_pairs_within_each_regime_and_maps_them(tmp_path):
    from mm_phri_env.study.summary import map_csv, map_figure, regime_pairs

    config = StudyConfig(**{**TINY, "seeds": [0], "max_seconds": 6.0}, regimes=[
        {"name": "paper", "env_kwargs": {"base_model": "ideal"}}, {"name": "light", "env_kwargs": LIGHT}])
    rows = run_study(config, tmp_path / "m", workers=1, progress=False)
    assert {r["regime"] for r in rows} == {"paper", "light"}
    assert len(rows) == 2 * 2 * 3  # regimes × resolvers × (ideal follower + 2 people)
    # each regime's rows are its own env's: the same people push differently there
    by = {(r["regime"], r["resolver"], r["user"], r["profile"]): r for r in rows}
    assert (by[("paper", "mpp", "0", "novice")]["effort_impulse"]
            != by[("light", "mpp", "0", "novice")]["effort_impulse"])
    pairs = regime_pairs(rows)
    assert {e["regime"] for e in pairs} == {"paper", "light"}
    for e in pairs:  # a pair is the same person in one regime: Δ is resolver − baseline there
        if e["profile"] != "novice" or e["metric"] != "platform_path":
            continue
        mine = [float(by[(e["regime"], "pg-exp1", u, "novice")]["platform_path"]) for u in "01"]
        base = [float(by[(e["regime"], "mpp", u, "novice")]["platform_path"]) for u in "01"]
        assert e["mean"] == pytest.approx(np.mean(np.subtract(mine, base)))
    text = summary_markdown(rows)
    assert text.index("## The map") < text.index("## Estimates per resolver")
    assert "| paper |" in text and "| light |" in text
    assert map_csv(rows, tmp_path / "map.csv").read_text().startswith("regime,resolver,profile,metric")
    assert map_figure(rows, tmp_path / "map.png").stat().st_size > 10_000
    # one regime: no map
    assert map_csv([r for r in rows if r["regime"] == "paper"], tmp_path / "one.csv") is None


def test_rows_written_before_regimes_resume_as_the_studys_own_regime(tmp_path):
    config = StudyConfig(**{**TINY, "seeds": [0], "max_seconds": 2.0})
    out = tmp_path / "s"
    first = run_study(config, out, workers=1, progress=False)
    rows_file = out / "rows.csv"
    with rows_file.open() as fh:  # an older file: no regime column
        reader = csv.DictReader(fh)
        header, rows = [c for c in reader.fieldnames if c != "regime"], list(reader)
    with rows_file.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=header, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    again = run_study(config, out, workers=1, progress=False)  # nothing runs again
    assert len(again) == len(first) and all(r["regime"] == "" for r in again)
    assert "regime" in rows_file.read_text().splitlines()[0]


def test_the_maps_measures_are_checked_by_name_before_any_episode():
    with pytest.raises(UnknownNameError, match=r"'grip_strength'.*moving_force"):
        StudyConfig(**TINY, measures=["moving_force", "grip_strength"])
    with pytest.raises(InvalidParameterError, match=r"measures list 'sparc' twice"):
        StudyConfig(**TINY, measures=["sparc", "sparc"])
    assert StudyConfig(**TINY, measures=["sparc"]).measures == ("sparc",)
    from mm_phri_env.study.summary import regime_pairs

    rows = [{"resolver": res, "operator": "scripted", "profile": "novice", "user": str(u),
             "task": "t", "seed": "0", "regime": reg, "sparc": str(-1.5 - 0.1 * (res == "pg") + 0.01 * u),
             "moving_force": "10"} for res in ("mpp", "pg") for reg in ("a", "b") for u in range(3)]
    pairs = regime_pairs(rows, measures=("sparc",))
    assert {e["metric"] for e in pairs} == {"sparc"}
    assert all(e["mean"] == pytest.approx(-0.1) for e in pairs)


def test_the_trajectory_follower_runs_as_rows_and_gives_the_one_at_a_time_rows(tmp_path):
    from mm_phri_env.study.runner import group_key, jobs, run_group, run_job

    for env, task in (("mm_phri_env/PlanarMM-v0", "random-reach"),
                      ("mm_phri_env/MobileUR10e-v0", "random-reach-3d")):
        config = StudyConfig(env=env, tasks=(task,), profiles=(), trajectory=True,
                             max_seconds=4.0, seeds=(0, 1, 2), resolvers=("pg-exp1",))
        js = jobs(config, tmp_path)
        assert len(js) == 3 and len({group_key(j) for j in js}) == 1
        grouped = run_group([(j, None) for j in js])
        for job, row in zip(js, grouped, strict=True):
            alone = run_job(job)
            assert {k: str(v) for k, v in alone.items()} == {k: str(v) for k, v in row.items()}
        assert len({row["tracking_rms"] for row in grouped}) == 3
