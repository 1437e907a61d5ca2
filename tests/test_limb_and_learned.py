import json
import warnings

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from agents import HumanLimb, HumanModel, PolicyOperator
from agents.limb import LimbState
from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import InvalidParameterError
from mm_phri_env.rewards import components

ENV_ID = "mm_phri_env/PlanarMM-v0"


def _wrapped(**kw):
    return HumanLimb(gym.make(ENV_ID, task="random-reach"), **kw)


def test_the_wrapped_env_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    env = _wrapped(model=HumanModel())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert not [str(w.message) for w in caught if "wrapper" not in str(w.message).lower()]
    # the env's 26 entries less the resolver's m and γ, which no person perceives, then the limb's
    assert env.observation_space.shape == (24 + 12,)


def test_the_person_sees_the_resolver_state_only_when_asked():
    hidden, shown = _wrapped(), _wrapped(observe_resolver_state=True)
    assert shown.observation_space.shape == (26 + 12,)
    oh, _ = hidden.reset(seed=3)
    os_, _ = shown.reset(seed=3)
    raw = hidden.unwrapped._get_obs()
    np.testing.assert_array_equal(os_[:26], raw)  # m and γ are entries 20, 21, before the target
    np.testing.assert_array_equal(oh[:24], np.r_[raw[:20], raw[22:]])
    np.testing.assert_array_equal(oh[24:], os_[26:])  # the limb's own entries are the same
    a = np.array([0.4, -0.2, 0.1], dtype=np.float32)
    for _ in range(30):
        oh, *_ = hidden.step(a)
        os_, *_ = shown.step(a)
        np.testing.assert_array_equal(oh, np.concatenate([os_[:20], os_[22:]]))
    assert hidden.observation_space.contains(oh) and shown.observation_space.contains(os_)
    with pytest.raises(InvalidParameterError, match="observe_resolver_state"):
        _wrapped(observe_resolver_state="yes")


def test_the_limb_limits_delays_filters_and_charges_effort():
    m = HumanModel(max_force=50.0, reaction_delay=0.05).without("noise", "tremor", "fatigue")
    env = _wrapped(model=m, effort_weight=1.0)
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    first_obs = obs[:20].copy()
    forces, costs, rewards, env_rewards = [], [], [], []
    for _ in range(40):
        obs, r, term, trunc, info = env.step(np.array([1.0, 1.0, 0.0], dtype=np.float32))
        forces.append(info["limb_force"])
        costs.append(info["effort_cost"])
        rewards.append(r)
        env_rewards.append(sum(components(info).values()))
    forces = np.array(forces)
    # the commanded (50, 50) N is cut to 50 N in norm, then the muscles take it up over ~40 ms
    alpha = -np.expm1(-0.01 / 0.04)
    np.testing.assert_allclose(forces[0, :2], alpha * 50 / np.sqrt(2), rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(forces[-1, :2]), 50.0, rtol=1e-3)
    np.testing.assert_allclose(costs, -np.sum((forces / [50.0, 50.0, 8.0]) ** 2, axis=1) * 0.01)
    np.testing.assert_allclose(rewards, np.array(env_rewards) + costs, atol=1e-12)
    # the env part of the observation is 5 steps (50 ms) old
    assert np.isfinite(obs).all()
    env2 = _wrapped(model=m)
    o2, _ = env2.reset(seed=0)
    np.testing.assert_array_equal(o2[:20], first_obs)
    seen = [o2[:20]]
    raw = []
    inner = env2.env
    for _ in range(8):
        o2, *_ = env2.step(np.zeros(3, dtype=np.float32))
        seen.append(o2[:20])
        raw.append(inner.unwrapped._get_obs()[:20])
    np.testing.assert_array_equal(seen[8], raw[2])  # 8 steps in, the person sees step 3's state


def test_the_limb_is_the_scripted_persons_body():
    from agents import acting_features
    from agents.measures import tremor_band

    m = HumanModel(max_force=40.0, max_voluntary_force=60.0, tremor_amplitude=2e-3,
                   tremor_frequency=5.0)
    assert acting_features(m) == ["delay", "activation", "noise", "tremor", "fatigue", "force_limit"]
    env = gym.make(ENV_ID, task="random-reach")
    limb = LimbState(m, episode_info(env, env.reset(seed=0)[1]), np.random.default_rng(0))
    # 90 s pushing at the ceiling (less its margin for tremor and noise), over half the maximum
    f = np.array([limb.act(np.array([1.0, 1.0, 0.0]))[1] for _ in range(9000)])
    norm = np.linalg.norm(f[:, :2], axis=1)
    assert norm.max() <= 40.0 + 1e-9  # the ceiling holds, noise and tremor included
    assert norm[-500:].mean() < 0.8 * norm[100:600].mean()  # fatigue: the push fades
    assert limb.body.capacity()[0] < 0.9
    _, ratio = tremor_band(f[:, :2], 0.01, 5.0)
    assert ratio > 3.0  # the tremor shows in the force


