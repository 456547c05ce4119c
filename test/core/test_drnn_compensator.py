"""DRNN compensator (chapter 5): residual bound, boundedness, NaN safety, persistence, and the
numba kernels against their plain-Python source."""

import math
from pathlib import Path

import numpy as np
import pytest
from plain_python import run_json

from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.drnn_compensator import DRNNCompensator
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
def test_duhem_rls_rule_residual_bound_short_run(amp):
    w = _sine(amp, 2 * math.pi)            # one period, learning from scratch
    v = _loop(DRNNCompensator(), w)
    second_half = slice(len(w) // 2, None)
    span = v[second_half].max() - v[second_half].min()
    # the chapter-5 figure (docs/benchmarks.md) is ~2e-7 % of the range over a later period;
    # half way through the first one it is 2e-6 % (A = 1), 1e-7 % (A = 3): bound 1e-4 %
    assert np.max(np.abs(w - v)[second_half]) <= 1e-6 * span


def test_bounded_weights_and_no_nan_at_a8_both_rules():
    w = _sine(8.0, 7.0)
    for rule in ("duhem_rls", "thesis"):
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
    # this file's compensator (the default is the model-free rule)
    config["drnn_compensator"] = params.validate(
        "drnn_compensator", {**config["drnn_compensator"], "drnn.learning_rule": "duhem_rls"})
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


def test_state_dict_roundtrip_continues_the_run_and_wrong_shape_rejected():
    comp = DRNNCompensator()
    _loop(comp, _sine(1.0, 0.5))
    memory = comp.state_dict()["memory"]
    assert (memory[0], memory[2]) == (comp.u, comp.v_prev)   # the checkpoint's layout
    other = DRNNCompensator()
    other.load_state_dict(comp.state_dict())
    # restored, it goes on exactly as the original
    actuator = DuhemHysteresis()
    for w in _sine(1.0, 1.0)[500:]:
        u = comp.step(w)
        assert other.step(w) == u
        v = actuator.step(u)
        comp.learn(v)
        other.learn(v)
    with pytest.raises(ValueError):
        DRNNCompensator(n_hidden=5).load_state_dict(comp.state_dict())
    bad = comp.state_dict()
    bad["slope_p"] = [1.0, 2.0]
    with pytest.raises(ValueError):
        other.load_state_dict(bad)
    bad = comp.state_dict()
    bad["memory"] = np.full(13, np.nan)
    with pytest.raises(ValueError):
        other.load_state_dict(bad)


_REFERENCE_RUN = """
import json, math, sys
import numpy as np
from hysteresis_control.core.drnn_compensator import DRNNCompensator
from hysteresis_control.core.hysteresis import DuhemHysteresis, Limits
out = {}
for rule in ("duhem_rls", "thesis"):
    comp = DRNNCompensator(learning_rule=rule)
    actuator = DuhemHysteresis(command_limits=Limits(-1.0, 1.0))
    u_trace = []
    for k in range(1, 1501):
        w = 3.0 * math.sin(k * 4e-3) if k != 700 else math.nan
        u = comp.step(w)
        v = actuator.step(u)
        if k % 97 == 0:
            comp.learn(v, actuator.u_applied, adapt=False)
        elif k % 31 == 0:
            comp.learn(v, actuator.u_applied)
        else:
            comp.learn(v)
        u_trace.append(u)
    state = {k: np.asarray(x, dtype=float).ravel().tolist() for k, x in comp.state_dict().items()}
    out[rule] = {"u": u_trace, "state": state, "diverged": comp.diverged}
json.dump(out, sys.stdout)
"""


def test_numba_kernels_equal_their_plain_python_source():
    # With numba disabled the kernels' source runs as Python on numpy records: the plain
    # reference of the fast path. Command-limited actuator, a non-finite w, applied commands
    # and adapt=False samples take every path of the step memory.
    fast, plain = run_json(_REFERENCE_RUN, jit=True), run_json(_REFERENCE_RUN, jit=False)
    for rule in ("duhem_rls", "thesis"):
        np.testing.assert_allclose(fast[rule]["u"], plain[rule]["u"], rtol=1e-12, atol=1e-14)
        for key, value in plain[rule]["state"].items():
            np.testing.assert_allclose(fast[rule]["state"][key], value, rtol=1e-12, atol=1e-14,
                                       err_msg=key)
        assert fast[rule]["diverged"] == plain[rule]["diverged"]


def test_bad_arguments():
    with pytest.raises(ValueError):
        DRNNCompensator(learning_rule="bogus")
    with pytest.raises(ValueError):
        DRNNCompensator(mu=2.5)
    with pytest.raises(ValueError):
        DRNNCompensator(sensitivity="model")


def test_normalised_is_the_former_name_of_duhem_rls():
    assert DRNNCompensator(learning_rule="normalised").learning_rule == "duhem_rls"
