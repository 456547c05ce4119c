"""References: periods, smoothness and the fade-in that starts the loop at rest."""

import math

import numpy as np
import pytest

from hysteresis_control.core.references import (
    BandLimitedRandom,
    Chirp,
    FadeIn,
    Sine,
    SmoothedSteps,
    SumOfSines,
    make_reference,
)


def test_periods_of_the_thesis_signals():
    assert Sine().period == pytest.approx(2 * math.pi)
    assert SumOfSines().period == pytest.approx(6 * math.pi)  # sin t + sin t/3
    assert SumOfSines(omegas=(1.0, math.sqrt(2))).period is None
    s = SumOfSines(amplitude=2.0, weights=(0.6, 0.6))
    t = np.linspace(0, 20, 101)
    np.testing.assert_allclose(s.value(t), s.value(t + s.period), atol=1e-12)


def test_scalar_and_vector_evaluation_agree_bit_for_bit():
    # The nodes sample one t at a time, the simulator a whole array: they must agree exactly.
    t = np.arange(5000) * 1e-3
    for ref in (
        Sine(),
        SumOfSines(),
        FadeIn(Sine(), 2.0),
        SmoothedSteps(),
        Chirp(),
        BandLimitedRandom(),
    ):
        vec = ref.value(t)
        assert all(
            float(ref.value(x)) == vec[i] for i, x in enumerate(t[::97].tolist()) for i in [i * 97]
        )


def test_fade_in_starts_at_rest_and_ends_at_the_reference():
    ref = FadeIn(Sine(), 2.0)
    t = np.arange(0, 6000) * 1e-3
    x = ref.value(t)
    v = np.diff(x) / 1e-3
    assert x[0] == 0.0 and abs(v[0]) < 1e-6
    np.testing.assert_array_equal(x[2001:], Sine().value(t[2001:]))


def test_smoothed_steps_hold_their_levels_and_band_limited_random_its_peak():
    s = SmoothedSteps(levels=(0.0, 1.0), dwell=1.0, rise=0.2)
    assert s.value(0.5) == 0.0 and s.value(1.5) == 1.0
    r = BandLimitedRandom(amplitude=0.5, seed=4)
    assert np.max(np.abs(r.value(np.linspace(0, 100, 10001)))) <= 0.5
    with pytest.raises(ValueError, match="unknown reference kind"):
        make_reference("square")


def test_triangle_and_modulated_sine():
    from hysteresis_control.core.references import AmplitudeModulatedSine, Triangle

    t = np.arange(0, 12567) * 1e-3
    tri = Triangle(amplitude=2.0, omega=1.0, offset=0.5).value(t)
    speed = np.abs(np.diff(tri)) / 1e-3
    assert tri.max() == pytest.approx(2.5, abs=1e-3) and tri.min() == pytest.approx(-1.5, abs=1e-3)
    assert np.median(speed) == pytest.approx(4.0 / math.pi, rel=1e-6)  # 2Aω/π between corners
    am = AmplitudeModulatedSine(amplitude=1.0, omega=2.0, modulation_omega=0.25,
                                modulation_depth=0.6)
    assert am.period == pytest.approx(8 * math.pi)
    near_trough = np.abs(am.value(4 * math.pi + np.linspace(-1.6, 1.6, 3201)))
    assert near_trough.max() == pytest.approx(0.4, abs=0.01)  # envelope A(1 − d) at ω_m t = π
    assert make_reference("modulated_sine").value(0.3) == AmplitudeModulatedSine().value(0.3)