def test_a_held_decision_is_the_same_push_as_five_control_steps():
    m = HumanModel()
    held, plain = _wrapped(model=m, action_hold=5), _wrapped(model=m)
    o1, _ = held.reset(seed=4)
    o2, _ = plain.reset(seed=4)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for _ in range(6):
        a = rng.uniform(-0.3, 0.3, 3).astype(np.float32)
        o1, r1, *_ , i1 = held.step(a)
        total = 0.0
        for _ in range(5):
            o2, r2, *_, i2 = plain.step(a)
            total += r2
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(i1["limb_force"], i2["limb_force"])
        assert r1 == pytest.approx(total, abs=1e-12)
    with pytest.raises(InvalidParameterError, match="action_hold"):
        _wrapped(model=m, action_hold=0)


def test_bad_limb_arguments():
    with pytest.raises(InvalidParameterError, match="effort_weight"):
        _wrapped(effort_weight=-1.0)
    with pytest.raises(InvalidParameterError, match="HumanModel"):
        _wrapped(model={"max_force": 10})
    env = _wrapped()
    with pytest.raises(InvalidParameterError, match="reset"):
        env.step(np.zeros(3))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "train_operator", Path(__file__).parents[1] / "scripts" / "train_operator.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path_factory.mktemp("runs")
    mod.main(["--steps", "256", "--n-envs", "1", "--eval-freq", "128", "--eval-episodes", "1",
              "--heldout-episodes", "2", "--max-episode-steps", "200", "--no-progress-bar",
              "--heldout-max-steps", "200", "--carry-over", "none", "--task", "random-reach",
              "--vector-envs", "0", "--tracking-weight", "20", "--lost-penalty", "10",
              "--n-steps", "128", "--batch-size", "64",
              "--warm-start-steps", "4000",
              "--resolvers", "mpp,pg-exp1", "--out", str(out)])
    return out


def test_training_writes_a_loadable_operator_per_resolver(tiny_run):
    for resolver in ("mpp", "pg-exp1"):
        run = tiny_run / resolver
        for name in ("model.zip", "warm_start.zip", "normalizer.npz", "config.json",
                     "evaluations.npz", "heldout.json"):  # evaluations.npz: SB3's EvalCallback
            assert (run / name).is_file(), name
        assert list((run / "tb").iterdir())  # TensorBoard logs
        config = json.loads((run / "config.json").read_text())
        assert config["resolver"] == resolver and config["algorithm"] == "ppo"
        held = json.loads((run / "heldout.json").read_text())
        assert held["episodes"] == 2 and 0 <= held["success_rate"] <= 1
        for result in (held, held["before_ppo"]):  # the final policy and the one PPO started from
            assert result["effort_Ns"] > 0 and result["path_error_rms_m"] >= 0
        assert held["model"] == "model.zip" and held["before_ppo"]["model"] == "warm_start.zip"
        assert config["acting_features"] == ["delay", "activation", "noise", "tremor", "fatigue",
                                             "force_limit"]
        assert held["warm_start"]["bc_loss"] < 0.05  # the clone fits the demonstrator
        # model.zip is the evaluated checkpoint the run's rule selected, byte for byte
        sel = held["selected"]
        assert config["selection"] == "success" and sel["rule"] == "success"
        with np.load(run / "evaluations.npz") as e:
            assert sel["timesteps"] in e["timesteps"].tolist()
        assert sorted(p.stem for p in (run / "checkpoints").iterdir()) == sorted(
            str(t) for t in np.load(run / "evaluations.npz")["timesteps"])
        assert (run / "model.zip").read_bytes() == (
            run / "checkpoints" / f"{sel['timesteps']}.zip").read_bytes()


