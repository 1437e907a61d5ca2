"""The browser guide's parts: the spring, the session, the recording and the server (no browser)."""

import asyncio
import itertools
import json
import threading
import time

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env
from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, InvalidTypeError
from mm_phri_env.guide.recording import SessionRecorder, episode_metadata, load_session, replay
from mm_phri_env.guide.server import GuideServer, PortInUseError, Timing
from mm_phri_env.guide.session import (
    Session,
    SessionError,
    balanced_latin_square,
    participant_number,
    tlx_scores,
)
from mm_phri_env.guide.spring import CursorFilter, VirtualSpring

websockets_client = pytest.importorskip("websockets.sync.client")
minari = pytest.importorskip("minari")

PLANAR = "mm_phri_env/PlanarMM-v0"


# -- the spring ---------------------------------------------------------------------------------
def test_the_spring_pulls_the_handle_to_the_cursor_and_its_force_is_clipped():
    s = VirtualSpring(stiffness=200.0, damping=10.0, max_force=30.0)
    f = s.force([0.1, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.5])
    np.testing.assert_allclose(f, [200.0 * 0.1, -10.0 * 0.5])
    big = s.force([1.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    assert np.isclose(np.linalg.norm(big), 30.0) and np.isclose(big[0], big[1])
    a = s.action(np.array([15.0, -75.0]), np.array([150.0, 150.0, 20.0]))
    assert a.dtype == np.float32
    np.testing.assert_allclose(a, [0.1, -0.5, 0.0], rtol=1e-6)
    with pytest.raises(InvalidParameterError, match="max_force"):
        VirtualSpring(max_force=0.0)
    with pytest.raises(InvalidParameterError, match="stiffness"):
        VirtualSpring(stiffness=-1.0)
    with pytest.raises(InvalidTypeError, match="damping"):
        VirtualSpring(damping="soft")
    with pytest.raises(InvalidShapeError):
        s.force([0.1, 0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])


def test_the_cursor_velocity_is_its_low_passed_difference_and_zero_while_up():
    f = CursorFilter(2, 0.01, cutoff_hz=10.0)
    f.update(np.array([0.0, 0.0]))
    for k in range(1, 200):  # the cursor moves at 0.5 m/s along x
        v = f.update(np.array([0.005 * k, 0.0]))
    np.testing.assert_allclose(v, [0.5, 0.0], atol=1e-9)
    assert not f.update(None).any()


# -- the session --------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_a_balanced_latin_square_balances_the_order_and_the_carry_over(n):
    rows = balanced_latin_square(n)
    assert len(rows) == (2 * n if n % 2 and n > 1 else n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for pos in range(n):  # each condition equally often in each place
        counts = np.bincount([row[pos] for row in rows], minlength=n)
        assert (counts == counts[0]).all()
    pairs = {}
    for row in rows:  # each condition follows each other equally often
        for a, b in itertools.pairwise(row):
            pairs[(a, b)] = pairs.get((a, b), 0) + 1
    if n > 1:
        assert len(pairs) == n * (n - 1) and len(set(pairs.values())) == 1


def test_participants_are_ids_never_names():
    assert participant_number("P07") == 7
    assert participant_number("sub12") == 12
    for bad in ("Alice", "P", "07", "P-07", "Anna Smith", 7, None):
        with pytest.raises(SessionError, match="participant id"):
            participant_number(bad)


def _session_file(tmp_path, text):
    path = tmp_path / "session.toml"
    path.write_text(text)
    return path


def test_a_session_file_gives_each_participant_its_row_of_trials(tmp_path):
    path = _session_file(tmp_path, """
resolvers = ["mpp", "pg-exp1"]
tasks = ["random-reach"]
practice = 2
trials = 1
[[regimes]]
name = "heavy"
env_kwargs = {admittance = {mass = [20.0, 20.0, 1.176], damping = [120.0, 120.0, 17.0]}}
[[regimes]]
name = "light"
env_kwargs = {admittance = {mass = [11.25, 11.25, 0.6615], damping = [12.5, 12.5, 1.771]}}
""")
    s = Session.from_toml(path)
    assert [c.name for c in s.conditions] == [
        "mpp / random-reach / heavy", "mpp / random-reach / light",
        "pg-exp1 / random-reach / heavy", "pg-exp1 / random-reach / light"]
    square = balanced_latin_square(4)
    for pid, row in (("P01", 0), ("P02", 1), ("P05", 0)):
        assert [c.index for c in s.order(pid)] == square[row]
    plan = s.trial_plan("P02")
    assert len(plan) == 4 * 3
    assert [t.practice for t in plan[:3]] == [True, True, False]
    assert plan[0].seed != plan[2].seed and plan[2].seed == s.seed
    s.check_envs()
    env = s.make_env(s.conditions[1])
    np.testing.assert_allclose(env.unwrapped.admittance.params.damping[:2], [12.5, 12.5])


@pytest.mark.parametrize(("text", "match"), [
    ("resolver = ['mpp']", "unknown .*key 'resolver'.*resolvers"),
    ("practice = -1", "practice"),
    ("questionnaire = 'sus'", "questionnaire 'sus'.*nasa-tlx"),
    ("[spring]\nstiffness = -5.0", "spring: stiffness"),
    ("[spring]\nstiff = 5.0", "spring is a table"),
    ("[[regimes]]\nname = 'a'\n[[regimes]]\nname = 'a'", "listed twice"),
    ("resolvers = ['mpp', 'mpp']", "twice"),
    ("rest_seconds = 'long'", "rest_seconds"),
    ("this is not toml", "session file"),
])
def test_a_bad_session_file_is_one_named_error(tmp_path, text, match):
    with pytest.raises(SessionError, match=match):
        Session.from_toml(_session_file(tmp_path, text))


def test_a_condition_the_env_refuses_is_named_before_the_participant_starts(tmp_path):
    s = Session.from_toml(_session_file(tmp_path, "resolvers = ['nope']"))
    with pytest.raises(SessionError, match=r"condition 'nope / paper-rectangle'.*nope"):
        s.check_envs()


def test_the_nasa_tlx_takes_six_scores_in_steps_of_five():
    good = {"mental": 50, "physical": 35, "temporal": 0, "performance": 100, "effort": 55,
            "frustration": 5}
    assert tlx_scores(good) == good
    for bad in ({**good, "physical": 33}, {**good, "effort": 105}, {**good, "mental": True},
                {k: v for k, v in good.items() if k != "effort"}, "high"):
        with pytest.raises(SessionError, match="NASA-TLX"):
            tlx_scores(bad)


# -- the recording ------------------------------------------------------------------------------
def _record(rec, seed, practice, steps, rng, env_kwargs=None):
    env = gym.make(PLANAR, resolver="pg-exp1", task="random-reach", max_episode_steps=steps,
                   **(env_kwargs or {}))
    rec.begin(env, 3, {"condition": "pg-exp1 / random-reach", "practice": practice, "seed": seed,
                       "env_id": PLANAR, "resolver": "pg-exp1", "task": "random-reach",
                       "env_kwargs": env_kwargs or {}})
    rec.reset(*env.reset(seed=seed))
    while True:
        a = rng.uniform(-0.4, 0.4, 3).astype(np.float32)
        obs, reward, term, trunc, info = env.step(a)
        rec.step(a, obs, reward, term, trunc, info, lateness=0.001)
        if term or trunc:
            return rec.end_episode()


def _make(steps):
    def make(meta):
        return gym.make(meta["env_id"], resolver=meta["resolver"], task=meta["task"],
                        max_episode_steps=steps, **meta["env_kwargs"])
    return make


def test_each_trial_is_written_as_it_ends_and_replays_to_the_same_states(tmp_path):
    rng = np.random.default_rng(0)
    rec = SessionRecorder(tmp_path, "P03", {"session": "test"})
    light = {"admittance": {"mass": [11.25, 11.25, 0.6615], "damping": [12.5, 12.5, 1.771]}}
    assert _record(rec, 4, True, 60, rng) == 0
    # on disk after the first episode: a killed server would keep it
    assert load_session(tmp_path, "mm-phri/P03-v0").total_episodes == 1
    assert _record(rec, 9, False, 80, rng, light) == 1
    rec.answer("pg-exp1 / random-reach", {"mental": 10})
    ds = minari.load_dataset("mm-phri/P03-v0")  # Minari's own loader (the path the recorder set)
    assert ds.total_episodes == 2 and ds.total_steps == 140
    ep = ds[1]
    assert {"q", "q_velocity", "manipulability", "gamma", "wall_time", "lateness",
            "condition"} <= set(ep.infos)
    assert (np.diff(ep.infos["wall_time"]) >= 0).all() and (ep.infos["condition"] == 3).all()
    meta = episode_metadata(ds, 1)
    assert meta["participant"] == "P03" and meta["seed"] == 9 and meta["practice"] is False
    assert meta["env_kwargs"] == light
    for i, steps in ((0, 60), (1, 80)):
        worst = replay(ds, i, _make(steps))
        assert worst["steps"] == steps
        assert worst["observations"] == worst["q"] == worst["q_velocity"] == 0.0
    assert json.loads((tmp_path / "P03_questionnaire.json").read_text()) == {
        "pg-exp1 / random-reach": {"mental": 10}}
    # a resumed session appends to the same dataset
    again = SessionRecorder(tmp_path, "P03", {"session": "test"})
    assert _record(again, 1, False, 30, rng) == 2


# -- the server (a websocket client in place of the page) ---------------------------------------
class Running:
    """A GuideServer served from a thread of its own, for a client in the test."""

    def __init__(self, server):
        self.server = server
        self.stop = asyncio.Event()
        self._ready = threading.Event()
        self.error = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        self.loop = asyncio.new_event_loop()
        try:
            self.loop.run_until_complete(self.server.serve(self.stop, ready=lambda p: self._ready.set()))
        except BaseException as err:
            self.error = err
            self._ready.set()

    def __enter__(self):
        self.thread.start()
        assert self._ready.wait(120)
        if self.error is not None:
            raise self.error
        return self

    def __exit__(self, *exc):
        self.loop.call_soon_threadsafe(self.stop.set)
        self.thread.join(30)


def _messages(ws, until, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = json.loads(ws.recv(timeout=timeout))
        if until(m):
            return m
    raise AssertionError("the server never sent the message waited for")


def test_a_drag_moves_the_end_effector_by_the_spring_and_the_steps_are_on_time():
    server = GuideServer(free=(PLANAR, {"resolver": "pg-exp1", "task": "paper-rectangle"}),
                         port=0, speed=1.0)
    with Running(server), websockets_client.connect(f"ws://127.0.0.1:{server.port}/ws") as ws:
        ws.send(json.dumps({"type": "start"}))
        first = _messages(ws, lambda m: m["type"] == "state" and "ee" in m)
        x0, y0 = first["ee"]
        ws.send(json.dumps({"type": "cursor", "down": True, "x": x0 + 0.1, "y": y0}))
        # the admittance (C = 120 N·s/m) under the spring (K = 300 N/m) closes the gap with a
        # time constant of C/K = 0.4 s: after 3 s the handle sits at the cursor
        end = time.monotonic() + 3.0
        last = first
        while time.monotonic() < end:  # read as they come (the latest is the state now)
            m = json.loads(ws.recv(timeout=10))
            if m["type"] == "state" and "ee" in m:
                last = m
        ws.send(json.dumps({"type": "cursor", "down": False}))
        ws.send(json.dumps({"type": "cursor", "down": True, "x": "left"}))
        err = _messages(ws, lambda m: m["type"] == "error")
    assert "finite" in err["message"]
    np.testing.assert_allclose(last["ee"], [x0 + 0.1, y0], atol=2e-3)
    assert len(last["links"]) == 4 and last["trace_from"] + len(last["trace"]) > 250
    timing = server.timing.summary()
    assert timing["steps"] >= 290
    assert timing["on_time"] >= 0.95, timing  # 99 % on a quiet machine (docs); a shared one here


def test_a_second_server_on_the_port_is_one_named_error():
    first = GuideServer(port=0)
    with Running(first):
        second = GuideServer(port=first.port)
        with pytest.raises(PortInUseError, match=f"port {first.port}.*in use"):
            asyncio.run(second.serve(asyncio.Event()))


def test_timing_counts_the_steps_within_half_a_period():
    t = Timing(0.01)
    for late in [0.0001] * 98 + [0.006, 0.02]:
        t.add(late)
    s = t.summary()
    assert s["steps"] == 100 and s["on_time"] == 0.98 and s["max_ms"] == pytest.approx(20.0)


# -- recorded people beside fitted ones ----------------------------------------------------------
def _record_person(rec, model, seed):
    """A scripted person's episode recorded as the guide records a participant's."""
    from agents import ScriptedOperator
    from mm_phri_env.envs.base import episode_info
    from mm_phri_env.guide import fit as F

    meta = {"condition": "pg-exp1 / random-reach", "seed": seed, "env_id": PLANAR,
            "resolver": "pg-exp1", "task": "random-reach", "env_kwargs": {}, "practice": False}
    env = F.env_maker(meta)
    person = ScriptedOperator(model)
    rec.begin(env, 0, meta)
    obs, info = env.reset(seed=seed)
    person.reset(episode_info(env, info), np.random.default_rng(seed))
    rec.reset(obs, info)
    while True:
        a = person.act(obs, info)
        obs, r, term, trunc, info = env.step(a)
        rec.step(a, obs, r, term, trunc, info)
        if term or trunc:
            return rec.end_episode()


def test_a_recorded_simulated_person_is_fitted_back_inside_the_stated_ranges(tmp_path):
    import dataclasses

    from agents import sample_population
    from agents.human import PARAMETERS
    from mm_phri_env.guide import fit as F

    # the "participant": a scripted person of known parameters, recorded as the guide records
    true = dataclasses.replace(sample_population(1, 5, "expert")[0], preferred_speed=0.35,
                               stiffness=600.0, reaction_delay=0.15, noise_slope=0.05)
    rec = SessionRecorder(tmp_path, "P09", {})
    _record_person(rec, true, 2)
    ds = load_session(tmp_path, "mm-phri/P09-v0")
    # the replayed log is the recording (the study's measures read it as they read a person's)
    log = F.replay_log(ds, 0, F.env_maker)
    np.testing.assert_array_equal(log.arrays["q"][1:], np.asarray(ds[0].infos["q"])[1:-1])
    fit = F.fit_recording(ds, 0, F.env_maker, max_evaluations=40)
    F.check_bounds(fit.parameters)
    for name, value in fit.parameters.items():
        lo, hi, _ = PARAMETERS[name][1]
        assert lo <= value <= hi
    assert abs(fit.parameters["preferred_speed"] - 0.35) < 0.1  # the pace is found again
    rows = {r["measure"]: r for r in F.compare(fit)}
    for label in ("time [s]", "force while moving [N]", "mean speed [m/s]", "peak speed [m/s]"):
        assert rows[label]["inside"], rows[label]
    text = F.report([fit])
    assert "preferred_speed" in text and "| time [s] |" in text
    with pytest.raises(mm_phri_env.exceptions.MMPhriError, match="no dataset 'mm-phri/P10-v0'"):
        load_session(tmp_path, "mm-phri/P10-v0")


def test_a_clone_of_the_recordings_is_a_run_a_study_takes(tmp_path):
    from agents import PolicyOperator, sample_population
    from agents.limb import LimbState
    from mm_phri_env.envs.base import episode_info
    from mm_phri_env.episode_log import record_episode
    from mm_phri_env.guide import fit as F
    from mm_phri_env.guide.cloning import behaviour_clone, clone_person

    rec = SessionRecorder(tmp_path / "data", "P04", {})
    person = sample_population(1, 5, "expert")[0]
    _record_person(rec, person, 4)
    _record_person(rec, person, 5)
    ds = load_session(tmp_path / "data", "mm-phri/P04-v0")
    steps = sum(len(ds[i].actions) for i in range(2))
    # the clone's limb is transparent: the command it is fitted to gives the recorded action
    meta = episode_metadata(ds, 0)
    env = F.env_maker(meta)
    _, info = env.reset(seed=4)
    limb = LimbState(clone_person(), episode_info(env, info), np.random.default_rng(0), False, 2)
    actions = np.asarray(ds[0].actions)
    for a in actions[:20]:
        np.testing.assert_array_equal(limb.act(a * limb.scale / limb.cap)[0], a)
    folder = behaviour_clone(ds, [0, 1], F.env_maker, tmp_path / "clone", epochs=200)
    config = json.loads((folder / "config.json").read_text())
    assert config["steps"] == steps and config["loss_last"] < 0.2 * config["loss_first"]
    clone = PolicyOperator.load(folder)  # as a study's --policy loads it
    log = record_episode(F.env_maker(meta), clone, 4, max_steps=200)
    assert log.n_steps == 200 and np.abs(log.arrays["wrench"]).max() > 0.0


def test_the_shipped_session_files_load_and_their_conditions_build():
    from pathlib import Path

    files = sorted((Path(__file__).parents[1] / "studies" / "sessions").glob("*.toml"))
    assert files
    for path in files:
        s = Session.from_toml(path)
        s.check_envs()
        assert len(s.trial_plan("P01")) == len(s.conditions) * (s.practice + s.trials)


def test_the_report_sets_the_fitted_people_against_the_recordings_own_spread():
    from mm_phri_env.guide import fit as F

    def fit(i, time_rec, time_sims):
        rec = {k: 1.0 for k in F.MEASURES} | {"completion_time": time_rec}
        sims = [{k: 1.0 for k in F.MEASURES} | {"completion_time": t} for t in time_sims]
        return F.Fit(i, "mpp / random-reach", dict.fromkeys(F.FIT_BOUNDS, 0.0), rec, sims, 0.0, 1)

    # recordings of 10 and 14 s; fitted people averaging 12 s (inside) on one condition
    rows = F.condition_spread([fit(0, 10.0, [11.0, 13.0]), fit(1, 14.0, [12.0, 12.0])])
    time_row = next(r for r in rows["mpp / random-reach"] if r["measure"] == "time [s]")
    assert (time_row["low"], time_row["high"], time_row["fitted"]) == (10.0, 14.0, 12.0)
    assert time_row["inside"] and time_row["trials"] == 2
    far = F.condition_spread([fit(0, 10.0, [20.0]), fit(1, 14.0, [20.0])])
    assert not next(r for r in far["mpp / random-reach"] if r["measure"] == "time [s]")["inside"]
    assert F.condition_spread([fit(0, 10.0, [12.0])]) == {}  # one trial: no spread of its own
    assert "the recordings' spread" in F.report([fit(0, 10.0, [11.0]), fit(1, 14.0, [12.0])])
