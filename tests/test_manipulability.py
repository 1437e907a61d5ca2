import numpy as np
import pytest
from conftest import ROBOTS, random_q
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_phri_env.exceptions import UnknownNameError
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.redundancy import manipulability, manipulability_gradient


def reference_m(robot, q):
    J = robot.jacobian(q)[list(robot.manipulability_rows), robot.n_platform:]
    return np.sqrt(max(np.linalg.det(J @ J.T), 0.0))


@pytest.mark.parametrize("name", sorted(ROBOTS))
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_gradient_matches_finite_differences(name, seed):
    robot = ROBOTS[name]()
    q = random_q(robot, np.random.default_rng(seed))
    m = manipulability(robot, q)
    if m < 1e-3:  # m has a kink at singularities; FD is meaningless right there
        return
    np.testing.assert_allclose(m, reference_m(robot, q), rtol=1e-9, atol=1e-12)
    g = manipulability_gradient(robot, q)
    h = 1e-6
    fd = np.zeros(robot.n)
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = h
        fd[k] = (manipulability(robot, q + e) - manipulability(robot, q - e)) / (2 * h)
    np.testing.assert_allclose(g, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    np.testing.assert_allclose(g[: robot.n_platform][: 2], 0.0, atol=1e-12)


def test_planar_closed_form_on_all_task_rows():
    robot = planar_2p3r(manipulability_rows="task")
    Q = random_q(robot, np.random.default_rng(0), 200)
    np.testing.assert_allclose(manipulability(robot, Q), 1.3 * np.abs(np.sin(Q[:, 3])), atol=1e-12)
    # gradient of 1.3 |sin q_R2| is 1.3 sign(sin q2) cos q2 on q_R2 only
    G = manipulability_gradient(robot, Q)
    expect = np.zeros_like(Q)
    expect[:, 3] = 1.3 * np.sign(np.sin(Q[:, 3])) * np.cos(Q[:, 3])
    np.testing.assert_allclose(G, expect, atol=1e-9)


def test_maxima_match_the_notes():
    planar = planar_2p3r()
    rng = np.random.default_rng(1)
    Q = random_q(planar, rng, 20000)
    assert 2.2 < manipulability(planar, Q).max() < 2.37
    ur = mobile_ur10e()
    Q = random_q(ur, rng, 20000)
    assert 0.3 < manipulability(ur, Q).max() < 0.37
    assert 0.4 < manipulability(mobile_ur10e(manipulability_rows="translational"), Q).max() < 0.5


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_finite_at_exact_singularities(name):
    robot = ROBOTS[name]()
    configs = [np.zeros(robot.n)]
    if robot.n == 5:
        configs.append(np.array([0.3, -1.0, 0.5, 0.0, 0.0]))  # straight arm
        configs.append(np.array([0.0, 0.0, 0.5, np.pi, 0.0]))  # folded elbow, links collinear
    else:
        if len(robot.manipulability_rows) == 6:
            q = np.zeros(robot.n)
            q[robot.n_platform + 1 : robot.n_platform + 3] = (-np.pi / 2, np.pi / 2)
            configs.append(q)  # elbow bent, wrist 2 at 0: wrist singularity
        q = np.zeros(robot.n)
        q[robot.n_platform + 1] = -np.pi / 2
        configs.append(q)  # elbow straight, pointing up
    for q in configs:
        m = manipulability(robot, q)
        g = manipulability_gradient(robot, q)
        assert np.isfinite(m) and np.isfinite(g).all()
        if robot.n == 5 or len(robot.manipulability_rows) == 6:
            # (the wrist offsets keep the UR10e's 3x6 translational block full rank here)
            assert m < 1e-9


def test_batched_and_errors():
    robot = planar_2p3r()
    Q = random_q(robot, np.random.default_rng(2), (2, 3))
    m = manipulability(robot, Q)
    g = manipulability_gradient(robot, Q)
    assert m.shape == (2, 3) and g.shape == (2, 3, 5)
    np.testing.assert_array_equal(m[1, 2], manipulability(robot, Q[1, 2]))
    np.testing.assert_array_equal(g[1, 2], manipulability_gradient(robot, Q[1, 2]))
    with pytest.raises(UnknownNameError, match="translational"):
        planar_2p3r(manipulability_rows="rotational")
