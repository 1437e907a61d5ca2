import dataclasses
import itertools
import math

import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from agents import (
    FEATURES,
    HumanModel,
    IntendedPath,
    ScriptedOperator,
    ThreeCompartmentFatigue,
    minimum_jerk,
    sample_population,
)
from agents.human import PARAMETERS
from agents.intention import PEAK_OVER_MEAN, corner_rests, path_corners
from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import InvalidParameterError

DT = 0.01
SCALE = np.array([150.0, 150.0, 20.0])


def _info(ref_pose, ref_vel, ee, vel, segment=None):
    T = len(ref_pose)
    return {"reference": {"pose": ref_pose, "velocity": ref_vel,
                          "segment": np.zeros(T, int) if segment is None else segment},
            "wrench_scale": SCALE, "control_dt": DT, "ee_pose": ee, "ee_velocity": vel}


def _only(*features, **params):
    off = [f for f in FEATURES if f not in features]
    return HumanModel(**params).without(*off)


# -- the model ---------------------------------------------------------------------------------


def test_every_parameter_is_documented_with_unit_and_source():
    doc = HumanModel.__doc__
    for name, (unit, _, source) in PARAMETERS.items():
        assert f"{name}:" in doc and unit and source, name
    for f in FEATURES:
        assert f in doc


@pytest.mark.parametrize(("field", "value", "match"), [
    ("stiffness", -1.0, r"stiffness must lie in \(0, 5000\] N/m"),
    ("reaction_delay", 2.0, r"reaction_delay must lie in \[0, 1\] s"),
    ("preferred_speed", float("nan"), "preferred_speed"),
    ("max_force", "80", "max_force must be a number"),
    ("noise", "yes", "noise must be True or False"),
    ("tremor_frequency", True, "tremor_frequency must be a number"),
])
def test_bad_parameters_name_the_range(field, value, match):
    with pytest.raises(InvalidParameterError, match=match):
        HumanModel(**{field: value})


def test_switches_and_dict_round_trip():
    m = HumanModel().without("tremor", "fatigue")
    assert not m.tremor and not m.fatigue and m.noise
    assert HumanModel.from_dict(m.to_dict()) == m
    with pytest.raises(InvalidParameterError, match="valid: intention"):
        m.without("telepathy")
    with pytest.raises(InvalidParameterError, match="unknown HumanModel field"):
        HumanModel.from_dict({"strength": 1.0})
    with pytest.raises(InvalidParameterError, match="cannot exceed max_voluntary_force"):
        HumanModel(max_force=300.0, max_voluntary_force=250.0)


# -- intention: minimum jerk --------------------------------------------------------------------


