"""The model-free compensator (inverse of the one-sided DRNN identifier) in open loop."""

import numpy as np
import pytest
from plain_python import run_json

from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.hysteresis import Backlash, DuhemHysteresis, PrandtlIshlinskii
from hysteresis_control.core.model_free import ModelFreeDRNNCompensator

T = np.arange(0.0, 20.0, 1e-3)


def _tail_error(w, v, tail=0.4):
    start = int((1.0 - tail) * len(w))
    return float(np.max(np.abs(w[start:] - v[start:])))


def test_linearises_prandtl_ishlinskii_to_the_chapter_5_claim():
    """PI has slopes 1..2 on either side of a reversal and no negative ones; the identifier's
    one-step inverse brings v onto w to far below chapter 5's 0.5 % of the range."""
    w = 1.5 * np.sin(T)
    _, v = compensate(ModelFreeDRNNCompensator(), PrandtlIshlinskii(), w)
    assert _tail_error(w, v) <= 0.0005 * np.ptp(w)


def test_backlash_better_than_the_uncompensated_dead_band():
    """Without compensation v lags w by half the dead band at every reversal."""
    width = 0.3
    w = 1.5 * np.sin(T)
    _, v = compensate(ModelFreeDRNNCompensator(), Backlash(width), w)
    assert _tail_error(w, v) < 0.5 * (width / 2)


def test_no_reversal_move_on_an_actuator_that_never_moved_against_its_command():
    c = ModelFreeDRNNCompensator()
    branches = set()
    actuator = Backlash(0.3)
    for wk in 1.5 * np.sin(T[:8000]):
        u = c.step(wk)
        branches.add(c.diagnostics()["branch"])
        c.learn(actuator.step(u))
    assert "reversal" not in branches
    assert c.identifier.state[0]["negative_samples"] == 0


def test_adapt_false_records_but_learns_nothing():
    c = ModelFreeDRNNCompensator()
    actuator = PrandtlIshlinskii()
    for wk in np.sin(T[:2000]):
        c.learn(actuator.step(c.step(wk)))
    before = c.identifier.state_dict()
    u = c.step(0.3)
    c.learn(0.29, u, adapt=False)
    after = c.identifier.state_dict()
    # the recurrent state X is the network's memory, not a weight: it follows the move
    assert not np.array_equal(after.pop("X"), before.pop("X"))
    for key, value in before.items():
        np.testing.assert_array_equal(after[key], value)
    assert c.residual == pytest.approx(0.3 - 0.29)
    assert c.state_dict()["memory"][:2].tolist() == [u, 0.29]


def test_non_finite_inputs_never_reach_the_command():
    c = ModelFreeDRNNCompensator()
    u0 = c.step(0.2)
    c.learn(0.1)
    assert c.step(float("nan")) == u0
    c.learn(float("inf"))
    assert np.isfinite(c.step(0.3))
    assert c.diagnostics()["nonfinite_inputs"] == 2


def test_a_sign_flipped_actuator_is_reported_as_a_run_away():
    """v = −u: every move the compensator makes takes v away from w."""
    c = ModelFreeDRNNCompensator(diverge_steps=50)
    for wk in np.sin(T[:5000]):
        c.learn(-c.step(wk))
        if c.diverged:
            break
    assert c.diverged
    assert "|w − v|" in c.diverge_reason or "command limit" in c.diverge_reason


def test_live_parameters_are_checked():
    c = ModelFreeDRNNCompensator()
    c.move_max = 0.2
    assert c.move_max == 0.2
    c.safety = 0.0
    with pytest.raises(ValueError, match="trust"):
        c.trust = 2.0
    with pytest.raises(ValueError, match="move_max"):
        c.move_max = 0.0


_TRAJECTORY = """
import json, numpy as np
from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.core.model_free import ModelFreeDRNNCompensator
w = 1.2 * np.sin(np.arange(0, 2.5, 1e-3) * 2.0)
u, v = compensate(ModelFreeDRNNCompensator(n_hidden=6), DuhemHysteresis(), w)
print(json.dumps(u.tolist()))
"""


