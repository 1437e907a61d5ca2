import math

import numpy as np
import pytest

from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, NonFiniteInputError
from mm_phri_env.sim.base_models import BaseModel
from mm_phri_env.sim.swerve import DEFAULT_MODULE_POSITIONS, SwerveBase

DT = 0.01


def run(base, command, seconds, dt=DT):
    """Hold ``command`` for ``seconds``; return the executed velocities, one row per control step."""
    return np.array([base.step(command, dt) for _ in range(round(seconds / dt))])


def heading_deg(v):
    return np.degrees(np.arctan2(v[..., 1], v[..., 0]))


# --- construction and validation -------------------------------------------------------------------


def test_defaults_and_repr():
    base = SwerveBase()
    assert isinstance(base, BaseModel)
    assert base.n_modules == 4
    np.testing.assert_array_equal(base.module_positions, DEFAULT_MODULE_POSITIONS)
    assert base.wheel_radius == 0.1
    assert base.steering_rate == 2.0
    assert base.wheel_acceleration == 10.0
    assert base.wheel_speed_limit == 20.0
    assert base.speed_deadband == 1e-3
    assert base.slow_while_steering is False
    assert repr(base) == (
        "SwerveBase(n_modules=4, wheel_radius=0.1, steering_rate=2.0, wheel_acceleration=10.0, "
        "wheel_speed_limit=20.0, speed_deadband=0.001, slow_while_steering=False)"
    )
    with pytest.raises(ValueError):
        base.module_positions[0, 0] = 1.0  # read-only


@pytest.mark.parametrize(
    "kwargs",
    [
        {"wheel_radius": 0.0},
        {"wheel_radius": -0.1},
        {"steering_rate": 0.0},
        {"steering_rate": float("nan")},
        {"wheel_acceleration": -1.0},
        {"wheel_acceleration": float("inf")},
        {"wheel_speed_limit": 0.0},
        {"speed_deadband": -1e-3},
        {"speed_deadband": float("nan")},
        {"slow_while_steering": "yes"},
        {"slow_while_steering": 1},
        {"module_positions": [[0.4, 0.25], [0.4, 0.25], [0.4, 0.25]]},  # all at one point
    ],
)
def test_bad_parameters(kwargs):
    with pytest.raises(InvalidParameterError):
        SwerveBase(**kwargs)


@pytest.mark.parametrize("positions", [[[0.4, 0.25, 0.0], [-0.4, 0.25, 0.0]], [[0.4, 0.25]], [0.4, 0.25]])
def test_bad_module_shape(positions):
    with pytest.raises(InvalidShapeError):
        SwerveBase(module_positions=positions)


def test_non_finite_module_positions():
    with pytest.raises(NonFiniteInputError):
        SwerveBase(module_positions=[[0.4, np.nan], [-0.4, 0.25]])


def test_bad_commands():
    base = SwerveBase()
    base.reset()
    with pytest.raises(InvalidShapeError):
        base.step(np.zeros(4), DT)
    with pytest.raises(InvalidShapeError):
        base.step(np.zeros((2, 2)), DT)
    with pytest.raises(NonFiniteInputError):
        base.step([np.nan, 0.0], DT)
    with pytest.raises(InvalidParameterError):
        base.step([0.1, 0.0], 0.0)
    base.step([0.1, 0.0], DT)
    with pytest.raises(InvalidShapeError):  # n_p is fixed until the next reset
        base.step([0.1, 0.0, 0.0], DT)
    base.reset()
    base.step([0.1, 0.0, 0.0], DT)
    with pytest.raises(InvalidParameterError):
        base.heading = float("nan")


def test_state_properties_are_copies():
    base = SwerveBase()
    base.reset()
    run(base, [0.0, 0.5], 1.0)
    angles, speeds = base.steering_angles, base.wheel_speeds
    assert angles.shape == speeds.shape == (4,)
    angles[:] = 0.0
    speeds[:] = 0.0
    np.testing.assert_allclose(base.steering_angles, np.pi / 2)
    np.testing.assert_allclose(base.wheel_speeds, 5.0)


# --- behaviour -------------------------------------------------------------------------------------