def test_minimum_jerk_closed_form():
    s, ds = minimum_jerk(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(ds, [0.0, 1.875, 0.0])
    tau = np.linspace(0, 1, 1001)
    s, ds = minimum_jerk(tau)
    np.testing.assert_allclose(np.gradient(s, tau), ds, atol=1e-3)  # ds is the derivative


def test_free_reach_speed_profile_is_bell_shaped():
    corners = np.array([[0.0, 0.0, 0.0], [1.2, 0.5, 0.0]])
    path = IntendedPath(corners, preferred_speed=0.4)
    t = np.arange(0, 6.0, DT)
    speed = np.array([np.linalg.norm(path.intended(tk)[1][:2]) for tk in t])
    moving = speed > 1e-9
    mean = np.linalg.norm(corners[1, :2]) / (np.count_nonzero(moving) * DT)
    assert speed.max() / mean == pytest.approx(PEAK_OVER_MEAN, rel=0.01)
    k = int(np.argmax(speed))
    assert abs(k * DT - np.count_nonzero(moving) * DT / 2) < 0.02  # peak in the middle
    assert np.all(np.diff(speed[: k + 1]) >= -1e-12) and np.all(np.diff(speed[k:]) <= 1e-12)


def test_the_plan_waits_at_corners_and_replans_smoothly_when_it_falls_behind():
    corners = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    path = IntendedPath(corners, preferred_speed=0.5, replan_distance=0.1)
    path.update(3.0, np.array([0.95, 0.0]), 0.0)  # reach over, the end effector not there yet
    assert path.segment == 1 and path.replans == 0
    path.update(3.0, np.array([0.99, 0.0]), 0.01)
    assert path.segment == 2 and path.corner_errors == [pytest.approx(0.01)]
    before = [path.intended(3.6 - DT), path.intended(3.6)]
    path.update(3.6, np.array([1.0, 0.05]), 0.1)  # the end effector lags behind the intention
    assert path.replans == 1
    after = path.intended(3.6)
    # a re-plan starts from the intended motion's current state: no jump in position or velocity
    np.testing.assert_allclose(after[0], before[1][0], atol=1e-12)
    np.testing.assert_allclose(after[1], before[1][1], atol=1e-12)
    # and it slows the intention: the reach is re-timed for the distance left to the end effector
    # (the first plan would have been at y = 0.94 by then)
    assert path.intended(4.6)[0][1] < 0.9


def test_quintic_replan_is_continuous_to_the_acceleration():
    from agents.intention import evaluate_quintic, quintic

    rng = np.random.default_rng(0)
    p0, v0, a0, p1 = (rng.normal(size=(5, 2)) for _ in range(4))
    T = rng.uniform(0.5, 3.0, 5)
    c = quintic(p0, v0, a0, p1, T)
    x, v, a = evaluate_quintic(c, np.zeros(5))
    np.testing.assert_allclose(np.stack([x, v, a]), np.stack([p0, v0, a0]), atol=1e-12)
    x, v, a = evaluate_quintic(c, T)
    np.testing.assert_allclose(x, p1, atol=1e-9)
    np.testing.assert_allclose(np.stack([v, a]), 0.0, atol=1e-8)


def test_reach_duration_spends_the_planned_force():
    from agents.intention import reach_duration

    D, F, M, C = 0.8, 25.0, 20.0, 120.0
    T = float(reach_duration(np.array([D]), np.array([10.0]), np.array([F]), np.array([M]),
                             np.array([C]), 0.3)[0])
    t = np.linspace(0, T, 20001)
    s, ds = minimum_jerk(t / T)
    v = D * ds / T
    a = np.gradient(v, t)
    peak = np.max(C * np.abs(v) + M * np.abs(a))  # the plan's bound: the magnitudes' sum
    assert peak == pytest.approx(F, rel=2e-3)
    assert float(reach_duration(np.array([D]), np.array([0.1]), np.array([F]), np.array([M]),
                                np.array([C]), 0.3)[0]) == pytest.approx(D / 0.1)  # speed bound


def test_path_corners_are_the_segment_ends():
    pose = np.array([[0, 0, 1.0], [0.5, 0, 1], [1, 0, 1], [1, 0.5, 1], [1, 1, 1]])
    seg = np.array([0, 0, 1, 1, 1])  # a segment's first sample is its start (waypoint_path)
    np.testing.assert_array_equal(path_corners(pose, seg), pose[[0, 2, 4]])


def test_a_rest_on_the_path_is_one_corner_with_its_rest():
    from mm_phri_env.tasks.trajectories import waypoint_path

    pts = [[0, 0], [1, 0], [0, 0], [1, 0], [0, 0]]
    plain = waypoint_path(pts, DT)
    rested = waypoint_path(pts, DT, dwell=[0, 0, 2.5, 0, 0])
    assert rested.t[-1] == pytest.approx(plain.t[-1] + 2.5)
    c, r = corner_rests(rested.pose, rested.segment, rested.t)
    np.testing.assert_array_equal(c, pts)  # the rest adds no corner ...
    np.testing.assert_allclose(r, [0, 0, 2.5, 0, 0])  # ... it waits at the third
    np.testing.assert_array_equal(path_corners(plain.pose, plain.segment), c)
    held = rested.segment == 2
    assert np.all(rested.pose[held] == [0, 0]) and np.all(rested.velocity[held] == 0)
    with pytest.raises(InvalidParameterError, match="first and last"):
        waypoint_path(pts, DT, dwell=[1, 0, 0, 0, 0])
    with pytest.raises(InvalidParameterError, match="dwell must be"):
        waypoint_path(pts, DT, dwell=[0, -1, 0, 0, 0])


def test_the_plan_waits_out_a_rest_at_its_corner():
    from agents.intention import ReachPlanner

    corners = np.array([[0, 0, 0.0], [0.3, 0, 0], [0, 0, 0]])
    pl = ReachPlanner(1, "planar", settle_speed=0.05)
    pl.reset_rows(np.array([0]), [corners], [np.zeros((3, 2))], [np.ones(3)], np.array([0.2]),
                  np.array([np.inf]), np.array([1.0]), np.array([1.0]), np.array([0.03]),
                  np.array([np.inf]), rests=[np.array([0.0, 4.0, 0.0])])
    T1 = float(pl.T[0])
    moved_on = None
    for k in range(2000):  # the hand follows the intention exactly
        t = np.array([k * DT])
        x, v, _ = pl.intended(t)
        pl.update(t, x, np.linalg.norm(v, axis=1))
        if pl.k[0] == 2 and moved_on is None:
            moved_on = k * DT
    assert moved_on == pytest.approx(T1 + 4.0, abs=2 * DT)


# -- delay, tremor, noise, fatigue --------------------------------------------------------------


def _forces(model, ee_traj, ref=None, seed=0):
    T = len(ee_traj)
    ref_pose = np.zeros((T, 3)) if ref is None else ref
    ref_vel = np.zeros((T, 3))
    op = ScriptedOperator(model)
    vel = np.gradient(ee_traj, DT, axis=0)
    op.reset(_info(ref_pose, ref_vel, ee_traj[0], vel[0]), np.random.default_rng(seed))
    out = []
    for k in range(T):
        op.act(np.zeros(22), _info(ref_pose, ref_vel, ee_traj[k], vel[k]))
        out.append(op.last_force.copy())
    return np.array(out)


def test_all_features_off_is_a_plain_spring_damper_follower():
    m = _only()
    rng = np.random.default_rng(1)
    T = 50
    ref = np.cumsum(rng.normal(0, 0.01, (T, 3)), axis=0)
    rv = rng.normal(0, 0.1, (T, 3))
    op = ScriptedOperator(m)
    op.reset(_info(ref, rv, ref[0], rv[0]), np.random.default_rng(0))
    for k in range(T - 1):
        ee, v = ref[k] + 0.02, rv[k] * 0.5
        a = op.act(np.zeros(22), _info(ref, rv, ee, v))
        e = ref[k + 1] - ee
        e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
        expect = np.array([300.0, 300.0, 5.0]) * e + np.array([30.0, 30.0, 0.5]) * (rv[k + 1] - v)
        np.testing.assert_allclose(op.last_force, expect, atol=1e-12)
        np.testing.assert_allclose(a, np.clip(expect / SCALE, -1, 1), atol=1e-6)


def test_the_delay_shifts_the_force_response_by_the_delay():
    t = np.arange(0, 8, DT)
    rng = np.random.default_rng(2)
    x = np.convolve(rng.normal(0, 0.02, t.size), np.ones(20) / 20, mode="same")  # a smooth wander
    ee = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    now = _forces(_only(), ee)[:, 0]
    late = _forces(_only("delay", reaction_delay=0.15), ee)[:, 0]
    lags = np.arange(0, 40)
    corr = [np.corrcoef(now[: t.size - k], late[k:])[0, 1] for k in lags]
    assert int(lags[np.argmax(corr)]) == 15 and max(corr) > 0.999


@pytest.mark.parametrize(("freq", "amp", "lo", "hi"), [(10.0, 5e-5, 0.05, 0.5), (5.0, 1.5e-3, 0.5, 5.0)])
def test_tremor_is_a_narrow_band_force_of_the_hand(freq, amp, lo, hi):
    T = 8192
    model = _only("tremor", tremor_frequency=freq, tremor_amplitude=amp)
    f = _forces(model, np.zeros((T, 3)))[:, 0]
    spec = np.abs(np.fft.rfft(f - f.mean())) ** 2
    hz = np.fft.rfftfreq(T, DT)
    band = np.abs(hz - freq) <= 1.0
    near = (np.abs(hz - freq) > 1.0) & (np.abs(hz - freq) <= 3.0)
    # most power inside ±1 Hz, and the band stands far above its neighbours per hertz
    assert spec[band].sum() / spec.sum() > 0.7
    assert spec[band].mean() > 10.0 * spec[near].mean()
    # not one sine line: the power spreads over many bins
    assert np.count_nonzero(spec[band] > 0.1 * spec[band].max()) > 5
    # its size: the hand's mass times the tremor's acceleration, inside the sources' order
    amplitude = np.sqrt(2.0) * f.std()
    assert amplitude == pytest.approx(model.tremor_force(), rel=0.35)
    assert lo <= amplitude <= hi


def test_a_ceiling_is_a_ceiling_noise_and_tremor_included():
    ref = np.tile([1.0, 1.0, 0.0], (3000, 1))  # far away: the person pushes at its limit
    m = HumanModel(max_force=40.0, tremor_amplitude=2e-3, tremor_frequency=5.0, noise_floor=2.0,
                   noise_slope=0.08).without("intention", "fatigue", "pacing")
    f = _forces(m, np.zeros((3000, 3)), ref=ref)
    norm = np.linalg.norm(f[:, :2], axis=1)
    assert norm.max() <= 40.0 + 1e-9
    # the voluntary force keeps a margin below the ceiling: at the ceiling it still trembles
    spec = np.abs(np.fft.rfft(norm[500:] - norm[500:].mean())) ** 2
    hz = np.fft.rfftfreq(norm[500:].size, DT)
    assert spec[np.abs(hz - 5.0) <= 1.0].mean() > 10.0 * spec[(hz > 8.0) & (hz < 12.0)].mean()
    assert np.mean(norm > 0.98 * 40.0) < 0.01


def test_motor_noise_grows_with_force():
    # the twitch-shaped noise is correlated over about 0.1 s: 200 s give its SD to a few per cent
    ee = np.zeros((20000, 3))
    far = np.tile([0.0, 0.0, 0.0], (20000, 1))
    quiet = _forces(_only("noise"), ee, ref=far)[100:, 0]
    ref = np.tile([0.15, 0.0, 0.0], (20000, 1))  # a 45 N pull
    loud = _forces(_only("noise"), ee, ref=ref)[100:, 0]
    assert quiet.std() == pytest.approx(0.2, rel=0.05)  # the floor, stated at the force
    assert loud.std() == pytest.approx(0.2 + 0.02 * 45.0, rel=0.05)  # floor + slope · |F|
    # shaped by the twitch: smooth from step to step, where white noise of that SD would jump
    assert np.percentile(np.abs(np.diff(loud)), 99.9) < 0.5 * 3.3 * np.sqrt(2.0) * loud.std()


def test_the_twitch_filter_is_the_fuglevand_twitch_with_unit_variance():
    from agents.body import twitch_gain

    dt, T = 0.01, 0.06
    a = math.exp(-dt / T)
    y = np.zeros((2, 1))
    impulse = []
    for n in range(400):
        z = np.array([1.0 if n == 0 else 0.0])
        y[0] = y[0] + (1 - a) * (z - y[0])
        y[1] = y[1] + (1 - a) * (y[0] - y[1])
        impulse.append(float(y[1, 0]))
    n = np.arange(400)
    np.testing.assert_allclose(impulse, (1 - a) ** 2 * (n + 1) * a**n, rtol=1e-9, atol=1e-300)
    # the twitch t/T·e^(1 − t/T) peaks at the contraction time: the sampled response one step before
    assert int(np.argmax(impulse)) == round(T / dt) - 1
    assert np.sum(np.square(impulse)) * twitch_gain(a) ** 2 == pytest.approx(1.0, rel=1e-9)


def test_fatigue_lowers_the_force_over_a_long_push_and_recovers():
    fat = ThreeCompartmentFatigue(0.0182, 0.00168)
    delivered = [fat.step(0.6, 0.01) for _ in range(30000)]  # 300 s at 60 % of the maximum
    assert delivered[0] == 1.0 and delivered[1000] == 1.0  # a fresh person pushes as meant ...
    assert min(delivered) < 0.8  # ... then the force falls
    tired = fat.capacity
    for _ in range(6000):  # 10 minutes of rest
        fat.step(0.0, 0.1)
    # stable for any period: the substeps keep recruitment_gain · h ≤ 0.5
    coarse = ThreeCompartmentFatigue(0.0182, 0.00168, recruitment_gain=100.0)
    out = [coarse.step(0.5, 0.04) for _ in range(200)]
    assert min(out) == 1.0 and abs(coarse.active - 0.5) < 0.01
    assert fat.capacity > tired + 0.1
    assert abs(fat.resting + fat.active + fat.fatigued - 1.0) < 1e-9


def test_fatigue_in_the_operator_lowers_a_long_push():
    ref = np.tile([1.0, 0.0, 0.0], (30000, 1))  # far away: the person pushes at its limit
    ee = np.zeros((30000, 3))
    m = _only("fatigue", "force_limit", max_force=80.0, max_voluntary_force=120.0)
    f = _forces(m, ee, ref=ref)[:, 0]
    assert f[0] == pytest.approx(80.0) and f[100] == pytest.approx(80.0)  # no lag when fresh
    assert f[-1] < 0.8 * 80.0  # five minutes later it pushes less


def test_force_limit():
    ref = np.tile([1.0, 1.0, 0.0], (10, 1))
    f = _forces(_only("force_limit", max_force=50.0), np.zeros((10, 3)), ref=ref)
    np.testing.assert_allclose(np.linalg.norm(f[:, :2], axis=1), 50.0)


def test_3cc_endurance_times_match_the_shoulder_fit():
    from agents.fatigue import endurance_time

    F, R = 0.0182, 0.00168  # Frey-Law, Looft and Heitsman (2012), shoulder: fits ET to 2.7 s RMS
    for load in (0.5, 0.2):
        fat = ThreeCompartmentFatigue(F, R, rest_recovery=15.0)
        t = 0.0
        while fat.step(load, 0.01) >= 1.0 and t < 3600:
            t += 0.01
        # the simulated endurance time is the model's closed form (recruitment takes a second)
        assert t == pytest.approx(endurance_time(load, F, R), abs=2.0)
    assert endurance_time(0.5, F, R) == pytest.approx(57.6, abs=1.0)  # ≈ 60 s at 50 % MVC
    assert endurance_time(0.2, F, R) == pytest.approx(274.0, abs=3.0)


def test_3cc_r_recovers_between_pushes_and_sustains_a_light_duty_cycle():
    F, R = 0.0182, 0.00168
    plain = ThreeCompartmentFatigue(F, R, rest_recovery=1.0)
    rested = ThreeCompartmentFatigue(F, R, rest_recovery=15.0)
    delivered = []
    for _ in range(180):  # 60 minutes of push 10 s at 14 % MVC, rest 10 s
        for _ in range(1000):
            delivered.append(rested.step(0.14, 0.01))
            plain.step(0.14, 0.01)
        for _ in range(1000):
            rested.step(0.0, 0.01)
            plain.step(0.0, 0.01)
    assert min(delivered) == 1.0  # sustainable for an hour (Björkstén and Jonsson 1977)
    assert rested.capacity > 0.85 > plain.capacity  # the rest multiplier is what recovers


def test_n_people_in_rows_act_bit_for_bit_as_n_single_people_through_resets():
    import mm_phri_env.envs.vector  # noqa: F401

    users = sample_population(2, 0, "novice") + sample_population(1, 0, "impaired")
    N = len(users)
    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=N, vectorization_mode="vector_entry_point",
                       task="random-reach", max_episode_steps=300)
    obs, infos = vec.reset(seed=[10, 11, 12])
    crowd = ScriptedOperator(users)
    crowd.reset(infos)
    singles = [gym.make("mm_phri_env/PlanarMM-v0", task="random-reach", max_episode_steps=300)
               for _ in range(N)]
    ops = [ScriptedOperator(u) for u in users]
    states = []
    for i in range(N):
        o, info = singles[i].reset(seed=10 + i)
        ops[i].reset(episode_info(singles[i], info))
        states.append([o, info, False])
    resets = 0
    for _ in range(700):  # two and a half episodes each: the autoreset rows start anew
        actions = crowd.act(obs, infos)
        for i in range(N):
            o, info, done = states[i]
            if done:  # the vector env resets this row in this step (its action is ignored)
                o, info = singles[i].reset()
                ops[i].reset(episode_info(singles[i], info))
                states[i] = [o, info, False]
                resets += 1
                continue
            a = ops[i].act(o, info)
            np.testing.assert_array_equal(actions[i], a)
            o, r, term, trunc, info = singles[i].step(a)
            states[i] = [o, info, term or trunc]
        obs, rewards, term, trunc, infos = vec.step(actions)
    assert resets >= N