def test_numba_kernels_match_their_python_source():
    """The same trajectory with the kernels compiled and run as plain Python (the reference)."""
    compiled, plain = (np.array(run_json(_TRAJECTORY, jit)) for jit in (True, False))
    np.testing.assert_allclose(compiled, plain, rtol=0, atol=1e-9)


def test_every_live_parameter_of_the_rule_reaches_the_compensator():
    """``build.set_live`` sets ``drnn.<name>`` as the attribute ``<name>``: each live drnn.*
    parameter this rule reads must be one of its checked attributes, not a new one."""
    from hysteresis_control import build, params
    from hysteresis_control.core.records import field

    p = params.node_parameters(None)["drnn_compensator"]
    comp = build.build_drnn(p)
    read = ("trust", "s_min", "correction", "correction_chatter", "v_noise", "move_max",
            "excitation", "safety", "command_limit", "diverge_residual", "diverge_steps")
    for name in read:
        spec = params.spec_for("drnn_compensator", f"drnn.{name}")
        assert spec.live, name
        assert isinstance(getattr(type(comp), name, None), field), name
        build.set_live(comp, f"drnn.{name}", spec.default)
        assert getattr(comp, name) == spec.default, name


def _frozen_error(compensator, actuator, train, held):
    """Max |w − v| in % of the range of ``held`` after 5 s of it, learning frozen, once the
    compensator has learnt on ``train``."""
    for w, adapt in ((train, True), (held, False)):
        v = np.empty_like(w)
        for k, wk in enumerate(w.tolist()):
            v[k] = actuator.step(compensator.step(wk))
            compensator.learn(v[k], adapt=adapt)
    return 100.0 * float(np.max(np.abs(held - v)[5000:])) / float(np.ptp(held))


def test_frozen_after_training_it_linearises_a_held_out_signal_and_size_matters():
    """The network carries the inverse: trained on a sine and frozen, it linearises a
    two-tone signal with nested minor loops it never saw.

    * Duhem (4.2), whose one-sided sensitivity α(c u − v) ± B1 is affine in the state: the
      direct weights of the output layer hold it, and a network of one neuron frozen after
      training gets 0.46 % of the range against 17 % frozen at its prior (measured). The
      16-neuron default gets 6 %: its neurons also learn the training loop's history, which
      the held-out signal does not repeat (learning on-line, it follows; here it is frozen).
    * Backlash, whose sensitivity steps between 0 and m: a plane cannot hold it, and 16
      neurons do 3.6× better than 1 (0.41 % against 1.4 %), so the size matters there.
    """
    t = np.arange(0.0, 30.0, 1e-3)
    train = 1.5 * np.sin(t) * np.minimum(t / 2.0, 1.0)
    held = 0.9 * np.sin(0.7 * t[:20000]) + 0.5 * np.sin(1.9 * t[:20000] + 1.0)
    one = _frozen_error(ModelFreeDRNNCompensator(n_hidden=1), DuhemHysteresis(), train, held)
    prior = _frozen_error(ModelFreeDRNNCompensator(n_hidden=1), DuhemHysteresis(), train[:1],
                          held)
    assert one <= prior / 10.0, (one, prior)
    sixteen = _frozen_error(ModelFreeDRNNCompensator(), DuhemHysteresis(), train, held)
    assert sixteen <= prior / 2.0, (sixteen, prior)
    sixteen = _frozen_error(ModelFreeDRNNCompensator(), Backlash(0.3), train, held)
    one = _frozen_error(ModelFreeDRNNCompensator(n_hidden=1), Backlash(0.3), train, held)
    assert sixteen <= one / 2.5, (sixteen, one)


