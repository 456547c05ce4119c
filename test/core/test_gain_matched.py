"""The gain-matched pass-through and its slope fit, against analytic slopes."""

import math

import numpy as np
import pytest
from baseline_signals import fitted, signals

from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.gain_matched import GainMatchedPassThrough, SlopeFit
from hysteresis_control.core.hysteresis import Backlash, DuhemHysteresis, PrandtlIshlinskii


def _ls_slope(x, y, weight):
    """Weighted least-squares slope with intercept, by the normal equations."""
    a = np.stack([x, np.ones_like(x)], axis=1) * np.sqrt(weight)[:, None]
    return np.linalg.lstsq(a, y * np.sqrt(weight), rcond=None)[0][0]


def test_a_fixed_slope_divides():
    comp = GainMatchedPassThrough(slope=2.5)
    assert comp.step(1.0) == 0.4 and comp.slope == 2.5


def test_the_recursion_is_the_weighted_least_squares_slope():
    rng = np.random.default_rng(3)
    u = signals(1.0)["minor_loops"]
    v = DuhemHysteresis().run(u) + rng.normal(0.0, 0.01, u.size)
    fit = fitted(u, v)
    weight = np.abs(np.diff(u, prepend=0.0))
    assert fit.s_uv / fit.s_uu == pytest.approx(_ls_slope(u, v, weight), rel=1e-9)


@pytest.mark.parametrize("signal", ["sine", "random", "random_walk"])
def test_a_linear_actuator_is_fitted_exactly(signal):
    u = signals(1.0)[signal]
    fit = fitted(u, Backlash(0.0, 1.7).run(u))  # no dead band: v = 1.7 u
    assert fit.s_uv / fit.s_uu == pytest.approx(1.7, rel=1e-12)


def test_a_rest_adds_nothing():
    u = signals(1.0)["sine"]
    dwell = np.concatenate([u, np.full(5000, u[-1])])
    v = PrandtlIshlinskii().run(dwell)
    assert fitted(dwell, v) == fitted(u, v[:u.size])


def _triangles(up, down, cycles=4):
    one = np.concatenate([np.linspace(-1.0, 1.0, up, endpoint=False),
                          np.linspace(1.0, -1.0, down, endpoint=False)])
    return np.concatenate([np.linspace(0.0, -1.0, 200, endpoint=False), np.tile(one, cycles)])


def test_the_fit_is_rate_independent():
    # the same loops, rising five times faster than they fall: the same slope (a fit weighting
    # every sample alike moves by 2e-3, towards the slowly traversed branch)
    even, skewed = (_triangles(up, down) for up, down in ((1500, 1500), (500, 2500)))
    even_fit, skewed_fit = (fitted(u, PrandtlIshlinskii().run(u)) for u in (even, skewed))
    even_slope = even_fit.s_uv / even_fit.s_uu
    assert skewed_fit.s_uv / skewed_fit.s_uu == pytest.approx(even_slope, rel=1e-4)


def test_prior_holds_until_data_and_the_clamp_bounds():
    assert SlopeFit().slope(1.3, 1e-3, 1e-3, 1e3) == 1.3
    falling = fitted(np.linspace(0.0, 1.0, 100), -np.linspace(0.0, 1.0, 100))
    assert falling.slope(1.0, 1e-3, 0.05, 10.0) == 0.05


@pytest.mark.parametrize("actuator", [DuhemHysteresis(), PrandtlIshlinskii(), Backlash(0.3, 2.0)],
                         ids=lambda a: type(a).__name__)
def test_the_fitted_loop_has_unit_gain_from_w_to_v(actuator):
    # the point of the baseline: v against w has slope 1, as behind an exact inverse
    w = 2.0 * np.sin(np.arange(1, 30001) * 2e-3)
    comp = GainMatchedPassThrough()
    _, v = compensate(comp, actuator, w)
    last = slice(15000, None)
    weight = np.abs(np.diff(w, prepend=0.0))
    assert _ls_slope(w[last], v[last], weight[last]) == pytest.approx(1.0, abs=0.03)
    assert comp.diagnostics()["slope"] == comp.slope


def test_adapt_false_records_but_does_notfitted():
    comp = GainMatchedPassThrough()
    for w in np.linspace(0.0, 1.0, 200):
        comp.learn(3.0 * comp.step(w), adapt=False)
    assert comp.slope == 1.0 and comp.fit == SlopeFit()
    assert comp.residual == pytest.approx(1.0 - 3.0)


def test_never_nan_and_state_round_trips():
    comp = GainMatchedPassThrough()
    for w in np.linspace(0.0, 1.0, 100):
        comp.learn(2.0 * comp.step(w))
    u = comp.u
    assert comp.step(math.nan) == u
    fitted = SlopeFit(**vars(comp.fit))
    comp.learn(math.nan)
    assert comp.fit == fitted
    other = GainMatchedPassThrough()
    other.load_state_dict(comp.state_dict())
    assert other.slope == comp.slope and other.step(0.5) == comp.step(0.5)
    with pytest.raises(ValueError):
        broken = {**comp.state_dict()["fit"], "s_uu": math.nan}
        other.load_state_dict({**comp.state_dict(), "fit": broken})
    with pytest.raises(ValueError):
        GainMatchedPassThrough(slope=0.0)


def test_an_overflowing_sample_is_left_out():
    fit = fitted(np.linspace(0.0, 1.0, 50), 2.0 * np.linspace(0.0, 1.0, 50))
    before = SlopeFit(**vars(fit))
    fit.add(1e200, 1e200, 1e200)
    assert fit == before
