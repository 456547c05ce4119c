"""The backlash inverse against the package's backlash: B(B⁻¹(w)) = w, the jump, the hold."""

import math

import numpy as np
import pytest
from baseline_signals import signals

from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.hysteresis import Backlash, Limits
from hysteresis_control.core.inverse_backlash import BacklashInverse


@pytest.mark.parametrize("contact", ["centre", "upper", "lower"])
@pytest.mark.parametrize("width, slope", [(0.2, 1.0), (0.6, 2.5), (0.0, 0.7)])
@pytest.mark.parametrize("signal", list(signals()))
def test_forward_of_inverse_is_the_identity(contact, width, slope, signal):
    w = signals(1.5)[signal]
    _, v = compensate(BacklashInverse(width, slope, contact), Backlash(width, slope, contact), w)
    assert np.max(np.abs(v - w)) < 1e-12


def test_the_command_jumps_across_the_dead_band_at_a_reversal():
    # width 0.2, slope 1, centred at 0 (v(0) = 0): rising w needs u = w + 0.1, falling u = w − 0.1
    inverse = BacklashInverse(0.2, 1.0, "centre")
    u = []
    for w in (0.1, 0.2, 0.1, 0.05):
        u.append(inverse.step(w))
        inverse.learn(w)
    np.testing.assert_allclose(u, [0.2, 0.3, 0.0, -0.05], atol=1e-15)


@pytest.mark.parametrize("contact, v0", [("centre", 2.0), ("upper", 2.0 * (1.0 - 0.25)),
                                         ("lower", 2.0 * (1.0 + 0.25))])
def test_initial_contact_sets_the_initial_output(contact, v0):
    # slope 2, width 0.5 at u0 = 1: a target at v(0) needs no move
    inverse = BacklashInverse(0.5, 2.0, contact, u0=1.0)
    assert inverse.v_prev == pytest.approx(v0)
    assert inverse.step(v0) == 1.0


def test_a_constant_target_holds_the_command_despite_rounding():
    # v = m((w/m + h) − h) may overshoot w by an ulp; u must not jump the gap on that
    m, h = 3.0, 0.15
    level = next(x for x in np.linspace(0.5, 0.7, 201) if m * ((x / m + h) - h) > x)
    inverse, actuator = BacklashInverse(2 * h, m), Backlash(2 * h, m)
    w = np.concatenate([np.linspace(0.0, level, 700), np.full(300, level)])
    u, v = compensate(inverse, actuator, w)
    assert np.all(u[700:] == u[699])
    assert np.max(np.abs(v - w)) < 1e-12


def test_a_clamped_command_is_followed_and_recovered():
    actuator = Backlash(0.4, 1.0, command_limits=Limits(-10.0, 10.0), slew_limit=0.01)
    w = np.concatenate([np.full(200, 1.0), np.full(200, -0.5)])
    _, v = compensate(BacklashInverse(0.4, 1.0), actuator, w)
    assert abs(v[199] - 1.0) < 1e-12 and abs(v[-1] + 0.5) < 1e-12


def test_nonfinite_input_holds_and_state_round_trips():
    inverse = BacklashInverse()
    u = inverse.step(0.5)
    assert inverse.step(math.nan) == u
    inverse.learn(math.nan)  # not measured: the target is assumed reached
    assert inverse.v_prev == 0.5 and inverse.diagnostics()["u"] == u
    other = BacklashInverse()
    other.load_state_dict(inverse.state_dict())
    assert other.step(0.3) == inverse.step(0.3)
    with pytest.raises(ValueError):
        other.load_state_dict({"u": 0.0, "v_prev": math.inf})