def test_the_selection_rule_prefers_success_then_reward(tmp_path):
    mod = _train_script()
    path = tmp_path / "evaluations.npz"
    np.savez(path, timesteps=np.array([10, 20, 30, 40]),
             results=np.array([[5.0, 5.0], [9.0, 9.0], [7.0, 7.0], [8.0, 6.0]]),
             successes=np.array([[1, 1], [1, 0], [1, 1], [1, 1]], dtype=float))
    by_success = mod.select_checkpoint(path, "success")
    assert by_success == {"rule": "success", "timesteps": 30, "success": 1.0, "reward": 7.0}
    assert mod.select_checkpoint(path, "reward")["timesteps"] == 20  # SB3's own rule
    with pytest.raises(InvalidParameterError, match="success, reward"):
        mod.select_checkpoint(path, "best")


def test_the_spring_damper_demonstrator_completes_reaches_through_the_limb():
    mod = _train_script()
    m = HumanModel()
    env = _wrapped(model=m, action_hold=5)
    wins, errors = 0, []
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        info = episode_info(env, info)
        done, err2, n = False, 0.0, 0
        while not done:
            a = mod.spring_damper_action(obs, 3, np.array([20.0, 20.0, 1.176]),
                                         np.array([120.0, 120.0, 17.0]),
                                         np.array([300.0, 300.0, 10.0]), np.array([80.0, 80.0, 8.0]),
                                         m.reaction_delay)
            obs, r, term, trunc, info = env.step(a.astype(np.float32))
            done = term or trunc
            err2, n = err2 + info["path_error"] ** 2, n + 1
        wins += info["is_success"]
        errors.append(np.sqrt(err2 / n))
    # it reaches and settles; the mass feed-forward and the forward model keep it near the path
    # (without them it overshoots the end of each reach by tens of centimetres: 53 mm RMS)
    assert wins == 5 and np.mean(errors) < 0.025, errors


def test_policy_operator_acts_as_in_training(tiny_run):
    op = PolicyOperator.load(tiny_run / "pg-exp1")
    assert op.human == HumanModel()
    assert op.config["observe_resolver_state"] is False and not op.observe_resolver_state
    env = gym.make(ENV_ID, task="random-reach", resolver="pg-exp1")
    obs, info = env.reset(seed=3)
    info = episode_info(env, info)
    op.reset(info, np.random.default_rng(3))
    # the same steps through the wrapper with the same noise generator
    limb = LimbState(op.human, info, np.random.default_rng(3))
    assert op.action_hold == 5  # the run's decision rate: 20 a second
    for k in range(20):
        a = op.act(obs, info)
        seen = op._normalizer.normalize(limb.observe(obs, info))
        if k % 5 == 0:  # the policy's weights in float64, row by row: torch's float32 answer
            decision = op.forward(seen[None])[0]  # up to its rounding
            np.testing.assert_allclose(decision, op.policy.predict(seen, deterministic=True)[0],
                                       atol=1e-5)
        expect, _ = limb.act(decision)
        np.testing.assert_array_equal(a, expect)
        assert np.all(np.abs(a) <= 1) and np.isfinite(a).all()
        obs, _, term, trunc, info = env.step(a)


def test_runs_from_before_the_hidden_resolver_state_still_see_it():
    from agents.learned import policy_spaces, sees_resolver_state

    config = {"env_id": ENV_ID, "resolver": "pg-exp1", "task": "random-reach",
              "human": HumanModel().to_dict()}
    assert sees_resolver_state(config)  # a config without the key predates it: m and γ were seen
    assert policy_spaces(config)[0].shape == (34,)
    assert policy_spaces({**config, "observe_resolver_state": False})[0].shape == (32,)


def _train_script():
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "train_operator", Path(__file__).parents[1] / "scripts" / "train_operator.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_plain_array_normaliser_is_vecnormalize_exactly(tiny_run):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.learned import load_normalizer, restore_normalizer

    run = tiny_run / "mpp"
    frozen = load_normalizer(run / "normalizer.npz")
    env = HumanLimb(gym.make(ENV_ID, task="random-reach"), HumanModel())
    vn = VecNormalize(DummyVecEnv([lambda: env]), training=False)
    restore_normalizer(vn, run / "normalizer.npz")
    rng = np.random.default_rng(0)
    obs = rng.normal(0.0, 3.0, (50, vn.observation_space.shape[0])).astype(np.float32)
    np.testing.assert_array_equal(frozen.normalize(obs), vn.normalize_obs(obs))
    assert np.any(frozen.mean != 0)  # real statistics, not the defaults