@pytest.mark.parametrize(("env_id", "steps"), [("mm_phri_env/PlanarMM-v0", 1200),
                                               ("mm_phri_env/MobileUR10e-v0", 600)])
def test_the_compiled_person_is_its_numpy_reference_bit_for_bit(env_id, steps):
    import mm_phri_env.envs.vector  # noqa: F401

    # every profile, each feature off alone, all off, and a hard-pushing person the ceiling clips
    users = [u for p in ("expert", "novice", "elderly", "impaired") for u in sample_population(1, 3, p)]
    users += [users[1].without(f) for f in FEATURES] + [users[2].without(*FEATURES)]
    users += [dataclasses.replace(users[3], stiffness=4000.0, max_force=25.0, seed=9, relax=False,
                                  ease_off=False),
              dataclasses.replace(users[0], replan_distance=0.01, seed=10)]  # one who re-plans
    N = len(users)
    vec = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point",
                       max_episode_steps=steps)
    obs, infos = vec.reset(seed=list(range(N)))
    fast, ref = ScriptedOperator(users), ScriptedOperator(users, compiled=False)
    fast.reset(infos, [np.random.default_rng(s) for s in range(N)])
    ref.reset(infos, [np.random.default_rng(s) for s in range(N)])
    clipped = replans = moves = 0
    for _ in range(steps + 100):  # through the autoresets of every row
        a = fast.act(obs, infos)
        np.testing.assert_array_equal(a, ref.act(obs, infos))
        np.testing.assert_array_equal(fast.last_force, ref.last_force)
        np.testing.assert_array_equal(fast.last_intended, ref.last_intended)
        d = 2 if "Planar" in env_id else 3
        clipped = max(clipped, float(np.linalg.norm(fast.last_force[N - 2, :d])))
        replans = max(replans, int(fast.replans.sum()))
        moves = max(moves, sum(map(len, fast.corner_errors)))
        obs, _, _, _, infos = vec.step(a)
    np.testing.assert_array_equal(fast.fatigue_capacity, ref.fatigue_capacity)
    np.testing.assert_array_equal(fast.replans, ref.replans)
    assert fast.corner_errors == ref.corner_errors
    assert replans > 0 and moves > 0  # both of the planner's rare paths ran
    assert clipped >= fast.body.voluntary_force[N - 2]  # the hard pusher pushed at its ceiling
    vec.close()


