"""Plants against independent results: scipy's lfilter, analytic step responses, ZOH exactness."""

import numpy as np
import pytest
from scipy.signal import lfilter

from hysteresis_control.core.plant import EXAMPLE_PLANTS, DiscreteTransferFunction


@pytest.mark.parametrize("name", sorted(EXAMPLE_PLANTS))
def test_example_plants_equal_lfilter(name):
    num, den, delay, gain = EXAMPLE_PLANTS[name]
    plant = DiscreteTransferFunction(num, den, delay, gain)
    v = np.sin(np.arange(3000) * 1e-3) + 0.3
    y_next = np.array([plant.step(x) for x in v])  # y(k+1)
    b = np.concatenate([np.zeros(delay), np.asarray(num) * gain])
    expected = lfilter(b, den, v)                    # y(k) for k = 0..N-1
    # Poles on or near z = 1 amplify rounding differences of the two summation orders.
    assert np.max(np.abs(y_next[:-1] - expected[1:])) <= 1e-8 * np.max(np.abs(expected))


@pytest.mark.parametrize("num, den, delay", [([0.5, -0.2, 0.1], [1.0, -0.9], 3),   # longer delay
                                             ([0.25, 0.5], [1.0], 2)])             # FIR: no poles
def test_delays_and_fir_plants_equal_lfilter(num, den, delay):
    plant = DiscreteTransferFunction(num, den, delay)
    v = np.cos(np.arange(200) * 0.05)
    y_next = np.array([plant.step(x) for x in v])
    np.testing.assert_allclose(
        y_next[:-1], lfilter(np.r_[np.zeros(delay), num], den, v)[1:], atol=1e-12
    )


def test_second_order_plant_has_the_unstable_pole_of_its_denominator():
    poles = np.roots(EXAMPLE_PLANTS["second_order"][1])
    assert max(abs(poles)) == pytest.approx(1.00257, abs=1e-4)


def test_zoh_of_an_integrator_is_exact():
    # G(s) = 1/s held at ts: y(k) = ts * sum of past inputs, exactly.
    plant = DiscreteTransferFunction.from_continuous([1.0], [1.0, 0.0], ts=0.01)
    ys = [plant.step(1.0) for _ in range(100)]
    assert ys[-1] == pytest.approx(1.0, rel=1e-12)


def test_zoh_first_order_step_response_is_the_analytic_one():
    # G(s) = 1/(τs + 1): y(k ts) = 1 − exp(−k ts / τ) for a unit step, exactly at the samples.
    tau, ts = 0.05, 1e-3
    plant = DiscreteTransferFunction.from_continuous([1.0], [tau, 1.0], ts)
    y = np.array([plant.step(1.0) for _ in range(200)])
    k = np.arange(1, 201)
    np.testing.assert_allclose(y, 1.0 - np.exp(-k * ts / tau), atol=1e-12)


def test_direct_feedthrough_is_refused():
    with pytest.raises(ValueError, match="strictly causal"):
        DiscreteTransferFunction([1.0], [1.0, -0.5], delay=0)
    with pytest.raises(ValueError, match="strictly proper"):
        DiscreteTransferFunction.from_continuous([1.0, 0.0], [1.0, 1.0], 1e-3)
