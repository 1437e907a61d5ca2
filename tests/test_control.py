import numpy as np
import pytest

from mm_phri_env.control import AdmittanceController, AdmittanceParams, ForceTorqueSensor
from mm_phri_env.exceptions import InvalidParameterError, NonFiniteInputError, UnknownNameError


def test_table3_defaults_and_time_constants():
    p = AdmittanceParams.table3("planar")
    np.testing.assert_allclose(p.mass, [20, 20, 1.176])
    np.testing.assert_allclose(p.damping, [120, 120, 17])
    np.testing.assert_allclose(p.stiffness, 0)
    np.testing.assert_allclose(p.time_constants, [1 / 6, 1 / 6, 1.176 / 17])
    assert AdmittanceParams.table3("spatial").n == 6


@pytest.mark.parametrize("dt", [1e-3, 0.01, 0.1, 5.0])
def test_step_response_equals_the_analytic_first_order_response(dt):
    p = AdmittanceParams.table3("planar")
    adm = AdmittanceController(p, dt)
    F = np.array([30.0, -12.0, 2.0])
    tc = p.mass / p.damping
    for k in range(1, 40):
        v = adm.step(F)
        t = k * dt
        np.testing.assert_allclose(v, F / p.damping * (1 - np.exp(-t / tc)), rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(
            adm.position, F / p.damping * (t - tc * (1 - np.exp(-t / tc))), rtol=1e-9, atol=1e-12)


def test_spring_response_is_exact_and_stable_at_coarse_steps():
    p = AdmittanceParams(mass=[2.0], damping=[1.0], stiffness=[50.0])  # underdamped
    m, c, k = 2.0, 1.0, 50.0
    wn, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta**2)
    for dt in (1e-3, 0.3):
        adm = AdmittanceController(p, dt)
        for i in range(1, 50):
            adm.step([10.0])
            t = i * dt
            x = 10 / k * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t)
                          + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)))
            np.testing.assert_allclose(adm.position, [x], atol=1e-10)
    adm = AdmittanceController(AdmittanceParams.table3("planar"), control_dt=100.0)  # absurdly coarse
    for _ in range(100):
        v = adm.step([1.0, 1.0, 1.0])
    assert np.all(np.isfinite(v)) and np.allclose(v, [1 / 120, 1 / 120, 1 / 17])


def test_wrench_for_inverts_step():
    adm = AdmittanceController(AdmittanceParams.table3("planar"), 0.01)
    adm.step([10.0, 0.0, 1.0])
    target = np.array([0.2, -0.1, 0.05])
    w = adm.wrench_for(target)
    np.testing.assert_allclose(adm.step(w), target, atol=1e-12)


def test_ft_sensor_bias_filter_and_noise():
    dt, fc = 0.01, 5.0
    s = ForceTorqueSensor(3, dt, bias=[1.0, 0.0, -0.5], cutoff_hz=fc)
    alpha = 1 - np.exp(-2 * np.pi * fc * dt)
    u = np.array([10.0, 5.0, 1.0])
    for k in range(1, 30):
        y = s.step(u)
        expect = [1.0, 0.0, -0.5] + u * (1 - (1 - alpha) ** k)
        np.testing.assert_allclose(y, expect, atol=1e-12)
    noisy = ForceTorqueSensor(3, dt, noise_std=2.0, seed=3)
    samples = np.array([noisy.step(np.zeros(3)) for _ in range(20000)])
    np.testing.assert_allclose(samples.std(axis=0), 2.0, rtol=0.03)
    np.testing.assert_allclose(samples.mean(axis=0), 0.0, atol=0.05)
    a = ForceTorqueSensor(3, dt, noise_std=1.0, seed=1)
    b = ForceTorqueSensor(3, dt, noise_std=1.0, seed=2)
    b.reset(seed=1)
    np.testing.assert_array_equal(a.step(np.ones(3)), b.step(np.ones(3)))


def test_bad_parameters():
    with pytest.raises(InvalidParameterError, match="mass"):
        AdmittanceParams(mass=[0.0, 1.0], damping=[1.0, 1.0])
    with pytest.raises(InvalidParameterError, match="damping"):
        AdmittanceParams(mass=[1.0], damping=[-1.0])
    with pytest.raises(InvalidParameterError, match="stiffness"):
        AdmittanceParams(mass=[1.0], damping=[1.0], stiffness=[-2.0])
    with pytest.raises(InvalidParameterError, match="dt"):
        AdmittanceController(AdmittanceParams.table3(), 0.0)
    with pytest.raises(UnknownNameError, match="planar, spatial"):
        AdmittanceParams.table3("3d")
    adm = AdmittanceController(AdmittanceParams.table3(), 0.01)
    with pytest.raises(NonFiniteInputError):
        adm.step([np.nan, 0, 0])
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        adm.step([1.0, 2.0])
    with pytest.raises(InvalidParameterError, match="cutoff_hz"):
        ForceTorqueSensor(3, 0.01, cutoff_hz=0.0)
    with pytest.raises(InvalidParameterError, match="noise_std"):
        ForceTorqueSensor(3, 0.01, noise_std=-1.0)


def test_the_compiled_stages_are_their_components_numpy_stages_bit_for_bit():
    """The env's compiled step calls these kernels; the numpy stages are their references."""
    from mm_phri_env.control.admittance import AdmittanceController, AdmittanceParams, advance, advance_kernel
    from mm_phri_env.control.ft_sensor import ForceTorqueSensor, signal_kernel
    from mm_phri_env.sim.base_models import LaggedBase, lag_kernel

    rng = np.random.default_rng(4)
    sensor = ForceTorqueSensor(3, 0.01, noise_std=0.0, bias=[0.5, -1.0, 0.1], cutoff_hz=8.0)
    sensor.reset()
    state, sensed = sensor.bias.copy(), np.empty(3)
    adm = AdmittanceController(AdmittanceParams.table3((True, True, False)), 0.01)
    coef = np.stack(adm.coefficients)
    x, v, xdot = np.zeros(3), np.zeros(3), np.empty(3)
    base = LaggedBase(time_constant=0.3, slip_std=0.05)
    base.reset(np.random.default_rng(7))
    draws = np.random.default_rng(7)  # the base's own stream, drawn as it draws
    lag = np.zeros(2)
    for _ in range(50):
        w = rng.normal(scale=30.0, size=3)
        noise = rng.normal(size=3)
        ref = sensor.step_unchecked(w)
        signal_kernel(w, sensor.bias, np.zeros(0), sensor.alpha, state, sensed)
        np.testing.assert_array_equal(sensed, ref)
        signal_kernel(w, sensor.bias, noise, 0.25, state.copy(), sensed)  # the noise enters u
        np.testing.assert_array_equal(sensed, state + 0.25 * (w + sensor.bias + noise - state))
        x_ref, v_ref = advance(adm.coefficients, x, v, ref)
        advance_kernel(coef, x, v, ref, xdot)
        np.testing.assert_array_equal(x, x_ref)
        np.testing.assert_array_equal(v, v_ref)
        np.testing.assert_array_equal(xdot, v_ref)
        cmd = rng.normal(size=2)
        executed = base.step_unchecked(cmd, 0.01)
        out = cmd.copy()
        lag_kernel(out, base._alpha, base.slip_std, draws.standard_normal(2), lag)
        np.testing.assert_array_equal(lag, base.velocity)
        np.testing.assert_array_equal(out, executed)