def test_the_compiled_body_is_its_numpy_reference_bit_for_bit():
    from agents.body import Body
    from agents.human import PARAMETERS

    users = [u for p in ("expert", "elderly", "impaired") for u in sample_population(2, 1, p)]
    users[0] = users[0].without("noise", "fatigue")
    p = {f: np.array([getattr(u, f) for u in users], dtype=np.float64) for f in PARAMETERS}
    on = {f: np.array([getattr(u, f) for u in users], dtype=bool) for f in FEATURES}
    lin = np.array([True, True, True, False, False, False])
    bodies = [Body(p, on, lin, DT, compiled=c) for c in (True, False)]
    rows = np.arange(len(users))
    for b in bodies:
        b.reset_rows(rows, [np.random.default_rng(i) for i in rows],
                     np.random.default_rng(7).uniform(0, 6, (len(users), 3)),
                     np.random.default_rng(8).standard_normal((len(users), 2, 3)))
    rng = np.random.default_rng(0)
    for _ in range(700):  # past two blocks of random numbers, and into fatigue and the ceilings
        meant = rng.normal(0.0, 60.0, (len(users), 6)) + 40.0
        keep = meant.copy()
        out = [b.push(meant) for b in bodies]
        np.testing.assert_array_equal(meant, keep)  # the caller's force is not touched
        np.testing.assert_array_equal(out[0], out[1])
        np.testing.assert_array_equal(bodies[0].muscle_force, bodies[1].muscle_force)
    np.testing.assert_array_equal(bodies[0].capacity(), bodies[1].capacity())
    assert bodies[0].capacity().min() < 0.95  # they tired