def _natural_steps(omega, **options):
    """(ŷ_s used, true one-sided slope, predicted reversal rise, analytic R(ζ)) of every
    natural move over the last 10 s of 40 s of sin(ωt) through the thesis's Duhem model."""
    from hysteresis_control.core.duhem import reversal_rise

    actuator, c = DuhemHysteresis(), ModelFreeDRNNCompensator(**options)
    t = np.arange(0.0, 40.0, 1e-3)
    rows = []
    for tk, wk in zip(t, np.sin(omega * t)):
        z = actuator.c * actuator.u_prev - actuator.v_prev
        u = c.step(wk)
        d = c.diagnostics()
        du = u - actuator.u_prev
        if tk > 30.0 and d["branch"] == "natural" and abs(du) > 1e-6:
            zeta = np.copysign(1.0, du) * z
            rows.append((d["y_s"], actuator.sensitivity(du), d["reversal_rise"],
                         reversal_rise(zeta, actuator.alpha, actuator.c, actuator.b1)))
        c.learn(actuator.step(u))
    return np.array(rows).T


def test_the_identifiers_slope_is_the_actuators_on_a_slow_sine():
    """y_s against the slope of (4.2) itself: at the top of a sine of 0.4 rad/s u moves
    ~0.02 in half a second, which a learning threshold of 0.02·Θ shut out (median error 30 %)."""
    used, true, _, _ = _natural_steps(0.4)
    assert float(np.median(np.abs(used / true - 1.0))) <= 0.1


@pytest.mark.parametrize("omega", [0.4, 1.0])
def test_the_look_ahead_predicts_a_reversals_rise_within_a_factor_of_its_integral(omega):
    """The rise of v along a reversal, rolled through the identifier, against the closed
    form R(ζ) of (4.1) (``duhem.reversal_rise``). With the recurrent state held at the motion
    before the reversal it scattered from 0.6 to 3.9 times R (10th to 90th percentile).
    Measured: median 1.13 and 0.95 times R at 0.4 and 1 rad/s, 25th to 75th percentile
    1.10–1.34 and 0.47–1.02 (10th to 90th: 1.09–1.53 and 0.14–1.22; at 1 rad/s the low tail
    was at 1.04 before reversal moves went in quarters of the reach, which took the worst
    fast Duhem cell of ``evaluate``, α = 3 at sin 4t, from 1.19 % to 0.20 %)."""
    _, _, rise, exact = _natural_steps(omega, anticipate=True)
    ratio = rise[(rise > 0.0) & (exact > 0.05)] / exact[(rise > 0.0) & (exact > 0.05)]
    assert len(ratio) > 1000
    low, median, high = np.percentile(ratio, [25, 50, 75])
    assert 0.75 <= median <= 1.33, median
    assert 1.0 / 3.0 <= low and high <= 3.0, (low, high)


def _branches(w, **options):
    """The moves the compensator makes in front of the thesis's Duhem actuator, and the tail
    error in % of the range of w."""
    c, actuator = ModelFreeDRNNCompensator(**options), DuhemHysteresis()
    branches, v = [], np.empty_like(w)
    for k, wk in enumerate(w.tolist()):
        u = c.step(wk)
        branches.append(c.diagnostics()["branch"])
        v[k] = actuator.step(u)
        c.learn(v[k])
    return set(branches), 100.0 * _tail_error(w, v) / float(np.ptp(w))


def test_the_look_ahead_turns_u_before_the_duhem_loops_turning_points():
    """Without the reversal move v overshoots every peak of w by the rise after a reversal
    (24 % of the range on sin t); with it, within 1 % (0.17–0.64 % with the start faded in
    over 0–4 s: what the identifier sees first matters)."""
    w = np.sin(np.arange(0.0, 60.0, 1e-3))
    with_it, error = _branches(w)
    assert "reversal" in with_it and error <= 1.0, error
    without, error_without = _branches(w, anticipate=False)
    assert "reversal" not in without and error_without > 10.0, error_without


def test_the_look_ahead_leaves_a_chattering_w_alone():
    """A sine with a chatter of 10⁻⁴ (a sliding-mode controller's w): its curvature changes
    sign every three samples, and ẇ²/(2|ẅ|) of it predicts a turning point all the time. No
    reversal move, where the same w with the curvature test off sets off hundreds."""
    k = np.arange(20000)
    w = np.sin(k * 1e-3) + 1e-4 * np.where(k % 6 < 3, 1.0, -1.0)
    quiet, _ = _branches(w)
    assert "reversal" not in quiet
    always, _ = _branches(w, quiet_steps=0)
    assert "reversal" in always


