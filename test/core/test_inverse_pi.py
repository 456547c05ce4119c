"""The inverse Prandtl–Ishlinskii operator against its forward operator and hand-computed cases."""

import math

import numpy as np
import pytest
from baseline_signals import signals

from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.hysteresis import Limits, PrandtlIshlinskii
from hysteresis_control.core.inverse_pi import PrandtlIshlinskiiInverse, inverse_pi_operator

# the package default, and one with a negative weight whose partial sums stay > 0
OPERATORS = {
    "default": dict(thresholds=(0.0, 0.2, 0.4, 0.6, 0.8), weights=(1.0, 0.4, 0.3, 0.2, 0.1)),
    "negative_weight": dict(thresholds=(0.7, 0.0, 0.3, 1.1), weights=(-0.3, 0.8, 0.6, 0.25),
                            linear_gain=0.1),
}


def test_hand_computed_small_case():
    # a = (2, 1, 1) at r = (0, 0.5, 1.5): A = (2, 3, 4);
    # r̂ = (0, 2·0.5, 2·1.5 + 1·1) = (0, 1, 4); â = (1/2, −1/(3·2), −1/(4·3))
    op = inverse_pi_operator((0.0, 0.5, 1.5), (2.0, 1.0, 1.0))
    np.testing.assert_allclose(op.radii, [0.0, 1.0, 4.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(op.weights, [0.5, -1.0 / 6.0, -1.0 / 12.0], rtol=1e-15)


def test_equal_radii_and_the_linear_gain_are_merged():
    # r = (0.5, 0.3, 0.5) with w = (0.5, 1, 0.5) and p0 = 2: a = (2, 1, 1) at (0, 0.3, 0.5)
    op = inverse_pi_operator((0.5, 0.3, 0.5), (0.5, 1.0, 0.5), linear_gain=2.0)
    np.testing.assert_allclose(op.radii, [0.0, 0.6, 2 * 0.5 + 1 * 0.2], atol=1e-15)
    np.testing.assert_allclose(op.weights, [0.5, -1.0 / 6.0, -1.0 / 12.0], rtol=1e-15)


@pytest.mark.parametrize("name", OPERATORS)
def test_inverse_radii_are_the_initial_loading_curve(name):
    # r̂_i = P[u] at u = r_i on the first rise from rest; Σ â_i = 1 / (p0 + Σ w_i)
    spec = OPERATORS[name]
    op = inverse_pi_operator(**spec)
    loading = [PrandtlIshlinskii(**spec).run(np.linspace(0.0, r, 101))[-1]
               for r in np.unique((0.0,) + spec["thresholds"])]
    np.testing.assert_allclose(op.radii, loading, atol=1e-12)
    slope = spec.get("linear_gain", 0.0) + sum(spec["weights"])
    assert op.weights.sum() == pytest.approx(1.0 / slope)


@pytest.mark.parametrize("thresholds, weights", [
    ((0.2, 0.5), (1.0, 1.0)),  # no radius 0: backlash-like
    ((0.0, 0.5), (1.0, -1.5)),  # A_1 < 0: a falling branch
])
def test_an_operator_that_is_not_invertible_is_refused(thresholds, weights):
    with pytest.raises(ValueError, match="not invertible"):
        PrandtlIshlinskiiInverse(thresholds, weights)


@pytest.mark.parametrize("name", OPERATORS)
@pytest.mark.parametrize("signal", list(signals()))
def test_forward_of_inverse_is_the_identity(name, signal):
    w = signals(1.5)[signal]
    spec = OPERATORS[name]
    _, v = compensate(PrandtlIshlinskiiInverse(**spec), PrandtlIshlinskii(**spec), w)
    assert np.max(np.abs(v - w)) < 1e-12


@pytest.mark.parametrize("name", OPERATORS)
def test_inverse_of_forward_is_the_identity(name):
    u = signals(2.0)["minor_loops"]
    v = PrandtlIshlinskii(**OPERATORS[name]).run(u)
    inverse = PrandtlIshlinskiiInverse(**OPERATORS[name])
    back = []
    for x in v:
        back.append(inverse.step(x))
        inverse.learn(x)
    assert np.max(np.abs(np.array(back) - u)) < 1e-12


def test_plays_follow_the_command_the_actuator_really_applied():
    # A slew-limited actuator lags a jumping target; P^{-1}[v] is still the applied command,
    # and once the target stops jumping the output reaches it exactly.
    actuator = PrandtlIshlinskii(command_limits=Limits(-1.0, 1.0), slew_limit=0.05)
    inverse = PrandtlIshlinskiiInverse()
    w = np.concatenate([signals(2.0)["random"][:300], np.full(200, 0.4)])
    for x in w:
        v = actuator.step(inverse.step(x))
        inverse.learn(v)
        applied = float(inverse.operator.weights @ inverse.plays)
        assert applied == pytest.approx(actuator.u_applied, abs=1e-12)
    assert abs(v - 0.4) < 1e-12


def test_nonfinite_input_holds_and_state_round_trips():
    inverse = PrandtlIshlinskiiInverse()
    u = inverse.step(0.5)
    inverse.learn(0.5)
    assert inverse.step(math.nan) == u
    inverse.learn(math.inf)  # not measured: the target is assumed reached
    assert inverse.diagnostics() == {"residual": 0.0, "u": u, "diverged": False}
    other = PrandtlIshlinskiiInverse()
    other.load_state_dict(inverse.state_dict())
    assert other.step(0.2) == inverse.step(0.2)
    with pytest.raises(ValueError):
        other.load_state_dict({"u": 0.0, "plays": [0.0, 0.0]})
    with pytest.raises(ValueError):
        other.load_state_dict({"u": math.nan, "plays": [0.0] * 5})