def test_every_person_has_its_own_stream():
    a, b = sample_population(2, 0, "expert")
    assert a.seed != b.seed
    same_params = HumanModel.from_dict({**b.to_dict(), **{k: v for k, v in a.to_dict().items()
                                                          if k != "seed"}})
    env = gym.make("mm_phri_env/PlanarMM-v0", task="random-reach")
    out = []
    for person in (a, same_params, a):
        obs, info = env.reset(seed=3)
        info = episode_info(env, info)
        op = ScriptedOperator(person)
        op.reset(info, np.random.default_rng(3))
        out.append(np.array([op.act(obs, info) for _ in range(50)]))
    assert not np.array_equal(out[0], out[1])  # one env seed, two people: different
    np.testing.assert_array_equal(out[0], out[2])  # the same person and seed: the same
    # without a generator: deterministic across runs, different across episodes
    runs = []
    for _ in range(2):
        op = ScriptedOperator(a)
        eps = []
        for _ in range(2):
            obs, info = env.reset(seed=3)
            info = episode_info(env, info)
            op.reset(info)
            eps.append(np.array([op.act(obs, info) for _ in range(50)]))
        runs.append(eps)
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert not np.array_equal(runs[0][0], runs[0][1])


def test_populations_keep_their_seeds_and_old_files_load(tmp_path):
    import json

    from agents import load_population, save_population

    users = sample_population(3, 7, "elderly")
    path = save_population(tmp_path / "u.json", users)
    assert load_population(path) == users
    payload = json.loads(path.read_text())
    for u in payload["users"]:  # a file written before people had seeds or the new parameters
        for key in ("seed", "comfortable_force", "hand_mass", "pacing", "variability"):
            u.pop(key)
    path.write_text(json.dumps(payload))
    old = load_population(path)
    assert [u.seed for u in old] == [0, 1, 2]
    assert old[0].max_force == users[0].max_force


# -- in the environment -------------------------------------------------------------------------


def _episode(model, seed, resolver="pg-exp1", task="paper-rectangle", env_id="mm_phri_env/PlanarMM-v0"):
    env = gym.make(env_id, resolver=resolver, task=task)  # the env's own time limit
    obs, info = env.reset(seed=seed)
    info = episode_info(env, info)
    op = ScriptedOperator(model)
    op.reset(info, np.random.default_rng(seed))
    forces, errs, speeds, poses, reach = [], [], [], [], []
    done = False
    d = 2 if env_id.endswith("PlanarMM-v0") else 3
    while not done:
        a = op.act(obs, info)
        obs, r, term, trunc, info = env.step(a)
        forces.append(op.last_force[:d].copy())
        errs.append(info["path_error"])
        speeds.append(np.linalg.norm(info["ee_velocity"][:d]))
        poses.append(info["ee_pose"][:d].copy())
        reach.append(int(op.planner.k[0]))
        done = term or trunc
    f = np.array(forces)
    norm = np.linalg.norm(f, axis=1)
    return {"success": info["is_success"], "truncated": trunc, "time": len(forces) * DT,
            "forces": f, "norm": norm, "moving_force": float(norm[np.array(speeds) > 0.02].mean()),
            "at_ceiling": float(np.mean(norm >= 0.98 * model.max_force)),
            "jump999": float(np.quantile(np.abs(np.diff(f, axis=0)).max(axis=1), 0.999)),
            "path_error": np.sqrt(np.mean(np.square(errs))), "speeds": np.array(speeds),
            "poses": np.array(poses), "corner_error": float(np.mean(op.corner_errors or [0.0])),
            "reach": np.array(reach)}


