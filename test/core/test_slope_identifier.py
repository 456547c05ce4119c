"""The one-sided slope identifier against the actuators' own sensitivities."""

import copy
import math

import numpy as np
import pytest

from hysteresis_control.core.hysteresis import Backlash, DuhemHysteresis
from hysteresis_control.core.slope_identifier import OneSidedSlopeIdentifier


def _train(identifier, actuator, u):
    v_prev, u_prev = actuator.step(u[0]), u[0]
    for uk in u[1:]:
        v = actuator.step(uk)
        identifier.learn(uk - u_prev, u_prev, v_prev, v - v_prev)
        u_prev, v_prev = uk, v


def _finite_difference(actuator, sigma, h=1e-4):
    """(H(u + σh) − H(u))/(σh) on a copy: the actuator's one-sided sensitivity."""
    probe = copy.deepcopy(actuator)
    u0 = probe.u_applied
    v0 = probe.v_prev
    return (probe.step(u0 + sigma * h) - v0) / (sigma * h)


def test_sensitivity_of_the_travelled_direction_matches_a_finite_difference():
    """y_s of the direction the actuator is moving, on the Duhem loop after 3 periods,
    against a finite difference of the actuator itself (5.20)."""
    actuator, identifier = DuhemHysteresis(), OneSidedSlopeIdentifier(theta=4.0)
    t = np.arange(0, 6 * math.pi, 1e-3)
    _train(identifier, actuator, 1.5 * np.sin(t))
    errors = []
    for uk in 1.5 * np.sin(np.arange(6 * math.pi, 8 * math.pi, 1e-3)):
        sigma = 1.0 if uk > actuator.u_applied else -1.0
        true = _finite_difference(actuator, sigma)
        errors.append(identifier.sensitivity(sigma, actuator.u_applied, actuator.v_prev) - true)
        u_prev, v_prev = actuator.u_applied, actuator.v_prev
        v = actuator.step(uk)
        identifier.learn(uk - u_prev, u_prev, v_prev, v - v_prev)
    # the slope spans about −1.2 .. 4.4 on this loop
    assert np.median(np.abs(errors)) < 0.05
    assert np.percentile(np.abs(errors), 90) < 0.3


@pytest.mark.parametrize("turn_weight, bound", [(100.0, 0.02), (1.0, None)])
def test_sensitivity_of_a_reversal_at_a_turning_point_matches_a_finite_difference(turn_weight,
                                                                                   bound):
    """y_s of the direction u turns to, asked at each of the 4 turning points of 2 periods
    after 3 periods of training, against a finite difference of the actuator: the slope of
    the branch a reversal starts on, which each turn shows the identifier once. Weighted
    (default), all within 2 %; unweighted (measured 8 %), not."""
    actuator = DuhemHysteresis()
    identifier = OneSidedSlopeIdentifier(theta=4.0, turn_weight=turn_weight)
    _train(identifier, actuator, 1.5 * np.sin(np.arange(0, 6 * math.pi, 1e-3)))
    u = 1.5 * np.sin(np.arange(6 * math.pi, 10 * math.pi, 1e-3))
    errors = []
    for k, uk in enumerate(u):
        if 0 < k < len(u) - 1 and (u[k] - u[k - 1]) * (u[k + 1] - u[k]) < 0:
            sigma = math.copysign(1.0, u[k + 1] - u[k])
            true = _finite_difference(actuator, sigma)
            predicted = identifier.sensitivity(sigma, actuator.u_applied, actuator.v_prev)
            errors.append(abs(predicted / true - 1.0))
        u_prev, v_prev = actuator.u_applied, actuator.v_prev
        v = actuator.step(uk)
        identifier.learn(uk - u_prev, u_prev, v_prev, v - v_prev)
    assert len(errors) == 4
    if bound is None:
        assert max(errors) > 0.02, errors
    else:
        assert max(errors) <= bound, errors


def test_nothing_moves_while_the_actuator_rests():
    identifier = OneSidedSlopeIdentifier()
    _train(identifier, Backlash(0.3), np.sin(np.arange(0, 10, 1e-3)))
    before = identifier.state_dict()
    for _ in range(60_000):
        identifier.learn(0.0, 0.5, 0.4, 0.0)
    after = identifier.state_dict()
    for key, value in before.items():
        np.testing.assert_array_equal(after[key], value)


def test_uncertainty_falls_where_the_identifier_has_seen_data():
    identifier = OneSidedSlopeIdentifier(theta=4.0)
    assert identifier.uncertainty(1.0, 0.5, 0.5) == pytest.approx(1.0)
    _train(identifier, DuhemHysteresis(), np.sin(np.arange(0, 10, 1e-3)))
    seen = identifier.uncertainty(1.0, 0.2, 0.2)
    assert seen < 0.01
    assert identifier.uncertainty(1.0, 3.5, -3.5) > seen


def test_jit_kernel_matches_its_python_source():
    """The numba learn_sample against the same function run as Python (its reference)."""
    from hysteresis_control.core import slope_identifier as si

    fast, plain = OneSidedSlopeIdentifier(n_hidden=6), OneSidedSlopeIdentifier(n_hidden=6)
    actuator = DuhemHysteresis()
    u = 2.0 * np.sin(np.arange(0, 3, 1e-3))
    v = actuator.run(u)
    for k in range(1, len(u)):
        args = (u[k] - u[k - 1], u[k - 1], v[k - 1], v[k] - v[k - 1])
        fast.learn(*args)
        si.learn_sample.py_func(plain.W_I, plain.W_o, plain.P, plain.X, plain._phi, plain._Pphi,
                                plain.state.view(np.recarray)[0], *args)
    np.testing.assert_allclose(fast.W_o, plain.W_o, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.P, plain.P, rtol=1e-9, atol=1e-9)
    assert fast.mean_slope == pytest.approx(plain.mean_slope, rel=1e-12)


def test_state_round_trip_and_refusals():
    identifier = OneSidedSlopeIdentifier(n_hidden=4)
    _train(identifier, DuhemHysteresis(), np.sin(np.arange(0, 2, 1e-3)))
    other = OneSidedSlopeIdentifier(n_hidden=4)
    other.load_state_dict(identifier.state_dict())
    assert other.sensitivity(1.0, 0.3, 0.2) == identifier.sensitivity(1.0, 0.3, 0.2)
    bad = identifier.state_dict()
    bad["W_o"] = np.full_like(bad["W_o"], np.nan)
    with pytest.raises(ValueError, match="non-finite"):
        other.load_state_dict(bad)
    with pytest.raises(ValueError, match="needs"):
        OneSidedSlopeIdentifier(n_hidden=5).load_state_dict(identifier.state_dict())
    with pytest.raises(ValueError):
        OneSidedSlopeIdentifier(forgetting=1.5)