def test_straight_line_from_rest_converges_to_the_command():
    base = SwerveBase()
    base.reset()
    out = run(base, [0.5, 0.0], 1.0)
    # Wheels already point along +x: no steering, the wheel speed ramps at 10 rad/s² to 5 rad/s.
    np.testing.assert_allclose(out[:, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(out[:10, 0], 0.01 * np.arange(1, 11), rtol=1e-12)
    np.testing.assert_allclose(out[49:], [[0.5, 0.0]] * 51, atol=1e-12)


def test_diagonal_command_from_rest():
    base = SwerveBase()
    base.reset()
    command = np.array([0.3, 0.4])
    out = run(base, command, 2.0)
    np.testing.assert_allclose(out[-1], command, atol=1e-12)
    np.testing.assert_allclose(base.steering_angles, math.atan2(0.4, 0.3), atol=1e-12)
    np.testing.assert_allclose(base.wheel_speeds, 0.5 / 0.1, atol=1e-12)
    # The wheels needed atan2(0.4, 0.3) / 2 rad/s = 0.46 s to reach the heading.
    first = np.argmax(np.abs(heading_deg(out) - np.degrees(math.atan2(0.4, 0.3))) < 1e-9)
    assert (first + 1) * DT == pytest.approx(math.ceil(math.atan2(0.4, 0.3) / (2.0 * DT)) * DT)


def test_reversal_takes_the_shorter_heading():
    base = SwerveBase()
    base.reset()
    run(base, [0.5, 0.0], 1.0)
    out = run(base, [-0.5, 0.0], 1.5)
    # Turning 180° would take 1.6 s; instead the steering stays put and the wheels reverse.
    np.testing.assert_array_equal(base.steering_angles, 0.0)
    np.testing.assert_allclose(base.wheel_speeds, -5.0, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], 0.0, atol=1e-15)
    # The wheel speed changes by 10 rad/s at 10 rad/s²: 1 s from +0.5 to -0.5 m/s.
    np.testing.assert_allclose(
        out[:, 0], np.maximum(0.5 - 0.1 * np.arange(1, 151) * DT * 10.0, -0.5), atol=1e-12
    )


def test_shorter_heading_across_the_wrap():
    # Wheels at +100° asked for -100° (160° away the short way round) turn by only -20°, to the
    # equivalent heading +80°, and run backwards.
    base = SwerveBase()
    base.reset()
    run(base, [math.cos(math.radians(80)), math.sin(math.radians(80))], 2.0)
    run(base, [math.cos(math.radians(100)), math.sin(math.radians(100))], 1.0)
    np.testing.assert_allclose(base.steering_angles, math.radians(100), atol=1e-12)
    np.testing.assert_allclose(base.wheel_speeds, 10.0, atol=1e-12)
    run(base, [math.cos(math.radians(-100)), math.sin(math.radians(-100))], 3.0)
    np.testing.assert_allclose(base.steering_angles, math.radians(80), atol=1e-12)
    np.testing.assert_allclose(base.wheel_speeds, -10.0, atol=1e-12)


@pytest.mark.parametrize("steering_rate", [2.0, 4.0])
def test_change_of_direction_lags_until_the_wheels_have_turned(steering_rate):
    base = SwerveBase(steering_rate=steering_rate)
    base.reset()
    np.testing.assert_allclose(run(base, [0.5, 0.0], 2.0)[-1], [0.5, 0.0], atol=1e-12)
    out = run(base, [0.0, 0.5], 2.0)
    angle = heading_deg(out)
    t = DT * np.arange(1, len(out) + 1)
    # The speed is held (the wheels were already at 5 rad/s) while the direction of the executed
    # velocity turns at the steering rate: it is still the old direction pushed by turning wheels.
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 0.5, atol=1e-12)
    np.testing.assert_allclose(angle, np.minimum(np.degrees(steering_rate * t), 90.0), atol=1e-9)
    # Right after the switch the platform still moves along +x.
    assert out[0, 0] > 0.49 and out[0, 1] < 0.5 * math.sin(steering_rate * DT) + 1e-12
    # The new heading is reached after 90° / steering rate (0.79 s at 2 rad/s, 0.39 s at 4 rad/s).
    arrival = t[np.argmax(angle > 90.0 - 1e-9)]
    assert arrival == pytest.approx(math.ceil((math.pi / 2) / (steering_rate * DT)) * DT)
    assert abs(arrival - (math.pi / 2) / steering_rate) <= DT
    np.testing.assert_allclose(
        out[t > arrival + 1e-9], [[0.0, 0.5]] * np.count_nonzero(t > arrival + 1e-9), atol=1e-12
    )


def test_slow_while_steering_dips_the_speed_during_the_turn():
    base = SwerveBase(slow_while_steering=True)
    base.reset()
    run(base, [0.5, 0.0], 2.0)
    out = run(base, [0.0, 0.5], 3.0)
    speed = np.linalg.norm(out, axis=1)
    angle = heading_deg(out)
    t = DT * np.arange(1, len(out) + 1)
    # The direction still follows the steering (same 0.79 s) ...
    np.testing.assert_allclose(angle, np.minimum(np.degrees(2.0 * t), 90.0), atol=1e-9)
    # ... while the wheels slow down (at most 1 m/s² at the ground) and then recover.
    assert speed.min() < 0.45
    assert np.all(np.abs(np.diff(np.r_[0.5, speed])) <= 10.0 * DT * 0.1 + 1e-12)
    np.testing.assert_allclose(out[-1], [0.0, 0.5], atol=1e-12)