def test_same_seed_same_episode():
    user = sample_population(1, 3, "novice")[0]
    a = _episode(user, 5, task="random-reach")["forces"]
    b = _episode(user, 5, task="random-reach")["forces"]
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("profile", ["expert", "novice", "elderly", "impaired"])
def test_every_profile_pushes_the_ur10e_out_and_back_as_a_person_would(profile):
    user = sample_population(1, 0, profile)[0]
    e = _episode(user, 0, resolver="pg-physical", task="edge-and-back",
                 env_id="mm_phri_env/MobileUR10e-v0")
    assert e["success"] and not e["truncated"]  # within the env's default time limit
    assert e["at_ceiling"] <= 0.01
    assert 8.0 <= e["moving_force"] <= 40.0  # the guiding band, widened
    # smooth: no force steps. A pathological tremor of newtons at 4–6 Hz changes the force by
    # up to a few newtons a step by itself: without it the impaired person's force is as smooth
    if profile != "impaired":
        assert e["jump999"] <= 3.0
    else:
        assert _episode(user.without("tremor"), 0, resolver="pg-physical", task="edge-and-back",
                        env_id="mm_phri_env/MobileUR10e-v0")["jump999"] <= 3.0
    out = e["poses"][:, 0] - e["poses"][0, 0]
    assert out.max() - 0.9 <= 0.05  # the outer point is not overshot by more than 5 cm
    assert e["speeds"][-1] < 0.05  # success only once settled
    from agents.measures import peak_over_mean_speed, tremor_band

    ratios = peak_over_mean_speed(e["speeds"], e["reach"])
    assert ratios.size >= 1 and np.all((ratios >= 1.6) & (ratios <= 2.1))  # bell-shaped
    amp, band = tremor_band(e["forces"], DT, user.tremor_frequency)
    if profile == "impaired":
        # a grade-1 pathological tremor, 0.5–2.5 mm at 4–6 Hz: about a newton, its band 6× its
        # neighbours; at grade 2 (2.5–5 mm) it stands ten times above them, the noise being
        # shaped by the twitch (low-passed)
        assert 0.3 <= amp <= 6.0 and band >= 4.0
        moderate = sample_population(1, 0, "impaired", tremor_grade=2)[0]
        f2 = _episode(moderate, 0, resolver="pg-physical", task="edge-and-back",
                      env_id="mm_phri_env/MobileUR10e-v0")["forces"]
        amp2, band2 = tremor_band(f2, DT, moderate.tremor_frequency)
        assert amp2 > 1.5 * amp and band2 >= 10.0
    elif profile == "elderly":
        # an adult's amplitude at the lower frequency of age: four times less force (F ∝ f²·A)
        # than a young adult's tremor of that amplitude, little above the noise beside it
        assert 0.05 <= amp <= 1.5 and band >= 1.2
    else:
        assert 0.05 <= amp <= 1.5 and band >= 2.0  # physiological, above the noise beside it


def test_a_repeated_push_tires_the_person_who_recovers_in_the_rests():
    user = sample_population(1, 0, "elderly")[0]
    kw = {"repeats": 3, "rest": 8.0}

    def run(model):
        env = gym.make("mm_phri_env/MobileUR10e-v0", resolver="pg-physical", task="edge-and-back",
                       task_kwargs=kw)
        obs, info = env.reset(seed=0)
        info = episode_info(env, info)
        op = ScriptedOperator(model)
        op.reset(info)
        caps, speeds, done = [], [], False
        while not done:
            obs, _, term, trunc, info = env.step(op.act(obs, info))
            caps.append(op.fatigue_capacity)
            speeds.append(np.linalg.norm(info["ee_velocity"][:3]))
            done = term or trunc
        return info["is_success"], np.array(caps), np.array(speeds)

    ok, caps, speeds = run(user)
    ok_fresh, fresh, _ = run(user.without("fatigue"))
    assert ok and ok_fresh and np.all(fresh == 1.0)
    assert len(caps) > len(fresh)  # fatigue slows the task down
    # the rests: long stretches with the hand still, in which capacity climbs back
    still = speeds < 5e-3  # at rest but for its tremor
    edges = np.flatnonzero(np.diff(still.astype(int)))
    spans = [(a + 1, b) for a, b in itertools.pairwise(edges)
             if still[a + 1] and b - a > 500]
    assert len(spans) == 2, spans  # one rest between each two of the three pushes
    for a, b in spans:
        assert caps[b] > caps[a] + 1e-3
    assert caps.min() < 0.97


def test_completion_time_varies_from_trial_to_trial_by_a_few_per_cent():
    user = sample_population(1, 0, "novice")[0]
    times = [_episode(user, s, resolver="pg-physical", task="edge-and-back",
                      env_id="mm_phri_env/MobileUR10e-v0")["time"] for s in range(10)]
    cv = np.std(times, ddof=1) / np.mean(times)
    assert 0.01 <= cv <= 0.10, times