def test_loading_a_run_unpickles_nothing(tiny_run, monkeypatch):
    import pickle

    import cloudpickle

    def refuse(*args, **kwargs):
        raise AssertionError("a pickle was loaded")

    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(cloudpickle, "loads", refuse)
    op = PolicyOperator.load(tiny_run / "pg-exp1")
    env = gym.make(ENV_ID, task="random-reach", resolver="pg-exp1")
    obs, info = env.reset(seed=0)
    info = episode_info(env, info)
    op.reset(info, np.random.default_rng(0))
    assert np.isfinite(op.act(obs, info)).all()


def test_a_run_folder_is_never_overwritten_silently_and_resumes(tmp_path):
    mod = _train_script()
    out = tmp_path / "run"
    base = ["--steps", "256", "--n-envs", "1", "--eval-freq", "256", "--eval-episodes", "1",
            "--heldout-episodes", "1", "--max-episode-steps", "100", "--no-progress-bar",
            "--heldout-max-steps", "100", "--carry-over", "none", "--task", "random-reach",
            "--vector-envs", "2", "--n-steps", "64", "--batch-size", "64",
            "--warm-start-steps", "512", "--out", str(out)]
    mod.main(base)
    config = (out / "config.json").read_text()
    model = (out / "final_model.zip").read_bytes()
    with pytest.raises(InvalidParameterError, match=r"--resume.*--overwrite"):
        mod.main(base)
    assert (out / "config.json").read_text() == config  # untouched
    assert (out / "final_model.zip").read_bytes() == model
    mod.main([*base, "--resume"])
    resumed = json.loads((out / "config.json").read_text())
    assert resumed["trained_steps"] == 512 and resumed["steps"] == 256
    from agents.learned import load_model

    assert load_model(out / "final_model.zip", resumed).num_timesteps >= 512  # it went on
    mod.main([*base, "--overwrite"])
    assert json.loads((out / "config.json").read_text())["trained_steps"] == 256
    with pytest.raises(InvalidParameterError, match="no"):
        mod.main([*base[:-1], str(tmp_path / "empty"), "--resume"])


