"""PID baseline: integrator and back-calculation against analytic solutions."""

import math

import pytest

from hysteresis_control.core.baselines import PIDController

TS = 1e-3


def test_unsaturated_integral_of_a_constant_error_is_linear():
    pid = PIDController(k_p=2.0, k_i=5.0, ts=TS)
    for _ in range(100):
        w = pid.step(1.0, 0.0)
    # w(k) = k_p e + k_i e k ts (forward Euler, I(0) = 0), at k = 99
    assert w == pytest.approx(2.0 + 5.0 * 99 * TS, rel=1e-12)


def test_back_calculation_settles_at_its_fixed_point_instead_of_winding_up():
    k_p, k_i, t_t, w_max, e = 2.0, 50.0, 0.02, 1.0, 1.0
    pid = PIDController(k_p=k_p, k_i=k_i, output_max=w_max, tracking_time=t_t, ts=TS)
    for _ in range(2000):
        w = pid.step(e, 0.0)
    assert w == w_max
    # I* solves k_i e + (w_max − (k_p e + I*))/T_t = 0.
    assert pid.integral == pytest.approx(w_max - k_p * e + k_i * e * t_t, rel=1e-9)
    # Without anti-windup the integrator would hold k_i e t = 100 by now; with it the
    # output leaves the limit as soon as the error reverses.
    w = pid.step(-0.1, 0.0)
    assert w < w_max


def test_derivative_acts_on_measurement_only():
    pid = PIDController(k_p=0.0, k_d=0.5, ts=TS)
    pid.step(0.0, 0.0)
    assert pid.step(10.0, 0.0) == 0.0           # a reference step: no derivative kick
    assert pid.step(10.0, 1e-3) == pytest.approx(10.0 * 0.0 + -0.5 * 1.0)


def test_invalid_parameters_and_non_finite_input():
    with pytest.raises(ValueError, match="tracking_time"):
        PIDController(tracking_time=0.0)
    with pytest.raises(ValueError, match="output_min"):
        PIDController(output_min=1.0, output_max=0.0)
    pid = PIDController(k_p=1.0)
    w = pid.step(1.0, 0.0)
    assert pid.step(math.nan, 0.0) == w
    with pytest.raises(ValueError, match="integral"):
        pid.load_state_dict({})