@pytest.mark.slow
def test_the_slowest_and_fastest_profiles_complete_the_paper_path_in_the_default_limit():
    people = [sample_population(1, 0, "expert")[0], sample_population(1, 0, "impaired")[0]]
    expert, impaired = (_episode(u, 0) for u in people)
    for u, e in zip(people, (expert, impaired), strict=True):
        assert e["success"] and not e["truncated"]
        assert e["at_ceiling"] <= 0.01 and 8.0 <= e["moving_force"] <= 40.0
        # no force steps but the pathological tremor's (see the UR10e test above)
        smooth = e if u.profile != "impaired" else _episode(u.without("tremor"), 0)
        assert smooth["jump999"] <= 3.0
    assert impaired["time"] > 1.2 * expert["time"]


# -- the measures docs/humans.md reports ---------------------------------------------------------


def test_measures_read_known_signals():
    from agents.measures import overshoot, peak_over_mean_speed, tremor_band

    tau = np.linspace(0.0, 1.0, 2001)
    bell = 30 * tau**2 * (1 - tau) ** 2  # minimum jerk
    flat = np.minimum(np.minimum(tau, 1 - tau) * 10, 1.0)  # a trapezoid, nearly a plateau
    speed = np.concatenate([bell, np.zeros(20), flat, np.zeros(20), bell[:1200]])
    reach = np.repeat([1, 2, 3], [2021, 2021, 1200])
    ratios = peak_over_mean_speed(speed, reach)
    # the last reach never slows down again (the episode ended on success): left out
    # closed forms: 1.875 / 1.0782 = 1.739 for minimum jerk, 1 / (0.9 / 0.996) for the trapezoid
    np.testing.assert_allclose(ratios, [1.739, 0.996 / 0.9], atol=2e-3)
    t = np.arange(6000) * DT
    rng = np.random.default_rng(0)
    f = np.stack([0.5 * np.sin(2 * np.pi * 7.0 * t), np.zeros_like(t)], axis=1)
    amp, ratio = tremor_band(f + 0.01 * rng.standard_normal(f.shape), DT, 7.0)
    assert amp == pytest.approx(0.5, rel=0.02) and ratio > 100
    _, white = tremor_band(rng.standard_normal((6000, 2)), DT, 7.0)
    assert white == pytest.approx(1.0, abs=0.3)
    path = np.array([[0, 0, 0.0], [0.9, 0, 0], [0, 0, 0]])
    points = np.array([[0, 0.0, 0], [0.93, 0.1, 0], [0.01, 0, 0]])
    assert overshoot(points, path) == pytest.approx(0.03)
    assert overshoot(points * 0.5, path) == pytest.approx(0.465 - 0.9)  # stopped short


def test_the_kernels_max_and_min_are_numpys():
    from agents import _kernels

    values = [-1.0, -0.0, 0.0, 2.5, np.inf, -np.inf, np.nan]
    for a, b in itertools.product(values, values):
        for ours, theirs in ((_kernels._max, np.maximum), (_kernels._min, np.minimum)):
            got, want = ours(a, b), theirs(a, b)
            assert (np.isnan(got) and np.isnan(want)) or (
                got == want and np.signbit(got) == np.signbit(want)), (ours, a, b, got, want)


# -- the grip: intrinsic and voluntary impedance, adapting to what the person feels ---------------

GRIP_FEATURES = ("grip", "cocontraction", "relax", "slow_down", "ease_off")
LIGHT_LAGGED = {"admittance": {"mass": [20.0, 20.0, 1.176], "damping": [40.0, 40.0, 17 * 40 / 120]},
                "base_model": "lagged"}


def _light_episode(person, compiled=True, seed=3):
    from mm_phri_env.episode_log import record_episode
    from mm_phri_env.metrics import episode_metrics

    env = gym.make("mm_phri_env/PlanarMM-v0", task="random-reach", **LIGHT_LAGGED)
    m = episode_metrics(record_episode(env, ScriptedOperator(person, compiled=compiled), seed))
    env.close()
    return m


def test_the_grip_keeps_a_light_lagged_robot_stable_where_a_fixed_hand_oscillates():
    expert = sample_population(2, 7, "expert")[0]
    adapted, fixed = _light_episode(expert), _light_episode(expert.without(*GRIP_FEATURES))
    assert not fixed["success"] and fixed["share_high_force"] > 0.3  # it shakes the robot at > 60 N
    assert adapted["success"] and adapted["share_high_force"] == 0.0
    assert adapted["instability_share"] < 0.02 and adapted["moving_force"] < 40.0