def test_stopping_keeps_the_heading():
    base = SwerveBase()
    base.reset()
    run(base, [0.0, 0.4], 2.0)
    out = run(base, [0.0, 0.0], 1.0)
    # A zero command does not snap the wheels to atan2(0, 0) = 0: they brake along +y.
    np.testing.assert_allclose(base.steering_angles, np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(out[:, 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(
        out[:, 1], np.maximum(0.4 - 0.1 * 10.0 * DT * np.arange(1, 101), 0.0), atol=1e-12
    )
    np.testing.assert_array_equal(base.wheel_speeds, 0.0)


def test_wheel_speed_limit():
    base = SwerveBase(wheel_speed_limit=15.0)
    base.reset()
    out = run(base, [3.0, 0.0], 3.0)
    np.testing.assert_allclose(base.wheel_speeds, 15.0)
    np.testing.assert_allclose(out[-1], [1.5, 0.0], atol=1e-12)


def test_least_squares_recovers_a_pure_rotation():
    base = SwerveBase()
    base.reset()
    out = run(base, [0.0, 0.0, 0.5], 2.0)
    np.testing.assert_allclose(out[-1], [0.0, 0.0, 0.5], atol=1e-12)
    # Every wheel points along the tangent of its circle about the centre, rolling at ω |r| / R.
    r = np.asarray(DEFAULT_MODULE_POSITIONS)
    tangent = np.stack([-r[:, 1], r[:, 0]], axis=1)
    direction = np.stack([np.cos(base.steering_angles), np.sin(base.steering_angles)], axis=1)
    ground = (base.wheel_speeds * 0.1)[:, None] * direction
    np.testing.assert_allclose(ground, 0.5 * tangent, atol=1e-12)
    # Each module took the shorter heading: none turned by more than 90°.
    assert np.all(np.abs(base.steering_angles) <= np.pi / 2)
    # The model integrates the executed yaw rate into its heading.
    assert base.heading == pytest.approx(np.sum(out[:, 2]) * DT, abs=1e-12)


def test_rotating_while_translating_in_the_world_frame():
    base = SwerveBase()
    base.reset()
    base.heading = np.pi / 2  # base +x points along world +y
    out = run(base, [0.5, 0.0, 0.0], 2.0)
    np.testing.assert_allclose(out[-1], [0.5, 0.0, 0.0], atol=1e-12)
    # World +x is base -y: the wheels turned by -90° (the tie at exactly 90° keeps the wheel direction).
    np.testing.assert_allclose(base.steering_angles, -np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(base.wheel_speeds, 5.0, atol=1e-12)


def test_unequal_modules_fit_vx_vy_and_yaw():
    # Three modules off-centre: the fit still returns the commanded twist once the wheels settle.
    base = SwerveBase(module_positions=[[0.5, 0.0], [-0.2, 0.3], [-0.2, -0.4]])
    base.reset()
    command = np.array([0.2, -0.1, 0.3])
    out = run(base, command, 3.0)
    np.testing.assert_allclose(out[-1], command, atol=1e-12)


def test_deterministic_across_reset():
    rng = np.random.default_rng(3)
    commands = rng.uniform(-1.0, 1.0, size=(300, 3))
    base = SwerveBase(slow_while_steering=True)
    base.reset(np.random.default_rng(0))
    first = np.array([base.step(c, DT) for c in commands])
    base.reset(np.random.default_rng(99))
    np.testing.assert_array_equal(base.steering_angles, 0.0)
    np.testing.assert_array_equal(base.wheel_speeds, 0.0)
    assert base.heading == 0.0
    second = np.array([base.step(c, DT) for c in commands])
    np.testing.assert_array_equal(first, second)
    other = SwerveBase(slow_while_steering=True)
    third = np.array([other.step(c, DT) for c in commands])  # a fresh one, never reset
    np.testing.assert_array_equal(first, third)


def test_random_commands_respect_the_limits():
    rng = np.random.default_rng(7)
    base = SwerveBase()
    base.reset()
    previous_angles = base.steering_angles
    previous_speeds = base.wheel_speeds
    for _ in range(500):
        base.step(rng.uniform(-3.0, 3.0, size=2), DT)
        angles, speeds = base.steering_angles, base.wheel_speeds
        assert np.all(np.abs(angles - previous_angles) <= 2.0 * DT + 1e-12)
        assert np.all(np.abs(speeds - previous_speeds) <= 10.0 * DT + 1e-12)
        assert np.all(np.abs(speeds) <= 20.0)
        previous_angles, previous_speeds = angles, speeds