def _late(actuator, delay, w):
    """v(k) with each command applied ``delay`` ticks after it was sent; the compensator
    learns every v with the command the actuator applied, as in real time."""
    from collections import deque

    c, sent = ModelFreeDRNNCompensator(), deque([0.0] * delay)
    v = np.empty_like(w)
    for k, wk in enumerate(w.tolist()):
        sent.append(c.step(wk))
        v[k] = actuator.step(sent.popleft())
        c.learn(v[k], actuator.u_applied)
    return v


@pytest.mark.parametrize("delay", [1, 2])
def test_a_late_command_is_anchored_on_what_is_in_flight(delay):
    """One or two ticks late, v(k) can at best be w(k − delay). The next move starts where the
    command in flight will leave v, not where the actuator is, which would drop its increment:
    within 2× the on-time error (anchored on the actuator's command: 4.2× at one tick, 7.4× at
    two)."""
    w = 1.5 * np.sin(T)
    on_time = _tail_error(w, _late(PrandtlIshlinskii(), 0, w))
    late = _late(PrandtlIshlinskii(), delay, w)
    assert _tail_error(w[:-delay], late[delay:]) <= 2.0 * on_time


def test_a_clipped_command_equal_to_an_earlier_one_is_not_in_flight():
    """Moves of move_max against a command limit: 1, then 2 clipped to the limit 1, which is
    the command sent before. The loop does not adapt at a limit, and the next move starts at
    the applied 1 (anti-windup), not at the 2 that never reached the actuator."""
    c = ModelFreeDRNNCompensator(move_max=1.0)
    first = c.step(100.0)
    c.learn(0.5, first)
    second = c.step(100.0)
    assert (first, second) == (1.0, 2.0)
    c.learn(0.5, first, adapt=False)      # applied: clipped to the limit 1
    assert c.step(100.0) == first + 1.0


def _noisy_open_loop(actuator, v_noise, seconds=40.0):
    """Max |w − v| over the last 40 % of sin t through ``actuator``, the compensator learning
    from v plus Gaussian noise of 10⁻⁴ of the range (σ = 2·10⁻⁴; a 16-bit sensor's), told
    ``v_noise``; and whether it flagged a run-away."""
    t = np.arange(0.0, seconds, 1e-3)
    w = np.sin(t) * np.minimum(t / 2.0, 1.0)
    rng = np.random.default_rng(1)
    compensator = ModelFreeDRNNCompensator(v_noise=v_noise)
    v = np.empty_like(w)
    for k, wk in enumerate(w.tolist()):
        u = compensator.step(wk)
        v[k] = actuator.step(u)
        compensator.learn(v[k] + 2e-4 * rng.standard_normal(), u)
    return float(np.max(np.abs(w - v)[t >= 0.6 * seconds])), compensator.diverged


@pytest.mark.parametrize("make", [DuhemHysteresis, lambda: Backlash(0.3)],
                         ids=["duhem", "backlash"])
def test_noise_on_the_measured_v_is_reported_or_learnt_through(make):
    """Unknown noise (``v_noise`` 0, every move a sample) is reported as a run-away, so the
    supervisor falls back to pass-through instead of the loop going silently bad (measured:
    within 0.4–3 s). Told the noise, the compensator learns from strides above it and does
    better than no compensation by 54× on Duhem (0.019 against 1.02) and 6× on backlash 0.3
    (0.025 against 0.15)."""
    assert _noisy_open_loop(make(), 0.0)[1]
    error, diverged = _noisy_open_loop(make(), 2e-4)
    t = np.arange(0.0, 40.0, 1e-3)
    w = np.sin(t) * np.minimum(t / 2.0, 1.0)
    nothing = float(np.max(np.abs(w - make().run(w))[t >= 24.0]))
    assert not diverged
    assert error <= nothing / 4.0, (error, nothing)