def test_the_compiled_grip_is_its_numpy_reference_and_each_behaviour_engages():
    import mm_phri_env.envs.vector  # noqa: F401

    base = sample_population(2, 7, "expert")[0]
    users = [base, dataclasses.replace(base, pause_ratio=1.2, seed=4),
             dataclasses.replace(base, bearable_ratio=1.0, comfortable_force=6.0, seed=5),
             dataclasses.replace(base, primary_cv=0.5, seed=6)]  # one who misses and corrects
    users += [base.without(f) for f in GRIP_FEATURES]
    light = {**LIGHT_LAGGED, "admittance": {"mass": [11.25, 11.25, 0.66],
                                            "damping": [12.5, 12.5, 1.77]}}
    N = len(users)
    vec = gym.make_vec("mm_phri_env/PlanarMM-v0", num_envs=N, vectorization_mode="vector_entry_point",
                       task="random-reach", **light)
    obs, infos = vec.reset(seed=[3] * N)
    fast, ref = ScriptedOperator(users), ScriptedOperator(users, compiled=False)
    fast.reset(infos, [np.random.default_rng(3) for _ in range(N)])
    ref.reset(infos, [np.random.default_rng(3) for _ in range(N)])
    seen = {k: np.zeros(N) for k in ("relaxation", "cocontraction", "paused")}
    low_ease = np.ones(N)
    pieces = corrections = 0
    for _ in range(900):
        a = fast.act(obs, infos)
        np.testing.assert_array_equal(a, ref.act(obs, infos))
        g, h = fast.grip_state, ref.grip_state
        for key in g:
            np.testing.assert_array_equal(g[key], h[key])
        for key in seen:
            seen[key] = np.maximum(seen[key], g[key])
        low_ease = np.minimum(low_ease, g["ease"])
        pieces = max(pieces, int(fast.planner.left.max()))
        corrections = max(corrections, int(fast.planner.corrections.max()))
        np.testing.assert_array_equal(fast.planner.final, ref.planner.final)
        obs, _, _, _, infos = vec.step(a)
    vec.close()
    assert pieces > 0  # a long reach in sub-movements
    assert seen["relaxation"][0] > 0.5 and seen["cocontraction"][0] > 0.5  # it felt and adapted
    assert seen["paused"][1] == 1.0  # a low pause ratio holds still
    assert low_ease[2] < 0.95 and low_ease[0] == 1.0  # a weak person eases off; the expert need not
    off = {f: 4 + i for i, f in enumerate(GRIP_FEATURES)}
    assert seen["cocontraction"][off["cocontraction"]] == 0.0
    assert seen["paused"][off["slow_down"]] == 0.0 and low_ease[off["ease_off"]] == 1.0


def test_a_person_without_the_grip_features_is_the_earlier_fixed_hand():
    # with every new behaviour off the hand is F = K e(t − τ) + D ė(t − τ) + feed-forward: the
    # plan's clock is the step count and nothing scales it
    p = HumanModel(seed=2).without(*GRIP_FEATURES)
    ref_pose = np.zeros((400, 3))
    ref_pose[:, 0] = np.linspace(0.0, 0.6, 400)
    op = ScriptedOperator(p, compiled=False)
    info = _info(ref_pose, np.gradient(ref_pose, DT, axis=0), ref_pose[0], np.zeros(3))
    op.reset(info, np.random.default_rng(0))
    for _ in range(50):
        op.act(None, info)
    assert op._clock[0] == 50.0 and op.grip_state["pace"] == 1.0


def test_a_primary_movement_that_misses_is_followed_by_corrections_that_close_in():
    from agents.intention import MAX_CORRECTIONS, ReachPlanner

    pl = ReachPlanner(1, "planar", settle_speed=0.05)
    corners = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    errors = np.zeros((2, 1 + MAX_CORRECTIONS))
    errors[1] = [-2.0, 1.0, -0.5, 0.0]  # the primary undershoots
    pl.reset_rows(np.array([0]), [corners], [np.zeros((2, 2))], [np.ones(2)], np.array([0.5]),
                  np.array([np.inf]), np.array([1.0]), np.array([1.0]), np.array([0.02]),
                  np.array([np.inf]), submovements=(np.array([2.0]), np.array([0.0]),
                                                    np.array([0.1]), np.array([True]), [errors]))
    assert pl.left[0] == 1  # 3 m in two sub-movements of at most 2 m
    ends = []
    x = np.zeros((1, 2))
    for step in range(4000):  # a hand that follows the intention exactly
        t = np.array([step * 0.01])
        x, v, _ = pl.update(t, x, np.sqrt(np.sum(pl.intended(t)[1] ** 2, axis=1)))
        if not ends or pl.corrections[0] != len(ends) - 1:
            ends.append(float(pl.final[0, 0]))
    # the primary ends 2 SDs short: 0.1 s × its mean speed (1 m/s) × 2 = 0.2 m... of its last
    # piece's speed (1.5 m in 3 s: 0.5 m/s), so 0.1 m; the correction (0.1 m in 0.8 s) scatters
    # 0.1 s × 0.125 m/s × 1 SD = 12.5 mm: inside the settle distance, so one correction suffices
    assert pl.corrections[0] == 1
    np.testing.assert_allclose(ends, [2.9, 3.0125], atol=1e-12)


def test_profiles_as_published_grades_ages_and_variability():
    from agents.population import ELDERLY_TREMOR, TREMOR_GRADES

    for grade, (lo, hi) in TREMOR_GRADES.items():
        amps = [u.tremor_amplitude for u in sample_population(30, 2, "impaired", tremor_grade=grade)]
        assert lo <= min(amps) and max(amps) <= hi, grade
    # the elderly tremor's frequency follows age; its amplitude is an adult's (the novice's)
    old = sample_population(200, 2, "elderly")
    ages = np.array([u.age for u in old])
    freq = np.array([u.tremor_frequency for u in old])
    centre = np.interp(ages, *ELDERLY_TREMOR)
    assert np.all(np.abs(freq - centre) <= 1.5) and abs(np.mean(freq - centre)) < 0.1
    assert np.polyfit(ages, freq, 1)[0] < -0.04  # about −0.07 Hz a year, with the scatter
    adult = np.mean([u.tremor_amplitude for u in sample_population(200, 2, "novice")])
    assert np.mean([u.tremor_amplitude for u in old]) == pytest.approx(adult, rel=0.1)
    cv = {p: np.mean([u.pace_cv for u in sample_population(50, 2, p)])
          for p in ("expert", "novice", "elderly", "impaired")}
    assert cv["expert"] < cv["novice"] < cv["elderly"] < cv["impaired"]
    with pytest.raises(InvalidParameterError, match="tremor_grade must be one of"):
        sample_population(2, 0, "impaired", tremor_grade=5)
    with pytest.raises(InvalidParameterError, match="only for the impaired"):
        sample_population(2, 0, "expert", tremor_grade=1)
