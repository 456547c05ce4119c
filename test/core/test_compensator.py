"""DRNN compensator (chapter 5): residual bound, boundedness, NaN safety, persistence."""

import math
from pathlib import Path

import numpy as np
import pytest

from hysteresis_control.core.compensator import DRNNCompensator, SlopeEstimator, compensate
from hysteresis_control.core.gnnc import GaussianNetworkController
from hysteresis_control.core.hysteresis import DuhemHysteresis, Limits
from hysteresis_control.core.plant import EXAMPLE_PLANTS, DiscreteTransferFunction
from hysteresis_control.core.references import FadeIn, Sine
from hysteresis_control.core.simulator import ClosedLoop


def _loop(comp, w):
    return compensate(comp, DuhemHysteresis(), w)[1]


def _sine(amp, seconds):
    return amp * np.sin(np.arange(1, int(seconds / 1e-3) + 1) * 1e-3)


@pytest.mark.parametrize("amp", [1.0, 3.0])
def test_normalised_rule_residual_bound_short_run(amp):
    w = _sine(amp, 2 * math.pi)            # one period, learning from scratch
    v = _loop(DRNNCompensator(), w)
    second_half = slice(len(w) // 2, None)
    span = v[second_half].max() - v[second_half].min()
    assert np.max(np.abs(w - v)[second_half]) <= 0.005 * span


def test_bounded_weights_and_no_nan_at_a8_both_rules():
    w = _sine(8.0, 7.0)
    for rule in ("normalised", "thesis"):
        comp = DRNNCompensator(learning_rule=rule)
        v = _loop(comp, w)
        assert np.all(np.isfinite(v))
        assert comp.net.weight_norm() <= comp.net.weight_limit
        d = comp.diagnostics()
        assert all(math.isfinite(d[k]) for k in ("residual", "u", "weight_norm", "eta"))


def test_nonfinite_input_holds_last_valid_output():
    comp = DRNNCompensator()
    w = _sine(1.0, 0.3)
    _loop(comp, w)
    u_last = comp.u
    assert comp.step(float("nan")) == u_last
    comp.learn(float("nan"))
    assert comp.step(float("inf")) == u_last
    assert math.isfinite(comp.step(0.3))
    assert comp.diagnostics()["nonfinite_inputs"] == 3


def test_runaway_flag():
    comp = DRNNCompensator(diverge_steps=10)
    for k in range(1, 400):
        comp.step(math.sin(k * 1e-2))
        comp.learn(5.0)                    # an actuator stuck far away
    assert comp.diagnostics()["diverged"]


def test_runaway_behind_a_winding_up_controller_is_flagged():
    # Example 7.3's run-away: v saturated, w oscillating with a growing amplitude. |w − v|
    # never exceeds half the range of w for long (it is half of it only at the peaks), so
    # the range of w alone is no scale for the residual.
    comp = DRNNCompensator(diverge_steps=100)
    h = DuhemHysteresis(command_limits=Limits(-10.0, 10.0))
    for k in range(1, 3000):
        w = 5.0 * 1.002 ** k * math.sin(0.3 * k)
        comp.learn(h.step(comp.step(w)))
        if comp.diverged:
            break
    assert comp.diverged and k < 3000


def test_example_7_3_loop_does_not_run_away():
    # Third-order plant behind the GNNC: its s loop (~440 rad/s) reacts to any lag in
    # w -> v. Before the step-time update the DRNN ran away at t = 5 s (|w - v| -> 1e16).
    num, den, delay, gain = EXAMPLE_PLANTS["third_order"]
    ctrl = GaussianNetworkController(order=3, k_d=220.0, k_a=0.01, k_sl=20.0, gamma=0.1,
                                     h_max=10.0, region_nodes=(11, 11, 16))
    comp = DRNNCompensator()
    loop = ClosedLoop(ctrl, comp, DuhemHysteresis(command_limits=Limits(-10.0, 10.0)),
                      DiscreteTransferFunction(num, den, delay, gain), FadeIn(Sine(), 2.0))
    traj = loop.run(duration=7.0)
    after = traj["t"] >= 3.5
    assert not comp.diverged
    assert np.max(np.abs(traj["compensation_error"][after])) < 0.05
    assert np.max(np.abs(traj["tracking_error"][after])) < 1e-3


def _loop_with_held_commands(told: bool, held: np.ndarray, after: float) -> tuple[float, int]:
    """Example 7.1 in which, as in a real-time loop, the actuator holds its last command
    wherever ``held`` is set (u arrived too late). Returns (max |y − x_d| after ``after`` s,
    fallbacks)."""
    from hysteresis_control import build, params
    from hysteresis_control.core.supervisor import SupervisedCompensator

    config = params.node_parameters(Path(__file__).parents[2] / "config" / "example_7_1.yaml")
    loop = build.build_loop(config)
    comp, act, plant = loop.compensator, loop.actuator, loop.plant
    assert isinstance(comp, SupervisedCompensator)
    x_d = loop.reference.value(np.arange(held.size + 1) * 1e-3)
    y, command, worst = plant.output, 0.0, 0.0
    for k in range(held.size):
        u = comp.step(loop.controller.step(x_d[k], y))
        if not held[k]:
            command = u
        v = act.step(command)
        y = plant.step(v)
        comp.learn(v, act.u_applied if told else None)
        if k * 1e-3 > after:
            worst = max(worst, abs(y - x_d[k + 1]))
    return worst, comp.fallbacks


def test_learning_from_the_applied_command_survives_held_commands():
    # Told which command the actuator applied, the loop tracks as if nothing were held;
    # learning the held command's v as the answer to the new u degrades it 60-fold here
    # and, with more holds, runs away (the real-time failure this interface was added for).
    held = np.zeros(20_000, dtype=bool)
    for start in np.random.default_rng(0).choice(held.size - 10, size=20, replace=False):
        held[start:start + 10] = True      # ~1 burst of 10 held samples per second
    worst, fallbacks = _loop_with_held_commands(True, held, 2 * math.pi)
    assert fallbacks == 0 and worst < 1.5e-3      # the config's figure without holds: 8.9e-4
    worst_blind, _ = _loop_with_held_commands(False, held, 2 * math.pi)
    assert worst_blind > 20 * worst               # measured: 0.056 against 8.9e-4


def test_isolated_held_ticks_leave_the_tracking_as_without_holds():
    # A loaded real-time loop holds single ticks at random: 15 % of them must not matter
    # (measured 8.9e-4 over 60 s, as without holds), so the real-time failures on the 2-core
    # VM come from long stalls, not from the stale-tick rate itself.
    held = np.random.default_rng(1).random(20_000) < 0.15
    worst, fallbacks = _loop_with_held_commands(True, held, 2 * math.pi)
    assert fallbacks == 0 and worst < 1.0e-3


@pytest.mark.parametrize("at", [15_000, 30_000, 49_988])
def test_the_loop_rides_out_a_100_ms_hold(at):
    # The reason for command_timeout's default of 0.1 s: holding the last command this long
    # (a stalled peer process) leaves no trace 5 s later, at any phase of the reference
    # (measured 4e-4 to 1.5e-3 against 8.9e-4 without the hold); no fallback either.
    held = np.zeros(at + 10_000, dtype=bool)
    held[at:at + 100] = True
    worst, fallbacks = _loop_with_held_commands(True, held, at * 1e-3 + 5.0)
    assert fallbacks == 0 and worst < 2e-3


def test_state_dict_roundtrip_and_wrong_shape_rejected():
    comp = DRNNCompensator()
    _loop(comp, _sine(1.0, 0.5))
    other = DRNNCompensator()
    other.load_state_dict(comp.state_dict())
    assert np.array_equal(other.net.W_o, comp.net.W_o)
    assert np.array_equal(other.slopes.p, comp.slopes.p)
    with pytest.raises(ValueError):
        DRNNCompensator(n_hidden=5).load_state_dict(comp.state_dict())
    bad = comp.state_dict(); bad["slope_p"] = [1.0, 2.0]
    with pytest.raises(ValueError):
        other.load_state_dict(bad)


def test_slope_estimator_identifies_duhem_parameters():
    h, est = DuhemHysteresis(), SlopeEstimator()
    u_prev = v_prev = 0.0
    for k in range(1, 4000):
        u = 1.5 * math.sin(k * 2e-3)
        v = h.step(u)
        est.update(u - u_prev, u_prev, v_prev, v - v_prev)
        u_prev, v_prev = u, v
    a, c, b1 = est.params()
    assert (a, c, b1) == pytest.approx((1.0, 3.1635, 0.345), rel=1e-3)


def test_rls_step_equals_the_textbook_matrix_form():
    rng = np.random.default_rng(3)
    est = SlopeEstimator(p_cov=10.0, lam=0.95)
    p, P = est.p.copy(), est.P.copy()
    bounded = 0
    for k in range(600):
        du, u_prev, v_prev, dv = rng.normal(scale=(1e-3, 1.0, 3.0, 3e-3))
        if k >= 300:        # excitation of p3 only: P winds up along p1, p2 until the bound
            u_prev = v_prev = 0.0
        est.update(du, u_prev, v_prev, dv)
        phi = np.array([abs(du) * u_prev, -abs(du) * v_prev, du]) / est.du_ref
        gain = P @ phi / (est.lam + phi @ P @ phi)
        p = p + gain * (dv / est.du_ref - phi @ p)
        P = (P - np.outer(gain, phi @ P)) / est.lam
        P = 0.5 * (P + P.T)
        bounded += np.trace(P) > 3.0 * est.p_cov
        P *= min(1.0, 3.0 * est.p_cov / np.trace(P))
        np.testing.assert_allclose(est.p, p, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(est.P, P, rtol=1e-9, atol=1e-9)
    assert bounded > 100 and np.trace(est.P) <= 3.0 * est.p_cov * (1 + 1e-12)


def test_bad_arguments():
    with pytest.raises(ValueError):
        DRNNCompensator(learning_rule="bogus")
    with pytest.raises(ValueError):
        DRNNCompensator(mu=2.5)
    with pytest.raises(ValueError):
        DRNNCompensator(sensitivity="model")
