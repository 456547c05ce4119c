"""Actuator models against properties they must have: rate independence, wipe-out, plays."""

import math

import numpy as np
import pytest
from plain_python import run_json

from hysteresis_control.core.hysteresis import (
    Backlash,
    DuhemHysteresis,
    Limits,
    PrandtlIshlinskii,
    Saturation,
)


def sine_path(amplitude, cycles, samples_per_cycle):
    t = np.linspace(0.0, 2 * math.pi * cycles, samples_per_cycle * cycles + 1)
    return amplitude * np.sin(t)


def test_duhem_is_rate_independent_up_to_the_discretisation():
    # Fig. 1.5: the same extrema at two rates give the same v–u curve. The forward
    # difference (4.2) is first order in Δu, so halving the step halves the gap.
    slow, fast = sine_path(2.0, 2, 8000), sine_path(2.0, 2, 4000)
    v_slow = DuhemHysteresis().run(slow)[::2]
    v_fast = DuhemHysteresis().run(fast)
    gap = np.max(np.abs(v_slow - v_fast))
    v_slower = DuhemHysteresis().run(sine_path(2.0, 2, 16000))[::4]
    assert gap < 0.02
    assert np.max(np.abs(v_slower - v_slow)) < 0.6 * gap


def test_duhem_matches_the_closed_form_branch():
    # Integrating (4.1) along a monotone rise from rest: v = c u - (c - B1)(1 - e^{-αu})/α.
    alpha, c, b1 = 1.0, 3.1635, 0.345
    u = np.linspace(0.0, 2.0, 200001)
    v = DuhemHysteresis(alpha, c, b1).run(u)
    exact = c * u - (c - b1) * (1.0 - np.exp(-alpha * u)) / alpha
    assert np.max(np.abs(v - exact)) < 1e-4


