"""The compensator interface's helpers: the open-loop driver and the turning-point predictor."""

import math

import numpy as np
import pytest

from hysteresis_control.core.compensator import compensate, predicted_travel
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.core.inverse import PassThrough


def test_compensate_is_the_open_loop_of_fig_5_3():
    w = np.sin(np.arange(1, 2001) * 3e-3)
    u, v = compensate(PassThrough(), DuhemHysteresis(), w)
    np.testing.assert_array_equal(u, w)
    np.testing.assert_array_equal(v, DuhemHysteresis().run(w))


@pytest.mark.parametrize("phase", [0.3, 1.0, 1.4])
def test_predicted_travel_of_a_sine_near_its_peak(phase):
    # w = sin(ωk): the remaining rise is 1 − sin(φ); the predictor ẇ²/(2|ẅ|) assumes constant
    # deceleration, (cos φ)²/(2 sin φ), which is the rise to first order near the peak and
    # never less than it (a reversal taken early costs nothing, one taken late overshoots).
    omega = 1e-3
    k = phase / omega
    w0, w1, w2 = (math.sin(omega * (k - j)) for j in range(3))
    travel = predicted_travel(w0, w1, w2, 1.0)
    parabola = math.cos(phase) ** 2 / (2.0 * math.sin(phase))
    # ẅ is the backward second difference, first order in the step: relative error ω cot φ
    # (measured 1.003-1.007 times it here; the rest is second order, ω/cot φ)
    assert travel == pytest.approx(parabola, rel=1.02 * omega / math.tan(phase))
    # Exactly, on a sine: ẅ = −4 sin²(ω/2) sin(φ−ω) and ẇ = (3w₀ − 4w₁ + w₂)/2 =
    # 2 sin(ω/2) (cos(φ−ω/2) − sin(ω/2) sin(φ−ω)); left is the rounding of the differences
    # (ε/ω² ≈ 1e-10)
    exact = (math.cos(phase - omega / 2) - math.sin(omega / 2) * math.sin(phase - omega)) ** 2 / (
        2.0 * math.sin(phase - omega))
    assert travel == pytest.approx(exact, rel=1e-9)
    assert travel >= 1.0 - math.sin(phase)


def test_predicted_travel_edge_cases():
    assert predicted_travel(1.0, 0.5, 0.0, 1.0) == math.inf        # not decelerating
    assert predicted_travel(0.0, 0.5, 1.0, 1.0) == 0.0             # moving the other way
    assert predicted_travel(1.0, math.nan, math.nan, 1.0) == math.inf   # no history
    # a falling w is the mirror image of a rising one
    assert predicted_travel(-0.9, -0.8, -0.6, -1.0) == predicted_travel(0.9, 0.8, 0.6, 1.0)