def test_corrupt_or_pickled_run_files_get_named_errors(tiny_run, tmp_path):
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(tiny_run / "mpp", run)
    (run / "normalizer.npz").write_bytes(b"not an npz")
    with pytest.raises(InvalidParameterError, match="normaliser"):
        PolicyOperator.load(run)
    (run / "normalizer.npz").unlink()
    (run / "vecnormalize.pkl").write_bytes(b"whatever")
    with pytest.raises(InvalidParameterError, match=r"pickle.*convert_legacy_normalizer"):
        PolicyOperator.load(run)
    (run / "vecnormalize.pkl").unlink()
    data = bytearray((run / "model.zip").read_bytes())
    (run / "model.zip").write_bytes(bytes(data[: len(data) // 2]))
    with pytest.raises(InvalidParameterError, match=r"model\.zip"):
        PolicyOperator.load(run)
    (run / "model.zip").write_bytes(b"PK\x03\x04garbage")
    with pytest.raises(InvalidParameterError, match="not a saved stable-baselines3 model"):
        PolicyOperator.load(run)


def test_loading_errors(tmp_path):
    with pytest.raises(InvalidParameterError, match="no saved model"):
        PolicyOperator.load(tmp_path / "nothing.zip")
    (tmp_path / "model.zip").write_bytes(b"")
    with pytest.raises(InvalidParameterError, match=r"config\.json"):
        PolicyOperator.load(tmp_path)
    (tmp_path / "config.json").write_text(json.dumps({"algorithm": "dqn"}))
    with pytest.raises(InvalidParameterError, match=r"ppo, sac"):
        PolicyOperator.load(tmp_path)
    op = PolicyOperator(None, HumanModel())
    with pytest.raises(InvalidParameterError, match="reset"):
        op.act(np.zeros(31), {})


@pytest.mark.parametrize(("env_id", "task", "shown"),
                         [(ENV_ID, "random-reach", False),
                          ("mm_phri_env/MobileUR10e-v0", "random-reach-3d", True)])
def test_each_row_of_the_vector_limb_is_the_single_limb_through_ends_inside_a_hold(env_id, task,
                                                                                   shown):
    """LimbVecEnv row i == HumanLimb on a single env of seed s + i: observations, rewards, ends."""
    from agents.sb3_vec import LimbVecEnv

    n, kw = 3, {"tracking_weight": 20.0, "lost_penalty": 10.0, "action_hold": 5,
                "on_path_reward": 1.0, "shaping_weight": 10.0, "observe_resolver_state": shown}
    # 57 control steps is no multiple of the hold: every end falls inside a decision
    vec = LimbVecEnv(gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                                  task=task, max_episode_steps=57), HumanModel(), **kw)
    singles = [HumanLimb(gym.make(env_id, task=task, max_episode_steps=57), HumanModel(), **kw)
               for _ in range(n)]
    vec.seed(11)
    obs = vec.reset()
    for i, s in enumerate(singles):
        np.testing.assert_array_equal(obs[i], s.reset(seed=11 + i)[0])
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(30):
        a = rng.uniform(-0.5, 0.5, (n, vec.action_space.shape[0])).astype(np.float32)
        obs, rewards, dones, infos = vec.step(a)
        for i, s in enumerate(singles):
            o, r, term, trunc, info = s.step(a[i])
            assert bool(dones[i]) == (term or trunc)
            if dones[i]:
                ends += 1
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["is_success"] == info["is_success"]
                assert infos[i]["TimeLimit.truncated"] == (trunc and not term)
                o, _ = s.reset()
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == np.float32(r)
    assert ends >= 2 * n  # each episode ends inside its 12th decision (57 = 11·5 + 2)


def test_the_on_path_reward_is_a_tent_on_the_position_error():
    from agents.limb import LimbReward, LimbRows

    rows = LimbRows(HumanModel(), 3, 3, 0.01)
    target = np.zeros((3, 3))
    ee = np.array([[0.0, 0.0, 0.3], [0.1, 0.0, 0.0], [0.3, 0.4, 0.0]])  # 0, 0.1, 0.5 m off
    terms = LimbReward(on_path_reward=2.0, on_path_radius=0.25)
    total, effort = rows.reward(terms, np.array([1.0, 1.0, 1.0]), np.zeros((3, 3)), target, ee,
                                np.zeros(3, bool), np.zeros(3, bool))
    np.testing.assert_allclose(total, 1.0 + 2.0 * 0.01 * np.array([1.0, 0.6, 0.0]), rtol=1e-12)
    np.testing.assert_array_equal(effort, 0.0)
    with pytest.raises(InvalidParameterError, match="on_path_radius"):
        _wrapped(on_path_radius=0.0)
    with pytest.raises(InvalidParameterError, match="on_path_reward"):
        _wrapped(on_path_reward=-1.0)
    with pytest.raises(InvalidParameterError, match=r"unknown limb reward term.*valid: effort_weight"):
        _wrapped(tracking=1.0)


@pytest.mark.parametrize("push", ["random", "away"])
def test_the_shaping_term_telescopes_to_the_starting_potential(push):
    """Σ shaping over an episode = shaping_weight · (‖error at the reset‖ − ‖error at the end‖),
    the end's error counting 0 where the episode terminated (truncated: the last error)."""
    def make(**kw):
        return HumanLimb(gym.make(ENV_ID, task="random-reach", max_episode_steps=300),
                         HumanModel(), action_hold=5, **kw)

    plain, shaped = make(), make(shaping_weight=10.0)
    _, info = plain.reset(seed=4)
    info = episode_info(plain, info)
    shaped.reset(seed=4)
    start = np.linalg.norm((info["target"] - info["ee_pose"])[:2])
    rng = np.random.default_rng(1)
    diff, done = 0.0, False
    while not done:
        a = (rng.uniform(-1.0, 1.0, 3) if push == "random" else np.array([-1.0, 0.0, 0.0]))
        _, r0, term, trunc, _ = plain.step(a.astype(np.float32))
        _, r1, term1, trunc1, info1 = shaped.step(a.astype(np.float32))
        assert (term, trunc) == (term1, trunc1)
        diff += r1 - r0
        done = term or trunc
    assert term == (push == "away")  # pushing away hits a limit; random pushes run out of time
    left = 0.0 if term else np.linalg.norm((info1["target"] - info1["ee_pose"])[:2])
    assert diff == pytest.approx(10.0 * (start - left), abs=1e-9)


def test_the_vector_envs_active_mask_stands_rows_still():
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                       max_episode_steps=3)
    obs0, _ = vec.reset(seed=0)
    a = np.full((2, 3), 0.5, dtype=np.float32)
    for _ in range(3):
        obs, r, term, trunc, _ = vec.step(a, active=np.array([True, False]))
    assert trunc[0] and not trunc[1] and r[1] == 0.0
    np.testing.assert_array_equal(obs[1], obs0[1])  # row 1 never moved
    # row 0's autoreset stays pending while it stands still, and happens when it is active again
    last = obs[0].copy()
    obs, r, term, trunc, _ = vec.step(a, active=np.array([False, True]))
    np.testing.assert_array_equal(obs[0], last)
    assert vec.unwrapped._autoreset[0] and r[0] == 0.0
    obs, r, term, trunc, _ = vec.step(a)
    assert not vec.unwrapped._autoreset[0] and r[0] == 0.0 and not (term[0] or trunc[0])
    with pytest.raises(InvalidParameterError, match="active"):
        vec.step(a, active=np.array([1, 0]))


def test_batched_evaluation_is_the_policy_through_the_single_limb(tiny_run):
    """evaluate_rows' episode on seed s == the policy deciding every action_hold steps through
    HumanLimb on seed s: steps, success, path error and effort, bit for bit."""
    from agents.learned import evaluate_rows

    op = PolicyOperator.load(tiny_run / "pg-exp1")
    hold = op.action_hold
    seeds = [21, 22, 23]
    rows = evaluate_rows(op, ENV_ID, seeds, max_episode_steps=60, rows=2, resolver="pg-exp1",
                         task="random-reach")  # two batches, the second half empty
    assert [r["seed"] for r in rows] == seeds
    for r in rows:
        env = HumanLimb(gym.make(ENV_ID, resolver="pg-exp1", task="random-reach",
                                 max_episode_steps=60), op.human)  # one control step a call
        obs, info = env.reset(seed=r["seed"])
        info = episode_info(env, info)
        dt = float(info["control_dt"])
        k, err2, effort, done = 0, 0.0, 0.0, False
        while not done:
            if k % hold == 0:
                action = op.decide(obs[None])[0]
            obs, _, term, trunc, info = env.step(action)
            err2 += float(info["path_error"]) ** 2
            effort += float(np.linalg.norm(info["limb_force"][:2])) * dt
            k, done = k + 1, term or trunc
        assert (r["steps"], r["success"]) == (k, bool(info["is_success"]))
        # the policy is evaluated row by row, so a batch of rows gives each its own episode
        assert r["path_error_rms_m"] == np.sqrt(err2 / k)
        assert r["effort_Ns"] == pytest.approx(effort, rel=1e-12)
    with pytest.raises(InvalidParameterError, match="at least one seed"):
        evaluate_rows(op, ENV_ID, [])


def test_the_row_wise_policy_is_sb3s_action_and_each_rows_bits_ignore_the_batch(tiny_run):
    op = PolicyOperator.load(tiny_run / "pg-exp1")
    rng = np.random.default_rng(0)
    x = rng.normal(size=(257, op.forward.input_size)).astype(np.float32)
    batch = op.forward(x)
    assert batch.dtype == np.float64 and batch.shape == (257, 3)
    for n in (0, 1, 128, 256):  # alone, and inside batches of other sizes
        np.testing.assert_array_equal(op.forward(x[n:n + 1])[0], batch[n])
        np.testing.assert_array_equal(op.forward(x[max(n - 3, 0):n + 5])[min(n, 3)], batch[n])
    sb3, _ = op.policy.predict(x, deterministic=True)  # torch, float32
    np.testing.assert_allclose(batch, sb3, atol=1e-4)
    assert np.abs(batch - sb3).max() > 0.0 or np.array_equal(batch, sb3)
    with pytest.raises(InvalidParameterError, match=r"shape \(N, "):
        op.forward(x[:, :-1])


def test_a_studys_learned_people_run_as_rows_and_give_the_one_at_a_time_rows(tiny_run, tmp_path):
    from mm_phri_env.study.config import StudyConfig
    from mm_phri_env.study.runner import group_key, jobs, run_group, run_job

    config = StudyConfig(tasks=("random-reach",), profiles=(), trajectory=False, max_seconds=3.0,
                         seeds=(0, 1, 2), resolvers=("pg-exp1",),
                         policies=({"path": str(tiny_run / "mpp"), "name": "m"},))
    js = jobs(config, tmp_path)
    assert len(js) == 3 and len({group_key(j) for j in js}) == 1 and group_key(js[0]) is not None
    grouped = run_group([(j, None) for j in js])
    for job, row in zip(js, grouped, strict=True):
        alone = run_job(job)
        assert set(alone) == set(row)
        for key, value in alone.items():  # cell for cell, as the rows file writes them
            assert str(value) == str(row[key]), key
    assert len({row["tracking_rms"] for row in grouped}) == 3  # three seeds, three episodes