def _duhem_ode_peak(alpha, c, b1, amplitude):
    """Peak of v and u at the peak for u = A sin t from rest, by integrating (4.1) with scipy.

    (4.1) is dv/dt = α|du/dt|(c u − v) + B1 du/dt; it is smooth on each monotone piece of u,
    so it is integrated up to the reversal at t = π/2 and from there on separately.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def rate(t, v):
        du = amplitude * math.cos(t)
        return alpha * abs(du) * (c * amplitude * math.sin(t) - v) + b1 * du

    tol = dict(rtol=1e-12, atol=1e-12)
    rise = solve_ivp(rate, (0.0, math.pi / 2), [0.0], **tol)
    fall = solve_ivp(rate, (math.pi / 2, math.pi), rise.y[:, -1], dense_output=True, **tol)
    t_peak = brentq(lambda t: rate(t, fall.sol(t)[0]), math.pi / 2 + 1e-9, math.pi)
    return float(fall.sol(t_peak)[0]), amplitude * math.sin(t_peak)


@pytest.mark.parametrize("amplitude", [1.0, 2.0, 4.0])
def test_duhem_keeps_rising_after_a_reversal_as_the_ode_does(amplitude):
    # After u reverses, v goes on rising while α(c u − v) > B1, and peaks where dv/dt = 0. The
    # forward difference (4.2) at ts = 1 ms must find the peak of the exact solution of
    # (4.1): its value to the first-order error of the discretisation (< 1e-3 at this
    # step, halving with it), the u at its sample to within one sample of u (A·ts).
    alpha, c, b1, ts = 1.0, 3.1635, 0.345, 1e-3
    v_ode, u_ode = _duhem_ode_peak(alpha, c, b1, amplitude)
    u = amplitude * np.sin(np.arange(0.0, 2 * math.pi, ts))
    v = DuhemHysteresis(alpha, c, b1).run(u)
    k = int(np.argmax(v))
    assert abs(v[k] - v_ode) < 1e-3 * amplitude / 2
    assert abs(u[k] - u_ode) < amplitude * ts
    half = np.arange(0.0, 2 * math.pi, ts / 2)
    v_half = DuhemHysteresis(alpha, c, b1).run(amplitude * np.sin(half))
    assert abs(v_half.max() - v_ode) < 0.6 * abs(v[k] - v_ode)  # first order in the step
    # At the peak dv/dt = 0 with du/dt < 0, so (4.1) gives c u − v = B1/α exactly.
    assert c * u_ode - v_ode == pytest.approx(b1 / alpha, abs=1e-8)


def test_duhem_slope_at_rest_is_b1():
    # (4.1) with v = c u = 0: dv/du = B1 whatever the direction.
    assert DuhemHysteresis().sensitivity(-1.0) == pytest.approx(0.345)
    assert DuhemHysteresis().sensitivity(1.0) == pytest.approx(0.345)


def test_command_limits_and_slew_limit_bound_what_the_model_sees():
    act = DuhemHysteresis(command_limits=Limits(-1.0, 1.0), slew_limit=0.25)
    for u in (10.0, 10.0, 10.0, 10.0, 10.0):
        act.step(u)
    assert act.u_prev == 1.0
    act.reset()
    act.step(10.0)
    assert act.u_prev == 0.25
    with pytest.raises(ValueError):
        Limits(1.0, -1.0)


def test_limits_replaced_while_running_hold_from_the_next_sample():
    act = DuhemHysteresis()
    act.step(0.5)
    act.command_limits = Limits(-0.2, 0.2)  # as the node applies a live parameter
    act.output_limits = Limits(-0.1, 0.1)
    assert act.step(0.5) == 0.1 and act.u_prev == 0.2


def test_backlash_dead_band_and_contact():
    bl = Backlash(width=0.2, slope=2.0)
    # Inside the gap the output does not move; beyond it, it follows with the slope.
    assert [bl.step(u) for u in (0.05, -0.05, 0.1)] == [0.0, 0.0, 0.0]
    assert bl.step(0.3) == pytest.approx(2.0 * (0.3 - 0.1))
    # Reversing by less than the gap holds the output; by more, it follows the other flank.
    assert bl.step(0.15) == pytest.approx(0.4)
    assert bl.step(-0.2) == pytest.approx(2.0 * (-0.2 + 0.1))
    assert Backlash(0.2, 1.0, "upper", u0=1.0).step(1.0) == pytest.approx(0.9)


def test_backlash_output_always_within_the_band():
    rng = np.random.default_rng(3)
    u = np.cumsum(rng.normal(scale=0.05, size=5000))
    bl = Backlash(width=0.3, slope=1.5)
    v = bl.run(u)
    assert np.all(v >= 1.5 * (u - 0.15) - 1e-12) and np.all(v <= 1.5 * (u + 0.15) + 1e-12)


def test_prandtl_ishlinskii_wipe_out():
    # A larger excursion erases the memory of the smaller loops inside it.
    pi = PrandtlIshlinskii()
    history_a = [0.0, 0.5, 0.2, 0.4, 0.1, 1.0]
    history_b = [0.0, 0.3, -0.1, 1.0]
    va = PrandtlIshlinskii().run(history_a + [0.6, 0.3])
    vb = PrandtlIshlinskii().run(history_b + [0.6, 0.3])
    assert va[-2:] == pytest.approx(vb[-2:])
    assert pi.step(0.0) == 0.0


def test_prandtl_ishlinskii_is_rate_independent_exactly():
    slow, fast = sine_path(1.0, 2, 800), sine_path(1.0, 2, 400)
    np.testing.assert_allclose(
        PrandtlIshlinskii().run(slow)[::2], PrandtlIshlinskii().run(fast), atol=1e-12
    )


_GUARDED_RUN = """
import json
import numpy as np
from hysteresis_control.core.hysteresis import Backlash, DuhemHysteresis, Limits

u = np.cumsum(np.random.default_rng(5).normal(0.0, 0.05, 4000)) * 1.5
guard = dict(command_limits=Limits(-1.5, 2.0), slew_limit=0.1)
rows = {}
for name, act in (("duhem", DuhemHysteresis(0.8, 3.0, 0.4, v0=0.3, u0=0.1,
                                            output_limits=Limits(-4.0, 5.0), **guard)),
                  ("backlash", Backlash(0.3, 1.2, output_limits=Limits(-1.0, 1.5), **guard))):
    rows[name] = [[act.step(x), act.saturation, act.u_applied] for x in u.tolist()]
print(json.dumps(rows))
"""


def test_actuator_kernels_equal_their_plain_python_source():
    # The guard and (4.2) read their records by field name; as plain Python (NUMBA_DISABLE_JIT)
    # the records are recarrays. Both runs must give the same v, report and applied command,
    # with every limit (command, slew, output; both sides) acting somewhere in the run.
    compiled, plain = run_json(_GUARDED_RUN, jit=True), run_json(_GUARDED_RUN, jit=False)
    for name in ("duhem", "backlash"):
        flags = [int(abs(s)) for _, s, _ in compiled[name]]
        assert all(any(f & limit for f in flags) for limit in Saturation)
        assert any(s < 0.0 for _, s, _ in compiled[name])
        assert compiled[name] == plain[name]
